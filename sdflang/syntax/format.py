"""Source text -> the same program in the printer's layout (printer.py), every comment kept.

`format_text(source)` parses the text and prints its AST as `printer.to_text` does, with the
comments of the source put back, in their order:

- comments on lines of their own before a statement stay before it, at its indent; a blank line
  between two statements or comments is kept (several as one);
- comments after a statement on the line where it ends stay at the end of its last line, and
  comments after a block's `{` on its line stay after the `{`;
- comments after the last statement of a block stay before its `}`, and those after the last
  statement of the file at its end;
- a comment inside a statement but outside its blocks (between the arguments of a call, say)
  gets a line of its own: before the statement when it comes before the statement's first block,
  else at the end of the block before it (before that block's `}`).

A comment's text is kept as written but for the spaces at the ends of its lines (the lines of a
block comment are not indented anew). Lines end with `\\n`.
"""
from __future__ import annotations

import bisect
import re

from .. import diagnostics as dg
from ..deep import TooDeep, run_deep
from . import ast, printer, reader
from .parser import lex
from .printer import INDENT

COMMENTS = frozenset({"LINE_COMMENT", "BLOCK_COMMENT"})
_SPACES = " \t\f\r"  # the whitespace of the grammar (common.WS) but the newline
_SAME_LINE = re.compile(f"[{_SPACES}]*")
_BLANK_LINE = re.compile(f"\n[{_SPACES}]*\n")


def format_text(source: dg.Source) -> str:
    """The text of `source` formatted: its program as printer.py lays it out, with each of its
    comments (see the module's description). A text that does not parse raises the parser's
    SdfError, with every syntax error found."""
    source = reader.check_text(source)
    prog = reader.parse(source)
    try:
        return run_deep(_Formatter(source.text).program, prog)
    except TooDeep:
        raise dg.SdfError([dg.LimitError(dg.span_at(source, 0, 0),
                                         "the file is nested too deeply to format")]) from None


def comment_text(text: str) -> str:
    """A comment as the formatter writes it: without the spaces at the ends of its lines."""
    return "\n".join(line.rstrip(_SPACES) for line in text.split("\n"))


class _Formatter(printer.Printer):
    """The printer, with the comments of `text` (the text the printed AST was parsed from)
    written where they belong. The printer visits statements and blocks in source order: the
    comments are taken in order as it goes, each block's braces are the next `{` of the text
    and its match, and what lies between is placed by the offsets of the statements' spans."""

    def __init__(self, text: str):
        self.text = text
        self.comments: list[tuple[int, int]] = []  # (start, end) of each comment, in order
        self.line_ends: set[int] = set()  # where each `//` comment ends
        self.opens: list[int] = []  # the offset of each `{`, in order
        self.close: dict[int, int] = {}  # the offset of a `{` -> that of its `}`
        self.starts: list[int] = []  # the starts of the other tokens (not whitespace)
        self.semicolons: dict[int, int] = {}  # the start of each `;` -> its end
        stack = []
        for typ, start, end in lex(text):
            if typ in COMMENTS:
                self.comments.append((start, end))
                if typ == "LINE_COMMENT":
                    self.line_ends.add(end)
            elif typ != "WS":
                self.starts.append(start)
                if typ == "LBRACE":
                    self.opens.append(start)
                    stack.append(start)
                elif typ == "RBRACE":
                    self.close[stack.pop()] = start
                elif typ == "SEMICOLON":
                    self.semicolons[start] = end
        self.next = 0  # the first comment not yet written
        self.blocks = 0  # the blocks printed so far (the next one's `{` is opens[blocks])
        self.ends: list[int] = []  # the end of each statement being printed, innermost last
        self.last: int | None = None  # where the last line written at this level ends, in the
        # text (None at the start of a block or of the file)

    # ------------------------------------------------------------------ the printer's hooks
    def program(self, prog: ast.Program) -> str:
        return "".join(self.stmt(s, 0) for s in prog.stmts) + self._lines(len(self.text), 0)

    def stmt(self, s: ast.Node, ind: int) -> str:
        end = self._end(s)
        before = self._lines(s.span.start, ind)
        gap = self._gap(s.span.start)
        before += gap + self._lines(self._next_open(end), ind, gaps=False)
        self.ends.append(end)
        body = self._stmt_body(s, ind)
        self.ends.pop()
        after, self.last = self._same_line(end)
        return before + INDENT * ind + body + after + "\n"

    def block(self, stmts: tuple, ind: int) -> str:
        start = self.opens[self.blocks]
        close = self.close[start]
        if stmts and not start < stmts[0].span.start <= stmts[-1].span.end <= close:
            raise AssertionError("a block printed out of source order")
        self.blocks += 1
        head, head_end = self._same_line(start + 1)
        outer, self.last = self.last, None
        body = "".join(self.stmt(s, ind + 1) for s in stmts)
        body += self._lines(self._next_open(self.ends[-1]), ind + 1)
        self.last = outer
        if not head and not body:
            return "{}"
        if not body and head_end not in self.line_ends:
            return "{" + head + " }"  # only block comments: on one line
        return "{" + head + "\n" + body + INDENT * ind + "}"

    # ------------------------------------------------------------------------- comments
    def _end(self, s: ast.Node) -> int:
        """Where the statement `s` ends in the text: after the `;` that may follow a block."""
        end = s.span.end
        i = bisect.bisect_left(self.starts, end)
        if i < len(self.starts):
            return self.semicolons.get(self.starts[i], end)
        return end

    def _next_open(self, end: int) -> int:
        """The offset of the next block's `{` if it comes before `end` (in the statement being
        printed), else `end`."""
        if self.blocks < len(self.opens):
            return min(self.opens[self.blocks], end)
        return end

    def _gap(self, start: int) -> str:
        """A blank line before what starts at `start` if the text has one since the last line
        written at this level."""
        if self.last is not None and _BLANK_LINE.search(self.text, self.last, start):
            return "\n"
        return ""

    def _lines(self, before: int, ind: int, gaps: bool = True) -> str:
        """The comments not yet written that start before the offset `before`, each on a line
        of its own at the indent `ind` (after a blank line where the text has one, with
        `gaps`)."""
        out = ""
        while self.next < len(self.comments) and self.comments[self.next][0] < before:
            start, end = self.comments[self.next]
            self.next += 1
            out += (self._gap(start) if gaps else "") + INDENT * ind
            out += comment_text(self.text[start:end]) + "\n"
            self.last = end
        return out

    def _same_line(self, pos: int) -> tuple[str, int]:
        """The comments that follow the offset `pos` on its line, before any other token, as
        text to append to the line (each after a space); and where the last of them ends (`pos`
        if there are none)."""
        out = ""
        while self.next < len(self.comments):
            start, end = self.comments[self.next]
            if not _SAME_LINE.fullmatch(self.text, pos, start):
                break
            self.next += 1
            out += " " + comment_text(self.text[start:end])
            pos = end
        return out, pos
