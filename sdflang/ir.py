"""The elaborated IR: a distance tree over points, and the scalar expressions of params.

`Node(op, args, children)`: `op` names a spec entry or an IR-only operation (see OPS), `args` are
numbers, tuples or `Sym` scalars (param-dependent values), `children` are Nodes. Nodes are made
through an `Interner`, so structurally equal sub-scenes are one object (hash-consing): back ends
memoise on identity and emit a repeated sub-scene once.

`Sym(op, args)`: a run-time scalar that depends on params, e.g. `Sym("mul", (2.0, Sym("param",
("r", 0))))`. Constants are plain floats; arithmetic on them is folded at compile time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np


@dataclass(frozen=True, eq=False, slots=True, weakref_slot=True)
class Node:
    op: str
    args: tuple
    children: tuple

    def __repr__(self) -> str:
        inner = ", ".join([*map(repr, self.args), *map(repr, self.children)])
        return f"{self.op}({inner})"


class Interner:
    """Makes Nodes, returning the existing one for a structurally equal request."""

    def __init__(self):
        self._table: dict = {}
        self.spans: dict = {}  # Node -> the source span of the call that first made it
        # run-time checks the lowering found (builtins.RuntimeCheck: a deformation's rate that
        # depends on a param, checked against its shape's box when the params are set)
        self.checks: list = []

    def spanned(self, node: Node, span) -> Node:
        """`node`, noted as made by the call at `span` (the first such call is kept)."""
        if span is not None:
            self.spans.setdefault(node, span)
        return node

    def __len__(self) -> int:
        return len(self._table)

    def node(self, op: str, args: tuple = (), children: tuple = ()) -> Node:
        key = (op, args, tuple(map(id, children)))
        found = self._table.get(key)
        if found is None:
            found = Node(op, args, tuple(children))
            self._table[key] = found
        return found


@dataclass(frozen=True)
class Sym:
    """A scalar that depends on params; args are floats or Syms. Its hash is computed once (a
    Sym is a tree: hashing it anew at every dict lookup walked the whole tree each time)."""

    op: str
    args: tuple
    _hash: int = field(default=0, init=False, repr=False, compare=False)
    made: ClassVar[int] = 0  # Syms made in this process: the elaborator's budget counts them

    def __post_init__(self):
        object.__setattr__(self, "_hash", hash((self.op, self.args)))
        Sym.made += 1

    def __hash__(self) -> int:
        return self._hash

    def params(self) -> set[str]:
        out: set[str] = set()
        stack = [self]
        while stack:
            s = stack.pop()
            if s.op == "param":
                out.add(s.args[0])
            else:
                stack.extend(a for a in s.args if isinstance(a, Sym))
        return out


def _round(x):
    return math.floor(x + 0.5)


def _sign(x):
    return float((x > 0) - (x < 0))


def _fmod(x, c):
    return x - c * math.floor(x / c)


# Scalar operations: name -> (compile-time fold on floats, numpy on float64 arrays).
SCALAR_OPS: dict[str, tuple] = {
    "add": (lambda a, b: a + b, np.add),
    "sub": (lambda a, b: a - b, np.subtract),
    "mul": (lambda a, b: a * b, np.multiply),
    "div": (lambda a, b: a / b, np.divide),
    "mod": (_fmod, lambda a, c: a - c * np.floor(a / c)),
    "neg": (lambda a: -a, np.negative),
    "sin": (math.sin, np.sin), "cos": (math.cos, np.cos), "tan": (math.tan, np.tan),
    "asin": (math.asin, np.arcsin), "acos": (math.acos, np.arccos), "atan": (math.atan, np.arctan),
    "atan2": (math.atan2, np.arctan2), "sqrt": (math.sqrt, np.sqrt), "abs": (abs, np.abs),
    "sign": (_sign, np.sign), "floor": (math.floor, np.floor), "ceil": (math.ceil, np.ceil),
    "fract": (lambda x: x - math.floor(x), lambda x: x - np.floor(x)),
    "round": (_round, lambda x: np.floor(x + 0.5)),
    "min": (min, np.minimum), "max": (max, np.maximum),
    "pow": (math.pow, np.power), "exp": (math.exp, np.exp), "log": (math.log, np.log),
    "lt": (lambda a, b: float(a < b), lambda a, b: (a < b).astype(np.float64)),
    "le": (lambda a, b: float(a <= b), lambda a, b: (a <= b).astype(np.float64)),
    "gt": (lambda a, b: float(a > b), lambda a, b: (a > b).astype(np.float64)),
    "ge": (lambda a, b: float(a >= b), lambda a, b: (a >= b).astype(np.float64)),
    "eq": (lambda a, b: float(a == b), lambda a, b: (a == b).astype(np.float64)),
    "ne": (lambda a, b: float(a != b), lambda a, b: (a != b).astype(np.float64)),
    "and": (lambda a, b: float(bool(a) and bool(b)), lambda a, b: ((a != 0) & (b != 0)) * 1.0),
    "or": (lambda a, b: float(bool(a) or bool(b)), lambda a, b: ((a != 0) | (b != 0)) * 1.0),
    "not": (lambda a: float(not a), lambda a: (a == 0) * 1.0),
    "select": (lambda c, a, b: a if c else b, lambda c, a, b: np.where(c != 0, a, b)),
}


def eval_sym(x, params: dict[str, np.ndarray], memo: dict | None = None):
    """The value of a float or Sym given param values (name -> float64 array of components)."""
    if not isinstance(x, Sym):
        return np.float64(x)
    if memo is not None and x in memo:
        return memo[x]
    if x.op == "param":
        name, comp = x.args
        value = np.float64(params[name][comp])
    else:
        fn = SCALAR_OPS[x.op][1]
        with np.errstate(all="ignore"):
            value = np.float64(fn(*(eval_sym(a, params, memo) for a in x.args)))
    if memo is not None:
        memo[x] = value
    return value


def reachable(root: Node, args: bool = False):
    """The distinct nodes reachable from root through children (with `args`, through Node
    arguments too: a material's texture), each once however often it is shared."""
    seen = set()
    stack = [root]
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        yield n
        stack.extend(n.children)
        if args:
            stack.extend(a for a in n.args if isinstance(a, Node))


def node_count(root: Node) -> int:
    """Distinct nodes reachable from root."""
    return sum(1 for _ in reachable(root, args=True))


def bare(node: Node) -> Node:
    """The node below any materials (a material leaves distances as they are)."""
    while node.op == "material":
        node = node.children[0]
    return node


def regular_polygon_unit(n: int) -> list[tuple[float, float]]:
    """The vertices of `regular_polygon(n, 1)`: (-sin(k*tau/n), cos(k*tau/n)), the first at
    (0, 1); every back end scales these by r."""
    k = np.arange(n) * (2 * math.pi / n)
    return [(float(-np.sin(x)), float(np.cos(x))) for x in k]
