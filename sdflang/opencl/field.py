"""The OpenCL implementation of `sdflang.field.Field`: float32, on the compiled engine or the
tape, chosen once per field (program.engine_for) for the work it is told to expect, through
the scene's program (scene_program.SceneProgram): the field's kernels (kernels/field.cl) for
distances, colours, gradients and lattices (their points made on the device), the tracer for
frames."""
from __future__ import annotations

import numpy as np

from ..field import GRADIENT_POINTS, Field


class ProgramField(Field):
    """What every OpenCL field does through its program (`self.program`: a SceneProgram or a
    bake's GridProgram): distances, colours, gradients and lattices by the field's kernels,
    frames by the tracer."""

    backend = "opencl"
    dtype = np.float32

    def _distance(self, p):
        return self.program.at_points("distance", p)

    def _color(self, p):
        return self.program.at_points("color", p)

    def gradient(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        self.evaluations += GRADIENT_POINTS * len(p)
        if not len(p):
            return np.zeros((0, self.dim), dtype=self.dtype)
        return self.program.at_points("gradient", p)

    def lattice(self, origins, h: float, n: int) -> np.ndarray:
        o = np.asarray(origins, dtype=np.float64).reshape(-1, self.dim)
        self.evaluations += len(o) * n ** self.dim
        return self.program.lattice(o, h, n)

    def trace(self, width, height, settings, progress=None, aov=True, rows=None):
        frame = self.program.render(width, height, settings, progress, aov, rows=rows)
        return frame.rgba, frame.aov

    def describe(self) -> str:
        return self.program.rt.describe()


class OpenCLField(ProgramField):
    """A scene's field on OpenCL."""

    def __init__(self, scene, values: dict, device: str | None = None,
                 engine: str | None = None, work: float | None = None,
                 frames: bool = False):
        super().__init__(scene, values)
        from .scene_program import SceneProgram

        self.device = device
        self.program = SceneProgram(scene, values, device=device, engine=engine, work=work,
                                    frames=frames)
        self.engine = self.program.engine
