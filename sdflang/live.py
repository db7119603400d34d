"""Frames for loops that render one scene many times (watch, serve, animations): the engine
that answers soonest first, the scene's compiled program built beside it.

`Engines(scene)` renders on the OpenCL engine `auto` would start a live loop with: the
compiled engine when this process or this machine has built the scene's program already,
else the tape interpreter (one program for every scene: no wait), while a background thread
builds the scene's compiled program and launches its tracer once (which is when PoCL makes its
machine code) on a command queue of its own, so that the tape's frames go on meanwhile. Once
that is done, the next frame is on the compiled engine. A fixed `engine` (compiled or tape)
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

import threading

from .opencl.program import (TooDeep, compiled_is_built, engine_for, scene_tape,
                             small_enough, source_of)

BUILD_LOCK = threading.Lock()
FIRST_FRAME_WAIT_S = 30.0


class Engines:
    """A scene's renders on OpenCL for a loop of frames (see the module's text). `engine`:
    auto (switching), compiled or tape; `background`: whether auto builds the compiled program
    beside the tape's frames (else it stays on the tape)."""

    def __init__(self, scene, device: str | None = None, engine: str | None = None,
                 background: bool = True):
        from .opencl import runtime

        self.scene = scene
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
        st = merged_settings(s, values, aa=settings.pop("aa", None) if view == "beauty" else 1,
                             **settings)
        try:
            return render_field(self.field(values, s), st, aov=aov, progress=progress,
                                view=view, rows=rows)
        finally:
            self._framed.set()
