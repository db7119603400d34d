"""AST -> source text: a pretty-printer whose output re-parses to an equal AST.

`to_text(program)` writes one statement per line, blocks indented by two spaces, and only the
parentheses the grammar's precedence needs (grammar/sdf.lark, lowest first: `?:`, `||`, `&&`,
comparisons (non-associative), `+ -`, `* / %`, unary `- !`, application by juxtaposition, then
postfix call, member and index). Numbers are printed in the shortest form that reads back as the same
float. An AST that no source text parses to (say an application item after the first that is a
vector, which the grammar would read as a call) raises ValueError rather than printing text that
means something else.

The rules are the methods of `Printer`; `stmt` (a statement on lines of its own) and `block` are
where a subclass adds what the AST does not hold (format.py: the comments). The nodes are visited
in source order, each block once, as they are printed.
"""
from __future__ import annotations

import math

from . import ast

INDENT = "  "

# precedence levels, lowest first; an operand printed where a level is needed gets parentheses
# when its own level is lower
EXPR, COND, OR, AND, CMP, SUM, PRODUCT, UNARY, APPLY, POSTFIX = range(10)

_BINARY = {  # op -> (level, level of the left operand, level of the right operand)
    "||": (OR, OR, AND), "&&": (AND, AND, CMP),
    "+": (SUM, SUM, PRODUCT), "-": (SUM, SUM, PRODUCT),
    "*": (PRODUCT, PRODUCT, UNARY), "/": (PRODUCT, PRODUCT, UNARY), "%": (PRODUCT, PRODUCT, UNARY),
    **{op: (CMP, SUM, SUM) for op in ("<", "<=", ">", ">=", "==", "!=")},
}


def to_text(program: ast.Program) -> str:
    """The source text of `program`: parsing it gives an AST equal to `program`."""
    return Printer().program(program)


def number_text(value: float) -> str:
    """The shortest spelling of a non-negative number that the lexer reads back as `value`."""
    if math.isnan(value) or value < 0 or (value == 0 and math.copysign(1, value) < 0):
        raise ValueError(f"no number literal has the value {value!r}")
    if math.isinf(value):
        return "1e999"
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def _level(e: ast.Node) -> int:
    if isinstance(e, ast.BlockApp):
        return EXPR
    if isinstance(e, ast.Cond):
        return COND
    if isinstance(e, ast.Binary):
        return _BINARY[e.op][0]
    if isinstance(e, ast.Unary):
        return UNARY
    if isinstance(e, ast.Application):
        return APPLY
    return POSTFIX


def _is_tail(e: ast.Node) -> bool:
    """Whether `e` prints as a `tail` of the grammar: an atom, then calls and members (an
    application item after the first, which may not start with a parenthesis)."""
    while isinstance(e, (ast.Call, ast.Member, ast.Index)):
        e = e.func if isinstance(e, ast.Call) else e.obj
    return isinstance(e, (ast.Number, ast.Bool, ast.Name))


class Printer:
    """Source text of an AST, by the rules above: `program(prog)` is the text of a Program."""

    def program(self, prog: ast.Program) -> str:
        return "".join(self.stmt(s, 0) for s in prog.stmts)

    # -------------------------------------------------------------------------- statements
    def block(self, stmts: tuple, ind: int) -> str:
        if not stmts:
            return "{}"
        return "{\n" + "".join(self.stmt(s, ind + 1) for s in stmts) + INDENT * ind + "}"

    def stmt(self, s: ast.Node, ind: int) -> str:
        return INDENT * ind + self._stmt_body(s, ind) + "\n"

    def _stmt_body(self, s: ast.Node, ind: int) -> str:
        if isinstance(s, ast.Let):
            return f"let {s.name} = {self._expr(s.value, EXPR, ind)};"
        if isinstance(s, ast.Param):
            text = f"param {s.name} = {self._expr(s.value, EXPR, ind)}"
            if (s.lo is None) != (s.hi is None):
                raise ValueError("a param range needs both bounds")
            if s.lo is not None:
                text += f" in {self._expr(s.lo, EXPR, ind)} .. {self._expr(s.hi, EXPR, ind)}"
            return text + ";"
        if isinstance(s, ast.Def):
            head = f"def {s.name}({', '.join(self._decl(d, ind) for d in s.params)})"
            if (s.body is None) == (s.block is None):
                raise ValueError("a def has either an expression body or a block")
            if s.block is not None:
                return f"{head} {self.block(s.block, ind)}"
            return f"{head} = {self._expr(s.body, EXPR, ind)};"
        if isinstance(s, ast.For):
            bare = s.braced and isinstance(s.iterable, ast.Name)  # `for p in pts { … }`
            head = self._for_head(s.var, s.iterable, ind, bare)
            if s.braced:
                return f"{head} {self.block(s.body, ind)}"
            if len(s.body) != 1:
                raise ValueError("an unbraced for loop has exactly one statement")
            return f"{head} {self._stmt_body(s.body[0], ind)}"
        if isinstance(s, ast.If):
            # the condition is an `or_expr`: a `?:` or a block application is parenthesised
            text = f"if {self._expr(s.test, OR, ind)} {self.block(s.then, ind)}"
            if s.other is None:
                return text
            if len(s.other) == 1 and isinstance(s.other[0], ast.If):
                return f"{text} else {self._stmt_body(s.other[0], ind)}"
            return f"{text} else {self.block(s.other, ind)}"
        if isinstance(s, ast.Import):
            if '"' in s.path or "\n" in s.path:
                raise ValueError("an import path cannot contain a quote or a newline: "
                                 f"{s.path!r}")
            return f'import "{s.path}";'
        if isinstance(s, ast.ExprStmt):
            text = self._expr(s.expr, EXPR, ind)
            return text if isinstance(s.expr, ast.BlockApp) else text + ";"
        raise ValueError(f"not a statement: {type(s).__name__}")

    def _for_head(self, var: str, it: ast.Node, ind: int, bare: bool = False) -> str:
        """`for var in it`, or `for (var in it)` where the iterable is not a call of a name or a
        list literal (`bare`: a name, before a block)."""
        if bare or isinstance(it, ast.ListLit) or (isinstance(it, ast.Call)
                                                   and isinstance(it.func, ast.Name)):
            return f"for {var} in {self._expr(it, EXPR, ind)}"
        return f"for ({var} in {self._expr(it, EXPR, ind)})"

    def _decl(self, d: ast.Decl, ind: int) -> str:
        return d.name if d.default is None else f"{d.name} = {self._expr(d.default, EXPR, ind)}"

    # ------------------------------------------------------------------------- expressions
    def _expr(self, e: ast.Node, need: int, ind: int) -> str:
        """`e` printed where the grammar expects level `need`: parenthesised when it binds
        looser."""
        text = self._bare(e, ind)
        return f"({text})" if _level(e) < need else text

    def _items(self, items: tuple, ind: int) -> str:
        if not items:
            raise ValueError("an application has at least one item")
        for item in items[1:]:
            if not _is_tail(item):
                raise ValueError("an application item after the first must not start with `(` "
                                 f"or `[`: no source text gives {type(item).__name__} there")
        return " ".join(self._expr(x, POSTFIX, ind) for x in items)

    def _args(self, args: tuple, ind: int) -> str:
        return ", ".join(self._expr(a.value, EXPR, ind) if a.name is None
                         else f"{a.name} = {self._expr(a.value, EXPR, ind)}" for a in args)

    def _list_item(self, x: ast.Node, ind: int) -> str:
        """An item of a list literal: an expression, or a generator (`for …` / `if (…) …`)."""
        if isinstance(x, ast.ListFor):
            return f"{self._for_head(x.var, x.iterable, ind)} {self._list_item(x.body, ind)}"
        if isinstance(x, ast.ListIf):
            return f"if ({self._expr(x.test, EXPR, ind)}) {self._list_item(x.body, ind)}"
        return self._expr(x, EXPR, ind)

    def _bare(self, e: ast.Node, ind: int) -> str:
        if isinstance(e, ast.Number):
            return number_text(e.value)
        if isinstance(e, ast.Bool):
            return "true" if e.value else "false"
        if isinstance(e, ast.Name):
            return e.id
        if isinstance(e, ast.Vector):
            if len(e.items) < 2:
                raise ValueError("a vector literal has at least two components")
            return "(" + ", ".join(self._expr(x, EXPR, ind) for x in e.items) + ")"
        if isinstance(e, ast.ListLit):
            return "[" + ", ".join(self._list_item(x, ind) for x in e.items) + "]"
        if isinstance(e, ast.Unary):
            if e.op not in ("-", "!"):
                raise ValueError(f"unknown unary operator {e.op!r}")
            return e.op + self._expr(e.operand, UNARY, ind)
        if isinstance(e, ast.Binary):
            level, left, right = _BINARY[e.op]
            return f"{self._expr(e.left, left, ind)} {e.op} {self._expr(e.right, right, ind)}"
        if isinstance(e, ast.Cond):
            return (f"{self._expr(e.test, OR, ind)} ? {self._expr(e.then, EXPR, ind)} : "
                    f"{self._expr(e.other, EXPR, ind)}")
        if isinstance(e, ast.Call):
            return f"{self._expr(e.func, POSTFIX, ind)}({self._args(e.args, ind)})"
        if isinstance(e, ast.Index):
            return f"{self._expr(e.obj, POSTFIX, ind)}[{self._expr(e.index, EXPR, ind)}]"
        if isinstance(e, ast.Member):
            obj = self._expr(e.obj, POSTFIX, ind)
            # `1.x` would lex as the number `1.` and the name `x`
            return f"{obj} .{e.name}" if isinstance(e.obj, ast.Number) else f"{obj}.{e.name}"
        if isinstance(e, ast.Application):
            if len(e.items) < 2:
                raise ValueError("an application has at least two items")
            return self._items(e.items, ind)
        if isinstance(e, ast.BlockApp):
            return f"{self._items(e.items, ind)} {self.block(e.body, ind)}"
        raise ValueError(f"not an expression: {type(e).__name__}")
