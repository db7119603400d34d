"""One open document checked by the front end, its diagnostics as the protocol's.

The scene is checked as the command line checks it (`sdflang.check`: the same codes, messages,
spans and help), with the editor's unsaved buffers read in place of their files. A diagnostic
in an imported file is shown at the import that brings it in, naming the file and pointing at
the place (related information); a `help:` line is the message's second line, and a help that
proposes a name (`did you mean …?`) becomes a quick fix (actions.py).
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from lsprotocol import types
from pygls import uris

from .. import diagnostics as dg
from .. import frontend
from .complete import blanked
from .positions import Lines

SOURCE = "sdflang"
_IMPORT = re.compile(r'\bimport\s*"([^"\n]*)"')


@dataclass
class Checked:
    """What one check of a document found: its protocol diagnostics, the value of each `let`
    and `param` (frontend.load's `values`, for hover) and the files it imports, directly or
    not (resolved paths: the documents to check again when one of them changes)."""

    diagnostics: list
    values: dict
    files: tuple


def check(text: str, path: Path | None, overlay: dict) -> Checked:
    """Check `text`, the document at `path` (None for an unsaved one: imports are found from
    the working directory); `overlay` maps resolved paths to the texts of open documents."""
    values: dict = {}
    if path is not None and path.exists():
        path = resolved(path)
        name = str(path)
        found = frontend.check(path, name, overlay={**overlay, resolved(path): text},
                               values=values)
    else:
        name = str(path) if path is not None else "<untitled>"
        found = frontend.check(text, name, values=values)
    lines = Lines(text)
    out = [_converted(d, name, text, lines, path, overlay) for d in found]
    return Checked(out, values, tuple(sorted(imported_files(text, path, overlay))))


def resolved(path: Path) -> Path:
    """`path` with its symbolic links resolved, as the front end names the files it reads (the
    path itself where it does not exist)."""
    try:
        return Path(os.path.realpath(path, strict=True))
    except OSError:
        return path


def severity(d: dg.Diagnostic) -> types.DiagnosticSeverity:
    return (types.DiagnosticSeverity.Warning if d.severity == "warning"
            else types.DiagnosticSeverity.Error)


def message(d: dg.Diagnostic) -> str:
    return d.message + (f"\nhelp: {d.help}" if d.help else "")


def _converted(d: dg.Diagnostic, name: str, text: str, lines: Lines, path: Path | None,
               overlay: dict) -> types.Diagnostic:
    span = d.span
    if span is None or span.source.name == name:
        rng = lines.range(span.start, span.end) if span is not None else lines.range(0, 0)
        return types.Diagnostic(range=rng, message=message(d), severity=severity(d),
                                code=d.code, source=SOURCE)
    # in an imported file: at the import of this file that leads there
    at = _import_leading_to(text, path, Path(span.source.name), overlay)
    rng = lines.range(*at) if at else lines.range(0, 0)
    there = Lines(span.source.text).range(span.start, span.end)
    rel = os.path.relpath(span.source.name, os.path.dirname(name)) if path else span.source.name
    return types.Diagnostic(
        range=rng, message=f"in `{rel}` (line {span.line}): {message(d)}", severity=severity(d),
        code=d.code, source=SOURCE,
        related_information=[types.DiagnosticRelatedInformation(
            location=types.Location(uri=uris.from_fs_path(span.source.name), range=there),
            message=d.message)])


MAX_IMPORTS = 500  # files followed from one document


def _imports(text: str, base: Path) -> list[tuple[int, int, Path]]:
    """(start, end, resolved path) of each import statement of `text` (comments blanked
    first: an import in a comment is none)."""
    clean, _ = blanked(text, strings=False)
    return [(m.start(), m.end(), resolved(base / m.group(1))) for m in _IMPORT.finditer(clean)]


def _read(path: Path, overlay: dict) -> str:
    text = overlay.get(path)
    if text is None:
        try:
            text = path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return ""
    return text


def imported_files(text: str, path: Path | None, overlay: dict) -> set[str]:
    """The files `text` imports, directly or through their own imports (resolved paths)."""
    base = path.parent if path is not None else Path.cwd()
    seen: set = set()
    todo = [p for _, _, p in _imports(text, base)]
    while todo and len(seen) < MAX_IMPORTS:
        p = todo.pop()
        if p in seen:
            continue
        seen.add(p)
        todo += [q for _, _, q in _imports(_read(p, overlay), p.parent)]
    return {str(p) for p in seen}


def _import_leading_to(text: str, path: Path | None, target: Path, overlay: dict):
    """The span (start, end) of the first import of `text` whose file is `target` or imports
    it, directly or through its own imports; None if none is found."""
    base = path.parent if path is not None else Path.cwd()
    target = str(resolved(target))
    for start, end, p in _imports(text, base):
        if str(p) == target or target in imported_files(_read(p, overlay), p, overlay):
            return start, end
    return None
