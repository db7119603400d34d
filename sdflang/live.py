"""Frames for loops that render one scene many times (watch, serve, animations): the engine
that answers soonest first, the scene's compiled program built beside it.

`Engines(scene)` renders on the OpenCL engine `auto` would start a live loop with: the
compiled engine when this process or this machine has built the scene's program already,
else the tape interpreter (one program for every scene: no wait), while the scene's compiled
program is built beside it. PoCL makes the machine code of one program at a time in a
process, and a tape frame's launch waits for it, so a build in this process would stall the
tape's frames for the seconds it takes: the build runs in a child process instead, at the
loop's own priority (`python -m sdflang.opencl.prebuild --now`, the command line's background
build: at a low priority, an animation's frames would starve it), which
keeps the program's binary and its kernels' machine code in the cache; a thread here then
loads it (a few ms) and launches its tracer once on a command queue of its own. A scene not
read from a file (or a cache that is not kept) is built by that thread itself. Once that is
done, the next frame is on the compiled engine. A fixed `engine` (compiled or tape)
never switches. The program is per scene, not per param values or camera: a new param value
or camera renders on whichever engine is current, with nothing rebuilt.

One background build runs at a time in a process (BUILD_LOCK: each is a compiler on a core);
a build asked for by Engines that were closed meanwhile (the scene edited again) is skipped.
A build waits for the first tape frame (at most FIRST_FRAME_WAIT_S): PoCL makes the machine
code of one program at a time, so a build begun first would hold up the process's first tape
frame (the tape's own code, from its cached binary, made at its first launch) by the 2–5 s
the build takes.
"""
from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

from .opencl.program import (TooDeep, compiled_is_built, engine_for, scene_tape,
                             small_enough, source_of)

BUILD_LOCK = threading.Lock()
FIRST_FRAME_WAIT_S = 30.0


class Engines:
    """A scene's renders on OpenCL for a loop of frames (see the module's text). `engine`:
    auto (switching), compiled or tape; `background`: whether auto builds the compiled program
    beside the tape's frames (else it stays on the tape)."""

    def __init__(self, scene, device: str | None = None, engine: str | None = None,
                 background: bool = True, path: str | os.PathLike | None = None):
        from .opencl import runtime

        self.scene = scene
        self.path = Path(path) if path is not None else _scene_file(scene)
        self.device = device
        self.requested = engine or "auto"
        self.rt = runtime.get_runtime(device)
        self.build_error: str | None = None  # why the background build failed, if it did
        self._closed = False
        self._compiled = threading.Event()  # set when the compiled program is ready
        self._framed = threading.Event()  # set when a frame has been rendered
        self._thread: threading.Thread | None = None
        if self.requested != "auto":
            self._engine = engine_for(scene, self.requested)  # EngineError for a bad one
        elif self._built_already() or not self._tape_can():
            self._engine = "compiled"  # ready, or the tape cannot hold the scene
        elif not small_enough(scene):
            self._engine = "tape"  # too big to compile well: auto's rule (program.engine_for)
        else:
            self._engine = "tape"
            if background:
                self._thread = threading.Thread(target=self._build, daemon=True,
                                                name="sdflang-compile")
                self._thread.start()

    # ------------------------------------------------------------------ the choice
    def _tape_can(self) -> bool:
        try:
            scene_tape(self.scene)
        except TooDeep:
            return False
        return True

    def _built_already(self) -> bool:
        if not small_enough(self.scene):
            return False
        digest = source_of(self.scene, "compiled")[1]
        return (digest, self.rt.lanes) in self.rt.programs or compiled_is_built(self.scene)

    @property
    def engine(self) -> str:
        """The engine the next frame renders on: compiled or tape."""
        if self._engine == "tape" and self._compiled.is_set():
            self._engine = "compiled"
        return self._engine

    @property
    def building(self) -> bool:
        """Whether the compiled program is being built in the background now."""
        return self._thread is not None and self._thread.is_alive()

    def wait_compiled(self, timeout: float | None = None) -> bool:
        """Wait for the background build (at most `timeout` s): whether frames are now on the
        compiled engine."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.engine == "compiled"

    def close(self) -> None:
        """The loop is done with the scene: a background build not started yet is skipped."""
        self._closed = True

    def _build(self) -> None:
        from .opencl import runtime
        from .opencl.scene_program import SceneProgram

        self._framed.wait(FIRST_FRAME_WAIT_S)
        with BUILD_LOCK:
            if self._closed:
                return
            try:
                self._build_elsewhere()  # the compile and the machine code, in a child
                if self._closed:
                    return
                cl = runtime._cl()
                queue = cl.CommandQueue(self.rt.ctx, self.rt.device)
                prog = SceneProgram(self.scene, self.scene.param_values(), self.device,
                                    "compiled", queue=queue)
                prog.build()
                if prog.lanes > 1:  # the tracer has packets only
                    prog.render(8, 6, self.scene.settings.render, aov=False)
                queue.finish()
            except Exception as e:  # noqa: BLE001 - the tape goes on; the reason is kept
                self.build_error = f"{type(e).__name__}: {e}"
                return
        self._compiled.set()

    def _build_elsewhere(self) -> bool:
        """Build and warm the scene's compiled program in a child process (opencl/prebuild.py)
        when the scene is a file and the cache is kept; True if it did. Its imports' folders are
        allowed to it as they were here."""
        from . import cachedir, files

        if self.path is None or not cachedir.persistent():
            return False
        digest = source_of(self.scene, "compiled")[1]
        cmd = [sys.executable, "-m", "sdflang.opencl.prebuild", "--now", str(self.path), digest]
        if self.device:
            cmd += ["--device", self.device]
        folders = {str(Path(f).parent) for f in self.scene.files[1:]}
        allowed = os.pathsep.join([*sorted(folders), *map(str, files.env_dirs())])
        env = {**os.environ, cachedir.ENV_CACHE: str(cachedir.root()), files.ENV: allowed}
        try:
            done = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, env=env, cwd="/", timeout=900)
        except (OSError, subprocess.TimeoutExpired):
            return False
        return done.returncode == 0  # (else: the file changed, or the build failed: here then)

    # ------------------------------------------------------------------ frames
    def field(self, values: dict, scene=None):
        """The field (opencl.field.OpenCLField) of `scene` (default: this one; a copy through
        another camera: Scene.with_camera) with the checked param `values`, on the current
        engine."""
        from .opencl.field import OpenCLField

        return OpenCLField(scene or self.scene, values, device=self.device, engine=self.engine,
                           frames=True)

    def render(self, params: dict | None = None, scene=None, progress=None, aov: bool = False,
               view: str = "beauty", rows=None, **settings):
        """A render.Rendered of the scene (or `scene`, a copy of it through another camera)
        with `params` (names to values: checked, SdfError) and render setting overrides
        (width, height, aa, ...: render.merged_settings), on the current engine."""
        from .render import merged_settings, render_field

        s = scene or self.scene
        values = s.param_values(params)
        aa = settings.pop("aa", None)
        st = merged_settings(s, values, aa=aa if view == "beauty" else 1, **settings)
        try:
            return render_field(self.field(values, s), st, aov=aov, progress=progress,
                                view=view, rows=rows)
        finally:
            self._framed.set()


def _scene_file(scene) -> Path | None:
    """The file `scene` was read from (its first file, when the scene's name is that file), or
    None for a scene given as text."""
    if not scene.files:
        return None
    first = Path(scene.files[0])
    try:
        return first if Path(scene.source.name).resolve() == first.resolve() else None
    except (OSError, ValueError):
        return None
