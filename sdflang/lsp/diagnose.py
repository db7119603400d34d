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
from .positions import Lines

SOURCE = "sdflang"
_IMPORT = re.compile(r'\bimport\s*"([^"\n]*)"')


@dataclass
class Checked:
    """What one check of a document found: its protocol diagnostics, the front end's own (for
    quick fixes), the value of each `let` and `param` (frontend.load's `values`) and the files
    it read besides its own."""

    diagnostics: list
    found: list
    values: dict
    files: tuple


def check(text: str, path: Path | None, overlay: dict) -> Checked:
    """Check `text`, the document at `path` (None for an unsaved one: imports are found from
    the working directory); `overlay` maps resolved paths to the texts of open documents."""
    values: dict = {}
    if path is not None and path.exists():
        name = str(path)
        found = frontend.check(path, name, overlay={**overlay, _resolved(path): text},
                               values=values)
    else:
        name = str(path) if path is not None else "<untitled>"
        found = frontend.check(text, name, values=values)
    lines = Lines(text)
    out = [_converted(d, name, text, lines, path, overlay) for d in found]
    read = {d.span.source.name for d in found if d.span is not None} - {name}
    return Checked(out, found, values, tuple(sorted(read)))


def _resolved(path: Path) -> Path:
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


def _import_leading_to(text: str, path: Path | None, target: Path, overlay: dict):
    """The span (start, end) of the first import of `text` whose file is `target` or imports
    it, directly or through its own imports; None if none is found."""
    base = path.parent if path is not None else Path.cwd()
    target = Path(os.path.normpath(target))
    for m in _IMPORT.finditer(text):
        if _reaches(base / m.group(1), target, overlay, set()):
            return m.start(), m.end()
    return None


def _reaches(file: Path, target: Path, overlay: dict, seen: set) -> bool:
    file = Path(os.path.normpath(file))
    if file == target or _resolved(file) == _resolved(target):
        return True
    key = _resolved(file)
    if key in seen or len(seen) > 200:
        return False
    seen.add(key)
    text = overlay.get(key)
    if text is None:
        try:
            text = file.read_text(encoding="utf-8", errors="replace")
        except OSError:
            return False
    return any(_reaches(file.parent / m.group(1), target, overlay, seen)
               for m in _IMPORT.finditer(text))
