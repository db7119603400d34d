"""Source text -> AST: the LALR parser of grammar/sdf.lark, and friendly syntax errors.

lark makes the parser's tables; lalr.py runs them and builds the AST nodes (ast.py) as rules are
reduced, with no parse tree between, in a loop rather than by recursion, so deeply nested input
cannot exhaust the Python stack here. After a syntax error the parser resumes at the next
top-level statement, so that several independent mistakes are all reported.
"""
from __future__ import annotations

import bisect
import functools
import hashlib
import os
import re
from collections.abc import Iterator

import lark
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from .. import diagnostics as dg
from .. import foreign
from ..diagnostics import Source, Span
from .. import cachedir
from ..resources import read_text
from . import ast
from . import guard, lalr
from .guard import TooBig
from .reader import check_text

MAX_ERRORS = 20
KEYWORDS = ("let", "param", "def", "for", "in", "if", "else", "import", "true", "false")
_STATEMENT_KEYWORDS = {"LET", "PARAM", "DEF", "FOR", "IF", "IMPORT"}


@functools.cache
def _lark(start: str = "start") -> lark.Lark:
    """The LALR parser. Building its tables takes a fifth of a second, so they are kept in
    sdflang's cache directory (as JSON, sealed: tables.py, cachedir.seal), under a name that
    changes with the grammar, lark's version and the form of the file; a file that is not
    whole or not such tables is made again: from the tables shipped with the package where
    they were made for this key (tables.SHIPPED), else built."""
    from . import tables

    text = read_text("grammar", "sdf.lark")
    key = tables_key(text, start)
    path = cachedir.root() / f"parser-{key[:20]}.json"
    data = cachedir.read_sealed(path)
    if data is not None:
        try:
            return tables.loads(data)
        except Exception:  # noqa: BLE001 - not tables this version wrote: built again
            pass
    if os.path.lexists(path):
        cachedir.remove(path)
        cachedir.damaged("the parser's tables")
    parser = (_shipped(key) if start == "start" else None) or _build(text, start)
    if cachedir.persistent():
        try:
            cachedir.write_sealed(path, tables.dumps(parser))
        except (TypeError, ValueError, RecursionError):
            pass
    return parser


def tables_key(text: str, start: str = "start") -> str:
    """The key of the parser's tables (sha256, hex): the grammar, lark's version, the file's
    form."""
    from . import tables

    return hashlib.sha256(f"{lark.__version__}\0{start}\0{tables.FORMAT}\0{text}".encode()
                          ).hexdigest()


def _shipped(key: str) -> lark.Lark | None:
    """The tables shipped with the package, if they were made for `key`."""
    from . import tables

    try:
        return tables.loads_shipped(read_text("grammar", tables.SHIPPED), key)
    except Exception:  # noqa: BLE001 - absent, or not such tables: built instead
        return None


def _build(text: str, start: str) -> lark.Lark:
    """lark's parser of the grammar, without the check that no two terminals' patterns match
    the same text, which lark runs wherever the package interegular is installed: it is the
    grammar's author's check (tests/test_packaging.py runs it, strict), not each machine's
    first start's, where it would take two thirds of the tables' time (some 0.25 s)."""
    from lark import lexer

    was = lexer.has_interegular
    lexer.has_interegular = False
    try:
        return lark.Lark(text, parser="lalr", start=start, maybe_placeholders=True,
                         lexer="basic")
    finally:
        lexer.has_interegular = was


def grammar_text() -> str:
    return read_text("grammar", "sdf.lark")


# --------------------------------------------------------------------------- rules -> AST
class _Builders:
    """The AST node of each rule of the grammar, made as the parser reduces it (lalr.py): each
    method takes the first and last entries of the rule's children that have positions (a
    token's or a node's: value, start, end, line, column) and the rule's children (a token as
    its entry, a rule as its value, an optional part that is absent as None)."""

    def __init__(self, source: Source):
        self.src = source

    def table(self) -> dict:
        return {name: getattr(self, name) for name in _RULES}

    def _s(self, first, last) -> Span | None:
        if first is None:
            return None
        return Span(self.src, first[1], last[2], first[3], first[4])

    def _tok(self, tok) -> Span:
        return Span(self.src, tok[1], tok[2], tok[3], tok[4])

    # statements
    def start(self, f, l, c):
        return ast.Program(tuple(c), span=self._s(f, l))

    def let_stmt(self, f, l, c):
        name, value = c
        return ast.Let(name[0], value, span=self._s(f, l), name_span=self._tok(name))

    def param_stmt(self, f, l, c):
        name, value, rng = c
        lo, hi = rng if rng is not None else (None, None)
        return ast.Param(name[0], value, lo, hi, span=self._s(f, l), name_span=self._tok(name))

    def range_clause(self, f, l, c):
        return tuple(c)

    def decls(self, f, l, c):
        return tuple(c)

    def decl(self, f, l, c):
        name, default = c
        return ast.Decl(name[0], default, span=self._tok(name))

    def def_expr(self, f, l, c):
        name, decls, body = c
        return ast.Def(name[0], decls or (), body, None, span=self._s(f, l),
                       name_span=self._tok(name))

    def def_block(self, f, l, c):
        name, decls, block = c
        return ast.Def(name[0], decls or (), None, block, span=self._s(f, l),
                       name_span=self._tok(name))

    def for_stmt(self, f, l, c):
        var, it, stmt = c
        return ast.For(var[0], it, (stmt,), False, span=self._s(f, l), var_span=self._tok(var))

    def for_block(self, f, l, c):
        var, it, block = c
        return ast.For(var[0], it, block, True, span=self._s(f, l), var_span=self._tok(var))

    def for_name(self, f, l, c):
        var, name, block = c
        it = ast.Name(name[0], span=self._tok(name))
        return ast.For(var[0], it, block, True, span=self._s(f, l), var_span=self._tok(var))

    def if_stmt(self, f, l, c):
        test, then = c
        return ast.If(test, then, None, span=self._s(f, l))

    def if_else(self, f, l, c):
        test, then, other = c
        if isinstance(other, ast.If):  # `else if …`
            other = (other,)
        return ast.If(test, then, other, span=self._s(f, l))

    def import_stmt(self, f, l, c):
        return ast.Import(c[0][0][1:-1], span=self._s(f, l))

    def expr_stmt(self, f, l, c):
        return ast.ExprStmt(c[0], span=self._s(f, l))

    def block(self, f, l, c):
        return tuple(c)

    # expressions
    def block_app(self, f, l, c):
        return ast.BlockApp(tuple(c[:-1]), c[-1], span=self._s(f, l))

    def cond(self, f, l, c):
        return ast.Cond(*c, span=self._s(f, l))

    def _bin(op):  # noqa: N805 - a rule-method factory
        def rule(self, f, l, c):
            return ast.Binary(op, c[0], c[1], span=self._s(f, l))
        return rule

    or_op, and_op = _bin("||"), _bin("&&")
    lt, le, gt, ge, eq, ne = _bin("<"), _bin("<="), _bin(">"), _bin(">="), _bin("=="), _bin("!=")
    add, sub, mul, div, mod = _bin("+"), _bin("-"), _bin("*"), _bin("/"), _bin("%")
    del _bin

    def neg(self, f, l, c):
        return ast.Unary("-", c[0], span=self._s(f, l))

    def not_(self, f, l, c):
        return ast.Unary("!", c[0], span=self._s(f, l))

    def application(self, f, l, c):
        return ast.Application(tuple(c), span=self._s(f, l))

    def call(self, f, l, c):
        func, args = c
        return ast.Call(func, args or (), span=self._s(f, l))

    def name_call(self, f, l, c):
        name, args = c
        fn = ast.Name(name[0], span=self._tok(name))
        return ast.Call(fn, args or (), span=self._s(f, l))

    def member(self, f, l, c):
        obj, name = c
        return ast.Member(obj, name[0], span=self._s(f, l))

    def index(self, f, l, c):
        obj, index = c
        return ast.Index(obj, index, span=self._s(f, l))

    def args(self, f, l, c):
        return tuple(a if isinstance(a, ast.Arg) else ast.Arg(None, a, span=a.span) for a in c)

    def named_arg(self, f, l, c):
        name, value = c
        return ast.Arg(name[0], value, span=self._tok(name))

    def vector(self, f, l, c):
        return ast.Vector(tuple(c), span=self._s(f, l))

    def list_lit(self, f, l, c):
        items = tuple(x for x in c if x is not None)
        return ast.ListLit(items, span=self._s(f, l))

    def list_for(self, f, l, c):
        var, it, body = c
        return ast.ListFor(var[0], it, body, span=self._s(f, l), var_span=self._tok(var))

    def list_if(self, f, l, c):
        test, body = c
        return ast.ListIf(test, body, span=self._s(f, l))

    def number(self, f, l, c):
        text = c[0][0]
        return ast.Number(float(text), text, span=self._s(f, l))

    def true(self, f, l, c):
        return ast.Bool(True, span=self._s(f, l))

    def false(self, f, l, c):
        return ast.Bool(False, span=self._s(f, l))

    def name(self, f, l, c):
        return ast.Name(c[0][0], span=self._s(f, l))


_RULES = frozenset(k for k, v in vars(_Builders).items()
                   if callable(v) and not k.startswith("_") and k != "table")


@functools.cache
def _tables() -> lalr.Tables:
    return lalr.Tables(_lark(), _RULES)


def _run(text: str, source: Source | None = None):
    """The AST of `text` (the Program; with spans in `source`); lark's UnexpectedInput for a
    syntax error, TooBig past a syntactic limit."""
    return lalr.parse(_tables(), text, _Builders(source).table())


def lex(text: str) -> Iterator[tuple[str, int, int]]:
    """The tokens of `text` as the parser's lexer reads them, whitespace and comments
    (`WS`, `LINE_COMMENT`, `BLOCK_COMMENT`) too: (terminal name, start, end) in order, a keyword
    under its own name (`LET`). It stops where the lexer finds no token (text that parses has
    none)."""
    tables = _tables()
    retyped: dict = {}  # (terminal, text) -> the keyword's terminal, as lalr.parse keeps them
    pos = 0
    for m in tables.pattern.finditer(text):
        if m.start() != pos:
            return
        typ = m.lastgroup
        if typ in tables.retype:
            key = typ, m.group()
            if key not in retyped:
                retyped[key] = tables.retype[typ].fullmatch(key[1]) or typ
            typ = retyped[key]
        yield typ, pos, m.end()
        pos = m.end()


# --------------------------------------------------------------------------- syntax errors
# Friendly labels, chosen by lark's match_examples: a bad input is labelled like the example
# that fails in the same parser state.
_EXAMPLES = {
    "missing_semicolon": [
        "let a = 1 let", "let a = 1 param", "let a = 1 def", "let a = 1 for", "let a = 1 import",
        "param a = 1 let", "sphere(1) let", "sphere(1) def", "sphere(1) for", "sphere(1) param",
        "sphere let", "import \"a.sdf\" let", "import \"a.sdf\" sphere", "def f() = 1 let",
        "def f() = 1 sphere", "let a = (1, 2) let", "let a = 1 + 2 let", "let a = 1 }",
        "union { sphere }", "union { sphere(1) }", "union { box(1) + 2 }", "sphere(1)",
        "let a = 1", "sphere", "a + 1",
    ],
    "missing_args": ["def f = 1;", "def f { }", "def f;", "def f sphere;"],
    "missing_equals": ["let a 1;", "let a;", "let a sphere;", "param a;", "param a 1;",
                       "let a == 1;"],
    "missing_name": ["let = 1;", "let 1 = 2;", "param = 1;", "def (a) = 1;", "for in range(3) a;",
                     "let (a) = 1;"],
    "missing_expr": ["let a = ;", "sphere(1, , 2);", "let a = 1 + ;", "let a = 1 * ;",
                     "sphere(r = );", "let a = (1, );", "let a = -;", "let a = ! ;",
                     "let a = 1 < ;", "let a = c ? : 1;", "let a = c ? 1 : ;", "let a = );",
                     "let a = b[];", "let a = [1][];"],
    "missing_in": ["for i range(3) a;", "for i = 0 a;", "for i range(3) { a; }",
                   "let a = [for i range(3) i];", "for (i range(3)) a;"],
    "missing_range": ["for i in 3 a;", "for i in ;", "for i in { a; }", "for i in a;",
                      "let a = [for i in 3 i];", "let a = [for i in ];", "let a = [for i in {"],
    "missing_for_item": ["let a = [for i in range(3)];", "let a = [for i in range(3), 1];",
                         "let a = [for i in [1]];", "let a = [for i in [1], 1];",
                         "let a = [for (i in a)];", "let a = [for (i in a), 1];",
                         "let a = [if (c)];", "let a = [if (c), 1];"],
    "string_outside_import": ['let a = "x";', 'sphere("x");', '"x";', 'let a = 1 + "x";'],
    "import_needs_string": ["import x;", "import ;", "import 1;", "import (x);"],
    "stray_block": ["{ sphere; }", "let a = 1; { sphere; }", "union { { a; } }"],
    "unmatched_close": ["}", ")", "]", "let a = 1; }", "sphere(1));", "let a = 1 );"],
}

_MESSAGES = {
    "missing_semicolon": ("expected `;` after this statement", "statements end with `;`"),
    "missing_args": ("expected `(` after the name of a `def`",
                     "a definition lists its parameters: `def NAME(A, B = 1) = …;`"),
    "missing_equals": ("expected `=` after the name", None),
    "missing_name": ("expected a name here", None),
    "missing_expr": ("expected an expression", None),
    "missing_in": ("expected `in` after the loop variable", "write `for NAME in range(N) …`"),
    "missing_range": ("a `for` loop runs over `range(…)` or a list", "write `for NAME in range(N) …`"),
    "missing_for_item": ("expected the item the `for` makes", None),
    "string_outside_import": ("a string may only appear as the path of an `import`", None),
    "import_needs_string": ("expected the path of the file to import, as a string",
                            'write `import "relative/path.sdf";`'),
    "stray_block": ("a block `{ … }` must follow an operator, a modifier, a `def` or a `for`",
                    "to union shapes write `union { … }`"),
    "unmatched_close": ("this closing bracket has no opening one", None),
}

_OPEN = {"(": ")", "[": "]", "{": "}"}
# labels that describe the unexpected token itself: they apply only when it is the same kind
_TOKEN_SPECIFIC = {"string_outside_import", "import_needs_string", "unmatched_close", "stray_block"}


@functools.cache
def _display_names() -> dict[str, str]:
    names = {"$END": "end of input", "NAME": "a name", "NUMBER": "a number", "STRING": "a string"}
    for t in _lark().terminals:
        if t.pattern.type == "str":
            names.setdefault(t.name, f"`{t.pattern.value}`")
    return names


# what the recovery from a syntax error looks at: brackets and `;` outside comments and strings
_PUNCTUATION = re.compile(r'''//[^\n]*+|/\*[^*]*+\*++(?:[^/*][^*]*+\*++)*+/|/\*[\s\S]*+|"[^"]*+\Z|"[^"\n]*+"?|[()\[\]{};]''')


@functools.lru_cache(maxsize=1)
def _punctuation(text: str):
    """The brackets and `;` of `text` outside comments and strings, once per text (recovering
    from each of 20 syntax errors in a big file would otherwise scan it 20 times): their offsets
    and characters; after each, the offset index of the innermost bracket then open (-1 for
    none); and the depth `_next_statement` counts (a stray closing bracket leaves it at 0)."""
    offsets, chars, inner, depths = [], [], [], []
    up: dict = {}
    cur, depth = -1, 0
    for m in _PUNCTUATION.finditer(text):
        ch = m.group()
        if len(ch) != 1:
            continue  # a comment or a string
        k = len(offsets)
        if ch in _OPEN:
            up[k], cur = cur, k
            depth += 1
        elif ch != ";":
            if cur != -1:
                cur = up[cur]
            depth = max(0, depth - 1)
        offsets.append(m.start())
        chars.append(ch)
        inner.append(cur)
        depths.append(depth)
    return offsets, chars, inner, depths


def _unclosed(text: str, upto: int) -> int | None:
    """Offset of the innermost bracket still open at `upto`, or None."""
    offsets, _, inner, _ = _punctuation(text)
    k = bisect.bisect_left(offsets, upto) - 1
    at = inner[k] if k >= 0 else -1
    return offsets[at] if at >= 0 else None


def _next_statement(text: str, after: int) -> int | None:
    """Offset where the next top-level statement after offset `after` begins, or None."""
    offsets, chars, _, depths = _punctuation(text)
    for k in range(bisect.bisect_left(offsets, after), len(offsets)):
        if depths[k] == 0 and chars[k] in ";}":
            return offsets[k] + 1
    return None


def _syntax_diag(source: Source, exc: UnexpectedInput, base: int) -> dg.Diagnostic:
    text = source.text
    names = _display_names()
    if isinstance(exc, UnexpectedCharacters):
        pos = base + exc.pos_in_stream
        ch = text[pos]
        if ch == '"':
            return dg.SyntaxErr(dg.span_at(source, pos, pos + 1), "this string is never closed")
        if text.startswith("/*", pos):
            return dg.SyntaxErr(dg.span_at(source, pos, pos + 2), "this comment is never closed",
                                help="a block comment ends with `*/`")
        shown = f"`{ch}`" if ch.isprintable() else f"U+{ord(ch):04X}"
        return dg.SyntaxErr(dg.span_at(source, pos, pos + 1), f"unexpected character {shown}")
    tok = getattr(exc, "token", None)
    at_end = isinstance(exc, UnexpectedEOF) or (tok is not None and tok.type == "$END")
    if at_end:
        open_at = _unclosed(text, len(text))
        if open_at is not None:
            ch = text[open_at]
            return dg.SyntaxErr(dg.span_at(source, open_at, open_at + 1),
                                f"this `{ch}` is never closed",
                                help=f"add `{_OPEN[ch]}` to close it")
        span = dg.end_of_input(source)
        label = _label(exc)
        if label == "missing_semicolon":
            return dg.SyntaxErr(span, "expected `;` at the end of the input",
                                help="statements end with `;`")
        if label == "missing_expr":
            return dg.SyntaxErr(span, "expected an expression at the end of the input")
        return dg.SyntaxErr(span, "unexpected end of input")
    pos = base + tok.start_pos
    span = dg.span_at(source, pos, base + tok.end_pos)
    if text.startswith("/*", pos):
        return dg.SyntaxErr(dg.span_at(source, pos, pos + 2), "this comment is never closed",
                            help="a block comment ends with `*/`")
    found = names.get(tok.type, f"`{tok}`")
    if tok.type in ("NAME", "NUMBER"):
        found = f"`{tok}`"
    found_construct = _construct(source, exc, pos, span) or _if_or_list(source, exc, pos, span,
                                                                         found)
    if found_construct is not None:
        return found_construct
    label = _label(exc)
    if (label is None and tok.type in _STATEMENT_KEYWORDS
            and "SEMICOLON" in getattr(exc, "expected", ())):
        label = "missing_semicolon"  # `let a = union { … }` then the next statement
    if tok.type in {k.upper() for k in KEYWORDS} and label in (None, "missing_name"):
        return dg.SyntaxErr(span, f"`{tok}` is a keyword and cannot be used as a name")
    if label == "missing_semicolon":
        end = _prev_token_end(text, pos)
        d = dg.SyntaxErr(dg.span_at(source, end, end + 1 if end < pos else end),
                         f"expected `;` after this statement, found {found}",
                         help="statements end with `;`")
        # the next statement starts at the unexpected token, unless that closes the block the
        # statement stands in (`union { sphere }`): then after the block
        closes = str(tok) in ")]}" and _unclosed(text, pos) is not None
        d.resume_at = _next_statement(text, pos) if closes else pos
        return d
    if label:
        msg, hlp = _MESSAGES[label]
        return dg.SyntaxErr(span, f"{msg}, found {found}" if label.startswith("missing")
                            else msg, help=hlp)
    expected = sorted(names.get(e, e) for e in exc.expected if not e.startswith("__"))
    if expected and len(expected) <= 6:
        return dg.SyntaxErr(span, f"unexpected {found}; expected {', '.join(expected)}")
    return dg.SyntaxErr(span, f"unexpected {found}")


CONSTRUCT_WINDOW = 256  # characters before a syntax error searched for another language's construct
_LAST_NAME = re.compile(r"([A-Za-z_]\w*)\s*$")
_FOR_OVER_NAME = re.compile(r"\bfor\s+([A-Za-z_]\w*)\s+in\s+([A-Za-z_]\w*)\s*$")
_FOR_PAREN_ASSIGN = re.compile(r"\bfor\s*\(\s*[A-Za-z_]\w*\s*$")  # OpenSCAD's `for (i = …`
_COLOUR_ARG = re.compile(r"\bcolor\s*(?:\(|=)\s*$")


def _construct(source: Source, exc, pos: int, span: Span) -> dg.Diagnostic | None:
    """A syntax error that is a construct of another language (foreign.CONSTRUCTS), or None.
    It is one error: where the rest of its statement would give more, the parser resumes after
    that statement."""
    text, tok = source.text, exc.token
    # the constructs are recognised in the text just before the error; searching only its last
    # characters keeps a `$`-anchored search from retrying every start of a long run of letters
    # (a 14 kB name: 0.3 s an error)
    window = max(0, pos - CONSTRUCT_WINDOW)

    def diag(key, at=span, resume=True, **fields):
        msg, hlp = foreign.construct(key, **fields)
        d = dg.SyntaxErr(at, msg, help=hlp)
        if resume:
            d.resume_at = _next_statement(text, pos)
        return d

    if str(tok) == "=":
        m = _LAST_NAME.search(text, window, pos)
        prev = _prev_token_end(text, m.start(1)) if m else -1
        if m and m.group(1) not in KEYWORDS and (prev == 0 or text[prev - 1] in ";{}"):
            name = m.group(1)
            return diag("assignment", dg.span_at(source, m.start(1), pos + 1), name=name)
    if str(tok) == "=" and _FOR_PAREN_ASSIGN.search(text, window, pos):
        return diag("openscad_for", resume=False)
    open_at = _unclosed(text, pos)
    in_list = open_at is not None and text[open_at] == "["
    if tok.type == "FOR" and in_list:  # `[i for i in …]`: a `for` after an item
        return diag("list_comprehension", dg.span_at(source, open_at, pos + 3))
    if str(tok) not in ("{", "("):
        m = _FOR_OVER_NAME.search(text, window, pos)
        if m and m.group(1) not in KEYWORDS and m.group(2) not in KEYWORDS:
            key = "for_name_item" if in_list and open_at < m.start() else "for_name_body"
            return diag(key, resume=False, var=m.group(1), name=m.group(2))
    if tok.type == "STRING" and _COLOUR_ARG.search(text, window, pos):
        return diag("colour_string", resume=False)  # `color("red")`
    return None


_IF_HEAD = re.compile(r"(?:^|[;{}]|\belse)\s*if\b[^;{}]*$")  # an `if` whose block is still to come
_PREV_WORD = re.compile(r"\b(if|else|in)\s*$")
_COMP_CALL = re.compile(r"\bfor\s+([A-Za-z_]\w*)\s+in\s+([A-Za-z_]\w*)\s*\(")
_ELSE_AFTER = re.compile(r"\s*else\b")


def _if_or_list(source: Source, exc, pos: int, span: Span, found: str) -> dg.Diagnostic | None:
    """A syntax error in an `if` statement or in a generator of a list (`for`, `if (…)`), said
    in their terms, or None."""
    text, tok = source.text, exc.token
    window = max(0, pos - CONSTRUCT_WINDOW)
    expected = set(getattr(exc, "expected", ()) or ())
    prev = _PREV_WORD.search(text, window, pos)
    prev = prev.group(1) if prev else None
    open_at = _unclosed(text, pos)
    in_list = open_at is not None and text[open_at] == "["
    start = _prev_token_end(text, pos)
    if tok.type == "ELSE" and (start == 0 or text[start - 1] in ";{}"):  # a statement's start
        return dg.SyntaxErr(span, "`else` must follow the block of an `if`",
                            help="write `if COND { … } else { … }`")
    if prev == "else" and "LBRACE" in expected and "IF" in expected:
        return dg.SyntaxErr(span, f"expected `{{` or `if` after `else`, found {found}",
                            help="the other branch is a block, `else { … }`, or another `if`")
    if prev == "if" and in_list and expected == {"LPAR"}:
        return dg.SyntaxErr(span, f"expected `(` after `if`, found {found}",
                            help="in a list the condition is in parentheses, since the item "
                            "follows it: `[for i in range(10) if (i % 2 == 0) i]`")
    if prev == "if" and not in_list:
        return dg.SyntaxErr(span, f"expected the condition of the `if`, found {found}",
                            help="write `if COND { … }`")
    if "LBRACE" in expected and not in_list and _IF_HEAD.search(text, window, pos):
        hlp = "the body of an `if` is a block: `if COND { … }`"
        if str(tok) == "?":
            hlp = "a condition with `?:` goes in parentheses: `if (c ? a : b) { … }`"
        d = dg.SyntaxErr(span, f"expected `{{` after the condition of the `if`, found {found}",
                         help=hlp)
        # OpenSCAD's `if (c) a; else b;` is one mistake: the parser resumes after the `else`'s
        # statement too
        after = _next_statement(text, pos)
        if after is not None and (m := _ELSE_AFTER.match(text, after)):
            after = _next_statement(text, m.end())
        d.resume_at = after
        return d
    if in_list and _label(exc) == "missing_for_item":
        m = None
        for m in _COMP_CALL.finditer(text, open_at, pos):
            pass
        hlp = "a generator is `for NAME in LIST ITEM`: `[for i in range(3) (i, 0)]`"
        if m is not None and m.group(2) not in spec_functions():
            hlp = (f"`{m.group(2)} (…)` after `in` is a call: to run over the list in "
                   f"`{m.group(2)}` write `[for ({m.group(1)} in {m.group(2)}) …]`")
        return dg.SyntaxErr(span, f"expected the item the `for` makes, found {found}", help=hlp)
    return None


def spec_functions() -> set[str]:
    from .. import spec

    return set(spec.FUNCTIONS)


def _prev_token_end(text: str, pos: int) -> int:
    """The offset just after the last non-space, non-comment character before `pos`."""
    i = pos
    while i > 0:
        j = i
        while j > 0 and text[j - 1].isspace():
            j -= 1
        k = text.rfind("\n", 0, j) + 1
        line = text[k:j]
        c = line.find("//")
        if c >= 0 and c < len(line):
            i = k + c
            continue
        return j
    return 0


@functools.cache
def _example_states() -> dict:
    """(LR state, accepted terminals) of each example's error -> [(token type, label)]."""
    table: dict = {}
    for label, examples in _EXAMPLES.items():
        for text in examples:
            try:
                _run(text)
            except UnexpectedToken as ut:
                key = (ut.state.position, frozenset(ut.accepts or ut.expected))
                table.setdefault(key, []).append((ut.token.type, label))
            except UnexpectedInput:
                pass
    return table


def _label(exc: UnexpectedInput) -> str | None:
    """The label of the example that fails in the same parser state as `exc` (lark's
    match_examples idea, keyed on the LR state alone so that nesting depth does not matter)."""
    if not isinstance(exc, UnexpectedToken) or exc.state is None:
        return None
    found = _example_states().get((exc.state.position, frozenset(exc.accepts or exc.expected)))
    if not found:
        return None
    same_token = [label for typ, label in found if typ == exc.token.type]
    if same_token:
        return same_token[0]
    general = [label for _, label in found if label not in _TOKEN_SPECIFIC]
    return general[0] if general else None


# --------------------------------------------------------------------------- entry points
def parse(source: Source) -> ast.Program:
    """Parse one source; raises SdfError with every syntax error found (up to MAX_ERRORS).
    (reader.parse is the entry point that keeps parsed files.)"""
    check_text(source)
    text = source.text
    over = guard.past_limit(text)
    if over is not None:
        raise dg.SdfError([dg.LimitError(dg.span_at(source, *over), f"the file has more than "
                                         f"{guard.MAX_TOKENS} tokens", help=guard.TOKENS_HELP)])
    try:
        return _run(text, source)
    except UnexpectedInput as first:
        raise dg.SdfError(_collect_errors(source, first)) from None
    except TooBig as e:
        raise dg.SdfError([_limit_diag(source, e, 0)]) from None


def _limit_diag(source: Source, e: TooBig, base: int) -> dg.Diagnostic:
    tok = e.token
    return dg.LimitError(dg.span_at(source, base + tok.start_pos, base + tok.end_pos), e.message,
                         help=e.help)


def _collect_errors(source: Source, first: UnexpectedInput) -> list[dg.Diagnostic]:
    errors = [_syntax_diag(source, first, 0)]
    text = source.text
    while len(errors) < MAX_ERRORS:
        resume = getattr(errors[-1], "resume_at", None)
        if resume is None:
            # the statement in error ends at the first `;` or `}` from the unexpected token on
            resume = _next_statement(text, errors[-1].span.start)
        if resume is None or resume >= len(text):
            break
        try:
            _run(text[resume:])
            break
        except TooBig as e:
            errors.append(_limit_diag(source, e, resume))
            break
        except UnexpectedInput as e:
            d = _syntax_diag(source, e, resume)
            if d.span.start < resume and not hasattr(d, "resume_at") or d.span.start == errors[-1].span.start:
                break
            errors.append(d)
    return errors
