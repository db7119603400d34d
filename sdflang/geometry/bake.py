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
   brick is outside the grid and not counted;
5. with colours: the material colour at every sample of the kept bricks, and one colour for
   each brick dropped inside, at its centre (`inside_colors`), so that a shape's inside has its
   colour and not the grey of a bake without colours;
6. `clearance`: at every corner of the brick grid, |f|/L, a lower bound of the distance from
   there to the surface, which lets a tracer's bound grow with the distance far from the band
   (opencl/grid.py, `far_bounds`).
"""
from __future__ import annotations

import functools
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
        inside = inside_colors(field, lat, sides)
    grid = SparseGrid(lat, float(band), coords.astype(np.int32), values, sides, 1.0, rgb, {},
                      inside if colors else None, clearance(field, lat))
    grid.lipschitz = interpolant_lipschitz(grid)
    return grid


def brick_centres(lat: Lattice, coords: np.ndarray) -> np.ndarray:
    """The centres (M, dim) of the bricks `coords`: the middle of their samples,
    origin + h*(8b + 3.5)."""
    return lat.brick_origins(coords) + lat.h * (BRICK - 1) / 2


def clearance(field, lat: Lattice) -> np.ndarray:
    """At every corner b of the brick grid (0 to lat.bricks along each axis; float32, shape
    lat.bricks + 1), at origin + 8*h*b, a lower bound of the distance to the field's surface:
    |f|/L there (L the field's Lipschitz factor), rounded down to float16 (at most its largest
    finite value) — one evaluation a brick, 1/512 of the lattice's samples in 3D, and 2 bytes
    a brick: it is a bound, so float16's precision (0.1 %) costs only that much of it."""
    nb = tuple(n + 1 for n in lat.bricks)
    every = np.stack(np.meshgrid(*[np.arange(n) for n in nb], indexing="ij"), -1)
    out = np.empty(int(np.prod(nb)), dtype=np.float64)
    corners = lat.brick_origins(every.reshape(-1, lat.dim))
    step = CHUNK * BRICK ** lat.dim
    for start in range(0, len(corners), step):
        out[start:start + step] = np.abs(field.distance(corners[start:start + step]))
    out /= field.lipschitz
    np.minimum(out, F16_MAX, out=out)
    low = out.astype(np.float16)
    low = np.where(low > out, np.nextafter(low, np.float16(0)), low)
    return np.maximum(low, np.float16(0)).reshape(nb)


def inside_colors(field, lat: Lattice, sides: np.ndarray) -> np.ndarray:
    """The colour (float16, lat.bricks + (3,)) of every brick dropped inside: the field's
    colour at the centre of the brick's samples (one evaluation a brick; 0 for every other
    brick). A brick dropped inside is whole inside a shape and farther than the band from its
    surface, so the material there is, for a scene of solid materials, the one at its centre;
    a colour that varies inside a shape (a gradient, a blend) is sampled once a brick."""
    out = np.zeros(tuple(lat.bricks) + (3,), dtype=np.float16)
    inner = np.argwhere(sides < 0)
    if len(inner):
        centres = brick_centres(lat, inner)
        c = np.clip(field.color(centres), -F16_MAX, F16_MAX)
        out[tuple(inner.T)] = c.astype(np.float16)
    return out


def shells(grid: SparseGrid, rows: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The samples around the kept bricks `rows` (indices into grid.coords): (K, 10, ..., 10)
    float64, sample -1 to 8 of each brick along each axis: the brick's own values, then its
    neighbours' stored samples (a kept neighbour's values, side*band*h for a dropped one),
    NaN past the grid's first or last brick. `index`: the row of each kept brick, -1
    elsewhere, over lattice.bricks. One gather from the stored values (_shell_source) by
    the index of every shell sample (_shell_index)."""
    source = _shell_source(grid)
    return source[_shell_index(grid, rows, index)].astype(np.float64)


def _shell_source(grid: SparseGrid) -> np.ndarray:
    """Every stored sample, flat (float32), then the three values a shell sample may take
    besides: +band*h, -band*h (a dropped brick's, by its side) and NaN (past the grid)."""
    limit = np.float32(grid.band * grid.lattice.h)
    return np.concatenate([grid.values.reshape(-1),
                           np.array([limit, -limit, np.nan], dtype=np.float32)])


@functools.cache
def _shell_layout(dim: int):
    """For each of a shell's (BRICK + 2)^dim samples, in order: which of the 3^dim neighbours
    (offsets -1, 0, +1 along each axis, in itertools.product order) holds it, and its index
    among that brick's own BRICK^dim samples."""
    s = np.arange(-1, BRICK + 1)
    grids = np.meshgrid(*([s] * dim), indexing="ij")
    which = np.zeros(grids[0].shape, dtype=np.int64)
    local = np.zeros(grids[0].shape, dtype=np.int64)
    for g in grids:
        off = np.where(g < 0, 0, np.where(g >= BRICK, 2, 1))  # offset + 1
        which = which * 3 + off
        local = local * BRICK + (g - (off - 1) * BRICK)
    return which.reshape(-1), local.reshape(-1)


def _shell_index(grid: SparseGrid, rows: np.ndarray, index: np.ndarray) -> np.ndarray:
    """The index into _shell_source of every shell sample of the kept bricks `rows`:
    (K, 10, ..., 10) int64."""
    lat, dim = grid.lattice, grid.dim
    nb = np.array(lat.bricks)
    total = grid.values.size
    which, local = _shell_layout(dim)
    base = grid.coords[rows].astype(np.int64)
    offsets = np.array(list(itertools.product((-1, 0, 1), repeat=dim)))
    n = base[:, None, :] + offsets[None, :, :]  # (K, 3^dim, dim) neighbour bricks
    inside = np.all((n >= 0) & (n < nb), axis=2)
    at = np.full(inside.shape, -1, dtype=np.int64)
    at[inside] = index[tuple(n[inside].T)]
    start = np.full(inside.shape, total + 2, dtype=np.int64)  # NaN: past the grid
    kept = at >= 0
    start[kept] = at[kept] * BRICK ** dim
    dropped = inside & ~kept
    side = grid.sides[tuple(n[dropped].T)]
    start[dropped] = np.where(side > 0, total, total + 1)
    small = np.int32 if total + 3 < 2 ** 31 else np.int64  # (half the bytes to gather by)
    out = start.astype(small)[:, which]
    out += (kept[:, which] * local.astype(small)[None, :])
    return out.reshape((len(rows),) + (BRICK + 2,) * dim)


def interpolant_lipschitz(grid: SparseGrid) -> float:
    """The bound of the module's docstring (1e-30 for a grid without a non-constant cell: the
    file format wants a positive number). Every cell that is not constant has a corner in a
    kept brick, so it is among the cells of some kept brick's shell (`shells`). The arithmetic
    is float64 throughout (a difference of float32 values is exact there), in place, over
    chunks of bricks small enough to stay in the processor's cache."""
    dim, h = grid.dim, grid.lattice.h
    index = np.full(grid.lattice.bricks, -1, dtype=np.int64)
    index[tuple(grid.coords.T.astype(np.int64))] = np.arange(len(grid.coords))
    source = _shell_source(grid)
    best = 1e-30
    for start in range(0, len(grid.coords), LIPSCHITZ_CHUNK):
        rows = np.arange(start, min(start + LIPSCHITZ_CHUNK, len(grid.coords)))
        c = source[_shell_index(grid, rows, index)].astype(np.float64)
        total = None
        for a in range(dim):
            d = _edge_max(c, a, dim)
            np.divide(d, h, out=d)
            np.multiply(d, d, out=d)
            if total is None:
                total = d
            else:
                total += d
        # a cell with a corner past the grid (NaN) is not counted: fmax passes over NaN
        top = float(np.fmax.reduce(total, axis=None))
        if top == top:  # (NaN when every cell of the chunk has such a corner)
            best = max(best, float(np.sqrt(top)))
    return best


LIPSCHITZ_CHUNK = 256  # bricks at a time: their shells, 2 MB of float64


def _edge_max(c: np.ndarray, a: int, dim: int) -> np.ndarray:
    """For every cell of the shells `c` (K, 10, ..., 10), the largest |difference| of its
    2^(dim-1) edges along axis a, (K, 9, ..., 9); NaN where one of them has a NaN end."""
    ax = a + 1
    lo = (slice(None),) * ax
    d = np.subtract(c[lo + (slice(1, None),)], c[lo + (slice(0, -1),)])
    np.abs(d, out=d)
    for b in range(dim):
        if b != a:
            bx = (slice(None),) * (b + 1)
            d = np.maximum(d[bx + (slice(0, -1),)], d[bx + (slice(1, None),)])
    return d
