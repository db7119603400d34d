"""The Python API's edges: what `load` takes for a path, the render settings record and its
validation, params in render settings, points of any (..., dim) shape, docstrings, dir()."""
from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg


def _usage_error(fn, *args, **kw) -> dg.Diagnostic:
    with pytest.raises(sdflang.SdfError) as info:
        fn(*args, **kw)
    (d,) = info.value.diagnostics
    assert isinstance(d, dg.UsageErr)
    return d


# ------------------------------------------------------------------ load
@pytest.mark.parametrize("name", ["nothere.sdf", "no/such/dir/x.sdf"])
def test_load_of_a_missing_sdf_path_says_it_cannot_be_read(tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(sdflang.SdfError) as info:
        sdflang.load(name)
    (d,) = info.value.diagnostics
    assert isinstance(d, dg.InputError)
    assert d.message.startswith(f"cannot read {name}") and "end of input" not in d.message
    assert [x.message for x in sdflang.check(name)] == [d.message]


def test_a_str_with_a_newline_or_another_ending_is_source_text():
    assert sdflang.load("sphere(1);").dim == 3
    assert sdflang.load("// x.sdf\nsphere(1); // y.sdf").dim == 3


# ------------------------------------------------------------------ the settings record
def test_render_settings_are_one_frozen_record_made_from_the_spec_table():
    from sdflang import spec
    from sdflang.settings import RenderSettings

    st = sdflang.load("render(width = 320, shadows = hard, ao = false); sphere;").settings.render
    assert isinstance(st, RenderSettings)
    names = [p.name for p in spec.BY_NAME["render"].params]
    assert RenderSettings.names() == tuple(names)
    assert (st.width, st.shadows, st.ao, st.height) == (320, "hard", False, 360)
    assert type(st.width) is int and type(st.epsilon) is float
    with pytest.raises(dataclasses.FrozenInstanceError):
        st.width = 3
    assert RenderSettings() == sdflang.load("sphere;").settings.render


@pytest.mark.parametrize("kw, words", [
    ({"shadow": "hard"}, ["`shadow`", "did you mean `shadows`?"]),
    ({"fov": 10}, ["`fov`", "camera(fov"]),
    ({"zork": 1}, ["`zork`", "width"]),
    ({"shadows": "bogus"}, ["`shadows`", "`soft`"]),
    ({"shadows": "sof"}, ["did you mean `soft`?"]),
    ({"aa": 0}, ["`aa`", "from 1 to 16"]),
    ({"width": -5}, ["`width`", "from 1 to 16384"]),
    ({"height": 2.5}, ["`height`", "whole number"]),
    ({"epsilon": 0}, ["`epsilon`", "greater than 0"]),
    ({"fog": float("nan")}, ["`fog`", "number"]),
    ({"exposure": "1"}, ["`exposure`", "number"]),
    ({"ao": 1}, ["`ao`", "True or False"]),
    ({"tonemap": "aces"}, ["`tonemap`", "`filmic`"]),
], ids=lambda x: "-".join(map(str, x)) if isinstance(x, dict) else None)
@pytest.mark.parametrize("backend", ["python", "opencl"])
def test_render_validates_its_settings_like_the_command_line(kw, words, backend):
    scene = sdflang.load("sphere;")
    d = _usage_error(scene.render, backend=backend, **{"width": 8, "height": 6, **kw})
    text = dg.render(d)
    for w in words:
        assert w in text, text


# ------------------------------------------------------------------ params in render settings
PARAM_SETTINGS = [
    # (setting, the param's declaration, its default, another value)
    ("epsilon", "in 1e-5 .. 1e-2", 1e-4, 5e-3),
    ("max_distance", "in 1 .. 100", 3.0, 20.0),  # the scene is 4 away: a miss, then a hit
    ("fog", "in 0 .. 1", 0.0, 0.3),
    ("shadow_softness", "in 1 .. 64", 8.0, 2.0),
    ("exposure", "in 0.1 .. 10", 1.0, 2.5),
]
SCENE = ("camera(eye = (0, 1.5, 5)); light(direction = (-1, -1, -0.3));\n"
         "plane((0, 1, 0), -1); sphere(1);\n")


@pytest.mark.parametrize("backend", ["python", "opencl"])
@pytest.mark.parametrize("setting, decl, default, other", PARAM_SETTINGS,
                         ids=[p[0] for p in PARAM_SETTINGS])
def test_a_run_time_render_setting_takes_a_param(backend, setting, decl, default, other):
    with_param = sdflang.load(f"param v = {default} {decl};\nrender({setting} = v);\n{SCENE}")
    assert sdflang.check(f"param v = {default} {decl};\nrender({setting} = v);\n{SCENE}") == []
    for value in (default, other):
        literal = sdflang.load(f"render({setting} = {value});\n{SCENE}")
        got = with_param.render(24, 16, backend=backend, params={"v": value})
        want = literal.render(24, 16, backend=backend)
        np.testing.assert_array_equal(got, want)
    from sdflang.render import render

    r = render(with_param, width=24, height=16, backend=backend, params={"v": other})
    assert getattr(r.settings, setting) == other
    if setting != "epsilon":  # the picture changes with the param (epsilon's change is too fine)
        assert np.abs(r.rgba - with_param.render(24, 16, backend=backend)).max() > 1e-3


def test_a_param_that_makes_a_render_setting_invalid_is_refused_where_it_is_used():
    scene = sdflang.load("param e = 1e-4 in -1 .. 1;\nrender(epsilon = e);\nsphere;\n")
    with pytest.raises(sdflang.SdfError) as info:
        scene.render(8, 6, backend="python", params={"e": -0.5})
    (d,) = info.value.diagnostics
    assert isinstance(d, dg.InvalidValue) and "epsilon" in d.message
    assert (d.span.line, d.span.col) == (2, 18)


@pytest.mark.parametrize("setting", ["width", "height", "aa", "max_steps"])
def test_a_compile_time_render_setting_refuses_a_param_at_its_position(setting):
    diags = sdflang.check(f"param n = 4;\nrender({setting} = n + 1);\nsphere;\n")
    (d,) = diags
    assert isinstance(d, dg.NotConstant) and "`n`" in d.message
    assert (d.span.line, d.span.col) == (2, len(f"render({setting} = ") + 1)


# ------------------------------------------------------------------ points of any shape
@pytest.mark.parametrize("backend", ["python", "opencl"])
@pytest.mark.parametrize("shape", [(3,), (7, 3), (2, 5, 3), (0, 3), (2, 1, 2, 3)],
                         ids=lambda s: "x".join(map(str, s)))
def test_eval_and_color_keep_the_leading_axes(backend, shape):
    scene = sdflang.load("color(1, 0.5, 0) sphere(1);")
    pts = np.random.default_rng(1).uniform(-2, 2, shape)
    d = scene.eval(pts, backend=backend)
    c = scene.color(pts, backend=backend)
    assert d.shape == shape[:-1] and c.shape == shape[:-1] + (3,)
    flat = scene.eval(pts.reshape(-1, 3), backend=backend)
    np.testing.assert_array_equal(d.reshape(-1), flat)
    np.testing.assert_allclose(d, np.linalg.norm(pts, axis=-1) - 1, atol=1e-5)


def test_eval_of_a_2d_scene_takes_points_of_shape_dots_2():
    scene = sdflang.load("circle(1);")
    pts = np.zeros((4, 5, 2))
    assert scene.eval(pts).shape == (4, 5)
    with pytest.raises(ValueError, match=r"\(\.\.\., 2\)"):
        scene.eval(np.zeros((4, 3)))


# ------------------------------------------------------------------ the public surface
def test_dir_is_the_public_api():
    assert sorted(dir(sdflang)) == sorted(sdflang.__all__)


@pytest.mark.parametrize("obj", [sdflang.load, sdflang.check, sdflang.Scene, sdflang.Scene.eval,
                                 sdflang.Scene.color, sdflang.Scene.render,
                                 sdflang.Scene.param_values, sdflang.Scene.opencl_source,
                                 sdflang.SdfError, sdflang.Diagnostic,
                                 sdflang.BackendUnavailable],
                         ids=lambda o: o.__qualname__)
def test_public_names_have_real_docstrings(obj):
    doc = inspect.getdoc(obj) or ""
    assert len(doc) > 40 and not doc.startswith(obj.__name__ + "("), doc


def test_opencl_eval_of_a_big_batch_on_16_lanes(device):
    # PoCL's own choice of work-group size for the eval kernels grew with the batch until a big
    # scene's group overflowed its worker thread's stack (a segfault from some 20000 points)
    from conftest import ROOT
    from sdflang.opencl import runtime

    scene = sdflang.load(ROOT / "examples" / "lights.sdf")
    pts = np.random.default_rng(0).uniform(-5, 5, (100_000, 3))
    d = runtime.evaluate(scene, pts, scene.param_values(), lanes=16, engine="compiled")
    np.testing.assert_allclose(d, scene.eval(pts), atol=1e-4 * (1 + np.abs(pts).max()))
