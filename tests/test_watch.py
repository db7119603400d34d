"""`sdflang watch` (sdflang/watch.py, sdflang/cli_watch.py): one render per save, of the scene
or of an import; a broken edit's diagnostics with the last image kept; a deleted scene waited
for; Ctrl-C ends with status 0. The command runs as a real process (signals, the watcher);
the file-set logic is tested in-process."""
from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from sdflang.watch import Watch, fingerprint

ROOT = Path(__file__).resolve().parent.parent

PART = "def blob() { sphere(0.6); }\n"
SCENE = """import "part.sdf";
camera(eye = (0, 2, 6), target = (0, 0, 0));
sphere(1);
translate(1.2, 0, 0) blob();
"""
RENDERED = re.compile(r"^scene\.png: 48x27, [\d.]+ s on .+, (tape|compiled) engine$")


class Run:
    """`sdflang watch scene.sdf` in `cwd`, its stderr read line by line."""

    def __init__(self, cwd: Path, cache: Path, *args):
        env = {**os.environ, "CI": "true", "SDFLANG_CACHE_DIR": str(cache),
               "PYTHONPATH": str(ROOT), "NO_COLOR": "1"}
        self.p = subprocess.Popen([sys.executable, "-m", "sdflang", "watch", "scene.sdf",
                                   "--width", "48", "--height", "27", *args],
                                  cwd=cwd, env=env, stdin=subprocess.DEVNULL,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.lines: queue.Queue = queue.Queue()
        self.seen: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stderr:
            self.lines.put(line.rstrip("\n"))
        self.lines.put(None)

    def until(self, pattern, timeout: float = 30) -> list[str]:
        """The lines up to the first that matches `pattern` (a regex or a string it holds)."""
        got, end = [], time.monotonic() + timeout
        while True:
            try:
                line = self.lines.get(timeout=max(0.01, end - time.monotonic()))
            except queue.Empty:
                pytest.fail(f"no line matching {pattern!r} in {timeout} s; had:\n"
                            + "\n".join(self.seen))
            if line is None:
                pytest.fail(f"watch ended (status {self.p.wait()}) before {pattern!r}:\n"
                            + "\n".join(self.seen))
            self.seen.append(line)
            got.append(line)
            if (re.search(pattern, line) if isinstance(pattern, re.Pattern) else pattern in line):
                return got

    def rendered(self) -> list[str]:
        return self.until(RENDERED)

    def quiet_for(self, seconds: float) -> list[str]:
        """The lines written in the next `seconds` (there should be no render among them)."""
        got, end = [], time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            if line is not None:
                self.seen.append(line)
                got.append(line)
        return got

    def stop(self, sig=signal.SIGINT) -> int:
        self.p.send_signal(sig)
        try:
            return self.p.wait(timeout=15)
        finally:
            self.quiet_for(0.2)

    def kill(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()


def save(path: Path, text: str) -> None:
    """As an editor saves: a temporary file beside it, renamed over it."""
    tmp = path.with_name(f".{path.name}.swp")
    tmp.write_text(text)
    os.replace(tmp, path)


@pytest.fixture
def cache() -> Path:
    # the test run's own cache, where the other tests build the tape interpreter (a cache of
    # its own would build it again, 3 s and more)
    from sdflang.cachedir import cache_dir

    return cache_dir()


def test_one_render_per_save_diagnostics_keep_the_image_and_ctrl_c_stops(tmp_path, cache):
    (tmp_path / "part.sdf").write_text(PART)
    scene = tmp_path / "scene.sdf"
    scene.write_text(SCENE)
    # on the tape only: with auto, a frame may wait seconds for PoCL to finish the machine
    # code of the compiled program being built beside it (docs/watch.md); the other test
    # runs auto
    run = Run(tmp_path, cache, "--engine", "tape")
    try:
        run.rendered()  # the first render, to SCENE's stem + .png
        first = (tmp_path / "scene.png").read_bytes()

        save(scene, SCENE.replace("sphere(1)", "sphere(0.9)"))  # temporary file + rename
        run.rendered()
        # one save, one render; touching it or writing the same text again renders nothing
        os.utime(scene)
        scene.write_text(scene.read_text())
        assert not [x for x in run.quiet_for(1.2) if RENDERED.match(x)], run.seen
        assert (tmp_path / "scene.png").read_bytes() != first

        (tmp_path / "part.sdf").write_text(PART.replace("0.6", "0.7"))  # an import, in place
        run.rendered()
        good = (tmp_path / "scene.png").read_bytes()

        scene.write_text(SCENE.replace("sphere(1)", "sphere(1 +)"))  # a broken edit
        said = run.until("error[")
        assert said[-1].startswith("scene.sdf:3:11: error[E001]"), said
        run.until("^")  # the line and its caret, as `check` writes it
        assert not [x for x in run.quiet_for(1.0) if RENDERED.match(x)], run.seen
        assert (tmp_path / "scene.png").read_bytes() == good

        save(scene, SCENE)  # fixed: rendered again
        run.rendered()

        scene.unlink()  # deleted: said, and waited for
        run.until("scene.sdf: deleted")
        save(scene, SCENE.replace("sphere(1)", "sphere(0.8)"))
        run.rendered()

        assert run.stop() == 0
        assert run.seen[-1] == "stopped", run.seen
        assert not any("Traceback" in x for x in run.seen), run.seen
        assert sorted(p.name for p in tmp_path.iterdir()) == ["part.sdf", "scene.png",
                                                              "scene.sdf"]
    finally:
        run.kill()


def test_a_scene_broken_from_the_start_is_waited_for_and_sigterm_terminates(tmp_path, cache):
    scene = tmp_path / "scene.sdf"
    scene.write_text(SCENE)  # its import is not there yet
    run = Run(tmp_path, cache, "-o", "out.png")
    try:
        said = run.until("error[")
        assert said[-1].startswith("scene.sdf:1:1: error[E020]: cannot read `part.sdf`"), said
        (tmp_path / "part.sdf").write_text("def blob() { sphere(0.6) }\n")  # made, broken
        said = run.until("error[")
        assert said[-1].startswith("part.sdf:1:25: error[E001]"), said
        (tmp_path / "part.sdf").write_text(PART)  # fixed
        run.until(re.compile(r"^out\.png: 48x27"))
        assert run.stop(signal.SIGTERM) == 128 + signal.SIGTERM
        assert run.seen[-1] == "terminated (SIGTERM)", run.seen
    finally:
        run.kill()


# ------------------------------------------------------------------ the file set, in-process
class Log:
    """An attempt that records its calls and returns what it is told to: (loaded, files)."""

    def __init__(self, loaded: bool, files: list, during=None):
        self.result, self.during, self.calls = (loaded, files), during, 0

    def __call__(self):
        self.calls += 1
        if self.during:
            self.during()
        return self.result


def old(*paths):
    for p in paths:
        os.utime(p, (1, 1))  # long before any attempt


def test_only_a_change_of_contents_attempts_again(tmp_path):
    scene, part = tmp_path / "s.sdf", tmp_path / "p.sdf"
    scene.write_text("a")
    part.write_text("b")
    old(scene, part)
    attempt = Log(True, [scene])
    w = Watch(scene, attempt, print)
    assert w.check() and attempt.calls == 1  # the first attempt
    assert not w.check()
    os.utime(scene, (2, 2))  # a new time, the same contents
    assert not w.check() and attempt.calls == 1
    part.write_text("B")  # not imported yet: not watched
    old(part)
    assert not w.check()
    scene.write_text("a2")
    attempt.result = (True, [scene, part])  # the load now reads an import
    assert w.check() and w.files == (scene, part)
    assert not w.check()
    part.write_text("B2")
    assert w.check() and attempt.calls == 3
    attempt.result = (True, [scene])  # the import is gone from the scene: not watched
    scene.write_text("a3")
    assert w.check() and w.files == (scene,)
    part.write_text("B3")
    assert not w.check() and attempt.calls == 4


def test_a_failed_load_watches_the_files_its_diagnostics_name_besides(tmp_path):
    scene, part, other = tmp_path / "s.sdf", tmp_path / "p.sdf", tmp_path / "o.sdf"
    for f in (scene, part, other):
        f.write_text("x")
    old(scene, part, other)
    w = Watch(scene, Log(True, [scene, other]), print)
    w.check()
    w.attempt = Log(False, [part])  # a broken edit: the diagnostics are in part
    scene.write_text("y")
    assert w.check() and w.files == (scene, other, part)
    part.write_text("fixed")
    assert w.check() and w.attempt.calls == 2


def test_an_import_saved_while_the_attempt_runs_is_a_change(tmp_path):
    scene, part = tmp_path / "s.sdf", tmp_path / "p.sdf"
    scene.write_text("a")
    part.write_text("b")
    old(scene, part)
    attempt = Log(True, [scene, part], during=lambda: part.write_text("saved meanwhile"))
    w = Watch(scene, attempt, print)
    assert w.check() and attempt.calls == 1
    attempt.during = None
    assert w.check() and attempt.calls == 2  # the load may have read the old text
    assert not w.check()


def test_a_deleted_scene_is_said_once_and_attempted_when_it_returns(tmp_path):
    scene = tmp_path / "s.sdf"
    scene.write_text("a")
    attempt, said = Log(True, [scene]), []
    w = Watch(scene, attempt, said.append)
    w.check()
    scene.unlink()
    assert w.check() and not w.check()
    assert len(said) == 1 and "deleted" in said[0] and attempt.calls == 1
    scene.write_text("a")  # back, as it was: attempted (the last attempt saw no file)
    assert w.check() and attempt.calls == 2


def test_a_failed_load_names_the_files_of_its_diagnostics_and_their_imports(tmp_path):
    from sdflang import diagnostics as dg, load
    from sdflang.cli_watch import named_files

    (tmp_path / "s.sdf").write_text('import "p.sdf";\nsphere(1);\n')
    (tmp_path / "p.sdf").write_text('import "sub/q.sdf";\nlet a = ;\n')
    with pytest.raises(dg.SdfError) as e:
        load(tmp_path / "s.sdf", name=str(tmp_path / "s.sdf"))
    assert named_files(str(tmp_path / "s.sdf"), e.value.diagnostics) == [
        tmp_path / "s.sdf", tmp_path / "p.sdf", tmp_path / "sub/q.sdf"]


def test_fingerprint(tmp_path):
    (tmp_path / "f").write_text("x")
    fp = fingerprint([tmp_path / "f", tmp_path / "missing", tmp_path])
    assert fp[tmp_path / "f"] == "2d711642b726b04401627ca9fbac32f5c8530fb1903cc4db02258717921a4881"
    assert fp[tmp_path / "missing"] is None and fp[tmp_path] is None
