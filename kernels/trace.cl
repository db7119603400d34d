// sdflang tracer: camera, sphere tracing in packets of LANES (8 or 16) pixels, normals and
// shading (the kernels that evaluate the field at points are in field.cl). Concatenated after
// prelude.cl, sdf.cl, ops.cl, the generated scene (or tape.cl) and field.cl; the scene defines
//     VT scene_dist(VT x, VT y, VT z, SCENE_PARAMS)
//     VT scene_mat(VT x, VT y, VT z, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh)
// (2D scenes take (x, y): their render shows the plane z = 0, or the flat view).
//
// Everything that may change between frames lives in the uniform buffer U (its layout:
// sdflang/opencl/layout.py), so a new camera, light or param never rebuilds.
// A work-item traces PACKETS packets of TX x TY pixels, interleaved step by step so that the
// core always has independent work (PoCL does not vectorise across work-items of a kernel with
// a data-dependent loop; one evaluation is a long dependency chain: docs/rendering.md, Packets).

// The U_* offsets and LIGHT_STRIDE are defined before the library, from the table in
// sdflang/opencl/layout.py (the escape block's fields are read relative to U_ESC: E[1] is
// U_ESC_BOX, E[2] U_ESC_LO, E[5] U_ESC_HI, E[8] U_ESC_PLANES, E[9 + 4i] plane i).

#ifndef TX
#define TX 8
#endif
#ifndef TY
#define TY 2
#endif
#ifndef PACKETS
#define PACKETS 3
#endif
// set from sdflang/shading.py by the runtime; the defaults are the same numbers
#ifndef SHADOW_STEPS
#define SHADOW_STEPS 64
#endif
#ifndef SHADOW_OFFSET_REL
#define SHADOW_OFFSET_REL 4.0f
#endif
#ifndef AO_TAPS
#define AO_TAPS 5
#endif
#ifndef OMEGA
#define OMEGA 1.2f
#endif
#ifndef BISECT_STEPS
#define BISECT_STEPS 16
#endif

#if defined(SCENE_3D) && LANES > 1
#define IOTA VIOTA

// hard shadow rays' early exit (sdflang/shading.py, shadow_escape): lanes whose point (x, y, z),
// moving along (lx, ly, lz), is out of the bounded shapes' box moving away from it, and above
// every top-level plane moving away from it: nothing can block them any more
FN VI shadow_escaped(constant float *U, VT x, VT y, VT z, VT lx, VT ly, VT lz) {
    constant float *E = U + U_ESC;
    VI gone = (VI)(-1);
    if (E[1] != 0.0f)
        gone = (VM(x > E[5]) & VM(lx >= 0.0f)) | (VM(x < E[2]) & VM(lx <= 0.0f)) |
               (VM(y > E[6]) & VM(ly >= 0.0f)) | (VM(y < E[3]) & VM(ly <= 0.0f)) |
               (VM(z > E[7]) & VM(lz >= 0.0f)) | (VM(z < E[4]) & VM(lz <= 0.0f));
    const int np = (int)E[8];
    for (int i = 0; i < np; i++) {
        constant float *P = E + 9 + 4 * i;
        gone &= VM(x * P[0] + y * P[1] + z * P[2] - P[3] > 0.0f) &
                VM(lx * P[0] + ly * P[1] + lz * P[2] >= 0.0f);
    }
    return gone;
}

// the distance b from points (x, y, z) to the top-level shapes' box (E: the escape uniforms),
// and in *g its derivative along (lx, ly, lz) (0 inside the box)
FN VT box_distance_along(constant float *E, VT x, VT y, VT z, VT lx, VT ly, VT lz, VT *g) {
    VT qx = vmax(vmax(E[2] - x, x - E[5]), (VT)(0.0f));
    VT qy = vmax(vmax(E[3] - y, y - E[6]), (VT)(0.0f));
    VT qz = vmax(vmax(E[4] - z, z - E[7]), (VT)(0.0f));
    VT b = vlen3(qx, qy, qz);
    *g = (qx * VSEL(-lx, lx, VM(x > E[5])) + qy * VSEL(-ly, ly, VM(y > E[6])) +
          qz * VSEL(-lz, lz, VM(z > E[7]))) / vmax(b, (VT)(1e-30f));
    return b;
}

// soft shadow rays' early exit (sdflang/shading.py, slope and settled): a lower bound, for every
// later point of rays now at (x, y, z), s along them and moving along (lx, ly, lz), of the
// scene's distance there over the distance along the ray (0 where none is known)
FN VT shadow_slope(constant float *U, VT x, VT y, VT z, VT lx, VT ly, VT lz, VT s) {
    constant float *E = U + U_ESC;
    VT lb = (VT)(INFINITY);
    if (E[1] != 0.0f) {
        VT g;
        VT b = box_distance_along(E, x, y, z, lx, ly, lz, &g);
        lb = vmin(b / s, g);
    }
    const int np = (int)E[8];
    for (int i = 0; i < np; i++) {
        constant float *P = E + 9 + 4 * i;
        lb = vmin(lb, vmin((x * P[0] + y * P[1] + z * P[2] - P[3]) / s,
                           lx * P[0] + ly * P[1] + lz * P[2]));
    }
    return lb;
}

// the penumbra term of a soft shadow ray's sample d at s along it (s at least 1e-3), t its height
// above the receiver's tangent plane (sdflang/shading.py, penumbra): a = k*d/s over b = k*t/s,
// both clamped to [0, 1], where a < b, else 1 (no penumbra from the surface the ray leaves)
FN VT penumbra(float k, VT d, VT s, VT t) {
    VT a = vclamp(k * d / vmax(s, (VT)(1e-3f)), 0.0f, 1.0f);
    VT b = vclamp(k * t / vmax(s, (VT)(1e-3f)), 0.0f, 1.0f);
    VI under = VM(a < b);
    return VSEL((VT)(1.0f), a / VSEL((VT)(1.0f), b, under), under);
}

// the floor's own steps of shadow rays (sdflang/shading.py, floor_steps), for rays at
// (x, y, z), s along them, moving along (lx, ly, lz) towards a light at ld with `used` steps
// taken: how many of the next samples are steps by the one top-level plane's height (every
// other shape, never nearer than the box, is farther), *last the last of them, *hl the
// plane's height there and *pen the least penumbra term of them (softness k, the receiver's
// tangent plane at height off + lam*s). The samples follow s' = s + h0 + c*s.
FN VI floor_steps(constant float *U, VT x, VT y, VT z, VT lx, VT ly, VT lz, VT s, VT ld,
                  VI used, float eps, float k, VT off, VT lam, VT *last, VT *hl, VT *pen) {
    constant float *E = U + U_ESC;
    constant float *P = E + 9;
    VT h = x * P[0] + y * P[1] + z * P[2] - P[3];
    VT c = lx * P[0] + ly * P[1] + lz * P[2];
    VT h0 = h - c * s;
    VT g;
    VT b = box_distance_along(E, x, y, z, lx, ly, lz, &g);
    VI ok = VM(b > h) & VM(c >= eps) & VM(h0 >= eps) & VM(s >= 1e-3f) & (used < SHADOW_STEPS);
    *last = s;
    *hl = h;
    *pen = (VT)(1.0f);
    if (!VANY(ok))
        return (VI)(0);
    VI ahead = VM(g < c);  // the box's lower bound meets the plane's height at s + reach
    VT reach = VSEL((VT)(INFINITY), 0.999f * (b - h) / VSEL((VT)(1.0f), c - g, ahead), ahead);
    VT end = s + reach;
    // the samples s, s + h(s), ... up to end and short of the light, one multiply-add each
    // (s' = s*(1 + c) + h0)
    VT c1 = 1.0f + c, cur = s;
    VI m = (VI)(0), go = ok;
    for (int i = 0; i < SHADOW_STEPS && VANY(go); i++) {
        *last = VSEL(*last, cur, go);
        *pen = VSEL(*pen, vmin(*pen, penumbra(k, h0 + c * cur, cur, off + lam * cur)), go);
        m -= go;
        VT next = cur * c1 + h0;
        go &= VM(next <= end) & VM(next < ld) & (used + m < SHADOW_STEPS);
        cur = VSEL(cur, next, go);
    }
    *hl = h0 + c * *last;
    return m;
}

// where primary rays march (sdflang/shading.py, ray_spans): only inside the top-level shapes'
// box grown by m = eps*max(tmax, 1), from *start to the returned limit (a ray that enters the
// box itself from where it enters the box grown by its own smaller margin); outside it only a
// top-level plane can be hit, first where the height of a plane it moves towards falls below
// the hit threshold eps*max(1, t) (*land, INFINITY for none before tmax). With the eye within
// m of a plane: everywhere.
FN VT ray_span(constant float *U, float ex, float ey, float ez, VT dx, VT dy, VT dz, float eps,
               float tmax, VT *start, VT *land) {
    constant float *E = U + U_ESC;
    const float m = eps * fmax(tmax, 1.0f);
    *start = (VT)(0.0f);
    *land = (VT)(INFINITY);
    const int np = (int)E[8];
    VT l = (VT)(INFINITY);
    for (int i = 0; i < np; i++) {
        constant float *P = E + 9 + 4 * i;
        const float h0 = ex * P[0] + ey * P[1] + ez * P[2] - P[3];
        if (h0 <= m)
            return (VT)(tmax);
        VT c = dx * P[0] + dy * P[1] + dz * P[2];
        VI down = VM(c < 0.0f);
        VT dc = VSEL((VT)(1.0f), -c, down);
        VT far = h0 / (eps + dc);  // where h0 + c*t falls below eps*max(1, t)
        VT first = VSEL((h0 - eps) / dc, far, VM(far >= 1.0f));
        l = vmin(l, VSEL((VT)(INFINITY), first, down));
    }
    *land = VSEL((VT)(INFINITY), l, VM(l < tmax));
    *start = (VT)(tmax);
    if (E[1] == 0.0f)
        return (VT)(tmax);
    VT t0 = (VT)(0.0f), t1 = (VT)(tmax);  // the box grown by m
    VT u0 = (VT)(0.0f), u1 = (VT)(tmax);  // the box itself
    VT ta[3], tb[3], ai[3];               // each axis's crossings of the box itself, 1/|d|
    const float e3[3] = {ex, ey, ez};
    const VT d3[3] = {dx, dy, dz};
    _Pragma("unroll")
    for (int a = 0; a < 3; a++) {
        const float e = e3[a], lo = E[2 + a], hi = E[5 + a];
        const VT d = d3[a];
        VI z = VM(d == 0.0f);
        VT inv = 1.0f / VSEL(d, (VT)(1.0f), z);
        VT p = (lo - e) * inv, q = (hi - e) * inv;
        ai[a] = fabs(inv);
        VT mg = m * ai[a];  // how much earlier and later the grown box is crossed
        ta[a] = vmin(p, q); tb[a] = vmax(p, q);
        const int in = e >= lo && e <= hi, in_m = e >= lo - m && e <= hi + m;
        u0 = vmax(u0, VSEL(ta[a], (VT)(in ? -INFINITY : INFINITY), z));
        u1 = vmin(u1, VSEL(tb[a], (VT)(in ? INFINITY : -INFINITY), z));
        t0 = vmax(t0, VSEL(ta[a] - mg, (VT)(in_m ? -INFINITY : INFINITY), z));
        t1 = vmin(t1, VSEL(tb[a] + mg, (VT)(in_m ? INFINITY : -INFINITY), z));
    }
    VI crossed = VM(t0 <= t1);
    // a ray that enters the box itself at u0 starts where it enters the box grown by
    // g = 2*eps*max(u0, 1) (at most m): before that it is at least g from the box, with a
    // threshold of at most g/2
    VT g = vmin(2.0f * eps * vmax(u0, (VT)(1.0f)), (VT)(m));
    VT g0 = (VT)(0.0f);
    _Pragma("unroll")
    for (int a = 0; a < 3; a++) {
        const float e = e3[a], lo = E[2 + a], hi = E[5 + a];
        VI z = VM(d3[a] == 0.0f);
        VI in_g = VM(e >= lo - g) & VM(e <= hi + g);
        g0 = vmax(g0, VSEL(ta[a] - g * ai[a], VSEL((VT)(INFINITY), (VT)(-INFINITY), in_g), z));
    }
    t0 = VSEL(t0, vmax(t0, g0), VM(u0 <= u1));
    *start = VSEL((VT)(tmax), t0, crossed);
    return VSEL((VT)(tmax), t1, crossed);
}

// (normal_step, the normals' central-difference step, is field.cl's: the gradient's too)

#ifndef SCENE_LIVE
// the distance where only the lanes `live` need it: the scene's (the tape's skips the groups
// that none of them reaches: tape.cl)
FN VT scene_dist_live(VT x, VT y, VT z, SCENE_PARAMS, VI live) {
    (void)live;
    return scene_dist(x, y, z, SCENE_ARGS);
}
#endif

// the distances d[i] at the n points (x[i], y[i], z[i]), every lane: with the tape's wide
// interpreter (U_WIDE) PACKETS of them at a time in one run, the rest one by one
FN void scene_dists(const VT *x, const VT *y, const VT *z, SCENE_PARAMS, int n, VT *d) {
    int i = 0;
#ifdef SCENE_WIDE
    if (U[U_WIDE] != 0.0f) {
        VI all[PACKETS];
        for (int k = 0; k < PACKETS; k++) all[k] = (VI)(-1);
        for (; i + PACKETS <= n; i += PACKETS)
            scene_dist_wide(x + i, y + i, z + i, SCENE_ARGS, all, d + i);
    }
#endif
    // (written out: the compiled engine's scene code inlined at each, as independent chains)
    _Pragma("unroll")
    for (; i < n; i++) d[i] = scene_dist(x[i], y[i], z[i], SCENE_ARGS);
}

// unit normal by the tetrahedral stencil; (0, 1, 0) where the gradient vanishes
FN void normal_at(VT x, VT y, VT z, SCENE_PARAMS, VT *nx, VT *ny, VT *nz) {
    VT h = normal_step(x, y, z);
    // the stencil's four points, (+ - -) (- - +) (- + -) (+ + +)
    const VT ox[4] = {x + h, x - h, x - h, x + h}, oy[4] = {y - h, y - h, y + h, y + h};
    const VT oz[4] = {z - h, z + h, z - h, z + h};
    VT e[4];
    scene_dists(ox, oy, oz, SCENE_ARGS, 4, e);
    VT a = e[0], b = e[1], c = e[2], d = e[3];
    VT gx = a - b - c + d, gy = c + d - a - b, gz = b + d - a - c;
    VT len = vlen3(gx, gy, gz);
    VI zero = VM(len == 0.0f);
    VT inv = 1.0f / VSEL(len, (VT)(1.0f), zero);
    *nx = VSEL(gx * inv, (VT)(0.0f), zero);
    *ny = VSEL(gy * inv, (VT)(1.0f), zero);
    *nz = VSEL(gz * inv, (VT)(0.0f), zero);
}

// the surface seen by a packet: hit point, unit normal and material colour (lanes that hit);
// out of line, so that its scene evaluations are compiled once for all packets
static __attribute__((noinline)) SDF_TARGET
void surface(SCENE_PARAMS, VT dx, VT dy, VT dz, VT t, VI hit, VT *px, VT *py, VT *pz,
             VT *nx, VT *ny, VT *nz, VT *cr, VT *cg, VT *cb, VT *sp, VT *sh, VT *ao) {
    *px = U[U_EYE] + dx * t; *py = U[U_EYE + 1] + dy * t; *pz = U[U_EYE + 2] + dz * t;
    *nx = (VT)(0.0f); *ny = (VT)(0.0f); *nz = (VT)(0.0f);
    *cr = (VT)(0.0f); *cg = (VT)(0.0f); *cb = (VT)(0.0f);
    *sp = (VT)(0.0f); *sh = (VT)(1.0f); *ao = (VT)(1.0f);
    if (!VANY(hit)) return;
    normal_at(*px, *py, *pz, SCENE_ARGS, nx, ny, nz);
    scene_mat(*px, *py, *pz, SCENE_ARGS, cr, cg, cb, sp, sh);
    if (U[U_AO] > 0.0f) {
        // Quilez's multi-tap occlusion: how far the field falls short of h along the normal
        VT occ = (VT)(0.0f);
        float w = 1.0f;
        VT ax[AO_TAPS], ay[AO_TAPS], az[AO_TAPS], ad[AO_TAPS];
        for (int i = 0; i < AO_TAPS; i++) {
            float h = 0.01f + 0.12f * (float)i / 4.0f;
            ax[i] = *px + *nx * h; ay[i] = *py + *ny * h; az[i] = *pz + *nz * h;
        }
        scene_dists(ax, ay, az, SCENE_ARGS, AO_TAPS, ad);
        for (int i = 0; i < AO_TAPS; i++) {
            float h = 0.01f + 0.12f * (float)i / 4.0f;
            occ += (h - ad[i]) * w;
            w *= 0.95f;
        }
        *ao = vclamp(1.0f - 3.0f * occ, 0.0f, 1.0f);
    }
}

// write a packet's pixels: the lit colour where it hit, the background gradient elsewhere
static __attribute__((noinline)) SDF_TARGET
void write_packet(global float *restrict rgba, global float *restrict aov, constant float *U,
                  int W, int H, int ox, int oy, int tw, int th, VI lx, VI ly, VT dy, VT t,
                  VI hit, VI steps, VT nx, VT ny, VT nz, VT r, VT g, VT b, int want_aov) {
    VT s = 0.5f * (dy + 1.0f);
    VT bgr = U[U_BG_BOTTOM] + (U[U_BG_TOP] - U[U_BG_BOTTOM]) * s;
    VT bgg = U[U_BG_BOTTOM + 1] + (U[U_BG_TOP + 1] - U[U_BG_BOTTOM + 1]) * s;
    VT bgb = U[U_BG_BOTTOM + 2] + (U[U_BG_TOP + 2] - U[U_BG_BOTTOM + 2]) * s;
    if (U[U_FOG] > 0.0f) {  // exponential fog towards the background
        VT f = 1.0f - exp(-U[U_FOG] * t);
        r += (bgr - r) * f; g += (bgg - g) * f; b += (bgb - b) * f;
    }
    r = VSEL(bgr, r, hit);
    g = VSEL(bgg, g, hit);
    b = VSEL(bgb, b, hit);
    VT depth = VSEL((VT)(INFINITY), t, hit);
    VT alpha = VSEL((VT)(0.0f), (VT)(1.0f), hit);
    VT stp = VCONVF(steps);
    const VI inside = (lx < ox + tw) & (ly < oy + th) & (lx < W) & (ly < H);
#if LANES == 16 && TX == 8 && TY == 2
    // a whole packet without AOVs: its two rows of 8 pixels, RGBA interleaved by shuffles, as
    // four stores of 16 floats (the common case; the lanes one by one below)
    if (!want_aov && !VANY(~inside)) {
        const uint16 rg = (uint16)(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
        const uint16 lo = (uint16)(0, 1, 16, 17, 2, 3, 18, 19, 4, 5, 20, 21, 6, 7, 22, 23);
        const uint16 hi = lo + 8;
        global float *row = rgba + 4 * ((ly.s0 - (int)U[U_ROW0]) * W + lx.s0);
        VT rg0 = shuffle2(r, g, rg), ba0 = shuffle2(b, alpha, rg);  // row 0's pixels
        VT rg1 = shuffle2(r, g, rg + 8), ba1 = shuffle2(b, alpha, rg + 8);  // row 1's
        vstore16(shuffle2(rg0, ba0, lo), 0, row);
        vstore16(shuffle2(rg0, ba0, hi), 0, row + 16);
        row += 4 * W;
        vstore16(shuffle2(rg1, ba1, lo), 0, row);
        vstore16(shuffle2(rg1, ba1, hi), 0, row + 16);
        return;
    }
#endif
    float fr[LANES], fg[LANES], fb[LANES], fa[LANES], fd[LANES], fx[LANES], fy[LANES], fz[LANES], fs[LANES];
    int in[LANES], lx0[LANES], ly0[LANES];
    VSTOREN(r, fr); VSTOREN(g, fg); VSTOREN(b, fb); VSTOREN(alpha, fa);
    VSTOREN(depth, fd); VSTOREN(nx, fx); VSTOREN(ny, fy); VSTOREN(nz, fz);
    VSTOREN(stp, fs); VSTOREN(inside, in); VSTOREN(lx, lx0); VSTOREN(ly, ly0);
    for (int l = 0; l < LANES; l++) {
        if (!in[l]) continue;
        const int pix = (ly0[l] - (int)U[U_ROW0]) * W + lx0[l];  // the buffer's rows from U_ROW0
        vstore4((float4)(fr[l], fg[l], fb[l], fa[l]), pix, rgba);
        if (want_aov) {
            aov[5 * pix + 0] = fd[l];
            aov[5 * pix + 1] = fx[l];
            aov[5 * pix + 2] = fy[l];
            aov[5 * pix + 3] = fz[l];
            aov[5 * pix + 4] = fs[l];
        }
    }
}

// the unit direction of the ray through pixel (lx, ly) (docs/rendering.md, Camera):
// u = (2*(i+0.5)/W - 1) * (W/H) * tan(fov/2), v = (1 - 2*(j+0.5)/H) * tan(fov/2)
FN void ray_dir(constant float *U, int W, int H, VI lx, VI ly, VT *dx, VT *dy, VT *dz) {
    const float tan_half = U[U_TAN], aspect = (float)W / (float)H;
    VT u = (2.0f * (VCONVF(lx) + 0.5f) / (float)W - 1.0f) * aspect * tan_half;
    VT v = (1.0f - 2.0f * (VCONVF(ly) + 0.5f) / (float)H) * tan_half;
    VT rx = U[U_FWD] + u * U[U_RIGHT] + v * U[U_UP];
    VT ry = U[U_FWD + 1] + u * U[U_RIGHT + 1] + v * U[U_UP + 1];
    VT rz = U[U_FWD + 2] + u * U[U_RIGHT + 2] + v * U[U_UP + 2];
    VT inv = 1.0f / vlen3(rx, ry, rz);
    *dx = rx * inv; *dy = ry * inv; *dz = rz * inv;
}

// render(march = fixed) (sdflang/oracle/trace.py, march_fixed and visibility_fixed): a
// packet's rays from (ox, oy, oz) along (dx, dy, dz) walk from t0 by U_STEP, t = t0 + n*step,
// at most max_steps samples and short of tend, until a sample is inside (d < 0). A ray inside
// at its first sample hits there; otherwise, with `bisect`, the bracket [t - step, t] is
// bisected at most BISECT_STEPS times or until it is within epsilon*max(1, lo), and the ray
// hits at its outer end lo (without: at t). Past tl (ray_span) a ray lands on its plane (land)
// or misses, as in sphere tracing; with `escape`, one that nothing can block any more
// (shadow_escaped) stops. One scene evaluation a round, the walking and the bisecting lanes
// together; out of line, one copy of the scene for the primary and the shadow rays of every
// packet, called only with march = fixed (sphere tracing's loops are untouched). Returns t;
// *hit and *steps (the evaluations, walk and bisection) are updated.
static __attribute__((noinline)) SDF_TARGET
VT march_fixed(SCENE_PARAMS, VT ox, VT oy, VT oz, VT dx, VT dy, VT dz, VT t0, VT tl, VT land,
               VT tend, VI act, int max_steps, int bisect, int escape, VI *hit, VI *steps) {
    const float eps = U[U_EPS], h = U[U_STEP];
    VT t = t0, lo = t0, hi = t0;
    VI bis = (VI)(0), nb = (VI)(0), walked = (VI)(0);
    for (int it = 0; it <= max_steps + BISECT_STEPS + 1; it++) {
        VI fin = bis & (VM(hi - lo <= eps * vmax(lo, (VT)(1.0f))) | (nb >= BISECT_STEPS));
        *hit |= fin;
        t = VSEL(t, lo, fin);
        bis &= ~fin;
        act &= ~fin;
        if (!VANY(act)) break;
        VT s = VSEL(t, 0.5f * (lo + hi), bis);
        VT d = scene_dist(ox + dx * s, oy + dy * s, oz + dz * s, SCENE_ARGS);
        *steps -= act;
        VI neg = VM(d < 0.0f);
        hi = VSEL(hi, s, bis & neg);
        lo = VSEL(lo, s, bis & ~neg);
        nb -= bis;
        VI w = act & ~bis;  // the walking lanes, at their sample t
        walked -= w;
        VI first = w & neg & ((walked == 1) | (VI)(bisect ? 0 : -1));
        *hit |= first;
        act &= ~first;
        VI cross = w & neg & ~first;
        lo = VSEL(lo, t0 + VCONVF(walked - 2) * h, cross);  // the sample before
        hi = VSEL(hi, t, cross);
        bis |= cross;
        VI go = w & ~neg;
        VI past = go & VM(t >= tl);  /* only its plane can be hit */
        VI lands = past & VM(land < INFINITY);
        *hit |= lands;
        t = VSEL(t, land, lands);
        act &= ~past;
        go &= ~past;
        t = VSEL(t, t0 + VCONVF(walked) * h, go);
        act &= ~(go & (VM(t >= tend) | (walked >= max_steps)));
        if (escape)
            act &= ~(go & shadow_escaped(U, ox + dx * t, oy + dy * t, oz + dz * t, dx, dy, dz));
    }
    return t;
}

// FOR_PACKETS(M): M(0) M(1) … for each packet, written out so that indices are constants
#define FOR_PACKETS(M) M(0) PACKET_1(M(1)) PACKET_2(M(2)) PACKET_3(M(3))
#if PACKETS > 1
#define PACKET_1(x) x
#else
#define PACKET_1(x)
#endif
#if PACKETS > 2
#define PACKET_2(x) x
#else
#define PACKET_2(x)
#endif
#if PACKETS > 3
#define PACKET_3(x) x
#else
#define PACKET_3(x)
#endif
#if PACKETS > 4
#error "PACKETS is 1 to 4"
#endif

// render one tile: pixels [ox, ox + tw) x [oy, oy + th) of a W x H image; writes RGBA (linear,
// A = 1 on a hit) and, when want_aov, the AOVs (t, normal x y z, steps) at the pixels' places
// in the whole image
SDF_KERNEL
kernel void render(global float *restrict rgba, global float *restrict aov,
                   constant float *U, global const float *restrict T, int W, int H, int ox,
                   int oy, int tw, int th, int max_steps, int want_aov) {
    const int gx = get_global_id(0), gy = get_global_id(1);
    const float ex = U[U_EYE], ey = U[U_EYE + 1], ez = U[U_EYE + 2];
    const float eps = U[U_EPS], tmax = U[U_TMAX];

    VT dx[PACKETS], dy[PACKETS], dz[PACKETS], t[PACKETS];
    VT w[PACKETS], prev[PACKETS], stp[PACKETS];  // over-relaxation: factor, |d| before, step
    VT tl[PACKETS], land[PACKETS];  // the end of each ray's march, its plane beyond (ray_span)
    const int limited = U[U_ESC] != 0.0f && U[U_SPANS] != 0.0f;
    const int wide = U[U_WIDE] != 0.0f;
    (void)wide;
    VI act[PACKETS], hit[PACKETS], steps[PACKETS];
    const VI lx = IOTA % TX + (ox + gx * TX);
#define SETUP(k)                                                                           \
    {                                                                                      \
        const VI ly = IOTA / TX + (oy + (gy * PACKETS + k) * TY);                          \
        act[k] = (lx < ox + tw) & (ly < oy + th) & (lx < W) & (ly < H);                    \
        ray_dir(U, W, H, lx, ly, &dx[k], &dy[k], &dz[k]);                                  \
        t[k] = (VT)(0.0f); land[k] = (VT)(INFINITY); tl[k] = (VT)(tmax);                   \
        if (limited)                                                                       \
            tl[k] = ray_span(U, ex, ey, ez, dx[k], dy[k], dz[k], eps, tmax, &t[k], &land[k]); \
        hit[k] = act[k] & VM(land[k] <= t[k]);  /* on a plane before the box */            \
        t[k] = VSEL(t[k], land[k], hit[k]);                                                \
        act[k] &= ~hit[k] & VM(t[k] < tmax);                                               \
        w[k] = (VT)(OMEGA); prev[k] = (VT)(0.0f); stp[k] = (VT)(0.0f);                     \
        steps[k] = (VI)(0);                                                                \
    }
    FOR_PACKETS(SETUP)
// over-relaxed sphere tracing (Keinert et al. 2014; sdflang/shading.py OMEGA): step w*d while
// the unbounding spheres of consecutive points overlap, else undo to a safe point, w = 1
#define PRIMARY_STEP(k)                                                                    \
    if (VANY(act[k])) {                                                                    \
        VT dk = scene_dist_live(ex + dx[k] * t[k], ey + dy[k] * t[k], ez + dz[k] * t[k],   \
                                SCENE_ARGS, act[k]);                                       \
        PRIMARY_AFTER(k, dk)                                                               \
    }
#define PRIMARY_AFTER(k, D)                                                                \
    {                                                                                      \
        VT d = (D);                                                                        \
        steps[k] -= act[k];                                                                \
        VT r = fabs(d);                                                                    \
        VI fail = VM(w[k] > 1.0f) & VM(r + prev[k] < stp[k]);                              \
        stp[k] = VSEL(d * w[k], stp[k] - w[k] * stp[k], fail);                             \
        w[k] = VSEL(w[k], (VT)(1.0f), fail);                                               \
        prev[k] = r;                                                                       \
        VI h = ~fail & (d < eps * vmax(t[k], (VT)(1.0f))) & act[k];                        \
        VI past = ~fail & ~h & VM(t[k] >= tl[k]) & act[k]; /* only its plane can be hit */  \
        VI lands = past & VM(land[k] < INFINITY);                                          \
        hit[k] |= h | lands;                                                               \
        act[k] &= ~h & ~past;                                                              \
        t[k] = VSEL(VSEL(t[k], land[k], lands), t[k] + stp[k], act[k]);                    \
        act[k] &= (t[k] < tmax);                                                           \
        any_active |= act[k];                                                              \
    }
#ifdef SCENE_WIDE
// with the tape's wide interpreter (U_WIDE) the packets' steps are one run of it, when more
// than one packet is still marching (the same distances as one run a packet: tape_run.cl)
#define WIDE_POINT(k)                                                                      \
    qx[k] = ex + dx[k] * t[k]; qy[k] = ey + dy[k] * t[k]; qz[k] = ez + dz[k] * t[k];       \
    marching += VANY(act[k]);
#define PRIMARY_WIDE(k) if (VANY(act[k])) PRIMARY_AFTER(k, dw[k])
// a round of steps: POINT(k) puts packet k's point in (qx, qy, qz)[k] and counts it in
// `marching`; with more than one packet marching, one wide run for all (ACT their live
// lanes) and WIDE(k) takes dw[k], else STEP(k) per packet
#define WIDE_ROUND(POINT, ACT, WIDE, STEP)                                                 \
    {                                                                                      \
        VT qx[PACKETS], qy[PACKETS], qz[PACKETS], dw[PACKETS];                             \
        int marching = 0;                                                                  \
        FOR_PACKETS(POINT)                                                                 \
        if (wide && marching > 1) {                                                        \
            scene_dist_wide(qx, qy, qz, SCENE_ARGS, ACT, dw);                              \
            FOR_PACKETS(WIDE)                                                              \
        } else {                                                                           \
            FOR_PACKETS(STEP)                                                              \
        }                                                                                  \
    }
#define PRIMARY_ROUND WIDE_ROUND(WIDE_POINT, act, PRIMARY_WIDE, PRIMARY_STEP)
#else
#define PRIMARY_ROUND FOR_PACKETS(PRIMARY_STEP)
#endif
#define FIXED_MARCH(k)                                                                     \
    {                                                                                      \
        VI hk = hit[k], sk = steps[k];                                                     \
        t[k] = march_fixed(SCENE_ARGS, (VT)(ex), (VT)(ey), (VT)(ez), dx[k], dy[k], dz[k],  \
                           t[k], tl[k], land[k], (VT)(tmax), act[k], max_steps, 1, 0, &hk,  \
                           &sk);                                                           \
        hit[k] = hk; steps[k] = sk;                                                        \
    }
    const int fixed = U[U_MARCH] != 0.0f;
    if (fixed) {
        FOR_PACKETS(FIXED_MARCH)
    } else {
        for (int i = 0; i < max_steps; i++) {
            VI any_active = (VI)(0);
            PRIMARY_ROUND
            if (!VANY(any_active)) break;
        }
    }

    // the surfaces, then each light with its shadow rays marched packet by packet, interleaved
    // like the primary rays
    VT px[PACKETS], py[PACKETS], pz[PACKETS], nx[PACKETS], ny[PACKETS], nz[PACKETS];
    VT cr[PACKETS], cg[PACKETS], cb[PACKETS], lr[PACKETS], lg[PACKETS], lb[PACKETS];
    VT sp[PACKETS], sh[PACKETS], ao[PACKETS], hr[PACKETS], hg[PACKETS], hb[PACKETS];
#define SURFACE(k)                                                                         \
    surface(SCENE_ARGS, dx[k], dy[k], dz[k], t[k], hit[k], &px[k], &py[k], &pz[k], &nx[k], &ny[k],   \
            &nz[k], &cr[k], &cg[k], &cb[k], &sp[k], &sh[k], &ao[k]);                       \
    lr[k] = lg[k] = lb[k] = U[U_AMBIENT] * ao[k];                                          \
    hr[k] = hg[k] = hb[k] = (VT)(0.0f);
    FOR_PACKETS(SURFACE)

    const int nl = (int)U[U_NLIGHTS];
    const int shadows = (int)U[U_SHADOWS];
    const int escape = shadows == 1 && U[U_ESC] != 0.0f;
    const int settle = shadows == 2 && U[U_ESC] != 0.0f && U[U_ABOVE] != 0.0f;
    const float soft = U[U_SOFT];
    const int on_floor = shadows != 0 && U[U_ESC] != 0.0f && U[U_FLOOR] != 0.0f;
    for (int l = 0; l < nl; l++) {
        constant float *L = U + U_LIGHTS + l * LIGHT_STRIDE;
        const int point = L[0] != 0.0f;
        VT Lx[PACKETS], Ly[PACKETS], Lz[PACKETS], ldist[PACKETS], lam[PACKETS];
        VT sx[PACKETS], sy[PACKETS], sz[PACKETS], st[PACKETS], vis[PACKETS], soff[PACKETS];
        VI sact[PACKETS], sused[PACKETS];  // active; steps taken, evaluated or the floor's
#define LIGHT_SETUP(k)                                                                     \
        if (point) {                                                                       \
            VT qx = L[1] - px[k], qy = L[2] - py[k], qz = L[3] - pz[k];                    \
            ldist[k] = vlen3(qx, qy, qz);                                                  \
            VT inv = 1.0f / vmax(ldist[k], (VT)(1e-20f));                                  \
            Lx[k] = qx * inv; Ly[k] = qy * inv; Lz[k] = qz * inv;                          \
        } else {                                                                           \
            Lx[k] = (VT)(L[1]); Ly[k] = (VT)(L[2]); Lz[k] = (VT)(L[3]);                    \
            ldist[k] = (VT)(tmax);                                                         \
        }                                                                                  \
        lam[k] = vmax(nx[k] * Lx[k] + ny[k] * Ly[k] + nz[k] * Lz[k], (VT)(0.0f));          \
        sact[k] = shadows ? hit[k] & VM(lam[k] > 0.0f) : (VI)(0);                          \
        {                                                                                  \
            VT off = SHADOW_OFFSET_REL * eps * vmax(t[k], (VT)(1.0f)) + 1e-3f;             \
            sx[k] = px[k] + nx[k] * off; sy[k] = py[k] + ny[k] * off;                      \
            sz[k] = pz[k] + nz[k] * off;                                                   \
            soff[k] = off;                                                                 \
        }                                                                                  \
        st[k] = (VT)(0.0f); sused[k] = (VI)(0);                                            \
        vis[k] = (VT)(1.0f);                                                               \
        /* a hard shadow ray that starts out of everything's reach takes no step at all */ \
        if (escape && !fixed && VANY(sact[k]))                                             \
            sact[k] &= ~shadow_escaped(U, sx[k], sy[k], sz[k], Lx[k], Ly[k], Lz[k]);
        FOR_PACKETS(LIGHT_SETUP)
// one step of every packet's shadow ray towards a light in direction (LX, LY, LZ), as far as LD.
// The early exits are tested every other step: a ray that may stop still may one step later,
// with the same visibility (its lower bound of d/s never falls along the ray), and the test
// costs about a fifth of a step in open space
#define SHADOW_BODY(k, LX, LY, LZ, LD)                                                     \
        if (VANY(sact[k])) {                                                               \
            VT dk = scene_dist_live(sx[k] + LX * st[k], sy[k] + LY * st[k], sz[k] + LZ * st[k], \
                                    SCENE_ARGS, sact[k]);                                  \
            SHADOW_AFTER(k, dk, LX, LY, LZ, LD)                                            \
        }
#define SHADOW_AFTER(k, D, LX, LY, LZ, LD)                                                 \
        {                                                                                  \
            VT d = (D);                                                                    \
            VI blocked = VM(d < eps * vmax(st[k], (VT)(1.0f))) & sact[k];                  \
            vis[k] = VSEL(vis[k], (VT)(0.0f), blocked);                                    \
            sact[k] &= ~blocked;                                                           \
            if (shadows == 2)                                                              \
                vis[k] = VSEL(vis[k], vmin(vis[k], penumbra(soft, d, st[k],                \
                                                            soff[k] + lam[k] * st[k])), sact[k]); \
            st[k] = VSEL(st[k], st[k] + d, sact[k]);                                       \
            sused[k] -= sact[k];                                                           \
            sact[k] &= VM(st[k] < LD) & (sused[k] < SHADOW_STEPS);                         \
            if (j & 1) {  /* the next sample's point, for the exits and the floor */     \
                VT qx = sx[k] + LX * st[k], qy = sy[k] + LY * st[k], qz = sz[k] + LZ * st[k]; \
                if (escape)                                                                \
                    sact[k] &= ~shadow_escaped(U, qx, qy, qz, LX, LY, LZ);                 \
                if (settle) {                                                              \
                    VT lb = shadow_slope(U, qx, qy, qz, LX, LY, LZ, st[k]);                \
                    sact[k] &= ~(VM(st[k] >= 1e-3f) & VM(lb >= eps) & VM(lb * st[k] >= eps) & \
                                 VM(soft * lb >= vis[k]));                                 \
                }                                                                          \
                if (on_floor && VANY(sact[k])) {                                           \
                    VT last, hl, pen;                                                      \
                    VI m = floor_steps(U, qx, qy, qz, LX, LY, LZ, st[k], LD, sused[k], eps, \
                                       soft, soff[k], lam[k], &last, &hl, &pen);           \
                    VI jl = sact[k] & (m > 0);                                             \
                    if (shadows == 2)                                                      \
                        vis[k] = VSEL(vis[k], vmin(vis[k], pen), jl);                      \
                    st[k] = VSEL(st[k], last + hl, jl);                                    \
                    sused[k] = VSEL(sused[k], sused[k] + m, jl);                           \
                    sact[k] &= ~(jl & (VM(st[k] >= LD) | (sused[k] >= SHADOW_STEPS)));     \
                }                                                                          \
            }                                                                              \
            any_active |= sact[k];                                                         \
        }
// a soft shadow ray that reached its point light: the penumbra term of the ray's point at the
// light's distance as well (the last sample short of the light is no sample of the light's
// own surroundings, and which one it is jumps from pixel to pixel)
#define LIGHT_END(k)                                                                       \
        {                                                                                  \
            VI at = hit[k] & VM(lam[k] > 0.0f) & VM(vis[k] > 0.0f) & VM(st[k] >= ldist[k]); \
            if (VANY(at)) {                                                                \
                VT d = scene_dist(sx[k] + Lx[k] * ldist[k], sy[k] + Ly[k] * ldist[k],      \
                                  sz[k] + Lz[k] * ldist[k], SCENE_ARGS);                   \
                VT e = penumbra(soft, d, ldist[k], soff[k] + lam[k] * ldist[k]);           \
                vis[k] = VSEL(vis[k], vmin(vis[k], e), at);                                \
            }                                                                              \
        }
// a directional light's direction is uniform: scalars keep the loop's registers for the rays
#define SHADOW_STEP_DIR(k) SHADOW_BODY(k, L[1], L[2], L[3], tmax)
#define SHADOW_STEP_POINT(k) SHADOW_BODY(k, Lx[k], Ly[k], Lz[k], ldist[k])
#ifdef SCENE_WIDE
// as the primary rays' (PRIMARY_ROUND): the packets' steps in one run of the wide interpreter
#define SHADOW_POINT_DIR(k) SHADOW_POINT(k, L[1], L[2], L[3])
#define SHADOW_POINT_LIGHT(k) SHADOW_POINT(k, Lx[k], Ly[k], Lz[k])
#define SHADOW_POINT(k, LX, LY, LZ)                                                        \
            qx[k] = sx[k] + LX * st[k]; qy[k] = sy[k] + LY * st[k];                        \
            qz[k] = sz[k] + LZ * st[k];                                                    \
            marching += VANY(sact[k]);
#define SHADOW_WIDE_DIR(k) if (VANY(sact[k])) SHADOW_AFTER(k, dw[k], L[1], L[2], L[3], tmax)
#define SHADOW_WIDE_POINT(k)                                                               \
            if (VANY(sact[k])) SHADOW_AFTER(k, dw[k], Lx[k], Ly[k], Lz[k], ldist[k])
#define SHADOW_ROUND(STEP, POINT, WIDE) WIDE_ROUND(POINT, sact, WIDE, STEP)
#else
#define SHADOW_ROUND(STEP, POINT, WIDE) FOR_PACKETS(STEP)
#endif
#define SHADOW_MARCH(STEP, POINT, WIDE)                                                    \
        for (int j = 0; j < SHADOW_STEPS; j++) {                                           \
            VI any_active = (VI)(0);                                                       \
            SHADOW_ROUND(STEP, POINT, WIDE)                                                \
            if (!VANY(any_active)) break;                                                  \
        }
// shadow rays with march = fixed: the same walk from the same start without bisection,
// visibility 0 where it meets a sample inside (a field that is not a distance gives no penumbra)
#define SHADOW_FIXED(k)                                                                    \
        if (VANY(sact[k])) {                                                               \
            VI blocked = (VI)(0), sk = (VI)(0);                                            \
            march_fixed(SCENE_ARGS, sx[k], sy[k], sz[k], Lx[k], Ly[k], Lz[k], (VT)(0.0f),  \
                        (VT)(INFINITY), (VT)(INFINITY), ldist[k], sact[k], max_steps, 0,   \
                        U[U_ESC] != 0.0f, &blocked, &sk);                                  \
            vis[k] = VSEL(vis[k], (VT)(0.0f), blocked);                                    \
        }
        if (fixed) {
            FOR_PACKETS(SHADOW_FIXED)
        } else if (point) {
            SHADOW_MARCH(SHADOW_STEP_POINT, SHADOW_POINT_LIGHT, SHADOW_WIDE_POINT)
            if (shadows == 2) {
                FOR_PACKETS(LIGHT_END)
            }
        } else {
            SHADOW_MARCH(SHADOW_STEP_DIR, SHADOW_POINT_DIR, SHADOW_WIDE_DIR)
        }
#define ACCUMULATE(k)                                                                      \
        {                                                                                  \
            VT e = lam[k] * vis[k];                                                        \
            lr[k] += e * L[4]; lg[k] += e * L[5]; lb[k] += e * L[6];                       \
            /* Blinn-Phong: the half vector of L and the view direction -d */              \
            VI shiny = VM(lam[k] > 0.0f) & VM(sp[k] > 0.0f);                               \
            if (VANY(shiny)) {                                                             \
                VT hx = Lx[k] - dx[k], hy = Ly[k] - dy[k], hz = Lz[k] - dz[k];             \
                VT hl = vlen3(hx, hy, hz);                                                 \
                VT nh = vmax((nx[k] * hx + ny[k] * hy + nz[k] * hz) / vmax(hl, (VT)(1e-20f)), \
                             (VT)(0.0f));                                                  \
                VT spec = VSEL((VT)(0.0f), sp[k] * pow(nh, sh[k]) * vis[k], shiny);        \
                hr[k] += spec * L[4]; hg[k] += spec * L[5]; hb[k] += spec * L[6];          \
            }                                                                              \
        }
        FOR_PACKETS(ACCUMULATE)
    }
#define WRITE(k)                                                                           \
    write_packet(rgba, aov, U, W, H, ox, oy, tw, th, lx,                                   \
                 IOTA / TX + (oy + (gy * PACKETS + k) * TY), dy[k], t[k], hit[k], steps[k], \
                 nx[k], ny[k], nz[k], cr[k] * lr[k] + hr[k], cg[k] * lg[k] + hg[k],         \
                 cb[k] * lb[k] + hb[k], want_aov);
    FOR_PACKETS(WRITE)
}

#endif

#if defined(SCENE_2D) && LANES > 1
#define IOTA VIOTA

// a 2D scene seen through the camera: each ray meets the plane z = 0, where the shape shows
// its material colour (unlit); elsewhere the background. Without a camera (U[U_FLAT + 2 or 3] > 0)
// the scene is shown flat: pixel (i, j) shows the point of the window (sdflang/shading.py,
// flat_view) fitted to the image's aspect, at (u, v) = (2*(i+0.5)/W - 1, 1 - 2*(j+0.5)/H) of its
// half-extents, on a background graded by v; depth 1. Same arguments as the 3D render.
SDF_KERNEL
kernel void render(global float *restrict rgba, global float *restrict aov,
                   constant float *U, global const float *restrict T, int W, int H, int ox,
                   int oy, int tw, int th, int max_steps, int want_aov) {
    const int gx = get_global_id(0), gy = get_global_id(1);
    const float tan_half = U[U_TAN], aspect = (float)W / (float)H;
    const int flat = U[U_FLAT + 2] > 0.0f || U[U_FLAT + 3] > 0.0f;
    const float hh = fmax(U[U_FLAT + 3], U[U_FLAT + 2] / aspect), hw = hh * aspect;
    const VI lx = IOTA % TX + (ox + gx * TX);
    (void)max_steps;
    for (int k = 0; k < PACKETS; k++) {
        const VI ly = IOTA / TX + (oy + (gy * PACKETS + k) * TY);
        VI inside = (lx < ox + tw) & (ly < oy + th) & (lx < W) & (ly < H);
        VT fu = 2.0f * (VCONVF(lx) + 0.5f) / (float)W - 1.0f;
        VT fv = 1.0f - 2.0f * (VCONVF(ly) + 0.5f) / (float)H;
        VT u = fu * aspect * tan_half;
        VT v = fv * tan_half;
        VT rx = U[U_FWD] + u * U[U_RIGHT] + v * U[U_UP];
        VT ry = U[U_FWD + 1] + u * U[U_RIGHT + 1] + v * U[U_UP + 1];
        VT rz = U[U_FWD + 2] + u * U[U_RIGHT + 2] + v * U[U_UP + 2];
        VT inv = 1.0f / vlen3(rx, ry, rz);
        rx *= inv; ry *= inv; rz *= inv;
        VT t = -U[U_EYE + 2] / rz;
        VI front = VM(rz != 0.0f) & VM(t > 0.0f);
        t = VSEL((VT)(0.0f), t, front);
        VT px = U[U_EYE] + rx * t, py = U[U_EYE + 1] + ry * t;
        VT s = 0.5f * (ry + 1.0f);
        VT nside = (VT)(U[U_EYE + 2] < 0.0f ? -1.0f : 1.0f);
        if (flat) {
            px = U[U_FLAT] + fu * hw;
            py = U[U_FLAT + 1] + fv * hh;
            front = (VI)(-1);
            t = (VT)(1.0f);
            s = 0.5f * (fv + 1.0f);
            nside = (VT)(1.0f);
        }
        VT cr, cg, cb, sp, sh;
        VT d = scene_mat(px, py, SCENE_ARGS, &cr, &cg, &cb, &sp, &sh);
        VI hit = front & VM(d < 0.0f);
        VT r = VSEL(U[U_BG_BOTTOM] + (U[U_BG_TOP] - U[U_BG_BOTTOM]) * s, cr, hit);
        VT g = VSEL(U[U_BG_BOTTOM + 1] + (U[U_BG_TOP + 1] - U[U_BG_BOTTOM + 1]) * s, cg, hit);
        VT b = VSEL(U[U_BG_BOTTOM + 2] + (U[U_BG_TOP + 2] - U[U_BG_BOTTOM + 2]) * s, cb, hit);
        VT nz = VSEL((VT)(0.0f), nside, hit);
        VT depth = VSEL((VT)(INFINITY), t, hit);
        VT alpha = VSEL((VT)(0.0f), (VT)(1.0f), hit);
        float fr[LANES], fg[LANES], fb[LANES], fa[LANES], fd[LANES], fz[LANES];
        int in[LANES];
        VSTOREN(r, fr); VSTOREN(g, fg); VSTOREN(b, fb); VSTOREN(alpha, fa);
        VSTOREN(depth, fd); VSTOREN(nz, fz); VSTOREN(inside, in);
        for (int l = 0; l < LANES; l++) {
            if (!in[l]) continue;
            const int pix = (oy + (gy * PACKETS + k) * TY + l / TX - (int)U[U_ROW0]) * W + ox +
                            gx * TX + l % TX;
            vstore4((float4)(fr[l], fg[l], fb[l], fa[l]), pix, rgba);
            if (!want_aov) continue;
            aov[5 * pix + 0] = fd[l];
            aov[5 * pix + 1] = 0.0f;
            aov[5 * pix + 2] = 0.0f;
            aov[5 * pix + 3] = fz[l];
            aov[5 * pix + 4] = 1.0f;
        }
    }
}
#endif
