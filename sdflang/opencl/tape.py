"""IR -> tape: the scene as instructions for the fixed interpreter kernel (kernels/tape_run.cl,
held by kernels/tape.cl twice: for one packet, and for all of a work-item's packets at once,
each instruction run on every packet before the next, with shared decisions: WIDE).

The tape engine's program text is the same for every scene, so PoCL builds it once per
machine (its disk cache keeps it); a scene is only data, a float buffer T:

    T[0] = start of the distance tape, T[1] = start of the material tape, then the tapes.

(A 3D scene with one material around all of it has a material tape of that material alone:
`_one_material`, `_Encoder.uniform`.)

An instruction is its opcode (a small whole number, exact as a float in the template) and its
operands; in the buffer the kernel reads, its first word is an int's bits, with its flags and
its length (LEN_SHIFT), and so are the jump targets. The interpreter is a stack machine over
16-lane values: a point stack (a point operation pushes the point its child sees, POP
restores it), a distance stack (a primitive pushes, an operator pops two and pushes one;
its top entry is kept in a register), in the material tape a stack of inherited materials
and the colour stack of the textures, and the best distance so far for skipping groups:

    RING ri ro y0 y1 flat skip loose, RING_END ri ro y0 y1 flat loose: the same for a
                                   ring_bound (flat: a 2D one, about the origin of xy)
    GROUP cx cy cz hx hy hz skip loose
                                   the box distance bd: if no lane has bd < BEST or bd <= 0,
                                   pushes bd and jumps to `skip` (after the matching
                                   GROUP_END), else runs the group; GROUP_END cx cy cz hx hy
                                   hz loose takes the group's distance c to bvh's bound of c
                                   and bd (kept on a stack of the running groups' bd from
                                   GROUP to GROUP_END). `loose`: the group's distance is only
                                   a bound, so the eval kernels (contract values) neither skip
                                   it nor raise it
    SAVE / SAVE_INF / RESTORE      keep BEST across a union fold (BEST = min(BEST, acc) after
                                   each child: TMIN) or hide it below an operation that
                                   changes distances (scale, round, smooth operators, ...)
    SAVE_NEG                       keep BEST, then BEST = -(top of the distance stack): a
                                   difference's subtracted child's threshold (bvh.py)
    SAVE_ADD v / SAVE_MUL v        keep BEST, then BEST + v or BEST * v: the threshold below a
                                   round or a scaling (bvh.shift)
    TDIV 1/L                       the tracer's division of the node just evaluated by its
                                   factor (bounds.divides; not in the eval kernels)

A generic registry op (sdflang/registry.py) is one instruction, its name in capitals followed
by its operands (a point op with a post function also NAME_POST and the same operands, after
its child); their cases in tape_run.cl are generated (`cases`).

The thresholds are codegen.py's, so both engines compute the same distances; the tape also
runs the nearer of a pair of groups first (ORDER), and so skips more:

    ORDER box0 box1 start1 after   SAVE, then the two boxes' distances at the packet's
                                   points: the group whose distances sum to less runs first;
                                   each group is GROUP_PRE … GROUP_END_RET, which (or
                                   GROUP_PRE when it skips) takes the group's distance into
                                   BEST (TMIN) and jumps to the other's start or to `after` (a
                                   return stack of two entries per ORDER), where UNION_RESTORE
                                   is UNION and RESTORE

A primitive's instruction also folds in what most often surrounds it, as flags added to its
opcode (FLAGS): `translate(v) prim` is the primitive with F_AT and v before its operands (no
TRANSLATE, no POP), a rotate F_ROT, a round or an onion F_SUB or F_ONION, and the UNION,
SMOOTH_UNION or DIFFERENCE that takes its distance F_UNION, F_SMOOTH (k last) or F_DIFF; and
any instruction after a POP takes it as F_POP: the same float32 operations in the same order,
so the same distances and colours. (GROUP_PRE keeps GROUP's skip operand, unread: it returns
through ORDER's stack.) Values that depend on params are Syms in the template and are filled
in per frame (`Tape.values`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..bounds import divides
from ..bvh import GROUPS, SHIFTED, loose, passes, reaches_group, shift, subtracted
from ..ir import Node, Sym, eval_sym, reachable, regular_polygon_unit
from ..library import CORE_OPS, OPS
from ..registry import COMBINATOR, POINT, PRIMITIVE
from ..values import sop

DEPTH = 32  # the interpreter's stack depth (kernels/tape.cl, TAPE_DEPTH)
# the tracer's steps of all a work-item's packets in one run of the interpreter (the wide one,
# kernels/tape_run.cl: the same distances, U_WIDE); False: a run per packet, as the tests
# compare
WIDE = True
# groups below a pair of bvh's tree for ORDER to run the nearer one first: the pairs of the
# lowest levels, whose groups lie close together, keep the tree's order (on the benchmark's
# dense scene of 100 spheres, ordering every pair renders 16 % slower than ordering none, this
# 6 %; from 1,000 spheres on it is the fastest of the three: bench/README.md, "Dense scenes")
ORDER_MIN = 8

# the instructions written by hand in kernels/tape_run.cl
HAND = (
    "END",
    # primitives with operand lists of any length (or by hand)
    "PLANE", "POLYGON",
    # point operations: push the child's point (POP restores the previous one)
    "TRANSLATE", "ROTATE", "SCALE", "REPEAT", "REPEAT_LIMITED", "REPEAT_POLAR", "REVOLVE", "POP",
    # on the distance at the top of the stack
    "MUL", "SUB", "ONION", "EXTRUDE",
    # two distances -> one
    "UNION", "INTERSECTION", "DIFFERENCE", "SMOOTH_UNION", "SMOOTH_INTERSECTION",
    "SMOOTH_DIFFERENCE",
    # groups and the best distance so far
    "GROUP", "GROUP_END", "RING", "RING_END", "SAVE", "SAVE_INF", "SAVE_NEG", "SAVE_ADD",
    "SAVE_MUL", "RESTORE", "TMIN", "ORDER", "GROUP_PRE", "GROUP_END_RET",
    "UNION_RESTORE",
    # materials (material tape only): textures push colours, MATERIAL pops one
    "RGB", "CHECKER", "STRIPES", "NOISE", "WAVES", "MATERIAL", "MATERIAL_POP",
    # the tracer's division of a node's value by its factor (bounds.divides): TDIV 1/L
    "TDIV",
)
# the registry's generic ops (registry.py), in its order: one instruction each (a point op
# with a post function two: NAME and NAME_POST); their cases in tape_run.cl are generated
GENERIC = tuple(op for op in OPS.values() if op.generic)


def _codes(op) -> tuple:
    name = op.name.upper()
    return (name, f"{name}_POST") if op.kind == POINT and op.post else (name,)


OPCODES = HAND + tuple(c for op in GENERIC for c in _codes(op))
OP = {name: i for i, name in enumerate(OPCODES)}
# an op named as a hand-written instruction (RING is the ring group's) would be two cases
assert len(OP) == len(OPCODES), sorted({c for c in OPCODES if OPCODES.count(c) > 1})


# a primitive instruction's flags, added to its opcode (below F_AT): AT, its point translated
# by three operands before its own; ROT, then rotated by nine (a rotate's matrix, as ROTATE);
# SUB or ONION, its distance less one operand after its own, or its absolute value less it (a
# round, an onion); UNION, SMOOTH or DIFF, the distance taken into the top one as that union
# (SMOOTH: the smooth union's k last) or subtracted from it (a difference), instead of pushed
FLAGS = {"F_AT": 1024, "F_UNION": 2048, "F_SMOOTH": 4096, "F_DIFF": 8192, "F_ROT": 16384,
         "F_SUB": 32768, "F_ONION": 65536, "F_POP": 131072}
# F_POP, on any instruction: a POP before it (the interpreter pops the point first)
FOLDS = True  # whether the encoder folds (False: one instruction per operation, for tests)
# In the buffer the kernel reads, an instruction's first word is an int's bits (stored as the
# float32 of the same bits): its opcode and flags, and from LEN_SHIFT up its length in words,
# which the interpreter adds to find the next instruction (kernels/tape_run.cl). The jump targets
# (GROUP's skip, ORDER's two) are ints' bits too. The template keeps both as floats;
# `Tape.values` writes the bits.
LEN_SHIFT = 18
MAX_LEN = (1 << (32 - LEN_SHIFT)) - 1  # the longest instruction (the bits above the flags)
assert max(FLAGS.values()) < 1 << LEN_SHIFT
# the booleans a primitive's instruction takes as a flag
FOLDED = {"UNION": "F_UNION", "SMOOTH_UNION": "F_SMOOTH", "DIFFERENCE": "F_DIFF"}
# the operations on its distance it takes as a flag (one of them), before the boolean
POSTS = {"SUB": "F_SUB", "ONION": "F_ONION"}
# what lies between a folded point operation and its primitive (emitting no instruction of its
# own but a post operation: POSTS)
THROUGH = ("round", "onion")
assert len(OPCODES) < FLAGS["F_AT"]
# the primitives that take the flags: the generic ones and PLANE
FLAGGED = frozenset(["plane", *(op.name for op in GENERIC if op.kind == PRIMITIVE)])


def defines() -> str:
    """The opcodes and flags as C #defines (prepended to kernels/tape.cl)."""
    return "\n".join([*(f"#define OP_{name} {i}" for i, name in enumerate(OPCODES)),
                      *(f"#define {k} {v}" for k, v in FLAGS.items()),
                      f"#define LEN_SHIFT {LEN_SHIFT}"])


def _args(n: int) -> str:
    return "".join(f", a[{i}]" for i in range(n))


def case(op) -> str:
    """The interpreter's case(s) of a generic op (registry.py's ABI), on each packet k of the
    run (kernels/tape_run.cl: EACH, top[k], D[sd - 1][k], PX[pp][k])."""
    name, n = op.name.upper(), op.arity
    if op.kind == PRIMITIVE:
        pt = "qx, qy, qz" if op.dims == (3,) else "qx, qy"
        return f"        case OP_{name}: {{ PRIM({op.kernel}({pt}{_args(n)}), {n}) break; }}"
    if op.kind == COMBINATOR:
        pick = {"nearer": "PICK(VM(D[sd - 1][k] <= top[k])); ",
                "farther": "PICK(VM(D[sd - 1][k] >= top[k])); "}.get(op.material, "")
        if op.material == "blend":
            return (f"        case OP_{name}:\n            EACH {{\n                VT h;\n"
                    f"                top[k] = {op.kernel}(D[sd - 1][k], top[k]{_args(n)}, &h);\n"
                    "                BLEND(h);\n            }\n"
                    "            sd--; pc = next;\n            break;")
        return (f"        case OP_{name}:\n            EACH {{ {pick}top[k] = {op.kernel}("
                f"D[sd - 1][k], top[k]{_args(n)}); }}\n            sd--; pc = next; break;")
    text = (f"        case OP_{name}:\n"
            "            EACH {\n"
            "                VT nx_ = PX[pp][k], ny_ = PY[pp][k], nz_ = PZ[pp][k], "
            "w_ = (VT)(0.0f);\n"
            f"                {op.kernel}(&nx_, &ny_, &nz_, &w_{_args(n)});\n"
            "                PX[pp + 1][k] = nx_; PY[pp + 1][k] = ny_; PZ[pp + 1][k] = nz_;\n"
            "                PW[pp + 1][k] = w_;\n"
            "            }\n"
            "            pp++; pc = next;\n            break;")
    if op.post:
        text += (f"\n        case OP_{name}_POST: EACH top[k] = {op.post}(top[k], PW[pp][k]"
                 f"{_args(n)}); pc = next; break;")
    return text


def cases(extra=frozenset()) -> str:
    """The generated cases of the interpreter: the core's generic ops and the library ops in
    `extra` (a scene's, library_ops); primitives of both dimensions whatever the scene's (a 3D
    scene extrudes 2D shapes, a 2D one slices 3D shapes)."""
    return "\n".join(case(op) for op in GENERIC if op.name in CORE_OPS or op.name in extra)


def library_ops(root: Node) -> frozenset:
    """The generic library ops (not the core's) a scene's IR reaches."""
    return frozenset(n.op for n in reachable(root)
                     if OPS[n.op].generic and n.op not in CORE_OPS)


def _vertices(points, scale):
    return [float(len(points)), scale, *(float(c) for pt in points for c in pt)]


# the primitives encoded by hand: IR primitive -> (opcode, operands from its args)
PRIMS = {
    "plane": ("PLANE", lambda n, o: [*n, *([0.0] * (3 - len(n))), o]),
    "polygon": ("POLYGON", lambda pts: _vertices(pts, 1.0)),
    "regular_polygon": ("POLYGON", lambda n, r: _vertices(regular_polygon_unit(n), r)),
}
# the booleans encoded by hand
COMBINE = {"union": "UNION", "intersection": "INTERSECTION", "difference": "DIFFERENCE",
           "smooth_union": "SMOOTH_UNION", "smooth_intersection": "SMOOTH_INTERSECTION",
           "smooth_difference": "SMOOTH_DIFFERENCE"}


class TooDeep(Exception):
    """The scene needs deeper stacks than the interpreter has (use the compiled engine)."""


class TooLong(TooDeep):
    """An instruction of the scene is longer than MAX_LEN words (use the compiled engine)."""


@dataclass
class Tape:
    template: np.ndarray  # float64, the constant entries (0 where a Sym goes)
    syms: tuple  # (index, Sym) of the param-dependent entries
    dim: int
    starts: np.ndarray  # where each instruction's first word is
    lengths: np.ndarray  # and its length in words
    jumps: np.ndarray  # where the jump targets are (GROUP's skip, ORDER's two), ints' bits too

    @cached_property
    def _bits(self) -> tuple:
        """The instructions' first words (opcode + flags + length << LEN_SHIFT) and the jump
        targets, as the uint32 bits the kernel reads (the same for every frame)."""
        words = (self.template[self.starts].astype(np.uint32)
                 | (self.lengths.astype(np.uint32) << np.uint32(LEN_SHIFT)))
        return words, self.template[self.jumps].astype(np.uint32)

    def values(self, params: dict) -> np.ndarray:
        """The buffer for the kernel: float32 operands, and the instructions' first words and
        the jump targets as ints' bits (_bits)."""
        out = self.template.copy()
        memo: dict = {}
        for i, s in self.syms:
            out[i] = float(eval_sym(s, params, memo))
        out = out.astype(np.float32)
        words, jumps = self._bits
        out.view(np.uint32)[self.starts] = words
        out.view(np.uint32)[self.jumps] = jumps
        return out

    def __len__(self) -> int:
        return len(self.template)


class _Encoder:
    def __init__(self, dim: int, material: bool, bound_memo: dict):
        self.dim = dim
        self.material = material
        self.out: list = []
        self.syms: list = []  # (index in out, Sym)
        self.bound_memo = bound_memo
        self.dims = [dim]  # the dimension of the shapes being encoded (2 below extrude/revolve)
        self.skips: list[int] = []  # where GROUP's skip targets are
        self.starts: list[int] = []  # where each instruction starts
        self.depth = {"p": 0, "d": 0, "b": 0, "m": 0, "c": 0, "r": 0, "g": 0}
        self.undivided = False  # below a node the tracer divides (bounds.divides)
        self.pre = False  # the next group is one of ORDER's (group)
        self.group_memo: dict = {}
        self.top = dict(self.depth)
        self.at = None  # the translation a translate hands to its primitive child (F_AT)
        self.rot = None  # the matrix a rotate hands to it (F_ROT)
        self.last_prim = None  # where the last instruction starts if it is a flagged primitive
        self.posted = False  # whether that instruction has its post operation (POSTS)
        self.last_pop = None  # where the last instruction is if it is a plain POP

    def emit(self, op: str, *operands) -> int:
        """Appends an instruction; returns where its opcode is."""
        self.last_prim = None
        word = float(OP[op])
        if FOLDS and self.last_pop == len(self.out) - 1:  # the POP just before: a flag
            self.out.pop()
            self.starts.pop()
            word += FLAGS["F_POP"]
        start = len(self.out)
        self.starts.append(start)
        self.last_pop = start if op == "POP" and word == OP["POP"] else None  # a plain POP
        self.out.append(word)
        for x in operands:
            self.operand(x)
        return start

    def here(self) -> int:
        """Where the next instruction starts, as a jump target (which no POP folds past)."""
        self.last_pop = None
        return len(self.out)

    def operand(self, x):
        if isinstance(x, Sym):
            self.syms.append((len(self.out), x))
            self.out.append(0.0)
        else:
            self.out.append(x)

    def primitive(self, code: str, operands: list, flagged: bool):
        """A primitive's instruction; a flagged one takes a pending translation (F_AT) and may
        take the union that follows it (combine)."""
        at, rot, self.at, self.rot = self.at, self.rot, None, None
        start = self.emit(code, *(at or ()), *(rot or ()), *operands)
        self.out[start] += FLAGS["F_AT"] * (at is not None) + FLAGS["F_ROT"] * (rot is not None)
        self.last_prim = start if flagged else None
        self.posted = False

    def post_op(self, code: str, *operands):
        """An operation on the top distance: the post operation of a flagged primitive just
        emitted (POSTS), else its instruction."""
        if self.fold(code, operands, POSTS, not self.posted):
            self.posted = True

    def combine(self, code: str, *operands):
        """A boolean of the two top distances: a union, smooth union or difference of a flagged
        primitive just emitted is that primitive's flag (FOLDED; F_SMOOTH's k after its
        operands)."""
        if self.fold(code, operands, FOLDED, True):
            self.last_prim = None

    def fold(self, code: str, operands, table: dict, free: bool) -> bool:
        """Adds `code` to the flagged primitive just emitted as its flag in `table` (its
        operands after the primitive's) where it can (`free`), else emits it; whether it did."""
        at = self.last_prim
        if not FOLDS or at is None or not free or code not in table:
            self.emit(code, *operands)
            return False
        self.out[at] += FLAGS[table[code]]
        for x in operands:
            self.operand(x)
        return True

    def grow(self, stack: str, n: int):
        self.depth[stack] += n
        if self.depth[stack] > self.top[stack]:
            self.top[stack] = self.depth[stack]
            if self.top[stack] > (2 * DEPTH if stack == "r" else DEPTH):
                raise TooDeep(stack)

    def has_bound(self, node: Node) -> bool:
        return reaches_group(node, self.bound_memo)

    # ---------------------------------------------------------------- shapes
    def node(self, n: Node, tau: bool):
        """Code leaving n's distance on the stack; `tau`: BEST holds a distance the caller
        takes the minimum with (else BEST is +inf below here)."""
        lip = None if self.undivided else divides(n)
        if lip is not None:  # below: the contract's values; then the tracer's division
            self.undivided = True
            hidden = tau and self.hide_from(n)
            self.node(n, False)
            self.unhide(hidden)
            self.undivided = False
            self.emit("TDIV", sop("div", 1.0, lip))
            return
        op, a = n.op, n.args
        row = OPS[op]
        if row.kind == PRIMITIVE:
            if row.generic:
                self.primitive(op.upper(), row.operand_list(a), True)
            else:
                code, operands = PRIMS[op]
                self.primitive(code, operands(*a), op in FLAGGED)
            self.grow("d", 1)
            return
        if op in GROUPS:
            self.group(n, tau)
            return
        if op == "union" and self.ordered(n):
            self.pair(n)
            return
        if op == "union" and any(map(self.has_bound, n.children)):
            self.emit("SAVE")
            self.grow("b", 1)
            for i, child in enumerate(n.children):
                self.node(child, True)
                if i:
                    self.combine("UNION")
                    self.grow("d", -1)
                if i < len(n.children) - 1:
                    self.emit("TMIN")
            self.emit("RESTORE")
            self.grow("b", -1)
            return
        if row.kind == COMBINATOR:
            # with a threshold, the children it passes to (bvh.passes) keep BEST, the others
            # hide it; without one, BEST is hidden below this operation
            hide = not tau and self.hide(n)
            for i, child in enumerate(n.children):
                if tau and passes(op, i):
                    self.node(child, True)
                elif subtracted(op, i) and self.has_bound(child):
                    self.emit("SAVE_NEG")  # BEST = -(the difference so far), see bvh.py
                    self.grow("b", 1)
                    self.node(child, True)
                    self.unhide(True)
                else:
                    hidden = tau and self.hide_from(child)
                    self.node(child, False)
                    self.unhide(hidden)
                if i:
                    if row.generic:
                        self.emit(op.upper(), *row.operand_list(a))
                    else:
                        self.combine(COMBINE[op], *a)
                    self.grow("d", -1)
            self.unhide(hide)
            return
        self.point_op(n, tau)

    def ordered(self, n: Node) -> bool:
        """Whether the union `n` is a pair of boxes (a node of bvh's tree) with at least
        ORDER_MIN groups below, which ORDER runs the nearer first (below that, the order
        saves less than the instruction costs)."""
        return (len(n.children) == 2 and all(c.op == "bound" for c in n.children)
                and (self.undivided or not any(map(divides, n.children)))
                and _groups(n, self.group_memo) >= ORDER_MIN)

    def pair(self, n: Node):
        """ORDER box0 box1 start1 after, child 0, child 1, UNION_RESTORE, each child GROUP_PRE
        … GROUP_END_RET: SAVE, the children in the order ORDER picks (a union's distance is the
        same in either; on a tie the material of the one run first), each followed by TMIN,
        then UNION and RESTORE (which undoes the second one's TMIN)."""
        self.grow("b", 1)
        boxes = [_box(c) for c in n.children]
        self.emit("ORDER", *boxes[0], *boxes[1], 0.0, 0.0)
        at = len(self.out) - 2
        self.skips += [at, at + 1]
        self.grow("r", 2)
        for k, child in enumerate(n.children):
            if k:
                self.out[at] = float(self.here())
            self.pre = True  # its GROUP takes the box distance ORDER computed
            self.node(child, True)
        self.grow("r", -2)
        self.out[at + 1] = float(self.here())
        self.emit("UNION_RESTORE")
        self.grow("d", -1)
        self.grow("b", -1)

    def hide(self, n: Node) -> bool:
        """Below an operation that changes distances, BEST must not be used: SAVE_INF."""
        return self.hide_from(*n.children)

    def hide_from(self, *children: Node) -> bool:
        if any(map(self.has_bound, children)):
            self.emit("SAVE_INF")
            self.grow("b", 1)
            return True
        return False

    def unhide(self, hidden: bool):
        if hidden:
            self.emit("RESTORE")
            self.grow("b", -1)

    def group(self, n: Node, tau: bool):
        """GROUP … GROUP_END; GROUP_PRE in place of GROUP for a group ORDER runs (`pre`): its
        box distance is the one ORDER computed, on ORDER's stack of them (each of ORDER's two
        groups takes its own at its start, in the order they run)."""
        pre, self.pre = self.pre, False
        if n.op == "ring_bound":
            ri, ro, y0, y1 = n.args
            flat = self.dims[-1] == 2  # a 2D ring (about the origin of the xy plane)
            if flat:
                y0, y1 = -1e30, 1e30
            shape, start, end = [ri, ro, y0, y1, float(flat)], "RING", "RING_END"
        else:
            shape, start, end = _box(n), "GROUP", "GROUP_END_RET" if pre else "GROUP_END"
        flag = float(loose(n))
        self.emit("GROUP_PRE" if pre else start, *shape, 0.0, flag)
        at = len(self.out) - 2  # the skip target, patched below
        self.skips.append(at)
        self.grow("g", 1)
        self.node(n.children[0], tau)
        self.grow("g", -1)
        self.emit(end, *shape, flag)
        self.out[at] = float(self.here())

    def prim_below(self, n: Node) -> bool:
        """Whether n's code is a flagged primitive's instruction alone, with at most a post
        operation (THROUGH; in the distance tape a material emits nothing)."""
        while n.op in THROUGH or (n.op == "material" and not self.material):
            n = n.children[0]
        return FOLDS and n.op in FLAGGED

    def point_op(self, n: Node, tau: bool):
        op, a = n.op, n.args
        child = n.children[0]
        # a translate, a rotate, or a translate of a rotate of a primitive: the primitive
        # moves its point itself (F_AT, F_ROT)
        if op == "translate" and (self.prim_below(child) or (
                child.op == "rotate" and self.prim_below(child.children[0]))):
            self.at = [*a[0], *([0.0] * (3 - len(a[0])))]
            self.node(child, tau)
            return
        if op == "rotate" and self.prim_below(child):
            self.rot = _matrix(a[0])
            self.node(child, tau)
            return
        tau = tau and passes(op, 0)
        moved = tau and op in SHIFTED and self.has_bound(child)  # BEST shifted for the child
        hide = False if tau else self.hide(n)
        pushed = True
        post = None
        row = OPS[op]
        if row.generic:
            operands = row.operand_list(a)
            self.emit(op.upper(), *operands)
            if row.post:
                post = (f"{op.upper()}_POST", *operands)
        elif op == "translate":
            self.emit("TRANSLATE", *a[0], *([0.0] * (3 - len(a[0]))))
        elif op == "rotate":
            self.emit("ROTATE", *_matrix(a[0]))
        elif op == "scale":
            self.emit("SCALE", a[0], a[0], a[0])
            post = ("MUL", a[0])
        elif op == "scale_axes":
            s = list(a[0]) + [1.0] * (3 - len(a[0]))
            smin = a[0][0]
            for x in a[0][1:]:
                smin = sop("min", smin, x)
            self.emit("SCALE", *s)
            post = ("MUL", smin)
        elif op == "repeat":
            self.emit("REPEAT", *a[0], *([0.0] * (3 - len(a[0]))))
        elif op == "repeat_limited":
            per, counts = a
            pad = 3 - len(per)
            self.emit("REPEAT_LIMITED", *per, *([0.0] * pad), *map(float, counts), *([1.0] * pad))
        elif op == "repeat_polar":
            self.emit("REPEAT_POLAR", 2 * math.pi / a[0], 1.0 if self.dims[-1] == 3 else 0.0)
        elif op == "revolve":
            self.emit("REVOLVE", a[0])
        else:
            pushed = False
            if op == "round":
                post = ("SUB", a[0])
            elif op == "onion":
                post = ("ONION", a[0])
            elif op == "extrude":
                post = ("EXTRUDE", a[0])
            elif op != "material":
                raise KeyError(op)
        if pushed:
            self.grow("p", 1)
        if op == "material" and self.material:
            color, spec, shin = a
            self.texture(color)
            self.emit("MATERIAL", spec, shin)
            self.grow("c", -1)
            self.grow("m", 1)
        self.dims.append((5 - self.dims[-1]) if row.out_dim else self.dims[-1])
        if moved:
            how, v = shift(op, a)
            self.emit("SAVE_ADD" if how == "add" else "SAVE_MUL", v)
            self.grow("b", 1)
        self.node(child, tau)
        self.unhide(moved)
        self.dims.pop()
        if post:
            self.post_op(*post)
        if op == "material" and self.material:
            self.emit("MATERIAL_POP")
            self.grow("m", -1)
        if pushed:
            self.emit("POP")
            self.grow("p", -1)
        self.unhide(hide)

    def uniform(self, chain):
        """The material tape of a scene with one material everywhere (_one_material): the
        chain's materials at the scene's point, and one distance (0, a plane with no normal)
        that takes the innermost; the tracer's 3D caller reads only the colour (a 2D render
        reads the distance too, so 2D scenes keep the whole tape)."""
        for n in chain:
            color, spec, shin = n.args
            self.texture(color)
            self.emit("MATERIAL", spec, shin)
            self.grow("c", -1)
            self.grow("m", 1)
        self.emit("PLANE", 0.0, 0.0, 0.0, 0.0)
        self.grow("d", 1)
        for _ in chain:
            self.emit("MATERIAL_POP")
            self.grow("m", -1)

    # ---------------------------------------------------------------- textures
    def texture(self, n: Node):
        """Code pushing the texture's colour at the current point."""
        op, a = n.op, n.args
        if op == "rgb":
            self.emit("RGB", *a)
            self.grow("c", 1)
            return
        self.texture(n.children[0])
        self.texture(n.children[1])
        if op == "checker":
            self.emit("CHECKER", a[0])
        elif op == "stripes":
            self.emit("STRIPES", float(a[0]), a[1])
        elif op == "waves":
            self.emit("WAVES", sop("div", 2.0 * math.pi, a[0]))
        else:
            self.emit("NOISE", a[0])
        self.grow("c", -1)


def _one_material(root: Node):
    """The materials wrapped around the whole scene (outermost first), when no other material
    lies below them: the material is then the innermost one's at every point (or the default,
    with none), whatever shape is nearest; else None."""
    chain, n = [], root
    while n.op == "material":
        chain.append(n)
        n = n.children[0]
    return None if any(m.op == "material" for m in reachable(n)) else chain


def _matrix(m) -> list:
    """A rotate's matrix as ROTATE takes it: 3×3 row-major (a 2D one about z)."""
    m = list(m)
    return [m[0], m[1], 0.0, m[2], m[3], 0.0, 0.0, 0.0, 1.0] if len(m) == 4 else m


def _groups(n: Node, memo: dict) -> int:
    """The `bound` groups in the tree of `n` (iteratively: scenes nest deeply)."""
    stack, order = [n], []
    while stack:
        m = stack.pop()
        if id(m) in memo:
            continue
        order.append(m)
        stack.extend(c for c in m.children if id(c) not in memo)
    for m in reversed(order):
        if id(m) not in memo:
            memo[id(m)] = (m.op == "bound") + sum(memo.get(id(c), 0) for c in m.children)
    return memo[id(n)]


def _box(n: Node) -> list:
    """A `bound` node's box as the interpreter takes it: centre and half extents (a 2D one
    infinitely deep in z, whose distance is the rectangle's)."""
    lo, hi = n.args
    centre = [(x + y) / 2 for x, y in zip(lo, hi)]
    half = [(y - x) / 2 for x, y in zip(lo, hi)]
    if len(lo) == 2:
        centre, half = centre + [0.0], half + [1e30]
    return centre + half


def encode(root: Node, dim: int) -> Tape:
    """The tape of a scene; raises TooDeep when its stacks would not fit the interpreter."""
    body: list = [0.0, 0.0]
    syms: list = []
    memo: dict = {}
    starts, lengths, jumps = [], [], []
    for k, material in enumerate((False, True)):
        e = _Encoder(dim, material, memo)
        chain = _one_material(root) if material and dim == 3 else None
        if chain is None:
            e.node(root, False)
        else:  # the same material everywhere: its colour, without the shapes' distances
            e.uniform(chain)
        e.emit("END")
        off = len(body)
        body[k] = float(off)
        for at in e.skips:  # skip targets are relative to their own tape until here
            e.out[at] += off
        jumps.extend(at + off for at in e.skips)
        syms.extend((i + off, x) for i, x in e.syms)
        starts.extend(i + off for i in e.starts)
        lengths.extend(np.diff([*e.starts, len(e.out)]).tolist())
        body.extend(e.out)
    if max(lengths) > MAX_LEN:
        raise TooLong(f"an instruction of {max(lengths)} words, longer than the tape "
                      f"interpreter's {MAX_LEN}")
    return Tape(np.array(body, dtype=np.float64), tuple(syms), dim,
                np.array(starts, dtype=np.int64), np.array(lengths, dtype=np.int32),
                np.array(jumps, dtype=np.int64))
