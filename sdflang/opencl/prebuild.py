"""Building a scene's compiled program in the background, for the next render of it.

`auto` renders a scene whose compiled program this machine has not built on the tape at once
(program.engine_for). After such a render the command line starts this module as a detached,
low-priority process (`python -m sdflang.opencl.prebuild SCENE`), as `git gc --auto` does its
work, so that the next render of the scene finds its compiled program built — and its kernels
launched once, which is when PoCL makes their machine code — and uses it: an interpreter first,
the scene's own code from then on. One build per program at a time: a lock file beside the
program's marker (program.mark_compiled_built) says one is running. Set
SDFLANG_BACKGROUND_BUILD=0 to never start one.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..cachedir import cache_dir
from .program import compiled_is_built, compiled_source, small_enough

ENV = "SDFLANG_BACKGROUND_BUILD"
STALE_S = 600  # a lock older than this belongs to a build that died


def _lock(digest: str) -> Path:
    """Beside the program's marker (program.mark_compiled_built)."""
    return cache_dir() / "compiled" / f"{digest[:40]}.building"


def worth_it(scene) -> bool:
    """A build auto would use next time: not built yet, small enough for the compiled engine."""
    return (os.environ.get(ENV, "1") != "0" and scene.dim in (2, 3)
            and small_enough(scene) and not compiled_is_built(scene))


def start(scene, path: str | os.PathLike, device: str | None = None) -> bool:
    """Start the background build of `scene` (loaded from the file `path`) unless one is
    running; True if one was started."""
    if not worth_it(scene):
        return False
    digest = compiled_source(scene)[1]
    lock = _lock(digest)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        if lock.exists() and time.time() - lock.stat().st_mtime > STALE_S:
            lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.close(fd)
    except OSError:
        return False  # one is running (or the cache cannot be written: nothing to keep then)
    cmd = [sys.executable, "-m", "sdflang.opencl.prebuild", str(Path(path).resolve()), digest]
    if device:
        cmd += ["--device", device]
    try:
        subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True, close_fds=True)
    except OSError:
        lock.unlink(missing_ok=True)
        return False
    return True


def build(path: str, digest: str, device: str | None = None) -> bool:
    """Load the scene at `path` and build its compiled program, keep it and the tape
    interpreter as binaries (runtime.Runtime._build), and launch its kernels once, if it is
    still the program with source hash `digest` (the file may have changed since); True if
    built."""
    from .. import frontend
    from . import runtime

    try:
        scene = frontend.load(Path(path))
        if compiled_source(scene)[1] != digest:
            return False
        rt = runtime.get_runtime(device)
        rt.program(scene, engine="tape", keep=True)  # the binary of the interpreter just used
        rt.program(scene, engine="compiled", keep=True)
        # PoCL makes a kernel's machine code at its first launch (and keeps it): launch each
        # once, on one work-item's worth, so that the next render starts at full speed
        params = scene.param_values()
        runtime.render(scene, 8, 6, params, dict(scene.settings.render), device, aov=False,
                       engine="compiled")
        runtime.evaluate(scene, np.zeros((16, scene.dim)), params, device=device,
                         engine="compiled")
        return True
    finally:
        _lock(digest).unlink(missing_ok=True)


def main(argv: list[str]) -> int:
    try:
        os.nice(10)
    except OSError:
        pass
    path, digest = argv[0], argv[1]
    device = argv[3] if len(argv) > 3 and argv[2] == "--device" else None
    try:
        return 0 if build(path, digest, device) else 1
    except Exception:  # noqa: BLE001 - nobody is watching: the next render simply uses the tape
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
