// sdflang tape interpreter, the stack machine itself: TAPE_RUN evaluates the scene's
// instructions in the global buffer T (sdflang/opencl/tape.py writes it and documents the
// instruction set; its OP_* numbers are #defined before this file) at TW packets of points at
// once. The program holds this text twice: TW = 1 (every consumer: distances, materials, the
// field's kernels) and TW = PACKETS (the tracer's steps of all its packets in one run, distances
// only), each with its own TAPE_RUN name (tape.cl). With TW packets each instruction is read
// and dispatched once and its arithmetic is TW independent chains, which the core overlaps: one
// packet's evaluation alone is a chain of dependent operations (a box's square root waits for
// its sums, the next instruction for the box).
//
// Each packet keeps its own stacks' entries (the [TW] index k); the stack pointers, the
// program counter and so every decision are shared. A group runs if it runs for any packet
// (a live lane of any packet is inside its shape or nearer than that packet's BEST) and ORDER
// orders a pair by the live lanes of all the packets: a packet that would have skipped a group
// gets its distance instead of the box's, and the union the group is in takes the same value,
// since the group was not nearer than that packet's BEST (the thresholds keep every skip's
// result the same: tape.py, bvh.py), so the distances are the same as TW runs of one packet.

FN void TAPE_RUN(const VT *x, const VT *y, const VT *z, global const float *restrict T,
                 int mat, int contract, const VI *live, VT *out, VT *r, VT *g, VT *b, VT *sp,
                 VT *sh) {
    VT PX[TS][TW], PY[TS][TW], PZ[TS][TW];  // the point stack
    VT PW[TS][TW];                          // a generic point op's w, for its post function
    // the distance stack: its top entry in `top` (registers), entry i below it in D[i + 1]
    VT D[TS + 1][TW], top[TW];
    VT BS[TS][TW];                          // saved BEST values
    VT ER[TS][TW], EG[TS][TW], EB[TS][TW], ES[TS][TW], EH[TS][TW];  // material of each
                                                                    // distance (mat only)
    VT MR[TS][TW], MG[TS][TW], MB[TS][TW], MS[TS][TW], MH[TS][TW];  // inherited materials
    VT CR[TS][TW], CG[TS][TW], CB[TS][TW];  // texture colours (mat only)
    int RS[2 * TS];                         // where ORDER's children return to
    VT QD[TS][TW];                          // ORDER's box distances, for GROUP_PRE
    VT GB[TS][TW];                          // the box distances of the groups running
    VT best[TW];
    int sq = 0, sg = 0;
    int pp = 0, sd = 0, sb = 0, sm = 0, sc = 0, rs = 0;
    EACH {
        top[k] = (VT)(INFINITY);
        best[k] = (VT)(INFINITY);
        PX[0][k] = x[k]; PY[0][k] = y[k]; PZ[0][k] = z[k];
        MR[0][k] = (VT)(0.8f); MG[0][k] = (VT)(0.8f); MB[0][k] = (VT)(0.8f);
        MS[0][k] = (VT)(0.2f); MH[0][k] = (VT)(32.0f);
    }
    int pc = (int)T[mat ? 1 : 0];
#define PT PX[pp][k], PY[pp][k], PZ[pp][k]
// push packet k's distance v (then one sd++ for all the packets: PUSHED)
#define PUSHD(v)                                                                           \
    {                                                                                      \
        VT v_ = (v);                                                                       \
        D[sd][k] = top[k];                                                                 \
        top[k] = v_;                                                                       \
        if (mat) {                                                                         \
            ER[sd][k] = MR[sm][k]; EG[sd][k] = MG[sm][k]; EB[sd][k] = MB[sm][k];           \
            ES[sd][k] = MS[sm][k]; EH[sd][k] = MH[sm][k];                                  \
        }                                                                                  \
    }
#define PUSHED sd++
// the material of entry sd-2 where m, else that of sd-1, into sd-2 (packet k)
#define PICK(m)                                                                            \
    if (mat) {                                                                             \
        VI m_ = (m);                                                                       \
        ER[sd - 2][k] = VSEL(ER[sd - 1][k], ER[sd - 2][k], m_);                            \
        EG[sd - 2][k] = VSEL(EG[sd - 1][k], EG[sd - 2][k], m_);                            \
        EB[sd - 2][k] = VSEL(EB[sd - 1][k], EB[sd - 2][k], m_);                            \
        ES[sd - 2][k] = VSEL(ES[sd - 1][k], ES[sd - 2][k], m_);                            \
        EH[sd - 2][k] = VSEL(EH[sd - 1][k], EH[sd - 2][k], m_);                            \
    }
// b + (a - b)*h of the two top entries' materials, into sd-2 (packet k)
#define BLEND(h)                                                                           \
    if (mat) {                                                                             \
        VT h_ = (h);                                                                       \
        ER[sd - 2][k] = ER[sd - 1][k] + (ER[sd - 2][k] - ER[sd - 1][k]) * h_;              \
        EG[sd - 2][k] = EG[sd - 1][k] + (EG[sd - 2][k] - EG[sd - 1][k]) * h_;              \
        EB[sd - 2][k] = EB[sd - 1][k] + (EB[sd - 2][k] - EB[sd - 1][k]) * h_;              \
        ES[sd - 2][k] = ES[sd - 1][k] + (ES[sd - 2][k] - ES[sd - 1][k]) * h_;              \
        EH[sd - 2][k] = EH[sd - 1][k] + (EH[sd - 2][k] - EH[sd - 1][k]) * h_;              \
    }
// the texture colour of entry sc-2 where m, else that of sc-1, into sc-2 (packet k)
#define CSEL(MASK)                                                                         \
    {                                                                                      \
        VI m_ = (MASK);                                                                    \
        CR[sc - 2][k] = VSEL(CR[sc - 1][k], CR[sc - 2][k], m_);                            \
        CG[sc - 2][k] = VSEL(CG[sc - 1][k], CG[sc - 2][k], m_);                            \
        CB[sc - 2][k] = VSEL(CB[sc - 1][k], CB[sc - 2][k], m_);                            \
    }
#ifdef SCENE_3D
#define BOXD(a) sd_box(PX[pp][k] - a[0], PY[pp][k] - a[1], PZ[pp][k] - a[2], a[3], a[4], a[5], \
                       0.0f)
#define RINGD(a) (a[4] != 0.0f ? ring_dist2(PX[pp][k], PY[pp][k], a[0], a[1])             \
                                : ring_dist(PX[pp][k], PZ[pp][k], PY[pp][k], a[0], a[1], a[2], \
                                            a[3]))
#else
#define BOXD(a) sd_rect(PX[pp][k] - a[0], PY[pp][k] - a[1], a[3], a[4], 0.0f)
#define RINGD(a) ring_dist2(PX[pp][k], PY[pp][k], a[0], a[1])
#endif
// the child's point of every packet: X, Y, Z of packet k pushed (a point operation)
#define NEWPOINT(X, Y, Z)                                                                  \
    {                                                                                      \
        EACH {                                                                             \
            VT nx_ = (X), ny_ = (Y), nz_ = (Z);                                            \
            PX[pp + 1][k] = nx_; PY[pp + 1][k] = ny_; PZ[pp + 1][k] = nz_;                 \
        }                                                                                  \
        pp++;                                                                              \
    }
// a primitive: its distance V at each packet's point (qx, qy, qz), with AT in its flags
// translated (the translation's three operands come first), with ROT then rotated as by
// ROTATE (its nine operands next); V reads its N operands as a[0..N-1]. With SUB or ONION in
// its flags less the operand after the N (of its absolute value): pushed, or with UNION,
// SMOOTH (operand k last) or DIFF taken into the top distance as that union with it on the
// right, or subtracted from it
#define PRIM(V, N)                                                                         \
    {                                                                                      \
        global const float *restrict t_ = a;  /* the translation's and rotation's */      \
        global const float *restrict r_ = t_ + ((fl & F_AT) ? 3 : 0);                     \
        VT px_[TW], py_[TW], pz_[TW], d_[TW];                                              \
        EACH { px_[k] = PX[pp][k]; py_[k] = PY[pp][k]; pz_[k] = PZ[pp][k]; }               \
        if (fl & F_AT)                                                                     \
            EACH { px_[k] = px_[k] - t_[0]; py_[k] = py_[k] - t_[1]; pz_[k] = pz_[k] - t_[2]; } \
        if (fl & F_ROT)                                                                    \
            EACH {                                                                         \
                VT rx_ = r_[0] * px_[k] + r_[3] * py_[k] + r_[6] * pz_[k];                 \
                VT ry_ = r_[1] * px_[k] + r_[4] * py_[k] + r_[7] * pz_[k];                 \
                VT rz_ = r_[2] * px_[k] + r_[5] * py_[k] + r_[8] * pz_[k];                 \
                px_[k] = rx_; py_[k] = ry_; pz_[k] = rz_;                                  \
            }                                                                              \
        {                                                                                  \
            global const float *restrict a = r_ + ((fl & F_ROT) ? 9 : 0);                 \
            EACH {                                                                         \
                VT qx = px_[k], qy = py_[k], qz = pz_[k];                                  \
                (void)qz;                                                                  \
                d_[k] = (V);                                                               \
            }                                                                              \
            if (fl & F_SUB)                                                                \
                EACH d_[k] = d_[k] - a[N];                                                 \
            else if (fl & F_ONION)                                                         \
                EACH d_[k] = fabs(d_[k]) - a[N];                                           \
            if (fl & F_UNION) {                                                            \
                EACH {                                                                     \
                    if (mat) {                                                             \
                        VI m = VM(top[k] <= d_[k]);                                        \
                        ER[sd - 1][k] = VSEL(MR[sm][k], ER[sd - 1][k], m);                 \
                        EG[sd - 1][k] = VSEL(MG[sm][k], EG[sd - 1][k], m);                 \
                        EB[sd - 1][k] = VSEL(MB[sm][k], EB[sd - 1][k], m);                 \
                        ES[sd - 1][k] = VSEL(MS[sm][k], ES[sd - 1][k], m);                 \
                        EH[sd - 1][k] = VSEL(MH[sm][k], EH[sd - 1][k], m);                 \
                    }                                                                      \
                    top[k] = op_union(top[k], d_[k]);                                      \
                }                                                                          \
            } else if (fl & F_SMOOTH) {                                                    \
                const float sk_ = a[N + ((fl & (F_SUB | F_ONION)) != 0)];                  \
                EACH {                                                                     \
                    VT h;                                                                  \
                    top[k] = op_smooth_union(top[k], d_[k], sk_, &h);                      \
                    if (mat) {                                                             \
                        ER[sd - 1][k] = MR[sm][k] + (ER[sd - 1][k] - MR[sm][k]) * h;       \
                        EG[sd - 1][k] = MG[sm][k] + (EG[sd - 1][k] - MG[sm][k]) * h;       \
                        EB[sd - 1][k] = MB[sm][k] + (EB[sd - 1][k] - MB[sm][k]) * h;       \
                        ES[sd - 1][k] = MS[sm][k] + (ES[sd - 1][k] - MS[sm][k]) * h;       \
                        EH[sd - 1][k] = MH[sm][k] + (EH[sd - 1][k] - MH[sm][k]) * h;       \
                    }                                                                      \
                }                                                                          \
            } else if (fl & F_DIFF) {                                                      \
                EACH top[k] = op_difference(top[k], d_[k]);                                \
            } else {                                                                       \
                EACH PUSHD(d_[k]);                                                         \
                PUSHED;                                                                    \
            }                                                                              \
        }                                                                                  \
        pc = next;                                                                         \
    }
// two distances -> one (D[sd - 1] the left, deeper one) by F(left, right) of each packet,
// whose material is the left's where SEL(left, right), else the right's
#define COMBINE(F, SEL)                                                                    \
    {                                                                                      \
        EACH {                                                                             \
            PICK(VM(SEL(D[sd - 1][k], top[k])));                                           \
            top[k] = F(D[sd - 1][k], top[k]);                                              \
        }                                                                                  \
        sd--; pc = next;                                                                   \
    }
// the same by a smooth F(left, right, k = a[0], &h), the materials blended by h
#define SMOOTH_COMBINE(F)                                                                  \
    {                                                                                      \
        EACH {                                                                             \
            VT h;                                                                          \
            top[k] = F(D[sd - 1][k], top[k], a[0], &h);                                    \
            BLEND(h);                                                                      \
        }                                                                                  \
        sd--; pc = next;                                                                   \
    }
#define NEARER(l, r) ((l) <= (r))
#define FARTHER(l, r) ((l) >= (r))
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
            PRIM(qx * a[0] + qy * a[1] + qz * a[2] - a[3], 4)
            break;
        }
        case OP_POLYGON: {
            const int n = (int)a[0];
            EACH PUSHD(sd_polygon_g(PX[pp][k], PY[pp][k], a + 2, n, a[1]));
            PUSHED; pc = next;
            break;
        }
        // ---- point operations
        case OP_TRANSLATE:
            NEWPOINT(PX[pp][k] - a[0], PY[pp][k] - a[1], PZ[pp][k] - a[2]);
            pc = next;
            break;
        case OP_ROTATE:  // the child sees transpose(R) p, R row-major in a[0..8]
            NEWPOINT(a[0] * PX[pp][k] + a[3] * PY[pp][k] + a[6] * PZ[pp][k],
                     a[1] * PX[pp][k] + a[4] * PY[pp][k] + a[7] * PZ[pp][k],
                     a[2] * PX[pp][k] + a[5] * PY[pp][k] + a[8] * PZ[pp][k]);
            pc = next;
            break;
        case OP_SCALE:
            NEWPOINT(PX[pp][k] / a[0], PY[pp][k] / a[1], PZ[pp][k] / a[2]);
            pc = next;
            break;
        case OP_REPEAT:  // a period of 0 leaves the axis alone
            NEWPOINT(a[0] > 0.0f ? p_repeat(PX[pp][k], a[0]) : PX[pp][k],
                     a[1] > 0.0f ? p_repeat(PY[pp][k], a[1]) : PY[pp][k],
                     a[2] > 0.0f ? p_repeat(PZ[pp][k], a[2]) : PZ[pp][k]);
            pc = next;
            break;
        case OP_REPEAT_LIMITED:
            NEWPOINT(a[0] > 0.0f ? p_repeat_limited(PX[pp][k], a[0], a[3]) : PX[pp][k],
                     a[1] > 0.0f ? p_repeat_limited(PY[pp][k], a[1], a[4]) : PY[pp][k],
                     a[2] > 0.0f ? p_repeat_limited(PZ[pp][k], a[2], a[5]) : PZ[pp][k]);
            pc = next;
            break;
        case OP_REPEAT_POLAR: {  // a[1]: 1 around y (3D, the xz plane), 0 around z (2D)
            const int around_y = a[1] != 0.0f;
            EACH {
                VT u = PX[pp][k], v = around_y ? PZ[pp][k] : PY[pp][k];
                p_repeat_polar(&u, &v, a[0]);
                PX[pp + 1][k] = u;
                PY[pp + 1][k] = around_y ? PY[pp][k] : v;
                PZ[pp + 1][k] = around_y ? v : PZ[pp][k];
            }
            pp++; pc = next;
            break;
        }
        case OP_REVOLVE:
            NEWPOINT(vlen2(PX[pp][k], PZ[pp][k]) - a[0], PY[pp][k], (VT)(0.0f));
            pc = next;
            break;
        case OP_POP: pp--; pc = next; break;
        // ---- on the top distance
        case OP_MUL: EACH top[k] = top[k] * a[0]; pc = next; break;
        case OP_SUB: EACH top[k] = top[k] - a[0]; pc = next; break;
        case OP_ONION: EACH top[k] = fabs(top[k]) - a[0]; pc = next; break;
        case OP_EXTRUDE: EACH top[k] = op_extrude(top[k], PZ[pp][k], a[0]); pc = next; break;
        // ---- two distances -> one (a = the left, deeper one)
        case OP_UNION: COMBINE(op_union, NEARER) break;
        case OP_UNION_RESTORE:  // an ORDER pair's end: UNION, then RESTORE
            sb--;
            EACH best[k] = BS[sb][k];
            COMBINE(op_union, NEARER)
            break;
        case OP_INTERSECTION: COMBINE(op_intersection, FARTHER) break;
        case OP_DIFFERENCE:
            EACH top[k] = op_difference(D[sd - 1][k], top[k]);
            sd--; pc = next;
            break;
        case OP_SMOOTH_UNION: SMOOTH_COMBINE(op_smooth_union) break;
        case OP_SMOOTH_INTERSECTION: SMOOTH_COMBINE(op_smooth_intersection) break;
        case OP_SMOOTH_DIFFERENCE:
            EACH top[k] = op_smooth_difference(D[sd - 1][k], top[k], a[0]);
            sd--; pc = next;
            break;
        // ---- groups
// whether a group of shape distances bd (one per packet) runs: a live lane of a packet is
// inside its shape or nearer than that packet's BEST, or it is loose (a[N + 1]) in the eval
// kernels
#define GROUP_RUNS(bd, N)                                                                  \
    ({                                                                                     \
        VI want_ = (VI)(0);                                                                \
        EACH want_ |= (VM(bd[k] < best[k]) | VM(bd[k] <= 0.0f)) & live[k];                 \
        VANY(want_) || (contract && a[N + 1] != 0.0f);                                     \
    })
// a group's start: its shape's distance bd, the skip target a[N], whether it is loose a[N+1]
// (a group that runs keeps bd for its end)
#define GROUP_START(bd, N)                                                                 \
    if (GROUP_RUNS(bd, N)) {                                                               \
        EACH GB[sg][k] = bd[k];                                                            \
        sg++;                                                                              \
        pc = next;                                                                         \
    } else {                                                                               \
        EACH PUSHD(bd[k]);                                                                 \
        PUSHED;                                                                            \
        pc = as_int(a[N]);                                                                 \
    }
// a group's end: its distance behind its shape's distance bd (the group's material)
#define GROUP_FINISH(N)                                                                    \
    sg--;                                                                                  \
    EACH top[k] = a[N] != 0.0f ? op_bound_loose(top[k], GB[sg][k], contract)              \
                               : op_bound(top[k], GB[sg][k]);                              \
    pc = next;
        case OP_GROUP: {
            VT bd[TW];
            EACH bd[k] = BOXD(a);
            GROUP_START(bd, 6)
            break;
        }
        // ORDER's child: its box distance is ORDER's; skipped, it is the group's distance, taken
        // into BEST, and the pair's next code follows (ORDER's return stack)
        case OP_GROUP_PRE: {
            VT bd[TW];
            sq--;
            EACH bd[k] = QD[sq][k];
            if (GROUP_RUNS(bd, 6)) {
                EACH GB[sg][k] = bd[k];
                sg++;
                pc = next;
            } else {
                EACH {
                    PUSHD(bd[k]);
                    best[k] = vmin(best[k], bd[k]);
                }
                PUSHED;
                pc = RS[--rs];
            }
            break;
        }
        case OP_GROUP_END: { GROUP_FINISH(6) break; }
        case OP_GROUP_END_RET: {  // ORDER's child's end: its distance into BEST, then return
            GROUP_FINISH(6)
            EACH best[k] = vmin(best[k], top[k]);
            pc = RS[--rs];
            break;
        }
        case OP_RING: {
            VT bd[TW];
            EACH bd[k] = RINGD(a);
            GROUP_START(bd, 5)
            break;
        }
        case OP_RING_END: { GROUP_FINISH(5) break; }
        // two groups of a union, the nearer first (its distance makes BEST small, so that
        // more of the other is skipped): a[0..5] the first one's box, a[6..11] the second's,
        // a[12] where the second one's code starts, a[13] what follows both (UNION_RESTORE);
        // each one's code is GROUP_PRE … GROUP_END_RET. BEST is kept first (as SAVE). The
        // nearer is the one whose distances at the live lanes of all the packets sum to less
        case OP_ORDER: {
            VT d0[TW], d1[TW], diff = (VT)(0.0f);
            EACH {
                BS[sb][k] = best[k];
                d0[k] = BOXD(a);
                d1[k] = BOXD((a + 6));
                diff += VSEL((VT)(0.0f), d1[k] - d0[k], live[k]);
            }
            sb++;
            RS[rs++] = as_int(a[13]);
            if (vsum(diff) < 0.0f) {
                RS[rs++] = next;
                EACH QD[sq][k] = d0[k];
                EACH QD[sq + 1][k] = d1[k];
                pc = as_int(a[12]);
            } else {
                RS[rs++] = as_int(a[12]);
                EACH QD[sq][k] = d1[k];
                EACH QD[sq + 1][k] = d0[k];
                pc = next;
            }
            sq += 2;
            break;
        }
        case OP_SAVE: EACH BS[sb][k] = best[k]; sb++; pc = next; break;
        case OP_SAVE_INF:
            EACH { BS[sb][k] = best[k]; best[k] = (VT)(INFINITY); }
            sb++; pc = next;
            break;
        case OP_SAVE_NEG:
            EACH { BS[sb][k] = best[k]; best[k] = -top[k]; }
            sb++; pc = next;
            break;
        case OP_SAVE_ADD:
            EACH { BS[sb][k] = best[k]; best[k] = best[k] + a[0]; }
            sb++; pc = next;
            break;
        case OP_SAVE_MUL:
            EACH { BS[sb][k] = best[k]; best[k] = best[k] * a[0]; }
            sb++; pc = next;
            break;
        case OP_RESTORE: sb--; EACH best[k] = BS[sb][k]; pc = next; break;
        case OP_TMIN: EACH best[k] = vmin(best[k], top[k]); pc = next; break;
        // ---- textures and materials (the material tape's alone: not in the wide copy,
        // which runs distances)
#if TW == 1
        case OP_RGB:
            EACH { CR[sc][k] = (VT)(a[0]); CG[sc][k] = (VT)(a[1]); CB[sc][k] = (VT)(a[2]); }
            sc++; pc = next;
            break;
        case OP_CHECKER:
            EACH CSEL(tx_checker(PT, a[0]));
            sc--; pc = next;
            break;
        case OP_STRIPES: {
            const int axis = (int)a[0];
            EACH CSEL(tx_stripes(axis == 0 ? PX[pp][k] : axis == 1 ? PY[pp][k] : PZ[pp][k],
                                 a[1]));
            sc--; pc = next;
            break;
        }
// the top two texture colours mixed by N (packet k's), into sc-2
#define CMIX(N)                                                                            \
    EACH {                                                                                 \
        VT n = (N);                                                                        \
        CR[sc - 2][k] = CR[sc - 2][k] + (CR[sc - 1][k] - CR[sc - 2][k]) * n;               \
        CG[sc - 2][k] = CG[sc - 2][k] + (CG[sc - 1][k] - CG[sc - 2][k]) * n;               \
        CB[sc - 2][k] = CB[sc - 2][k] + (CB[sc - 1][k] - CB[sc - 2][k]) * n;               \
    }                                                                                      \
    sc--; pc = next;
#ifdef SCENE_3D
#define WAVES_IN_3D 1.0f
#else
#define WAVES_IN_3D 0.0f
#endif
        case OP_NOISE:
            CMIX(tx_noise(PX[pp][k] / a[0], PY[pp][k] / a[0], PZ[pp][k] / a[0]))
            break;
        case OP_WAVES:
            CMIX(0.5f * (tx_waves(PT, a[0], WAVES_IN_3D) + 1.0f))
            break;
#undef CMIX
#undef WAVES_IN_3D
        case OP_MATERIAL:
            sm++;
            EACH {
                MR[sm][k] = CR[sc - 1][k]; MG[sm][k] = CG[sc - 1][k]; MB[sm][k] = CB[sc - 1][k];
                MS[sm][k] = (VT)(a[0]); MH[sm][k] = (VT)(a[1]);
            }
            sc--; pc = next;
            break;
        case OP_MATERIAL_POP: sm--; pc = next; break;
#endif
        // ---- the tracer's value of a node of factor L: the contract's times 1/L
        case OP_TDIV: if (!contract) EACH top[k] = top[k] * a[0]; pc = next; break;
        default:  // OP_END
            goto done;
        }
    }
done:
    EACH {
        out[k] = top[k];
        if (mat) {
            r[k] = ER[0][k]; g[k] = EG[0][k]; b[k] = EB[0][k]; sp[k] = ES[0][k]; sh[k] = EH[0][k];
        }
    }
#undef PT
#undef PUSHD
#undef PUSHED
#undef PRIM
#undef COMBINE
#undef SMOOTH_COMBINE
#undef NEARER
#undef FARTHER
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
