// sdflang tape interpreter: scene_dist and scene_mat for every scene, reading the scene as
// instructions from the global buffer T (sdflang/opencl/tape.py writes it and documents the
// instruction set; its OP_* numbers are #defined before this file). The same text serves
// every scene of a dimension, so it is compiled once. Concatenated after prelude.cl, sdf.cl
// and ops.cl, in place of the generated scene code, with SCENE_3D or SCENE_2D defined; the
// interpreter itself (tape_run.cl) stands at each @TAPE_RUN@ below, once for one packet and,
// in the tracer's program, once for all its packets together.

#ifndef TAPE_DEPTH
#define TAPE_DEPTH 32
#endif
#define TS (TAPE_DEPTH + 1)
// each packet k of an interpreter's run (TW of them)
#define EACH _Pragma("unroll") for (int k = 0; k < TW; k++)

// one packet: every consumer
#define TW 1
#define TAPE_RUN tape_run1
// @TAPE_RUN@
#undef TW
#undef TAPE_RUN

// all the tracer's packets at once (its steps: trace.cl, U_WIDE), distances only
#if defined(SCENE_3D) && defined(LANES) && LANES > 1 && defined(PACKETS) && PACKETS > 1
#define TAPE_WIDE PACKETS
#define TW PACKETS
#define TAPE_RUN tape_run_wide
// @TAPE_RUN@
#undef TW
#undef TAPE_RUN
#endif
#undef EACH

static __attribute__((noinline)) SDF_TARGET
VT tape_dist(VT x, VT y, VT z, global const float *restrict T, int contract, VI live) {
    VT d;
    tape_run1(&x, &y, &z, T, 0, contract, &live, &d, &d, &d, &d, &d, &d);
    return d;
}
static __attribute__((noinline)) SDF_TARGET
VT tape_mat(VT x, VT y, VT z, global const float *restrict T, int contract, VT *r, VT *g,
            VT *b, VT *sp, VT *sh) {
    VT d;
    const VI all = (VI)(-1);
    tape_run1(&x, &y, &z, T, 1, contract, &all, &d, r, g, b, sp, sh);
    return d;
}
#ifdef TAPE_WIDE
// the distances d[k] at the points (x[k], y[k], z[k]) of all the packets, where the lanes
// live[k] need them (as scene_dist_live)
static __attribute__((noinline)) SDF_TARGET
void tape_dist_wide(const VT *x, const VT *y, const VT *z, global const float *restrict T,
                    int contract, const VI *live, VT *d) {
    tape_run_wide(x, y, z, T, 0, contract, live, d, d, d, d, d, d);
}
#endif
#ifdef SCENE_3D
FN VT scene_dist(VT x, VT y, VT z, SCENE_PARAMS) {
    return tape_dist(x, y, z, T, U[U_CONTRACT] != 0.0f, (VI)(-1));
}
// the distance where only the lanes `live` need it (the tracer's active rays; trace.cl): a
// group none of them reaches is skipped, and the others get its box distance, a lower bound
#define SCENE_LIVE 1
FN VT scene_dist_live(VT x, VT y, VT z, SCENE_PARAMS, VI live) {
    return tape_dist(x, y, z, T, U[U_CONTRACT] != 0.0f, live);
}
#ifdef TAPE_WIDE
// the same for every packet of the tracer in one run (trace.cl, with U_WIDE)
#define SCENE_WIDE 1
FN void scene_dist_wide(const VT *x, const VT *y, const VT *z, SCENE_PARAMS, const VI *live,
                        VT *d) {
    tape_dist_wide(x, y, z, T, U[U_CONTRACT] != 0.0f, live, d);
}
#endif
FN VT scene_mat(VT x, VT y, VT z, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh) {
    return tape_mat(x, y, z, T, U[U_CONTRACT] != 0.0f, r, g, b, sp, sh);
}
#else
FN VT scene_dist(VT x, VT y, SCENE_PARAMS) {
    return tape_dist(x, y, (VT)(0.0f), T, U[U_CONTRACT] != 0.0f, (VI)(-1));
}
FN VT scene_mat(VT x, VT y, SCENE_PARAMS, VT *r, VT *g, VT *b, VT *sp, VT *sh) {
    return tape_mat(x, y, (VT)(0.0f), T, U[U_CONTRACT] != 0.0f, r, g, b, sp, sh);
}
#endif
