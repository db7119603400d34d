"""The AST (ast.py) as JSON, for the cache of parsed files (reader.py): a format that can only
ever be read back into the AST's own classes — reading an entry runs nothing, whatever the
file holds.

A node is a list: its class's index in CLASSES, then its fields in declaration order; a tuple
(of nodes) is a list that starts with -1; a span is [start, end, line, column] in the source
being read (the one the entry was made for); strings, numbers, booleans and null are
themselves. Decoding checks every field against the annotation of the class (a node, a tuple,
a string, a number, a boolean, or absent where the annotation allows) and raises ValueError on
anything else.
"""
from __future__ import annotations

import dataclasses
import json

from ..diagnostics import Source, Span
from .. import gcpause
from . import ast

CLASSES = tuple(sorted((c for c in vars(ast).values() if isinstance(c, type)
                        and issubclass(c, ast.Node) and c is not ast.Node),
                       key=lambda c: c.__name__))
_INDEX = {c: i for i, c in enumerate(CLASSES)}
_TUPLE = -1

# annotation -> (the kind of value, whether None is allowed)
_KINDS = {"Node": ("node", False), "Node | None": ("node", True), "tuple": ("tuple", False),
          "tuple | None": ("tuple", True), "str": ("str", False), "str | None": ("str", True),
          "float": ("float", False), "bool": ("bool", False), "Span | None": ("span", True)}


def _kind(cls, f) -> tuple[str, str, bool]:
    if f.type not in _KINDS:
        raise TypeError(f"astcode has no form for {cls.__name__}.{f.name}: {f.type}")
    return (f.name, *_KINDS[f.type])


# per class: [(field name, kind, None allowed)]
_FIELDS = [[_kind(c, f) for f in dataclasses.fields(c)] for c in CLASSES]


def encode(prog: ast.Program) -> bytes:
    """The program as JSON bytes (RecursionError for a tree nested beyond Python's stack)."""
    return json.dumps(_enc(prog), separators=(",", ":"), ensure_ascii=False,
                      check_circular=False).encode("utf-8", "surrogatepass")


def _enc(v):
    if isinstance(v, ast.Node):
        return [_INDEX[type(v)], *(_enc(getattr(v, name)) for name, _, _ in
                                   _FIELDS[_INDEX[type(v)]])]
    if isinstance(v, tuple):  # of nodes (and tuples of them)
        if not all(isinstance(x, (ast.Node, tuple)) for x in v):
            raise TypeError("a tuple of something else than nodes")
        return [_TUPLE, *(_enc(x) for x in v)]
    if isinstance(v, Span):
        return [v.start, v.end, v.line, v.col]
    if v is None or isinstance(v, (str, bool, float)):
        return v
    raise TypeError(f"not an AST value: {type(v).__name__}")


def decode(data: bytes, source: Source) -> ast.Program:
    """The program `encode` made, its spans in `source`; ValueError if `data` is anything
    else (RecursionError if nested beyond Python's stack)."""
    tree = json.loads(data.decode("utf-8", "surrogatepass"))
    try:
        with gcpause.paused():  # a tree of new objects, none of them garbage
            prog = _Decoder(source).node(tree)
    except (TypeError, IndexError, KeyError) as e:
        raise ValueError(f"not an entry: {e}") from None
    if type(prog) is not ast.Program:
        raise ValueError("not a program")
    return prog


class _Decoder:
    """One entry's decoding: per class, one converter per field (checking its kind)."""

    def __init__(self, source: Source):
        self.source = source
        self.length = len(source.text)
        kinds = {"node": self.node, "tuple": self.items, "span": self.span,
                 "float": _number, "str": _of(str), "bool": _of(bool)}
        self.plans = [(c, tuple(name for name, _, _ in fields),
                       tuple(kinds[k] if not opt else _optional(kinds[k])
                             for _, k, opt in fields))
                      for c, fields in zip(CLASSES, _FIELDS)]

    def node(self, v):
        if type(v) is not list or type(v[0]) is not int or v[0] < 0:
            raise ValueError("not a node")
        cls, names, convs = self.plans[v[0]]
        if len(v) != len(names) + 1:
            raise ValueError("wrong number of fields")
        obj = object.__new__(cls)  # frozen: the fields are set as dataclasses' own __init__
        obj.__dict__.update(zip(names, [f(x) for f, x in zip(convs, v[1:])]))  # would
        return obj

    def items(self, v) -> tuple:
        if type(v) is not list or v[0] != _TUPLE or type(v[0]) is not int:
            raise ValueError("not a tuple")
        node, items = self.node, self.items
        return tuple([items(x) if x[0] == _TUPLE else node(x) for x in v[1:]])

    def span(self, v) -> Span:
        start, end, line, col = v
        if not (type(start) is int and type(end) is int and type(line) is int
                and type(col) is int and 0 <= start <= end <= self.length
                and line >= 1 and col >= 1):
            raise ValueError("not a span of the source")
        s = object.__new__(Span)
        s.__dict__.update(source=self.source, start=start, end=end, line=line, col=col)
        return s


def _number(x):
    if type(x) is not float and type(x) is not int:
        raise ValueError("not a number")
    return float(x)


def _of(kind: type):
    def check(x):
        if type(x) is not kind:
            raise ValueError(f"not a {kind.__name__}")
        return x
    return check


def _optional(conv):
    def maybe(x):
        return None if x is None else conv(x)
    return maybe
