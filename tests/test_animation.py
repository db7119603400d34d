"""Animations (sdflang/animation.py, `sdflang render --frames N --animate NAME=FROM..TO`): the
plan of each frame's values, the names of the frame files, frame k the same file as a single
`render --set` at its value, videos readable by an independent reader (PyAV, Pillow), usage
errors, an interrupted job leaving nothing, and the switch from the tape to the compiled
engine."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import sdflang
from sdflang import animation, diagnostics as dg
from sdflang.animation import Output, plan

from cli_helpers import cli

# a turntable: the camera's eye goes round with `angle`; `shift` (a vector) moves the box
SCENE = """\
param angle = 0 in 0 .. 360;
param shift = (0, 0, 0) in -1 .. 1;
param r = 0.6;
camera(eye = (4 * sin(angle), 1.5, 4 * cos(angle)), target = (0, 0, 0));
render(width = 32, height = 18);
color(0.9, 0.3, 0.2) sphere(r);
translate(shift) translate(1, 0, 0) color(0.2, 0.5, 0.9) box(0.5);
plane((0, 1, 0), -1);
"""


@pytest.fixture(scope="module")
def scene():
    return sdflang.load(SCENE)


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "turn.sdf").write_text(SCENE)
    return tmp_path


def _chunks(path: Path) -> list:
    """A PNG's chunks (type, data) but the one tEXt that differs from run to run."""
    data, i, out = path.read_bytes(), 8, []
    while i < len(data):
        n = int.from_bytes(data[i:i + 4], "big")
        kind, body = data[i + 4:i + 8], data[i + 8:i + 8 + n]
        if not (kind == b"tEXt" and body.startswith(b"sdflang:render_seconds\0")):
            out.append((kind, body))
        i += 12 + n
    return out


# ---------------------------------------------------------------------- the plan
def test_the_plan_is_inclusive_linear_or_eased(scene):
    assert plan(scene, 5, ["angle=0..360"]) == [{"angle": a} for a in (0, 90, 180, 270, 360)]
    assert [v["angle"] for v in plan(scene, 5, {"angle": (0, 360)}, ease=True)] == \
        [0.0, 56.25, 180.0, 303.75, 360.0]  # 360 * (3t² - 2t³)
    assert plan(scene, 1, ["angle=10..20"]) == [{"angle": 10.0}]
    # the ends are FROM and TO exactly, whatever the rounding between them
    vals = [v["angle"] for v in plan(scene, 7, ["angle=0.1..0.7"])]
    assert vals[0] == 0.1 and vals[-1] == 0.7 and vals == sorted(vals)
    # vectors, either spelling; other params kept as --set gives them
    p = plan(scene, 3, ["shift=(0,0,0)..(1,-1,0.5)"], params={"r": 0.4})
    assert p == [{"r": 0.4, "shift": (0.0, 0.0, 0.0)}, {"r": 0.4, "shift": (0.5, -0.5, 0.25)},
                 {"r": 0.4, "shift": (1.0, -1.0, 0.5)}]
    assert plan(scene, 3, ["shift=0,0,0..1,-1,.5"]) == plan(scene, 3, {"shift": ((0, 0, 0),
                                                                                (1, -1, .5))})
    assert animation.parse_animate("angle = -1.5e1 .. +3.") == ("angle", (-15.0,), (3.0,))
    assert animation.value_text((0.1, 2.0)) == "0.1,2.0"


@pytest.mark.parametrize("item, words", [
    ("angle", "takes NAME=FROM..TO"),
    ("angle=", "is not FROM..TO"),
    ("=0..1", "takes NAME=FROM..TO"),
    ("angle=0..", "is not FROM..TO of numbers"),
    ("angle=a..b", "is not FROM..TO of numbers"),
    ("angle=0..inf", "finite numbers"),
    ("angle=1_0..20", "is not FROM..TO of numbers"),
    ("angle=1...5", "can be read more than one way"),
    ("shift=0,0..1,1,1", "FROM has 2 numbers and TO 3"),
    ("angel=0..1", "no param `angel`"),
    ("angle=0..361", "TO = 361 is outside the param's range 0 .. 360"),
    ("angle=-1..0", "FROM = -1 is outside"),
    ("shift=0..1", "is a vector of 3 numbers"),
    ("angle=1,2..3,4", "is a number"),
    ("shift=0,0,0..2,0,0", "TO = 2,0,0 is outside"),
])
def test_bad_animations_are_usage_errors_naming_the_option(scene, item, words):
    with pytest.raises(dg.SdfError) as e:
        plan(scene, 4, [item])
    d = e.value.diagnostics[0]
    assert isinstance(d, dg.UsageErr) and words in d.message, d.message
    assert "--animate" in d.message or "--animate" in str(d.help)
    if item == "angel=0..1":
        assert d.help == "did you mean `angle`?"


def test_other_plan_errors(scene):
    for args, words in [(([], ), "at least one --animate"),
                        ((["angle=0..1", "angle=1..2"],), "given twice"),
                        ((["r=0.5..1"],), None)]:
        if words is None:
            assert plan(scene, 2, *args)[1] == {"r": 1.0}  # an unbounded param: any ends
            continue
        with pytest.raises(dg.SdfError, match=words):
            plan(scene, 3, *args)
    with pytest.raises(dg.SdfError, match="also given a value by --set"):
        plan(scene, 3, ["angle=0..1"], params={"angle": 3})
    with pytest.raises(dg.SdfError, match="--frames takes a whole number"):
        plan(scene, 0, ["angle=0..1"])
    # a value that breaks a scene check at some frame: said of that frame, before any render
    with pytest.raises(dg.SdfError, match=r"at frame 2 \(r=-0.1\)"):
        plan(scene, 3, ["r=0.5..-0.1"])


# ---------------------------------------------------------------------- names
def test_frame_file_names():
    names = lambda out, n: [p.name for p in Output.of(out, n, "turn.sdf").names()]  # noqa: E731
    assert names(None, 3) == ["turn_0000.png", "turn_0001.png", "turn_0002.png"]
    assert names("out.png", 2) == ["out_0000.png", "out_0001.png"]
    assert names("a_##_b.exr", 2) == ["a_00_b.exr", "a_01_b.exr"]
    assert names("f#.png", 10)[-1] == "f9.png"
    assert names("big.png", 12001)[-1] == "big_12000.png"  # enough digits for N
    assert names("movie.mp4", 9) == ["movie.mp4"]
    for out, words in [("f#.png", "1 #s hold frame numbers up to 9, and 11 frames need 2"),
                       ("a#b#.png", "one run of #s"), ("x.bmp", "the extension picks"),
                       ("v#.gif", "a video is one file"), ("nodir/x.png", "does not exist")]:
        with pytest.raises(dg.SdfError, match=words):
            Output.of(out, 11)
    with pytest.raises(dg.SdfError, match="--aov needs EXR frames"):
        Output.of("v.mp4", 3, aovs=("depth",))


def test_cli_writes_frames_named_as_asked(work, capsys):
    rc, _, err = cli(capsys, "render", "turn.sdf", "--frames", "3", "--animate", "angle=0..240",
                     "--engine", "compiled")
    assert rc == 0, err
    assert sorted(os.listdir(work)) == ["turn.sdf", "turn_0000.png", "turn_0001.png",
                                        "turn_0002.png"]
    assert "turn_0000.png … turn_0002.png: 3 frames 32x18, on the compiled engine" in err
    rc, _, err = cli(capsys, "render", "turn.sdf", "--frames", "2", "--animate", "angle=0..90",
                     "--engine", "compiled", "-o", "sub_##.png", "--width", "16", "-q")
    assert rc == 0 and err == ""
    assert (work / "sub_01.png").exists() and not (work / "sub_02.png").exists()
    from sdflang import image
    assert image.read(work / "sub_01.png")[0].shape == (9, 16, 3)


# ---------------------------------------------------------------------- frames
def test_frame_k_is_the_file_render_set_writes(work, capsys):
    rc, _, err = cli(capsys, "render", "turn.sdf", "--frames", "4", "--animate", "angle=0..300",
                     "--animate", "shift=(0,0,0)..(0,0.6,-0.3)", "--ease", "-o", "f.png",
                     "--engine", "compiled")
    assert rc == 0, err
    vals = plan(sdflang.load(SCENE), 4, ["angle=0..300", "shift=(0,0,0)..(0,0.6,-0.3)"],
                ease=True)
    for k in (1, 3):
        sets = [a for n, v in vals[k].items() for a in ("--set", f"{n}={animation.value_text(v)}")]
        rc, _, err = cli(capsys, "render", "turn.sdf", *sets, "-o", f"one{k}.png",
                         "--engine", "compiled")
        assert rc == 0, err
        # the same file byte for byte but the render_seconds of its metadata
        assert _chunks(work / f"f_{k:04d}.png") == _chunks(work / f"one{k}.png")
    # the camera moved: the frames differ
    assert _chunks(work / "f_0000.png") != _chunks(work / "f_0003.png")


def test_the_tape_and_compiled_frames_agree(scene, device):
    kw = dict(frames=3, animate={"angle": (0, 200)}, width=32, height=18)
    tape = list(scene.render_frames(engine="tape", **kw))
    comp = list(scene.render_frames(engine="compiled", **kw))
    assert [f.engine for f in tape] == ["tape"] * 3 and [f.engine for f in comp] == ["compiled"] * 3
    assert [f.index for f in comp] == [0, 1, 2] and comp[2].params == {"angle": 200.0}
    for a, b in zip(tape, comp):
        assert a.rgba.shape == (18, 32, 4) and np.abs(a.rgba - b.rgba).max() < 0.02
    assert not np.array_equal(comp[0].rgba, comp[1].rgba)
    oracle = list(scene.render_frames(2, ["angle=0..90"], width=8, height=5, backend="python"))
    assert [f.engine for f in oracle] == ["", ""] and oracle[1].rgba.shape == (5, 8, 4)
    assert animation.engines_summary([f.engine for f in oracle]) == "on the oracle"
    with pytest.raises(dg.SdfError, match="no param `nope`"):
        scene.render_frames(3, {"nope": (0, 1)})  # at the call, before any frame
    with pytest.raises(dg.SdfError, match="did you mean `fog`"):
        scene.render_frames(3, {"angle": (0, 1)}, fogg=0.1)
    normals = next(scene.render_frames(1, ["angle=0..1"], width=8, height=5, aa=2,
                                       view="normals", engine="compiled"))
    assert normals.display and normals.rgba.shape == (5, 8, 4)


def test_render_frames_starts_on_the_tape_and_switches_to_compiled(device, monkeypatch):
    from sdflang.live import Engines

    s = sdflang.load(SCENE + "\n// a program of its own\ntranslate(0, 1, 0) sphere(0.2);")
    # as on a machine that has not built it (a warm cache would start compiled)
    monkeypatch.setattr(Engines, "_built_already", lambda self: False)
    e = Engines(s)
    frames = animation.render_frames(s, 4, {"angle": (0, 90)}, width=16, height=9, engines=e)
    first = next(frames)  # a generator: the first frame before the build is done
    assert first.engine == "tape" and first.index == 0
    assert e.wait_compiled(120), e.build_error
    rest = list(frames)
    assert [f.engine for f in rest] == ["compiled"] * 3
    used = [first.engine] + [f.engine for f in rest]
    assert animation.engines_summary(used) == "1 on the tape then compiled"
    assert animation.engines_summary(["compiled"] * 2) == "on the compiled engine"


# ---------------------------------------------------------------------- videos
def test_videos_and_animated_images_are_readable(work, capsys):
    import av
    from PIL import Image

    common = ["render", "turn.sdf", "--frames", "5", "--animate", "angle=0..288", "--engine",
              "compiled", "--fps", "10"]
    for ext in ("mp4", "gif", "webp"):
        rc, _, err = cli(capsys, *common, "-o", f"t.{ext}")
        assert rc == 0, err
        assert f"t.{ext}: 5 frames 32x18" in err
    with av.open(str(work / "t.mp4")) as c:
        st = c.streams.video[0]
        got = list(c.decode(st))
        assert len(got) == 5 and (got[0].width, got[0].height) == (32, 18)
        assert st.codec_context.name == "h264" and got[0].format.name == "yuv420p"
        assert abs(float(st.average_rate) - 10) < 1e-6
    with av.open(str(work / "t.gif")) as c:
        assert sum(1 for _ in c.decode(video=0)) == 5
    with Image.open(work / "t.gif") as im:
        assert im.n_frames == 5 and im.size == (32, 18) and im.info["loop"] == 0
        assert im.info["duration"] == 100
    # the WebP is lossless: its frames are the PNG frames' pixels
    rc, _, err = cli(capsys, *common, "-o", "p_#.png")
    assert rc == 0, err
    with Image.open(work / "t.webp") as im:
        assert im.n_frames == 5 and im.size == (32, 18)
        for k in range(5):
            im.seek(k)
            png = np.asarray(Image.open(work / f"p_{k}.png").convert("RGB"))
            assert np.array_equal(np.asarray(im.convert("RGB")), png)
    # an odd size makes no mp4
    rc, _, err = cli(capsys, *common, "-o", "odd.mp4", "--width", "33", "--height", "18")
    assert rc == 2 and "an .mp4 needs an even width and height, not 33x18" in err
    assert not (work / "odd.mp4").exists()


# ---------------------------------------------------------------------- errors, interrupts
@pytest.mark.parametrize("args, words", [
    (["--animate", "angle=0..1"], "--animate needs --frames N"),
    (["--frames", "3"], "--frames needs --animate"),
    (["--ease"], "--ease belongs to an animation"),
    (["--fps", "12"], "--fps belongs to an animation"),
    (["-o", "x.gif"], "a video needs --frames N"),
    (["--frames", "3", "--animate", "angle=0..400"], "outside the param's range"),
    (["--frames", "3", "--animate", "angle=0-1"], "is not FROM..TO"),
    (["--frames", "3", "--animate", "nope=0..1"], "no param `nope`"),
    (["--frames", "3", "--animate", "angle=0..1", "--set", "angle=2"], "also given a value"),
    (["--frames", "0", "--animate", "angle=0..1"], "--frames"),
    (["--frames", "2", "--animate", "angle=0..1", "--fps", "0"], "--fps"),
    (["--frames", "2", "--animate", "angle=0..1", "-o", "x_#.png", "--frames", "11"],
     "1 #s hold"),
])
def test_cli_usage_errors(work, capsys, args, words):
    rc, _, err = cli(capsys, "render", "turn.sdf", *args)
    assert rc == 2 and words in err, err
    assert os.listdir(work) == ["turn.sdf"]


@pytest.mark.parametrize("out", ["i.png", "i.gif"])
def test_an_interrupted_job_leaves_none_of_its_files(work, capsys, monkeypatch, out):
    real = animation.Output._frame_file
    real_8bit = animation.to_8bit
    seen = []

    def stop_at_third(*a):
        seen.append(1)
        if len(seen) == 3:
            raise KeyboardInterrupt
        return (real if out.endswith(".png") else real_8bit)(*a)

    if out.endswith(".png"):
        monkeypatch.setattr(animation.Output, "_frame_file", stop_at_third)
    else:
        monkeypatch.setattr(animation, "to_8bit", stop_at_third)
    rc, _, err = cli(capsys, "render", "turn.sdf", "--frames", "5", "--animate", "angle=0..90",
                     "--engine", "compiled", "-o", out)
    assert rc == 1 and "interrupted" in err and len(seen) == 3
    assert os.listdir(work) == ["turn.sdf"]  # no frame, no staging directory, no temp file


def test_a_stale_staging_directory_is_swept(work, capsys):
    stale = work / ".s_0000.png.999999999.abcdefgh.frames"  # a writer long gone
    stale.mkdir()
    (stale / "s_0000.png").write_bytes(b"x")
    rc, _, err = cli(capsys, "render", "turn.sdf", "--frames", "2", "--animate", "angle=0..90",
                     "--engine", "compiled", "-o", "s.png")
    assert rc == 0, err
    assert sorted(os.listdir(work)) == ["s_0000.png", "s_0001.png", "turn.sdf"]


def test_write_frames_takes_index_rgba_pairs_in_any_order(work):
    rgba = [np.full((4, 6, 4), k / 4, np.float32) for k in range(3)]
    paths = animation.write_frames(((k, rgba[k]) for k in (2, 0, 1)), "w.png", 3)
    assert [p.name for p in paths] == ["w_0000.png", "w_0001.png", "w_0002.png"]
    animation.write_frames(((k, rgba[k]) for k in (1, 2, 0)), "w.webp", 3)
    from PIL import Image
    with Image.open("w.webp") as im:
        im.seek(2)
        assert np.array_equal(np.asarray(im.convert("RGB")), animation.to_8bit(rgba[2]))
    with pytest.raises(ValueError, match="never given"):
        animation.write_frames(iter([(0, rgba[0])]), "v.png", 2)
    with pytest.raises(ValueError, match="not one of"):
        animation.write_frames(iter([(0, rgba[0]), (0, rgba[0])]), "v.png", 2)
    assert not list(work.glob("v*")) and not list(work.glob(".v*"))


def test_the_progress_line_counts_frames(work, capsys, monkeypatch):
    from sdflang import console

    monkeypatch.setattr(console, "_isatty", lambda stream: True)  # stderr as a terminal
    rc, _, err = cli(capsys, "render", "turn.sdf", "--frames", "3", "--animate", "angle=0..90",
                     "--engine", "compiled", "-o", "p.png")
    assert rc == 0, err
    assert "\rframe 1/3 (compiled), " in err and "\rframe 3/3 (compiled), " in err
    assert err.rstrip().endswith("frames/s)") and "3 frames 32x18, on the compiled engine" in err


def test_ctrl_c_mid_job_leaves_no_files(work):
    """A real SIGINT to `sdflang render --frames` while its frames are being staged."""
    import signal
    import subprocess
    import sys
    import time

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    p = subprocess.Popen([sys.executable, "-m", "sdflang", "render", "turn.sdf", "--frames",
                          "400", "--animate", "angle=0..360", "--engine", "compiled",
                          "-o", "c.png"], cwd=work, env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and p.poll() is None:
            staging = list(work.glob(".c_0000.png.*.frames"))
            if staging and len(os.listdir(staging[0])) >= 2:
                break
            time.sleep(0.02)
        assert p.poll() is None, p.communicate()[1]
        p.send_signal(signal.SIGINT)
        err = p.communicate(timeout=60)[1]
    finally:
        p.kill()
    assert p.returncode == 1 and "interrupted" in err, err
    assert os.listdir(work) == ["turn.sdf"]
