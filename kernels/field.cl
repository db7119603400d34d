// sdflang field kernels: the scene's field at points and on lattices of bricks, for every
// consumer that is not a picture (eval, mesh, contour, bake). Concatenated after prelude.cl,
// sdf.cl, ops.cl and the generated scene (or tape.cl), before trace.cl; both engines define
//     VT scene_dist(VT x, VT y, VT z, SCENE_PARAMS)            (2D: (VT x, VT y, ...))
//     VT scene_mat(VT x, VT y, VT z, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh)
// Every kernel here reads only the field's part of U (U_CONTRACT, the scene's slots:
// sdflang/opencl/layout.py) and, for the tape, T; the host sets U_CONTRACT to 1.
// Points come as planes x[], y[], z[] (z ignored in 2D), padded by the host to a multiple of
// LANES; each work-item takes LANES of them. Arguments, all kernels: outputs, U, T, sizes.

#if LANES == 1
#define VLOAD(p, i) ((p)[i])
#define VSTORE(v, p, i) ((p)[i] = (v))
#define LANE_IOTA 0
#else
#define VLOAD(p, i) VLOADN((p) + (i))
#define VSTORE(v, p, i) VSTOREN((v), (p) + (i))
#define LANE_IOTA VIOTA
#endif
#ifdef SCENE_3D
#define AT_POINT x, y, z
#define FIELD_DIM 3
#else
#define AT_POINT x, y
#define FIELD_DIM 2
#endif

// the central-difference step of normals and gradients: float32 needs it to grow with the
// distance from the origin (sdflang/field.py, normal_step)
FN VT normal_step(VT x, VT y, VT z) { return vmax((VT)(5e-4f), 2e-5f * vlen3(x, y, z)); }

// distances at n points
SDF_KERNEL
kernel void eval_dist(global const float *restrict px, global const float *restrict py,
                      global const float *restrict pz, global float *restrict out,
                      constant float *U, global const float *restrict T, int n) {
    const int i = get_global_id(0) * LANES;
    if (i >= n) return;
    VT x = VLOAD(px, i), y = VLOAD(py, i), z = VLOAD(pz, i);
    (void)z;
    VSTORE(scene_dist(AT_POINT, SCENE_ARGS), out, i);
}

// material colours at n points, as planes r[0:n], g[n:2n], b[2n:3n] of out
SDF_KERNEL
kernel void eval_color(global const float *restrict px, global const float *restrict py,
                       global const float *restrict pz, global float *restrict out,
                       constant float *U, global const float *restrict T, int n) {
    const int i = get_global_id(0) * LANES;
    if (i >= n) return;
    VT x = VLOAD(px, i), y = VLOAD(py, i), z = VLOAD(pz, i);
    (void)z;
    VT r, g, b, sp, sh;
    scene_mat(AT_POINT, SCENE_ARGS, &r, &g, &b, &sp, &sh);
    VSTORE(r, out, i);
    VSTORE(g, out + n, i);
    VSTORE(b, out + 2 * n, i);
}

// the gradient at n points by central differences with normal_step (2D: its step at z = 0),
// as planes gx[0:n], gy[n:2n] (, gz[2n:3n]) of out; one scene evaluation in the loop, so that
// the compiled engine's code is there once
SDF_KERNEL
kernel void eval_gradient(global const float *restrict px, global const float *restrict py,
                          global const float *restrict pz, global float *restrict out,
                          constant float *U, global const float *restrict T, int n) {
    const int i = get_global_id(0) * LANES;
    if (i >= n) return;
    VT x0 = VLOAD(px, i), y0 = VLOAD(py, i), z0 = VLOAD(pz, i);
#ifndef SCENE_3D
    z0 = (VT)(0.0f);
#endif
    VT h = normal_step(x0, y0, z0);
    VT gx = (VT)(0.0f), gy = (VT)(0.0f), gz = (VT)(0.0f);
#pragma unroll 1
    for (int s = 0; s < 2 * FIELD_DIM; s++) {
        const int axis = s >> 1;
        const float sign = (s & 1) ? -1.0f : 1.0f;
        VT x = axis == 0 ? x0 + sign * h : x0;
        VT y = axis == 1 ? y0 + sign * h : y0;
        VT z = axis == 2 ? z0 + sign * h : z0;
        (void)z;
        VT d = sign * scene_dist(AT_POINT, SCENE_ARGS);
        if (axis == 0) gx += d;
        else if (axis == 1) gy += d;
        else gz += d;
    }
    VT inv = 0.5f / h;
    VSTORE(gx * inv, out, i);
    VSTORE(gy * inv, out + n, i);
#ifdef SCENE_3D
    VSTORE(gz * inv, out + 2 * n, i);
#endif
}

// the quotient and (*rest) remainder of whole numbers a by d, all exact floats below 2^24
FN VT divide(VT a, float d, VT *rest) {
    VT q = floor(a * (1.0f / d));
    VT r = a - q * d;
    const VI under = VM(r < 0.0f), over = VM(r >= d);
    q = VSEL(q, q - 1.0f, under);
    r = VSEL(r, r + d, under);
    q = VSEL(q, q + 1.0f, over);
    *rest = VSEL(r, r - d, over);
    return q;
}

// distances on m bricks of n^DIM lattice points: brick b's point (i, j[, k]) is
// (ox[b], oy[b][, oz[b]]) + h * (i, j[, k]), at out[b * n^DIM + (i * n + j) * n + k] (the last
// axis fastest: sdflang/field.py, lattice_points). A work-item makes one brick's points itself,
// LANES at a time, from their index q, divided as floats (exact integers while n^DIM < 2^24;
// the quotient's estimate corrected by one either way, so exact) rather than lane by lane
SDF_KERNEL
kernel void eval_lattice(global const float *restrict ox, global const float *restrict oy,
                         global const float *restrict oz, global float *restrict out,
                         constant float *U, global const float *restrict T, float h, int n,
                         int m) {
    const int b = get_global_id(0);
    if (b >= m) return;
#ifdef SCENE_3D
    const int total = n * n * n;
    const float z0 = oz[b];
#else
    const int total = n * n;
    (void)oz;
#endif
    const float x0 = ox[b], y0 = oy[b], fn = (float)n;
    global float *restrict o = out + (size_t)b * (size_t)total;
    for (int q = 0; q < total; q += LANES) {
        const VT fq = VCONVF(LANE_IOTA + q);
#ifdef SCENE_3D
        VT fj, fk;
        const VT fi = divide(fq, fn * fn, &fk);
        fj = divide(fk, fn, &fk);
        VT x = x0 + h * fi, y = y0 + h * fj, z = z0 + h * fk;
#else
        VT fj;
        const VT fi = divide(fq, fn, &fj);
        VT x = x0 + h * fi, y = y0 + h * fj;
#endif
        VT d = scene_dist(AT_POINT, SCENE_ARGS);
        if (q + LANES <= total) {
            VSTORE(d, o, q);
        } else {  // the brick's last packet: only its own points (the next brick's are another's)
#if LANES == 1
            o[q] = d;
#else
            float tail[LANES];
            VSTOREN(d, tail);
            for (int l = 0; q + l < total; l++)
                o[q + l] = tail[l];
#endif
        }
    }
}
