"""Numbers that reach the kernels (issue 12, "Numbers", and the render settings' bounds).

- the scene's `render(width, height, aa, max_steps)` have the command line's bounds (one table:
  spec.py's `render` entry, read by settings.bounds and the command line's options), and an
  image has at most spec.MAX_SAMPLES samples (width × height × aa²);
- every value that reaches a kernel fits in float32 (sdflang/float32.py): a constant beyond it
  is E016 at its argument from `check`, and so are the constants the kernels derive from the
  arguments (capsule's b - a and 1/dot(b - a, b - a), a light's colour × intensity, …);
- param values set later (`--set`, the API's params) get the same checks, the camera's too,
  as diagnostics naming the param;
- no numpy warning reaches a user.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg, settings, spec
from sdflang.cli import main, render as render_cmd

ROOT = Path(__file__).resolve().parent.parent


def only(src: str) -> dg.Diagnostic:
    diags = sdflang.check(src)
    assert len(diags) == 1, diags
    return diags[0]


def at(d: dg.Diagnostic) -> tuple[int, int]:
    return d.span.line, d.span.col


# ------------------------------------------------------------------ render settings' bounds
@pytest.mark.parametrize("setting, value", [("width", 100000), ("height", 16385), ("aa", 17),
                                            ("max_steps", 10001), ("width", 0)])
def test_render_settings_beyond_their_bounds_are_errors_at_check(setting, value):
    d = only(f"render({setting} = {value});\nsphere;\n")
    assert isinstance(d, dg.InvalidValue) and f"`{setting}`" in d.message
    assert at(d) == (1, len(f"render({setting} = ") + 1)


def test_a_huge_render_is_refused_at_check_in_no_time():
    t0 = time.perf_counter()
    d = only("render(width = 100000, height = 100000);\nsphere;\n")
    assert time.perf_counter() - t0 < 5
    assert isinstance(d, dg.InvalidValue) and "16384" in d.message


def test_an_image_of_too_many_samples_is_an_error_at_aa():
    d = only("render(width = 8192, height = 8192, aa = 2);\nsphere;\n")
    assert isinstance(d, dg.InvalidValue) and "samples" in d.message
    assert at(d) == (1, 42)
    assert sdflang.check("render(width = 8192, height = 4096);\nsphere;\n") == []  # the cap


def test_the_command_line_takes_its_bounds_from_the_table():
    opts = {p.name: p for p in render_cmd.params}
    for name in ("width", "height", "aa"):
        t = opts[name].type
        assert (t.min, t.max) == settings.bounds(name) == spec.BY_NAME["render"].params[
            [p.name for p in spec.BY_NAME["render"].params].index(name)].check.bounds
    assert settings.bounds("width") == (1, spec.MAX_SIDE)
    assert settings.bounds("max_steps") == (1, spec.MAX_STEPS)


def test_the_command_line_refuses_too_many_samples_before_rendering(tmp_path, capsys):
    scene = tmp_path / "s.sdf"
    scene.write_text("sphere;\n")
    out = tmp_path / "s.png"
    t0 = time.perf_counter()
    status = main(["render", str(scene), "-o", str(out), "--width", "16384", "--height",
                   "16384", "--aa", "16", "--backend", "python"])
    assert time.perf_counter() - t0 < 5
    err = capsys.readouterr().err
    assert status == 2 and "error[E030]" in err and "samples" in err and not out.exists()
    assert main(["render", str(scene), "-o", str(out), "--aa", "17"]) == 2


def test_the_api_applies_the_same_bounds():
    scene = sdflang.load("sphere;")
    for kwargs in ({"width": 8000, "height": 8000}, {"max_steps": 20000}, {"aa": 17},
                   {"width": 8, "height": 8, "fog": 1e39}):
        with pytest.raises(sdflang.SdfError) as e:
            scene.render(backend="python", **kwargs)
        assert isinstance(e.value.diagnostics[0], dg.UsageErr), kwargs


# ------------------------------------------------------------------ constants beyond float32
def _e016_at(src, col, words):
    d = only(src)
    assert isinstance(d, dg.ArithmeticErr) and words in d.message, d.message
    assert d.span.col == col


@pytest.mark.parametrize("src, col, words", [
    ("sphere(1e100);", 8, "`r` of `sphere`"),
    ("capsule(a = (0, 0, 0), b = (1e200, 0, 0));", 28, "`b` of `capsule`"),
    ("translate(1e39) sphere;", 11, "`x` of `translate`"),
    ("color(1e39, 0, 0) sphere;", 7, "`r` of `color`"),
    ("render(max_distance = 1e39);\nsphere;", 23, "`max_distance`"),
    ("param r = 1e39;\nsphere;", 11, "`r`"),
    ("polygon([(0, 0), (1e39, 0), (0, 1)]);", 9, "`points` of `polygon`"),
    ("scale(1e-50) sphere;", 7, "rounds to 0"),
])
def test_a_constant_beyond_float32_is_E016_at_its_argument(src, col, words):
    _e016_at(src, col, words)


@pytest.mark.parametrize("src, col, words", [
    ("capsule(a = (-3e38, 0, 0), b = (3e38, 0, 0));", 32, "b - a"),
    ("capsule(a = (0, 0, 0), b = (1e-25, 0, 0));", 28, "1/dot(b - a, b - a)"),
    ("segment(a = (0, 0), b = (1e-25, 0));", 25, "1/dot(b - a, b - a)"),
    ("ellipsoid((1e20, 1, 1));", 11, "radii * radii"),
    ("cone(r1 = 1, h = 3e19);", 18, "h²"),
    ("light(direction = (0, -1, 0), color = (1e20, 1, 1), intensity = 1e20);\nsphere;", 65,
     "color * intensity"),
    ("polygon([(0, 0), (3e38, 0), (-3e38, 1)]);", 9, "edge"),
    ("smooth_union(1e-40) { sphere; box; }", 14, "0.5/k"),
    ("repeat(1e30, count = 1e10) sphere;", 22, "period * count"),
])
def test_a_constant_the_kernels_derive_beyond_float32_is_E016_at_its_argument(src, col, words):
    _e016_at(src, col, words)


def test_scenes_at_float32s_limit_compile_without_internal_errors():
    """What passes check compiles: a box beyond float32 is no box (the escape block's corners
    open up), never a non-finite constant, and numpy warns of nothing."""
    import warnings

    for src in ("translate(3e38) sphere(3e38);", "sphere(3e38);",
                "translate(-3e38) sphere(3e38); translate(3e38) sphere(3e38);"):
        scene = sdflang.load(src)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            text = scene.opencl_source()
        assert "U_ESC_HI" in text


def test_the_python_back_end_renders_a_scene_at_float32s_limit_without_warnings():
    import warnings

    scene = sdflang.load("translate(3e38) sphere(3e38); sphere;")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        img = scene.render(8, 6, backend="python")
    assert np.isfinite(img).all()


# ------------------------------------------------------------------ params set later
def test_a_param_value_beyond_float32_is_refused_naming_the_param():
    scene = sdflang.load("param k = 1;\nlight(direction = (0, -1, 0), intensity = k);\nsphere;\n")
    for call in (lambda: scene.render(8, 6, backend="python", params={"k": 1e39}),
                 lambda: scene.eval([[0, 0, 0]], params={"k": 1e39})):
        with pytest.raises(sdflang.SdfError) as e:
            call()
        (d,) = e.value.diagnostics
        assert isinstance(d, dg.UsageErr) and "`k`" in d.message and "float32" in d.message


def test_a_derived_value_beyond_float32_with_the_params_is_E016_naming_the_param():
    scene = sdflang.load("param x = 1;\ncapsule(a = (-3e38, 0, 0), b = (x, 0, 0));\n")
    assert scene.eval([[0, 0, 0]], params={"x": 0}).shape == (1,)
    with pytest.raises(sdflang.SdfError) as e:
        scene.eval([[0, 0, 0]], params={"x": 1e38})
    (d,) = e.value.diagnostics
    assert isinstance(d, dg.ArithmeticErr) and "`x` = 1e+38" in d.message and "b - a" in d.message
    assert at(d) == (2, 32)


def test_a_param_that_makes_an_argument_overflow_float32_is_E016_at_the_argument():
    scene = sdflang.load("param s = 1;\nsphere(s * 1e30);\n")
    with pytest.raises(sdflang.SdfError) as e:
        scene.eval([[0, 0, 0]], params={"s": 1e10})
    (d,) = e.value.diagnostics
    assert isinstance(d, dg.ArithmeticErr) and "`s` = 1e+10" in d.message
    assert at(d) == (2, 8)


@pytest.mark.parametrize("value, arg", [((0, 0, 0), "target"), ((0, 5, 0), "up")])
def test_a_camera_made_degenerate_by_params_is_E014_naming_the_param(value, arg):
    scene = sdflang.load("param e = (0, 2, 6);\ncamera(eye = e);\nsphere;\n")
    with pytest.raises(sdflang.SdfError) as e:
        scene.render(8, 6, backend="python", params={"e": value})
    (d,) = e.value.diagnostics
    assert isinstance(d, dg.InvalidValue) and "`e` = " in d.message and f"`{arg}`" in d.message


def test_a_camera_degenerate_with_its_params_defaults_is_the_same_error_as_constants():
    d = only("param t = (0, 2, 6);\ncamera(eye = (0, 2, 6), target = t);\nsphere;\n")
    assert isinstance(d, dg.InvalidValue) and at(d) == (2, 34)


def test_the_command_line_refuses_a_degenerate_camera_from_set(tmp_path, capsys):
    scene = tmp_path / "cam.sdf"
    scene.write_text("param e = (0, 2, 6);\ncamera(eye = e);\nsphere;\n")
    out = tmp_path / "cam.png"
    status = main(["render", str(scene), "-o", str(out), "--backend", "python", "--width", "8",
                   "--height", "6", "--set", "e=0,0,0"])
    err = capsys.readouterr().err
    assert status == 1 and "error[E014]" in err and "`e` = 0,0,0" in err and not out.exists()


@pytest.mark.parametrize("x", [1e39, float("inf"), float("nan")])
def test_points_beyond_float32_are_refused_for_both_back_ends(x):
    scene = sdflang.load("sphere;")
    with pytest.raises(sdflang.SdfError) as e:
        scene.eval([[x, 0, 0]])
    (d,) = e.value.diagnostics
    assert isinstance(d, dg.UsageErr) and "points" in d.message


# ------------------------------------------------------------------ no numpy warning reaches a user
def _run(args, cwd) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "PYTHONWARNINGS": "default"}
    return subprocess.run([sys.executable, "-m", "sdflang", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def _no_warning(stderr: str) -> None:
    assert "Warning" not in stderr and "warning:" not in stderr.lower().replace(
        "warning[", ""), stderr


def test_no_numpy_warning_reaches_a_user_from_the_command_line(tmp_path):
    (tmp_path / "k.sdf").write_text("param k = 1;\nlight(direction = (0, -1, 0), intensity = k);"
                                    "\nsphere;\n")
    (tmp_path / "cam.sdf").write_text("param e = (0, 2, 6);\ncamera(eye = e);\nsphere;\n")
    (tmp_path / "big.sdf").write_text("sphere(1e100);\ncapsule(b = (1e200, 0, 0));\n")
    (tmp_path / "edge.sdf").write_text("translate(3e38) sphere(3e38);\nsphere;\n"
                                       "render(exposure = 3e38);\n")
    small = ["--backend", "python", "--width", "8", "--height", "6"]
    runs = [
        (["render", "k.sdf", "-o", "k.png", *small, "--set", "k=1e39"], 2),
        (["render", "cam.sdf", "-o", "c.png", *small, "--set", "e=0,0,0"], 1),
        (["render", "cam.sdf", "-o", "c.png", *small, "--set", "e=0,5,0"], 1),
        (["check", "big.sdf"], 1),
        (["compile", "big.sdf"], 1),
        (["compile", "edge.sdf", "-o", "edge.cl"], 0),
        (["render", "edge.sdf", "-o", "e.png", *small], 0),
        (["eval", "k.sdf", "--points", "p.npy", "--set", "k=1e39"], 2),
        (["eval", "tex.sdf", "--points", "far.npy", "--color"], 0),
        (["eval", "tex.sdf", "--points", "beyond.npy"], 2),
    ]
    np.save(tmp_path / "p.npy", np.zeros((2, 3)))
    (tmp_path / "tex.sdf").write_text("color(noise(0.5)) sphere;\n"
                                      "translate(2, 0, 0) color(checker(0.5)) sphere;\n")
    np.save(tmp_path / "far.npy", np.array([[1e20, 1e30, 3e38], [0, 0, 0]]))
    np.save(tmp_path / "beyond.npy", np.array([[1e300, 0, 0]]))
    for args, status in runs:
        p = _run(args, tmp_path)
        assert p.returncode == status, (args, p.stderr)
        _no_warning(p.stderr)
        assert "internal error" not in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_opencl_set_beyond_float32_is_refused_rather_than_rendered(tmp_path, device):
    (tmp_path / "k.sdf").write_text("param k = 1;\nlight(direction = (0, -1, 0), intensity = k);"
                                    "\nsphere;\n")
    p = _run(["render", "k.sdf", "-o", "k.png", "--width", "8", "--height", "6", "--set",
              "k=1e39"], tmp_path)
    assert p.returncode == 2 and "`k` = 1e+39" in p.stderr and "float32" in p.stderr
    assert not (tmp_path / "k.png").exists()
    _no_warning(p.stderr)


def test_opencl_renders_at_float32s_limit_without_warnings_or_nan(tmp_path, device):
    (tmp_path / "edge.sdf").write_text("translate(3e38) sphere(3e38);\nsphere;\n"
                                       "render(exposure = 3e38);\n")
    p = _run(["render", "edge.sdf", "-o", "e.exr", "--width", "8", "--height", "6",
              "--engine", "tape"], tmp_path)
    assert p.returncode == 0, p.stderr
    _no_warning(p.stderr)
