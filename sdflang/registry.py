"""The one registry of IR ops: every layer reads what it needs of an op from its record here.

An IR node (`ir.Node`) names its op; `OPS[name]` says, for that op:

  kind       PRIMITIVE (a distance at a point), COMBINATOR (a left fold over the children's
             distances), POINT (the child is evaluated at a moved point, its distance then
             optionally finished by `post`), GROUP (bvh's boxes), MATERIAL (a material node)
  dims       primitives: the dimension of the shape (one of 2, 3); other kinds: the
             dimensions of the children they accept
  numpy      the oracle's formula (float64, a whole batch at once):
               PRIMITIVE   numpy(env, p, *args) -> d            (p: (N, dim))
               COMBINATOR  numpy(env, a, b, *args) -> (d, h)    (h: the weight of a's material)
               POINT       numpy(env, p, *args) -> (q, post)    (post(d) -> d, or None)
             `env.s(x)` / `env.v(xs)` give the float64 value of a scalar / vector argument
             (an argument may be a param-dependent `Sym`); the formulas compute the contract's
             values: where the tracer steps, a node of factor L > 1 is divided by L around
             it, by the oracle and both engines alike (bounds.divides), never inside a formula
  kernel     the OpenCL C function, one ABI for the compiled engine and the tape (below); ""
             for the core ops, which codegen.py and tape.py emit by hand
  operands   IR args -> the list of scalars (floats or Syms) the kernel takes after the point
             (or after a, b): what both engines pass, literals or U slots in the compiled
             engine, the tape's operands; derived constants (a sine, 1/h) are computed here
             once on the host (with `values.sop`, so that they stay symbolic for params)
  arity      len(operands(...)): the tape's operand count (tape_run.cl's dispatch is generated)
  box        the bounding-box rule, on compile-time args only (bounds.py calls it when no arg
             is a Sym):
               PRIMITIVE   box(*args) -> (lo, hi) or None (unbounded)
               COMBINATOR  box(args, boxes, infos) -> (lo, hi) or None
               POINT       box(args, child_box, child_info) -> (lo, hi) or None
  exact      "exact" (signed Euclidean distance), "bound" (1-Lipschitz, |f| <= distance) or
             "field" (|f| <= L * distance, L the node's Lipschitz factor)
  lipschitz  (args, child factors) -> the node's factor (a float or a Sym); None: 1 for a
             primitive, the largest child factor for the other kinds
  material   COMBINATOR only: "nearer" (the child with the smaller distance; a tie takes a),
             "farther" (the larger; a tie takes a), "blend" (mixed by the weight h the kernel
             writes: b + (a - b) * h) or "first" (a's always)
  passes     bvh: "same" (a POINT op whose distance is its child's, unchanged) or "monotone"
             (non-decreasing in the child's distance); "" where a threshold must not pass
  out_dim    POINT ops that change dimension (extrude 2 -> 3, slice 3 -> 2): the result's
             dimension (the child's is the other one)
  above      POINT ops: outside its box the result is never nearer than the box where the
             child's is not (bounds.Info.above)
  doc        a note for the reader of the row (its call, a form); no layer reads it

The generic C ABI (ops with a `kernel`):

  PRIMITIVE, 3D   VT kernel(VT x, VT y, VT z, float o0, ..., float oN)
  PRIMITIVE, 2D   VT kernel(VT x, VT y, float o0, ..., float oN)
  COMBINATOR      VT kernel(VT a, VT b, float o0, ..., float oN[, VT *h])
                  (h only for "blend")
  POINT           void kernel(VT *x, VT *y, VT *z, VT *w, float o0, ..., float oN)
                  moves the point in place (z is 0 for a 2D shape and is ignored) and may
                  write w, a value the post function gets (0 before the call)
  POINT post      VT post(VT d, VT w, float o0, ..., float oN)
                  finishes the child's distance d

Every kernel computes the contract's value; where the tracer steps, a node of factor L > 1 is
divided by L around the node (bounds.divides), never inside a kernel.

A new primitive is one `Op` row (in the `sdflang/library/` module of its family, with its
`spec.Entry`), one C function in that family's `kernels/*.cl` file and one numpy function:
checking, both engines, bounds, the conformance tests and the docs read the row.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

PRIMITIVE, COMBINATOR, POINT, GROUP, MATERIAL = "primitive", "combinator", "point", "group", \
    "material"
KINDS = (PRIMITIVE, COMBINATOR, POINT, GROUP, MATERIAL)
MATERIAL_RULES = ("nearer", "farther", "blend", "first")


@dataclass(frozen=True)
class Op:
    name: str
    kind: str
    dims: tuple = (2, 3)
    numpy: Callable | None = None
    kernel: str = ""
    operands: Callable | None = None
    arity: int = 0
    box: Callable | None = None
    exact: str = "exact"
    lipschitz: Callable | None = None
    material: str = ""
    post: str = ""
    passes: str = ""
    out_dim: int | None = None
    above: bool = False
    doc: str = ""

    def __post_init__(self):
        assert self.kind in KINDS, self.kind
        assert self.exact in ("exact", "bound", "field"), self.exact
        assert self.kind != COMBINATOR or self.material in MATERIAL_RULES, self.name
        assert not self.kernel or self.operands is not None or self.arity == 0, self.name

    @property
    def generic(self) -> bool:
        """Whether both engines emit it from the row (the C ABI above) rather than by hand."""
        return bool(self.kernel)

    def operand_list(self, args: tuple) -> list:
        return list(self.operands(*args)) if self.operands is not None else []
