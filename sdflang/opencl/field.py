"""The OpenCL implementation of `sdflang.field.Field`: float32, on the compiled engine or the
tape, chosen once per field (program.engine_for) for the work it is told to expect."""
from __future__ import annotations

import numpy as np

from ..field import Field


class OpenCLField(Field):
    backend = "opencl"
    dtype = np.float32

    def __init__(self, scene, values: dict, device: str | None = None,
                 engine: str | None = None, work: float | None = None):
        super().__init__(scene, values)
        from .program import engine_for

        self.device = device
        self.engine = engine_for(scene, engine, work=work)

    def _distance(self, p):
        from .runtime import evaluate

        return evaluate(self.scene, p, self.values, device=self.device, engine=self.engine)

    def _color(self, p):
        from .runtime import evaluate

        return evaluate(self.scene, p, self.values, color=True, device=self.device,
                        engine=self.engine)
