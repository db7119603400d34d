"""`sdflang render`, `compile`, `devices`, `cache` and the image files they write."""
from __future__ import annotations

import numpy as np
import pytest

from sdflang import image
from sdflang.cli import main

from conftest import ROOT

SCENE = ("camera(eye = (0, 1, 4)); light((-0.5, -1, -0.4)); render(width = 64, height = 36);"
         "param r = 0.8; color(0.9, 0.2, 0.1) sphere(r); plane((0, 1, 0), -1);")


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.sdf").write_text(SCENE)
    (tmp_path / "bad.sdf").write_text("sphere(-1);")
    return tmp_path


def run(capsys, *args):
    rc = main(list(args))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return rc, out, err


def test_render_png_with_default_name_and_size(work, capsys):
    rc, _, err = run(capsys, "render", "scene.sdf")
    assert rc == 0, err
    px, ch = image.read(work / "scene.png")
    assert px.shape == (36, 64, 3) and ch == ("R", "G", "B")
    assert px[18, 32, 0] > px[18, 32, 2]  # the red sphere in the middle
    rc, _, _ = run(capsys, "render", "scene.sdf", "-o", "big.jpg", "--width", "80", "--height", "40")
    assert rc == 0 and image.read(work / "big.jpg")[0].shape == (40, 80, 3)


@pytest.mark.parametrize("ext", ["png", "jpg", "tif"])
def test_8_and_16_bit_files_are_tagged_srgb(work, capsys, ext):
    import OpenImageIO as oiio

    assert run(capsys, "render", "scene.sdf", "-o", f"c.{ext}")[0] == 0
    data = (work / f"c.{ext}").read_bytes()
    if ext == "png":  # an sRGB chunk (OpenImageIO writes it by itself for 8-bit PNG)
        chunks, i = [], 8
        while i < len(data):
            chunks.append(data[i + 4:i + 8])
            i += 12 + int.from_bytes(data[i:i + 4], "big")
        assert b"sRGB" in chunks and chunks[-1] == b"IEND"
    inp = oiio.ImageInput.open(str(work / f"c.{ext}"))
    assert "srgb" in inp.spec().get_string_attribute("oiio:ColorSpace").lower()
    inp.close()


def test_render_exr_with_aovs(work, capsys):
    rc, _, err = run(capsys, "render", "scene.sdf", "-o", "out.exr", "--aov", "depth,normal,steps")
    assert rc == 0, err
    px, ch = image.read(work / "out.exr")
    c = {name: px[..., i] for i, name in enumerate(ch)}
    assert set(c) == {"R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z", "steps"}
    hit = c["A"] == 1
    assert hit.any() and (~hit).any() and set(np.unique(c["A"])) <= {0.0, 1.0}
    assert np.all(np.isinf(c["Z"][~hit])) and np.all(np.isfinite(c["Z"][hit]))
    n = np.sqrt(c["N.X"] ** 2 + c["N.Y"] ** 2 + c["N.Z"] ** 2)
    assert np.allclose(n[hit], 1, atol=1e-3) and np.all(n[~hit] == 0)
    assert c["steps"].max() >= 1
    # the sphere's front point: the eye at z = 4, radius 0.8, so t is about 3.2 near the centre
    assert 3.0 < c["Z"][17, 32] < 3.6


def test_render_metadata(work, capsys):
    assert run(capsys, "render", "scene.sdf", "-o", "m.exr", "--set", "r=0.5")[0] == 0
    import OpenImageIO as oiio

    spec = oiio.ImageInput.open(str(work / "m.exr")).spec()
    attrs = {a.name: a.value for a in spec.extra_attribs}
    assert len(attrs["sdflang:source_sha256"]) == 64
    assert "r=0.5" in attrs["sdflang:params"] and "width=64" in attrs["sdflang:settings"]
    assert attrs["sdflang:device"] and float(attrs["sdflang:render_seconds"]) > 0


@pytest.mark.parametrize("args, code", [
    (["render", "scene.sdf", "-o", "x.png", "--aov", "depth"], 2),
    (["render", "scene.sdf", "-o", "x.gif"], 2),
    (["render", "scene.sdf", "-o", "x.exr", "--aov", "colour"], 2),
    (["render", "scene.sdf", "-o", "no/dir/x.png"], 2),
    (["render", "scene.sdf", "-o", "x.png", "--set", "q=1"], 2),
    (["render", "bad.sdf", "-o", "x.png"], 1),
    (["render", "scene.sdf", "-o", "x.png", "--device", "no-such-device"], 2),
])
def test_render_errors_leave_the_old_file(work, capsys, args, code):
    target = work / args[args.index("-o") + 1] if "no/dir" not in args[3] else work / "x.png"
    if target.parent.exists():
        target.write_bytes(b"old")
    rc, _, err = run(capsys, *args)
    assert rc == code and err
    if target.parent.exists():
        assert target.read_bytes() == b"old"
    assert not [p for p in work.iterdir() if p.name.startswith(".x.")]


def test_python_backend_renders_the_same_picture(work, capsys):
    assert run(capsys, "render", "scene.sdf", "-o", "cl.exr")[0] == 0
    assert run(capsys, "render", "scene.sdf", "-o", "py.exr", "--backend", "python")[0] == 0
    a, b = image.read(work / "cl.exr")[0], image.read(work / "py.exr")[0]
    mse = np.mean((np.clip(a[..., :3], 0, 1) - np.clip(b[..., :3], 0, 1)) ** 2)
    assert 10 * np.log10(1 / max(mse, 1e-30)) >= 40


def test_aa_averages_subsamples(work, capsys):
    assert run(capsys, "render", "scene.sdf", "-o", "aa.exr", "--aa", "3")[0] == 0
    px, ch = image.read(work / "aa.exr")
    a = px[..., ch.index("A")]
    assert px.shape[:2] == (36, 64)
    assert np.any((a > 0) & (a < 1))  # partly covered silhouette pixels


def test_compile_writes_a_self_contained_file(work, capsys):
    rc, _, _ = run(capsys, "compile", "scene.sdf", "-o", "scene.cl")
    text = (work / "scene.cl").read_text()
    assert rc == 0 and "kernel void render" in text and "scene_dist" in text
    rc, out, _ = run(capsys, "compile", "scene.sdf")
    assert rc == 0 and out == text


def test_devices_and_cache(work, capsys, monkeypatch):
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(work / "cache"))
    rc, out, _ = run(capsys, "devices")
    assert rc == 0 and out.count("*") == 1
    rc, out, _ = run(capsys, "cache", "dir")
    assert rc == 0 and out.strip() == str(work / "cache")
    (work / "cache").mkdir()
    rc, out, _ = run(capsys, "cache", "clear")
    assert rc == 0 and not (work / "cache").exists()


def test_showcase_renders_from_the_readme_command(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(capsys, "render", str(ROOT / "examples" / "showcase.sdf"), "--width", "96",
                     "--height", "54", "--aa", "1")
    assert rc == 0, err
    assert (tmp_path / "showcase.png").exists()


def test_interrupted_render_writes_nothing(work, capsys, monkeypatch):
    from sdflang.opencl.scene_program import SceneProgram

    (work / "scene.png").write_bytes(b"old")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(SceneProgram, "render", interrupted)
    rc, _, err = run(capsys, "render", "scene.sdf")
    assert rc == 1 and "interrupted" in err
    assert (work / "scene.png").read_bytes() == b"old"
    assert [p.name for p in work.iterdir() if p.name.startswith(".")] == []


def test_progress_counts_pixels_after_each_launch(work):
    import sdflang
    from sdflang.opencl import runtime

    scene = sdflang.load(work / "scene.sdf")
    calls = []
    runtime.render(scene, 1000, 1200, scene.param_values(), scene.settings.render,
                   progress=lambda done, total: calls.append((done, total)))
    assert len(calls) >= 3 and {t for _, t in calls} == {1000 * 1200}
    done = [d for d, _ in calls]
    assert done == sorted(set(done)) and done[-1] == 1000 * 1200
    assert all(d % 1000 == 0 for d in done)  # whole rows


@pytest.mark.parametrize("view", ["normals", "depth", "steps", "material"])
def test_debug_views(work, capsys, view):
    from sdflang.render import render as do_render
    import sdflang

    rc, _, err = run(capsys, "render", "scene.sdf", "-o", f"{view}.png", "--view", view)
    assert rc == 0, err
    px, _ = image.read(work / f"{view}.png")
    assert np.all(np.isfinite(px)) and px.std() > 0.01
    scene = sdflang.load(work / "scene.sdf")
    a = do_render(scene, backend="opencl", view=view).rgba
    b = do_render(scene, backend="python", view=view).rgba
    assert np.all(np.isfinite(a)) and np.all(np.isfinite(b))
    hit = (a[..., 3] == 1) & (b[..., 3] == 1)
    tol = 0.02 if view == "steps" else 1e-3
    assert np.mean(np.abs(a - b)[hit][:, :3] > tol) < 0.02
