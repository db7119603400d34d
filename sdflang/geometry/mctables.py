"""The marching-cubes tables, made from the cube's geometry when first asked for, not typed in
(docs/geometry.md, "Meshes").

A cell's corner c = 4*dx + 2*dy + dz sits at (dx, dy, dz); its edge e = 4*axis + q joins the
corner at EDGE_OFF[e] to the next one along EDGE_AXIS[e]. A cell's *configuration* is its
corner code (bit c set when corner c is inside, the field below zero) and one decision bit per
face (bit f of 6: for an ambiguous face, whether its inside corners are connected; 0 for the
others): index code * 64 + bits.

On each face (its corners counter-clockwise seen from outside the cell) the surface crosses 0,
2 or 4 of its edges, and the crossings are joined in pairs by segments, each running from a
crossing where the face's boundary (counter-clockwise) enters the inside to one where it
leaves it: the surface's triangles are then counter-clockwise seen from outside. A crossed edge
of the cell lies on two faces, where it starts one segment and ends the other, so the segments
chain into closed loops around the cell, and a face shared by two cells gets the same segments
(in opposite directions) from both: the loops of neighbouring cells meet edge to edge. Each
loop is then triangulated: as a fan from its first vertex, or, when it holds both segments of
one face (a fan could then join two vertices of that face that the neighbouring cell also
joins), as a fan around an extra vertex at the loop's centre (slots 12 and 13).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

CORNERS = np.array([(c >> 2 & 1, c >> 1 & 1, c & 1) for c in range(8)], dtype=np.int64)
EDGE_AXIS = np.repeat(np.arange(3), 4)
EDGE_OFF = np.zeros((12, 3), dtype=np.int64)  # the edge's lower corner, as an offset
for _a in range(3):
    _b, _c = sorted({0, 1, 2} - {_a})
    for _q in range(4):
        EDGE_OFF[4 * _a + _q, _b], EDGE_OFF[4 * _a + _q, _c] = _q >> 1, _q & 1
AXIS_EDGES = np.array([0, 4, 8])  # the edges from corner 0, along x, y, z
EDGE_CORNERS = np.array([[int((o * (4, 2, 1)).sum()), int((o * (4, 2, 1)).sum()) + (4, 2, 1)[a]]
                         for o, a in zip(EDGE_OFF, EDGE_AXIS)], dtype=np.int64)

_CODES = np.arange(256)[:, None]
CROSSED = ((_CODES >> EDGE_CORNERS[:, 0]) & 1) != ((_CODES >> EDGE_CORNERS[:, 1]) & 1)  # (256, 12)


def _faces():
    """FACE_CORNERS (6, 4): each face's corners counter-clockwise seen from outside the cell;
    FACE_EDGES (6, 4): the cell edge from its corner i to corner i + 1."""
    edge_of = {frozenset(map(int, ec)): e for e, ec in enumerate(EDGE_CORNERS)}
    corners, edges = [], []
    for a in range(3):
        b, c = (a + 1) % 3, (a + 2) % 3  # (b, c, a) is right-handed
        for s in (0, 1):
            ring = [(0, 0), (1, 0), (1, 1), (0, 1)]
            if s == 0:  # seen from -a: the other way round
                ring = ring[::-1]
            cs = []
            for u, v in ring:
                p = [0, 0, 0]
                p[a], p[b], p[c] = s, u, v
                cs.append(4 * p[0] + 2 * p[1] + p[2])
            corners.append(cs)
            edges.append([edge_of[frozenset((cs[i], cs[(i + 1) % 4]))] for i in range(4)])
    return np.array(corners, dtype=np.int64), np.array(edges, dtype=np.int64)


FACE_CORNERS, FACE_EDGES = _faces()
AMBIGUOUS = (0b0101, 0b1010)  # face codes (bit i: face corner i inside) with four crossings


def face_segments(fc: int, connected: bool) -> list:
    """The segments (from, to) as face edge numbers 0..3 of a face whose corners' insides are
    the bits of fc; `connected`: for an ambiguous face, whether its inside corners are joined."""
    inside = [(fc >> i) & 1 for i in range(4)]
    if fc in AMBIGUOUS:
        if connected:  # cut off each outside corner j: from edge j (entering) to edge j-1
            return [(j, (j - 1) % 4) for j in range(4) if not inside[j]]
        return [((j - 1) % 4, j) for j in range(4) if inside[j]]  # cut off each inside corner
    enter = [i for i in range(4) if not inside[i] and inside[(i + 1) % 4]]
    leave = [i for i in range(4) if inside[i] and not inside[(i + 1) % 4]]
    return list(zip(enter, leave))


_FACE_CORNERS, _FACE_EDGES = FACE_CORNERS.tolist(), FACE_EDGES.tolist()


def face_codes(code: int) -> list:
    return [sum(((code >> c) & 1) << i for i, c in enumerate(cs)) for cs in _FACE_CORNERS]


def _triangles(code: int, bits: int):
    """The triangles (as slots: edges 0..11, centres 12..13), the centres' loops, the loops
    (lists of edges) and the segments (pairs of edges) of the faces a loop holds both segments
    of, of one configuration."""
    nxt, face_of = {}, {}
    for f, fc in enumerate(face_codes(code)):
        for a, b in face_segments(fc, bool(bits >> f & 1)):
            ea, eb = _FACE_EDGES[f][a], _FACE_EDGES[f][b]
            assert ea not in nxt
            nxt[ea], face_of[ea] = eb, f
    tris, centres, loops, doubled = [], [], [], []
    seen = set()
    for start in sorted(nxt):
        if start in seen:
            continue
        loop = [start]
        while nxt[loop[-1]] != start:
            loop.append(nxt[loop[-1]])
        seen.update(loop)
        loops.append(loop)
        faces = [face_of[e] for e in loop]
        doubled += [(e, nxt[e]) for e, f in zip(loop, faces) if faces.count(f) > 1]
        if len(set(faces)) < len(faces):  # two segments of one face: around a centre
            slot = 12 + len(centres)
            centres.append(loop)
            tris += [(slot, e, nxt[e]) for e in loop]
        else:
            tris += [(loop[0], loop[i], loop[i + 1]) for i in range(1, len(loop) - 1)]
    return tris, centres, loops, doubled


MAX_TRIANGLES = 12
MAX_DOUBLED = 12
AMBIGUOUS_FACES = np.array([sum((fc in AMBIGUOUS) << f for f, fc in enumerate(face_codes(code)))
                            for code in range(256)], dtype=np.int64)  # bit f: face f ambiguous


@lru_cache(maxsize=1)
def tables():
    """Marching cubes: TRIS (16384, MAX_TRIANGLES, 3) int8 slots, -1 past the end; NTRIS
    (16384,) int8; CENTRES (16384, 2, 12) bool: the edges of the loop around each centre slot.
    Dual contouring: LOOP_OF (16384, 12) int8, the loop of each crossed edge (-1: none);
    NLOOPS (16384,) int8; DOUBLED (16384, MAX_DOUBLED, 2) int8, the segments (pairs of edges)
    on the faces some loop holds both segments of, -1 past the end."""
    tris = np.full((256 * 64, MAX_TRIANGLES, 3), -1, dtype=np.int8)
    ntris = np.zeros(256 * 64, dtype=np.int8)
    centres = np.zeros((256 * 64, 2, 12), dtype=bool)
    loop_of = np.full((256 * 64, 12), -1, dtype=np.int8)
    nloops = np.zeros(256 * 64, dtype=np.int8)
    doubled = np.full((256 * 64, MAX_DOUBLED, 2), -1, dtype=np.int8)
    for code in range(1, 255):
        amb = [f for f, fc in enumerate(face_codes(code)) if fc in AMBIGUOUS]
        for k in range(1 << len(amb)):
            bits = sum(((k >> i) & 1) << f for i, f in enumerate(amb))
            t, cs, loops, dbl = _triangles(code, bits)
            assert len(t) <= MAX_TRIANGLES and len(cs) <= 2 and len(dbl) <= MAX_DOUBLED
            cfg = code * 64 + bits
            tris[cfg, :len(t)] = t
            ntris[cfg] = len(t)
            for s, loop in enumerate(cs):
                centres[cfg, s, loop] = True
            for i, loop in enumerate(loops):
                loop_of[cfg, loop] = i
            nloops[cfg] = len(loops)
            if dbl:
                doubled[cfg, :len(dbl)] = dbl
    return tris, ntris, centres, loop_of, nloops, doubled
