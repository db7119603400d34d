"""A scene's field, independent of the back end that evaluates it: what render, eval, mesh,
contour and bake consume.

`field_of(scene, params, backend)` gives a `Field`: the scene's dimension, its box (None when
unbounded), its Lipschitz factor, and, at batches of points, its signed distances, material
colours and gradients, and its values on lattices of bricks (`lattice`). The oracle
(`PythonField`, numpy float64) and OpenCL (`opencl.field.OpenCLField`, float32, either engine)
implement it; `evaluations` counts the points evaluated so far (a gradient counts its
stencil's points), which the benchmark reports. Each also traces frames of the scene
(`trace`: the oracle's tracer, or the OpenCL program's render kernel), so that render, eval,
mesh, contour and bake all take a Field and none switches on the back end.
"""
from __future__ import annotations

import numpy as np

from . import bounds
from .ir import Sym, eval_sym


# the tetrahedral stencil's corners (the tracer's normals, kernels/trace.cl): sum k k^T = 4 I
TETRAHEDRON = np.array([[1, -1, -1], [-1, -1, 1], [-1, 1, -1], [1, 1, 1]], dtype=np.float64)
GRADIENT_POINTS = 4  # the points a gradient evaluates, in 2D and 3D


def normal_step(p: np.ndarray) -> np.ndarray:
    """The central-difference step at points (N, dim): float32 needs it to grow with the
    distance from the origin (the same rule as the tracer's normals, docs/rendering.md)."""
    return np.maximum(5e-4, 2e-5 * np.linalg.norm(p, axis=-1))


class Field:
    """The interface, with what every implementation shares. Points are (N, dim) arrays whose
    coordinates are finite and within float32's range (Scene._points checks user input)."""

    backend = ""
    dtype = np.float64
    engine = ""  # OpenCL's: compiled or tape

    def __init__(self, scene, values: dict):
        self.scene = scene
        self.values = values  # the param values, checked (Scene.param_values)
        self.dim = scene.dim
        self.evaluations = 0
        self._info = None

    # the box and the Lipschitz factor, found when first asked for (a Scene.eval asks neither)
    @property
    def box(self):
        """The scene's bounding box ((lo, hi) of dim floats each), None when unbounded."""
        if "_box" in self.__dict__:
            return self.__dict__["_box"]
        info = self._bounds()
        return info.box if info.box is not None and bounds.finite(info.box) else None

    @box.setter
    def box(self, value):  # a field made otherwise (a test's formula) says its own
        self.__dict__["_box"] = value

    @property
    def lipschitz(self) -> float:
        if "_lipschitz" in self.__dict__:
            return self.__dict__["_lipschitz"]
        lip = self._bounds().lipschitz  # a Sym where a deformation's rate is a param
        return float(eval_sym(lip, self.values)) if isinstance(lip, Sym) else float(lip)

    @lipschitz.setter
    def lipschitz(self, value):
        self.__dict__["_lipschitz"] = float(value)

    def _bounds(self):
        if self._info is None:
            self._info = bounds.info(self.scene.root)
        return self._info

    # -------------------------------------------------------------- implementations give these
    def _distance(self, p: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _color(self, p: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def trace(self, width: int, height: int, settings, progress=None,
              aov: bool = True, rows: tuple[int, int] | None = None) -> tuple:
        """A W x H frame of the scene with the field's params, one sample per pixel: (RGBA
        (H, W, 4) linear, the AOVs (H, W, 5): t, normal xyz, steps — or None when not `aov`
        and not made anyway). `settings`: the RenderSettings, resolved for the params;
        `progress(done, total)` as render's; `rows` (y0, y1): only those rows of the frame
        (the arrays (y1 - y0, W, …)), each pixel as in the whole frame."""
        raise NotImplementedError

    def describe(self) -> str:
        """What evaluates the field (the device), for the user."""
        raise NotImplementedError

    # -------------------------------------------------------------- the interface
    def distance(self, points) -> np.ndarray:
        """Signed distances (N,) at points (N, dim)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        self.evaluations += len(p)
        if not len(p):
            return np.zeros(0, dtype=self.dtype)
        return self._distance(p)

    def color(self, points) -> np.ndarray:
        """Linear RGB material colours (N, 3) at points (N, dim)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        self.evaluations += len(p)
        if not len(p):
            return np.zeros((0, 3), dtype=self.dtype)
        return self._color(p)

    def gradient(self, points) -> np.ndarray:
        """The gradient (N, dim) with the step h = `normal_step`: in 3D by the tracer's
        tetrahedral stencil (4 points: sum over the corners k of TETRAHEDRON of k f(p + h k),
        over 4h), in 2D by central differences (4 points)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        if not len(p):
            return np.zeros((0, self.dim), dtype=self.dtype)
        h = normal_step(p)[:, None]
        ks = TETRAHEDRON if self.dim == 3 else np.concatenate([np.eye(2), -np.eye(2)])
        d = self.distance(np.concatenate([p + h * k for k in ks])).astype(np.float64)
        g = sum(k * d[i * len(p):(i + 1) * len(p), None] for i, k in enumerate(ks))
        return (g / ((ks[:, 0] ** 2).sum() * h)).astype(self.dtype)  # sum k k^T = 4I or 2I

    def lattice(self, origins, h: float, n: int) -> np.ndarray:
        """The distances on M bricks of n^dim lattice points: out[m, i, j(, k)] at
        origins[m] + h * (i, j(, k)), shape (M, n, ..., n)."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, self.dim)
        return self.distance(lattice_points(o, h, n)).reshape((len(o),) + (n,) * self.dim)


def band_of(frame: tuple, rows) -> tuple:
    """(rgba, aov) of a whole frame cut to the rows (y0, y1) (None: all of them); the oracle's
    bands (it traces the whole frame: it is the reference, not the fast path)."""
    if rows is None:
        return frame
    y0, y1 = rows
    return tuple(None if a is None else a[y0:y1] for a in frame)


def lattice_points(origins: np.ndarray, h: float, n: int) -> np.ndarray:
    """The points of `Field.lattice`, (M * n^dim, dim), in its order (the last axis fastest)."""
    dim = origins.shape[1]
    offsets = np.stack(np.meshgrid(*([np.arange(n)] * dim), indexing="ij"), -1).reshape(-1, dim)
    return (origins[:, None, :] + h * offsets[None, :, :]).reshape(-1, dim)


class PythonField(Field):
    """The oracle: numpy float64."""

    backend = "python"
    dtype = np.float64

    def __init__(self, scene, values: dict):
        super().__init__(scene, values)
        from .oracle.field import Field as Interpreter

        self._interp = Interpreter(values)

    def _distance(self, p):
        from .deep import run_deep

        return run_deep(self._interp.distance, self.scene.root, p)

    def _color(self, p):
        from .deep import run_deep
        from .oracle.field import default_material

        _, (rgb, _, _) = run_deep(self._interp.material, self.scene.root, p,
                                  default_material(len(p)))
        return rgb

    def trace(self, width, height, settings, progress=None, aov=True, rows=None):
        from .deep import run_deep
        from .oracle import trace

        return band_of(run_deep(trace.render, self.scene, width, height, self.values, settings),
                       rows)

    def describe(self) -> str:
        return "python (numpy float64 oracle)"


def field_of(scene, params: dict | None = None, backend: str = "opencl",
             device: str | None = None, engine: str | None = None,
             work: float | None = None, frames: bool = False) -> Field:
    """The scene's field with `params` (names to values; the rest keep their defaults; SdfError
    for a bad one) on `backend` (opencl or python). `work`: the points the job expects to
    evaluate, which lets OpenCL's `auto` engine choose (opencl/program.engine_for); `frames`:
    whether the job traces frames (render) or only evaluates the field, which OpenCL's `auto`
    weighs too (a field job builds no tracer)."""
    scene._need_root()
    values = scene.param_values(params)
    if backend == "python":
        return PythonField(scene, values)
    if backend == "opencl":
        from .opencl.field import OpenCLField

        return OpenCLField(scene, values, device=device, engine=engine, work=work,
                           frames=frames)
    from .scene import _unavailable

    _unavailable(backend)
