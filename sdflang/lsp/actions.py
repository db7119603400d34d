"""Edits the server offers: the whole document formatted (the formatter keeps every comment),
and quick fixes for the diagnostics whose help proposes a name (`did you mean `box`?`)."""
from __future__ import annotations

import re

from lsprotocol import types

from .. import diagnostics as dg
from ..syntax.format import format_text
from .positions import Lines

# the helps that propose a name: `did you mean `box`?`, `… with a similar name: `sphere``
_DID_YOU_MEAN = re.compile(r"help: (?:did you mean|.*with a similar name:) `([^`\n]+)`")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def format_edits(text: str, uri: str) -> list[types.TextEdit] | None:
    """One edit that replaces the document with its formatted text; none when it is already
    formatted, and None (nothing to do) when it does not parse."""
    try:
        formatted = format_text(dg.Source(uri, text))
    except dg.SdfError:
        return None
    if formatted == text:
        return []
    lines = Lines(text)
    return [types.TextEdit(range=lines.range(0, len(text)), new_text=formatted)]


def quick_fixes(uri: str, text: str, diagnostics) -> list[types.CodeAction]:
    """A quick fix for each diagnostic (of those the client sends) that proposes a name, when
    the span it marks is a single name: replace it by the proposed one."""
    lines = Lines(text)
    out = []
    for d in diagnostics:
        m = _DID_YOU_MEAN.search(d.message or "")
        if m is None or not _IDENT.match(m.group(1)):
            continue
        start, end = lines.offset(d.range.start), lines.offset(d.range.end)
        if not _IDENT.match(text[start:end]):
            continue
        out.append(types.CodeAction(
            title=f"Replace `{text[start:end]}` with `{m.group(1)}`",
            kind=types.CodeActionKind.QuickFix, diagnostics=[d], is_preferred=True,
            edit=types.WorkspaceEdit(changes={uri: [types.TextEdit(range=d.range,
                                                                   new_text=m.group(1))]})))
    return out
