"""Marching cubes over the bricks near the surface (docs/geometry.md, "Meshes").

`mesh(field, lattice)` finds the bricks whose cells may hold the surface (lattice.descend, the
field cut by the box), samples their corners, and makes, per cell with a sign change, the
triangles of its configuration (mctables: the ambiguous faces decided by the asymptotic decider
on the face's four values, so both cells that share a face decide alike). A vertex belongs to a
lattice edge (one vertex per crossed edge, never welded by position); it starts where the
linear interpolation of the edge's samples vanishes and is moved onto the surface by a few
regula-falsi steps on the exact field cut by the box. Normals are the field's gradient (the
box's face normal on the caps where the box cuts a shape), colours the materials'. With
`method="dual"` the same cells and crossings make the dual mesh instead (geometry/dual.py:
dual contouring, which keeps sharp edges).
"""
from __future__ import annotations

import time

import numpy as np

from .. import diagnostics as dg
from . import mctables as mt, thin
from .lattice import BRICK, Lattice, brick_values, descend
from .types import Mesh

N = BRICK + 1  # a brick's corner samples along each side
assert BRICK == 8  # a cell's number in its brick is 9 bits: brick << 9 | x << 6 | y << 3 | z
REFINE_STEPS = 8  # regula-falsi evaluations per vertex at most (nearly all take 1 or 2)
CONVERGED = 1e-3  # |f| below this many cells: a vertex needs no more steps
END = 1e-3  # a vertex stays this share of its edge away from the edge's ends
NEIGHBOURS = mt.CORNERS  # (8, 3): the brick offsets 0/1 along each axis
CORNER_OFFSETS = (mt.CORNERS * (N * N, N, 1)).sum(axis=1)  # in a brick's flat 9^3 samples
CHUNK = 1 << 20  # points given to the field at a time, at most (its temporaries: memory)
EDGE_OFFSETS = mt.EDGE_AXIS * N ** 3 + (mt.EDGE_OFF * (N * N, N, 1)).sum(axis=1)  # in (3, 9^3)


def _neighbours(coords: np.ndarray, nb: tuple) -> np.ndarray:
    """(M, 8): the index among `coords` (sorted lexicographically) of brick m + NEIGHBOURS[d],
    or -1 when that brick is not there."""
    nb = np.asarray(nb, dtype=np.int64) + 1
    c = coords.astype(np.int64)

    def key(x):
        return (x[..., 0] * nb[1] + x[..., 1]) * nb[2] + x[..., 2]

    keys = key(c)
    want = key(c[:, None, :] + NEIGHBOURS[None, :, :])
    at = np.minimum(np.searchsorted(keys, want), len(keys) - 1)
    return np.where(keys[at] == want, at, -1)


def _shared(grid: np.ndarray, nbr: np.ndarray) -> None:
    """Copy, in place, into each brick's upper layer (index BRICK of its last three axes) the
    lower layer of the brick above it, axis after axis (so the rows and corners shared by
    more bricks come from the brick that owns them). For the samples, every sample that two
    bricks hold then has one value: the same point computed from two bricks' origins may
    differ in its last bit, and so in its sign."""
    for a, d in ((0, 4), (1, 2), (2, 1)):
        has = np.nonzero(nbr[:, d] >= 0)[0]
        dst = [slice(None)] * (grid.ndim - 1)
        src = list(dst)
        dst[grid.ndim - 4 + a], src[grid.ndim - 4 + a] = BRICK, 0
        grid[(has, *dst)] = grid[(nbr[has, d], *src)]


def _regions():
    """For each neighbour d (1..7) above a brick: the part of the brick's 9^3 corners that
    lies in it (slices), the same part in the neighbour's own 8^3 samples, and its points as
    (K, 3) offsets from the brick's first sample."""
    out = []
    for d in range(1, 8):
        off = NEIGHBOURS[d]
        here = tuple(slice(BRICK, N) if o else slice(0, BRICK) for o in off)
        there = tuple(slice(0, 1) if o else slice(0, BRICK) for o in off)
        grid = np.stack(np.meshgrid(*[np.arange(s.start, s.stop) for s in here],
                                    indexing="ij"), -1).reshape(-1, 3)
        out.append((d, here, there, grid))
    return out


REGIONS = _regions()


def _corners(field, lat: Lattice, coords: np.ndarray, nbr: np.ndarray) -> np.ndarray:
    """The bricks' 9^3 corner values (M, 9, 9, 9) of the field cut by the box, each sample
    evaluated once: a brick's own 8^3 samples, and its upper layers from the bricks above it,
    or, where such a brick was dropped, evaluated on their own (once, however many bricks
    share them). So every sample that two bricks hold has one value, and so one sign."""
    own = np.empty((len(coords), BRICK, BRICK, BRICK), dtype=field.dtype)
    for s in range(0, len(coords), CHUNK // BRICK ** 3):  # the field's temporaries bounded
        part = coords[s:s + CHUNK // BRICK ** 3]
        own[s:s + len(part)] = brick_values(field, lat, part, n=BRICK, clip=True)
    values = np.empty((len(coords), N, N, N), dtype=own.dtype)
    values[:, :BRICK, :BRICK, :BRICK] = own
    keys, where = [], []
    dims = np.asarray(lat.samples, dtype=np.int64) + BRICK  # room for the last brick's layer
    for d, here, there, grid in REGIONS:
        has = nbr[:, d] >= 0
        values[(np.nonzero(has)[0],) + here] = own[(nbr[has, d],) + there]
        miss = np.nonzero(~has)[0]
        g = coords[miss].astype(np.int64)[:, None, :] * BRICK + grid[None]  # (K, P, 3)
        keys.append(((g[..., 0] * dims[1] + g[..., 1]) * dims[2] + g[..., 2]).reshape(-1))
        where.append((miss, here))
    keys_all = np.concatenate(keys) if keys else np.zeros(0, dtype=np.int64)
    unique, inverse = np.unique(keys_all, return_inverse=True)
    g = np.stack([unique // (dims[1] * dims[2]), unique // dims[2] % dims[1],
                  unique % dims[2]], axis=1)
    p = np.asarray(lat.origin) + lat.h * g
    f = np.maximum(field.distance(p), lat.box_distance(p).astype(own.dtype)) if len(p) else \
        np.zeros(0, dtype=own.dtype)
    at = 0
    for (miss, here), k in zip(where, keys):
        shape = (len(miss),) + tuple(s.stop - s.start for s in here)
        values[(miss,) + here] = f[inverse[at:at + len(k)]].reshape(shape)
        at += len(k)
    return values


def _box_max(lat: Lattice, p: np.ndarray) -> np.ndarray:
    """A bound of the box's distance with the same sign and zero set, max over the axes of the
    distance to the faces (cheaper than the exact distance, and the same roots)."""
    lo, hi = np.asarray(lat.lo), np.asarray(lat.hi)
    return (np.abs(p - (lo + hi) / 2) - (hi - lo) / 2).max(axis=1)


def _cut(field, lat: Lattice, p: np.ndarray) -> np.ndarray:
    """The exact field cut by the box at points (N, 3), float64 (for root finding: the box's
    part has the box's zero set, not its distance off it)."""
    return np.maximum(field.distance(p).astype(np.float64), _box_max(lat, p))


def _box_normal(lat: Lattice, p: np.ndarray) -> np.ndarray:
    lo, hi = np.asarray(lat.lo), np.asarray(lat.hi)
    q = np.abs(p - (lo + hi) / 2) - (hi - lo) / 2
    axis = q.argmax(axis=1)
    n = np.zeros_like(p)
    n[np.arange(len(p)), axis] = np.sign(p - (lo + hi) / 2)[np.arange(len(p)), axis]
    return n


def expected_evaluations(lat: Lattice) -> float:
    """About how many points a mesh job evaluates: the bricks near a surface of a few times
    the box's largest face, their corners, the vertices' refinement, normals and colours (30
    per cell of the largest face on the benchmark scene)."""
    a, b = sorted(lat.cells)[-2:]
    return 30.0 * a * b


# the share of a typical job done (in %) at the end of each phase, for the progress line
PROGRESS = {"descend": 5, "bricks": 55, "cells": 60, "topology": 65, "refine": 75,
            "triangles": 78, "normals": 97, "colors": 100}


METHODS = ("mc", "dual")  # marching cubes; dual contouring (geometry/dual.py)


def mesh(field, lat: Lattice, progress=None, method: str = "mc") -> Mesh:
    """The triangle mesh of `field`'s surface inside `lat`'s box, closed by the box; SdfError
    when there is none. `progress(done, total)` is told the share done after each phase.
    `method`: "mc", marching cubes, or "dual", dual contouring on the same cells (sharp edges
    and corners)."""
    stats, clock = {}, [time.perf_counter()]

    def phase(name):
        now = time.perf_counter()
        stats[f"seconds_{name}"] = now - clock[0]
        clock[0] = now
        if progress is not None:
            progress(PROGRESS[name], 100)

    evaluations0 = field.evaluations
    h = lat.h
    coords = descend(field, lat, 0.0, clip=True, progress=progress and (
        lambda level, levels: progress(PROGRESS["descend"] * level // levels, 100)))
    phase("descend")
    nbr = _neighbours(coords, lat.bricks) if len(coords) else np.zeros((0, 8), dtype=np.int64)
    values = _corners(field, lat, coords, nbr)
    stats["evaluations_lattice"] = field.evaluations - evaluations0
    phase("bricks")
    values[values == 0] = np.finfo(values.dtype).tiny  # no vertex exactly at a sample
    inside = (values < 0).view(np.uint8)

    # the cells with a sign change and their corner codes (bit 4x + 2y + z: that corner inside)
    code = inside[:, :, :, :-1] | (inside[:, :, :, 1:] << np.uint8(1))
    code = code[:, :, :-1] | (code[:, :, 1:] << np.uint8(2))
    code = code[:, :-1] | (code[:, 1:] << np.uint8(4))
    flat = np.flatnonzero(code - np.uint8(1) < 254)  # neither 0 nor 255 (uint8 wraps)
    code = code.reshape(-1)[flat].astype(np.int64)
    C = len(code)
    cells = (flat >> 9, (flat >> 6) & 7, (flat >> 3) & 7, flat & 7)  # brick, x, y, z (BRICK 8)
    m = cells[0]
    base = ((m * N + cells[1]) * N + cells[2]) * N + cells[3]  # the cell's corner 0
    corner = values.reshape(-1)[base[:, None] + CORNER_OFFSETS].astype(np.float64)  # (C, 8)
    phase("cells")

    # the configurations: the corner code and the decisions of the ambiguous faces
    cfg = code * 64
    some = np.nonzero(mt.AMBIGUOUS_FACES[code])[0]  # the cells with an ambiguous face
    for f in range(6):
        amb = some[(mt.AMBIGUOUS_FACES[code[some]] >> f) & 1 == 1]
        if len(amb):
            fv = corner[amb][:, mt.FACE_CORNERS[f]]
            p02, p13 = fv[:, 0] * fv[:, 2], fv[:, 1] * fv[:, 3]
            # the inside corners are joined when their diagonal's product is the larger
            # (the bilinear saddle is inside): the same four values decide for both cells
            joined = np.where(fv[:, 0] < 0, p02 > p13, p13 > p02)
            cfg[amb] |= joined.astype(np.int64) << f

    # the vertices: one per crossed lattice edge, numbered by the cell whose corner 0 is the
    # edge's lower end (its edge 0, 4 or 8); a brick's grid of edge -> vertex (M, 3, 9, 9, 9)
    # gets its upper layers from its neighbours, so that a cell finds its 12 edges' vertices
    # in its own brick's grid
    vc, va = np.nonzero(mt.CROSSED[code][:, mt.AXIS_EDGES])
    V = len(vc)
    vm = m[vc]
    vi, vj, vk = cells[1][vc], cells[2][vc], cells[3][vc]
    ids = np.full((len(coords), 3, N, N, N), -1, dtype=np.int32)
    ids[vm, va, vi, vj, vk] = np.arange(V, dtype=np.int32)
    _shared(ids, nbr)
    vid = np.full((C, 14), -1, dtype=np.int32)
    local = base - m * N ** 3  # the cell's corner 0 among its brick's 9^3 samples
    vid[:, :12] = ids.reshape(-1)[(m * 3 * N ** 3 + local)[:, None] + EDGE_OFFSETS]
    phase("topology")

    # vertex positions: linear interpolation, then regula falsi on the exact cut field
    start = np.stack([vi, vj, vk], axis=1) + coords[vm].astype(np.int64) * BRICK
    p0 = np.asarray(lat.origin) + h * start
    flat = ((vm * N + vi) * N + vj) * N + vk
    fa = values.reshape(-1)[flat].astype(np.float64)
    fb = values.reshape(-1)[flat + np.array([N * N, N, 1])[va]].astype(np.float64)
    near_box = ~lat.inside(coords, N)[vm]  # the vertices the box's faces may cut
    t = np.clip(fa / (fa - fb), END, 1 - END)
    e0 = field.evaluations
    todo = np.arange(V)  # the vertices not yet within CONVERGED of the surface, and their
    ta, tb = np.zeros(V), np.ones(V)  # brackets (ta, fa), (tb, fb): the field's signs differ
    kept = np.zeros(V, dtype=np.int8)  # the end the last step moved: 1 a, 2 b
    for _ in range(REFINE_STEPS):
        if not len(todo):
            break
        ts = t[todo]
        p = p0[todo]
        p[np.arange(len(todo)), va[todo]] += ts * h
        ft = field.distance(p).astype(np.float64)
        cut = near_box[todo]
        ft[cut] = np.maximum(ft[cut], _box_max(lat, p[cut]))
        left = np.abs(ft) > CONVERGED * h
        todo, ts, ft = todo[left], ts[left], ft[left]
        same = (ft < 0) == (fa < 0)[todo]
        ta[todo] = np.where(same, ts, ta[todo])
        fa[todo] = np.where(same, ft, fa[todo])
        tb[todo] = np.where(same, tb[todo], ts)
        fb[todo] = np.where(same, fb[todo], ft)
        # Illinois: an end that stays twice has its value halved, so that a field flat on one
        # side (near an edge of a box) does not hold the steps there
        moved = np.where(same, 1, 2).astype(np.int8)
        fb[todo] *= np.where(same & (kept[todo] == 1), 0.5, 1)
        fa[todo] *= np.where(~same & (kept[todo] == 2), 0.5, 1)
        kept[todo] = moved
        a_, b_ = ta[todo], tb[todo]
        t[todo] = np.clip(a_ - fa[todo] * (b_ - a_) / (fb[todo] - fa[todo]), END, 1 - END)
    stats["evaluations_refine"] = field.evaluations - e0
    verts = p0
    verts[np.arange(V), va] += t * h
    phase("refine")

    if method == "dual":
        from .dual import contour

        lower_inside = values.reshape(-1)[flat] < 0  # each crossed edge's lower end
        crossing_normals = _normals(field, lat, verts, near_box, None)
        verts, faces = contour(lat, cells, coords, cfg, vid, verts, crossing_normals, va,
                               lower_inside)
        near_box = np.ones(len(verts), dtype=bool)
    else:
        verts, faces = _triangulate(field, lat, cfg, vid, verts)
    stats.update(bricks=len(coords), cells=len(code), vertices=len(verts),
                 triangles=len(faces))
    phase("triangles")
    scene = getattr(field, "scene", None)
    warnings = thin.features(scene, h) if getattr(scene, "root", None) is not None else []
    if not len(faces):
        raise dg.SdfError([empty(lat, warnings)], warnings)

    normals = _normals(field, lat, verts, np.concatenate(
        [near_box, np.ones(len(verts) - len(near_box), dtype=bool)]), faces)
    phase("normals")
    colors = np.concatenate([field.color(verts[s:s + CHUNK]).astype(np.float32)
                             for s in range(0, len(verts), CHUNK)] or [np.zeros((0, 3))])
    phase("colors")
    stats["evaluations"] = field.evaluations - evaluations0
    stats["seconds"] = sum(v for k, v in stats.items() if k.startswith("seconds_"))
    return Mesh(vertices=verts.astype(np.float32), faces=faces.astype(np.int32),
                normals=normals.astype(np.float32), colors=colors, warnings=tuple(warnings),
                stats=stats)


def _triangulate(field, lat: Lattice, cfg, vid, verts):
    """Marching cubes' triangles of the cells (configurations `cfg`, vertex slots `vid` (C,
    14)), and the vertices with the loops' centres added."""
    h, V, C = lat.h, len(verts), len(cfg)
    # the loops around an extra centre vertex (rare: a loop holding both segments of a face)
    tris_t, ntris_t, centres_t = mt.tables()[:3]
    with_centre = np.nonzero(centres_t.any(axis=(1, 2))[cfg])[0]
    cen = centres_t[cfg[with_centre]]  # (K', 2, 12)
    cc, cs = np.nonzero(cen.any(axis=2))
    if len(cc):
        members = cen[cc, cs]  # (K, 12)
        cc = with_centre[cc]
        pos = verts[np.where(members, vid[cc, :12], 0)]
        centre = (pos * members[..., None]).sum(axis=1) / members.sum(axis=1)[:, None]
        g = field.gradient(centre).astype(np.float64)
        fc = _cut(field, lat, centre)
        g2 = np.maximum((g * g).sum(axis=1), 1e-30)
        moved = centre - (fc / g2)[:, None] * g
        ok = np.linalg.norm(moved - centre, axis=1) <= 0.5 * h
        centre[ok] = moved[ok]
        vid[cc, 12 + cs] = V + np.arange(len(cc))
        verts = np.concatenate([verts, centre])

    nt = ntris_t[cfg].astype(np.int64)
    tc = np.repeat(np.arange(C), nt)  # each triangle's cell, and its number in the cell
    tk = np.arange(len(tc)) - np.repeat(np.cumsum(nt) - nt, nt)
    faces = vid.reshape(-1)[tris_t.reshape(-1, 3)[cfg[tc] * mt.MAX_TRIANGLES + tk]
                            + 14 * tc[:, None]]
    return verts, faces


def _normals(field, lat: Lattice, verts, near_box, faces) -> np.ndarray:
    """Unit normals at `verts`: the field's gradient, the box's face on the caps it cuts
    (`near_box`: the vertices it may cut), the faces' where the gradient vanishes."""
    h = lat.h
    cap = np.zeros(len(verts), dtype=bool)
    near = np.nonzero(near_box)[0]
    cap[near] = _box_max(lat, verts[near]) >= -END * h
    normals = np.zeros_like(verts)
    if cap.any():
        normals[cap] = _box_normal(lat, verts[cap])
    rest = np.nonzero(~cap)[0]
    for s in range(0, len(rest), CHUNK // 8):  # a gradient evaluates 6 points a vertex
        part = rest[s:s + CHUNK // 8]
        normals[part] = field.gradient(verts[part]).astype(np.float64)
    length = np.linalg.norm(normals, axis=1)
    bad = ~(length > 0) | ~np.isfinite(length)
    if bad.any() and faces is not None:  # a zero gradient: the faces' normals there
        tri = verts[faces]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        acc = np.zeros_like(verts)
        for i in range(3):
            np.add.at(acc, faces[:, i], fn)
        normals[bad] = acc[bad]
        length = np.linalg.norm(normals, axis=1)
    return normals / np.where(length > 0, length, 1)[:, None]


def empty(lat: Lattice, warnings) -> dg.Diagnostic:
    """The error of a mesh without triangles: why, and what to try."""
    if warnings:
        return dg.UsageErr(None, f"the mesh is empty: no surface was found in the box, and "
                           f"{len(warnings)} shape(s) are thinner than the voxel ({lat.h:.3g}), "
                           f"which the lattice may have missed", help=warnings[0].help)
    return dg.UsageErr(None, "the mesh is empty: no surface crosses the box "
                       f"({', '.join(f'{a:g}' for a in lat.lo)} to "
                       f"{', '.join(f'{b:g}' for b in lat.hi)})",
                       help="the shapes are all outside the box, or it lies inside one: "
                            "give --bounds around them")
