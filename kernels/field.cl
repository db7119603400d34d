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

// the gradient at n points with the step h = normal_step, as planes gx[0:n], gy[n:2n]
// (, gz[2n:3n]) of out: in 3D by the tracer's tetrahedral stencil (sum over the corners k =
// (1,-1,-1), (-1,-1,1), (-1,1,-1), (1,1,1) of k f(p + h k), over 4h: sdflang/field.py,
// TETRAHEDRON), in 2D by central differences (2D: the step at z = 0); one scene evaluation in
// the loop, so that the compiled engine's code is there once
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
#ifdef SCENE_3D
#pragma unroll 1
    for (int s = 0; s < 4; s++) {
        const float kx = (s == 0 || s == 3) ? 1.0f : -1.0f;
        const float ky = s >= 2 ? 1.0f : -1.0f;
        const float kz = (s & 1) ? 1.0f : -1.0f;
        VT d = scene_dist(x0 + kx * h, y0 + ky * h, z0 + kz * h, SCENE_ARGS);
        gx += kx * d;
        gy += ky * d;
        gz += kz * d;
    }
    VT inv = 0.25f / h;
#else
#pragma unroll 1
    for (int s = 0; s < 4; s++) {
        const float sign = (s & 1) ? -1.0f : 1.0f;
        VT x = s < 2 ? x0 + sign * h : x0;
        VT y = s < 2 ? y0 : y0 + sign * h;
        VT d = sign * scene_dist(x, y, SCENE_ARGS);
        if (s < 2) gx += d;
        else gy += d;
    }
    VT inv = 0.5f / h;
#endif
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
