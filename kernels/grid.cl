// sdflang grid field: a bake's narrow-band sparse grid (sdflang/geometry/sparse.py) as the scene
// of a program, so that the field's kernels (field.cl) and the tracer (trace.cl) run on it
// unchanged. Concatenated after prelude.cl, sdf.cl and ops.cl, where the generated scene (or
// tape.cl) would be; it defines the same interface:
//     VT scene_dist(VT x, VT y, VT z, SCENE_PARAMS)            (2D: (VT x, VT y, ...))
//     VT scene_mat(VT x, VT y, VT z, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh)
// The grid is read from the buffer T (laid out by sdflang/opencl/grid.py, grid_buffer):
//   T[0:3]   origin (where sample 0 is)        T[3]      h, the distance between samples
//   T[4:7]   samples along each axis           T[7:10]   bricks along each axis
//   T[10]    the background, band * h          T[11]     lipschitz (of the interpolant)
//   T[12]    1 if the bake has colours         T[13]     where the values start (floats)
//   T[14]    the kept bricks, M (the colours start at 2 * (T[13] + M * BRICK^DIM) halves)
//   then, from GRID_HEADER, one float a brick (the last axis fastest): the brick's row among
//   the kept bricks, -1 for a dropped brick outside, -2 for one inside; then one float a
//   brick: a lower bound of the distance from any point of the brick to the surface (0 for a
//   kept brick); then one float a corner of the brick grid ((bricks + 1) along each axis, the
//   last fastest): K, its clearance less sqrt(dim) * h (-1e30 for a bake without clearances),
//   for the far bound (grid_far); then the kept bricks' values, BRICK^DIM floats each (the last axis fastest),
//   then their colours, 3 halves a sample; then (with colours) the colour of every brick's
//   samples when it is dropped, 3 halves a brick (the last axis fastest): a brick dropped
//   inside has its inside colour, any other grey 0.8 (the Sampler's fill_colors).
// The field (sdflang/geometry/sampler.py, the same numbers in float32): at a sample, its
// brick's value (side * band * h in a dropped brick); between samples, the trilinear
// (bilinear) interpolation; beyond the samples, the background plus the distance to them.
// With U_CONTRACT 1 (the field's kernels) scene_dist is that value. With U_CONTRACT 0 (the
// tracer) it is a lower bound of the distance to the interpolant's zero set, with its sign:
// the largest of |value| / lipschitz, the brick's bound, and, where |value| is band * h (clamped, to 0.1 %:
// all the cell's corners are), the far bound (grid_far) (each is a lower bound, so their
// maximum is; the last grows with the distance from the surface, smoothly, where the others
// stop at band * h / L and a brick's gap); beyond the samples,
// sqrt(outside^2 + the bound at the nearest sample point^2) (the hull is convex).

#define GRID_HEADER 16
#define GRID_BRICK 8
#ifdef SCENE_3D
#define GRID_DIM 3
#else
#define GRID_DIM 2
#endif

// the far bound at a point of brick bi (per axis) at t (per axis, its position in the brick,
// 0 to 1): the blend of the brick's corners' K less 8h * sqrt(sum of t(1 - t)), a lower bound
// of the distance to the interpolant's zero set (proved in opencl/grid.py, far_bounds)
FN float grid_far(global const float *restrict T, int nb, const int *bi, const float *t) {
    int base = 0, stride[GRID_DIM];
    float spread = 0.0f, acc = 0.0f;
    for (int a = GRID_DIM - 1, st = 1; a >= 0; a--) {
        stride[a] = st;
        st *= (int)T[7 + a] + 1;
    }
    for (int a = 0; a < GRID_DIM; a++) {
        base += bi[a] * stride[a];
        spread += t[a] * (1.0f - t[a]);
    }
    global const float *restrict K = T + GRID_HEADER + 2 * nb + base;
    for (int corner = 0; corner < (1 << GRID_DIM); corner++) {
        float w = 1.0f;
        int off = 0;
        for (int a = 0; a < GRID_DIM; a++) {
            const int bit = (corner >> (GRID_DIM - 1 - a)) & 1;
            off += bit * stride[a];
            w *= bit ? t[a] : 1.0f - t[a];
        }
        acc += w * K[off];
    }
    return acc - 8.0f * T[3] * sqrt(spread);
}

// the value of sample s (sample indices) of the grid: its brick's stored value, or the side's
// background in a dropped brick
FN float grid_sample(global const float *restrict T, const int *s) {
    int b = 0, l = 0;
    for (int a = 0; a < GRID_DIM; a++) {
        b = b * (int)T[7 + a] + (s[a] >> 3);
        l = l * GRID_BRICK + (s[a] & 7);
    }
    const float row = T[GRID_HEADER + b];
    if (row < 0.0f)
        return row < -1.5f ? -T[10] : T[10];
    const int per = GRID_DIM == 3 ? 512 : 64;
    return T[(int)T[13] + (int)row * per + l];
}

// the colour of dropped brick b's samples (with colours only)
FN void grid_brick_rgb(global const float *restrict T, int b, float *rgb) {
    const int per = GRID_DIM == 3 ? 512 : 64;
    global const half *C = (global const half *)T;
    const int at = 2 * ((int)T[13] + (int)T[14] * per) + 3 * (int)T[14] * per + 3 * b;
    rgb[0] = vload_half(at, C);
    rgb[1] = vload_half(at + 1, C);
    rgb[2] = vload_half(at + 2, C);
}

// the colour of sample s (with colours only): interpolated by the caller; a dropped brick's
// own colour (grid_brick_rgb)
FN void grid_sample_rgb(global const float *restrict T, const int *s, float *rgb) {
    int b = 0, l = 0;
    for (int a = 0; a < GRID_DIM; a++) {
        b = b * (int)T[7 + a] + (s[a] >> 3);
        l = l * GRID_BRICK + (s[a] & 7);
    }
    const float row = T[GRID_HEADER + b];
    if (row < 0.0f) {
        grid_brick_rgb(T, b, rgb);
        return;
    }
    const int per = GRID_DIM == 3 ? 512 : 64;
    global const half *C = (global const half *)T;
    const int at = 2 * ((int)T[13] + (int)T[14] * per) + 3 * ((int)row * per + l);
    rgb[0] = vload_half(at, C);
    rgb[1] = vload_half(at + 1, C);
    rgb[2] = vload_half(at + 2, C);
}

// the grid's field at one point p (GRID_DIM coordinates): the value (tracing 0) or the
// tracer's signed bound (tracing 1); with rgb, the interpolated colour there too
static __attribute__((noinline)) SDF_TARGET
float grid_at(global const float *restrict T, const float *p, int tracing, float *rgb) {
    const float h = T[3], inv = 1.0f / h;
    int i0[GRID_DIM];
    float t[GRID_DIM];
    float out2 = 0.0f, tb[GRID_DIM];
    int bb = 0, bi[GRID_DIM];
    for (int a = 0; a < GRID_DIM; a++) {
        const float u = (p[a] - T[a]) * inv;
        const float top = T[4 + a] - 1.0f;
        const float c = fmin(fmax(u, 0.0f), top);
        const float o = (u - c) * h;
        out2 += o * o;
        const int i = min((int)floor(c), (int)top - 1);
        i0[a] = i;
        t[a] = c - (float)i;
        const float fb = fmin(floor(c * 0.125f), T[7 + a] - 1.0f);
        bi[a] = (int)fb;
        tb[a] = c * 0.125f - fb;
        bb = bb * (int)T[7 + a] + bi[a];
    }
    float v = 0.0f;
    float acc[3] = {0.8f, 0.8f, 0.8f};  // grey where the bake has no colours
    const int colours = rgb != 0 && T[12] != 0.0f;
    if (colours)
        acc[0] = acc[1] = acc[2] = 0.0f;
    // the cell's corners in one brick (7 cells in 8 along each axis): one look-up of the brick
    int one = 1, b = 0, l = 0;
    for (int a = 0; a < GRID_DIM; a++) {
        one &= (i0[a] & 7) < 7;
        b = b * (int)T[7 + a] + (i0[a] >> 3);
        l = l * GRID_BRICK + (i0[a] & 7);
    }
    const float row = one ? T[GRID_HEADER + b] : 0.0f;
    if (one && row < 0.0f) {  // a dropped brick: its side's background, its colour
        v = row < -1.5f ? -T[10] : T[10];
        if (colours)
            grid_brick_rgb(T, b, acc);
    } else if (one) {
        const int per = GRID_DIM == 3 ? 512 : 64;
        const int at = (int)row * per + l;
        global const float *restrict V = T + (int)T[13] + at;
        global const half *C = (global const half *)T + 2 * ((int)T[13] + (int)T[14] * per) + 3 * at;
        for (int corner = 0; corner < (1 << GRID_DIM); corner++) {
            float w = 1.0f;
            int off = 0;
            for (int a = 0; a < GRID_DIM; a++) {
                const int bit = (corner >> (GRID_DIM - 1 - a)) & 1;
                off = off * GRID_BRICK + bit;
                w *= bit ? t[a] : 1.0f - t[a];
            }
            v += w * V[off];
            if (colours) {
                acc[0] += w * vload_half(3 * off, C);
                acc[1] += w * vload_half(3 * off + 1, C);
                acc[2] += w * vload_half(3 * off + 2, C);
            }
        }
    } else {  // corners in several bricks: each corner's own
        for (int corner = 0; corner < (1 << GRID_DIM); corner++) {
            int s[GRID_DIM];
            float w = 1.0f;
            for (int a = 0; a < GRID_DIM; a++) {
                const int bit = (corner >> (GRID_DIM - 1 - a)) & 1;
                s[a] = i0[a] + bit;
                w *= bit ? t[a] : 1.0f - t[a];
            }
            v += w * grid_sample(T, s);
            if (colours) {
                float c[3];
                grid_sample_rgb(T, s, c);
                acc[0] += w * c[0]; acc[1] += w * c[1]; acc[2] += w * c[2];
            }
        }
    }
    if (rgb) {
        rgb[0] = acc[0]; rgb[1] = acc[1]; rgb[2] = acc[2];
    }
    const int nb = GRID_DIM == 3 ? (int)(T[7] * T[8] * T[9]) : (int)(T[7] * T[8]);
    if (!tracing)
        return out2 > 0.0f ? T[10] + sqrt(out2) : v;
    float d = fmax(fabs(v) / T[11], T[GRID_HEADER + nb + bb]);
    if (fabs(v) >= 0.999f * T[10])  // the far bound only where the value is clamped
        d = fmax(d, grid_far(T, nb, bi, tb));
    if (out2 > 0.0f) {
        const float q = v > 0.0f ? d : 0.0f;
        return sqrt(out2 + q * q);
    }
    return v < 0.0f ? -d : d;
}

// the grid at LANES points, one lane at a time (each lane's cell is elsewhere in T)
static __attribute__((noinline)) SDF_TARGET
VT grid_lanes(VT x, VT y, VT z, SCENE_PARAMS, VT *r, VT *g, VT *b) {
    const int tracing = U[U_CONTRACT] == 0.0f;
#if LANES == 1
    float p[3] = {x, y, z}, c[3];
    float d = grid_at(T, p, tracing, r ? c : 0);
    if (r) { *r = c[0]; *g = c[1]; *b = c[2]; }
    return d;
#else
    float fx[LANES], fy[LANES], fz[LANES], fd[LANES], fr[LANES], fg[LANES], fb[LANES];
    VSTOREN(x, fx); VSTOREN(y, fy); VSTOREN(z, fz);
    for (int l = 0; l < LANES; l++) {
        float p[3] = {fx[l], fy[l], fz[l]}, c[3];
        fd[l] = grid_at(T, p, tracing, r ? c : 0);
        if (r) { fr[l] = c[0]; fg[l] = c[1]; fb[l] = c[2]; }
    }
    if (r) { *r = VLOADN(fr); *g = VLOADN(fg); *b = VLOADN(fb); }
    return VLOADN(fd);
#endif
}

#if LANES > 1
// the grid's distance at LANES points (grid_at's numbers without the colours): the cells found
// and the weights made in vectors, only the samples read lane by lane
static __attribute__((noinline)) SDF_TARGET
VT grid_dist(VT x, VT y, VT z, SCENE_PARAMS) {
    const int tracing = U[U_CONTRACT] == 0.0f;
    const float h = T[3], inv = 1.0f / h;
    VT p[3] = {x, y, z}, t[GRID_DIM];
    VT out2 = (VT)(0.0f), bb = (VT)(0.0f), cell = (VT)(0.0f), fi[GRID_DIM], vb[GRID_DIM];
    VT vt[GRID_DIM];
    for (int a = 0; a < GRID_DIM; a++) {
        const VT u = (p[a] - T[a]) * inv;
        const float top = T[4 + a] - 1.0f;
        const VT c = vclamp(u, 0.0f, top);
        const VT o = (u - c) * h;
        out2 += o * o;
        const VT i = vmin(floor(c), (VT)(top - 1.0f));
        fi[a] = i;
        t[a] = c - i;
        const VT bi = vmin(floor(c * 0.125f), (VT)(T[7 + a] - 1.0f));
        vb[a] = bi;
        vt[a] = c * 0.125f - bi;
        bb = bb * T[7 + a] + bi;
    }
    float lb[LANES], gap[LANES];
    int lbi[GRID_DIM][LANES];
    for (int a = 0; a < GRID_DIM; a++)
        VSTOREN(VCONVI(vb[a]), lbi[a]);
    float cv[1 << GRID_DIM][LANES];
    int li[GRID_DIM][LANES];
    for (int a = 0; a < GRID_DIM; a++)
        VSTOREN(VCONVI(fi[a]), li[a]);
    VSTOREN(bb, lb);
    const int nb = GRID_DIM == 3 ? (int)(T[7] * T[8] * T[9]) : (int)(T[7] * T[8]);
    const int per = GRID_DIM == 3 ? 512 : 64;
    for (int l = 0; l < LANES; l++) {
        int i0[GRID_DIM], one = 1, b = 0, off = 0;
        for (int a = 0; a < GRID_DIM; a++) {
            i0[a] = li[a][l];
            one &= (i0[a] & 7) < 7;
            b = b * (int)T[7 + a] + (i0[a] >> 3);
            off = off * GRID_BRICK + (i0[a] & 7);
        }
        gap[l] = T[GRID_HEADER + nb + (int)lb[l]];
        const float row = one ? T[GRID_HEADER + b] : 0.0f;
        if (one && row < 0.0f) {
            const float v = row < -1.5f ? -T[10] : T[10];
            for (int k = 0; k < (1 << GRID_DIM); k++)
                cv[k][l] = v;
        } else if (one) {
            global const float *restrict V = T + (int)T[13] + (int)row * per + off;
            for (int k = 0; k < (1 << GRID_DIM); k++) {
                int o = 0;
                for (int a = 0; a < GRID_DIM; a++)
                    o = o * GRID_BRICK + ((k >> (GRID_DIM - 1 - a)) & 1);
                cv[k][l] = V[o];
            }
        } else {
            for (int k = 0; k < (1 << GRID_DIM); k++) {
                int s[GRID_DIM];
                for (int a = 0; a < GRID_DIM; a++)
                    s[a] = i0[a] + ((k >> (GRID_DIM - 1 - a)) & 1);
                cv[k][l] = grid_sample(T, s);
            }
        }
    }
    VT v = (VT)(0.0f);
    for (int k = 0; k < (1 << GRID_DIM); k++) {
        VT w = (VT)(1.0f);
        for (int a = 0; a < GRID_DIM; a++)
            w *= ((k >> (GRID_DIM - 1 - a)) & 1) ? t[a] : 1.0f - t[a];
        v += w * VLOADN(cv[k]);
    }
    const VI beyond = VM(out2 > 0.0f);
    if (!tracing)
        return VSEL(v, T[10] + sqrt(out2), beyond);
    VT d = vmax(fabs(v) / T[11], VLOADN(gap));
    // the far bound (grid_far's numbers, the corners gathered lane by lane, the blend in
    // vectors) only where the value is clamped (where the interpolant says no more)
    const VI clamped = VM(fabs(v) >= 0.999f * T[10]);
    if (VANY(clamped)) {
        float lc[LANES];
        VSTOREN(VSEL((VT)(0.0f), (VT)(1.0f), clamped), lc);
        int stride[GRID_DIM], offs[1 << GRID_DIM];
        for (int a = GRID_DIM - 1, st = 1; a >= 0; a--) {
            stride[a] = st;
            st *= (int)T[7 + a] + 1;
        }
        for (int k = 0; k < (1 << GRID_DIM); k++) {
            offs[k] = 0;
            for (int a = 0; a < GRID_DIM; a++)
                offs[k] += ((k >> (GRID_DIM - 1 - a)) & 1) * stride[a];
        }
        global const float *restrict K = T + GRID_HEADER + 2 * nb;
        for (int l = 0; l < LANES; l++) {
            int base = 0;
            for (int a = 0; a < GRID_DIM; a++)
                base += lbi[a][l] * stride[a];
            for (int k = 0; k < (1 << GRID_DIM); k++)
                cv[k][l] = lc[l] != 0.0f ? K[base + offs[k]] : -1e30f;
        }
        VT far = (VT)(0.0f), spread = (VT)(0.0f);
        for (int a = 0; a < GRID_DIM; a++)
            spread += vt[a] * (1.0f - vt[a]);
        for (int k = 0; k < (1 << GRID_DIM); k++) {
            VT w = (VT)(1.0f);
            for (int a = 0; a < GRID_DIM; a++)
                w *= ((k >> (GRID_DIM - 1 - a)) & 1) ? vt[a] : 1.0f - vt[a];
            far += w * VLOADN(cv[k]);
        }
        d = vmax(d, far - 8.0f * h * sqrt(spread));
    }
    const VT q = VSEL((VT)(0.0f), d, VM(v > 0.0f));
    return VSEL(VSEL(d, -d, VM(v < 0.0f)), sqrt(out2 + q * q), beyond);
}
#define GRID_DIST(x, y, z) grid_dist(x, y, z, SCENE_ARGS)
#else
#define GRID_DIST(x, y, z) grid_lanes(x, y, z, SCENE_ARGS, 0, 0, 0)
#endif

#ifdef SCENE_3D
FN VT scene_dist(VT x, VT y, VT z, SCENE_PARAMS) {
    return GRID_DIST(x, y, z);
}
FN VT scene_mat(VT x, VT y, VT z, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh) {
    *sp = (VT)(0.2f);  // the default material's (sdflang/oracle/field.py, DEFAULT_MATERIAL)
    *sh = (VT)(32.0f);
    return grid_lanes(x, y, z, SCENE_ARGS, r, g, b);
}
#else
FN VT scene_dist(VT x, VT y, SCENE_PARAMS) {
    return GRID_DIST(x, y, (VT)(0.0f));
}
FN VT scene_mat(VT x, VT y, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh) {
    *sp = (VT)(0.2f);
    *sh = (VT)(32.0f);
    return grid_lanes(x, y, (VT)(0.0f), SCENE_ARGS, r, g, b);
}
#endif
