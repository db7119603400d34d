"""The command line (docs/language.md, "The command line"): exit status 0 ok, 1 an error in the scene, 2 a usage error;
`FILE:LINE:COL: error…` on stderr; never a Python traceback; `eval` writes float64 distances
(or N×3 colours) whole or not at all.

A handful of tests run `python -m sdflang.cli` as a real subprocess (the entry point, exit
status and streams as a user sees them); the rest call `sdflang.cli.main(argv)` in-process.
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import cli

import sdflang

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden" / "diagnostics"

SCENE = "param r = 1;\nparam c = (0, 0, 0);\ntranslate(c) color(1, 0, 0) sphere(r);\nbox(0.5);\n"
SCENE_2D = "param w = 1;\nrect((w, 1));\n"
PTS = np.array([[0, 0, 0], [3, 0, 0], [1, 2, 3], [-0.25, 0.1, 0.2], [0, -4, 1]], dtype=np.float64)
PTS_2D = np.array([[0, 0], [2, 0], [0.25, 1.5]], dtype=np.float64)
DIAG_HEAD = re.compile(r"^(?P<file>[^\s:]+):(?P<line>\d+):(?P<col>\d+): error(\[E\d{3}\])?: \S",
                       re.M)


def run(*args, cwd, stdin=None):
    """`python -m sdflang.cli ARGS` in `cwd` with the checkout importable."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONIOENCODING="utf-8")
    p = subprocess.run([sys.executable, "-m", "sdflang.cli", *map(str, args)], cwd=cwd, env=env,
                       capture_output=True, text=True, encoding="utf-8", errors="replace",
                       timeout=120, stdin=subprocess.DEVNULL)
    assert "Traceback" not in p.stdout + p.stderr, p.stdout + p.stderr
    return p




@pytest.fixture
def work(tmp_path, monkeypatch):
    """A tmp dir (the cwd) with scene.sdf (3D, params r and c), flat.sdf (2D, param w),
    bad.sdf (one scene error), pts.npy (N×3) and pts2.npy (N×2)."""
    (tmp_path / "scene.sdf").write_text(SCENE)
    (tmp_path / "flat.sdf").write_text(SCENE_2D)
    (tmp_path / "bad.sdf").write_text("sphere(1);\nbox(-2);\n")
    np.save(tmp_path / "pts.npy", PTS)
    np.save(tmp_path / "pts2.npy", PTS_2D)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def expected(src, pts, params=None, color=False):
    s = sdflang.load(src)
    return s.color(pts, params=params) if color else s.eval(pts, params=params)


# =============================================================================== subprocess
def test_sub_version(tmp_path):
    p = run("--version", cwd=tmp_path)
    assert p.returncode == 0
    assert sdflang.__version__ in p.stdout
    assert p.stderr == ""


def test_sub_output_is_whole_although_the_process_skips_its_teardown(work):
    # cli.run ends the process with os._exit once stdout and stderr are flushed (buffered
    # here: PYTHONUNBUFFERED would hide a missing flush)
    np.save(work / "many.npy", np.random.default_rng(1).uniform(-2, 2, (5000, 3)))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    env["PYTHONPATH"] = str(ROOT)
    for cmd in (["eval", "scene.sdf", "--points", "many.npy"], ["check", "bad.sdf", "scene.sdf"]):
        p = subprocess.run([sys.executable, "-m", "sdflang", *cmd], cwd=work, env=env,
                           capture_output=True, text=True, timeout=120)
        if cmd[0] == "eval":
            assert p.returncode == 0 and len(p.stdout.splitlines()) == 5000
        else:
            assert p.returncode == 1 and "scene.sdf: ok" in p.stdout and "bad.sdf:2:" in p.stderr


def test_sub_unknown_option_is_a_usage_error(tmp_path):
    p = run("check", "--frobnicate", "x.sdf", cwd=tmp_path)
    assert p.returncode == 2
    assert "--frobnicate" in p.stderr


def test_sub_check_scene_error_matches_golden(tmp_path):
    shutil.copy(GOLDEN / "negative_radius.sdf", tmp_path)
    p = run("check", "negative_radius.sdf", cwd=tmp_path)
    assert p.returncode == 1
    assert p.stdout == ""
    assert p.stderr == (GOLDEN / "negative_radius.err").read_text(encoding="utf-8")


def test_sub_check_several_files_reports_each(work):
    shutil.copy(GOLDEN / "several_errors.sdf", work)
    shutil.copy(GOLDEN / "syntax_several.sdf", work)
    p = run("check", "scene.sdf", "several_errors.sdf", "flat.sdf", "syntax_several.sdf", cwd=work)
    assert p.returncode == 1
    # the good files are reported ok on stdout, in order
    ok = [line.split(":")[0] for line in p.stdout.splitlines()]
    assert ok == ["scene.sdf", "flat.sdf"]
    assert "ok" in p.stdout
    # every diagnostic of each bad file, each one exactly as check() renders it
    want = "".join((GOLDEN / f"{n}.err").read_text(encoding="utf-8")
                   for n in ("several_errors", "syntax_several"))
    assert p.stderr == want
    files = [m["file"] for m in DIAG_HEAD.finditer(p.stderr)]
    assert files == ["several_errors.sdf"] * 4 + ["syntax_several.sdf"] * 4


def test_sub_eval_writes_float64_distances(work):
    p = run("eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy", cwd=work)
    assert p.returncode == 0, p.stderr
    assert p.stderr == ""
    got = np.load(work / "out.npy")
    assert got.dtype == np.float64 and got.shape == (len(PTS),)
    want = sdflang.load(work / "scene.sdf").eval(PTS)
    assert np.array_equal(got, want)
    assert not list(work.glob(".out.npy*")), "a temporary file was left behind"


def test_sub_eval_color(work):
    p = run("eval", "scene.sdf", "--points", "pts.npy", "--color", "-o", "rgb.npy", cwd=work)
    assert p.returncode == 0, p.stderr
    got = np.load(work / "rgb.npy")
    assert got.shape == (len(PTS), 3)
    assert np.array_equal(got, expected(SCENE, PTS, color=True))
    # the red sphere is nearest at the centre, the grey (default) box nowhere near it
    assert np.allclose(got[0], (1, 0, 0))


def test_sub_eval_set_number_and_vector(work):
    base = run("eval", "scene.sdf", "--points", "pts.npy", "-o", "a.npy", cwd=work)
    p = run("eval", "scene.sdf", "--points", "pts.npy", "-o", "b.npy", "--set", "r=2",
            "--set", "c=1,2,3", cwd=work)
    assert base.returncode == 0 and p.returncode == 0, p.stderr
    a, b = np.load(work / "a.npy"), np.load(work / "b.npy")
    assert not np.array_equal(a, b)
    assert np.array_equal(b, expected(SCENE, PTS, params={"r": 2.0, "c": (1.0, 2.0, 3.0)}))
    # at (1, 2, 3), the centre of the moved sphere of radius 2
    assert b[2] == pytest.approx(-2.0)


def test_sub_failed_eval_leaves_the_output_untouched(work):
    out = work / "out.npy"
    np.save(out, np.arange(7.0))
    before = out.read_bytes()
    p = run("eval", "bad.sdf", "--points", "pts.npy", "-o", "out.npy", cwd=work)
    assert p.returncode == 1
    assert DIAG_HEAD.match(p.stderr) and p.stderr.startswith("bad.sdf:2:5: error")
    assert out.read_bytes() == before
    assert sorted(x.name for x in work.iterdir()) == sorted(
        ["scene.sdf", "flat.sdf", "bad.sdf", "pts.npy", "pts2.npy", "out.npy"])


def test_sub_backend_opencl_matches_python(work):
    p = run("eval", "scene.sdf", "--points", "pts.npy", "--backend", "opencl", "-o", "o.npy",
            cwd=work)
    assert p.returncode == 0, p.stderr
    got = np.load(work / "o.npy")
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, expected(SCENE, PTS), atol=1e-5 * (1 + np.abs(PTS).max()) * 2)


def test_sub_unknown_device_is_a_usage_error(work):
    p = run("eval", "scene.sdf", "--points", "pts.npy", "--backend", "opencl", "--device",
            "no-such-device", cwd=work)
    assert p.returncode == 2 and "no-such-device" in p.stderr and "Traceback" not in p.stderr


def test_sub_hostile_files(tmp_path):
    (tmp_path / "latin1.sdf").write_bytes(b"sphere(1);\nbox(\xe9);\n")
    (tmp_path / "nul.sdf").write_bytes(b"sphere(1);\x00\nbox(1);\n")
    (tmp_path / "empty.sdf").write_bytes(b"")
    p = run("check", "latin1.sdf", "nul.sdf", "empty.sdf", cwd=tmp_path)
    assert p.returncode == 1
    heads = [(m["file"], m["line"], m["col"]) for m in DIAG_HEAD.finditer(p.stderr)]
    assert heads == [("latin1.sdf", "2", "5"), ("nul.sdf", "1", "11")]
    assert "UTF-8" in p.stderr and "NUL" in p.stderr
    assert p.stdout.startswith("empty.sdf: ok")


def test_sub_directory_as_scene(tmp_path):
    (tmp_path / "scenes.sdf").mkdir()
    p = run("check", "scenes.sdf", cwd=tmp_path)
    assert p.returncode == 2
    assert "scenes.sdf" in p.stderr and "directory" in p.stderr


# =============================================================================== in-process
def test_version_in_process(capsys):
    rc, out, _ = cli(capsys, "--version")
    assert rc == 0 and sdflang.__version__ in out


def test_help(capsys):
    rc, out, _ = cli(capsys, "--help")
    assert rc == 0 and "check" in out and "eval" in out


@pytest.mark.parametrize("args", [
    ["--no-such-option"],
    ["frobnicate", "x.sdf"],                  # unknown command
    ["check"],                                 # no scene
    ["check", "missing.sdf"],                  # no such file
    ["eval", "missing.sdf", "--points", "pts.npy"],
    ["eval", "scene.sdf"],                     # --points is required
    ["eval", "scene.sdf", "--points", "missing.npy"],
    ["eval", "scene.sdf", "--points", "scene.sdf"],            # not a .npy file
    ["eval", "scene.sdf", "--points", "pts.npy", "--backend", "cuda"],
    ["eval", "scene.sdf", "--points", "pts.npy", "--frobnicate"],
], ids=lambda a: " ".join(a))
def test_usage_errors(work, capsys, args):
    rc, _, err = cli(capsys, *args)
    assert rc == 2
    assert err.strip(), "a usage error says what is wrong"


@pytest.mark.parametrize("setting, words", [
    ("r", ["NAME=VALUE"]),
    ("=1", ["NAME=VALUE"]),
    ("r=", ["r"]),
    ("r=abc", ["abc"]),
    ("c=1,,3", ["c"]),
    ("radius=2", ["radius", "r"]),       # unknown param (a similar name is suggested)
    ("c=1,2", ["c", "3"]),                # a vec3 param given 2 numbers
    ("c=1,2,3,4", ["c", "3"]),
    ("r=1,2,3", ["r", "number"]),         # a number param given a vector
    ("r=nan", ["r", "finite"]),
    ("r=inf", ["r", "finite"]),
], ids=lambda x: x if isinstance(x, str) else None)
def test_bad_set(work, capsys, setting, words):
    (work / "out.npy").write_bytes(b"old")
    rc, out, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "--set", setting,
                       "-o", "out.npy")
    assert rc == 2
    for w in words:
        assert w in err
    assert (work / "out.npy").read_bytes() == b"old"


def test_set_outside_the_declared_range(work, capsys):
    (work / "ranged.sdf").write_text("param r = 1 in 0.5 .. 2;\nsphere(r);\n")
    rc, _, err = cli(capsys, "eval", "ranged.sdf", "--points", "pts.npy", "--set", "r=3")
    assert rc == 2 and "`r`" in err and "range" in err
    rc, out, _ = cli(capsys, "eval", "ranged.sdf", "--points", "pts.npy", "--set", "r=2")
    assert rc == 0


def test_set_making_an_argument_invalid_points_into_the_scene(work, capsys):
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "--set", "r=-1",
                     "-o", "out.npy")
    assert rc == 1
    m = DIAG_HEAD.match(err)
    assert m and (m["file"], m["line"], m["col"]) == ("scene.sdf", "3", "36")
    assert not (work / "out.npy").exists()


@pytest.mark.parametrize("scene, pts", [
    ("scene.sdf", np.zeros((4, 2))),           # N×2 for a 3D scene
    ("scene.sdf", np.zeros(())),               # a single number, no axis
    ("scene.sdf", np.zeros((2, 3, 1))),        # (..., 1)
    ("scene.sdf", np.zeros((3, 4))),
    ("flat.sdf", np.zeros((4, 3))),            # N×3 for a 2D scene
    ("scene.sdf", np.array([["a", "b", "c"]])),  # not numbers
], ids=["n2-for-3d", "0d", "3d-array", "n4", "n3-for-2d", "strings"])
def test_wrong_points_shape(work, capsys, scene, pts):
    np.save(work / "bad_pts.npy", pts)
    (work / "out.npy").write_bytes(b"old")
    rc, _, err = cli(capsys, "eval", scene, "--points", "bad_pts.npy", "-o", "out.npy")
    assert rc == 2
    assert "bad_pts.npy" in err
    assert (work / "out.npy").read_bytes() == b"old"


def test_eval_prints_distances_without_output(work, capsys):
    rc, out, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy")
    assert rc == 0 and err == ""
    got = np.array([float(x) for x in out.split()])
    assert np.array_equal(got, expected(SCENE, PTS))   # printed with 17 significant digits


def test_eval_2d_scene(work, capsys):
    rc, _, err = cli(capsys, "eval", "flat.sdf", "--points", "pts2.npy", "-o", "d.npy",
                     "--set", "w=3")
    assert rc == 0, err
    got = np.load(work / "d.npy")
    assert got.dtype == np.float64
    assert np.allclose(got, [-0.5, 0.5, 1.0], rtol=0, atol=1e-12)
    assert np.array_equal(got, expected(SCENE_2D, PTS_2D, params={"w": 3.0}))


def test_eval_color_in_process(work, capsys):
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "--color", "-o", "c.npy",
                     "--set", "c=0,-4,1")
    assert rc == 0, err
    got = np.load(work / "c.npy")
    assert got.shape == (len(PTS), 3)
    assert np.array_equal(got, expected(SCENE, PTS, params={"c": (0.0, -4.0, 1.0)}, color=True))
    assert np.allclose(got[4], (1, 0, 0))   # the moved red sphere is nearest at (0, -4, 1)


def test_eval_overwrites_an_existing_output_when_it_succeeds(work, capsys):
    (work / "out.npy").write_bytes(b"old")
    rc, _, _ = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy")
    assert rc == 0
    assert np.array_equal(np.load(work / "out.npy"), expected(SCENE, PTS))


@pytest.mark.parametrize("args", [
    ["eval", "bad.sdf", "--points", "pts.npy", "-o", "out.npy"],                        # scene
    ["eval", "scene.sdf", "--points", "pts2.npy", "-o", "out.npy"],                     # points
    ["eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy", "--set", "q=1"],      # param
    ["eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy", "--backend", "opencl",
     "--device", "no-such-device"],
    ["eval", "empty.sdf", "--points", "pts.npy", "-o", "out.npy"],                      # no shapes
], ids=["scene-error", "points", "unknown-param", "bad-device", "no-shapes"])
def test_failed_eval_leaves_output_byte_identical(work, capsys, args):
    (work / "empty.sdf").write_text("// nothing\n")
    np.save(work / "out.npy", np.array([1.5, 2.5]))
    before = (work / "out.npy").read_bytes()
    rc, _, err = cli(capsys, *args)
    assert rc in (1, 2) and err
    assert (work / "out.npy").read_bytes() == before
    assert not [p for p in work.iterdir() if p.name.startswith(".out.npy")]


def test_empty_scene_eval_is_a_scene_error(work, capsys):
    (work / "empty.sdf").write_text("")
    rc, _, err = cli(capsys, "check", "empty.sdf")
    assert rc == 0
    rc, _, err = cli(capsys, "eval", "empty.sdf", "--points", "pts.npy")
    assert rc == 1 and "no shapes" in err


def test_check_ok_output(work, capsys):
    rc, out, err = cli(capsys, "check", "scene.sdf", "flat.sdf")
    assert rc == 0 and err == ""
    lines = out.splitlines()
    assert len(lines) == 2
    assert lines[0].startswith("scene.sdf: ok") and "3D" in lines[0] and "2 params" in lines[0]
    assert lines[1].startswith("flat.sdf: ok") and "2D" in lines[1]


@pytest.mark.parametrize("name", ["several_errors", "syntax_unclosed_brace", "setting_twice",
                                  "param_range_bound", "input_not_utf8", "import_missing_file"])
def test_check_stderr_is_the_golden_text(tmp_path, monkeypatch, capsys, name):
    shutil.copy(GOLDEN / f"{name}.sdf", tmp_path)
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "check", f"{name}.sdf")
    assert rc == 1 and out == ""
    assert err == (GOLDEN / f"{name}.err").read_text(encoding="utf-8")


@pytest.mark.parametrize("content", [
    b"\xff\xfe\x00s\x00p\x00",                 # UTF-16
    b"sphere(1);\x00",
    b"\x00",
    b"",
    b"\xef\xbb\xbfsphere(1);\n",                # a UTF-8 byte-order mark is fine
    b"sphere(1);\r\nbox(-1);\r\n",               # CRLF line ends
    b"\x1b[31msphere(1);\n",                    # a control character
    b"sphere(" * 5000,                          # deeply unclosed
    b"(" * 20000 + b"1" + b")" * 20000 + b";",  # deeply nested
    b"translate(1, 0, 0) " * 3000 + b"sphere;",  # a long application chain
    b"/* never closed",
    b"\"",
], ids=["utf16", "nul-end", "nul", "empty", "bom", "crlf", "escape", "unclosed-5000",
        "nested-20000", "chain-3000", "open-comment", "quote"])
def test_no_traceback_for_any_input(tmp_path, monkeypatch, capsys, content):
    (tmp_path / "x.sdf").write_bytes(content)
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "check", "x.sdf")
    assert rc in (0, 1)
    assert "internal error" not in err
    if rc == 1:
        assert err.startswith("x.sdf:") or err.startswith("sdflang: error")


def test_crlf_columns(tmp_path, monkeypatch, capsys):
    (tmp_path / "x.sdf").write_bytes(b"sphere(1);\r\nbox(-1);\r\n")
    monkeypatch.chdir(tmp_path)
    rc, _, err = cli(capsys, "check", "x.sdf")
    assert rc == 1
    assert err.startswith("x.sdf:2:5: error")
    assert "\r" not in err


def test_check_continues_after_a_bad_file_and_takes_the_worst_status(work, capsys):
    rc, out, err = cli(capsys, "check", "bad.sdf", "scene.sdf", "bad.sdf")
    assert rc == 1
    assert out.count("scene.sdf: ok") == 1
    assert err.count("bad.sdf:2:5: error") == 2


# ------------------------------------------------------------------ defects found (strict xfail)
def test_output_into_a_missing_directory_is_a_usage_error(work, capsys):
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o",
                     work / "no" / "such" / "dir" / "out.npy")
    assert rc == 2
    assert "internal error" not in err and ".out.npy." not in err and "out.npy" in err
