"""The oracle's renderer: the same camera, sphere tracer, normals and shading as
kernels/trace.cl, in numpy float64, vectorised over the pixels (the reference, not the fast path).

Shading (sdflang/shading.py): colour = albedo * (ambient + sum over lights of
max(dot(n, L), 0) * visibility * light colour * intensity); a miss shows the background gradient.
"""
from __future__ import annotations

import numpy as np

from .. import shading
from ..shading import (AMBIENT, AO_TAPS, BISECT_STEPS, OMEGA, SHADOW_MODES, SHADOW_OFFSET_REL,
                       SHADOW_STEPS, camera_basis, escaped, floor_steps, lights, penumbra,
                       ray_spans, settled, shadow_escape, vec)
from .field import Field, default_material


def primary_rays(settings, params, width: int, height: int):
    """Ray origins (3,) and unit directions (H*W, 3) of the camera (docs/rendering.md, Camera)."""
    eye, fwd, right, up, tan_half = camera_basis(settings, params)
    i = np.arange(width) + 0.5
    j = np.arange(height) + 0.5
    u = (2 * i / width - 1) * (width / height) * tan_half
    v = (1 - 2 * j / height) * tan_half
    uu, vv = np.meshgrid(u, v)
    d = fwd[None, :] + uu.reshape(-1, 1) * right[None, :] + vv.reshape(-1, 1) * up[None, :]
    return eye, d / np.linalg.norm(d, axis=1, keepdims=True)


def march(field: Field, root, origins, dirs, max_steps, eps, tmax, omega=OMEGA, spans=None):
    """Over-relaxed sphere tracing of every ray: (t, hit mask, steps). A step is omega*d
    while the unbounding spheres of consecutive points overlap (|d| + |d_prev| >= the last
    step); where they do not, the step is undone to a safe point and omega becomes 1. With
    `spans` (shading.ray_spans) a ray starts at its span's start, and one whose checked point
    (not one reached by a failed step) is at or beyond its limit ends: on its landing plane,
    or as a miss."""
    n = len(dirs)
    t = np.zeros(n)
    hit = np.zeros(n, bool)
    active = np.ones(n, bool)
    if spans is not None:
        t = spans.start.copy()
        landed = spans.land <= spans.start
        t[landed] = spans.land[landed]
        hit[landed] = True
        active = ~landed & (t < tmax)
    steps = np.zeros(n, np.int64)
    w = np.full(n, float(omega))
    prev = np.zeros(n)
    step = np.zeros(n)
    for _ in range(max_steps):
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        o = origins if origins.ndim == 1 else origins[idx]
        d = field.distance(root, o + dirs[idx] * t[idx, None])
        steps[idx] += 1
        r = np.abs(d)
        fail = (w[idx] > 1) & (r + prev[idx] < step[idx])
        step[idx] = np.where(fail, step[idx] - w[idx] * step[idx], d * w[idx])
        w[idx[fail]] = 1.0
        prev[idx] = r
        h = ~fail & (d < eps * np.maximum(t[idx], 1.0))
        hit[idx[h]] = True
        if spans is not None:  # past the limit only a landing plane can be hit
            past = ~h & ~fail & (t[idx] >= spans.limit[idx])
            lands = idx[past][spans.land[idx[past]] < np.inf]
            t[lands] = spans.land[lands]
            hit[lands] = True
            h = h | past
        go = idx[~h]
        t[go] += step[go]
        active[idx[h]] = False
        active[go[t[go] >= tmax]] = False
    return t, hit, steps


def march_fixed(field: Field, root, origins, dirs, max_steps, eps, tmax, step, spans=None):
    """render(march = fixed): (t, hit mask, steps) of rays that walk from their start t0 by
    `step` (samples t0 + n*step, at most max_steps of them) to the first sample inside
    (d < 0), for fields whose values are not distances (docs/rendering.md, "Fixed-step
    marching"). A ray inside at its first sample hits there; otherwise the bracket
    [t - step, t] is bisected at most BISECT_STEPS times or until it is within
    epsilon*max(1, lo), and the ray hits at the bracket's outer end lo. A ray past its span's
    limit (`spans`, as in `march`) lands on its plane or misses; one at max_distance misses.
    `steps` counts the evaluations, walk and bisection."""
    n = len(dirs)
    t0 = np.zeros(n)
    hit = np.zeros(n, bool)
    active = np.ones(n, bool)
    limit, land = np.full(n, float(tmax)), np.full(n, np.inf)
    if spans is not None:
        t0 = spans.start.copy()
        limit, land = spans.limit, spans.land
        landed = land <= t0
        t0[landed] = land[landed]
        hit[landed] = True
        active = ~landed & (t0 < tmax)
    t = t0.copy()
    steps = np.zeros(n, np.int64)
    walked = np.zeros(n, np.int64)
    cross = np.zeros(n, bool)

    def at(idx, s):
        o = origins if origins.ndim == 1 else origins[idx]
        return field.distance(root, o + dirs[idx] * s[:, None])

    for _ in range(max_steps):  # the walk
        idx = np.nonzero(active)[0]
        if len(idx) == 0:
            break
        d = at(idx, t[idx])
        steps[idx] += 1
        walked[idx] += 1
        neg = d < 0
        first = idx[neg & (walked[idx] == 1)]
        hit[first] = True
        cross[idx[neg & (walked[idx] > 1)]] = True
        go = idx[~neg]
        past = go[t[go] >= limit[go]]  # only its plane can be hit
        lands = past[land[past] < np.inf]
        t[lands] = land[lands]
        hit[lands] = True
        go = go[t[go] < limit[go]]
        t[go] = t0[go] + walked[go] * step
        active[idx] = False
        active[go[(t[go] < tmax) & (walked[go] < max_steps)]] = True
    idx = np.nonzero(cross)[0]  # the bisection of each first crossing
    lo, hi = t0[idx] + (walked[idx] - 2) * step, t[idx].copy()  # the sample before
    nb = 0
    while len(idx):
        live = hi - lo > eps * np.maximum(lo, 1.0)
        if nb >= BISECT_STEPS or not live.any():
            break
        m = 0.5 * (lo + hi)
        d = at(idx[live], m[live])
        steps[idx[live]] += 1
        ins = np.zeros(len(idx), bool)
        ins[live] = d < 0
        out = live & ~ins
        hi = np.where(ins, m, hi)
        lo = np.where(out, m, lo)
        nb += 1
    t[idx] = lo
    hit[idx] = True
    return t, hit, steps


def visibility_fixed(field, root, p, n, t, L, ldist, eps, step, max_steps, escape=None):
    """Shadow rays with march = fixed: from p + n*offset (as `visibility`) along L, samples
    s = j*step for j < max_steps short of ldist; 0 where a sample is inside (d < 0), else 1 (no
    penumbra: the field is not a distance). A ray that can no longer be blocked
    (shading.shadow_escape) stops lit."""
    vis = np.ones(len(p))
    off = SHADOW_OFFSET_REL * eps * np.maximum(t, 1.0) + 1e-3
    s0 = p + n * off[:, None]
    act = np.ones(len(p), bool)
    for j in range(max_steps):
        idx = np.nonzero(act)[0]
        if len(idx) == 0:
            break
        d = field.distance(root, s0[idx] + L[idx] * (j * step))
        blocked = d < 0
        vis[idx[blocked]] = 0.0
        s1 = (j + 1) * step
        go = idx[~blocked & (s1 < ldist[idx])]
        act[:] = False
        if escape is not None and len(go):
            go = go[~escaped(s0[go] + L[go] * s1, L[go], escape)]
        act[go] = True
    return vis


def normals(field: Field, root, p):
    """Tetrahedral-stencil unit normals; (0, 1, 0) where the gradient vanishes."""
    h = np.maximum(5e-4, 2e-5 * np.linalg.norm(p, axis=1))[:, None]
    ks = np.array([[1, -1, -1], [-1, -1, 1], [-1, 1, -1], [1, 1, 1]], dtype=np.float64)
    g = sum(k[None, :] * field.distance(root, p + k[None, :] * h)[:, None] for k in ks)
    length = np.linalg.norm(g, axis=1, keepdims=True)
    out = np.where(length > 0, g / np.where(length > 0, length, 1), 0.0)
    out[length[:, 0] == 0] = (0.0, 1.0, 0.0)
    return out


def occlusion(field: Field, root, p, n):
    """Quilez's multi-tap ambient occlusion: 1 open, 0 fully occluded."""
    occ = np.zeros(len(p))
    w = 1.0
    for i in range(AO_TAPS):
        h = 0.01 + 0.12 * i / 4.0
        occ += (h - field.distance(root, p + n * h)) * w
        w *= 0.95
    return np.clip(1.0 - 3.0 * occ, 0.0, 1.0)


def visibility(field, root, p, n, t, L, ldist, mode, eps, softness, escape=None, point=False):
    """1 where the light reaches p, 0 in shadow, a penumbra in between for soft shadows: the
    least penumbra term (shading.penumbra) of the ray's samples and, for a `point` light the
    ray reaches, of the light's own position. A hard shadow ray that has left everything
    behind (`escape`, shading.shadow_escape) stops, and so does a soft one that no later step
    can darken (shading.settled); the floor's own steps are taken in one go
    (shading.floor_steps)."""
    vis = np.ones(len(p))
    if mode == 0:
        return vis
    off = SHADOW_OFFSET_REL * eps * np.maximum(t, 1.0) + 1e-3
    lam = np.maximum(np.sum(n * L, axis=1), 0.0)  # the ray's slope over the tangent plane
    s0 = p + n * off[:, None]
    st = np.zeros(len(p))
    act = np.ones(len(p), bool)
    used = np.zeros(len(p), np.int64)  # steps taken, evaluated or the floor's
    floor = shading.floor_steps_apply(escape)
    if mode == 1 and escape is not None:  # a ray that starts out of everything's reach
        act &= ~escaped(s0, L, escape)
    while True:
        idx = np.nonzero(act)[0]
        if len(idx) == 0:
            break
        d = field.distance(root, s0[idx] + L[idx] * st[idx, None])
        used[idx] += 1
        blocked = d < eps * np.maximum(st[idx], 1.0)
        vis[idx[blocked]] = 0.0
        go, dg = idx[~blocked], d[~blocked]
        if mode == 2:
            vis[go] = np.minimum(vis[go], penumbra(softness, dg, st[go], off[go] + lam[go] * st[go]))
        st[go] += dg
        act[idx[blocked]] = False
        act[go[(st[go] >= ldist[go]) | (used[go] >= SHADOW_STEPS)]] = False
        live = go[act[go]]
        q = s0[live] + L[live] * st[live, None]  # the next samples' points
        if mode == 1 and escape is not None:
            gone = escaped(q, L[live], escape)
        elif mode == 2 and escape is not None and escape.above and shading.SOFT_EXIT:
            gone = settled(q, L[live], st[live], vis[live], eps, softness, escape)
        else:
            gone = np.zeros(len(live), bool)
        act[live[gone]] = False
        if floor:
            live, q = live[~gone], q[~gone]
            m, last, h, pen = floor_steps(q, L[live], st[live], ldist[live], used[live], eps,
                                          escape, SHADOW_STEPS, softness, off[live], lam[live])
            jl, m, last, h, pen = live[m > 0], m[m > 0], last[m > 0], h[m > 0], pen[m > 0]
            if mode == 2:
                vis[jl] = np.minimum(vis[jl], pen)
            st[jl] = last + h
            used[jl] += m
            act[jl[(st[jl] >= ldist[jl]) | (used[jl] >= SHADOW_STEPS)]] = False
    if mode == 2 and point:  # the light's own position, where the ray reached it
        at = np.nonzero((vis > 0) & (st >= ldist))[0]
        if len(at):
            d = field.distance(root, s0[at] + L[at] * ldist[at, None])
            vis[at] = np.minimum(vis[at], penumbra(softness, d, ldist[at],
                                                   off[at] + lam[at] * ldist[at]))
    return vis


def render(scene, width: int, height: int, params: dict, render, field=None):
    """(rgba (H, W, 4), aov (H, W, 5)) in float64, one sample per pixel centre; `render` the
    RenderSettings, resolved for `params`. `field`: what gives distances and materials (its
    `distance(root, p)` and `material(root, p, inherited)`), by default the interpreter's
    tracing field of the scene (a bake brings its own: geometry/bakeview.py)."""
    if scene.dim == 2:
        return render_2d(scene, width, height, params, field)
    field = field or Field(params, tracing=True)
    root = scene.root
    st = scene.settings
    eps, tmax = render.epsilon, render.max_distance
    eye, dirs = primary_rays(st, params, width, height)
    escape = shadow_escape(scene)
    spans = (ray_spans(eye, dirs, escape, eps, tmax)
             if escape is not None and escape.above and shading.RAY_SPANS else None)
    fixed = render.march == "fixed"
    if fixed:
        t, hit, steps = march_fixed(field, root, eye, dirs, render.max_steps, eps, tmax,
                                    render.step, spans=spans)
    else:
        t, hit, steps = march(field, root, eye, dirs, render.max_steps, eps, tmax, spans=spans)
    top, bottom = (vec(c, params) for c in st.background)
    s = 0.5 * (dirs[:, 1:2] + 1)
    rgb = bottom + (top - bottom) * s
    nrm = np.zeros_like(dirs)
    idx = np.nonzero(hit)[0]
    if len(idx):
        p = eye + dirs[idx] * t[idx, None]
        n = normals(field, root, p)
        _, (albedo, spec, shin) = field.material(root, p, default_material(len(p)))
        ao = occlusion(field, root, p, n) if render.ao else np.ones(len(p))
        light = np.repeat((AMBIENT * ao)[:, None], 3, axis=1)
        highlight = np.zeros((len(p), 3))
        mode = SHADOW_MODES[render.shadows]
        for kind, v, color in lights(st, params):
            if kind == 0:
                L = np.tile(v, (len(p), 1))
                ldist = np.full(len(p), tmax)
            else:
                L = v[None, :] - p
                ldist = np.linalg.norm(L, axis=1)
                L = L / np.maximum(ldist, 1e-20)[:, None]
            lam = np.maximum(np.sum(n * L, axis=1), 0.0)
            vis = np.ones(len(p))
            lit = lam > 0
            if np.any(lit) and fixed and mode:
                vis[lit] = visibility_fixed(field, root, p[lit], n[lit], t[idx][lit], L[lit],
                                            ldist[lit], eps, render.step, render.max_steps,
                                            escape)
            elif np.any(lit):
                vis[lit] = visibility(field, root, p[lit], n[lit], t[idx][lit], L[lit],
                                      ldist[lit], mode, eps, render.shadow_softness,
                                      escape, point=kind == 1)
            light += (lam * vis)[:, None] * color[None, :]
            # Blinn-Phong: the half vector of L and the view direction -d
            h = L - dirs[idx]
            hl = np.linalg.norm(h, axis=1)
            nh = np.maximum(np.sum(n * h, axis=1) / np.maximum(hl, 1e-20), 0.0)
            with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
                s = np.where(lam > 0, spec * np.power(nh, shin) * vis, 0.0)
            highlight += s[:, None] * color[None, :]
        col = albedo * light + highlight
        fog = render.fog
        if fog > 0:
            f = 1.0 - np.exp(-fog * t[idx])
            col = col + (rgb[idx] - col) * f[:, None]
        rgb[idx] = col
        nrm[idx] = n
    rgba = np.concatenate([rgb, hit[:, None].astype(np.float64)], axis=1).reshape(height, width, 4)
    depth = np.where(hit, t, np.inf)
    aov = np.concatenate([depth[:, None], nrm, steps[:, None].astype(np.float64)], axis=1)
    return rgba, aov.reshape(height, width, 5)


def flat_points(view, width: int, height: int):
    """The points (H*W, 2) a flat 2D view shows at the pixel centres, and each pixel's height
    in the image, from -1 (the bottom) to 1 (the top) (shading.flat_view: the window fitted to
    the image's aspect, centred)."""
    cx, cy, bw, bh = view
    aspect = width / height
    hh = max(bh, bw / aspect)
    u = 2 * (np.arange(width) + 0.5) / width - 1
    v = 1 - 2 * (np.arange(height) + 0.5) / height
    uu, vv = np.meshgrid(u, v)
    uu, vv = uu.reshape(-1), vv.reshape(-1)
    return np.stack([cx + uu * (hh * aspect), cy + vv * hh], axis=1), vv


def render_2d(scene, width: int, height: int, params: dict, field=None):
    """A 2D scene through its camera: rays meet the plane z = 0; inside a shape the pixel shows
    its material colour (unlit), elsewhere the background. Without a camera the scene is shown
    flat (shading.flat_view): the same, at the points of the window, on flat_background (a
    gradient from the bottom row to the top); depth 1 and normal (0, 0, 1) where a shape is."""
    field = field or Field(params, tracing=True)
    view = shading.flat_view(scene)
    if view is not None:
        p, v = flat_points(view, width, height)
        d, (albedo, _, _) = field.material(scene.root, p, default_material(len(p)))
        hit = d < 0
        top, bottom = (vec(c, params) for c in shading.flat_background(scene))
        rgb = bottom + (top - bottom) * (0.5 * (v[:, None] + 1))
        rgb[hit] = albedo[hit]
        n = np.zeros((len(p), 3))
        n[hit, 2] = 1.0
        t = np.ones(len(p))
    else:
        eye, dirs = primary_rays(scene.settings, params, width, height)
        dz = dirs[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -eye[2] / dz
        front = (dz != 0) & (t > 0)
        t = np.where(front, t, 0.0)
        p = eye[None, :2] + dirs[:, :2] * t[:, None]
        d, (albedo, _, _) = field.material(scene.root, p, default_material(len(p)))
        hit = front & (d < 0)
        top, bottom = (vec(c, params) for c in scene.settings.background)
        rgb = bottom + (top - bottom) * (0.5 * (dirs[:, 1:2] + 1))
        rgb[hit] = albedo[hit]
        n = np.zeros((len(p), 3))
        n[hit, 2] = -1.0 if eye[2] < 0 else 1.0
    rgba = np.concatenate([rgb, hit[:, None] * 1.0], axis=1).reshape(height, width, 4)
    aov = np.concatenate([np.where(hit, t, np.inf)[:, None], n, np.ones((len(p), 1))], axis=1)
    return rgba, aov.reshape(height, width, 5)
