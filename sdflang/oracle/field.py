"""The numpy float64 interpreter of the IR: distances and material colours of a batch of points.

This is the living definition of the IR and the test oracle for the OpenCL back end: every
formula is the one in docs/language.md's Reference as written, evaluated on a whole (N, 3) or (N, 2) batch
per node (never a Python loop per point). The tables DISTANCE, POINT_OPS and COMBINE are keyed by
the same op names as the spec table (sdflang/spec.py) and the OpenCL back end.
"""
from __future__ import annotations

import numpy as np

from ..bvh import GROUPS
from ..ir import Node, Sym, eval_sym, regular_polygon_unit
from . import texture

TAU = 2.0 * np.pi


class Env:
    """Param values and the Sym memo of one evaluation."""

    def __init__(self, params: dict):
        self.params = params
        self.memo: dict = {}

    def s(self, x) -> np.float64:
        return eval_sym(x, self.params, self.memo) if isinstance(x, Sym) else np.float64(x)

    def v(self, xs) -> np.ndarray:
        return np.array([self.s(x) for x in xs], dtype=np.float64)


def _len(q):
    return np.sqrt(np.sum(q * q, axis=-1))


def _clamp(x, a, b):
    return np.minimum(np.maximum(x, a), b)


def _safe_div(a, b):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(b != 0, a / np.where(b != 0, b, 1.0), 0.0)


# --------------------------------------------------------------------------- primitives
def sd_sphere(env, p, r):
    return _len(p) - env.s(r)


def sd_box(env, p, size, rnd):
    rnd = env.s(rnd)
    q = np.abs(p) - env.v(size) / 2 + rnd
    return _len(np.maximum(q, 0)) + np.minimum(np.max(q, axis=1), 0) - rnd


def sd_torus(env, p, major, minor):
    q = np.stack([np.hypot(p[:, 0], p[:, 2]) - env.s(major), p[:, 1]], axis=1)
    return _len(q) - env.s(minor)


def sd_cylinder(env, p, r, h):
    d = np.abs(np.stack([np.hypot(p[:, 0], p[:, 2]), p[:, 1]], axis=1)) - np.array(
        [env.s(r), env.s(h) / 2])
    return np.minimum(np.maximum(d[:, 0], d[:, 1]), 0) + _len(np.maximum(d, 0))


def _segment_dist(p, a, b):
    pa, ba = p - a, b - a
    h = _clamp(_safe_div(pa @ ba, np.dot(ba, ba)), 0.0, 1.0)
    return _len(pa - ba * h[:, None])


def sd_capsule(env, p, a, b, r):
    return _segment_dist(p, env.v(a), env.v(b)) - env.s(r)


def sd_cone(env, p, r1, r2, h):
    """Quilez's sdCappedCone: radius r1 at y = -h/2, r2 at y = +h/2."""
    r1, r2, hh = env.s(r1), env.s(r2), env.s(h) / 2
    qx, qy = np.hypot(p[:, 0], p[:, 2]), p[:, 1]
    k1 = np.array([r2, hh])
    k2 = np.array([r2 - r1, 2 * hh])
    cax = qx - np.minimum(qx, np.where(qy < 0, r1, r2))
    cay = np.abs(qy) - hh
    t = _clamp(((k1[0] - qx) * k2[0] + (k1[1] - qy) * k2[1]) / np.dot(k2, k2), 0.0, 1.0)
    cbx = qx - k1[0] + k2[0] * t
    cby = qy - k1[1] + k2[1] * t
    s = np.where((cbx < 0) & (cay < 0), -1.0, 1.0)
    return s * np.sqrt(np.minimum(cax * cax + cay * cay, cbx * cbx + cby * cby))


def sd_plane(env, p, normal, offset):
    return p @ env.v(normal) - env.s(offset)


def sd_ellipsoid(env, p, radii):
    r = env.v(radii)
    k0 = _len(p / r)
    k1 = _len(p / (r * r))
    with np.errstate(divide="ignore", invalid="ignore"):
        d = k0 * (k0 - 1) / k1
    return np.where(k1 > 0, d, -np.min(r))


def sd_octahedron(env, p, s):
    """Quilez's exact sdOctahedron; in the face region the distance is m/sqrt(3) in float64 (the
    kernel's 0.57735027f is its float32 rounding)."""
    s = env.s(s)
    p = np.abs(p)
    m = p.sum(axis=1) - s
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    cx, cy = 3 * x < m, 3 * y < m
    cz = 3 * z < m
    # q = p.xyz, p.yzx or p.zxy by the first condition that holds
    qx = np.where(cx, x, np.where(cy, y, z))
    qy = np.where(cx, y, np.where(cy, z, x))
    qz = np.where(cx, z, np.where(cy, x, y))
    k = _clamp(0.5 * (qz - qy + s), 0.0, s)
    inner = np.sqrt(qx * qx + (qy - s + k) ** 2 + (qz - k) ** 2)
    return np.where(cx | cy | cz, inner, m / np.sqrt(3.0))


def sd_circle(env, p, r):
    return _len(p) - env.s(r)


def sd_rect(env, p, size, rnd):
    return sd_box(env, p, size, rnd)


def sd_segment(env, p, a, b):
    return _segment_dist(p, env.v(a), env.v(b))


def _polygon(p, v):
    """Quilez's sdPolygon over vertices v (M, 2), even-odd sign."""
    d = np.sum((p - v[0]) ** 2, axis=1)
    s = np.ones(len(p))
    n = len(v)
    for i in range(n):
        j = i - 1 if i > 0 else n - 1
        e = v[j] - v[i]
        w = p - v[i]
        t = _clamp(_safe_div(w @ e, np.dot(e, e)), 0.0, 1.0)
        b = w - e * t[:, None]
        d = np.minimum(d, np.sum(b * b, axis=1))
        c1 = p[:, 1] >= v[i][1]
        c2 = p[:, 1] < v[j][1]
        c3 = e[0] * w[:, 1] > e[1] * w[:, 0]
        flip = (c1 & c2 & c3) | (~c1 & ~c2 & ~c3)
        s = np.where(flip, -s, s)
    return s * np.sqrt(d)


def sd_polygon(env, p, points):
    return _polygon(p, np.array(points, dtype=np.float64))


def regular_polygon_vertices(n: int, r):
    return np.array(regular_polygon_unit(n)) * r


def sd_regular_polygon(env, p, n, r):
    return _polygon(p, regular_polygon_vertices(n, env.s(r)))


DISTANCE = {
    "sphere": sd_sphere, "box": sd_box, "torus": sd_torus, "cylinder": sd_cylinder,
    "capsule": sd_capsule, "cone": sd_cone, "plane": sd_plane, "ellipsoid": sd_ellipsoid,
    "octahedron": sd_octahedron, "circle": sd_circle, "rect": sd_rect, "segment": sd_segment,
    "polygon": sd_polygon, "regular_polygon": sd_regular_polygon,
}


# --------------------------------------------------------------------------- domain operations
# Each maps (env, p, *args) -> (p', post) where post(d) finishes the distance (or None).
def p_translate(env, p, v):
    return p - env.v(v), None


def p_rotate(env, p, m):
    n = p.shape[1]
    r = env.v(m).reshape(n, n)
    return p @ r, None  # row vectors: (R^T p)^T = p^T R


def p_scale(env, p, s):
    s = env.s(s)
    return p / s, lambda d: d * s


def p_scale_axes(env, p, s):
    s = env.v(s)
    return p / s, lambda d: d * np.min(s)


def p_repeat(env, p, period):
    c = env.v(period)
    safe = np.where(c > 0, c, 1.0)
    q = (p + safe / 2) - safe * np.floor((p + safe / 2) / safe) - safe / 2
    return np.where(c > 0, q, p), None


def p_repeat_limited(env, p, period, counts):
    c = env.v(period)
    n = np.array(counts, dtype=np.float64)
    safe = np.where(c > 0, c, 1.0)
    i = _clamp(np.floor(p / safe + (n - 1) / 2 + 0.5), 0.0, n - 1)
    q = p - safe * (i - (n - 1) / 2)
    return np.where(c > 0, q, p), None


def p_repeat_polar(env, p, n):
    s = TAU / n
    if p.shape[1] == 2:
        x, z = p[:, 0], p[:, 1]
    else:
        x, z = p[:, 0], p[:, 2]
    r = np.hypot(x, z)
    a = np.arctan2(z, x)
    a = (a + s / 2) - s * np.floor((a + s / 2) / s) - s / 2
    if p.shape[1] == 2:
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1), None
    return np.stack([r * np.cos(a), p[:, 1], r * np.sin(a)], axis=1), None


def p_round(env, p, r):
    r = env.s(r)
    return p, lambda d: d - r


def p_onion(env, p, t):
    t = env.s(t)
    return p, lambda d: np.abs(d) - t


def p_extrude(env, p, h):
    h = env.s(h)
    z = p[:, 2]

    def post(d):
        wx, wy = d, np.abs(z) - h / 2
        return np.minimum(np.maximum(wx, wy), 0) + np.hypot(np.maximum(wx, 0), np.maximum(wy, 0))
    return p[:, :2], post


def p_revolve(env, p, offset):
    q = np.stack([np.hypot(p[:, 0], p[:, 2]) - env.s(offset), p[:, 1]], axis=1)
    return q, None


def p_material(env, p, color, specular, shininess):
    return p, None


POINT_OPS = {
    "translate": p_translate, "rotate": p_rotate, "scale": p_scale, "scale_axes": p_scale_axes,
    "repeat": p_repeat, "repeat_limited": p_repeat_limited, "repeat_polar": p_repeat_polar,
    "round": p_round, "onion": p_onion, "extrude": p_extrude, "revolve": p_revolve,
    "material": p_material,
}


# --------------------------------------------------------------------------- combinators
# Each takes (env, a, b, *args) -> (d, h) for one step of the left fold: h is the weight of a
# in the material mix (1 keeps a's, 0 keeps b's).
def op_union(env, a, b):
    return np.minimum(a, b), (a <= b).astype(np.float64)


def op_intersection(env, a, b):
    return np.maximum(a, b), (a >= b).astype(np.float64)


def op_difference(env, a, b):
    return np.maximum(a, -b), np.ones_like(a)


def _smooth_k(env, k):
    k = env.s(k)
    return k, (k if k > 0 else 1.0)


def op_smooth_union(env, a, b, k):
    k, ks = _smooth_k(env, k)
    if not k > 0:
        return op_union(env, a, b)
    h = _clamp(0.5 + 0.5 * (b - a) / ks, 0.0, 1.0)
    return b + (a - b) * h - k * h * (1 - h), h


def op_smooth_intersection(env, a, b, k):
    k, ks = _smooth_k(env, k)
    if not k > 0:
        return op_intersection(env, a, b)
    h = _clamp(0.5 - 0.5 * (b - a) / ks, 0.0, 1.0)
    return b + (a - b) * h + k * h * (1 - h), h


def op_smooth_difference(env, a, b, k):
    k, ks = _smooth_k(env, k)
    if not k > 0:
        return op_difference(env, a, b)
    h = _clamp(0.5 - 0.5 * (a + b) / ks, 0.0, 1.0)
    return a + (-b - a) * h + k * h * (1 - h), np.ones_like(a)


COMBINE = {
    "union": op_union, "intersection": op_intersection, "difference": op_difference,
    "smooth_union": op_smooth_union, "smooth_intersection": op_smooth_intersection,
    "smooth_difference": op_smooth_difference,
}

DEFAULT_MATERIAL = ((0.8, 0.8, 0.8), 0.2, 32.0)


def bound(s, b):
    """A group behind its box (bvh.py): s, raised to the box distance b outside the box."""
    return np.where((b > s) & (b > 0), b, s)


# --------------------------------------------------------------------------- evaluation
class Field:
    """Evaluates one scene's IR on a batch of points: the contract's distances, or with
    `tracing` what the tracer steps by (a group of bounds raised to its box distance outside
    its box, bvh.py)."""

    def __init__(self, params: dict, tracing: bool = False):
        self.env = Env(params)
        self.tracing = tracing

    def _bound(self, node, d, p):
        # an exact child is never below its box distance: the contract's value is d either way
        if not self.tracing:
            return d
        if node.op == "ring_bound":
            return bound(d, ring_distance(p, *node.args))
        return bound(d, box_distance(p, *node.args))

    def distance(self, node: Node, p: np.ndarray) -> np.ndarray:
        op = node.op
        if op in DISTANCE:
            return DISTANCE[op](self.env, p, *node.args)
        if op in GROUPS:
            return self._bound(node, self.distance(node.children[0], p), p)
        if op in POINT_OPS:
            q, post = POINT_OPS[op](self.env, p, *node.args)
            d = self.distance(node.children[0], q)
            return d if post is None else post(d)
        fn = COMBINE[op]
        d = self.distance(node.children[0], p)
        for child in node.children[1:]:
            d, _ = fn(self.env, d, self.distance(child, p), *node.args)
        return d

    def material(self, node: Node, p: np.ndarray, inherited):
        """(distance, (rgb (N,3), specular (N,), shininess (N,))) with the contract's rules."""
        op = node.op
        if op in DISTANCE:
            return DISTANCE[op](self.env, p, *node.args), inherited
        if op in GROUPS:
            d, m = self.material(node.children[0], p, inherited)
            return self._bound(node, d, p), m
        if op in POINT_OPS:
            q, post = POINT_OPS[op](self.env, p, *node.args)
            if op == "material":
                color, spec, shin = node.args
                n = len(p)
                inherited = (texture.evaluate(self.env, color, p),
                             np.full(n, self.env.s(spec)), np.full(n, self.env.s(shin)))
            d, m = self.material(node.children[0], q, inherited)
            return (d if post is None else post(d)), m
        fn = COMBINE[op]
        d, m = self.material(node.children[0], p, inherited)
        for child in node.children[1:]:
            db, mb = self.material(child, p, inherited)
            d, h = fn(self.env, d, db, *node.args)
            m = tuple(_mix(b, a, h[:, None] if a.ndim == 2 else h) for a, b in zip(m, mb))
        return d, m


def ring_distance(p, r_in, r_out, lo, hi):
    """A `ring_bound`'s b (bvh.py): max(r_in - r, r - r_out, lo - y, y - hi)."""
    if p.shape[1] == 2:
        r = np.hypot(p[:, 0], p[:, 1])
        return np.maximum(r_in - r, r - r_out)
    r = np.hypot(p[:, 0], p[:, 2])
    return np.maximum(np.maximum(r_in - r, r - r_out), np.maximum(lo - p[:, 1], p[:, 1] - hi))


def box_distance(p, lo, hi):
    """The exact signed distance to the axis-aligned box [lo, hi] (a `bound` node's box)."""
    lo, hi = np.asarray(lo), np.asarray(hi)
    q = np.abs(p - (lo + hi) / 2) - (hi - lo) / 2
    return _len(np.maximum(q, 0.0)) + np.minimum(q.max(axis=1), 0.0)


def _mix(b, a, h):
    """b + (a - b)*h, exactly a where h = 1 and exactly b where h = 0."""
    return np.where(h == 1, a, np.where(h == 0, b, b + (a - b) * h))


def default_material(n: int):
    rgb, spec, shin = DEFAULT_MATERIAL
    return (np.tile(np.array(rgb), (n, 1)), np.full(n, spec), np.full(n, shin))
