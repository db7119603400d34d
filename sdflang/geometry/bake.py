"""Baking a field into a narrow-band sparse grid (docs/geometry.md, "Bakes").

`bake(field, lattice, band)`:
1. the octree descent (lattice.descend) finds the bricks that may come within `band` cells of
   the surface, and the side of every brick it drops;
2. the bricks found are sampled (their own 8^dim samples, in chunks, so a progress line can
   follow), and a brick none of whose samples is within band*h of the surface, all on one side,
   is dropped too (marked in `sides`): the descent's test is conservative by a brick's
   half-diagonal, this one is exact, and it is what makes the memory follow the surface's
   area;
3. the kept values are clamped to ±band*h (rounded to float32, as every value). A dropped brick's samples are all farther than
   band*h on its side, so their clamped values are exactly side*band*h: the grid, expanded
   (kept bricks' values, every other sample side*band*h), *is* the dense lattice's clamped
   values, sample for sample;
4. `lipschitz`: a true bound of the gradient norm of the grid's trilinear interpolant. In a cell
   the interpolant's derivative along an axis is a bilinear blend of the cell's edge
   differences along that axis over h, so it is at most the largest of them over h; the norm is
   at most the Euclidean norm of those per-axis maxima. The bound is the largest over every
   cell that is not constant, i.e. every cell with a corner in a kept brick (the cells of kept
   bricks and the shell of cells around each). A cell takes its corners from the bricks'
   stored values (looked up, not evaluated again: the bound is of the very numbers in the
   file), side*band*h in a dropped brick; a cell with a corner past the grid's first or last
   brick is outside the grid and not counted.
"""
from __future__ import annotations

import itertools

import numpy as np

from .lattice import BRICK, Lattice, descend
from .sparse import SparseGrid

CHUNK = 1024  # bricks sampled per call (the progress line's step)
F16_MAX = float(np.finfo(np.float16).max)


def bake(field, lattice: Lattice, band: float = 3.0, colors: bool = False,
         progress=None) -> SparseGrid:
    """The sparse grid of `field` over `lattice` with a band of `band` cells (see the module's
    docstring). `progress(done, total)`, if given, is called in samples as the bricks are
    sampled. The grid's `meta` is left empty (Scene.bake fills it)."""
    lat, h = lattice, lattice.h
    dim = lat.dim
    limit = np.float32(band * h)  # the clamp, and the value of a dropped brick's samples
    coords, sides = descend(field, lat, band, signs=True)
    values = np.empty((len(coords),) + (BRICK,) * dim, dtype=np.float32)
    total = len(coords) * BRICK ** dim
    for start in range(0, len(coords), CHUNK):
        part = coords[start:start + CHUNK]
        values[start:start + len(part)] = field.lattice(lat.brick_origins(part), h, BRICK)
        if progress is not None:
            progress((start + len(part)) * BRICK ** dim, total)
    flat = values.reshape(len(values), BRICK ** dim)
    near = np.any(np.abs(flat) <= limit, axis=1)
    above, below = np.all(flat > 0, axis=1), np.all(flat < 0, axis=1)
    keep = near | ~(above | below)  # a brick far on both sides (only if L > 1) is kept
    drop = ~keep
    sides[tuple(coords[drop].T)] = np.where(above[drop], 1, -1).astype(np.int8)
    coords, values = coords[keep], values[keep]
    np.clip(values, -limit, limit, out=values)
    rgb = None
    if colors:
        from ..field import lattice_points

        rgb = np.empty(values.shape + (3,), dtype=np.float16)
        for start in range(0, len(coords), CHUNK):
            part = coords[start:start + CHUNK]
            c = field.color(lattice_points(lat.brick_origins(part), h, BRICK))
            c = np.clip(c, -F16_MAX, F16_MAX)  # a colour far above 1 stays finite
            rgb[start:start + len(part)] = c.reshape((len(part),) + (BRICK,) * dim + (3,))
    grid = SparseGrid(lat, float(band), coords.astype(np.int32), values, sides, 1.0, rgb, {})
    grid.lipschitz = interpolant_lipschitz(grid)
    return grid


# along an axis, for a neighbour at offset -1, 0, +1: where its samples go in a kept brick's
# shell block (BRICK + 2 samples, from the brick's sample -1) and which of its own they are
_DST = {-1: slice(0, 1), 0: slice(1, BRICK + 1), 1: slice(BRICK + 1, BRICK + 2)}
_SRC = {-1: slice(BRICK - 1, BRICK), 0: slice(0, BRICK), 1: slice(0, 1)}


def shells(grid: SparseGrid, rows: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The samples around the kept bricks `rows` (indices into grid.coords): (K, 10, ..., 10)
    float64, sample -1 to 8 of each brick along each axis: the brick's own values, then its
    neighbours' stored samples (a kept neighbour's values, side*band*h for a dropped one),
    NaN past the grid's first or last brick. `index`: the row of each kept brick, -1
    elsewhere, over lattice.bricks."""
    lat, dim = grid.lattice, grid.dim
    nb = np.array(lat.bricks)
    base = grid.coords[rows].astype(np.int64)
    out = np.full((len(rows),) + (BRICK + 2,) * dim, np.nan)
    limit = np.float64(np.float32(grid.band * lat.h))
    for offset in itertools.product((-1, 0, 1), repeat=dim):
        dst = (slice(None),) + tuple(_DST[o] for o in offset)
        src = tuple(_SRC[o] for o in offset)
        n = base + np.array(offset)
        inside = np.nonzero(np.all((n >= 0) & (n < nb), axis=1))[0]
        at = index[tuple(n[inside].T)]
        kept = at >= 0
        block = out[dst]  # a view of out
        block[inside[kept]] = grid.values[(at[kept],) + src]
        side = grid.sides[tuple(n[inside[~kept]].T)] * limit
        block[inside[~kept]] = side[(...,) + (None,) * dim]
    return out


def interpolant_lipschitz(grid: SparseGrid) -> float:
    """The bound of the module's docstring (1e-30 for a grid without a non-constant cell: the
    file format wants a positive number). Every cell that is not constant has a corner in a
    kept brick, so it is among the cells of some kept brick's shell (`shells`)."""
    dim, h = grid.dim, grid.lattice.h
    index = np.full(grid.lattice.bricks, -1, dtype=np.int64)
    index[tuple(grid.coords.T.astype(np.int64))] = np.arange(len(grid.coords))
    best = 1e-30
    every = slice(None)
    for start in range(0, len(grid.coords), CHUNK):
        c = shells(grid, np.arange(start, min(start + CHUNK, len(grid.coords))), index)
        total = np.zeros((len(c),) + (BRICK + 1,) * dim)
        for a in range(dim):
            d = np.abs(np.diff(c, axis=a + 1))  # edges along axis a
            # the largest of each cell's 2^(dim-1) edges along a (NaN, past the grid, stays)
            for b in range(dim):
                if b != a:
                    d = np.maximum(d[(every,) * (b + 1) + (slice(0, -1),)],
                                   d[(every,) * (b + 1) + (slice(1, None),)])
            total += (d / h) ** 2
        finite = total[np.isfinite(total)]
        if finite.size:
            best = max(best, float(np.sqrt(finite.max())))
    return best
