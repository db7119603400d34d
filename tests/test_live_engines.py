"""The loops' engines (sdflang/live.py): the tape at once and the compiled program built beside
it; bands of a frame (render rows) equal to the frame's rows; another camera without a rebuild."""
from __future__ import annotations

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang.live import Engines
from sdflang.render import render

SCENE = """
param r = 1 in 0.5 .. 2;
camera(eye = (0, 2, 6), target = (0, 0, 0));
smooth_union(0.3) { sphere(r); translate(1.2, 0, 0) box(0.5); translate(0, 1, 0) torus(1, 0.15); }
"""


@pytest.fixture(scope="module")
def scene():
    return sdflang.load(SCENE)


def _new_scene(tmp_path=None):
    """A scene whose compiled program no run has built (a constant of its own), from a file
    in `tmp_path` (built by a child process: live.Engines) or as text (built by a thread)."""
    import time

    text = SCENE + f"translate(0, -1, 0) sphere({0.2 + (time.time_ns() % 10**6) * 1e-8!r});\n"
    if tmp_path is None:
        return sdflang.load(text)
    (tmp_path / "new.sdf").write_text(text)
    return sdflang.load(tmp_path / "new.sdf")


@pytest.mark.parametrize("from_file", [True, False], ids=["file", "text"])
def test_auto_starts_on_the_tape_and_switches_once_the_compiled_program_is_built(
        device, tmp_path, from_file):
    s = _new_scene(tmp_path if from_file else None)
    e = Engines(s)
    assert (e.path is not None) == from_file
    assert e.engine == "tape" and e.building
    first = e.render({"r": 0.8}, width=48, height=27)
    assert first.engine == "tape"
    assert e.wait_compiled(120) and e.build_error is None
    later = e.render({"r": 0.8}, width=48, height=27)
    assert later.engine == "compiled"
    # both within the engines' differential bar, the compiled one the same as a plain render
    assert np.abs(first.rgba - later.rgba).max() < 0.02
    same = render(s, width=48, height=27, params={"r": 0.8}, engine="compiled").rgba
    assert np.array_equal(same, later.rgba)
    # a second loop on the same scene finds the program built: compiled from its first frame
    assert Engines(s).engine == "compiled"


def test_a_fixed_engine_never_switches(scene, device):
    e = Engines(scene, engine="tape")
    assert not e.building and e.render(width=16, height=9).engine == "tape"
    assert not e.wait_compiled(0)


@pytest.mark.parametrize("engine", ["compiled", "tape"])
@pytest.mark.parametrize("aa", [1, 2])
def test_a_band_of_rows_is_the_frames_rows(scene, device, engine, aa):
    whole = render(scene, width=64, height=45, aa=aa, engine=engine).rgba
    for rows in [(0, 45), (0, 7), (13, 30), (44, 45)]:
        band = render(scene, width=64, height=45, aa=aa, engine=engine, rows=rows).rgba
        assert band.shape == (rows[1] - rows[0], 64, 4)
        assert np.array_equal(band, whole[rows[0]:rows[1]]), rows


def test_bands_of_the_oracle_and_of_debug_views(scene):
    whole = render(scene, width=20, height=12, backend="python", view="material").rgba
    band = render(scene, width=20, height=12, backend="python", view="material", rows=(3, 9))
    assert np.array_equal(band.rgba, whole[3:9])
    with pytest.raises(ValueError):
        render(scene, width=20, height=12, backend="python", rows=(5, 5))
    with pytest.raises(ValueError):
        render(scene, width=20, height=12, backend="python", view="depth", rows=(0, 5))


def test_another_camera_renders_without_a_rebuild(scene, device):
    from sdflang.opencl import runtime

    rt = runtime.get_runtime()
    base = render(scene, width=32, height=18, engine="compiled").rgba
    builds = rt.builds
    moved = scene.with_camera(eye=(4, 1, 4), fov=30)
    assert moved.settings.camera["eye"] == (4.0, 1.0, 4.0) and moved.settings.camera["fov"] == 30
    assert scene.settings.camera["eye"] != moved.settings.camera["eye"]  # a copy
    img = render(moved, width=32, height=18, engine="compiled").rgba
    assert rt.builds == builds and not np.array_equal(img, base)
    # the same camera written in the scene renders the same picture
    text = SCENE.replace("camera(eye = (0, 2, 6), target = (0, 0, 0));",
                         "camera(eye = (4, 1, 4), target = (0, 0, 0), fov = 30);")
    assert np.array_equal(render(sdflang.load(text), width=32, height=18,
                                 engine="compiled").rgba, img)


@pytest.mark.parametrize("kw", [dict(eye=(0, 0, 0)), dict(up=(0, -2, -6)), dict(fov=180),
                                dict(fov=0), dict(eye=(1, float("nan"), 0)), dict(target=(1, 2))])
def test_a_camera_that_makes_no_picture_is_refused(scene, kw):
    with pytest.raises(dg.SdfError):
        scene.with_camera(**kw)
