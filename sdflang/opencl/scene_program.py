"""One scene's OpenCL program on one device, for one set of param values: the object every
OpenCL consumer (render, eval, mesh, contour, bake) goes through.

It owns the program's source and build (program.source_of; Runtime.program builds a source
once per process and lane count, so every SceneProgram of a scene shares it), the buffers its
kernels share (the field's part of U and the tape's buffer T, made once; a frame's U and
pixels per frame) and one launch helper. The field's kernels (kernels/field.cl) and the tracer
(kernels/trace.cl) are one program: one build serves every consumer, and `warm` launches each
kernel once (opencl/prebuild.py), which is when PoCL makes its machine code.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..render import frame_work
from .program import (PACKET_SHAPES, engine_for, field_uniforms, is_built, source_of,
                      tape_values, uniforms)
from . import runtime

# the field's kernels' outputs, per point: (kernel, floats)
POINT_KERNELS = {"distance": ("eval_dist", 1), "color": ("eval_color", 3),
                 "gradient": ("eval_gradient", None)}


@dataclass
class Frame:
    rgba: np.ndarray  # (H, W, 4) linear RGB, A
    aov: np.ndarray  # (H, W, 5): t, normal xyz, steps
    seconds: float
    first_tile_s: float = 0.0  # when the first tile of pixels was done, from the start
    engine: str = ""  # the engine that rendered it


render_work = frame_work  # the name bench/ and runtime's callers know


class SceneProgram:
    """`scene`'s program with the param values `values` (checked: Scene.param_values) on
    `device`, on `engine` (auto chooses once, for the `work` expected: program.engine_for),
    `lanes` wide (default: the device's packet width). Nothing is built until first used."""

    def __init__(self, scene, values: dict, device: str | None = None,
                 engine: str | None = None, work: float | None = None,
                 lanes: int | None = None, frames: bool = True, queue=None):
        self.scene = scene
        self.values = values
        self.rt = runtime.get_runtime(device)
        self.engine = engine_for(scene, engine, work=work, frames=frames)
        self.lanes = lanes or self.rt.lanes
        # the command queue its launches go to: the runtime's, or (a build in the background
        # beside renders on another engine: live.Engines) its own, so that a kernel's first
        # launch, when PoCL makes its machine code, does not hold up the other's frames
        self.queue = queue if queue is not None else self.rt.queue
        # the kernels of the whole program (True) and those the field's kernels run in (False:
        # the field program's, or the whole program's)
        self._kernels = {}
        self._field_u = None
        self._tape = None

    # ------------------------------------------------------------------ source, build, buffers
    @property
    def source(self) -> tuple[str, str]:
        """The whole program's text and its sha256."""
        return source_of(self.scene, self.engine)

    def _whole_for_field(self) -> bool:
        """Whether the field's kernels run in the whole program (tracer included) rather than
        the compiled engine's field program: on the tape (one program for every scene), and
        where the whole program is built already (in this process, or on this machine before:
        PoCL's cache has it, and the background build launched its field kernels)."""
        if self.engine == "tape" or self._kernels.get(True) is not None:
            return True
        digest = source_of(self.scene, self.engine)[1]
        return (digest, self.lanes) in self.rt.programs or is_built(digest)

    def build(self, announce=None, keep: bool = False, frames: bool = True) -> dict:
        """The built program's kernels by name: the whole program, or without `frames` the one
        the field's kernels run in (_whole_for_field, decided at their first use). `announce(
        text)` is told before a build this machine has not made before (runtime.BUILD_NOTES);
        with `keep` a fresh build is kept as a binary too (Runtime._build)."""
        if frames or self._kernels.get(False) is None or keep:
            whole = frames or self._whole_for_field()
            if self._kernels.get(whole) is None or keep:
                _, self._kernels[whole] = self.rt.program(self.scene, self.lanes, self.engine,
                                                          keep=keep, announce=announce,
                                                          frames=whole)
            if frames:
                return self._kernels[True]
            self._kernels[False] = self._kernels[whole]
        return self._kernels[False]

    def _const(self, data: np.ndarray):
        cl = runtime._cl()
        return cl.Buffer(self.rt.ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                         hostbuf=np.ascontiguousarray(data, dtype=np.float32))

    @property
    def tape(self):
        """The buffer T: the scene's tape for the tape engine, one unused float otherwise."""
        if self._tape is None:
            data = (tape_values(self.scene, self.values) if self.engine == "tape"
                    else np.zeros(1, dtype=np.float32))
            self._tape = self._const(data)
        return self._tape

    @property
    def field_u(self):
        """U for the field's kernels: the field's part only (layout.py), made once."""
        if self._field_u is None:
            self._field_u = self._const(field_uniforms(self.scene, self.values, self.engine))
        return self._field_u

    def launch(self, name: str, gsize: tuple, *args):
        """Enqueue kernel `name` over `gsize` work-items with `args` (the local size fixed:
        runtime.LOCAL_SIZE); the event."""
        cl = runtime._cl()
        k = self.build(frames=name == "render")[name]
        k.set_args(*args)
        self.rt.first_launch(k, len(gsize))
        return cl.enqueue_nd_range_kernel(self.queue, k, gsize,
                                          runtime.LOCAL_SIZE[:len(gsize)])

    def _finish(self, out: np.ndarray, obuf) -> np.ndarray:
        cl = runtime._cl()
        cl.enqueue_copy(self.queue, out, obuf)
        self.queue.finish()
        self.rt.record()
        return out

    # ------------------------------------------------------------------ the field
    def at_points(self, what: str, points: np.ndarray) -> np.ndarray:
        """Distances (N,), colours (N, 3) or gradients (N, dim), float32, at points (N, dim):
        `what` is distance, color or gradient (POINT_KERNELS)."""
        cl = runtime._cl()
        name, width = POINT_KERNELS[what]
        width = width or self.scene.dim
        lanes = self.lanes
        n = len(points)
        npad = max(lanes, -(-n // lanes) * lanes)
        planes = np.zeros((3, npad), dtype=np.float32)
        planes[: points.shape[1], :n] = points.T
        bufs = [self._const(c) for c in planes]
        out = np.empty(width * npad, dtype=np.float32)
        obuf = cl.Buffer(self.rt.ctx, cl.mem_flags.WRITE_ONLY, out.nbytes)
        self.launch(name, (npad // lanes,), *bufs, obuf, self.field_u, self.tape,
                    np.int32(npad))
        self._finish(out, obuf)
        if width == 1:
            return out[:n].copy()
        return out.reshape(width, npad)[:, :n].T.copy()

    def lattice(self, origins: np.ndarray, h: float, n: int) -> np.ndarray:
        """Distances (M, n, ..., n) float32 on M bricks of n^dim points origins[m] + h*(i, j(, k))
        (kernels/field.cl, eval_lattice: the points are made on the device)."""
        cl = runtime._cl()
        dim = self.scene.dim
        m = len(origins)
        shape = (m,) + (n,) * dim
        if not m or not n:
            return np.zeros(shape, dtype=np.float32)
        planes = np.zeros((3, m), dtype=np.float32)
        planes[:dim] = np.asarray(origins).T
        bufs = [self._const(c) for c in planes]
        out = np.empty(shape, dtype=np.float32)
        # the kernel writes the array itself (no copy of the biggest output there is)
        mf = cl.mem_flags
        obuf = cl.Buffer(self.rt.ctx, mf.WRITE_ONLY | mf.USE_HOST_PTR, hostbuf=out)
        self.launch("eval_lattice", (m,), *bufs, obuf, self.field_u, self.tape,
                    np.float32(h), np.int32(n), np.int32(m))
        mapped, _ = cl.enqueue_map_buffer(self.queue, obuf, cl.map_flags.READ, 0, shape,
                                          out.dtype)
        del mapped  # (unmapped: out holds the values)
        self.queue.finish()
        self.rt.record()
        return out

    # ------------------------------------------------------------------ the frame
    def render(self, width: int, height: int, render_settings, progress=None,
               aov: bool = True, rows: tuple[int, int] | None = None) -> Frame:
        """Trace a W x H frame (one sample per pixel) in tiles; `progress(done, total)` is
        called with pixel counts after each tile, and `progress.building(text)`, where it
        exists, before a build this machine has not made before. Ctrl-C stops between tiles
        (KeyboardInterrupt propagates). Without `aov` the AOVs are not written (Frame.aov is
        None). `render_settings`: the RenderSettings (one that depends on a param takes its
        value for the program's params). `rows` (y0, y1): only the frame's rows y0 <= y < y1,
        the same pixels as in the whole frame (Frame.rgba is then (y1 - y0, W, 4)): a pixel's
        packet-mates are part of its march, so the band is traced from the row of a work-item
        of the whole frame at or above y0, and cut."""
        cl = runtime._cl()
        self.build(announce=getattr(progress, "building", None))
        render_settings = render_settings.resolved(self.values)
        tx, ty, packets = PACKET_SHAPES[self.lanes]
        rows_step = ty * packets
        top, y1 = (0, height) if rows is None else (int(rows[0]), int(rows[1]))
        if not 0 <= top < y1 <= height:
            raise ValueError(f"rows {top}..{y1} are not a band of a frame {height} high")
        y0 = top - top % rows_step  # the whole frame's work-items' rows
        band = y1 - y0
        ubuf = self._const(uniforms(self.scene, self.values, render_settings, self.engine,
                                    row0=y0))
        rgba = np.empty((band, width, 4), dtype=np.float32)
        aovs = np.empty((band, width, 5) if aov else (1, 1, 5), dtype=np.float32)
        # the kernel writes the arrays themselves (no copy of the frame afterwards)
        mf = cl.mem_flags
        rbuf = cl.Buffer(self.rt.ctx, mf.WRITE_ONLY | mf.USE_HOST_PTR, hostbuf=rgba)
        abuf = cl.Buffer(self.rt.ctx, mf.WRITE_ONLY | mf.USE_HOST_PTR, hostbuf=aovs)

        def whole(pixels):  # rows for about this many pixels, in whole work-items
            return max(rows_step, -(-max(1, pixels // width) // rows_step) * rows_step)

        first, step = min(whole(runtime.FIRST_TILE_PIXELS), band), whole(runtime.TILE_PIXELS)
        tiles = [(0, y0, width, first)] + [(0, y, width, min(step, y1 - y))
                                           for y in range(y0 + first, y1, step)]
        t0 = time.perf_counter()
        pending: list = []
        done = 0
        tbuf = self.tape

        def launch(tile):
            ox, oy, tw, th = tile
            pending.append(self.launch(
                "render", (-(-tw // tx), -(-th // rows_step)), rbuf, abuf, ubuf, tbuf,
                np.int32(width), np.int32(height), np.int32(ox), np.int32(oy), np.int32(tw),
                np.int32(th), np.int32(render_settings.max_steps), np.int32(aov)))

        try:
            for tile in tiles[:runtime.IN_FLIGHT]:
                launch(tile)
            first_tile = None
            for i in range(len(tiles)):
                pending.pop(0).wait()
                if first_tile is None:
                    first_tile = time.perf_counter() - t0
                if i + runtime.IN_FLIGHT < len(tiles):
                    launch(tiles[i + runtime.IN_FLIGHT])
                if progress is not None:
                    done += tiles[i][2] * tiles[i][3]
                    progress(done, width * band)
        finally:
            self.queue.finish()
        for buf, host in [(rbuf, rgba)] + ([(abuf, aovs)] if aov else []):
            mapped, _ = cl.enqueue_map_buffer(self.queue, buf, cl.map_flags.READ, 0, host.shape,
                                              host.dtype)
            del mapped  # (unmapped: the array holds the pixels)
        self.queue.finish()
        self.rt.record()
        if y0 < top:
            rgba, aovs = rgba[top - y0:], aovs[top - y0:] if aov else aovs
        return Frame(rgba, aovs if aov else None, time.perf_counter() - t0, first_tile or 0.0,
                     self.engine)

    # ------------------------------------------------------------------ the background build
    def warm(self) -> None:
        """Build the program (kept as a binary: Runtime._build) and launch every kernel once on
        one work-item's worth, as the real jobs do: render, the points' kernels and the
        lattice, which is when PoCL makes each kernel's machine code (and keeps it)."""
        self.build(keep=True)
        if self.lanes > 1:  # the tracer has packets only
            self.render(8, 6, self.scene.settings.render, aov=False)
        p = np.zeros((self.lanes, self.scene.dim))
        for what in POINT_KERNELS:
            self.at_points(what, p)
        self.lattice(np.zeros((1, self.scene.dim)), 1.0, 2)
