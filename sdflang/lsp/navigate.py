"""Names in the editor: each document's tolerant parse and index (names.py) for its newest
text, and from them definitions, references and renames across files, the outline, the names
in scope for completion, and semantic tokens."""
from __future__ import annotations

import os
import re
from pathlib import Path

from lsprotocol import types
from pygls import uris
from pygls.exceptions import JsonRpcException

from .. import diagnostics as dg
from ..syntax import ast
from . import builtins_doc, names
from .positions import Lines, units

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
_SYMBOL_KINDS = {"let": types.SymbolKind.Variable, "param": types.SymbolKind.Field,
                 "def": types.SymbolKind.Function, "argument": types.SymbolKind.Variable,
                 "loop": types.SymbolKind.Array, "import": types.SymbolKind.Module}


class RenameRefused(JsonRpcException):
    """A rename that cannot be done: answered with the protocol's RequestFailed and its
    reason, which the editor shows."""

    CODE = -32803


class View:
    """One text of one document: its source, tolerant AST, syntax errors and index."""

    def __init__(self, uri: str, text: str, index: names.Index):
        self.uri = uri
        self.text = text
        self.index = index
        self.source = index.source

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
            node = d.origin.node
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


def uri_path(uri: str) -> Path | None:
    if not uri.startswith("file:"):
        return None
    p = uris.to_fs_path(uri)
    return Path(p) if p else None


def _uri_of(name: str) -> str:
    return uris.from_fs_path(name) if os.path.isabs(name) else name


def location(span: dg.Span) -> types.Location:
    return types.Location(uri=_uri_of(span.source.name),
                          range=Lines(span.source.text).range(span.start, span.end))


class Views:
    """The documents' indexes (through one names.Workspace, whose parses are kept while a
    file's text stays the same) and the queries that may cross files."""

    def __init__(self, text_of):
        self.text_of = text_of  # Path -> str | None: an open buffer's text, else the file's
        self.workspace = names.Workspace(text_of)
        # uri -> (generation, View): a document's view is kept until any document changes (its
        # index holds what its imports define); a request on the same text reuses it
        self._kept: dict = {}
        self.generation = 0

    def changed(self) -> None:
        """A document was opened, changed, saved or closed: the views are stale."""
        self.generation += 1
        self._kept.clear()

    def view(self, uri: str, text: str) -> View:
        kept = self._kept.get(uri)
        if kept is not None and kept[0] == self.generation and kept[1].text == text:
            return kept[1]
        path = uri_path(uri)
        v = None
        if path is not None:
            idx = self.workspace.index(path)
            if idx is not None and idx.source.text == text:
                v = View(uri, text, idx)
        if v is None:
            source = dg.Source(str(path) if path is not None else uri, text)
            program, _ = names.parse_tolerant(source)
            v = View(uri, text, names.index(program, source, path, read=self.text_of))
        self._kept[uri] = (self.generation, v)
        return v

    def _hit(self, uri: str, text: str, offset: int):
        return self.view(uri, text).index.at(offset)

    def definition(self, uri: str, text: str, offset: int) -> list[types.Location] | None:
        hit = self._hit(uri, text, offset)
        defn = hit.definition if isinstance(hit, names.Reference) else hit
        if defn is None:
            return None
        return [location(defn.origin.span)]

    def references(self, uri, text, offset, declaration: bool, files) -> list[types.Location]:
        hit = self._hit(uri, text, offset)
        if hit is None or (isinstance(hit, names.Reference) and hit.definition is None):
            return []
        refs = self.workspace.references(hit, files)
        out = [location(r.span) for r in refs]
        if declaration:
            origin = (hit.definition if isinstance(hit, names.Reference) else hit).origin
            out.insert(0, location(origin.span))
        return out

    def prepare_rename(self, uri, text, offset) -> types.Range | None:
        hit = self._hit(uri, text, offset)
        if hit is None:
            return None
        if isinstance(hit, names.Reference) and hit.definition is None:
            raise RenameRefused(f"`{hit.name}` is "
                                f"{'a built-in' if hit.builtin else 'not defined'}: it cannot "
                                "be renamed")
        return Lines(text).range(hit.span.start, hit.span.end)

    def rename(self, uri, text, offset, new_name: str, files) -> types.WorkspaceEdit | None:
        hit = self._hit(uri, text, offset)
        if hit is None:
            return None
        result = self.workspace.rename(hit, new_name, files)
        if isinstance(result, str):
            raise RenameRefused(result)
        broken = self._broken_where_seen(hit, files)
        if broken is not None:
            raise RenameRefused(broken)
        changes = {}
        for doc, edits in result.items():
            target = _uri_of(str(doc))
            lines = Lines(edits[0][0].source.text) if edits else None
            changes[target] = [types.TextEdit(range=lines.range(sp.start, sp.end), new_text=new)
                               for sp, new in edits]
        return types.WorkspaceEdit(changes=changes)

    def _broken_where_seen(self, hit, files) -> str | None:
        """Why a rename of what `hit` names is refused for a syntax error: a file where the
        name is seen (its own, or one that imports it and mentions it) has one, and a use in
        the statement the tolerant parse blanks there would be left as it is."""
        origin = (hit.definition if isinstance(hit, names.Reference) else hit).origin
        word = re.compile(r"\b" + re.escape(origin.name) + r"\b")
        if origin.file is None:
            source = origin.span.source
            candidates = [(None, source, names.parse_tolerant(source)[1])]
        else:
            candidates = []
            for p in dict.fromkeys([origin.file, *files]):
                parsed = self.workspace.parse(p)
                if parsed is not None and parsed[2]:
                    candidates.append((p, parsed[0], parsed[2]))
        for path, source, errors in candidates:
            if not word.search(source.text):
                continue
            if path is not None and path != origin.file:
                idx = self.workspace.index(path)
                if idx is None or not any(d.origin.key == origin.key for d in idx.definitions):
                    continue
            first = errors[0].span
            where = f"line {first.line}" if first is not None else "a syntax error"
            return (f"{Path(source.name).name} has a syntax error ({where}): fix it first, or a "
                    f"use of `{origin.name}` in it may be left as it is")
        return None

    def symbols(self, uri, text) -> list[types.DocumentSymbol]:
        v = self.view(uri, text)
        lines = Lines(text)

        def convert(s: names.Symbol) -> types.DocumentSymbol:
            return types.DocumentSymbol(
                name=s.name or "?", detail=s.detail, kind=_SYMBOL_KINDS.get(s.kind,
                                                                           types.SymbolKind.Variable),
                range=lines.range(s.span.start, s.span.end),
                selection_range=lines.range(s.selection.start, s.selection.end),
                children=[convert(c) for c in s.children] or None)
        return [convert(s) for s in v.index.symbols()]

    def semantic_tokens(self, uri, text) -> list[int]:
        """The protocol's relative encoding of every definition and use of a name: its kind
        (a let, a def, a param, a shape, a modifier …), a definition marked `declaration`, a
        built-in `defaultLibrary`."""
        idx = self.view(uri, text).index
        found = []
        for d in idx.definitions:
            if d.kind != "import" and d.span.source is idx.source:
                found.append((d.span.start, d.span.end, _DEF_TOKEN[d.kind], 1))
        for r in (*idx.references, *idx.named_arguments):
            if r.span.source is not idx.source:
                continue
            if r.definition is not None:
                kind = r.definition.origin.kind
                found.append((r.span.start, r.span.end, _DEF_TOKEN.get(kind, "variable"),
                              2 if kind == "param" else 0))
            elif r.builtin is not None:
                kind = builtins_doc.kind(r.builtin)
                found.append((r.span.start, r.span.end, _BUILTIN_TOKEN.get(kind, "function"), 4))
        found.sort()
        lines = Lines(text)
        data, last_line, last_char, last_end = [], 0, 0, -1
        for start, end, kind, mods in found:
            if start < last_end:
                continue  # one token per character
            pos = lines.position(start)
            length = units(text[start:end])
            delta_line = pos.line - last_line
            delta_char = pos.character - last_char if delta_line == 0 else pos.character
            data += [delta_line, delta_char, length, TOKEN_TYPES.index(kind), mods]
            last_line, last_char, last_end = pos.line, pos.character, end
        return data
