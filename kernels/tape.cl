// sdflang tape interpreter: scene_dist and scene_mat for every scene, reading the scene as
// instructions from the global buffer T (sdflang/opencl/tape.py writes it and documents the
// instruction set; its OP_* numbers are #defined before this file). The same text serves
// every scene of a dimension, so it is compiled once. Concatenated after prelude.cl, sdf.cl
// and ops.cl, in place of the generated scene code, with SCENE_3D or SCENE_2D defined.

#ifndef TAPE_DEPTH
#define TAPE_DEPTH 32
#endif
#define TS (TAPE_DEPTH + 1)

// one scene evaluation at a packet of points: the distance, and with `mat` the material (its
// two callers below pass a constant `mat`, so that each has its own copy: the distance's
// without the material stacks)
FN VT tape_run(VT x, VT y, VT z, global const float *restrict T, int mat, int contract, VI live,
               VT *r, VT *g, VT *b, VT *sp, VT *sh) {
    VT PX[TS], PY[TS], PZ[TS];  // the point stack
    VT PW[TS];                  // a generic point op's w, for its post function
    // the distance stack: its top entry in `top` (a register), entry i below it in D[i + 1]
    VT D[TS + 1], top = (VT)(INFINITY);
    VT BS[TS];                  // saved BEST values
    VT ER[TS], EG[TS], EB[TS], ES[TS], EH[TS];  // material of each distance (mat only)
    VT MR[TS], MG[TS], MB[TS], MS[TS], MH[TS];  // inherited materials (mat only)
    VT CR[TS], CG[TS], CB[TS];                  // texture colours (mat only)
    int RS[2 * TS];                             // where ORDER's children return to
    VT QD[TS];                                  // ORDER's box distances, for GROUP_PRE
    VT GB[TS];                                  // the box distances of the groups running
    int sq = 0, sg = 0;
    int pp = 0, sd = 0, sb = 0, sm = 0, sc = 0, rs = 0;
    VT best = (VT)(INFINITY);
    PX[0] = x; PY[0] = y; PZ[0] = z;
    MR[0] = (VT)(0.8f); MG[0] = (VT)(0.8f); MB[0] = (VT)(0.8f);
    MS[0] = (VT)(0.2f); MH[0] = (VT)(32.0f);
    int pc = (int)T[mat ? 1 : 0];
#define PT PX[pp], PY[pp], PZ[pp]
#define PUSHD(v)                                                                           \
    {                                                                                      \
        D[sd] = top;                                                                       \
        top = (v);                                                                         \
        if (mat) {                                                                         \
            ER[sd] = MR[sm]; EG[sd] = MG[sm]; EB[sd] = MB[sm];                             \
            ES[sd] = MS[sm]; EH[sd] = MH[sm];                                              \
        }                                                                                  \
        sd++;                                                                              \
    }
// the material of entry sd-2 where m, else that of sd-1, into sd-2
#define PICK(m)                                                                            \
    if (mat) {                                                                             \
        ER[sd - 2] = VSEL(ER[sd - 1], ER[sd - 2], m); EG[sd - 2] = VSEL(EG[sd - 1], EG[sd - 2], m); \
        EB[sd - 2] = VSEL(EB[sd - 1], EB[sd - 2], m); ES[sd - 2] = VSEL(ES[sd - 1], ES[sd - 2], m); \
        EH[sd - 2] = VSEL(EH[sd - 1], EH[sd - 2], m);                                      \
    }
// b + (a - b)*h of the two top entries' materials, into sd-2
#define BLEND(h)                                                                           \
    if (mat) {                                                                             \
        ER[sd - 2] = ER[sd - 1] + (ER[sd - 2] - ER[sd - 1]) * (h);                         \
        EG[sd - 2] = EG[sd - 1] + (EG[sd - 2] - EG[sd - 1]) * (h);                         \
        EB[sd - 2] = EB[sd - 1] + (EB[sd - 2] - EB[sd - 1]) * (h);                         \
        ES[sd - 2] = ES[sd - 1] + (ES[sd - 2] - ES[sd - 1]) * (h);                         \
        EH[sd - 2] = EH[sd - 1] + (EH[sd - 2] - EH[sd - 1]) * (h);                         \
    }
// the texture colour of entry sc-2 where m, else that of sc-1, into sc-2
#define CSEL(MASK)                                                                         \
    {                                                                                      \
        VI m_ = (MASK);                                                                    \
        CR[sc - 2] = VSEL(CR[sc - 1], CR[sc - 2], m_);                                     \
        CG[sc - 2] = VSEL(CG[sc - 1], CG[sc - 2], m_);                                     \
        CB[sc - 2] = VSEL(CB[sc - 1], CB[sc - 2], m_);                                     \
    }
#ifdef SCENE_3D
#define BOXD(a) sd_box(PX[pp] - a[0], PY[pp] - a[1], PZ[pp] - a[2], a[3], a[4], a[5], 0.0f)
#define RINGD(a) (a[4] != 0.0f ? ring_dist2(PX[pp], PY[pp], a[0], a[1])                   \
                                : ring_dist(PX[pp], PZ[pp], PY[pp], a[0], a[1], a[2], a[3]))
#else
#define BOXD(a) sd_rect(PX[pp] - a[0], PY[pp] - a[1], a[3], a[4], 0.0f)
#define RINGD(a) ring_dist2(PX[pp], PY[pp], a[0], a[1])
#endif
#define NEWPOINT(X, Y, Z)                                                                  \
    {                                                                                      \
        VT nx_ = (X), ny_ = (Y), nz_ = (Z);                                                \
        pp++;                                                                              \
        PX[pp] = nx_; PY[pp] = ny_; PZ[pp] = nz_;                                          \
    }
// a primitive's point: the current one, with AT in its flags translated (the translation's
// three operands come first), with ROT then rotated as by ROTATE (its nine operands next)
#define PRIM_POINT                                                                         \
    VT qx = PX[pp], qy = PY[pp], qz = PZ[pp];                                              \
    if (fl & F_AT) {                                                                       \
        qx = qx - a[0]; qy = qy - a[1]; qz = qz - a[2];                                    \
        a += 3;                                                                            \
    }                                                                                      \
    if (fl & F_ROT) {                                                                      \
        VT rx_ = a[0] * qx + a[3] * qy + a[6] * qz;                                        \
        VT ry_ = a[1] * qx + a[4] * qy + a[7] * qz;                                        \
        VT rz_ = a[2] * qx + a[5] * qy + a[8] * qz;                                        \
        qx = rx_; qy = ry_; qz = rz_;                                                      \
        a += 9;                                                                            \
    }
// a primitive's distance V (N operands), with SUB or ONION in its flags less the operand
// after the N (of its absolute value): pushed, or with UNION, SMOOTH (operand k last) or DIFF
// taken into the top distance as that union with it on the right, or subtracted from it
#define PRIM_DONE(V, N)                                                                    \
    {                                                                                      \
        VT d_ = (V);                                                                       \
        if (fl & F_SUB) {                                                                  \
            d_ = d_ - a[N];                                                                \
            a++;                                                                           \
        } else if (fl & F_ONION) {                                                         \
            d_ = fabs(d_) - a[N];                                                          \
            a++;                                                                           \
        }                                                                                  \
        if (fl & F_UNION) {                                                                \
            if (mat) {                                                                     \
                VI m = VM(top <= d_);                                                      \
                ER[sd - 1] = VSEL(MR[sm], ER[sd - 1], m); EG[sd - 1] = VSEL(MG[sm], EG[sd - 1], m); \
                EB[sd - 1] = VSEL(MB[sm], EB[sd - 1], m); ES[sd - 1] = VSEL(MS[sm], ES[sd - 1], m); \
                EH[sd - 1] = VSEL(MH[sm], EH[sd - 1], m);                                  \
            }                                                                              \
            top = op_union(top, d_);                                                       \
        } else if (fl & F_SMOOTH) {                                                        \
            VT h;                                                                          \
            top = op_smooth_union(top, d_, a[N], &h);                                      \
            if (mat) {                                                                     \
                ER[sd - 1] = MR[sm] + (ER[sd - 1] - MR[sm]) * h;                           \
                EG[sd - 1] = MG[sm] + (EG[sd - 1] - MG[sm]) * h;                           \
                EB[sd - 1] = MB[sm] + (EB[sd - 1] - MB[sm]) * h;                           \
                ES[sd - 1] = MS[sm] + (ES[sd - 1] - MS[sm]) * h;                           \
                EH[sd - 1] = MH[sm] + (EH[sd - 1] - MH[sm]) * h;                           \
            }                                                                              \
        } else if (fl & F_DIFF) {                                                          \
            top = op_difference(top, d_);                                                  \
        } else {                                                                           \
            PUSHD(d_);                                                                     \
        }                                                                                  \
        pc = next;                                                                         \
    }
    for (;;) {
        // an instruction's first word: its opcode, flags and length as an int's bits
        // (tape.py, LEN_SHIFT), so that the next instruction's place is one load and an add
        // away: the interpreter's chain from one instruction to the next
        const int word = as_int(T[pc]);
        const int op = word & (F_AT - 1), fl = word;  // the opcode and its flags
        const int next = pc + (int)((uint)word >> LEN_SHIFT);
        pp -= (word & F_POP) != 0;  // a POP folded into this instruction comes first
        global const float *restrict a = T + pc + 1;
        switch (op) {
        // ---- the registry's generic ops (primitives, combinators, point ops and their post
        // functions): their cases are generated by sdflang/opencl/tape.py from the rows, here
// @GENERATED_CASES@
        // ---- primitives
        case OP_PLANE: {
            PRIM_POINT
            PRIM_DONE(qx * a[0] + qy * a[1] + qz * a[2] - a[3], 4)
            break;
        }
        case OP_POLYGON: {
            const int n = (int)a[0];
            PUSHD(sd_polygon_g(PX[pp], PY[pp], a + 2, n, a[1]));
            pc = next;
            break;
        }
        // ---- point operations
        case OP_TRANSLATE: NEWPOINT(PX[pp] - a[0], PY[pp] - a[1], PZ[pp] - a[2]); pc = next; break;
        case OP_ROTATE:  // the child sees transpose(R) p, R row-major in a[0..8]
            NEWPOINT(a[0] * PX[pp] + a[3] * PY[pp] + a[6] * PZ[pp],
                     a[1] * PX[pp] + a[4] * PY[pp] + a[7] * PZ[pp],
                     a[2] * PX[pp] + a[5] * PY[pp] + a[8] * PZ[pp]);
            pc = next;
            break;
        case OP_SCALE: NEWPOINT(PX[pp] / a[0], PY[pp] / a[1], PZ[pp] / a[2]); pc = next; break;
        case OP_REPEAT:  // a period of 0 leaves the axis alone
            NEWPOINT(a[0] > 0.0f ? p_repeat(PX[pp], a[0]) : PX[pp],
                     a[1] > 0.0f ? p_repeat(PY[pp], a[1]) : PY[pp],
                     a[2] > 0.0f ? p_repeat(PZ[pp], a[2]) : PZ[pp]);
            pc = next;
            break;
        case OP_REPEAT_LIMITED:
            NEWPOINT(a[0] > 0.0f ? p_repeat_limited(PX[pp], a[0], a[3]) : PX[pp],
                     a[1] > 0.0f ? p_repeat_limited(PY[pp], a[1], a[4]) : PY[pp],
                     a[2] > 0.0f ? p_repeat_limited(PZ[pp], a[2], a[5]) : PZ[pp]);
            pc = next;
            break;
        case OP_REPEAT_POLAR: {  // a[1]: 1 around y (3D, the xz plane), 0 around z (2D)
            VT u = PX[pp], v = a[1] != 0.0f ? PZ[pp] : PY[pp];
            p_repeat_polar(&u, &v, a[0]);
            if (a[1] != 0.0f) NEWPOINT(u, PY[pp], v) else NEWPOINT(u, v, PZ[pp])
            pc = next;
            break;
        }
        case OP_REVOLVE:
            NEWPOINT(vlen2(PX[pp], PZ[pp]) - a[0], PY[pp], (VT)(0.0f));
            pc = next;
            break;
        case OP_POP: pp--; pc = next; break;
        // ---- on the top distance
        case OP_MUL: top = top * a[0]; pc = next; break;
        case OP_SUB: top = top - a[0]; pc = next; break;
        case OP_ONION: top = fabs(top) - a[0]; pc = next; break;
        case OP_EXTRUDE: top = op_extrude(top, PZ[pp], a[0]); pc = next; break;
        // ---- two distances -> one (a = the left, deeper one)
        case OP_UNION: {
            VI m = VM(D[sd - 1] <= top);
            PICK(m);
            top = op_union(D[sd - 1], top);
            sd--; pc = next;
            break;
        }
        case OP_UNION_RESTORE: {  // an ORDER pair's end: UNION, then RESTORE
            VI m = VM(D[sd - 1] <= top);
            PICK(m);
            top = op_union(D[sd - 1], top);
            sd--; pc = next;
            best = BS[--sb];
            break;
        }
        case OP_INTERSECTION: {
            VI m = VM(D[sd - 1] >= top);
            PICK(m);
            top = op_intersection(D[sd - 1], top);
            sd--; pc = next;
            break;
        }
        case OP_DIFFERENCE: top = op_difference(D[sd - 1], top); sd--; pc = next; break;
        case OP_SMOOTH_UNION: {
            VT h;
            top = op_smooth_union(D[sd - 1], top, a[0], &h);
            BLEND(h);
            sd--; pc = next;
            break;
        }
        case OP_SMOOTH_INTERSECTION: {
            VT h;
            top = op_smooth_intersection(D[sd - 1], top, a[0], &h);
            BLEND(h);
            sd--; pc = next;
            break;
        }
        case OP_SMOOTH_DIFFERENCE:
            top = op_smooth_difference(D[sd - 1], top, a[0]);
            sd--; pc = next;
            break;
        // ---- groups
// whether a group of shape distance bd runs: a live lane is inside its shape or nearer than
// BEST, or it is loose (a[N + 1]) in the eval kernels
#define GROUP_RUNS(bd, N)                                                                  \
    (VANY((VM(bd < best) | VM(bd <= 0.0f)) & live) || (contract && a[N + 1] != 0.0f))
// a group's start: its shape's distance bd, the skip target a[N], whether it is loose a[N+1]
// (a group that runs keeps bd for its end)
#define GROUP_START(bd, N)                                                                 \
    if (GROUP_RUNS(bd, N)) {                                                               \
        GB[sg++] = bd;                                                                     \
        pc = next;                                                                         \
    } else {                                                                               \
        PUSHD(bd);                                                                         \
        pc = as_int(a[N]);                                                                 \
    }
// a group's end: its distance behind its shape's distance bd (the group's material)
#define GROUP_FINISH(N)                                                                    \
    VT bd = GB[--sg];                                                                      \
    top = a[N] != 0.0f ? op_bound_loose(top, bd, contract) : op_bound(top, bd);            \
    pc = next;
        case OP_GROUP: { VT bd = BOXD(a); GROUP_START(bd, 6) break; }
        // ORDER's child: its box distance is ORDER's; skipped, it is the group's distance, taken
        // into BEST, and the pair's next code follows (ORDER's return stack)
        case OP_GROUP_PRE: {
            VT bd = QD[--sq];
            if (GROUP_RUNS(bd, 6)) {
                GB[sg++] = bd;
                pc = next;
            } else {
                PUSHD(bd);
                best = vmin(best, bd);
                pc = RS[--rs];
            }
            break;
        }
        case OP_GROUP_END: { GROUP_FINISH(6) break; }
        case OP_GROUP_END_RET: {  // ORDER's child's end: its distance into BEST, then return
            GROUP_FINISH(6)
            best = vmin(best, top);
            pc = RS[--rs];
            break;
        }
        case OP_RING: { VT bd = RINGD(a); GROUP_START(bd, 5) break; }
        case OP_RING_END: { GROUP_FINISH(5) break; }
        // two groups of a union, the nearer first (its distance makes BEST small, so that
        // more of the other is skipped): a[0..5] the first one's box, a[6..11] the second's,
        // a[12] where the second one's code starts, a[13] what follows both (UNION_RESTORE);
        // each one's code is GROUP_PRE … GROUP_END_RET. BEST is kept first (as SAVE)
        case OP_ORDER: {
            BS[sb++] = best;
            VT d0 = BOXD(a), d1 = BOXD((a + 6));
            RS[rs++] = as_int(a[13]);
            if (vsum(VSEL((VT)(0.0f), d1 - d0, live)) < 0.0f) {
                RS[rs++] = next;
                QD[sq++] = d0; QD[sq++] = d1;
                pc = as_int(a[12]);
            } else {
                RS[rs++] = as_int(a[12]);
                QD[sq++] = d1; QD[sq++] = d0;
                pc = next;
            }
            break;
        }
        case OP_SAVE: BS[sb++] = best; pc = next; break;
        case OP_SAVE_INF: BS[sb++] = best; best = (VT)(INFINITY); pc = next; break;
        case OP_SAVE_NEG: BS[sb++] = best; best = -top; pc = next; break;
        case OP_SAVE_ADD: BS[sb++] = best; best = best + a[0]; pc = next; break;
        case OP_SAVE_MUL: BS[sb++] = best; best = best * a[0]; pc = next; break;
        case OP_RESTORE: best = BS[--sb]; pc = next; break;
        case OP_TMIN: best = vmin(best, top); pc = next; break;
        // ---- textures and materials
        case OP_RGB:
            CR[sc] = (VT)(a[0]); CG[sc] = (VT)(a[1]); CB[sc] = (VT)(a[2]);
            sc++; pc = next;
            break;
        case OP_CHECKER: {
            CSEL(tx_checker(PT, a[0]));
            sc--; pc = next;
            break;
        }
        case OP_STRIPES: {
            const int axis = (int)a[0];
            CSEL(tx_stripes(axis == 0 ? PX[pp] : axis == 1 ? PY[pp] : PZ[pp], a[1]));
            sc--; pc = next;
            break;
        }
        case OP_NOISE: {
            VT n = tx_noise(PX[pp] / a[0], PY[pp] / a[0], PZ[pp] / a[0]);
            CR[sc - 2] = CR[sc - 2] + (CR[sc - 1] - CR[sc - 2]) * n;
            CG[sc - 2] = CG[sc - 2] + (CG[sc - 1] - CG[sc - 2]) * n;
            CB[sc - 2] = CB[sc - 2] + (CB[sc - 1] - CB[sc - 2]) * n;
            sc--; pc = next;
            break;
        }
        case OP_WAVES: {
#ifdef SCENE_3D
            VT n = 0.5f * (tx_waves(PX[pp], PY[pp], PZ[pp], a[0], 1.0f) + 1.0f);
#else
            VT n = 0.5f * (tx_waves(PX[pp], PY[pp], PZ[pp], a[0], 0.0f) + 1.0f);
#endif
            CR[sc - 2] = CR[sc - 2] + (CR[sc - 1] - CR[sc - 2]) * n;
            CG[sc - 2] = CG[sc - 2] + (CG[sc - 1] - CG[sc - 2]) * n;
            CB[sc - 2] = CB[sc - 2] + (CB[sc - 1] - CB[sc - 2]) * n;
            sc--; pc = next;
            break;
        }
        case OP_MATERIAL:
            sm++;
            MR[sm] = CR[sc - 1]; MG[sm] = CG[sc - 1]; MB[sm] = CB[sc - 1];
            MS[sm] = (VT)(a[0]); MH[sm] = (VT)(a[1]);
            sc--; pc = next;
            break;
        case OP_MATERIAL_POP: sm--; pc = next; break;
        // ---- the tracer's value of a node of factor L: the contract's times 1/L
        case OP_TDIV: if (!contract) top = top * a[0]; pc = next; break;
        default:  // OP_END
            goto done;
        }
    }
done:
    if (mat) {
        *r = ER[0]; *g = EG[0]; *b = EB[0]; *sp = ES[0]; *sh = EH[0];
    }
    return top;
#undef PT
#undef PUSHD
#undef PRIM_POINT
#undef PRIM_DONE
#undef PICK
#undef BLEND
#undef NEWPOINT
#undef BOXD
#undef RINGD
#undef GROUP_START
#undef GROUP_RUNS
#undef GROUP_FINISH
#undef CSEL
}

static __attribute__((noinline)) SDF_TARGET
VT tape_dist(VT x, VT y, VT z, global const float *restrict T, int contract, VI live) {
    VT unused;
    return tape_run(x, y, z, T, 0, contract, live, &unused, &unused, &unused, &unused, &unused);
}
static __attribute__((noinline)) SDF_TARGET
VT tape_mat(VT x, VT y, VT z, global const float *restrict T, int contract, VT *r, VT *g,
            VT *b, VT *sp, VT *sh) {
    return tape_run(x, y, z, T, 1, contract, (VI)(-1), r, g, b, sp, sh);
}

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
