"""A bake's field on OpenCL: the third kind of program beside a scene's compiled code and the
tape. Its scene is kernels/grid.cl, which samples a baked grid (geometry/sparse.py) from the
buffer T, so that the field's kernels (field.cl) and the tracer (trace.cl) run on it unchanged;
one program per dimension serves every bake (built once per machine, like the tape).

`grid_buffer` lays the grid out in T (the layout: kernels/grid.cl's header); `GridProgram` is
the scene program (scene_program.SceneProgram) of a bake; `GridField` its `Field`.
"""
from __future__ import annotations

import hashlib
import math

import numpy as np

from ..geometry.lattice import BRICK
from ..resources import read_text
from .field import ProgramField
from .scene_program import SceneProgram

HEADER = 16  # floats before the brick table (kernels/grid.cl, GRID_HEADER)
GAP_CAP = 1e30  # a brick with no kept brick anywhere: a step past any scene, never inf
_SOURCES: dict = {}  # dim -> (text, sha256)


def grid_program(dim: int) -> tuple[str, str]:
    """The grid program's text for bakes of dimension `dim` and its sha256: the library, the
    grid's scene functions, the field's kernels and the tracer."""
    cached = _SOURCES.get(dim)
    if cached is None:
        from .program import _kernels, _library

        parts = _library("")
        parts.append(f"// ---- a baked grid as the scene\n#define SCENE_{dim}D 1\n"
                     "// ---- kernels/grid.cl\n" + read_text("kernels", "grid.cl"))
        text = "\n".join(parts + _kernels())
        cached = _SOURCES[dim] = (text, hashlib.sha256(text.encode()).hexdigest())
    return cached


def brick_bounds(sampler) -> np.ndarray:
    """Per brick, a lower bound of the distance from any of its points to the zero set of the
    grid's interpolant: the gap to the nearest kept brick (Sampler.gap) less sqrt(dim) * h,
    since a cell with a kept corner reaches at most one cell below its kept brick along each
    axis; 0 for kept bricks and their neighbours."""
    slack = math.sqrt(sampler.dim) * sampler.h
    return np.minimum(np.maximum(sampler.gap - slack, 0.0), GAP_CAP)


def far_bounds(grid) -> np.ndarray:
    """At every corner of the brick grid (shape lat.bricks + 1, float64), K_i = its clearance
    less sqrt(dim) * h (-GAP_CAP, no bound, for a bake without `clearance`), so that at a point
    p of the brick with corners q_i and trilinear weights w_i (p's position in the brick,
    t = (p - its first corner) / (8h) per axis), the distance from p to the zero set of the
    grid's interpolant is at least

        sum_i w_i K_i - 8h * sqrt(sum over the axes of t(1 - t))       (`far_bound`)

    - the clearance C_i bounds the distance from q_i to the field's surface Z, so (a distance
      is 1-Lipschitz) dist(p, Z) >= C_i - |p - q_i| for every i, hence >= any blend of these:
      sum_i w_i C_i - sum_i w_i |p - q_i|; and sum_i w_i |p - q_i| <=
      sqrt(sum_i w_i |p - q_i|^2) (Jensen), which for trilinear weights is
      8h * sqrt(sum_a t_a (1 - t_a)) (the weights are a product over the axes; along one, the
      mean square of (1 - t) * (8h t)^2 + t * (8h (1 - t))^2 = (8h)^2 t (1 - t));
    - every point z of the interpolant's zero set lies in a cell with corners of both signs (or
      a zero corner): a cell whose corners have one strict sign has a blend of that sign
      throughout, and beyond the samples the value is positive. The samples have the field's
      signs (a clamp and a rounding to float32 keep a sign; a dropped brick's samples are all
      on its side), so the field changes sign on the segment between two corners of that
      cell: Z meets the cell, within sqrt(dim) * h (its diagonal) of z;
    so the distance from p to the zero set is at least the line above. It is continuous across
    the bricks' faces (the weights of the corners off a face vanish on it, t(1 - t) too), so a
    tracer's steps far from the band grow smoothly with the distance, where the other bounds
    stop at band * h / L and a brick's gap."""
    corners = tuple(n + 1 for n in grid.lattice.bricks)
    if grid.clearance is None:
        return np.full(corners, -GAP_CAP)
    return grid.clearance.astype(np.float64) - math.sqrt(grid.dim) * grid.lattice.h


def far_bound(grid, table, points) -> np.ndarray:
    """The bound of far_bounds at points (N, dim) inside the samples' hull, from its `table`
    (float64; what kernels/grid.cl computes in float32)."""
    lat = grid.lattice
    u = (np.asarray(points, dtype=np.float64) - np.asarray(lat.origin)) / lat.h
    nb = np.array(lat.bricks)
    b = np.minimum(np.floor(u / BRICK).astype(np.int64), nb - 1)
    t = u / BRICK - b
    acc = 0.0
    for corner in np.ndindex(*(2,) * grid.dim):
        c = np.asarray(corner)
        w = np.prod(np.where(c, t, 1.0 - t), axis=1)
        acc = acc + w * table[tuple((b + c).T)]
    return acc - BRICK * lat.h * np.sqrt(np.sum(t * (1.0 - t), axis=1))


def grid_buffer(grid, sampler) -> np.ndarray:
    """T for the grid program (float32): kernels/grid.cl's layout."""
    lat, dim = grid.lattice, grid.dim
    nb = int(np.prod(lat.bricks))
    m = len(grid.coords)
    nc = int(np.prod([n + 1 for n in lat.bricks]))
    values_at = HEADER + 2 * nb + nc
    head = np.zeros(HEADER, dtype=np.float64)
    head[0:dim] = lat.origin
    head[3] = lat.h
    head[4:4 + dim] = lat.samples
    head[7:7 + dim] = lat.bricks
    head[10] = np.float32(grid.band * lat.h)
    head[11] = grid.lipschitz
    head[12] = 1.0 if grid.colors is not None else 0.0
    head[13] = values_at
    head[14] = m
    halves_end = 2 * (values_at + m * BRICK ** dim) + 3 * (m * BRICK ** dim + nb)
    if values_at >= 2 ** 24 or max(halves_end, 3 * (values_at + m * BRICK ** dim)) >= 2 ** 31:
        from .. import diagnostics as dg

        raise dg.SdfError([dg.LimitError(None, f"the bake's {m} bricks ({nb} in all) are more "
                                         f"than the OpenCL grid program addresses",
                                         help="use --backend python, or bake coarser")])
    rows = np.where(grid.sides < 0, -2.0, -1.0).astype(np.float32)
    if m:
        rows[tuple(grid.coords.T.astype(np.int64))] = np.arange(m, dtype=np.float32)
    # the far bounds' corners rounded down to float32 (they stay lower bounds)
    cb = far_bounds(grid)
    cb32 = cb.astype(np.float32)
    cb32 = np.where(cb32 > cb, np.nextafter(cb32, np.float32(-np.inf)), cb32)
    parts = [head.astype(np.float32), rows.ravel(), brick_bounds(sampler).astype(np.float32).ravel(),
             cb32.ravel(), grid.values.astype(np.float32).ravel()]
    if grid.colors is not None:
        halves = np.concatenate([np.ascontiguousarray(grid.colors, dtype=np.float16).ravel(),
                                 sampler.fill_colors.astype(np.float16).ravel()])
        if len(halves) % 2:
            halves = np.concatenate([halves, np.zeros(1, np.float16)])
        parts.append(halves.view(np.float32))
    return np.concatenate(parts)


class GridProgram(SceneProgram):
    """The scene program of a bake (`scene`: a geometry.bakeview.BakeScene): the grid program
    for its dimension, T the grid's buffer, U the bake's settings."""

    def __init__(self, scene, device: str | None = None, lanes: int | None = None):
        from . import runtime

        self.scene = scene
        self.values = {}
        self.rt = runtime.get_runtime(device)
        self.engine = "grid"
        self.lanes = lanes or self.rt.lanes
        self.queue = self.rt.queue  # the runtime's queue (SceneProgram's)
        self._kernels = {}
        self._field_u = None
        self._tape = None

    @property
    def tape(self):
        """T: the grid (grid_buffer), made once."""
        if self._tape is None:
            self._tape = self._const(grid_buffer(self.scene.grid, self.scene.sampler))
        return self._tape


class GridField(ProgramField):
    """A bake's field on OpenCL (float32): the grid's values, colours and gradients at points
    (the field's kernels over kernels/grid.cl) and frames traced over it."""

    engine = "grid"

    def __init__(self, scene, device: str | None = None):
        super().__init__(scene, {})
        self.device = device
        self.program = GridProgram(scene, device=device)
        self.box = scene.box
        self.lipschitz = scene.grid.lipschitz
