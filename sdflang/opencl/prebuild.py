"""Building a program in the background, for the next render.

`auto` renders a scene whose compiled program this machine has not built on the tape at once
(program.engine_for). After such a render the command line starts this module as a detached,
low-priority process (`python -m sdflang.opencl.prebuild SCENE DIGEST`), as `git gc --auto`
does its work, so that the next render of the scene finds its compiled program built — and its
kernels launched once, which is when PoCL makes their machine code — and uses it: an
interpreter first, the scene's own code from then on. On a machine that has not built the
interpreter yet, `auto` compiles the scene instead (it costs the same and renders faster), and
the interpreter is what is built in the background then (`... prebuild --interpreter DIM
DIGEST`), so that the next new scene starts at once.

One build per program at a time: a lock file beside the program's marker (program.mark_built)
says one is running. And at most SLOTS builds at a time per cache directory: a build holds one
of SLOTS slot files locked (fcntl.flock: the lock goes with the process, however it ends); a
build that finds no slot free is dropped, not queued — the next render of its scene, which
still wants it, starts it again. The process holds none of the caller's files: its input and
outputs are /dev/null and its working directory is /. None is started when
$SDFLANG_BACKGROUND_BUILD is 0, nor under CI ($CI set) unless it is 1, nor for a cache that is
not kept (an unusable cache directory: cachedir.usable_dir).
"""
from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import time
from pathlib import Path

from .. import cachedir, files
from .program import (compiled_is_built, compiled_source, first_of_machine, mark_built,
                      small_enough, source_of, tape_is_built, tape_program)

ENV = "SDFLANG_BACKGROUND_BUILD"
STALE_S = 600  # a lock older than this belongs to a build that died
SLOTS = 2  # background builds at a time per cache directory (each is a compiler on a core)


def _lock(digest: str) -> Path:
    """Beside the program's marker (program.mark_built)."""
    return cachedir.root() / "compiled" / f"{digest[:40]}.building"


def _slot(i: int) -> Path:
    return cachedir.root() / "compiled" / f"slot-{i}.lock"


def take_slot() -> int | None:
    """A file descriptor holding one of the SLOTS slots locked (given to the build's process,
    which keeps it until it ends), or None when every slot is taken."""
    for i in range(SLOTS):
        try:
            _slot(i).parent.mkdir(parents=True, exist_ok=True)
            fd = os.open(_slot(i), os.O_CREAT | os.O_RDWR | os.O_CLOEXEC, 0o644)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return fd
        except OSError:
            os.close(fd)
    return None


def _command(args: list[str], device: str | None) -> list[str]:
    cmd = [sys.executable, "-m", "sdflang.opencl.prebuild", *args]
    return cmd + ["--device", device] if device else cmd


def allowed() -> bool:
    """Background builds are on unless $SDFLANG_BACKGROUND_BUILD is 0; under CI ($CI set) only
    when it is 1."""
    setting = os.environ.get(ENV, "")
    if setting:
        return setting != "0"
    return not os.environ.get("CI")


def worth_it(scene) -> bool:
    """A compiled build auto would use next time: not built yet, small enough for it."""
    return (allowed() and scene.dim in (2, 3) and small_enough(scene)
            and not compiled_is_built(scene))


def first_compiled(scene) -> bool:
    """Whether the command line's render under auto should compile `scene` because it is this
    machine's first (program.first_of_machine) and the interpreter's build will follow."""
    return allowed() and scene.dim in (2, 3) and first_of_machine(scene)


def next_build(scene, engine: str) -> str | None:
    """What to build in the background after a render of `scene` on `engine` under auto: its
    compiled program after the tape, the interpreter after a machine's first compiled render,
    else nothing."""
    if engine == "tape" and worth_it(scene):
        return "compiled"
    if engine == "compiled" and allowed() and scene.dim in (2, 3) and not tape_is_built(scene.dim):
        return "tape"
    return None


def start(scene, path: str | os.PathLike, device: str | None = None,
          engine: str = "tape", import_path=()) -> bool:
    """Start the background build that follows a render of `scene` (loaded from the file
    `path`, with the directories `import_path` allowed to its imports) on `engine`
    (next_build) unless one is running; True if one was started."""
    what = next_build(scene, engine)
    if what is None or not cachedir.persistent():
        return False
    if what == "compiled":
        digest = compiled_source(scene)[1]
        args = [str(Path(path).resolve()), digest]
    else:
        digest = tape_program(scene.dim)[1]
        args = ["--interpreter", str(scene.dim), digest]
    lock = _lock(digest)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        if lock.exists() and time.time() - lock.stat().st_mtime > STALE_S:
            lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        os.close(fd)
    except OSError:
        return False  # one is running (or the cache cannot be written: nothing to keep then)
    slot = take_slot()
    if slot is None:  # SLOTS builds running: this one is dropped (the next render asks again)
        lock.unlink(missing_ok=True)
        return False
    # the process loads the scene again: its imports are allowed as they were here; and it
    # runs in /, so it is given this cache directory as an absolute path
    allowed = [str(Path(d).resolve()) for d in [*import_path, *files.env_dirs()]]
    env = {**os.environ, cachedir.ENV_CACHE: str(cachedir.root())}
    if allowed:
        env[files.ENV] = os.pathsep.join(allowed)
    try:
        subprocess.Popen(_command(args, device), stdin=subprocess.DEVNULL,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True, close_fds=True, pass_fds=(slot,), cwd="/",
                         env=env)
    except OSError:
        lock.unlink(missing_ok=True)
        return False
    finally:
        os.close(slot)  # the build's process holds the lock now
    return True


def _warm(scene, engine: str, device: str | None) -> None:
    """Build `scene`'s program on `engine` and keep it as a binary (runtime.Runtime._build),
    with the tape interpreter's too, then launch each of its kernels once
    (scene_program.SceneProgram.warm): the tracer's and the field's (eval, and the gradient and
    lattice a mesh, contour or bake job runs), since PoCL makes a kernel's machine code at its
    first launch (and keeps it), so that the next job of any kind starts at full speed."""
    from . import runtime
    from .scene_program import SceneProgram

    rt = runtime.get_runtime(device)
    rt.program(scene, engine="tape", keep=True)  # the interpreter: kept whichever is built
    SceneProgram(scene, scene.param_values(), device, engine).warm()
    mark_built(source_of(scene, engine)[1])  # (the build marks it; so does a program in memory)


def build(path: str, digest: str, device: str | None = None) -> bool:
    """Load the scene at `path` and build and warm its compiled program (_warm), if it is
    still the program with source hash `digest` (the file may have changed since); True if
    built."""
    from .. import frontend

    try:
        scene = frontend.load(Path(path))
        if compiled_source(scene)[1] != digest:
            return False
        _warm(scene, "compiled", device)
        return True
    finally:
        _lock(digest).unlink(missing_ok=True)


def build_interpreter(dim: int, digest: str, device: str | None = None) -> bool:
    """Build and warm the tape interpreter for `dim` (_warm), if it is still the program with
    source hash `digest`; True if built."""
    from .. import frontend

    try:
        if tape_program(dim)[1] != digest:
            return False
        _warm(frontend.load("sphere(1);" if dim == 3 else "circle(1);"), "tape", device)
        return True
    finally:
        _lock(digest).unlink(missing_ok=True)


def main(argv: list[str]) -> int:
    """`SCENE DIGEST` or `--interpreter DIM DIGEST`, with `--device D`; `--now`: at the
    caller's priority (a loop waits for it: live.Engines), else at a low one."""
    if "--now" in argv:
        argv = [a for a in argv if a != "--now"]
    else:
        try:
            os.nice(10)
        except OSError:
            pass
    device = None
    try:
        if "--device" in argv:
            i = argv.index("--device")
            device, argv = argv[i + 1], argv[:i] + argv[i + 2:]
        if argv[0] == "--interpreter":
            return 0 if build_interpreter(int(argv[1]), argv[2], device) else 1
        return 0 if build(argv[0], argv[1], device) else 1
    except Exception:  # noqa: BLE001 - nobody is watching: the next render simply uses the tape
        return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
