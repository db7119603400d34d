"""Marching cubes over the bricks near the surface (docs/geometry.md, "Meshes").

`mesh(field, lattice)` finds the bricks whose cells may hold the surface (lattice.descend, the
field cut by the box), samples their corners, and makes, per cell with a sign change, the
triangles of its configuration (mctables: the ambiguous faces decided by the asymptotic decider
on the face's four values, so both cells that share a face decide alike). A vertex belongs to a
lattice edge (one vertex per crossed edge, never welded by position); it starts where the
linear interpolation of the edge's samples vanishes and is moved onto the surface by a few
regula-falsi steps on the exact field cut by the box. Normals are the field's gradient (the
box's face normal on the caps where the box cuts a shape), colours the materials'.
"""
from __future__ import annotations

import time

import numpy as np

from .. import diagnostics as dg
from . import mctables as mt, thin
from .lattice import BRICK, Lattice, brick_values, descend
from .types import Mesh

N = BRICK + 1  # a brick's corner samples along each side
REFINE_STEPS = 2  # regula-falsi evaluations per vertex at most
CONVERGED = 1e-3  # |f| below this many cells: a vertex needs no more steps
END = 1e-3  # a vertex stays this share of its edge away from the edge's ends
NEIGHBOURS = mt.CORNERS  # (8, 3): the brick offsets 0/1 along each axis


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


def _shared(values: np.ndarray, nbr: np.ndarray) -> None:
    """Make every sample two bricks share hold one value (the brick above's), in place: the
    same point computed from two bricks' origins may differ in its last bit, and so its sign."""
    for a, d in ((0, 4), (1, 2), (2, 1)):
        has = nbr[:, d] >= 0
        dst = [slice(None)] * 4
        src = [slice(None)] * 4
        dst[a + 1], src[a + 1] = BRICK, 0
        dst[0], src[0] = np.nonzero(has)[0], nbr[has, d]
        values[tuple(dst)] = values[tuple(src)]


def _cut(field, lat: Lattice, p: np.ndarray) -> np.ndarray:
    """The exact field cut by the box at points (N, 3), float64."""
    return np.maximum(field.distance(p).astype(np.float64), lat.box_distance(p))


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


def mesh(field, lat: Lattice, progress=None) -> Mesh:
    """The triangle mesh of `field`'s surface inside `lat`'s box, closed by the box. SdfError
    when there is none."""
    stats, clock = {}, [time.perf_counter()]

    def phase(name):
        now = time.perf_counter()
        stats[f"seconds_{name}"] = now - clock[0]
        clock[0] = now

    evaluations0 = field.evaluations
    h = lat.h
    coords = descend(field, lat, 0.0, clip=True, progress=progress)
    phase("descend")
    values = brick_values(field, lat, coords, n=N, clip=True) if len(coords) else \
        np.zeros((0, N, N, N), dtype=field.dtype)
    stats["evaluations_lattice"] = field.evaluations - evaluations0
    phase("bricks")
    values[values == 0] = np.finfo(values.dtype).tiny  # no vertex exactly at a sample
    nbr = _neighbours(coords, lat.bricks) if len(coords) else np.zeros((0, 8), dtype=np.int64)
    _shared(values, nbr)
    inside = (values < 0).view(np.uint8)

    # the cells with a sign change and their corner codes
    code = np.zeros((len(coords), BRICK, BRICK, BRICK), dtype=np.uint8)
    for c, (dx, dy, dz) in enumerate(mt.CORNERS.tolist()):
        code |= inside[:, dx:dx + BRICK, dy:dy + BRICK, dz:dz + BRICK] << np.uint8(c)
    cellmask = (code != 0) & (code != 255)
    cells = np.nonzero(cellmask)
    code = code[cells].astype(np.int64)
    C = len(code)
    m = cells[0]
    local = np.stack(cells[1:], axis=1)  # (C, 3)
    base = ((m * N + local[:, 0]) * N + local[:, 1]) * N + local[:, 2]
    offs = (mt.CORNERS * (N * N, N, 1)).sum(axis=1)
    corner = values.reshape(-1)[base[:, None] + offs[None, :]].astype(np.float64)  # (C, 8)
    phase("cells")

    # the configurations: the corner code and the decisions of the ambiguous faces
    bits = np.zeros(len(code), dtype=np.int64)
    for f in range(6):
        fc = np.zeros(len(code), dtype=np.int64)
        for i, c in enumerate(mt.FACE_CORNERS[f].tolist()):
            fc |= ((code >> c) & 1) << i
        amb = (fc == mt.AMBIGUOUS[0]) | (fc == mt.AMBIGUOUS[1])
        if amb.any():
            fv = corner[amb][:, mt.FACE_CORNERS[f]]
            p02, p13 = fv[:, 0] * fv[:, 2], fv[:, 1] * fv[:, 3]
            # the inside corners are joined when their diagonal's product is the larger
            # (the bilinear saddle is inside): the same four values decide for both cells
            joined = np.where(fc[amb] == mt.AMBIGUOUS[0], p02 > p13, p13 > p02)
            bits[np.nonzero(amb)[0]] |= joined.astype(np.int64) << f
    cfg = code * 64 + bits

    # the vertices: one per crossed lattice edge, numbered by the cell that has the edge's
    # lower end as its corner 0 (edges 0, 4, 8)
    crossed = mt.CROSSED[code]  # (C, 12)
    own = crossed[:, mt.AXIS_EDGES]  # (C, 3)
    vc, va = np.nonzero(own)
    V = len(vc)
    own_id = np.full((C, 3), -1, dtype=np.int64)
    own_id[vc, va] = np.arange(V)
    index = np.full(cellmask.shape, -1, dtype=np.int32)  # the crossing cells' numbers
    index[cells] = np.arange(C, dtype=np.int32)
    ci, ce = np.nonzero(crossed)
    at = local[ci] + mt.EDGE_OFF[ce]  # the owning cell, in the cell's brick or a neighbour
    wrap = at >= BRICK
    owner_brick = nbr[m[ci], (wrap * (4, 2, 1)).sum(axis=1)]
    at -= BRICK * wrap
    if (owner_brick < 0).any():  # cannot happen when the descent keeps what it must
        raise AssertionError("a crossed edge's brick was dropped by the descent")
    owner = index[owner_brick, at[:, 0], at[:, 1], at[:, 2]]
    vid = np.full((C, 14), -1, dtype=np.int64)
    vid[ci, ce] = own_id[owner, mt.EDGE_AXIS[ce]]
    phase("topology")

    # vertex positions: linear interpolation, then regula falsi on the exact cut field
    axis_vec = np.eye(3)[va]
    start = local[vc] + coords[m[vc]].astype(np.int64) * BRICK
    p0 = np.asarray(lat.origin) + h * start
    fa = corner[vc, 0]
    fb = corner[vc, mt.EDGE_CORNERS[mt.AXIS_EDGES[va], 1]]
    ta, tb = np.zeros(V), np.ones(V)
    t = np.clip(fa / (fa - fb), END, 1 - END)
    todo = np.arange(V)
    e0 = field.evaluations
    for _ in range(REFINE_STEPS):
        if not len(todo):
            break
        ft = _cut(field, lat, p0[todo] + (t[todo] * h)[:, None] * axis_vec[todo])
        done = np.abs(ft) <= CONVERGED * h
        same = (ft < 0) == (fa[todo] < 0)
        ia, ib = todo[same], todo[~same]
        ta[ia], fa[ia] = t[ia], ft[same]
        tb[ib], fb[ib] = t[ib], ft[~same]
        todo_next = todo[~done]
        tn = ta[todo_next] - fa[todo_next] * (tb[todo_next] - ta[todo_next]) / \
            (fb[todo_next] - fa[todo_next])
        t[todo_next] = np.clip(tn, END, 1 - END)
        todo = todo_next
    stats["evaluations_refine"] = field.evaluations - e0
    verts = p0 + (t * h)[:, None] * axis_vec
    phase("refine")

    # the loops around an extra centre vertex (rare: a loop holding both segments of a face)
    tris_t, ntris_t, centres_t = mt.tables()
    cen = centres_t[cfg]  # (C, 2, 12)
    cc, cs = np.nonzero(cen.any(axis=2))
    if len(cc):
        members = cen[cc, cs]  # (K, 12)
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

    # the triangles
    nt = ntris_t[cfg].astype(np.int64)
    slot = np.arange(mt.MAX_TRIANGLES)[None, :] < nt[:, None]
    tc, tk = np.nonzero(slot)
    faces = np.take_along_axis(vid[tc], tris_t[cfg[tc], tk].astype(np.int64), axis=1)
    stats.update(bricks=len(coords), cells=len(code), vertices=len(verts),
                 triangles=len(faces))
    phase("triangles")
    scene = getattr(field, "scene", None)
    warnings = thin.features(scene, h) if getattr(scene, "root", None) is not None else []
    if not len(faces):
        raise dg.SdfError([empty(lat, warnings)], warnings)

    # normals: the field's gradient, the box's face on the caps it cuts
    cap = lat.box_distance(verts) >= -END * h
    normals = np.zeros_like(verts)
    if cap.any():
        normals[cap] = _box_normal(lat, verts[cap])
    if (~cap).any():
        normals[~cap] = field.gradient(verts[~cap]).astype(np.float64)
    length = np.linalg.norm(normals, axis=1)
    bad = ~(length > 0) | ~np.isfinite(length)
    if bad.any():  # a zero gradient: the faces' normals there
        tri = verts[faces]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        acc = np.zeros_like(verts)
        for i in range(3):
            np.add.at(acc, faces[:, i], fn)
        normals[bad] = acc[bad]
        length = np.linalg.norm(normals, axis=1)
    normals /= np.where(length > 0, length, 1)[:, None]
    phase("normals")
    colors = field.color(verts).astype(np.float32)
    phase("colors")
    stats["evaluations"] = field.evaluations - evaluations0
    stats["seconds"] = sum(v for k, v in stats.items() if k.startswith("seconds_"))
    return Mesh(vertices=verts.astype(np.float32), faces=faces.astype(np.int32),
                normals=normals.astype(np.float32), colors=colors, warnings=tuple(warnings),
                stats=stats)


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
