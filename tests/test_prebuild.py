"""The background build of a scene's compiled program after a render on the tape
(sdflang/opencl/prebuild.py): started once, detached, and used by the next render."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

import sdflang
from sdflang.cli import main
from sdflang.opencl import prebuild, program

from conftest import ROOT

SCENE = ("camera(eye = (0, 1, 4)); render(width = 48, height = 27);"
         "color(0.9, 0.2, 0.1) sphere(0.8); plane((0, 1, 0), -1);")


@pytest.fixture
def fresh(tmp_path, monkeypatch, device):
    """A machine that has built nothing: an empty cache, background builds on."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(prebuild.ENV, "1")
    (tmp_path / "scene.sdf").write_text(SCENE)
    return tmp_path


@pytest.fixture
def work(fresh):
    """A machine whose interpreter is built (so a new scene renders on the tape)."""
    program.mark_built(program.tape_program(3)[1])
    return fresh


def _compiled_marker(work):
    scene = sdflang.load(work / "scene.sdf")
    return work / "cache" / "compiled" / program.compiled_source(scene)[1][:40]


@pytest.fixture(autouse=True)
def niced(monkeypatch):
    """The niceness increments prebuild.main asks for (not applied: main runs in the test's
    own process here, which would stay niced for every later test of its pytest worker)."""
    seen = []
    monkeypatch.setattr(prebuild.os, "nice", lambda inc: seen.append(inc) or 0)
    return seen


@pytest.fixture
def spawned(monkeypatch):
    """The commands the command line starts in the background (not run)."""
    seen = []
    monkeypatch.setattr(prebuild.subprocess, "Popen", lambda cmd, **kw: seen.append((cmd, kw)))
    return seen


def _render(capsys, *extra):
    rc = main(["render", "scene.sdf", "-o", "out.png", *extra])
    err = capsys.readouterr().err
    assert rc == 0, err
    return err


def test_a_render_on_the_tape_starts_one_detached_build(work, capsys, spawned, niced):
    assert "tape engine" in _render(capsys)
    assert len(spawned) == 1
    cmd, kw = spawned[0]
    assert cmd[:3] == [sys.executable, "-m", "sdflang.opencl.prebuild"]
    assert cmd[3] == str(work / "scene.sdf") and kw["start_new_session"]
    _render(capsys)  # its lock says it is running: no second one
    assert len(spawned) == 1
    # what the background process does: build, mark, drop the lock
    assert prebuild.main(cmd[3:]) == 0
    assert niced == [10]  # the background process gives way to the user's own work
    assert not list((work / "cache" / "compiled").glob("*.building"))
    assert "compiled engine" in _render(capsys)  # the next render uses it
    assert len(spawned) == 1


def test_no_build_when_asked_for_an_engine_or_turned_off(work, capsys, spawned, monkeypatch):
    _render(capsys, "--engine", "tape")
    monkeypatch.setenv(prebuild.ENV, "0")
    _render(capsys)
    assert spawned == []


def test_a_changed_file_is_not_built_for_the_old_program(work, capsys, spawned):
    _render(capsys)
    cmd, _ = spawned[0]
    (work / "scene.sdf").write_text(SCENE.replace("0.8", "0.7"))
    assert prebuild.main(cmd[3:]) == 1
    assert not list((work / "cache" / "compiled").glob("*.building"))  # no lock left
    (work / "scene.sdf").write_text(SCENE)
    assert not _compiled_marker(work).exists()  # and the old program was not built


def test_a_stale_lock_does_not_stop_builds_for_ever(work, capsys, spawned):
    _render(capsys)
    (lock,) = (work / "cache" / "compiled").glob("*.building")
    old = time.time() - prebuild.STALE_S - 1
    os.utime(lock, (old, old))
    _render(capsys)
    assert len(spawned) == 2


def test_the_background_process_really_builds_it(work, capsys):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    _render(capsys)  # a real detached process this time
    marker_dir = work / "cache" / "compiled"
    for _ in range(600):
        if _compiled_marker(work).exists() and not list(marker_dir.glob("*.building")):
            break
        time.sleep(0.1)
    assert _compiled_marker(work).exists() and not list(marker_dir.glob("*.building"))
    out = subprocess.run([sys.executable, "-m", "sdflang", "render", "scene.sdf", "-o", "b.png"],
                         env=env, capture_output=True, text=True, check=True)
    assert "compiled engine" in out.stderr


def test_a_machines_first_render_compiles_and_then_builds_the_interpreter(fresh, capsys,
                                                                          spawned):
    (fresh / "scene.sdf").write_text(SCENE.replace("0.8", "0.81"))  # built by no earlier test
    err = _render(capsys)
    assert "compiled engine" in err
    assert "compiling the scene for this machine" in err  # said before the build starts
    (cmd, kw), = spawned
    assert cmd[3:5] == ["--interpreter", "3"] and kw["cwd"] == "/"
    assert kw["stdout"] is subprocess.DEVNULL and kw["stderr"] is subprocess.DEVNULL
    assert prebuild.main(cmd[3:]) == 0  # what the background process does
    assert program.tape_is_built(3)
    other = fresh / "other.sdf"
    other.write_text(SCENE.replace("0.8", "0.6"))
    rc = main(["render", "other.sdf", "-o", "other.png"])
    err = capsys.readouterr().err
    assert rc == 0 and "tape engine" in err  # a new scene starts at once on the interpreter
    assert "building" not in err and "compiling" not in err


def test_no_background_build_under_ci_unless_asked(fresh, capsys, spawned, monkeypatch):
    monkeypatch.delenv(prebuild.ENV)
    monkeypatch.setenv("CI", "true")
    _render(capsys)
    assert spawned == []
    monkeypatch.setenv(prebuild.ENV, "1")
    _render(capsys, "--width", "40")
    assert len(spawned) == 1
