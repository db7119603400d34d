"""Compile-time values of the elaborator, and arithmetic on numbers and vectors.

A number or vector is a `Num` whose components are floats (known now) or `ir.Sym` (depending
on a param, computed at run time). Every operation folds when its inputs are known, and a folded
result that is not finite is a `Fault` (the elaborator reports it at the expression's span).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .ir import SCALAR_OPS, Node, Sym


class Fault(Exception):
    """An error in a value operation; the elaborator attaches the span. `kind` names the
    diagnostic class ("ArithmeticErr", "TypeErr", ...)."""

    def __init__(self, kind: str, message: str, help: str | None = None):
        super().__init__(message)
        self.kind, self.message, self.help = kind, message, help


# --------------------------------------------------------------------------- value classes
@dataclass(frozen=True)
class Num:
    c: tuple  # 1 component: a number; 2 or 3: a vector

    @property
    def dim(self) -> int:
        return len(self.c)

    @property
    def const(self) -> bool:
        for x in self.c:  # a loop, not any() over a generator: this is asked very often
            if isinstance(x, Sym):
                return False
        return True

    def params(self) -> set[str]:
        out: set[str] = set()
        for x in self.c:
            if isinstance(x, Sym):
                out |= x.params()
        return out


@dataclass(frozen=True)
class BoolV:
    v: object  # bool, or a Sym worth 1.0 / 0.0


@dataclass(frozen=True)
class ListV:
    items: tuple


@dataclass(frozen=True)
class ShapeV:
    node: Node
    dim: int  # 2 or 3


@dataclass(frozen=True)
class EnumV:
    word: str


@dataclass(frozen=True)
class TextureV:
    node: Node  # a colour node (ops rgb, checker, stripes, noise)


@dataclass(frozen=True)
class ModifierV:
    """A built-in modifier with its arguments bound, waiting for its child."""

    entry: object
    args: dict
    span: object
    spans: dict
    positional: tuple = ()  # the parameters given by position, in order
    named: tuple = ()  # the parameters given by name


@dataclass(frozen=True)
class OperatorV:
    """A boolean operator with its arguments bound, waiting for its children."""

    entry: object
    args: dict
    span: object


@dataclass(frozen=True)
class MaterialV:
    color: Node  # a colour node
    specular: object  # float or Sym
    shininess: object


@dataclass(frozen=True)
class ChainV:
    """Modifiers composed by juxtaposition (`translate(…) rotate(…)`), applied right to left."""

    items: tuple


APPLICABLE = (ModifierV, OperatorV, MaterialV, ChainV)


def describe(v) -> str:
    """A value's type, as diagnostics name it."""
    if isinstance(v, Num):
        return "a number" if v.dim == 1 else f"a vec{v.dim}"
    if isinstance(v, BoolV):
        return "a bool"
    if isinstance(v, ListV):
        return "a list"
    if isinstance(v, ShapeV):
        return f"a {v.dim}D shape"
    if isinstance(v, EnumV):
        return f"the word `{v.word}`"
    if isinstance(v, TextureV):
        return "a texture"
    if isinstance(v, MaterialV):
        return "a material"
    if isinstance(v, OperatorV):
        return f"the operator `{v.entry.name}`"
    if isinstance(v, (ModifierV, ChainV)):
        return "a modifier"
    return "a value"


# --------------------------------------------------------------------------- scalar arithmetic
def sop(op: str, *args):
    """Apply a scalar op to floats or Syms: folded when every argument is a float."""
    for a in args:
        if isinstance(a, Sym):
            break
    else:
        try:
            r = SCALAR_OPS[op][0](*args)
        except ZeroDivisionError:
            raise Fault("ArithmeticErr", "division by zero") from None
        except (ValueError, OverflowError):
            raise Fault("ArithmeticErr", f"`{op}` of {', '.join(f'{a:g}' for a in args)} "
                        "is not a finite number") from None
        r = float(r)
        if not math.isfinite(r):
            raise Fault("ArithmeticErr", "the result is not a finite number")
        return r
    # light algebraic simplification keeps run-time expressions small
    if op == "add":
        a, b = args
        if a == 0.0 and not isinstance(a, Sym):
            return b
        if b == 0.0 and not isinstance(b, Sym):
            return a
    if op == "mul":
        a, b = args
        if not isinstance(a, Sym) and a == 1.0:
            return b
        if not isinstance(b, Sym) and b == 1.0:
            return a
    if op == "sub":
        a, b = args
        if not isinstance(b, Sym) and b == 0.0:
            return a
    return Sym(op, tuple(args))


def _broadcast(a: Num, b: Num, what: str) -> tuple[tuple, tuple]:
    if a.dim == b.dim:
        return a.c, b.c
    if a.dim == 1:
        return a.c * b.dim, b.c
    if b.dim == 1:
        return a.c, b.c * a.dim
    raise Fault("TypeErr", f"{what} needs vectors of the same size, not {describe(a)} and "
                f"{describe(b)}")


def elementwise(op: str, *nums: Num, what: str | None = None) -> Num:
    """Apply a scalar op component-wise with scalar broadcast."""
    if len(nums) == 2 and len(nums[0].c) == 1 and len(nums[1].c) == 1:  # the common case
        return Num((sop(op, nums[0].c[0], nums[1].c[0]),))
    if len(nums) == 1:
        return Num(tuple([sop(op, x) for x in nums[0].c]))
    what = what or f"`{op}`"
    n = max(x.dim for x in nums)
    comps = []
    for x in nums:
        if x.dim not in (1, n):
            raise Fault("TypeErr", f"{what} needs vectors of the same size, not "
                        f"{' and '.join(describe(y) for y in nums)}")
        comps.append(x.c * n if x.dim == 1 else x.c)
    return Num(tuple(sop(op, *col) for col in zip(*comps)))


def dot(a: Num, b: Num) -> object:
    if a.dim != b.dim:
        raise Fault("TypeErr", f"`dot` needs vectors of the same size, not {describe(a)} and "
                    f"{describe(b)}")
    total = 0.0
    for x, y in zip(a.c, b.c):
        total = sop("add", total, sop("mul", x, y))
    return total


def length(a: Num) -> object:
    if a.dim == 1:
        return sop("abs", a.c[0])
    return sop("sqrt", dot(a, a))


def normalize(a: Num) -> Num:
    n = length(a)
    if not isinstance(n, Sym) and n == 0.0:
        raise Fault("ArithmeticErr", "`normalize` of a zero vector")
    return Num(tuple(sop("div", x, n) for x in a.c))


def cross(a: Num, b: Num) -> Num:
    if a.dim != 3 or b.dim != 3:
        raise Fault("TypeErr", f"`cross` needs two vec3, not {describe(a)} and {describe(b)}")
    ax, ay, az = a.c
    bx, by, bz = b.c

    def m(x, y):
        return sop("mul", x, y)
    return Num((sop("sub", m(ay, bz), m(az, by)), sop("sub", m(az, bx), m(ax, bz)),
                sop("sub", m(ax, by), m(ay, bx))))


def mix(a: Num, b: Num, t: Num) -> Num:
    """a + (b - a)*t, component-wise (the contract's formula, not OpenCL's mix())."""
    return elementwise("add", a, elementwise("mul", elementwise("sub", b, a), t), what="`mix`")


def clamp(x: Num, lo: Num, hi: Num) -> Num:
    return elementwise("min", elementwise("max", x, lo, what="`clamp`"), hi, what="`clamp`")


def scale_num(a: Num, k) -> Num:
    return Num(tuple(sop("mul", x, k) for x in a.c))


DEG = math.pi / 180.0

UNARY = ("sin", "cos", "tan", "asin", "acos", "atan", "sqrt", "abs", "sign", "floor", "ceil",
         "fract", "round", "exp", "log")
BINARY = ("atan2", "min", "max", "pow")


def call_function(name: str, args: list[Num]) -> Num:
    """The built-in math function `name` on already type-checked numeric arguments."""
    if name in UNARY:
        return elementwise(name, args[0])
    if name in BINARY:
        return elementwise(name, *args)
    if name == "clamp":
        return clamp(*args)
    if name == "mix":
        return mix(*args)
    if name == "length":
        return Num((length(args[0]),))
    if name == "normalize":
        return normalize(args[0])
    if name == "dot":
        return Num((dot(*args),))
    if name == "cross":
        return cross(*args)
    if name == "radians":
        return scale_num(args[0], DEG)
    if name == "degrees":
        return scale_num(args[0], 1.0 / DEG)
    raise KeyError(name)
