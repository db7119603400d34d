"""Diagnostics: source spans, the error classes with their codes, and the caret renderer.

Every user-facing error is an instance of one `Diagnostic` subclass; tests assert the class and
the span, the renderer turns it into

    FILE:LINE:COL: error[E0NN]: message
      LINE | the source line as written
           |     ^^^^
      help: an optional suggestion

(`warning[W0NN]` for a warning, which does not make the scene fail).
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Source:
    """One source text and the name it is reported under."""

    name: str
    text: str

    def line_starts(self) -> list[int]:
        starts = [0]
        for i, ch in enumerate(self.text):
            if ch == "\n":
                starts.append(i + 1)
        return starts


@dataclass(frozen=True)
class Span:
    """A half-open range of characters [start, end) in one source, with 1-based line/column."""

    source: Source = field(repr=False, compare=False, hash=False)
    start: int
    end: int
    line: int
    col: int

    @property
    def file(self) -> str:
        return self.source.name

    def __str__(self) -> str:
        return f"{self.source.name}:{self.line}:{self.col}"


def span_at(source: Source, start: int, end: int | None = None) -> Span:
    """The span of offsets [start, end) of `source`, its line and column computed."""
    text = source.text
    start = max(0, min(start, len(text)))
    end = start if end is None else max(start, min(end, len(text)))
    line = text.count("\n", 0, start) + 1
    col = start - (text.rfind("\n", 0, start) + 1) + 1
    return Span(source, start, end, line, col)


def end_of_input(source: Source) -> Span:
    """Where an error at the end of the input is reported: just after the last visible character."""
    text = source.text
    pos = len(text.rstrip())
    return span_at(source, pos, pos)


# ---------------------------------------------------------------------------------------------
# Diagnostic classes. One class per kind of mistake; `code` is stable and documented.


class Diagnostic:
    """Base of every user error: a code, a message, a span and an optional help line."""

    code = "E000"
    severity = "error"

    def __init__(self, span: Span | None, message: str, help: str | None = None):
        self.span = span
        self.message = message
        self.help = help

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.span}, {self.message!r})"

    def render(self) -> str:
        return render(self)


class SyntaxErr(Diagnostic):
    code = "E001"


class InputError(Diagnostic):
    """The file itself cannot be read as a program (not UTF-8, NUL bytes, missing)."""

    code = "E002"


class LimitError(Diagnostic):
    """A documented limit was exceeded (nesting depth, expansion caps, error count)."""

    code = "E003"


class UnknownName(Diagnostic):
    code = "E010"


class Redefinition(Diagnostic):
    code = "E011"


class ArgumentError(Diagnostic):
    """Wrong number, name or repetition of arguments in a call."""

    code = "E012"


class TypeErr(Diagnostic):
    code = "E013"


class InvalidValue(Diagnostic):
    """An argument of the right type but outside what the operation accepts."""

    code = "E014"


class NotConstant(Diagnostic):
    """A value that must be known at compile time depends on a param."""

    code = "E015"


class ArithmeticErr(Diagnostic):
    """A compile-time expression divided by zero or gave a non-finite number."""

    code = "E016"


class DimensionError(Diagnostic):
    """2D and 3D shapes mixed, or a 2D-only / 3D-only operation given the other kind."""

    code = "E017"


class EmptyBlock(Diagnostic):
    code = "E018"


class SettingError(Diagnostic):
    """A scene setting used in the wrong place or given twice."""

    code = "E019"


class ImportErr(Diagnostic):
    code = "E020"


class RecursionLimit(Diagnostic):
    code = "E021"


class UsageErr(Diagnostic):
    """An error in what was asked of the command line or the API (e.g. `--set` of an unknown
    param, an unknown render setting)."""

    code = "E030"


class Warn(Diagnostic):
    """The base of warnings: something legal that is probably not what was meant. A warning is
    reported but does not make the scene fail."""

    code = "W000"
    severity = "warning"


class LikelyMistake(Warn):
    """A call that is valid but is usually a slip (`translate(1, 2)` of a 3D shape)."""

    code = "W001"


class ThinFeature(Warn):
    """A shape thinner than a geometry job's voxel: the lattice may miss it or break it up."""

    code = "W002"


class SlowTracing(Warn):
    """A node whose Lipschitz factor is large (a strong twist, bend, taper or displacement):
    the tracer divides its steps by the factor near it, so the scene renders slowly."""

    code = "W003"


class SdfError(Exception):
    """An error in a scene, or in what was asked of it (a param value, a render setting):
    `diagnostics` holds every diagnostic found (at least one), `warnings` the warnings met
    before the front end stopped; `str(e)` is the diagnostics' text."""

    def __init__(self, diagnostics: list[Diagnostic], warnings=()):
        self.diagnostics = list(diagnostics)
        self.warnings = list(warnings)
        super().__init__("\n".join(render(d) for d in self.diagnostics))

    def __reduce__(self):  # pickled whole: a cluster's worker raises it to the client
        return type(self), (self.diagnostics, self.warnings)


# ---------------------------------------------------------------------------------------------
# Rendering


def printable(text: str, cells: bool = False) -> str:
    """`text` safe to write to a terminal: every character that is not printable (a control
    character such as the ESC that starts a terminal's escape sequences, a line break, a
    bidirectional override) as an escape, `\\x1b`; with `cells`, as one U+FFFD each, tabs
    kept, so that a source line keeps its columns for the caret. Every part of a diagnostic,
    note and usage error goes through here: file names and import paths are the user's."""
    if text.isprintable():
        return text
    if cells:
        return "".join(ch if ch == "\t" or ch.isprintable() else "\ufffd" for ch in text)
    return "".join(ch if ch.isprintable() else _escape(ch) for ch in text)


def _escape(ch: str) -> str:
    n = ord(ch)
    return f"\\x{n:02x}" if n < 0x100 else f"\\u{n:04x}" if n < 0x10000 else f"\\U{n:08x}"


def render(diag: Diagnostic) -> str:
    """The rustc-style text of one diagnostic (no trailing newline)."""
    head = f"{diag.severity}[{diag.code}]: {printable(diag.message)}"
    help = diag.help and printable(diag.help)
    span = diag.span
    if span is None:
        return f"sdflang: {head}" + (f"\n  = help: {help}" if help else "")
    lines = [f"{printable(span.source.name)}:{span.line}:{span.col}: {head}"]
    text = span.source.text
    line_start = span.start - (span.col - 1)
    line_end = text.find("\n", line_start)
    if line_end < 0:
        line_end = len(text)
    src_line = printable(text[line_start:line_end], cells=True)
    shown = src_line if len(src_line) <= 300 else src_line[: max(300, span.col + 40)] + " …"
    gutter = str(span.line)
    pad = " " * len(gutter)
    lines.append(f"  {gutter} | {shown.rstrip()}")
    width = max(1, min(span.end, line_end) - span.start)
    # keep tabs so that the caret lines up under the text as the terminal shows it
    lead = "".join(ch if ch == "\t" else " " for ch in src_line[: span.col - 1])
    lines.append(f"  {pad} | {lead}{'^' * min(width, max(1, len(src_line) - span.col + 1))}")
    if help:
        lines.append(f"  {pad} = help: {help}")
    return "\n".join(lines)


def similar(name: str, candidates) -> str | None:
    """The candidate closest to `name` (for a `help:` suggestion), or None."""
    found = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.75)
    return found[0] if found else None
