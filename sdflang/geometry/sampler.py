"""Sampling a bake (sparse.SparseGrid) anywhere: the field a baked grid stands for, in numpy
float64 (docs/geometry.md, "Sampling a bake").

- A sample of a brick that was kept is its stored value; a sample of a dropped brick is the
  clamped background, side * band * h (side -1 inside, +1 outside) — which is what the clamped
  field is there, since every sample of a dropped brick is farther than the band.
- With colours, a kept brick's sample has its stored colour, a sample of a brick dropped
  inside the brick's one colour (`inside_colors`), any other sample grey (0.8); they are
  interpolated as the values are.
- Between samples the value is the trilinear (bilinear in 2D) interpolation of the cell's
  corners.
- Beyond the samples (outside the hull of the lattice's samples, which lies outside the box
  sampled) the grid knows nothing: the value is the background, band * h, plus the distance
  to the hull — the grid is empty there.
- `skip(points)`: a lower bound of the distance to the surface at points in dropped bricks
  (0 elsewhere): every surface point lies in a kept brick, so the distance from a point to
  the nearest kept brick's box bounds it. It lets a tracer cross empty space in long steps.
"""
from __future__ import annotations

import numpy as np

from .lattice import BRICK
from .sparse import SparseGrid


class Sampler:
    def __init__(self, grid: SparseGrid):
        self.grid = grid
        lat = grid.lattice
        self.dim = lat.dim
        self.h = lat.h
        self.origin = np.asarray(lat.origin, dtype=np.float64)
        self.samples = np.asarray(lat.samples, dtype=np.int64)
        self.background = grid.band * lat.h
        self.index = np.full(lat.bricks, -1, dtype=np.int64)
        if len(grid.coords):
            self.index[tuple(grid.coords.T.astype(np.int64))] = np.arange(len(grid.coords))
        self.side = np.where(grid.sides < 0, -1.0, 1.0)
        self.gap = _brick_gaps(self.index >= 0) * (BRICK * lat.h)
        # the colour of a dropped brick's samples (bricks + (3,), float16 as stored, in
        # float64): its inside_colors for a brick dropped inside, else grey 0.8 (and for every
        # brick of a bake without them)
        fill = np.full(self.index.shape + (3,), 0.8, dtype=np.float16)
        if grid.inside_colors is not None:
            inner = grid.sides < 0
            fill[inner] = grid.inside_colors[inner]
        self.fill_colors = fill.astype(np.float64)

    def _corner(self, s: np.ndarray, table: np.ndarray, fill: np.ndarray) -> np.ndarray:
        """The values (N, ...) of samples s (N, dim) from `table` (a kept brick's row), else
        `fill` (per brick)."""
        b = s // BRICK
        local = s - b * BRICK
        bt = tuple(b.T)
        row = self.index[bt]
        kept = row >= 0
        out = np.empty((len(s),) + table.shape[1 + self.dim:], dtype=np.float64)
        if kept.any():
            out[kept] = table[(row[kept],) + tuple(local[kept].T)]
        if (~kept).any():
            out[~kept] = fill[tuple(b[~kept].T)]
        return out

    def _interpolate(self, points, table, fill):
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        u = (p - self.origin) / self.h
        top = self.samples - 1
        uc = np.clip(u, 0.0, top)
        i0 = np.minimum(np.floor(uc).astype(np.int64), top - 1)
        t = uc - i0
        acc = 0.0
        for corner in np.ndindex(*(2,) * self.dim):
            c = np.asarray(corner)
            w = np.prod(np.where(c, t, 1.0 - t), axis=1)
            v = self._corner(i0 + c, table, fill)
            acc = acc + (w[:, None] * v if v.ndim > 1 else w * v)
        outside = np.linalg.norm((u - uc) * self.h, axis=1)
        return acc, outside

    def distance(self, points) -> np.ndarray:
        """The grid's field at points (N, dim), float64."""
        d, outside = self._interpolate(points, self.grid.values, self.side * self.background)
        return np.where(outside > 0, self.background + outside, d)

    def color(self, points) -> np.ndarray:
        """The interpolated linear RGB colours (N, 3): a kept brick's sample has its own, a
        sample of a brick dropped inside its brick's `inside_colors` (grey 0.8 in a bake made
        before there were any), any other grey 0.8 — and all grey where the bake has none."""
        if self.grid.colors is None:
            return np.full((len(np.asarray(points).reshape(-1, self.dim)), 3), 0.8)
        rgb, _ = self._interpolate(points, self.grid.colors.astype(np.float64),
                                   self.fill_colors)
        return rgb

    def skip(self, points) -> np.ndarray:
        """A lower bound (N,) of the distance to the surface at points: the gap to the nearest
        kept brick for a point in a dropped brick, else 0."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        b = np.floor((p - self.origin) / (self.h * BRICK)).astype(np.int64)
        inside = np.all((b >= 0) & (b < np.array(self.index.shape)), axis=1)
        out = np.zeros(len(p))
        bi = tuple(b[inside].T)
        out[inside] = self.gap[bi]
        return out


def _brick_gaps(kept: np.ndarray) -> np.ndarray:
    """For every brick, the distance (in bricks) from its box to the nearest kept brick's box:
    0 for a kept brick or one touching a kept brick, and inf when there is none. Computed
    exactly on the brick grid (for boxes on a unit grid, the gap between two is the length of
    (|di| - 1)+ over the axes: a separable minimum of squared gaps, one axis at a time)."""
    if not kept.any():
        return np.full(kept.shape, np.inf)
    big = float(sum(kept.shape) ** 2 * 4)
    g = np.where(kept, 0.0, big)
    for axis in range(kept.ndim):
        g = _axis_min(g, axis, big)
    return np.sqrt(g)


def _axis_min(g: np.ndarray, axis: int, big: float) -> np.ndarray:
    """out[i] = min_j g[j] + max(|i - j| - 1, 0)^2 along `axis` (a brute-force minimum over j,
    fine for the few hundred bricks of an axis)."""
    n = g.shape[axis]
    idx = np.arange(n)
    cost = np.maximum(np.abs(idx[:, None] - idx[None, :]) - 1, 0).astype(np.float64) ** 2
    moved = np.moveaxis(g, axis, -1)  # (..., n)
    out = np.full(moved.shape, big)
    for j in range(n):
        np.minimum(out, moved[..., j:j + 1] + cost[j], out=out)
    return np.moveaxis(out, -1, axis)
