"""The outlines of a 2D scene by marching squares on the sparse lattice (docs/geometry.md,
"Contours").

1. The quadtree descent (lattice.descend, with the field cut by the box) keeps the tiles (bricks
   of 8x8 cells) near the outline; their 9x9 corner values are sampled (brick_values), and a
   sample that several tiles share takes one tile's value in all of them (`_share`), so that
   neighbouring tiles always agree on which side of the outline it is.
2. Marching squares, vectorised over the cells the outline crosses: a sample is inside when its
   value is < 0 (a value of exactly 0 counts as outside). A saddle cell (two opposite corners
   inside, the other two outside) is resolved by the exact (cut) field at the cell's centre:
   if the centre is inside, the two inside corners are joined through it.
3. One point per lattice edge the outline crosses, shared by the two cells beside it (a global
   edge key): first by linear interpolation, then refined along the edge by regula falsi
   (the Illinois variant), then bisection, on the exact cut field until |f| <= TOLERANCE * h.
4. Every segment leaves the inside on its left, so the segments chain into closed polylines
   counter-clockwise around the inside and clockwise around holes. The chaining is vectorised
   too: the successor of every point is one array, its cycles are labelled by pointer jumping
   (the smallest point index of each cycle) and each point's place in its cycle is found by
   list ranking.
5. Colours: the material just inside each outer path (at the midpoint between the path's
   point with the deepest inside sample and that sample); a hole takes the colour of the
   outline directly around it, so that every filled region is one colour (the SVG writer's
   even-odd fill depends on it).
"""
from __future__ import annotations

import time

import numpy as np

from .lattice import BRICK, Lattice, brick_values, descend
from .types import Contours

# the descent's band: none is needed, since a tile with a crossed edge holds a zero of the cut
# field (on the edge), so the value at its centre is within L times its half-diagonal (and the
# descent allows for float32's error itself)
BAND = 0.0
TOLERANCE = 1e-3  # refine each point until |f| <= TOLERANCE * h
SECANT_STEPS = 4  # regula falsi steps, then bisection for the points not yet within TOLERANCE
MAX_STEPS = 16  # (the cut field can be flat along an edge next to the box: secants crawl there)

# The corners of a cell (i, j) counter-clockwise, and its edges: edge k joins the samples
# EDGE_CORNERS[k] (from the lower sample index to the higher); bit k of a cell's case is set
# when corner k is inside.
CORNERS = ((0, 0), (1, 0), (1, 1), (0, 1))
EDGE_CORNERS = ((0, 1), (1, 2), (3, 2), (0, 3))  # bottom, right, top, left
_MID = np.array([(0.5, 0.0), (1.0, 0.5), (0.5, 1.0), (0.0, 0.5)])


def _segments_table() -> np.ndarray:
    """SEGMENTS[case, centre_inside] = up to two segments (edge_from, edge_to), -1 where
    none: each one leaves the inside corners on its left."""
    table = np.full((16, 2, 2, 2), -1, dtype=np.int8)
    for case in range(16):
        inside = [bool(case >> k & 1) for k in range(4)]
        crossed = [k for k, (a, b) in enumerate(EDGE_CORNERS) if inside[a] != inside[b]]
        for centre in (False, True):
            if len(crossed) == 2:
                pairs = [tuple(crossed)]
            elif len(crossed) == 4:  # a saddle: cut off the corners on the centre's other side
                pairs = [tuple(k for k in range(4) if c in EDGE_CORNERS[k])
                         for c in range(4) if inside[c] != centre]
            else:
                pairs = []
            for s, (a, b) in enumerate(pairs):
                # a corner that the segment cuts off, or any inside corner: on the left if inside
                c = next(c for c in range(4) if c in EDGE_CORNERS[a] and c in EDGE_CORNERS[b]) \
                    if len(crossed) == 4 else next(c for c in range(4) if inside[c])
                d = _MID[b] - _MID[a]
                r = np.array(CORNERS[c]) - _MID[a]
                left = d[0] * r[1] - d[1] * r[0] > 0
                if left != inside[c]:
                    a, b = b, a
                table[case, int(centre), s] = (a, b)
    return table


SEGMENTS = _segments_table()


def contours(field, lat: Lattice, progress=None) -> Contours:
    """The closed outlines of the 2D `field` over the lattice `lat` (the field cut by the box,
    so a shape the box cuts is closed on it). `progress(done, total)` is called after each
    phase. An empty result (no outline in the box) has no paths; the caller decides."""
    if field.dim != 2 or lat.dim != 2:
        raise ValueError("contours are made of 2D fields")
    clock = time.perf_counter
    start, evals0 = clock(), field.evaluations
    h = lat.h
    origin = np.asarray(lat.origin, dtype=np.float64)
    times = {}

    def phase(name, t0, done):
        times[name] = clock() - t0
        if progress is not None:
            progress(done, 5)
        return clock()

    t = start
    coords = descend(field, lat, BAND, clip=True)
    t = phase("descend", t, 1)
    values = brick_values(field, lat, coords, n=BRICK + 1, clip=True).astype(np.float64)
    _share(coords, values, lat.bricks)
    t = phase("values", t, 2)

    # ---- the cells the outline crosses, their cases and segments
    n = BRICK + 1
    ins = (values < 0).view(np.uint8)
    case = (ins[:, :-1, :-1] | ins[:, 1:, :-1] << 1 | ins[:, 1:, 1:] << 2
            | ins[:, :-1, 1:] << 3).reshape(-1)
    crossed = np.flatnonzero((case != 0) & (case != 15))
    case = case[crossed]
    m, r = np.divmod(crossed, BRICK * BRICK)
    i, j = np.divmod(r, BRICK)
    flat = m * n * n + i * n + j  # each cell's first corner in values.ravel()
    gx = BRICK * coords[m, 0].astype(np.int64) + i
    gy = BRICK * coords[m, 1].astype(np.int64) + j
    saddle = np.flatnonzero((case == 5) | (case == 10))
    centre = np.zeros(len(case), dtype=np.int64)
    if len(saddle):
        c = origin + h * (np.stack([gx[saddle], gy[saddle]], axis=1) + 0.5)
        centre[saddle] = _cut(field, lat, c) < 0
    seg = SEGMENTS[case, centre]  # (C, 2 segments, 2 ends)
    cell, slot = np.nonzero(seg[:, :, 0] >= 0)
    ends = seg[cell, slot].astype(np.int64)  # (S, 2) edge numbers
    # an edge's key: twice its first sample's global number, plus 1 for an edge along y
    stride = BRICK * lat.bricks[1] + 2
    first_sample = np.array([0, stride, 1, 0])[ends]  # from the cell's first corner
    keys = 2 * ((gx * stride + gy)[cell][:, None] + first_sample) + (ends & 1)
    t = phase("cells", t, 3)

    # ---- one point per crossed edge, refined on the exact field
    unique, first, inverse = _unique(keys.ravel())
    edge = ends.ravel()[first]
    at = flat[cell[first // 2]]
    offset = np.array([(0, n), (n, n + 1), (1, n + 1), (0, 1)])[edge]  # EDGE_CORNERS in values
    v = values.reshape(-1)
    ev = np.stack([v[at + offset[:, 0]], v[at + offset[:, 1]]], axis=1)  # (P, 2) at its ends
    base = unique >> 1
    a = origin + h * np.stack([base // stride, base % stride], axis=1)
    step = np.where((unique & 1)[:, None] == 0, (h, 0.0), (0.0, h))
    tt = _refine(field, lat, a, step, ev[:, 0], ev[:, 1])
    points = a + tt[:, None] * step
    t = phase("points", t, 4)

    # ---- chain the segments into closed paths, and their colours
    seg_pts = inverse.reshape(-1, 2)
    paths, order, label = _chain(seg_pts[:, 0], seg_pts[:, 1], points)
    deep = np.minimum(ev[:, 0], ev[:, 1])
    inner = np.where((ev[:, 0] < 0)[:, None], a, a + step)
    colors = _colors(field, paths, points, order, label, deep, inner)
    times["chain"] = clock() - t
    if progress is not None:
        progress(5, 5)
    stats = {"voxel": h, "tiles": int(len(coords)), "cells": int(len(case)),
             "saddles": int(len(saddle)), "points": int(sum(len(p) for p in paths)),
             "paths": len(paths),
             "evaluations": int(field.evaluations - evals0), "seconds": clock() - start,
             "phases": times}
    return Contours(paths, colors, (lat.lo, lat.hi), stats=stats)


def _unique(keys: np.ndarray):
    """np.unique(keys, return_index=True, return_inverse=True) without its stable sort (any
    occurrence serves as the first: both cells beside an edge hold the same values)."""
    perm = np.argsort(keys)
    ks = keys[perm]
    new = np.empty(len(ks), dtype=bool)
    new[:1] = True
    np.not_equal(ks[1:], ks[:-1], out=new[1:])
    ids = np.cumsum(new) - 1
    inverse = np.empty(len(ks), dtype=np.int64)
    inverse[perm] = ids
    return ks[new], perm[new], inverse


def _cut(field, lat: Lattice, p: np.ndarray) -> np.ndarray:
    """The field cut by the box at points (N, 2), float64."""
    return np.maximum(field.distance(p).astype(np.float64), lat.box_distance(p))


def _share(coords: np.ndarray, v: np.ndarray, bricks: tuple) -> None:
    """Give every sample that several tiles hold one value in all of them: that of the tile
    that owns it (holds it among its own 8x8 samples) when that tile is kept, else, for a
    tile's corner, that of the first kept one of the others in a fixed order (the tile below
    the owner, then the one left of it, then the one diagonally below and left). In place on
    v (M, 9, 9)."""
    if not len(coords):
        return
    ny = bricks[1] + 2
    key = (coords[:, 0].astype(np.int64) + 1) * ny + coords[:, 1] + 1  # ascending (lexsorted)

    def look(dx, dy):
        k = key + dx * ny + dy
        idx = np.minimum(np.searchsorted(key, k), len(key) - 1)
        found = key[idx] == k
        return np.nonzero(found)[0], idx[found]

    row0, col0, r8c0 = v[:, 0, :].copy(), v[:, :, 0].copy(), v[:, 8, 0].copy()
    me, nb = look(1, 0)
    v[me, 8, 1:8] = row0[nb, 1:8]
    me, nb = look(0, 1)
    v[me, 1:8, 8] = col0[nb, 1:8]
    v[me, 0, 8] = row0[nb, 0]
    for (dx, dy), src in (((1, -1), row0[:, 8]), ((1, 0), row0[:, 0])):  # the corner [8, 0]
        me, nb = look(dx, dy)
        v[me, 8, 0] = src[nb]
    for (dx, dy), src in (((0, 1), r8c0), ((1, 0), row0[:, 8]), ((1, 1), row0[:, 0])):  # [8, 8]
        me, nb = look(dx, dy)
        v[me, 8, 8] = src[nb]


def _refine(field, lat, a, step, fa, fb) -> np.ndarray:
    """The parameter t in [0, 1] of the outline's point on each edge a + t * step, whose values
    at its ends fa, fb have opposite sides (< 0 and >= 0): regula falsi (Illinois) on the
    cut field from the linear interpolation, then bisection where that has not converged."""
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    f0, f1 = fa.copy(), fb.copy()
    best = np.where(np.abs(f0) <= np.abs(f1), 0.0, 1.0)
    best_f = np.minimum(np.abs(f0), np.abs(f1))
    side = np.zeros(len(a), dtype=np.int8)  # which end moved last: -1 t0, +1 t1
    active = np.nonzero(best_f > TOLERANCE * lat.h)[0]
    for k in range(MAX_STEPS):
        if not len(active):
            break
        g0, g1 = f0[active], f1[active]
        if k < SECANT_STEPS:
            t = np.clip((t0[active] * g1 - t1[active] * g0) / (g1 - g0), 0.0, 1.0)
        else:
            t = 0.5 * (t0[active] + t1[active])
        f = _cut(field, lat, a[active] + t[:, None] * step[active])
        better = np.abs(f) < best_f[active]
        best[active[better]], best_f[active[better]] = t[better], np.abs(f[better])
        low = (f < 0) == (g0 < 0)  # replaces the end on the same side
        lo, hi = active[low], active[~low]
        t0[lo], f0[lo] = t[low], f[low]
        t1[hi], f1[hi] = t[~low], f[~low]
        f1[lo[side[lo] == -1]] *= 0.5  # the same end twice: halve the other's value
        f0[hi[side[hi] == 1]] *= 0.5
        side[lo], side[hi] = -1, 1
        active = active[np.abs(f) > TOLERANCE * lat.h]
    return best


def _chain(start: np.ndarray, end: np.ndarray, points: np.ndarray):
    """The closed paths of the segments start[s] -> end[s] (point indices; every point starts
    one segment and ends one): (paths, order, label) — the list of (K, 2) arrays, the point
    indices in path order, and each ordered point's path number."""
    n = len(points)
    if not n:
        return [], np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if (np.bincount(start, minlength=n) != 1).any() or (np.bincount(end, minlength=n) != 1).any():
        raise RuntimeError("the contour's segments do not close (an internal error)")
    nxt = np.empty(n, dtype=np.int32)  # int32 halves the memory the jumps walk
    nxt[start] = end
    ids = np.arange(n, dtype=np.int32)
    # label each cycle by its smallest point index (pointer jumping)
    label, jump = ids, nxt
    while True:
        new = np.minimum(label, label[jump])
        if np.array_equal(new, label):
            break
        label, jump = new, jump[jump]
    # cut each cycle before its smallest point; rank every point by its distance to the cut
    last = label[nxt] == nxt  # the point whose successor is its cycle's first
    link = np.where(last, ids, nxt)
    dist = (~last).astype(np.int32)
    while True:
        ahead = link[link]
        if np.array_equal(ahead, link):
            break
        dist = dist + dist[link]
        link = ahead
    # place every point: its cycle's offset (cycles in order of their smallest point) plus its
    # place from the cycle's start
    roots = np.flatnonzero(label == ids)
    sizes = np.bincount(label, minlength=n)[roots]
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    offset = np.zeros(n, dtype=np.int64)
    offset[roots] = bounds[:-1] + sizes - 1
    order = np.empty(n, dtype=np.int64)
    order[offset[label] - dist] = ids
    # drop repeated points (a sample with the value 0 puts the points of its edges on it)
    pts = points[order]
    prev = np.roll(np.arange(n), 1)
    prev[bounds[:-1]] = bounds[1:] - 1
    keep = ~np.all(pts == pts[prev], axis=1)
    first, last = bounds[:-1], bounds[1:] - 1
    keep[first] = True  # each path's first stays, and a last equal to it goes
    keep[last[(last > first) & np.all(pts[last] == pts[first], axis=1)]] = False
    counts = np.add.reduceat(keep, first)
    keep &= np.repeat(counts >= 3, sizes)  # fewer than three points enclose nothing
    counts = counts[counts >= 3]
    if not len(counts):
        return [], np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    cuts = np.cumsum(counts)[:-1]
    paths = np.split(pts[keep], cuts)
    label = np.repeat(np.arange(len(counts)), counts)
    return paths, order[keep], label


def signed_area(path: np.ndarray) -> float:
    """The shoelace area of a closed polyline (> 0 counter-clockwise)."""
    x, y = path[:, 0], path[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def contains(path: np.ndarray, q) -> bool:
    """Whether the point q lies inside the closed polyline (crossing number)."""
    x, y = path[:, 0], path[:, 1]
    x2, y2 = np.roll(x, -1), np.roll(y, -1)
    straddle = (y > q[1]) != (y2 > q[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = x + (q[1] - y) * (x2 - x) / (y2 - y)
    return bool(np.count_nonzero(straddle & (xs > q[0])) % 2)


def _colors(field, paths, points, order, label, deep, inner) -> np.ndarray | None:
    """The colour (P, 3) float32 of each path: the material just inside an outer path, and the
    colour of the outline directly around a hole."""
    if not paths:
        return np.zeros((0, 3), dtype=np.float32)
    # each path's point whose inside sample is deepest, and a probe halfway to that sample
    d = deep[order]
    starts = np.flatnonzero(np.concatenate([[True], label[1:] != label[:-1]]))
    least = np.repeat(np.minimum.reduceat(d, starts), np.diff(np.append(starts, len(d))))
    pick = order[np.minimum.reduceat(np.where(d == least, np.arange(len(d)), len(d)), starts)]
    probe = 0.5 * (points[pick] + inner[pick])
    colors = np.asarray(field.color(probe), dtype=np.float32).reshape(-1, 3)
    # every path's shoelace area and bounding box at once (paths in order, one after another)
    pts = points[order]
    ahead = np.arange(1, len(pts) + 1)
    ahead[np.append(starts[1:], len(pts)) - 1] = starts  # each path's last joins its first
    cross = pts[:, 0] * pts[ahead, 1] - pts[ahead, 0] * pts[:, 1]
    areas = 0.5 * np.add.reduceat(cross, starts)
    lo = np.minimum.reduceat(pts, starts, axis=0)
    hi = np.maximum.reduceat(pts, starts, axis=0)
    outer = np.nonzero(areas > 0)[0]
    for hole in np.nonzero(areas < 0)[0]:
        around = outer[np.all(lo[outer] <= lo[hole], axis=1) & np.all(hi[outer] >= hi[hole], axis=1)
                       & (areas[outer] > -areas[hole])]
        for o in around[np.argsort(areas[around])]:
            if contains(paths[o], paths[hole][0]):
                colors[hole] = colors[o]
                break
    return colors

