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
dual contouring, which keeps sharp edges). The cells and triangles are made a slice of bricks
at a time (BRICKS_AT_ONCE), so the grids over bricks stay small whatever the resolution.
"""
from __future__ import annotations

import time

import numpy as np

from .. import diagnostics as dg
from ..bvh import GROUPS
from ..field import GRADIENT_POINTS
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
BRICKS_AT_ONCE = 4096  # bricks whose cells are found at a time (their grids: ~10 KB a brick)
AXIS_STRIDE = np.array([N * N, N, 1], dtype=np.int32)  # along x, y, z in a brick's 9^3
CROSSED_AXES = np.ascontiguousarray(mt.CROSSED[:, mt.AXIS_EDGES])  # (256, 3): edges 0, 4, 8


def _index(top: int):
    """The smallest integer type that numbers 0..top."""
    return np.int32 if top < 2 ** 31 - 1 else np.int64


def _cell_tables():
    """By a cell's number q in its brick (x << 6 | y << 3 | z): its corner 0 among the
    brick's 9^3 samples (512,), and for each of its 12 edges the neighbour d (0..7: 0 the brick
    itself) whose own cells hold the edge's lower end, and the edge's slot in that brick's grid
    of edge -> vertex, axis * 512 + the end's number there (512, 12)."""
    q = np.arange(BRICK ** 3)
    at = np.stack([q >> 6, q >> 3 & 7, q & 7], axis=1)  # (512, 3)
    base = (at * (N * N, N, 1)).sum(axis=1)
    end = at[:, None, :] + mt.EDGE_OFF[None]  # (512, 12, 3), 0..8
    over = end >= BRICK
    brick = (over * (4, 2, 1)).sum(axis=2)
    local = ((end - BRICK * over) * (BRICK * BRICK, BRICK, 1)).sum(axis=2)
    slot = mt.EDGE_AXIS[None] * BRICK ** 3 + local
    return base.astype(np.int32), brick.astype(np.int32), slot.astype(np.int32)


CELL_BASE, EDGE_BRICK, EDGE_SLOT = _cell_tables()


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


def _regions():
    """For each neighbour d (1..7) above a brick: the part of the brick's 9^3 corners that
    lies in it, and the same part among the neighbour's own 8^3 samples (slices)."""
    out = []
    for d in range(1, 8):
        off = NEIGHBOURS[d]
        here = tuple(slice(BRICK, N) if o else slice(0, BRICK) for o in off)
        there = tuple(slice(0, 1) if o else slice(0, BRICK) for o in off)
        out.append((d, here, there))
    return out


REGIONS = _regions()


def _dropped(lat: Lattice, coords: np.ndarray, nbr: np.ndarray):
    """The bricks above the bricks `coords` that the descent dropped, each once: (their
    coordinates (U, 3), `nbr` with each dropped neighbour's -1 replaced by M + its number)."""
    m, d = np.nonzero(nbr[:, 1:] < 0)
    d += 1
    want = coords[m].astype(np.int64) + NEIGHBOURS[d]
    nb = np.asarray(lat.bricks, dtype=np.int64) + 1
    keys = (want[:, 0] * nb[1] + want[:, 1]) * nb[2] + want[:, 2]
    unique, inverse = np.unique(keys, return_inverse=True)
    dropped = np.stack([unique // (nb[1] * nb[2]), unique // nb[2] % nb[1], unique % nb[2]],
                       axis=1)
    ext = nbr.copy()
    ext[m, d] = len(coords) + inverse.reshape(-1)
    return dropped, ext


def _samples(field, lat: Lattice, coords: np.ndarray, nbr: np.ndarray):
    """The samples the bricks' cells need, each evaluated once, of the field cut by the box:
    (own (M + U, 8, 8, 8): the bricks' own samples, then those of the U bricks above them that
    the descent dropped which the bricks below hold (evaluated on their own, once however many
    bricks share them; the rest of those U bricks unset), `nbr` with each dropped neighbour's
    -1 replaced by M + its number). So every sample that two bricks hold has one value, and so
    one sign. A brick's own samples are cut by the box where the brick reaches the box's
    faces. Samples exactly zero are nudged below the smallest float above zero, so that no
    vertex lies on a sample."""
    M = len(coords)
    dropped, ext = _dropped(lat, coords, nbr)
    own = np.empty((M + len(dropped), BRICK, BRICK, BRICK), dtype=field.dtype)
    # the oracle's temporaries bounded (OpenCL makes the points on the device: only its output)
    step = (1 if field.dtype == np.float64 else 8) * CHUNK // BRICK ** 3
    for s in range(0, M, step):
        part = coords[s:s + step]
        own[s:s + len(part)] = brick_values(field, lat, part, n=BRICK, clip=True)
    if len(dropped):  # the samples of the dropped bricks that bricks below them hold
        held = np.zeros((len(dropped), BRICK, BRICK, BRICK), dtype=bool)
        for d, _, there in REGIONS:
            held[(ext[:, d][ext[:, d] >= M] - M,) + there] = True
        flat = np.flatnonzero(held)
        b = flat >> 9
        g = np.stack([flat >> 6 & 7, flat >> 3 & 7, flat & 7], axis=1) + dropped[b] * BRICK
        p = np.asarray(lat.origin) + lat.h * g
        f = field.distance(p)
        cut = ~lat.inside(dropped, BRICK)[b]
        if cut.any():
            f[cut] = np.maximum(f[cut], lat.box_distance(p[cut]).astype(f.dtype))
        f[f == 0] = np.finfo(f.dtype).tiny
        own[M:].reshape(-1)[flat] = f
    mine = own[:M]
    mine[mine == 0] = np.finfo(own.dtype).tiny
    return own, ext


def _corner_values(own: np.ndarray, ext: np.ndarray, a: int, b: int,
                   room: np.ndarray) -> np.ndarray:
    """The 9^3 corner values (b - a, 9, 9, 9) of bricks a..b-1, in `room` (at least that
    long): a brick's own samples, then its upper layers, each from the neighbour above that
    holds it (REGIONS)."""
    values = room[:b - a]
    values[:, :BRICK, :BRICK, :BRICK] = own[a:b]
    for d, here, there in REGIONS:
        values[(slice(None),) + here] = own[(ext[a:b, d],) + there]
    return values


def _cells(values: np.ndarray):
    """The cells with a sign change among bricks' corner values (K, 9, 9, 9): (their brick
    among the K, their number q there (x << 6 | y << 3 | z), their configuration: the corner
    code (bit 4x + 2y + z: that corner inside) * 64 + the decisions of its ambiguous faces),
    and the crossed edges they own (the edges 0, 4, 8 from their corner 0): (the cell among
    those, the axis, the values at its two ends)."""
    # the codes over the flat samples (each the code of the cell whose corner 0 it is; past a
    # brick's 8^3 cells they mean nothing and are not read)
    code = np.zeros(values.size, dtype=np.uint8)
    inside = (values.reshape(-1) < 0).view(np.uint8)
    code[:-1] = inside[:-1] | (inside[1:] << np.uint8(1))
    code[:-N] |= code[N:] << np.uint8(2)
    code[:-N * N] |= code[N * N:] << np.uint8(4)
    code = np.ascontiguousarray(code.reshape(values.shape)[:, :BRICK, :BRICK, :BRICK])
    flat = np.flatnonzero(code - np.uint8(1) < 254).astype(_index(len(values) * N ** 3))
    code = code.reshape(-1)[flat].astype(np.int32)  # neither 0 nor 255 (uint8 wraps) above
    m, q = flat >> 9, flat & 511
    base = m * N ** 3 + CELL_BASE[q]  # the cell's corner 0 among the bricks' 9^3 samples
    cfg = code * 64
    some = np.nonzero(mt.AMBIGUOUS_FACES[code])[0]  # the cells with an ambiguous face
    corner = values.reshape(-1)[base[some][:, None] + CORNER_OFFSETS].astype(np.float64)
    for f in range(6):
        amb = np.nonzero((mt.AMBIGUOUS_FACES[code[some]] >> f) & 1 == 1)[0]
        if len(amb):
            fv = corner[amb][:, mt.FACE_CORNERS[f]]
            p02, p13 = fv[:, 0] * fv[:, 2], fv[:, 1] * fv[:, 3]
            # the inside corners are joined when their diagonal's product is the larger
            # (the bilinear saddle is inside): the same four values decide for both cells
            joined = np.where(fv[:, 0] < 0, p02 > p13, p13 > p02)
            cfg[some[amb]] |= joined.astype(np.int32) << f
    crossed = np.flatnonzero(CROSSED_AXES[code]).astype(flat.dtype)
    vc = crossed // 3
    va = crossed - 3 * vc
    lower = base[vc]
    fa = values.reshape(-1)[lower]
    fb = values.reshape(-1)[lower + AXIS_STRIDE[va]]
    return m, q, cfg, vc, va, fa, fb


def _refine(field, lat: Lattice, start, va, fa, fb, near_box) -> np.ndarray:
    """The vertices (V, 3) float64 on the crossed edges from lattice samples `start` (V, 3)
    along axes `va`, whose ends have the values fa, fb: where the linear interpolation
    vanishes, then moved by regula falsi (Illinois) on the exact field, cut by the box where
    it may cut them (`near_box`), until within CONVERGED cells of the surface or
    REFINE_STEPS evaluations."""
    h, V = lat.h, len(start)
    p0 = np.asarray(lat.origin) + h * start
    fa, fb = fa.astype(np.float64), fb.astype(np.float64)
    t = np.clip(fa / (fa - fb), END, 1 - END)
    along = np.arange(V) * 3 + va  # each vertex's coordinate along its edge, in (V, 3)
    todo = np.arange(V)  # the vertices not yet within CONVERGED of the surface, and their
    ta, tb = np.zeros(V), np.ones(V)  # brackets (ta, fa), (tb, fb): the field's signs differ
    kept = np.zeros(V, dtype=np.int8)  # the end the last step moved: 1 a, 2 b
    for _ in range(REFINE_STEPS):
        if not len(todo):
            break
        whole = len(todo) == V  # the first step: every vertex
        ts = t if whole else t[todo]
        p = p0.copy() if whole else p0[todo]
        p.reshape(-1)[along if whole else np.arange(len(todo)) * 3 + va[todo]] += ts * h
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
    verts = p0
    verts.reshape(-1)[along] += t * h
    return verts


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
    the box's largest face, their corners, the vertices' refinement, normals and colours (22
    per cell of the largest face on the benchmark scene)."""
    a, b = sorted(lat.cells)[-2:]
    return 22.0 * a * b


# the share of a typical job done (in %) at the end of each phase, for the progress line
PROGRESS = {"descend": 5, "bricks": 55, "cells": 65, "refine": 75,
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
    own, ext = _samples(field, lat, coords, nbr)
    stats["evaluations_lattice"] = field.evaluations - evaluations0
    phase("bricks")

    # the cells with a sign change, their configurations and the crossed edges (one vertex
    # each, owned by the cell at the edge's lower end), a slice of bricks at a time (the 9^3
    # grids' memory bounded)
    parts, cells_before = [], 0
    room = np.empty((min(len(coords), BRICKS_AT_ONCE), N, N, N), dtype=own.dtype)
    for a in range(0, len(coords), BRICKS_AT_ONCE):
        b = min(len(coords), a + BRICKS_AT_ONCE)
        cm, cq, ccfg, vc, va, fa, fb = _cells(_corner_values(own, ext, a, b, room))
        parts.append((cm + a, cq, ccfg, vc + cells_before, va, fa, fb))
        cells_before += len(cm)
    del own, ext, room
    m, q, cfg, vc, va, fa, fb = (np.concatenate(p) for p in zip(*parts)) if parts else \
        (np.zeros(0, dtype=np.int32),) * 5 + (np.zeros(0),) * 2
    del parts
    C, V = len(cfg), len(vc)
    cells = (m, q >> 6, (q >> 3) & 7, q & 7)  # brick, x, y, z (BRICK 8)
    vm, vq = m[vc], q[vc]
    phase("cells")

    # vertex positions: linear interpolation, then regula falsi on the exact cut field
    e0 = field.evaluations
    near_box = ~lat.inside(coords, N)[vm]  # the vertices the box's faces may cut
    lower_inside = fa < 0  # each crossed edge's lower end
    verts = _refine(field, lat, coords[vm] * BRICK + np.stack([vq >> 6, vq >> 3 & 7, vq & 7],
                                                               axis=1), va, fa, fb, near_box)
    del fa, fb
    stats["evaluations_refine"] = field.evaluations - e0
    phase("refine")

    if method == "dual":
        from .dual import contour

        crossing_normals = _normals(field, lat, verts, near_box, None, np.float64)
        vid = np.full((C, 14), -1, dtype=np.int32)
        for (ca, cb), edges in _windows(nbr, m, vm, vq, va):
            vid[ca:cb, :12] = edges.of(m[ca:cb, None] - edges.first_brick, q[ca:cb, None],
                                       np.arange(12))
        verts, faces = contour(lat, cells, coords, cfg, vid, verts, crossing_normals, va,
                               lower_inside)
        near_box = np.ones(len(verts), dtype=bool)
    else:
        faces, centres = [], []
        for (ca, cb), edges in _windows(nbr, m, vm, vq, va):
            f, c = _triangulate(field, lat, cfg[ca:cb], m[ca:cb] - edges.first_brick,
                                q[ca:cb], edges, verts, V + sum(map(len, centres)))
            faces.append(f)
            centres.append(c)
        faces = np.concatenate(faces) if faces else np.zeros((0, 3), dtype=np.int32)
        verts = np.concatenate([verts] + centres)
    del m, q, cfg, cells, vc, va, vm, vq, lower_inside
    stats.update(bricks=len(coords), cells=C, vertices=len(verts),
                 triangles=len(faces))
    phase("triangles")
    scene = getattr(field, "scene", None)
    warnings = thin.features(scene, h) if getattr(scene, "root", None) is not None else []
    if not len(faces):
        raise dg.SdfError([empty(lat, warnings)], warnings)

    normals = _normals(field, lat, verts, np.concatenate(
        [near_box, np.ones(len(verts) - len(near_box), dtype=bool)]), faces)
    phase("normals")
    if constant_color(getattr(scene, "root", None)):  # one colour: evaluated once
        colors = np.repeat(field.color(verts[:1]).astype(np.float32), len(verts), axis=0)
    else:
        colors = np.concatenate([field.color(verts[s:s + CHUNK]).astype(np.float32)
                                 for s in range(0, len(verts), CHUNK)])
    phase("colors")
    stats["evaluations"] = field.evaluations - evaluations0
    stats["seconds"] = sum(v for k, v in stats.items() if k.startswith("seconds_"))
    return Mesh(vertices=verts.astype(np.float32), faces=faces.astype(np.int32),
                normals=normals, colors=colors, warnings=tuple(warnings),
                stats=stats)


class _EdgeVertices:
    """The vertex of each crossed lattice edge of bricks first..last-1 (one per edge, owned by
    the cell whose corner 0 is the edge's lower end: its edge 0, 4 or 8), in a grid over those
    bricks' own cells of edge -> vertex (last - first + 1, 3, 8^3; the last brick all -1, the
    one a dropped neighbour names: no edge there is crossed). A cell finds each of its 12 edges
    in its own brick or in the neighbour above that owns it (EDGE_BRICK, EDGE_SLOT). `nbr`: the
    neighbours of the bricks whose cells will ask (from `first` on); `room`: an int32 array to
    hold the grid, if large enough (reused from slice to slice)."""

    def __init__(self, nbr: np.ndarray, first: int, last: int, vm, vq, va, first_id: int,
                 room: np.ndarray | None = None):
        self.first_brick = first
        size = (last - first + 1) * 3 * BRICK ** 3
        self.ids = np.empty(size, dtype=np.int32) if room is None else room[:size]
        self.ids.fill(-1)
        self.ids[((vm - first) * 3 + va) * BRICK ** 3 + vq] = np.arange(
            first_id, first_id + len(vm), dtype=np.int32)
        # each neighbour's first slot (-1: a dropped brick's, the last brick's)
        self.nbr = (np.where(nbr >= 0, nbr - first, -1).astype(_index(len(self.ids)))
                    * (3 * BRICK ** 3)).reshape(-1)

    def of(self, m, q, edge) -> np.ndarray:
        """The vertices (-1: none) of edges `edge` (0..11) of the cells numbered q in bricks
        first + m (arrays that broadcast together)."""
        k = q * 12 + edge
        at = self.nbr[m * 8 + EDGE_BRICK.reshape(-1)[k]]
        at += EDGE_SLOT.reshape(-1)[k]
        return self.ids[at]


def _windows(nbr: np.ndarray, m, vm, vq, va):
    """The cells (sorted by brick: their bricks m) a slice of bricks at a time, and the vertices
    of their edges: ((the slice's first cell, past its last), _EdgeVertices) — over the slice's
    bricks and the bricks above them that own some of their edges (the vertices, sorted by
    their bricks vm, number in that order)."""
    slices = []
    for a in range(0, len(nbr), BRICKS_AT_ONCE):
        b = min(len(nbr), a + BRICKS_AT_ONCE)
        slices.append((a, b, max(b, int(nbr[a:b].max()) + 1)))  # bricks above come later
    room = np.empty(max([last - a + 1 for a, _, last in slices] or [0]) * 3 * BRICK ** 3,
                    dtype=np.int32)  # one grid's memory for every slice
    for a, b, last in slices:
        ca, cb = np.searchsorted(m, [a, b])
        v0, v1 = np.searchsorted(vm, [a, last])
        yield (int(ca), int(cb)), _EdgeVertices(nbr[a:b], a, last, vm[v0:v1], vq[v0:v1],
                                                va[v0:v1], int(v0), room)


def _triangulate(field, lat: Lattice, cfg, m, q, edges: _EdgeVertices, verts, next_id: int):
    """Marching cubes' triangles (T, 3) of the cells (configurations `cfg`, cell q of brick m
    of `edges`, their edges' vertices `edges`, at `verts`), and the loops' centres they add
    (K, 3), numbered from next_id."""
    h = lat.h
    # the loops around an extra centre vertex (rare: a loop holding both segments of a face)
    tris_t, ntris_t, centres_t = mt.tables()[:3]
    with_centre = np.nonzero(centres_t.any(axis=(1, 2))[cfg])[0]
    cen = centres_t[cfg[with_centre]]  # (K', 2, 12)
    cc, cs = np.nonzero(cen.any(axis=2))
    centre = np.zeros((0, 3))
    if len(cc):
        members = cen[cc, cs]  # (K, 12)
        cc = with_centre[cc]
        vid = edges.of(m[cc][:, None], q[cc][:, None], np.arange(12))
        pos = verts[np.where(members, vid, 0)]
        centre = (pos * members[..., None]).sum(axis=1) / members.sum(axis=1)[:, None]
        g = field.gradient(centre).astype(np.float64)
        fc = _cut(field, lat, centre)
        g2 = np.maximum((g * g).sum(axis=1), 1e-30)
        moved = centre - (fc / g2)[:, None] * g
        ok = np.linalg.norm(moved - centre, axis=1) <= 0.5 * h
        centre[ok] = moved[ok]

    nt = ntris_t[cfg]
    tc = np.repeat(np.arange(len(cfg), dtype=m.dtype), nt)  # each triangle's cell
    first = np.cumsum(nt, dtype=np.int64) - nt  # the cell's first triangle
    kind = _index(len(tris_t) * mt.MAX_TRIANGLES + len(tc))
    row = np.repeat((cfg * mt.MAX_TRIANGLES - first).astype(kind), nt)
    row += np.arange(len(tc), dtype=kind)  # the triangle's row in the table: its number in its cell
    slots = tris_t.reshape(-1, 3)[row]  # (T, 3): edges 0..11, 12 and 13 the loops' centres
    faces = edges.of(m[tc][:, None], q[tc][:, None], np.minimum(slots, 11))
    if len(cc):
        at = np.nonzero(slots >= 12)
        key = tc[at[0]].astype(np.int64) * 2 + slots[at] - 12
        faces[at] = next_id + np.searchsorted(cc.astype(np.int64) * 2 + cs, key)
    return faces, centre


def _normals(field, lat: Lattice, verts, near_box, faces, dtype=np.float32) -> np.ndarray:
    """Unit normals (V, 3) at `verts`: the field's gradient, the box's face on the caps it cuts
    (`near_box`: the vertices it may cut), the faces' where the gradient vanishes."""
    h = lat.h
    cap = np.zeros(len(verts), dtype=bool)
    near = np.nonzero(near_box)[0]
    cap[near] = _box_max(lat, verts[near]) >= -END * h
    normals = np.zeros(verts.shape, dtype=dtype)
    if cap.any():
        normals[cap] = _box_normal(lat, verts[cap])
    rest = np.nonzero(~cap)[0]
    bad = np.zeros(len(verts), dtype=bool)
    step = CHUNK // GRADIENT_POINTS  # the points a gradient evaluates, at most CHUNK at once
    for s in range(0, len(rest), step):
        part = rest[s:s + step]
        g = field.gradient(verts[part]).astype(np.float64)
        length = np.sqrt(np.einsum("ij,ij->i", g, g))
        bad[part] = ~(length > 0) | ~np.isfinite(length)
        normals[part] = g / np.where(length > 0, length, 1)[:, None]
    if bad.any() and faces is not None:  # a zero gradient: the faces' normals there
        tri = verts[faces]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        acc = np.zeros_like(verts)
        for i in range(3):
            np.add.at(acc, faces[:, i], fn)
        length = np.linalg.norm(acc[bad], axis=1)
        normals[bad] = acc[bad] / np.where(length > 0, length, 1)[:, None]
    return normals


def constant_color(root) -> bool:
    """Whether the scene's colour is provably one colour everywhere: every shape's material
    (the innermost around it, or the default) is the same plain colour, so that any blend of
    them is that colour too. False for a texture, or shapes of two materials."""
    if root is None:
        return False
    from ..oracle.field import DISTANCE, POINT_OPS

    seen, stack, colors = set(), [(root, None)], set()
    while stack:
        node, color = stack.pop()
        if (id(node), color) in seen:
            continue
        seen.add((id(node), color))
        if node.op in DISTANCE:
            colors.add(color)
            if len(colors) > 1:
                return False
            continue
        if node.op == "material":
            if node.args[0].op != "rgb":
                return False
            color = node.args[0].args
        children = node.children[:1] if node.op in POINT_OPS or node.op in GROUPS else \
            node.children
        stack.extend((child, color) for child in children)
    return True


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
