"""Dual contouring on marching cubes' cells, manifold (docs/geometry.md, "Dual contouring").

Marching cubes' surface (mctables: loops of face segments, the ambiguous faces decided alike
by both cells) is a closed manifold whose polygons are the cells' loops and whose vertices are
the crossed lattice edges. Its dual is one too: a vertex per loop, at the minimiser of the
quadratic error of the loop's crossings (their points and the field's normals there: the
planes of the surface near the cell, so that edges and corners come out sharp), kept within
half a cell of its cell; and a quad per crossed edge, joining the loops of the four cells around it. One thing
breaks the dual as a vertex-indexed mesh: a loop that holds both segments of a face, when the
cell across holds both in one loop too, joins the same two vertices twice; so each segment of
such a face gets a vertex of its own in the middle (its two crossings' midpoint), and the two
polygons beside it a fifth corner there.
"""
from __future__ import annotations

import numpy as np

from . import mctables as mt
from .lattice import BRICK, Lattice

DETERMINED = 0.1  # a direction of the quadratic error counts from this share of the largest
MARGIN = 0.5  # how far (in cells) a vertex may leave its cell for a crease just outside it
CYCLE = np.array([0, 2, 3, 1])  # the four cells around an edge, in turn (see _quads)


def _vertices(lat, cells, coords, cfg, vid, points, normals):
    """The loops' vertices: (D, 3) positions and, per (cell, edge) entry, its loop's vertex."""
    loop_of, nloops = mt.tables()[3:5]
    ci, ce = np.nonzero(vid[:, :12] >= 0)
    v = vid[ci, ce].astype(np.int64)
    nl = nloops[cfg].astype(np.int64)
    first = np.cumsum(nl) - nl
    d = first[ci] + loop_of[cfg[ci], ce]
    D = int(nl.sum())
    count = np.bincount(d, minlength=D).astype(np.float64)
    p, n = points[v], normals[v]
    mean = np.stack([np.bincount(d, p[:, k], D) for k in range(3)], axis=1) / count[:, None]
    q = p - mean[d]
    a = np.zeros((D, 3, 3))
    r = np.zeros((D, 3))
    dot = (n * q).sum(axis=1)
    for i in range(3):
        r[:, i] = np.bincount(d, n[:, i] * dot, D)
        for j in range(i, 3):
            a[:, i, j] = a[:, j, i] = np.bincount(d, n[:, i] * n[:, j], D)
    # the least-squares point nearest the mean: the planes' directions that are well
    # determined (eigenvalues of at least DETERMINED of the largest) are solved, the others
    # left at the mean (a flat patch: along its normal only; an edge: across it; a corner)
    lam, u = np.linalg.eigh(a)
    keep = lam >= DETERMINED * lam[:, 2:]
    coef = np.where(keep, np.einsum("dki,dk->di", u, r) / np.where(keep, lam, 1), 0)
    x = mean + np.einsum("dki,di->dk", u, coef)
    # kept near the cell (each loop's cell: the cell of its entries)
    cell_of = np.zeros(D, dtype=np.int64)
    cell_of[d] = ci
    m = cells[0][cell_of]
    lo = np.asarray(lat.origin) + lat.h * (coords[m].astype(np.int64) * BRICK
                                           + np.stack([c[cell_of] for c in cells[1:]], axis=1))
    return np.clip(x, lo - MARGIN * lat.h, lo + (1 + MARGIN) * lat.h), ci, ce, v, d


def _quads(V, ce, v, d, axis, lower_inside):
    """(V, 4): the loop vertices around each crossed edge, in turn, counter-clockwise seen
    from outside. An entry's place around its edge is its edge's number among the cell's
    four along that axis (2 * its offset along the first other axis + along the second);
    CYCLE walks them round."""
    quad = np.full((V, 4), -1, dtype=np.int64)
    quad[v, ce % 4] = d
    if (quad < 0).any():  # cannot happen: the four cells around a crossed edge are kept
        raise AssertionError("a crossed edge without its four cells")
    quad = quad[:, CYCLE]
    # (b, c) is right-handed about the axis for x and z, not y; and the inside's side
    flip = (axis == 1) == lower_inside
    quad[flip] = quad[flip][:, ::-1]
    return quad


def _split(verts, quad) -> list:
    """Each quad as two triangles, along the diagonal whose two triangles fold the less (the
    larger cosine between their normals): across a crease, the one that follows it."""
    p = verts[quad]  # (V, 4, 3)

    def fold(a, b, c, d):  # triangles (a, b, c) and (a, c, d)
        n1 = np.cross(p[:, b] - p[:, a], p[:, c] - p[:, a])
        n2 = np.cross(p[:, c] - p[:, a], p[:, d] - p[:, a])
        return (n1 * n2).sum(axis=1) / np.maximum(
            np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1), 1e-300)

    other = fold(1, 2, 3, 0) > fold(0, 1, 2, 3)
    first = np.where(other[:, None], quad[:, [1, 2, 3]], quad[:, [0, 1, 2]])
    second = np.where(other[:, None], quad[:, [1, 3, 0]], quad[:, [0, 2, 3]])
    return [first, second]


def contour(lat: Lattice, cells, coords, cfg, vid, points, normals, axis, lower_inside):
    """The dual mesh (vertices (D', 3) float64, faces (F, 3)) of marching cubes' cells:
    `cells` (brick, x, y, z) of each cell, `cfg` its configuration, `vid` (C, 14) its edges'
    crossings; `points`, `normals` (V, 3) at the crossings, `axis` and `lower_inside` (V,) of
    their edges."""
    V = len(points)
    verts, ci, ce, v, d = _vertices(lat, cells, coords, cfg, vid, points, normals)
    quad = _quads(V, ce, v, d, axis, lower_inside)
    faces = _split(verts, quad)

    # the segments of doubled faces: a vertex in the middle of each
    doubled = mt.tables()[5]
    dc = np.nonzero(doubled[cfg, 0, 0] >= 0)[0]
    if len(dc):
        seg = doubled[cfg[dc]]  # (K, MAX_DOUBLED, 2) cell edges
        k, s = np.nonzero(seg[..., 0] >= 0)
        cell = dc[k]
        e1, e2 = seg[k, s, 0].astype(np.int64), seg[k, s, 1].astype(np.int64)
        z, w = vid[cell, e1].astype(np.int64), vid[cell, e2].astype(np.int64)
        key = np.minimum(z, w) * V + np.maximum(z, w)
        _, first = np.unique(key, return_index=True)
        cell, e1, e2, z, w = cell[first], e1[first], e2[first], z[first], w[first]
        mids = len(verts) + np.arange(len(z))
        verts = np.concatenate([verts, (points[z] + points[w]) / 2])
        # the face's normal axis: the other axes of the two edges, where their offsets agree
        a1, a2 = mt.EDGE_AXIS[e1], mt.EDGE_AXIS[e2]
        same = mt.EDGE_OFF[e1] == mt.EDGE_OFF[e2]
        normal_axis = np.where(a1 != a2, 3 - a1 - a2,
                               np.argmax(same & (np.arange(3)[None] != a1[:, None]), axis=1))
        # in the polygons of both crossings, the new vertex between this cell's loop and the
        # loop of the cell across the face
        polys = {}
        for crossing, e in ((z, e1), (w, e2)):
            ax = mt.EDGE_AXIS[e]
            first_other = np.where(ax == 0, 1, 0)  # the first of the edge's other axes
            across = np.where(normal_axis == first_other, 2, 1)  # the bit of that offset
            place = e % 4
            other = place ^ across
            for x, a, b, mid in zip(crossing.tolist(), place.tolist(), other.tolist(),
                                    mids.tolist()):
                polys.setdefault(x, []).append((a, b, mid))
        special = np.array(sorted(polys), dtype=np.int64)
        keep = np.ones(V, dtype=bool)
        keep[special] = False
        faces = [f[keep] for f in faces]
        extra = []
        for x in special.tolist():
            ring = quad[x].tolist()
            # the original positions around the edge, in the order of the (maybe flipped) ring
            order = CYCLE.tolist()[::-1] if (axis[x] == 1) == lower_inside[x] else \
                CYCLE.tolist()
            out = []
            for i, vert in enumerate(ring):
                out.append(vert)
                a, b = order[i], order[(i + 1) % 4]
                for pa, pb, mid in polys[x]:
                    if {pa, pb} == {a, b}:
                        out.append(mid)
            apex = next(i for i, vert in enumerate(out) if vert >= mids[0])
            out = out[apex:] + out[:apex]
            extra += [(out[0], out[i], out[i + 1]) for i in range(1, len(out) - 1)]
        faces.append(np.array(extra, dtype=np.int64).reshape(-1, 3))
    return verts, np.concatenate(faces)
