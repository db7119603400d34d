"""The lattice every geometry job samples, and the octree descent that finds its bricks near the
surface without sampling the whole box (docs/geometry.md, "The lattice" and "The descent").

A box (lo, hi) and a cell size h give the lattice: along each axis the box holds n = ceil(extent
/ h) cells of size h, centred on the box, and a sample sits at each cell's centre; one more
sample on each side lies outside the box (the padding that lets a mesh close on the box's
faces). Sample index 0 is the padding sample below the box, so sample i of axis a is at
`origin[a] + i * h` and there are n + 2 samples along the axis.

The samples are grouped in bricks of BRICK^dim cells: brick b (integer coordinates) holds the
cells between samples BRICK*b and BRICK*(b+1), i.e. its (BRICK+1)^dim corners, and its own
BRICK^dim samples start at sample BRICK*b.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import diagnostics as dg

BRICK = 8  # cells along each side of a brick


@dataclass(frozen=True)
class Lattice:
    dim: int
    lo: tuple  # the box
    hi: tuple
    h: float  # the cell size: the distance between neighbouring samples
    origin: tuple  # where sample index 0 is, along each axis
    samples: tuple  # samples along each axis, the two outside the box included

    @property
    def bricks(self) -> tuple:
        """Bricks along each axis: enough that every sample is one of a brick's own (the last
        brick may reach past the last sample, and hold no cell)."""
        return tuple(-(-s // BRICK) for s in self.samples)

    @property
    def cells(self) -> tuple:
        """Cells inside the box along each axis (samples minus the two outside)."""
        return tuple(s - 2 for s in self.samples)

    def brick_origins(self, coords: np.ndarray) -> np.ndarray:
        """World positions (M, dim) of the first sample of the bricks `coords` (M, dim)."""
        return np.asarray(self.origin) + self.h * BRICK * np.asarray(coords, dtype=np.float64)

    def box_distance(self, p: np.ndarray) -> np.ndarray:
        """The exact signed distance from points (N, dim) to the box."""
        lo, hi = np.asarray(self.lo), np.asarray(self.hi)
        q = np.abs(p - (lo + hi) / 2) - (hi - lo) / 2
        return (np.linalg.norm(np.maximum(q, 0.0), axis=-1)
                + np.minimum(q.max(axis=-1), 0.0))

    def inside(self, coords: np.ndarray, n: int) -> np.ndarray:
        """Whether every one of the n^dim samples of each brick from sample BRICK*coords lies
        strictly inside the box (so that clipping by the box changes none of them)."""
        first = np.asarray(coords) * BRICK
        return np.all((first >= 1) & (first + n - 1 <= np.asarray(self.samples) - 2), axis=1)


def lattice_for(box, dim: int, voxel: float | None = None,
                resolution: int | None = None) -> Lattice:
    """The lattice over `box` ((lo, hi), finite) with cells of size `voxel`, or `resolution`
    cells along the box's longest side. SdfError (usage) for a bad size."""
    lo = tuple(float(x) for x in box[0][:dim])
    hi = tuple(float(x) for x in box[1][:dim])
    extent = [b - a for a, b in zip(lo, hi)]
    if min(extent) <= 0 or not all(math.isfinite(e) for e in extent):
        raise dg.SdfError([dg.UsageErr(None, "the box is empty: each of its upper corner's "
                                       "coordinates must be above the lower corner's")])
    if voxel is None:
        h = max(extent) / resolution
    else:
        h = float(voxel)
    cells = [max(1, math.ceil(e / h - 1e-9)) for e in extent]
    origin = tuple((a + b) / 2 - h * (n + 1) / 2 for a, b, n in zip(lo, hi, cells))
    return Lattice(dim, lo, hi, h, origin, tuple(n + 2 for n in cells))


def _slack(field, centres: np.ndarray) -> np.ndarray:
    """How far a float32 evaluation may be off at these points (0 for the float64 oracle)."""
    if np.dtype(field.dtype) == np.float64:
        return np.zeros(len(centres))
    return 1e-5 * (1.0 + np.abs(centres).max(axis=1))


def descend(field, lat: Lattice, band: float, clip: bool = False, progress=None,
            signs: bool = False):
    """The bricks (M, dim) int32, in lexicographic order, that may hold a point within `band`
    cells of the surface: from a node covering every brick, each level keeps the children of
    the nodes kept, and a node is dropped when the value g at its centre c proves the surface
    cannot come within band of it, |g(c)| > L * (half its diagonal) + band * h (L the field's
    Lipschitz factor, plus float32's error where the field is float32). g is the field, or with
    `clip` the field cut by the box, max(f, box distance). `progress(level, levels)` is called
    after each level. With `signs`, also the side of the surface of every brick dropped: an
    int8 array over all bricks (lat.bricks), -1 inside, +1 outside, 0 for a brick kept."""
    dim, h = lat.dim, lat.h
    nb = np.array(lat.bricks)
    levels = max(0, math.ceil(math.log2(nb.max()))) if nb.max() > 1 else 0
    nodes = np.zeros((1, dim), dtype=np.int64)
    side = np.zeros(lat.bricks, dtype=np.int8) if signs else None
    children = np.stack(np.meshgrid(*([np.arange(2)] * dim), indexing="ij"), -1).reshape(-1, dim)
    for level in range(levels, -1, -1):
        size = BRICK * (1 << level)  # cells along a node's side
        nodes = nodes[np.all(nodes * (1 << level) < nb, axis=1)]
        centres = np.asarray(lat.origin) + h * size * (nodes + 0.5)
        g = field.distance(centres).astype(np.float64)
        if clip:
            g = np.maximum(g, lat.box_distance(centres))
        reach = field.lipschitz * h * size * math.sqrt(dim) / 2 + band * h
        near = np.abs(g) <= reach + _slack(field, centres)
        if side is not None and not near.all():
            _mark_sides(side, nodes[~near], np.where(g[~near] > 0, 1, -1), 1 << level)
        nodes = nodes[near]
        if progress is not None:
            progress(levels - level + 1, levels + 1)
        if level:
            nodes = (nodes[:, None, :] * 2 + children[None, :, :]).reshape(-1, dim)
    order = np.lexsort(nodes.T[::-1]) if len(nodes) else np.zeros(0, dtype=np.int64)
    kept = nodes[order].astype(np.int32)
    return (kept, side) if signs else kept


def _mark_sides(side: np.ndarray, nodes: np.ndarray, signs: np.ndarray, span: int) -> None:
    """Set the bricks of the dropped `nodes` (span^dim bricks each, from span*node) to their
    `signs` in `side`, in place: on a grid of nodes, blown up to bricks (the nodes dropped at
    different levels never overlap, and every brick of theirs is 0 before)."""
    if span == 1:
        side[tuple(nodes.T)] = signs
        return
    coarse = np.zeros(tuple(-(-b // span) for b in side.shape), dtype=np.int8)
    coarse[tuple(nodes.T)] = signs
    for axis in range(side.ndim):
        coarse = np.repeat(coarse, span, axis=axis)
    side += coarse[tuple(slice(0, b) for b in side.shape)]


def brick_values(field, lat: Lattice, coords: np.ndarray, n: int = BRICK + 1,
                 clip: bool = False) -> np.ndarray:
    """The field's values on the n^dim samples from sample BRICK*coords of each brick,
    (M, n, ..., n) in the field's dtype; with `clip`, cut by the box (only bricks that reach
    its faces are recomputed)."""
    values = field.lattice(lat.brick_origins(coords), lat.h, n)
    if clip and len(coords):
        edge = ~lat.inside(coords, n)
        if edge.any():
            from ..field import lattice_points

            p = lattice_points(lat.brick_origins(coords[edge]), lat.h, n)
            cut = lat.box_distance(p).reshape((-1,) + (n,) * lat.dim)
            values[edge] = np.maximum(values[edge], cut.astype(values.dtype))
    return values
