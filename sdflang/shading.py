"""The shading model shared by both back ends: camera basis, lights, constants.

colour = albedo * (AMBIENT * ao + sum over lights of max(dot(n, L), 0) * visibility * light)
       + sum over lights of specular * max(dot(n, H), 0)^shininess * visibility * light
(light = colour * intensity, H the unit half vector of L and the view direction, the specular
term only where dot(n, L) > 0); visibility is 1 (shadows = none), 0 or 1 from a shadow ray
(hard), or the least penumbra term along it and at a point light (soft, `penumbra`); ao is Quilez's
multi-tap occlusion (1 with ao = false). Fog mixes a hit towards the background by
1 - exp(-fog * t). A miss shows the background gradient bottom + (top - bottom) * (dir.y + 1)/2.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .float32 import FLT_MAX
from .ir import bare, eval_sym

AMBIENT = 0.15
SHADOW_STEPS = 64
# over-relaxed sphere tracing of primary rays (Keinert et al. 2014): step OMEGA*d while the
# unbounding spheres of consecutive points overlap; when they do not, step back to a safe
# point and go on with plain steps (docs/rendering.md, "Sphere tracing")
OMEGA = 1.2
SHADOW_OFFSET_REL = 4.0  # the shadow ray starts 4*epsilon*max(1, t) + 1e-3 above the surface
SHADOW_MODES = {"none": 0, "hard": 1, "soft": 2}
# render(march = …): sphere tracing, or the fixed-step walk for fields that are not distances
# (docs/rendering.md, "Fixed-step marching"): samples every `step` along the ray, the first
# sign change refined by at most BISECT_STEPS bisections (or until the bracket is within
# epsilon*max(1, t))
MARCH_MODES = {"sphere": 0, "fixed": 1}
BISECT_STEPS = 16
AO_TAPS = 5  # Quilez's occlusion: h_i = 0.01 + 0.12*i/4, weights 0.95^i, ao = clamp(1 - 3*occ)
MAX_LIGHTS = 8
# both back ends' exact short cuts, each a setting so that a test can compare a picture with and
# without it: soft shadow rays stop once settled, primary rays march only their spans, shadow
# rays take a floor's own steps in one go (floor_steps)
SOFT_EXIT = True
RAY_SPANS = True
FLOOR_STEPS = True


def tone(rgb: np.ndarray, exposure: float, tonemap: str) -> np.ndarray:
    """The last step of both back ends, on the host: exposure, then the optional filmic curve
    (Narkowicz's ACES fit x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14), clipped to [0, 1])."""
    x = rgb * exposure
    if tonemap == "filmic":
        x = np.maximum(x, 0.0)
        x = np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)
    return x


def vec(v, params: dict, memo: dict | None = None) -> np.ndarray:
    """A setting's vector (floats or Syms) as float64 with the given param values."""
    memo = {} if memo is None else memo
    return np.array([float(eval_sym(x, params, memo)) for x in v], dtype=np.float64)


def camera_basis(settings, params: dict):
    """eye, forward, right, up' and tan(fov/2) of the camera (docs/rendering.md), as float64."""
    memo: dict = {}
    cam = settings.camera
    eye, target, up = (vec(cam[k], params, memo) for k in ("eye", "target", "up"))
    fov = float(eval_sym(cam["fov"], params, memo))
    forward = target - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    up2 = np.cross(right, forward)
    return eye, forward, right, up2, math.tan(math.radians(fov) / 2)


# ---------------------------------------------------------------- 2D scenes without a camera
# shown flat, as a 2D viewer would (docs/rendering.md, "2D scenes")
FLAT_BACKGROUND = (0.25, 0.25, 0.25)  # linear mid grey: the default 0.8 grey and dark colours both show
FLAT_MARGIN = 0.05  # of the larger half-extent, on every side
FLAT_DEFAULT = (0.0, 0.0, 2.0, 2.0)  # centre and half-extents where the shapes have no box


def _flat_box(node):
    """The xy extent of a 2D shape's solid, for framing: bounds.py's box, and through round and
    onion (whose box bounds.py leaves open when the child's distance is only a bound), the
    child's extent grown by the radius; None where unknown."""
    from .bounds import info

    box = info(node).box
    if box is not None:
        return box
    kids = node.children
    if node.op in ("material", "union") and kids:
        boxes = [_flat_box(k) for k in kids]
        if any(b is None for b in boxes):
            return None
        return (tuple(map(min, zip(*(b[0] for b in boxes)))),
                tuple(map(max, zip(*(b[1] for b in boxes)))))
    if node.op in ("round", "onion") and isinstance(node.args[0], float):
        b = _flat_box(kids[0])
        r = abs(node.args[0])
        return None if b is None else (tuple(x - r for x in b[0]), tuple(x + r for x in b[1]))
    return None


def flat_view(scene):
    """(cx, cy, bw, bh) for a 2D scene without a `camera`: the window centred on (cx, cy) with
    half-extents at least (bw, bh) — the shapes' box with a margin of FLAT_MARGIN of its larger
    half-extent; along an axis where the box is infinite the centre is 0 and the extent is
    left to the image's aspect (bw or bh 0); with no box, or one infinite both ways,
    FLAT_DEFAULT. Each back end fits it to the image: half-height max(bh, bw/aspect). None for
    a 3D scene or one with a camera. A scene without shapes of its own (a bake) may bring its
    window as `flat_window`."""
    window = getattr(scene, "flat_window", None)
    if window is not None:
        return window
    if scene.dim != 2 or "camera" in scene.settings.given or scene.root is None:
        return None
    try:
        box = _flat_box(scene.root)
    except RecursionError:
        box = None
    if box is None:
        return FLAT_DEFAULT
    centre, half = [], []  # half None: infinite along that axis
    for lo, hi in zip(box[0][:2], box[1][:2]):
        finite = math.isfinite(lo) and math.isfinite(hi)
        centre.append((lo + hi) / 2 if finite else 0.0)
        half.append((hi - lo) / 2 if finite else None)
    known = [h for h in half if h is not None]
    if not known:
        return FLAT_DEFAULT
    m = FLAT_MARGIN * max(known) if max(known) > 0 else 1.0  # a point: a unit window
    bw, bh = (0.0 if h is None else h + m for h in half)
    return (centre[0], centre[1], bw, bh)


def flat_background(scene) -> tuple:
    """(top, bottom) of a flat 2D view: the scene's `background` if it sets one, else
    FLAT_BACKGROUND."""
    if "background" in scene.settings.given:
        return scene.settings.background
    return (FLAT_BACKGROUND, FLAT_BACKGROUND)


def lights(settings, params: dict) -> list[tuple]:
    """(0 directional / 1 point, unit vector towards the light or the position, rgb*intensity)."""
    memo: dict = {}
    out = []
    for li in settings.all_lights():
        v = vec(li.vector, params, memo)
        rgb = vec(li.color, params, memo) * float(eval_sym(li.intensity, params, memo))
        if li.kind == "directional":
            out.append((0, -v / np.linalg.norm(v), rgb))
        else:
            out.append((1, v, rgb))
    return out


# ---------------------------------------------------------------- shadow rays' early exit
MAX_ESCAPE_PLANES = 6


class Escape(NamedTuple):
    lo: tuple | None  # the box of the top-level bounded shapes (None: there are none)
    hi: tuple | None
    planes: list  # the top-level planes, as (unit normal, offset)
    # every bounded top-level shape's distance is at least its box distance (bounds.Info.above):
    # what the soft-shadow exit and the primary rays' limits need
    above: bool


def shadow_escape(scene) -> Escape | None:
    """Where a shadow ray may stop before max_distance. A hard one: once it is outside the box
    of the scene's bounded shapes and moving away from it along some axis, and above every
    top-level plane moving away from it, nothing can block it any more. A soft one (when
    `above`): once no later step can lower its visibility (see `settled`). None when some
    top-level shape has no box (the ray then marches on)."""
    cached = getattr(scene, "_escape", False)
    if cached is not False:
        return cached
    from .bounds import info

    root = bare(scene.root) if scene.root is not None else None
    kids = [bare(k) for k in root.children] if root is not None and root.op == "union" else [root]
    planes, boxes, above, out = [], [], True, None
    for k in kids:
        if k is None:
            break
        if k.op == "plane" and all(isinstance(x, float) for x in (*k.args[0], k.args[1])):
            planes.append((tuple(k.args[0]), k.args[1]))
            continue
        i = info(k)
        if i.box is None:
            break
        boxes.append(i.box)
        above = above and i.traced_above
    else:
        if len(planes) <= MAX_ESCAPE_PLANES and scene.dim == 3:
            lo = tuple(map(_down32, map(min, zip(*(b[0] for b in boxes))))) if boxes else None
            hi = tuple(-_down32(-x) for x in map(max, zip(*(b[1] for b in boxes)))) if boxes else None
            out = Escape(lo, hi, planes, above)
    scene._escape = out
    return out


def _down32(x: float) -> float:
    """A box's low corner as float32 holds it, rounded outwards: -inf below float32's range,
    at most FLT_MAX (the box only grows: a shadow ray stops no earlier)."""
    return -math.inf if x < -FLT_MAX else min(x, FLT_MAX)


def escaped(p, L, escape):
    """numpy: which shadow-ray points p (N, 3), moving along L (N, 3), can no longer be
    blocked (see shadow_escape)."""
    lo, hi, planes, _ = escape
    gone = np.ones(len(p), bool)
    if lo is not None:
        lo, hi = np.asarray(lo), np.asarray(hi)
        gone = np.any(((p > hi) & (L >= 0)) | ((p < lo) & (L <= 0)), axis=1)
    for n, o in planes:
        n = np.asarray(n)
        gone &= (p @ n - o > 0) & (L @ n >= 0)
    return gone


def box_distance_along(p, L, lo, hi):
    """numpy: the distance b from points p (N, 3) to the box [lo, hi], and its derivative g
    along the unit directions L (0 inside the box)."""
    lo, hi = np.asarray(lo), np.asarray(hi)
    q = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    b = np.sqrt(np.sum(q * q, axis=1))
    return b, np.sum(q * np.where(p > hi, L, -L), axis=1) / np.maximum(b, 1e-30)


def slope(p, L, s, escape):
    """numpy: a lower bound, for every later point p + L*u (u >= 0) of shadow rays now at
    distance s along them, of the scene's distance there divided by s + u; 0 where none is
    known (see kernels/trace.cl, shadow_slope). Each top-level bounded shape's distance is at
    least the box's distance b, which is convex along the ray, so b(s + u) >= b + g*u with g its
    derivative; a plane's height h grows as h + c*u. And (a + g*u)/(s + u) >= min(a/s, g)."""
    lo, hi, planes, _ = escape
    lb = np.full(len(p), np.inf)
    if lo is not None:
        b, g = box_distance_along(p, L, lo, hi)
        lb = np.minimum(lb, np.minimum(b / s, g))
    for n, o in planes:
        n = np.asarray(n)
        lb = np.minimum(lb, np.minimum((p @ n - o) / s, L @ n))
    return lb


def penumbra(k: float, d, s, t):
    """The penumbra term of a soft shadow ray's sample d at s along it (s at least 1e-3), whose
    height above the receiver's tangent plane is t = offset + dot(n, L)*s: Quilez's a = k*d/s
    over what the receiver's own horizon leaves, b = k*t/s (both clamped to [0, 1]): a/b where
    a < b, else 1. A flat receiver's own distance is t, so the surface the ray leaves casts no
    penumbra on itself; and a/b >= a, so every bound of k*d/s bounds the term too."""
    s = np.maximum(s, 1e-3)
    a = np.clip(k * d / s, 0.0, 1.0)
    b = np.clip(k * t / s, 0.0, 1.0)
    under = a < b
    return np.where(under, a / np.where(under, b, 1.0), 1.0)


def settled(p, L, s, vis, eps, softness, escape):
    """numpy: which soft shadow rays, at p moving along L with s travelled and visibility vis
    so far, can neither be blocked nor darkened by a later step: the later penumbra terms
    (at least k*d/s, see `penumbra`; the term at a point light too) are all at least
    k*slope >= vis, and d >= slope*s stays above the hit threshold eps*max(1, s)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        lb = slope(p, L, s, escape)
    return (s >= 1e-3) & (lb >= eps) & (lb * s >= eps) & (softness * lb >= vis)


def floor_steps_apply(escape) -> bool:
    """Whether shadow rays may take a floor's steps in one go: one top-level plane, the other
    top-level shapes in a box, each never nearer than its box."""
    return (FLOOR_STEPS and escape is not None and escape.above and escape.lo is not None
            and len(escape.planes) == 1)


def floor_steps(p, L, s, ld, used, eps: float, escape, max_steps: int, k: float, off, lam):
    """numpy: how many of the next samples of shadow rays at p (N, 3), s along them, moving
    along L towards a light at ld, with `used` steps taken, are the floor's own (see
    kernels/trace.cl, floor_steps): (m, the last such sample, the floor's height there, the
    least penumbra term of those samples, for a receiver whose tangent plane the ray leaves at
    height off + lam*s).

    While every top-level shape but the plane is farther than the plane, a step is the plane's
    height h(s) = h0 + c*s (c > 0 for a ray leaving it), so the samples follow
    s' = s + h0 + c*s — no evaluation needed, one multiply-add a sample (and the penumbra
    term of each).
    The others are never nearer than their box, whose distance B is convex along the ray, so
    B(s + u) >= B + g*u (g its derivative); so the plane is the nearest for every sample up to
    s + u* with u* = (B - h)/(c - g) (all of them when g >= c). None of those samples can count
    as a hit (h0 >= eps and c >= eps keep h >= eps*max(1, s)). m is 0 where this does not
    apply; it never takes a ray past its light or its max_steps."""
    lo, hi, ((nrm, o),), _ = escape
    nrm = np.asarray(nrm)
    h = p @ nrm - o
    c = L @ nrm
    h0 = h - c * s
    b, g = box_distance_along(p, L, lo, hi)
    ok = (b > h) & (c >= eps) & (h0 >= eps) & (s >= 1e-3) & (used < max_steps)
    ahead = g < c  # the box's lower bound meets the plane's height at s + reach
    with np.errstate(divide="ignore", invalid="ignore"):
        end = s + np.where(ahead, 0.999 * (b - h) / np.where(ahead, c - g, 1.0), np.inf)
    # the samples s, s + h(s), ... up to end and short of the light: s' = s*(1 + c) + h0
    m = np.zeros(len(p), np.int64)
    pen = np.ones(len(p))
    last, cur, go = s.copy(), s.copy(), ok
    for _ in range(max_steps):
        if not go.any():
            break
        last = np.where(go, cur, last)
        pen = np.where(go, np.minimum(pen, penumbra(k, h0 + c * cur, cur, off + lam * cur)), pen)
        m += go
        nxt = cur * (1.0 + c) + h0
        go = go & (nxt <= end) & (nxt < ld) & (used + m < max_steps)
        cur = np.where(go, nxt, cur)
    return m, last, h0 + c * last, pen


class Spans(NamedTuple):
    """Where each primary ray marches (shading.ray_spans): from `start` to its checked points
    short of `limit`; a ray not stopped by then ends on a top-level plane at `land` (inf: it
    misses). A ray whose `land` is at or before its `start` hits there without a step."""
    start: np.ndarray
    limit: np.ndarray
    land: np.ndarray


def ray_spans(eye, dirs, escape, eps: float, tmax: float) -> Spans:
    """numpy: the part of each primary ray from `eye` along `dirs` (N, 3) that needs marching
    (see kernels/trace.cl, ray_span). Outside the top-level shapes' box grown by
    m = eps*max(tmax, 1), every point is at least m from every bounded shape (each of which is
    never nearer than its box), so no step there can count as a hit except on a top-level
    plane; a plane is an exact distance, so the first such hit is the first point where the
    height of a plane the ray moves towards falls below the hit threshold eps*max(1, t) (one it
    moves away from or along keeps its height above m).
    So a ray marches only inside the grown box — from where it enters it to where it leaves it —
    and lands on a plane analytically before or after that, or misses. A ray that enters the
    box itself, at u, starts later, where it enters the box grown by only
    g = min(2*eps*max(u, 1), m): every point before that is at least g from the box, and its
    threshold eps*max(t, 1) is at most g/2 (t <= u), so none of them can hit either; a ray
    meeting a face of the box there (the top of a row of boxes) starts a hair above it instead
    of m above it, and hits within a step or two rather than crawling down the last m. With the eye within m
    of a plane, every ray marches all the way (start 0, limit tmax, no landing).
    Only with `escape.above`."""
    n = len(dirs)
    lo, hi, planes, _ = escape
    m = eps * max(tmax, 1.0)
    eye = np.asarray(eye, np.float64)
    everywhere = Spans(np.zeros(n), np.full(n, float(tmax)), np.full(n, np.inf))
    land = np.full(n, np.inf)
    for nrm, o in planes:
        h0 = float(eye @ np.asarray(nrm)) - o
        if h0 <= m:
            return everywhere
        c = dirs @ np.asarray(nrm)
        down = np.where(c < 0, -c, 1.0)
        # the first t where the height h0 + c*t is below eps*max(1, t): the hit rule's own
        # crossing (for t >= 1 h0/(eps - c), before that (h0 - eps)/(-c))
        far = h0 / (eps + down)
        first = np.where(far >= 1.0, far, (h0 - eps) / down)
        land = np.minimum(land, np.where(c < 0, first, np.inf))
    land = np.where(land < tmax, land, np.inf)
    start, limit = np.full(n, float(tmax)), np.full(n, float(tmax))
    if lo is not None:
        t0, t1 = _slabs(eye, dirs, lo, hi, m, tmax)
        crossed = t0 <= t1
        # a ray that enters the box itself at u is at least g = 2*eps*max(u, 1) from it until
        # it enters the box grown by g, and the threshold there is at most half that: it
        # starts there (nearer the box than at m, where the limit needs m)
        u0, u1 = _slabs(eye, dirs, lo, hi, 0.0, tmax)
        g = np.minimum(2.0 * eps * np.maximum(u0, 1.0), m)
        g0, _ = _slabs(eye, dirs, lo, hi, g, tmax)
        t0 = np.where(u0 <= u1, np.maximum(t0, g0), t0)
        start = np.where(crossed, t0, tmax)
        limit = np.where(crossed, t1, tmax)
    return Spans(start, limit, land)


def _slabs(eye, dirs, lo, hi, grow, tmax):
    """Where each ray from `eye` along `dirs` enters and leaves the box lo..hi grown by `grow`
    (a number, or one per ray), clipped to [0, tmax]: (t0, t1), t0 > t1 where it misses."""
    n = len(dirs)
    t0, t1 = np.zeros(n), np.full(n, float(tmax))
    for a in range(3):
        l, h, e, d = lo[a] - grow, hi[a] + grow, eye[a], dirs[:, a]
        zero = d == 0
        dd = np.where(zero, 1.0, d)
        ta, tb = (l - e) / dd, (h - e) / dd
        inside = (l <= e) & (e <= h)
        t0 = np.maximum(t0, np.where(zero, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb)))
        t1 = np.minimum(t1, np.where(zero, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb)))
    return t0, t1
