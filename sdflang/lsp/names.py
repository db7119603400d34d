"""Source analysis for the language server: what every name of a scene refers to, found from the
text alone (nothing is evaluated), for go-to-definition, references, rename, completion and the
outline. No LSP types here: offsets, spans and AST nodes.

- `parse_tolerant(source)`: the AST of a text that may be half-typed. Where the parser stops at a
  syntax error, the statement around it (in the innermost block; if that is not enough, the
  enclosing block's statement, and so on out to the top-level statement) is blanked out —
  replaced by spaces with its newlines kept, so that every offset, line and column stays — and
  the rest parsed again; the blocks that the text never closes are closed over the last blanks.
  The diagnostics returned are the parser's own, for the text as written.
- `index(program, source, path)`: one file's definitions and uses of names, each use resolved by
  the scoping rules of elaborate.py (below), the files it imports read and indexed too.
- `Workspace`: files read through the server's loader; a definition followed through imports,
  the references to a definition in every file that imports it, and renames.

The scoping rules, as elaborate.py applies them (Scope, statements, call_def, for_, if_,
_generate, block_app, import_):
- the file, a block `op { … }`, each branch of an `if`, a `for` loop's variable and (within it) its
  body, a list generator's variable, and a def's parameters together with the statements of its
  block are scopes; a name is visible from the end of its statement to the end of its scope,
  where an inner definition of the same name may shadow it;
- a def's body runs, when the def is called, in a scope whose parent is the scope the def is
  defined in: it sees the def itself and the names that scope has by the time of the call —
  taken here as all of them, also those defined after the def (which every call made after them
  sees); a parameter's default sees the parameters before it;
- a second definition of a name in one scope is an error (E011), and the first one stays: the
  second is marked `redefinition`, and nothing refers to it;
- an `import`, at the top level only, defines there every top-level name of the imported file
  (the names that file's own imports brought included); one definition brought twice (two
  imported files importing a third) is no error; an import that fails on a name already defined
  brings none of the names after it;
- a name defined nowhere is a built-in (spec.py's entries, its functions — `range` and `len`
  among them — and constants) or unknown. The name of an argument (`sphere(r = 1)`), a member
  (`.x`) and a bare word given for an enum parameter of a built-in (`shadows = soft`, which
  builtins.bind_call never looks up) are not uses of names; the name of a named argument of a
  call of a def refers to that def's parameter (`named_arguments`).
"""
from __future__ import annotations

import bisect
import functools
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from lark.exceptions import UnexpectedCharacters, UnexpectedInput

from .. import diagnostics as dg
from .. import files, gcpause, spec
from ..diagnostics import Source, Span
from ..syntax import ast, guard, lalr, parser, printer
from ..syntax.guard import TooBig

# ------------------------------------------------------------------------- tolerant parsing
MAX_ROUNDS = 64  # parses of one stretch of text, each after one more part of it is blanked
# and the text they may parse, as many times the stretch's length (a text broken everywhere
# costs a bounded number of its parses)
ROUND_LENGTHS = 8
# the grammar's statement rules: the nodes the parser builds for them are recorded, so that the
# statements complete before an error are kept from the parse that met it
_STATEMENT_RULES = ("let_stmt", "param_stmt", "def_expr", "def_block", "for_stmt", "for_block",
                    "for_name", "if_stmt", "if_else", "import_stmt", "expr_stmt")
# the tokens that begin a statement wherever they stand, and those that do outside a list
# (where `for` and `if` begin a generator)
_STARTS = frozenset({"LET", "PARAM", "DEF", "IMPORT"})
_STARTS_OUTSIDE_LIST = frozenset({"FOR", "IF"})
_CLOSER = {"(": ")", "[": "]", "{": "}"}
_OPENER = {")": "(", "]": "[", "}": "{"}
_PUNCTUATION = frozenset("()[]{};")
# spaces and comments, as the lexer skips them
_TRIVIA = re.compile(r"(?:[ \t\f\r\n]++|//[^\n]*+|/\*[^*]*+\*++(?:[^/*][^*]*+\*++)*+/)*+")


def parse_tolerant(source: Source) -> tuple[ast.Program, list[dg.Diagnostic]]:
    """The AST of `source` whatever its text, and the diagnostics `parser.parse` gives for it
    (empty when it parses). The parser's own recovery runs here (parser._collect_errors, step by
    step: after an error it parses again from the next top-level statement), keeping the
    statements each of its parses completes; between the statement where one stops and where
    the next begins, and after the last, the text is repaired by `_rounds`. Spans point into
    `source`, whose offsets the blanking keeps. A NUL byte and a leading byte-order mark are
    read as spaces; a text past the parser's token limit gives an empty Program."""
    text = source.text
    work = text.replace("\0", " ")
    if work.startswith("\ufeff"):
        work = " " + work[1:]
    if work != text or len(text) > guard.MAX_TOKENS:  # diagnostics not from a parse of `work`
        diagnostics = _parser_diagnostics(source)
        if len(text) > guard.MAX_TOKENS and guard.past_limit(text) is not None:
            return ast.Program(()), diagnostics
        return _program(source, _rounds(source, work, 0)), diagnostics
    tables = parser._tables()
    built: list = []  # the statements the parse made
    builders = _recording(source, built)
    errors: list = []
    stmts: list = []
    resume = 0  # where the parser's recovery parses from
    while True:
        built.clear()
        try:
            prog = lalr.parse(tables, _blank(text, 0, resume), builders)
        except (UnexpectedInput, TooBig) as exc:
            done = _complete(text, built, resume)
            stmts += done
            start = done[-1].span.end if done else resume
            resume = _collect(source, exc, errors, resume)
            if resume is None:  # (the parse from `start` would fail alike)
                return _program(source, stmts + _rounds(source, text, start, exc)), errors
            stmts += _rounds(source, text[:resume], start)
        else:
            if not stmts:
                return prog, errors
            return _program(source, stmts + list(prog.stmts)), errors


def _collect(source: Source, exc, errors: list, resume: int) -> int | None:
    """One step of parser._collect_errors: the diagnostic of the parse from `resume` that
    raised `exc` added to `errors` as that function adds it, and where its next parse begins
    (None where it stops)."""
    if isinstance(exc, TooBig):
        errors.append(parser._limit_diag(source, exc, 0))
        return None
    d = parser._syntax_diag(source, exc, 0)
    if errors and (d.span.start < resume and not hasattr(d, "resume_at")
                   or d.span.start == errors[-1].span.start):
        return None
    errors.append(d)
    if len(errors) >= parser.MAX_ERRORS:
        return None
    after = getattr(d, "resume_at", None)
    if after is None:
        after = parser._next_statement(source.text, d.span.start)
    return None if after is None or after >= len(source.text) else after


def _rounds(source: Source, work: str, pos: int, failed=None) -> list:
    """The top-level statements of `work` from `pos` (a statement's start), however broken:
    parsed, and each time the parse stops at a syntax error the stretch `_stretch` finds
    around it blanked out and the text parsed again — MAX_ROUNDS parses at most, after which
    the statements parsed so far are kept (also once the parses have gone over ROUND_LENGTHS
    times the text from `pos`). `work` is `source`'s text, or a beginning of it, or that with
    NULs and a byte-order mark as spaces: the same offsets. `failed`: the exception of a parse
    of `work` from `pos` already made."""
    tables = parser._tables()
    built: list = []  # the statements the parse made
    builders = _recording(source, built)
    stmts: list = []
    last = None  # (pos, start, end, depth) of the stretch blanked last
    budget = ROUND_LENGTHS * (len(work) - pos)
    for _ in range(MAX_ROUNDS):
        built.clear()
        exc, failed = failed, None
        if exc is None:
            try:
                prog = lalr.parse(tables, _blank(work, 0, pos), builders)
            except (UnexpectedInput, TooBig) as e:
                exc = e
            else:
                return stmts + list(prog.stmts)
        at, kind = _error_at(exc, len(work))
        budget -= at - pos
        if budget < 0:
            break
        done = _complete(work, built, pos)
        if done:
            stmts += done
            pos = done[-1].span.end
        depth = None
        if last is not None and last[0] == pos and at < last[2]:
            depth = last[3] - 1  # the last stretch was not enough: the enclosing statement
        while True:
            start, end, closers, depth = _stretch(work, pos, at, kind, depth)
            if (last is None or last[0] != pos or start < last[1] or end > last[2]
                    or depth < -1):
                break
            depth -= 1  # no more than the last stretch: the enclosing statement
        work = _blank(work, start, end, closers)
        last = (pos, start, end, depth)
    return stmts


def _parser_diagnostics(source: Source) -> list[dg.Diagnostic]:
    """What parser.parse reports for `source` (nothing when it parses)."""
    try:
        parser.parse(source)
    except dg.SdfError as e:
        return e.diagnostics
    return []


def _recording(source: Source, built: list) -> dict:
    """The parser's builders of AST nodes, each statement's node appended to `built`."""
    table = parser._Builders(source).table()
    for name in _STATEMENT_RULES:
        table[name] = functools.partial(_record, table[name], built)
    return table


def _record(build, built: list, first, last, children):
    node = build(first, last, children)
    built.append(node)
    return node


def _error_at(exc, length: int) -> tuple[int, str | None]:
    """The offset of a parse's error, and the type of the token there (None for a character
    that is no token, or the end of the text)."""
    if isinstance(exc, TooBig):
        return exc.token.start_pos, exc.token.type
    if isinstance(exc, UnexpectedCharacters):
        return exc.pos_in_stream, None
    tok = getattr(exc, "token", None)
    if tok is None or tok.type == "$END":
        return length, None
    return tok.start_pos, tok.type


def _complete(text: str, built: list, pos: int) -> list:
    """The top-level statements among `built` (nodes in the order the parser made them, a
    statement after those within it) that follow one another from `pos`: those before the
    statement where the parse stopped. The statements within that one come after a token of it
    (`def f() {`), which ends the run."""
    tops: list = []
    for node in built:
        while tops and tops[-1].span.start >= node.span.start:
            tops.pop()  # within `node`
        tops.append(node)
    out, at = [], pos
    for node in tops:
        if _TRIVIA.match(text, at, node.span.start).end() != node.span.start:
            break
        out.append(node)
        at = node.span.end
    return out


class _Brackets:
    """The brackets and `;` of a text from one offset on (outside comments and strings, as
    parser.py's recovery finds them), paired as a reader pairs them: a closing bracket closes
    the innermost open one of its kind and whatever is open inside it, but `)` and `]` never
    close a block; a `;` closes the parentheses and brackets open in its block; a closing
    bracket that closes nothing is passed over."""

    def __init__(self, text: str, start: int, stack=()):
        self._matches = parser._PUNCTUATION.finditer(text, start)
        self._held = None  # a match read but not yet stepped over
        self.length = len(text)
        self.stack = list(stack)  # the open brackets, outermost first: (offset, char)
        self.blocks = sum(1 for _, ch in self.stack if ch == "{")  # the `{` among them
        # block depth -> where its last statement ended (or its block began), and where the
        # one before ended
        self.ends = {self.blocks: start}
        self.before = {self.blocks: start}

    def _next(self):
        m = self._held
        self._held = None
        if m is None:
            for m in self._matches:
                if m.group() in _PUNCTUATION:  # not a comment or a string
                    return m
            return None
        return m

    def advance(self, until: int) -> None:
        """Step over the brackets and `;` before offset `until`."""
        while (m := self._next()) is not None:
            if m.start() >= until:
                self._held = m
                return
            self.step(m.start(), m.group())

    def step(self, at: int, ch: str) -> None:
        stack = self.stack
        if ch in _CLOSER:
            stack.append((at, ch))
            if ch == "{":
                self.blocks += 1
                self.ends[self.blocks] = self.before[self.blocks] = at + 1
            return
        if ch == ";":
            while stack and stack[-1][1] != "{":
                stack.pop()
            self._ended(at + 1)
            return
        k = self.opener(ch)
        if k is None:
            return
        del stack[k:]
        if ch == "}":
            self.blocks -= 1
            if not stack or stack[-1][1] == "{":  # (not `f(union { … }` going on)
                self._ended(at + 1)

    def _ended(self, at: int) -> None:
        self.before[self.blocks] = self.ends.get(self.blocks, at)
        self.ends[self.blocks] = at

    def opener(self, ch: str) -> int | None:
        """The index in the stack of the bracket the closing bracket `ch` would close (None:
        it closes nothing)."""
        want = _OPENER[ch]
        stack = self.stack
        for k in range(len(stack) - 1, -1, -1):
            if stack[k][1] == want:
                return k
            if stack[k][1] == "{":
                return None  # a `)` or `]` in a block that has none open
        return None

    def statement_end(self, depth: int) -> int:
        """Where the statement at block depth `depth` going on here ends: after its `;`, or
        after the `}` of a block that ends it, else at the `}` that closes its own block, or at
        the end of the text."""
        while (m := self._next()) is not None:
            at, ch = m.start(), m.group()
            self.step(at, ch)
            if self.blocks < depth:
                return at
            if self.blocks == depth and (ch == ";" or ch == "}" and (
                    not self.stack or self.stack[-1][1] == "{")):
                return at + 1
        return self.length


def _stretch(text: str, pos: int, at: int, kind: str | None, depth: int | None):
    """The stretch to blank for a syntax error at offset `at` (`kind`: the type of the token
    there) in the top-level statement from `pos`: (start, end, closers, depth). It is the
    statement around the error at block depth `depth` (None: the innermost block there; 0: the
    top level, from the last statement end before the error; -1: the whole top-level
    statement; less: all the rest of the text), from the end of the statement before it (or its
    block's `{`) to its end; but
    - before a token that begins a statement (`let` …): up to it — and from the start of the
      statement before where nothing comes between (`let s = union { … } let`);
    - at a closing bracket that closes nothing: that bracket alone;
    - at a string never closed: up to the end of its line.
    `closers` close, over its last blanks, the brackets open where it begins when nothing after
    it closes them; where it has too few blanks for them, it begins at the statement before."""
    scan = _Brackets(text, pos)
    scan.advance(at)
    k = scan.blocks if depth is None else min(depth, scan.blocks)
    if k < -1:
        return pos, len(text), "", k
    start = pos if k < 0 else scan.ends[k]
    previous = pos if k < 0 else max(pos, scan.before[k])  # where the statement before began
    stack = scan.stack
    held = []
    if k > 0:
        opens = [i for i, (_, ch) in enumerate(stack) if ch == "{"]
        held = stack[: opens[k - 1] + 1]
    begins = kind in _STARTS or (kind in _STARTS_OUTSIDE_LIST
                                 and not (stack and stack[-1][1] == "["))
    if begins and k >= 0:
        if _TRIVIA.match(text, start, at).end() == at:
            start = previous
        end = at
    elif depth is None and text[at:at + 1] in _OPENER and scan.opener(text[at]) is None:
        return at, at + 1, "", k
    else:
        end = scan.statement_end(max(k, 0))
        if kind is None and text[at:at + 1] == '"':
            line_end = text.find("\n", at)
            end = min(end, len(text) if line_end < 0 else line_end)
    closers = "".join(_CLOSER[ch] for _, ch in reversed(_unclosed(text, end, held)))
    if closers and _room(text, start, end) < len(closers):
        start = min(start, previous)
    return start, end, closers, k


def _room(text: str, start: int, end: int) -> int:
    """How many characters of [start, end) `_blank` may write closers over: those that are not
    newlines, or all of them where nothing follows (no line after them counts)."""
    if end == len(text):
        return end - start
    return end - start - text.count("\n", start, end)


def _unclosed(text: str, start: int, held: list) -> list:
    """`held` (the brackets open at `start`, outermost first) if nothing after `start` closes
    any of them, else none: closers written at `start` for some only, below others that the
    text closes later, would close them in the wrong order."""
    scan = _Brackets(text, start, held)
    while held and (m := scan._next()) is not None:
        scan.step(m.start(), m.group())
        if len(scan.stack) < len(held):
            return []
    return held


def _blank(text: str, start: int, end: int, closers: str = "") -> str:
    """`text` with [start, end) replaced by spaces, its newlines kept, and `closers` written
    over the last of those spaces (as many as there are: see `_room`)."""
    if start >= end:
        return text
    gap = "\n".join(" " * len(line) for line in text[start:end].split("\n"))
    if closers:
        chars = list(gap)
        slots: list = []  # from the last
        k = len(chars)
        while k > 0 and len(slots) < len(closers):
            k -= 1
            if chars[k] != "\n" or end == len(text):
                slots.append(k)
        for k, ch in zip(reversed(slots), closers):
            chars[k] = ch
        gap = "".join(chars)
    return text[:start] + gap + text[end:]


def _program(source: Source, stmts: list) -> ast.Program:
    """The Program of `stmts`, its span from the first to the end of the last (as the parser's)."""
    if not stmts:
        return ast.Program(())
    first, last = stmts[0].span, stmts[-1].span
    return ast.Program(tuple(stmts), span=Span(source, first.start, last.end, first.line,
                                               first.col))


# ------------------------------------------------------------------------------- the records
KINDS = ("let", "param", "def", "argument", "loop", "import")
DETAIL_WIDTH = 60  # characters of an expression in a detail
_BUILTINS = frozenset(spec.all_names())
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True, eq=False)
class Definition:
    """One definition of a name. `kind` is one of KINDS: "let", "param", "def", "argument" (a
    def's parameter), "loop" (the variable of a `for`, a statement or a list generator) or
    "import" (a name an import brings: `imported` is the file it comes from, `target` the
    definition there — itself perhaps an import — when that file could be read; `origin` follows
    them). `span` is the name (for an import, the path's string); `node` the defining node (Let,
    Param, Def, Decl, For, ListFor, Import); `container` the name of the innermost def it is in;
    `file` the file it is in (None for a text without one); `top_level`: defined at the top
    level of its file, which an import of the file brings; `redefinition`: a second definition
    in one scope, which nothing refers to; `parameters`: a def's own (their Definitions)."""

    name: str
    kind: str
    span: Span
    node: ast.Node = field(repr=False)
    container: str | None
    file: Path | None
    top_level: bool
    redefinition: bool = False
    parameters: tuple = field(default=(), repr=False)
    imported: Path | None = None
    target: Definition | None = field(default=None, repr=False)
    _entry: object = field(default=None, repr=False)

    @functools.cached_property
    def detail(self) -> str:
        """One line that shows it: `let r = 0.5`, `def ring(n, r = 1)`, `param t = 0 in 0 .. 1`,
        `for i in range(4)`, `r = 1` (an argument), `import "lib/parts.sdf"`."""
        node = self.node
        if self.kind == "let":
            return f"let {node.name} = {_shown(node.value)}"
        if self.kind == "param":
            text = f"param {node.name} = {_shown(node.value)}"
            if node.lo is not None:
                text += f" in {_shown(node.lo)} .. {_shown(node.hi)}"
            return text
        if self.kind == "def":
            return f"def {node.name}({', '.join(map(_decl_text, node.params))})"
        if self.kind == "argument":
            return _decl_text(node)
        if self.kind == "loop":
            return f"for {node.var} in {_shown(node.iterable)}"
        return f'import "{node.path}"'

    @functools.cached_property
    def scope(self) -> tuple[tuple[int, int], ...]:
        """The offsets where its name refers to it, as half-open ranges in order: from the end
        of its statement to the end of its scope, and the bodies of the defs before it in that
        scope, less where an inner definition of the name shadows it (nowhere for a
        redefinition)."""
        return () if self._entry is None else self._entry.ranges()

    @property
    def origin(self) -> Definition:
        """The definition itself, or for an import the definition it brings, followed through
        the imported files' own imports (itself where the file could not be read)."""
        d = self
        while d.target is not None:
            d = d.target
        return d

    @property
    def key(self) -> tuple:
        """What identifies it across separate indexes of its file: (file or source name, offset,
        name)."""
        return (self.file or self.span.source.name, self.span.start, self.name)


@dataclass(frozen=True, eq=False)
class Reference:
    """A use of a name: a Name node, or (in Index.named_arguments) the name of a named argument
    of a call of a def, an ast.Arg. `definition` is what it refers to (None for a built-in or an
    unknown name); `builtin` the built-in's name (spec.BY_NAME, spec.FUNCTIONS, spec.CONSTANTS)
    where it is one."""

    name: str
    span: Span
    node: ast.Node = field(repr=False)
    definition: Definition | None
    builtin: str | None = None


@dataclass(frozen=True, eq=False)
class Imported:
    """One import statement: `span` is its path's string; `path` the file it names, resolved
    relative to the importing file (or the working directory); `index` that file's Index, when it
    could be read (None too for an import that closes a cycle, or one not at the top level, which
    brings nothing); `names` the definitions it brings."""

    node: ast.Import = field(repr=False)
    span: Span
    path: Path
    index: Index | None = field(repr=False)
    names: tuple = field(repr=False)


@dataclass(frozen=True)
class Symbol:
    """An entry of a file's outline: `kind` one of KINDS ("loop" for a `for` statement, named by
    its head), `span` the whole statement, `selection` its name (an import's path string, a
    loop's variable)."""

    name: str
    kind: str
    span: Span
    selection: Span
    detail: str
    children: tuple = ()


def _shown(e: ast.Node) -> str:
    """A parsed expression on one line: as the printer writes it where it is short, else (not
    to print all of a long one) as its source text begins; DETAIL_WIDTH characters at most."""
    span = e.span
    if span.end - span.start <= 2 * DETAIL_WIDTH:
        text = printer.to_text(ast.Program((ast.ExprStmt(e),))).rstrip()
        if not isinstance(e, ast.BlockApp):
            text = text[:-1]  # the statement's `;`
    else:
        text = span.source.text[span.start:span.start + 2 * DETAIL_WIDTH]
    text = " ".join(text.split())
    return text if len(text) <= DETAIL_WIDTH else text[: DETAIL_WIDTH - 1] + "…"


def _decl_text(d: ast.Decl) -> str:
    return d.name if d.default is None else f"{d.name} = {_shown(d.default)}"


# ---------------------------------------------------------------------------- one file's index
class Index:
    """The names of one file (`source`, read from `path`): its `definitions` (in the order of
    their names in the text, an import's at its path), `references` (every Name that is a use,
    in text order), `named_arguments` (the names of the named arguments of calls of defs,
    each referring to the parameter) and `imports`. Built by `index`."""

    def __init__(self, source: Source, path: Path | None, definitions, references, named,
                 imports, file_scope, outline):
        self.source = source
        self.path = path
        self.definitions: tuple[Definition, ...] = definitions
        self.references: tuple[Reference, ...] = references
        self.named_arguments: tuple[Reference, ...] = named
        self.imports: tuple[Imported, ...] = imports
        self._file = file_scope
        self._outline = outline
        self._at = sorted([*(d for d in definitions if d.kind != "import"), *references, *named],
                          key=lambda x: x.span.start)
        self._starts = [x.span.start for x in self._at]
        self._uses: dict | None = None

    def at(self, offset: int) -> Definition | Reference | None:
        """The definition or use whose name is under `offset` (a cursor just after a name
        finds it too), or None."""
        k = bisect.bisect_right(self._starts, offset) - 1
        if k >= 0 and offset <= self._at[k].span.end:
            return self._at[k]
        return None

    def visible_at(self, offset: int) -> list[Definition]:
        """The definitions a name written at `offset` may refer to (what a completion there may
        offer, built-ins aside): innermost scope first, each name once (the definition that
        shadows the others); a name defined later in a scope is not visible before its
        statement, except in the body of a def, which sees the whole scope the def is in."""
        scope = self._file
        while True:  # the innermost scope that holds `offset`
            for child in reversed(scope.children):
                if child.holds(offset):
                    scope = child
                    break
            else:
                break
        seen, out, hop = set(), [], False
        while scope is not None:
            for name, e in scope.bound.items():
                if name not in seen and (hop or e.start <= offset):
                    seen.add(name)
                    out.append(e.defn)
            hop = scope.is_def
            scope = scope.parent
        return out

    def references_to(self, defn: Definition) -> list[Reference]:
        """The uses in this file of `defn` or of the definition it brings (its origin), an
        import of it included, in text order."""
        if self._uses is None:
            self._uses = {}
            for r in (*self.references, *self.named_arguments):
                if r.definition is not None:
                    self._uses.setdefault(r.definition.origin.key, []).append(r)
            for uses in self._uses.values():
                uses.sort(key=lambda r: r.span.start)
        return list(self._uses.get(defn.origin.key, ()))

    def exports(self) -> list[Definition]:
        """The names an import of this file brings: its top-level definitions (the first of each
        name), those its own imports brought included, in the order they are defined."""
        return [e.defn for e in self._file.bound.values()]

    def symbols(self) -> list[Symbol]:
        """The outline: the top-level lets, params, defs, imports (one per import statement,
        named by its path, its names as children) and `for` statements (named by their head);
        a def's children are its parameters, then what its body defines; a loop's what its
        body defines; a let's or param's what the blocks of its value define. Definitions in a
        block (`union { let … }`) or an `if` branch belong to the symbol the block is in; a
        list generator's variable is not a symbol."""
        return _symbols(self._outline)

    def _clash(self, origin: Definition, name: str) -> Definition | None:
        """A definition of `name` in a scope where this file defines `origin` or brings it, not
        itself bringing `origin`: what renaming `origin` to `name` would redefine."""
        key = origin.key
        scopes = [e.scope for e in _entries(self._file) if e.defn.origin.key == key]
        for scope in scopes:
            for e in scope.entries:
                if e.name == name and e.defn.origin.key != key:
                    return e.defn
        return None


def _entries(root) -> Iterable:
    stack = [root]
    while stack:
        s = stack.pop()
        yield from s.entries
        stack.extend(s.children)


class _Scope:
    """A scope of a file as the index builds it: its region of offsets, the definitions made
    in it (`entries`; `bound`: the first of each name), the uses of names in it, and the scopes
    within it."""

    __slots__ = ("parent", "start", "end", "open_end", "is_def", "depth", "entries", "bound",
                 "uses", "calls", "children")

    def __init__(self, parent, start: int, end: int, is_def: bool = False, open_end: bool = False):
        self.parent, self.start, self.end = parent, start, end
        self.is_def, self.open_end = is_def, open_end
        self.depth = 0 if parent is None else parent.depth + 1
        self.entries: list = []
        self.bound: dict = {}
        self.uses: list = []  # Name nodes
        self.calls: list = []  # Call nodes of a name with named or bare-name arguments
        self.children: list = []

    def holds(self, offset: int) -> bool:
        return self.start < offset < self.end or (self.open_end and offset == self.end)


class _Entry:
    """A definition as the index builds it, before its Definition is made."""

    __slots__ = ("name", "kind", "span", "node", "start", "scope", "container", "redefinition",
                 "params", "imported", "target", "cuts", "defn")

    def __init__(self, name, kind, span, node, start, scope, container, imported=None,
                 target=None):
        self.name, self.kind, self.span, self.node = name, kind, span, node
        self.start = start  # where it becomes visible
        self.scope, self.container = scope, container
        self.imported, self.target = imported, target
        self.redefinition = False
        self.params: list = []
        self.cuts: list = []  # inner definitions of the name, which shadow it where they are seen
        self.defn: Definition | None = None

    def base(self) -> list:
        """Where it is seen, shadowing aside: from where it is defined to the end of its scope,
        and the bodies of the defs before it in its scope."""
        s = self.scope
        out = [(c.start, c.end) for c in s.children if c.is_def and c.start < self.start]
        out.append((max(self.start, s.start), s.end))
        return _merged(out)

    def ranges(self) -> tuple:
        if self.redefinition:
            return ()
        out = self.base()
        for inner in self.cuts:
            out = _minus(out, inner.base())
        return tuple(out)


def _merged(ranges: list) -> list:
    out: list = []
    for a, b in sorted(ranges):
        if a >= b:
            continue
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def _minus(ranges: list, cut: list) -> list:
    out = []
    for a, b in ranges:
        for c, d in cut:
            if d <= a or c >= b:
                continue
            if c > a:
                out.append((a, c))
            a = max(a, d)
            if a >= b:
                break
        if a < b:
            out.append((a, b))
    return out


class _Sym:
    """An outline entry as the index builds it."""

    __slots__ = ("kind", "span", "selection", "entry", "children", "node")

    def __init__(self, kind, span, selection, entry, node=None):
        self.kind, self.span, self.selection, self.entry, self.node = (kind, span, selection,
                                                                      entry, node)
        self.children: list = []

    def symbol(self, children: tuple) -> Symbol:
        if self.kind == "import":
            return Symbol(self.node.path, "import", self.span, self.selection, "", children)
        d = self.entry.defn
        if self.kind == "loop":
            return Symbol(d.detail, "loop", self.span, self.selection, "", children)
        return Symbol(d.name, d.kind, self.span, self.selection, d.detail, children)


def _symbols(records: list) -> list[Symbol]:
    """The Symbols of outline records, children first (with a stack: loops nest as deep as a
    file has `for`s)."""
    made: dict = {}
    stack = [(r, False) for r in reversed(records)]
    while stack:
        r, ready = stack.pop()
        if ready:
            made[id(r)] = r.symbol(tuple(made.pop(id(c)) for c in r.children))
        else:
            stack.append((r, True))
            stack.extend((c, False) for c in reversed(r.children))
    return [made[id(r)] for r in records]


def index(program: ast.Program, source: Source, path: Path | None = None,
          read: Callable[[Path], str | None] | None = None) -> Index:
    """The Index of one file: `program` parsed from `source` (parse_tolerant), read from `path`
    (None for a text without a file; imports are then relative to the working directory). The
    files it imports are read with `read` (path -> text, or None where it cannot be read;
    default: from disk, `read_file`), parsed and indexed in turn; paths are taken with their
    symbolic links resolved."""
    session = _Session(_parse_with(read or read_file))
    return session.index_source(source, _real(path) if path is not None else None, program)


def read_file(path: Path) -> str | None:
    """The text of the file `path` as the compiler reads a scene (files.read: a regular file
    within the size cap; UTF-8, a byte-order mark dropped; bytes that are not UTF-8 read as
    U+FFFD), or None where it cannot be read."""
    try:
        data = files.read(path)
    except (OSError, files.Refused):
        return None
    text = data.decode("utf-8", "replace")
    return text[1:] if text.startswith("\ufeff") else text


def _parse_with(read: Callable[[Path], str | None]):
    def parse(path: Path):
        text = read(path)
        if text is None:
            return None
        source = Source(str(path), text)
        return source, parse_tolerant(source)[0]
    return parse


def _real(path) -> Path:
    """`path` with its symbolic links resolved (files.resolve, but also for a file that does
    not exist yet: an editor's new document)."""
    return Path(os.path.realpath(path))


class _Session:
    """Indexes files, each once, for one question: `parse` (path -> (Source, Program), or None)
    gives their ASTs. An import of a file whose index is being built (a cycle) brings nothing,
    as in the elaborator; the indexes built within that cycle, which lack those names, are not
    kept for another question of the session."""

    def __init__(self, parse):
        self._parse = parse
        self._done: dict = {}
        self._stack: list = []  # the files whose index is being built, importer first
        self._tainted: list = []  # for each: whether a cycle was cut within its build

    def index(self, path: Path) -> Index | None:
        if path in self._done:
            return self._done[path]
        if path in self._stack:
            for k in range(self._stack.index(path) + 1, len(self._stack)):
                self._tainted[k] = True
            return None
        parsed = self._parse(path)
        if parsed is None:
            self._done[path] = None
            return None
        return self.index_source(parsed[0], path, parsed[1])

    def index_source(self, source: Source, path: Path | None, program: ast.Program) -> Index:
        """The Index of `program`, parsed from `source` (read from `path`). Python's cyclic
        garbage collector is paused meanwhile (as for a parse, lalr.py): its passes over the AST
        would cost a third of the time."""
        self._stack.append(path)
        self._tainted.append(False)
        try:
            with gcpause.paused():
                result = _Indexer(program, source, path, self.index).build()
        finally:
            self._stack.pop()
            tainted = self._tainted.pop()
        if path is not None and not tainted:
            self._done[path] = result
        return result


_LEAVES = (ast.Number, ast.Bool)


class _Indexer:
    """Builds the Index of one file: the scopes and definitions in one walk of the AST (with an
    explicit stack, however deep the nesting); then, over the scopes, each use resolved and each
    definition's shadowing inner definitions found; then the frozen records."""

    def __init__(self, program: ast.Program, source: Source, path: Path | None, imports):
        self.program, self.source, self.path = program, source, path
        self.text = source.text
        self.imports_of = imports  # resolved path -> Index | None
        self.base = path.parent if path is not None else Path.cwd()
        self.file = _Scope(None, 0, len(self.text))
        self.entries: list = []
        self.outline: list = []
        self.imports: list = []  # (node, span, path, index, entries)

    # ------------------------------------------------------------------ the walk
    def scope(self, parent: _Scope, start: int, end: int, is_def: bool = False,
              braced: bool = True) -> _Scope:
        """A scope within `parent`. One whose construct ends with a closer the source does not
        have (parse_tolerant wrote it) runs on to the end of `parent`, as the text does."""
        open_end = braced and self.text[end - 1:end] not in ("}", ";")
        s = _Scope(parent, start, parent.end if open_end else end, is_def, open_end)
        parent.children.append(s)
        return s

    def define(self, scope: _Scope, kind: str, name: str, span: Span, node, start: int,
               container, **more) -> _Entry:
        e = _Entry(name, kind, span, node, start, scope, container, **more)
        first = scope.bound.get(name)
        if first is None:
            scope.bound[name] = e
        elif not (kind == "import" and first.kind == "import" and first.target is not None
                  and e.target is not None and first.target.origin is e.target.origin):
            e.redefinition = True
        scope.entries.append(e)
        self.entries.append(e)
        return e

    def walk(self) -> None:
        stack = [(st, self.file, None, self.outline) for st in reversed(self.program.stmts)]
        push = stack.append
        while stack:
            node, scope, where, owner = stack.pop()
            t = type(node)
            if t is ast.Name:
                scope.uses.append(node)
            elif t in _LEAVES:
                pass
            elif t is ast.Call:
                if type(node.func) is ast.Name and any(
                        a.name is not None or type(a.value) is ast.Name for a in node.args):
                    scope.calls.append(node)  # (named arguments, or perhaps enum words)
                for a in reversed(node.args):
                    push((a.value, scope, where, owner))
                push((node.func, scope, where, owner))
            elif t is ast.Binary:
                push((node.right, scope, where, owner))
                push((node.left, scope, where, owner))
            elif t is ast.Unary:
                push((node.operand, scope, where, owner))
            elif t is ast.Member:
                push((node.obj, scope, where, owner))
            elif t is ast.Index:
                push((node.index, scope, where, owner))
                push((node.obj, scope, where, owner))
            elif t is ast.Cond:
                for x in (node.other, node.then, node.test):
                    push((x, scope, where, owner))
            elif t in (ast.Vector, ast.ListLit, ast.Application):
                for x in reversed(node.items):
                    push((x, scope, where, owner))
            elif t is ast.ListIf:
                push((node.body, scope, where, owner))
                push((node.test, scope, where, owner))
            elif t is ast.ListFor:
                var = self.scope(scope, node.iterable.span.end, node.span.end, braced=False)
                self.define(var, "loop", node.var, node.var_span, node, var.start, where)
                push((node.body, var, where, owner))
                push((node.iterable, scope, where, owner))
            elif t is ast.BlockApp:
                body = self.scope(scope, node.items[-1].span.end, node.span.end)
                for st in reversed(node.body):
                    push((st, body, where, owner))
                for x in reversed(node.items):
                    push((x, scope, where, owner))
            elif t is ast.ExprStmt:
                push((node.expr, scope, where, owner))
            elif t is ast.Let or t is ast.Param:
                kind = "let" if t is ast.Let else "param"
                e = self.define(scope, kind, node.name, node.name_span, node, node.span.end,
                                where)
                sym = _Sym(kind, node.span, node.name_span, e)
                owner.append(sym)
                parts = (node.value,) if t is ast.Let else (node.value, node.lo, node.hi)
                for x in reversed(parts):
                    if x is not None:
                        push((x, scope, where, sym.children))
            elif t is ast.Def:
                e = self.define(scope, "def", node.name, node.name_span, node, node.span.end,
                                where)
                sym = _Sym("def", node.span, node.name_span, e)
                owner.append(sym)
                inner = self.scope(scope, node.name_span.end, node.span.end, is_def=True)
                for d in node.params:
                    end = d.default.span.end if d.default is not None else d.span.end
                    p = self.define(inner, "argument", d.name, d.span, d, end, node.name)
                    e.params.append(p)
                    sym.children.append(_Sym("argument", d.span, d.span, p))
                body = node.block if node.body is None else (node.body,)
                for x in reversed(body):
                    push((x, inner, node.name, sym.children))
                for d in reversed(node.params):
                    if d.default is not None:
                        push((d.default, inner, node.name, sym.children))
            elif t is ast.For:
                var = self.scope(scope, node.iterable.span.end, node.span.end)
                e = self.define(var, "loop", node.var, node.var_span, node, var.start, where)
                sym = _Sym("loop", node.span, node.var_span, e)
                owner.append(sym)
                body = self.scope(var, var.start, node.span.end)
                for st in reversed(node.body):
                    push((st, body, where, sym.children))
                push((node.iterable, scope, where, owner))
            elif t is ast.If:
                self.if_(node, scope, where, owner, push)
            elif t is ast.Import:
                self.import_(node, scope, owner)
            else:
                raise AssertionError(f"not an AST node of the parser: {t.__name__}")

    def if_(self, node: ast.If, scope: _Scope, where, owner: list, push) -> None:
        """An `if`: each branch a scope within `scope`; an `else if` (or an `else` whose block is
        one `if`, which the elaborator takes alike) is another `if` in `scope`."""
        other = node.other
        chained = other is not None and len(other) == 1 and type(other[0]) is ast.If
        if other is None:
            split = node.span.end
        elif chained:
            split = other[0].span.start
        else:
            after = node.then[-1].span.end if node.then else node.test.span.end
            split = _else_at(self.text, after, other[0].span.start if other else node.span.end)
        if chained:
            push((other[0], scope, where, owner))
        elif other is not None:
            branch = self.scope(scope, split, node.span.end)
            for st in reversed(other):
                push((st, branch, where, owner))
        then = self.scope(scope, node.test.span.end, split, braced=other is None)
        for st in reversed(node.then):
            push((st, then, where, owner))
        push((node.test, scope, where, owner))

    def import_(self, node: ast.Import, scope: _Scope, owner: list) -> None:
        """An import: the names of the file it names, defined in the file's scope (in a block it
        is an error and brings nothing)."""
        text = node.span.source.text
        quoted = f'"{node.path}"'
        at = text.rfind(quoted, node.span.start, node.span.end)
        span = node.span if at < 0 else _span_in(node.span, at, at + len(quoted))
        path = _real(self.base / node.path)
        sym = _Sym("import", node.span, span, None, node)
        owner.append(sym)
        sub = self.imports_of(path) if scope is self.file else None
        brought = []
        for d in sub.exports() if sub is not None else ():
            e = self.define(scope, "import", d.name, span, node, node.span.end, None,
                            imported=path, target=d)
            if e.redefinition:
                break  # the elaborator's import stops at the name it cannot define
            brought.append(e)
            sym.children.append(_Sym("import-name", node.span, span, e))
        self.imports.append((node, span, path, sub, brought))

    # ------------------------------------------------------------------ resolution
    def resolve(self) -> tuple[list, list]:
        """Each use of a name and each callee of `calls` resolved (lists of (node, entry or
        None)), and the inner definitions that shadow each definition noted, in one walk over
        the scopes with the scopes binding each name along the way."""
        env: dict = {}  # name -> the scopes on the way here that bind it, outermost first
        path: list = []  # the scopes on the way here, by depth
        out: list = []
        calls: list = []
        stack = [(self.file, False)]
        while stack:
            s, leaving = stack.pop()
            if leaving:
                for name in s.bound:
                    env[name].pop()
                path.pop()
                continue
            path.append(s)
            for name, e in s.bound.items():
                binders = env.setdefault(name, [])
                for x in reversed(binders):
                    outer = x.bound[name]
                    outer.cuts.append(e)
                    if s.start >= outer.start:  # (e is seen only where outer is)
                        break
                binders.append(s)
            for node in s.uses:
                out.append((node, _find(env, path, s, node.id, node.span.start)))
            for call in s.calls:
                calls.append((call, _find(env, path, s, call.func.id, call.func.span.start)))
            stack.append((s, True))
            stack.extend((c, False) for c in reversed(s.children))
        return out, calls

    # ------------------------------------------------------------------ the records
    def build(self) -> Index:
        self.walk()
        uses, calls = self.resolve()
        for s in _scopes(self.file):
            s.children.sort(key=lambda c: c.start)
        for e in sorted(self.entries, key=lambda e: e.kind != "argument"):
            e.defn = Definition(
                e.name, e.kind, e.span, e.node, e.container, self.path, e.scope is self.file,
                e.redefinition, tuple(p.defn for p in e.params), e.imported,
                e.target, e)
        words, named = set(), []
        for call, e in calls:
            if e is None:
                entry = spec.BY_NAME.get(call.func.id)
                if entry is not None:
                    words.update(map(id, _words(entry, call.args)))
                continue
            callee = e.defn.origin
            if callee.kind != "def":
                continue
            params = {p.name: p for p in callee.parameters}
            for a in call.args:
                if a.name in params:
                    named.append(Reference(a.name, a.span, a, params[a.name]))
        refs = [Reference(node.id, node.span, node, e and e.defn,
                          node.id if e is None and node.id in _BUILTINS else None)
                for node, e in uses if id(node) not in words]
        refs.sort(key=lambda r: r.span.start)
        named.sort(key=lambda r: r.span.start)
        definitions = tuple(sorted((e.defn for e in self.entries), key=lambda d: d.span.start))
        imports = tuple(Imported(node, span, path, sub, tuple(e.defn for e in brought))
                        for node, span, path, sub, brought in self.imports)
        return Index(self.source, self.path, definitions, tuple(refs), tuple(named), imports,
                     self.file, self.outline)


def _words(entry: spec.Entry, args: tuple) -> list[ast.Name]:
    """The arguments of a call of the built-in `entry` that are bare words of an enum
    parameter (`shadows = soft`): builtins.bind_call takes such a name as the word, never
    looking it up — where some form of `entry` has the parameter the argument would bind."""
    out, k = [], 0
    for a in args:
        at = None
        if a.name is None:
            at, k = k, k + 1
        if type(a.value) is not ast.Name:
            continue
        for form in entry.forms:
            if at is None:
                p = next((p for p in form if p.name == a.name), None)
            else:
                by_position = [p for p in form if not p.named_only]
                p = by_position[at] if at < len(by_position) else None
            if p is not None and a.value.id in spec.enum_words(p.type):
                out.append(a.value)
                break
    return out


def _find(env: dict, path: list, here: _Scope, name: str, offset: int):
    """The definition a use of `name` at `offset` in scope `here` refers to: the innermost
    binding seen there — defined before it, or in a scope the use reaches from within a def's
    body (which sees its whole defining scope)."""
    for x in reversed(env.get(name, ())):
        e = x.bound[name]
        if e.start <= offset or (x is not here and path[x.depth + 1].is_def):
            return e
    return None


def _scopes(root: _Scope) -> Iterable[_Scope]:
    stack = [root]
    while stack:
        s = stack.pop()
        yield s
        stack.extend(s.children)


def _else_at(text: str, start: int, stop: int) -> int:
    """The offset of the `else` of an `if` in text[start:stop] (from the end of its first
    branch's last statement to the start of the other branch's first), outside comments and
    strings; `stop` if there is none."""
    for m in _ELSE.finditer(text, start, stop):
        if m.group() == "else":
            return m.start()
    return stop


_ELSE = re.compile(r'//[^\n]*+|/\*[^*]*+\*++(?:[^/*][^*]*+\*++)*+/|/\*[\s\S]*+|"[^"\n]*+"?'
                   r'|\belse\b')


def _span_in(outer: Span, start: int, end: int) -> Span:
    """The span [start, end) within `outer` (its line and column counted from `outer`'s)."""
    text = outer.source.text
    nl = text.count("\n", outer.start, start)
    col = start - text.rfind("\n", 0, start) if nl else outer.col + start - outer.start
    return Span(outer.source, start, end, outer.line + nl, col)


# ------------------------------------------------------------------------------- across files
class Workspace:
    """The files of an editor's workspace, read through `read` (path -> text, or None where it
    cannot be read: the server gives an open document's text, else the file's): each file's
    index with its imports resolved, and what crosses files — a definition followed through
    imports, the references to a definition in the files that import it, renames. A file's
    parse is kept while its text stays the same; paths are taken with their symbolic links
    resolved."""

    def __init__(self, read: Callable[[Path], str | None]):
        self.read = read
        self._parses: dict = {}  # path -> (text, Source, Program, diagnostics)

    def parse(self, path: Path) -> tuple[Source, ast.Program, list[dg.Diagnostic]] | None:
        """The Source of the file `path`, its tolerant parse and its syntax errors (None where it
        cannot be read)."""
        path = _real(path)
        text = self.read(path)
        if text is None:
            self._parses.pop(path, None)
            return None
        kept = self._parses.get(path)
        if kept is None or kept[0] != text:
            source = Source(str(path), text)
            kept = self._parses[path] = (text, source, *parse_tolerant(source))
        return kept[1:]

    def _session(self, texts: dict | None = None) -> _Session:
        def parse(path):
            if texts is not None and path in texts:
                source = Source(str(path), texts[path])
                return source, parse_tolerant(source)[0]
            got = self.parse(path)
            return None if got is None else got[:2]
        return _Session(parse)

    def index(self, path: Path) -> Index | None:
        """The Index of the file `path` (None where it cannot be read)."""
        return self._session().index(_real(path))

    def definition(self, path: Path, offset: int) -> Definition | None:
        """What the name at `offset` of the file `path` is defined as, followed through imports
        to the file that defines it (None for a built-in, an unknown name, or no name there)."""
        idx = self.index(path)
        hit = idx.at(offset) if idx is not None else None
        if isinstance(hit, Reference):
            hit = hit.definition
        return None if hit is None else hit.origin

    def references(self, target: Definition | Reference, paths: Iterable[Path]) -> list[Reference]:
        """The uses of what `target` defines or refers to (its origin): in its own file and, for
        a top-level definition, in each of `paths` (the workspace's files) that imports it,
        directly or not; by file (in the order given, its own first), then in text order."""
        origin = _origin(target)
        if origin is None:
            return []
        session = self._session()
        return [r for idx in self._affected(session, origin, paths)
                for r in idx.references_to(origin)]

    def rename(self, target: Definition | Reference, new_name: str,
               paths: Iterable[Path]) -> dict[Path | str, list[tuple[Span, str]]] | str:
        """The edits that rename what `target` defines or refers to (its origin) to `new_name`:
        its definition and every use (`references`, the named arguments that name a def's
        parameter included), by file (its path, or its source's name for a text without one);
        or, when it cannot be done, why: `new_name` is not a name, or is a keyword or a
        built-in's; `target` is a built-in or unknown, or its file cannot be read or no longer
        defines it there; `new_name` is already defined in a scope the name is defined or
        imported in (Scope.define's error); or the renamed text's names would refer to other
        definitions than before."""
        if isinstance(target, Reference) and target.definition is None:
            what = "a built-in" if target.builtin else "not defined"
            return f"`{target.name}` is {what}: it cannot be renamed"
        if not _NAME.fullmatch(new_name):
            return f"`{new_name}` is not a name (letters, digits and `_`, not first a digit)"
        if new_name in parser.KEYWORDS:
            return f"`{new_name}` is a keyword"
        if new_name in _BUILTINS:
            return f"`{new_name}` is the name of a built-in"
        origin = _origin(target)
        if origin.kind == "import":
            return f"`{origin.name}` comes from `{origin.node.path}`, which cannot be read"
        if new_name == origin.name:
            return {}
        session = self._session()
        indexes = self._affected(session, origin, paths)
        if not indexes or not any(d.key == origin.key for d in indexes[0].definitions):
            where = origin.file or origin.span.source.name
            return f"`{origin.name}` is no longer defined there in {where}"
        for idx in indexes:
            clash = idx._clash(origin, new_name)
            if clash is not None:
                where = f"line {clash.span.line}" if clash.span.source is idx.source else \
                    clash.span.source.name
                return (f"`{new_name}` is already defined in the scope of `{origin.name}` "
                        f"({_doc(idx)}, {where})")
        edits: dict = {}
        for idx in indexes:
            sites = [r.span for r in idx.references_to(origin)]
            if idx.path == origin.file and idx.source.name == origin.span.source.name:
                sites.append(origin.span)
            if sites:
                edits[_doc(idx)] = [(sp, new_name) for sp in sorted(sites, key=lambda s: s.start)]
        problem = self._changes_meaning(indexes, edits, origin)
        return problem or edits

    def _affected(self, session: _Session, origin: Definition, paths) -> list[Index]:
        """The indexes of the files where `origin` is seen: its own, and for a top-level
        definition (or a parameter of one, which named arguments name) every file of `paths`
        that brings it. Empty where its own file cannot be read."""
        own = _own_index(session, origin)
        if own is None:
            return []
        out = [own]
        owner = origin
        if origin.kind == "argument":
            owner = next(d for d in own.definitions
                         if any(p.key == origin.key for p in d.parameters))
        if owner.top_level and owner.file is not None:
            key = owner.key
            seen = {owner.file}
            for p in paths:
                p = _real(p)
                if p in seen:
                    continue
                seen.add(p)
                idx = session.index(p)
                if idx is not None and any(d.kind == "import" and d.origin.key == key
                                           for d in idx.definitions):
                    out.append(idx)
        return out

    def _changes_meaning(self, indexes: list[Index], edits: dict, origin: Definition) -> str | None:
        """Why the edits would change what some name of the affected files refers to (or make a
        new redefinition), or None: the files are indexed again with the edits made, and each
        use compared with its counterpart before."""
        texts = {}
        for idx in indexes:
            texts[_doc(idx)] = _apply(idx.source.text, edits.get(_doc(idx), ()))
        session = self._session({k: v for k, v in texts.items() if isinstance(k, Path)})
        shifts = {doc: _shifter(e) for doc, e in edits.items()}
        for idx in indexes:
            doc = _doc(idx)
            if isinstance(doc, Path):
                again = session.index(doc)
            else:
                source = Source(idx.source.name, texts[doc])
                again = session.index_source(source, None, parse_tolerant(source)[0])
            before = [(shifts.get(doc, _same)(r.span.start), _meaning(r, shifts))
                      for r in (*idx.references, *idx.named_arguments)]
            after = [(r.span.start, _meaning(r, {})) for r in (*again.references,
                                                               *again.named_arguments)]
            before.sort(key=lambda x: x[0])
            after.sort(key=lambda x: x[0])
            for (at, was), (_, now) in zip(before, after):
                if was != now:
                    line = again.source.text.count("\n", 0, at) + 1
                    return (f"renaming `{origin.name}` would change what the name at line {line} "
                            f"of {doc} refers to")
            if len(before) != len(after):
                return f"renaming `{origin.name}` would change what names of {doc} refer to"
            if (sum(d.redefinition for d in again.definitions)
                    > sum(d.redefinition for d in idx.definitions)):
                return f"renaming `{origin.name}` would redefine a name in {doc}"
        return None


def _origin(target: Definition | Reference) -> Definition | None:
    defn = target.definition if isinstance(target, Reference) else target
    return None if defn is None else defn.origin


def _own_index(session: _Session, origin: Definition) -> Index | None:
    """The index of the file `origin` is defined in (of its source, for a text without a
    file)."""
    if origin.file is not None:
        return session.index(origin.file)
    source = origin.span.source
    return session.index_source(source, None, parse_tolerant(source)[0])


def _doc(idx: Index) -> Path | str:
    return idx.path if idx.path is not None else idx.source.name


def _apply(text: str, edits) -> str:
    out, at = [], 0
    for span, new in sorted(edits, key=lambda e: e[0].start):
        out += [text[at:span.start], new]
        at = span.end
    out.append(text[at:])
    return "".join(out)


def _same(offset: int) -> int:
    return offset


def _shifter(edits):
    """offset -> the offset of the same character after `edits` (none at an offset edited)."""
    ends, total, totals = [], 0, [0]
    for span, new in sorted(edits, key=lambda e: e[0].end):
        ends.append(span.end)
        total += len(new) - (span.end - span.start)
        totals.append(total)

    def shift(offset: int) -> int:
        return offset + totals[bisect.bisect_right(ends, offset)]
    return shift


def _meaning(r: Reference, shifts: dict) -> tuple | None:
    """What a use refers to, comparable across a rename: the file and (shifted) offset of its
    origin's name, or the built-in it names."""
    if r.definition is None:
        return ("builtin", r.builtin) if r.builtin else None
    o = r.definition.origin
    doc = o.file if o.file is not None else o.span.source.name
    return (doc, shifts.get(doc, _same)(o.span.start))
