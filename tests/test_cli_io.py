"""The command line's inputs and outputs: `-` for stdin and stdout, `eval -o` by the extension,
points of any (..., dim) shape, and the standalone .cl's way to fill its uniform slots."""
from __future__ import annotations

import io
import re
import sys

import numpy as np
import pytest
from cli_helpers import cli

import sdflang

SCENE = "param r = 1;\ncolor(1, 0.5, 0) sphere(r);\n"
SCENE_2D = "circle(1);\n"
PTS = np.array([[0, 0, 0], [3, 0, 0], [1, 2, 3], [-0.25, 0.1, 0.2]], dtype=np.float64)




@pytest.fixture
def work(tmp_path, monkeypatch):
    (tmp_path / "scene.sdf").write_text(SCENE)
    (tmp_path / "flat.sdf").write_text(SCENE_2D)
    np.save(tmp_path / "pts.npy", PTS)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _stdin(monkeypatch, data: bytes):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data), encoding="utf-8"))


# ------------------------------------------------------------------ `-`
def test_compile_to_dash_writes_stdout_not_a_file(work, capsys):
    rc, out, err = cli(capsys, "compile", "scene.sdf", "-o", "-")
    assert rc == 0, err
    assert not (work / "-").exists()
    assert out == sdflang.load(work / "scene.sdf", name="scene.sdf").opencl_source()


def test_check_dash_reads_stdin(work, capsys, monkeypatch):
    _stdin(monkeypatch, b"param r = 2;\nsphere(r);\n")
    rc, out, err = cli(capsys, "check", "-")
    assert rc == 0 and err == "" and out.startswith("<stdin>: ok (3D scene")
    _stdin(monkeypatch, b"sphere(1);\nbox(-2);\n")
    rc, out, err = cli(capsys, "check", "-", "scene.sdf")
    assert rc == 1 and re.match(r"<stdin>:2:5: error\[E\d{3}\]: ", err), err
    assert "scene.sdf: ok" in out


def test_check_dash_reports_input_that_is_not_utf8(work, capsys, monkeypatch):
    _stdin(monkeypatch, b"sphere(1); \xff\n")
    rc, _, err = cli(capsys, "check", "-")
    assert rc == 1 and err.startswith("<stdin>:1:12: error[E002]: the file is not valid UTF-8")


# ------------------------------------------------------------------ eval -o by the extension
def _want(color=False):
    s = sdflang.load(SCENE)
    return s.color(PTS) if color else s.eval(PTS)


@pytest.mark.parametrize("color", [False, True], ids=["distance", "color"])
@pytest.mark.parametrize("ext, sep", [(".txt", None), (".csv", ","), (".TXT", None)])
def test_eval_writes_text_for_txt_and_csv(work, capsys, ext, sep, color):
    rc, out, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", f"d{ext}",
                       *(["--color"] if color else []))
    assert rc == 0 and out == "", err
    text = (work / f"d{ext}").read_text()
    assert not text.startswith("\x93NUMPY")
    got = np.loadtxt(work / f"d{ext}", delimiter=sep)
    np.testing.assert_array_equal(got, _want(color))  # 17 significant digits: exact


def test_eval_to_dash_prints(work, capsys):
    rc, out, _ = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", "-")
    assert rc == 0 and not (work / "-").exists()
    np.testing.assert_array_equal(np.loadtxt(io.StringIO(out)), _want())


def test_eval_npy_is_binary(work, capsys):
    rc, _, _ = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", "d.npy")
    assert rc == 0
    np.testing.assert_array_equal(np.load(work / "d.npy"), _want())


@pytest.mark.parametrize("name", ["d.png", "d", "d.npz", "d.json"])
def test_eval_refuses_another_extension(work, capsys, name):
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", name)
    assert rc == 2 and name in err and ".npy" in err and ".csv" in err
    assert not (work / name).exists()


# ------------------------------------------------------------------ points of shape (..., dim)
@pytest.mark.parametrize("shape", [(3,), (2, 5, 3), (2, 1, 2, 3)], ids=lambda s: "x".join(map(str, s)))
@pytest.mark.parametrize("color", [False, True], ids=["distance", "color"])
def test_eval_keeps_the_leading_axes(work, capsys, shape, color):
    pts = np.random.default_rng(2).uniform(-2, 2, shape)
    np.save(work / "many.npy", pts)
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "many.npy", "-o", "d.npy",
                     *(["--color"] if color else []))
    assert rc == 0, err
    got = np.load(work / "d.npy")
    s = sdflang.load(SCENE)
    want = s.color(pts) if color else s.eval(pts)
    assert got.shape == shape[:-1] + ((3,) if color else ())
    np.testing.assert_array_equal(got, want)
    rc, out, _ = cli(capsys, "eval", "scene.sdf", "--points", "many.npy",
                     *(["--color"] if color else []))
    text = np.loadtxt(io.StringIO(out), ndmin=2 if color else 1)
    np.testing.assert_array_equal(text, want.reshape((-1, 3) if color else -1))


def test_eval_of_a_2d_scene_takes_dots_by_2(work, capsys):
    np.save(work / "grid.npy", np.zeros((3, 4, 2)))
    rc, _, err = cli(capsys, "eval", "flat.sdf", "--points", "grid.npy", "-o", "d.npy")
    assert rc == 0, err
    np.testing.assert_array_equal(np.load(work / "d.npy"), np.full((3, 4), -1.0))
    rc, _, err = cli(capsys, "eval", "flat.sdf", "--points", "pts.npy")
    assert rc == 2 and "(..., 2)" in err
