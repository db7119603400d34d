"""Names in the editor: each document's tolerant parse and index (names.py) kept for its
newest text, and from them definitions, references and renames across files, the outline, the
names in scope for completion, and semantic tokens."""
from __future__ import annotations

import re
from collections import OrderedDict
from pathlib import Path

from lsprotocol import types
from pygls import uris

from .. import diagnostics as dg
from ..syntax import ast
from . import builtins_doc, names
from .positions import Lines

KEEP = 32  # views kept (one per open document and the files they import)
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

TOKEN_TYPES = ("variable", "parameter", "function", "property", "keyword", "type", "macro",
               "enumMember", "namespace")
TOKEN_MODIFIERS = ("declaration", "readonly", "defaultLibrary")
# a definition's kind -> its token type; a built-in's kind -> its token type
_DEF_TOKEN = {"let": "variable", "param": "parameter", "def": "function", "loop": "variable",
              "argument": "parameter", "import": "namespace"}
_BUILTIN_TOKEN = {"shape3": "type", "shape2": "type", "operator": "keyword", "modifier": "function",
                  "texture": "type", "material": "type", "setting": "macro",
                  "function": "function", "constant": "variable"}


class RenameRefused(Exception):
    """A rename that cannot be done (its message is shown to the user)."""


class View:
    """One text of one document: its source, tolerant AST, syntax errors and index."""

    def __init__(self, uri: str, text: str):
        self.uri = uri
        self.text = text
        path = _path(uri)
        self.path = path
        self.source = dg.Source(str(path) if path is not None else uri, text)
        self.program, self.syntax_errors = names.parse_tolerant(self.source)
        self.index = names.index(self.program, self.source, path)
        self.lines = Lines(text)

    def word_at(self, offset: int):
        """(start, end, word) of the name at or just before `offset`, or None."""
        lo = max(0, offset - 200)
        for m in _WORD.finditer(self.text, lo, min(len(self.text), offset + 200)):
            if m.start() <= offset <= m.end():
                return m.start(), m.end(), m.group()
        return None

    def visible_at(self, offset: int):
        return self.index.visible_at(offset)

    def def_params(self) -> dict:
        """def name -> ((parameter, default text or None), …) of the defs this file sees."""
        out = {}
        for d in self.index.definitions:
            node = getattr(d, "target", None) or d
            node = getattr(node, "node", None)
            if isinstance(node, ast.Def):
                out.setdefault(d.name, tuple(
                    (p.name, None if p.default is None else _expr_text(p.default))
                    for p in node.params))
        return out


def _expr_text(e) -> str:
    """An expression as it is written (its span's text, on one line)."""
    if e.span is None:
        return "…"
    return " ".join(e.span.source.text[e.span.start:e.span.end].split())


def _path(uri: str) -> Path | None:
    if not uri.startswith("file:"):
        return None
    p = uris.to_fs_path(uri)
    return Path(p) if p else None


def location(span: dg.Span) -> types.Location:
    return types.Location(uri=uris.from_fs_path(span.source.name) if Path(span.source.name).is_absolute()
                          else span.source.name,
                          range=Lines(span.source.text).range(span.start, span.end))


class Views:
    """The views of the newest texts, and the queries that may cross files."""

    def __init__(self, text_of):
        self.text_of = text_of  # Path -> str | None: an open buffer's text, else the file's
        self._views: OrderedDict = OrderedDict()

    def view(self, uri: str, text: str) -> View:
        key = (uri, text)
        v = self._views.get(key)
        if v is None:
            v = View(uri, text)
            self._views[key] = v
            while len(self._views) > KEEP:
                self._views.popitem(last=False)
        else:
            self._views.move_to_end(key)
        return v
