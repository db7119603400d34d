"""Frames, bands and a mesh's evaluations on Dask (sdflang/cluster.py): the same bytes as a
serial run on the same engine, a killed worker's work done elsewhere, a bad scheduler a usage
error. One local cluster of 2 worker processes on the loopback interface for the module; the
command line's runs reach it through --scheduler."""
from __future__ import annotations

import os
import signal
import socket
import struct
import sys
import time

import numpy as np
import pytest

pytest.importorskip("distributed")

import sdflang  # noqa: E402
from sdflang import cluster, image  # noqa: E402
from sdflang.render import render  # noqa: E402

from cli_helpers import cli  # noqa: E402

LIB = "def blob(r) = smooth_union(0.3) { sphere(r); translate(1.2, 0, 0) box(0.5); };\n"
SCENE = """import "lib/shapes.sdf";
param r = 1 in 0.5 .. 2;
camera(eye = (0, 2, 6), target = (0, 0, 0));
color(0.9, 0.4, 0.2) blob(r);
translate(0, 1, 0) torus(1, 0.15);
"""
BOUNDS = "-2,-1,-2,3,1.5,2"


@pytest.fixture(scope="module")
def scene_path(tmp_path_factory):
    d = tmp_path_factory.mktemp("cluster")
    (d / "lib").mkdir()
    (d / "lib" / "shapes.sdf").write_text(LIB)
    (d / "scene.sdf").write_text(SCENE)
    return d / "scene.sdf"


@pytest.fixture(scope="module")
def scene(scene_path):
    return sdflang.load(scene_path)


@pytest.fixture(scope="module")
def dask(device):
    with cluster.Cluster(workers=2) as c:
        yield c


def _address(c) -> str:
    return c.client.scheduler.address


def _chunks(path) -> list:
    """A PNG's chunks but the render time (tEXt sdflang:render_seconds): the rest is the
    same bytes for the same picture, settings and params."""
    data, out, i = path.read_bytes(), [], 8
    while i < len(data):
        n, kind = struct.unpack(">I4s", data[i:i + 8])
        body = data[i + 8:i + 8 + n]
        if not (kind == b"tEXt" and body.startswith(b"sdflang:render_seconds\0")):
            out.append((kind, body))
        i += 12 + n
    return out


def test_the_bundle_carries_the_scene_and_its_imports(scene):
    b = cluster.bundle_of(scene)
    assert b["main"] == "scene.sdf" and set(b["files"]) == {"scene.sdf", "lib/shapes.sdf"}
    cluster._SCENES.pop(b["digest"], None)
    loaded = cluster.scene_of(b)  # what a worker does: written elsewhere, loaded, removed
    assert loaded.source.text == scene.source.text and loaded.params.keys() == {"r"}
    assert not any(p.exists() for p in loaded.files)  # its private folder is gone


def test_a_scene_given_as_text_finds_its_imports_in_the_working_directory(scene, monkeypatch):
    monkeypatch.chdir(scene.files[0].parent)
    b = cluster.bundle_of(sdflang.load(SCENE))
    assert set(b["files"]) == {".sdflang-scene.sdf", "lib/shapes.sdf"}
    assert cluster.scene_of(b).source.name == "<input>"


def test_an_absolute_import_cannot_travel(tmp_path):
    (tmp_path / "lib.sdf").write_text("let k = 1;\n")
    (tmp_path / "s.sdf").write_text(f'import "{tmp_path / "lib.sdf"}";\nsphere(k);\n')
    with pytest.raises(cluster.ClusterError, match="absolute path"):
        cluster.bundle_of(sdflang.load(tmp_path / "s.sdf"))


def test_frames_on_the_cluster_are_the_serial_frames(dask, scene, tmp_path):
    values = [{"r": 0.6 + 0.2 * k} for k in range(4)]
    # the serial frames first: the workers then find the program PoCL built in its cache
    refs = [render(scene, width=64, height=36, params=v, engine="compiled") for v in values]
    frames = cluster.render_frames(dask, scene, values, width=64, height=36)
    for k, (ref, f) in enumerate(zip(refs, frames)):
        assert f.engine == "compiled" and np.array_equal(f.rgba, ref.rgba), k
        image.write(tmp_path / f"c{k}.png", f.rgba)
        image.write(tmp_path / f"s{k}.png", ref.rgba)
        assert (tmp_path / f"c{k}.png").read_bytes() == (tmp_path / f"s{k}.png").read_bytes()


def test_an_animation_on_the_cluster_is_the_serial_animation(dask, scene_path, tmp_path,
                                                             capsys):
    anim = ["--frames", 5, "--animate", "r=0.6..1.4", "--width", 64, "--height", 36]
    rc, _, err = cli(capsys, "render", scene_path, *anim, "--engine", "compiled", "-o",
                     tmp_path / "s_####.png")
    assert rc == 0, err
    rc, _, err = cli(capsys, "render", scene_path, *anim, "--scheduler", _address(dask),
                     "-o", tmp_path / "c_####.png")
    assert rc == 0, err
    for k in range(5):
        assert _chunks(tmp_path / f"c_{k:04d}.png") == _chunks(tmp_path / f"s_{k:04d}.png")
    rc, _, err = cli(capsys, "render", scene_path, *anim, "--scheduler", _address(dask),
                     "-o", tmp_path / "c.gif")
    assert rc == 0, err
    rc, _, err = cli(capsys, "render", scene_path, *anim, "--engine", "compiled", "-o",
                     tmp_path / "s.gif")
    assert rc == 0, err
    assert (tmp_path / "c.gif").read_bytes() == (tmp_path / "s.gif").read_bytes()


def test_the_bands_of_one_frame_make_the_serial_frame(dask, scene_path, tmp_path, capsys):
    on, serial = tmp_path / "bands.png", tmp_path / "serial.png"
    rc, _, err = cli(capsys, "render", scene_path, "--width", 256, "--height", 144, "--aa", 2,
                     "--set", "r=0.8", "--engine", "compiled", "-o", serial)
    assert rc == 0, err
    rc, _, err = cli(capsys, "render", scene_path, "--width", 256, "--height", 144, "--aa", 2,
                     "--set", "r=0.8", "--scheduler", _address(dask), "-o", on)
    assert rc == 0, err
    assert _chunks(on) == _chunks(serial)
    assert len(cluster.bands(144, 256, 2, 2)) >= 4  # it was cut (into whole packets' rows)
    assert all((y1 - y0) % cluster.BAND_ROWS == 0 for y0, y1 in cluster.bands(144, 256, 2, 2))


def test_a_mesh_on_the_cluster_is_the_serial_mesh(dask, scene, scene_path, tmp_path, capsys):
    on, serial = tmp_path / "on.stl", tmp_path / "serial.stl"
    rc, _, err = cli(capsys, "mesh", scene_path, "--bounds", BOUNDS, "--resolution", 64,
                     "--engine", "compiled", "-o", serial)
    assert rc == 0, err
    rc, _, err = cli(capsys, "mesh", scene_path, "--bounds", BOUNDS, "--resolution", 64,
                     "--scheduler", _address(dask), "-o", on)
    assert rc == 0, err
    assert on.read_bytes() == serial.read_bytes()
    # the bricks' lattice went to the workers (the small calls stayed here)
    from sdflang.geometry.job import job_lattice, parse_bounds
    from sdflang.geometry.mesh import mesh

    field = cluster.ClusterField(dask, scene, scene.param_values())
    mesh(field, job_lattice(scene, parse_bounds(BOUNDS, 3), resolution=64))
    assert field.remote_calls >= 1


def test_a_bad_scheduler_is_a_usage_error_at_once(scene_path, tmp_path, capsys):
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.perf_counter()
    rc, _, err = cli(capsys, "render", scene_path, "--scheduler", f"tcp://127.0.0.1:{port}",
                     "-o", tmp_path / "x.png")
    assert rc == 2 and "cannot reach the Dask scheduler" in err
    assert time.perf_counter() - start < 5
    rc, _, err = cli(capsys, "mesh", scene_path, "--bounds", BOUNDS, "--scheduler", "nonsense::", "-o",
                     tmp_path / "x.stl")
    assert rc == 2 and "cannot reach the Dask scheduler" in err
    rc, _, err = cli(capsys, "render", scene_path, "--workers", 2, "--scheduler", "x:1")
    assert rc == 2 and "not both" in err
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.stl").exists()


def test_without_dask_the_options_say_what_to_install(scene_path, tmp_path, capsys,
                                                      monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed fails
    rc, _, err = cli(capsys, "render", scene_path, "--workers", 2, "-o", tmp_path / "x.png")
    assert rc == 2 and "pip install 'sdflang[cluster]'" in err


def test_a_killed_worker_leaves_the_job_complete_and_identical(dask, scene):
    values = [{"r": 0.5 + 0.05 * k} for k in range(24)]
    pids = dask.client.run(os.getpid)
    killed = []

    def progress(done, total):
        if not killed:  # a frame is back: a worker rendering one is killed, the job goes on
            busy = [w for w, tasks in dask.client.processing().items() if tasks]
            if busy:
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append((busy[0], done, total))

    frames = cluster.render_frames(dask, scene, values, width=128, height=72, aa=2,
                                   progress=progress)
    victim, done, total = killed[0]
    assert done < total  # killed mid-job, with a frame of its own to render
    dask.client.wait_for_workers(2, timeout=60)  # its nanny started another in its place
    assert pids[victim] not in dask.client.run(os.getpid).values()
    assert len(frames) == len(values)
    for v, f in zip(values, frames):
        ref = render(scene, width=128, height=72, aa=2, params=v, engine="compiled")
        assert np.array_equal(f.rgba, ref.rgba)


def test_an_interrupted_job_leaves_no_output_and_no_work(dask, scene_path, tmp_path, capsys,
                                                         monkeypatch):
    made = []
    real = cluster._rendered

    def interrupted(*args, **kw):  # Ctrl-C once the second frame is back
        made.append(1)
        if len(made) == 2:
            raise KeyboardInterrupt
        return real(*args, **kw)

    monkeypatch.setattr(cluster, "_rendered", interrupted)
    rc, _, err = cli(capsys, "render", scene_path, "--frames", 12, "--animate", "r=0.6..1.4",
                     "--width", 64, "--height", 36, "--scheduler", _address(dask),
                     "-o", tmp_path / "f_####.png")
    assert rc == 1 and "interrupted" in err
    assert list(tmp_path.iterdir()) == []
    deadline = time.monotonic() + 10  # the frames not yet rendered were cancelled
    while any(dask.client.processing().values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(dask.client.processing().values())


def test_a_workers_diagnostic_reaches_the_client_whole(dask, scene):
    from sdflang import diagnostics as dg

    bundle = cluster.bundle_of(scene)  # a value the client's own checks would have stopped
    f = dask.client.submit(cluster.render_task, bundle, {"r": 9.0}, {"width": 8}, "compiled",
                           None, None, False, "beauty")
    with pytest.raises(dg.SdfError) as e:
        f.result()
    assert isinstance(e.value.diagnostics[0], dg.UsageErr)
    assert "outside its range" in str(e.value)


def test_ctrl_c_on_the_terminal_stops_a_local_cluster_job_cleanly(scene_path, tmp_path):
    """A real SIGINT to the process group (as a terminal's Ctrl-C: the local workers get it
    too) while frames are being staged: no output, no traceback, no process left."""
    import subprocess
    from pathlib import Path

    work = tmp_path / "out"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    args = ["render", scene_path, "--frames", 400, "--animate", "r=0.5..2", "--width", 160,
            "--height", 90, "--workers", 2, "-o", "f.png"]
    p = subprocess.Popen([sys.executable, "-m", "sdflang", *map(str, args)], cwd=work, env=env,
                         stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and p.poll() is None:
            staging = list(work.glob(".f_0000.png.*.frames"))
            if staging and len(os.listdir(staging[0])) >= 2:
                break
            time.sleep(0.02)
        assert p.poll() is None, p.communicate()[1]
        os.killpg(p.pid, signal.SIGINT)
        err = p.communicate(timeout=60)[1]
    finally:
        p.kill()
    assert p.returncode == 1 and "interrupted" in err and "Traceback" not in err, err
    assert os.listdir(work) == []
    deadline = time.monotonic() + 10  # the workers went with it
    while time.monotonic() < deadline:
        try:
            os.killpg(p.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        pytest.fail("a process of the job's group is still running")
