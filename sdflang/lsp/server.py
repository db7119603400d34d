"""`sdflang lsp`: a Language Server Protocol server over stdio (pygls).

Every open document is checked by the front end a moment after its last change (DEBOUNCE),
on one worker thread, with the editor's unsaved buffers read in place of their files; the
documents that import it are checked again after it. Requests read the newest text: hover,
completion, definition, references, rename, outline and formatting parse it tolerantly
(names.py), so that a half-typed statement costs only itself. No request ever fails on what a
user typed: an internal error is logged to the editor and answered with nothing.
"""
from __future__ import annotations

import asyncio
import functools
import logging
import os
import traceback
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from urllib.parse import unquote

from lsprotocol import types
from pygls import uris
from pygls.lsp.server import LanguageServer
from pygls.protocol import LanguageServerProtocol, lsp_method
from pygls.workspace import TextDocument, Workspace

from .. import __version__
from . import actions, complete, diagnose, hover, navigate
from .navigate import uri_path
from .positions import Lines

DEBOUNCE = 0.15  # seconds after the last change before a document is checked
MAX_FILES = 2000


class _Document(TextDocument):
    """pygls's document, its lines ending at `\n` only, as positions.py and the editors count
    them: pygls applies an incremental change by the lines of `str.splitlines`, which also end
    at a form feed, `\x85` or U+2028, and so put a change after one on the wrong line."""

    @property
    def lines(self):
        lines = self.source.split("\n")
        last = lines.pop()
        return tuple([line + "\n" for line in lines] + ([last] if last else []))


class _Workspace(Workspace):
    def _create_text_document(self, doc_uri, source=None, version=None, language_id=None):
        return _Document(doc_uri, source=source, version=version, language_id=language_id,
                         sync_kind=self._sync_kind, position_codec=self._position_codec)


class _Protocol(LanguageServerProtocol):
    @lsp_method(types.INITIALIZE)
    def lsp_initialize(self, params: types.InitializeParams):
        """pygls's initialize, but always in UTF-16, which positions.py counts (pygls would take
        the client's first choice: UTF-8 for Neovim and Helix), and with _Document's lines."""
        if params.capabilities.general is not None:
            params.capabilities.general.position_encodings = None
        result = yield from super().lsp_initialize(params)
        self._workspace.__class__ = _Workspace  # (no document is open yet)
        return result


class SdfServer(LanguageServer):
    """The server's state: the last check of each open document, and its pending one."""

    def __init__(self):
        super().__init__("sdflang", __version__, protocol_cls=_Protocol,
                         text_document_sync_kind=types.TextDocumentSyncKind.Incremental)
        self.checked: dict[str, diagnose.Checked] = {}
        self.pending: dict[str, asyncio.Task] = {}
        self.checker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="sdflang-check")
        self.views = navigate.Views(self._text_of)

    # ------------------------------------------------------------------ documents
    def document(self, uri: str):
        """The open document of `uri`, or None. pygls keys its documents by the URI unquoted
        (`my%20dir` as `my dir`), and editors quote theirs (VS Code even the `:` of a drive)."""
        return self.workspace.text_documents.get(unquote(uri))

    def document_at(self, path: Path):
        """The open document of the file `path` (by its own path, or through symbolic links:
        names.py reads files by their resolved paths), or None."""
        doc = self.document(uris.from_fs_path(str(path)))
        if doc is None:
            real = os.path.realpath(path)
            for d in self.workspace.text_documents.values():
                p = uri_path(d.uri)
                if p is not None and os.path.realpath(p) == real:
                    return d
        return doc

    def _text_of(self, path: Path) -> str | None:
        """The text of a file: the editor's buffer when it is open, else the disk's."""
        doc = self.document_at(path)
        if doc is not None:
            return doc.source
        try:
            return path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            return None

    def overlay(self) -> dict:
        out = {}
        for doc in self.workspace.text_documents.values():
            path = uri_path(doc.uri)  # (not the key: unquoted, a `%` in a path is lost)
            if path is not None and path.exists():
                out[diagnose.resolved(path)] = doc.source
        return out

    def schedule(self, uri: str, delay: float = DEBOUNCE) -> None:
        old = self.pending.pop(uri, None)
        if old is not None:
            old.cancel()
        self.pending[uri] = asyncio.get_running_loop().create_task(self._check(uri, delay))

    async def _check(self, uri: str, delay: float) -> None:
        try:
            await asyncio.sleep(delay)
            doc = self.document(uri)
            if doc is None:
                return
            version, text = doc.version, doc.source
            loop = asyncio.get_running_loop()
            overlay = self.overlay()
            result = await loop.run_in_executor(self.checker, diagnose.check, text,
                                                uri_path(uri), overlay)
            doc = self.document(uri)
            if doc is None or doc.version != version:
                return  # changed meanwhile: its own check is scheduled
            self.checked[uri] = result
            self.text_document_publish_diagnostics(types.PublishDiagnosticsParams(
                uri=uri, diagnostics=result.diagnostics, version=version))
            now = self.overlay()
            if (any(now.get(Path(f)) != overlay.get(Path(f)) for f in result.files)
                    and self.pending.get(uri) is asyncio.current_task()):
                # an import's buffer changed during the check, before `dependents` could know
                # this document reads it (its first check, or a new import): once more
                del self.pending[uri]  # (so that `schedule` does not cancel this task)
                self.schedule(uri)
        except asyncio.CancelledError:
            pass
        except Exception:  # noqa: BLE001 - never lost silently, never fatal
            self.report(f"checking {uri}")
        finally:
            if self.pending.get(uri) is asyncio.current_task():
                del self.pending[uri]

    def dependents(self, uri: str) -> list[str]:
        """The other open documents whose last check read the file of `uri` (the files a check
        read are named by their resolved paths: a folder opened through a symbolic link)."""
        path = uri_path(uri)
        if path is None:
            return []
        name = str(diagnose.resolved(path))
        return [u for u, c in self.checked.items() if u != uri and name in c.files]

    def workspace_files(self) -> list[Path]:
        """Where references and renames look: the .sdf files under the workspace's folders
        (MAX_FILES at most) and the open documents."""
        found: list[Path] = []
        for folder in self.workspace.folders.values():
            root = uri_path(folder.uri)
            if root is None:
                continue
            for dirpath, dirnames, filenames in os.walk(root):
                dirnames[:] = [d for d in dirnames if not d.startswith(".")
                               and d != "node_modules"]
                found += [Path(dirpath) / f for f in filenames if f.endswith(".sdf")]
                if len(found) > MAX_FILES:
                    break
        found += [p for d in self.workspace.text_documents.values()
                  if (p := uri_path(d.uri)) is not None]
        return list(dict.fromkeys(found))

    def report(self, what: str) -> None:
        self.window_log_message(types.LogMessageParams(
            type=types.MessageType.Error,
            message=f"sdflang: internal error while {what}:\n{traceback.format_exc()}"))


def guarded(what: str, empty=None):
    """A feature handler that answers `empty` (and logs the error) instead of failing; an
    answer that is an error on purpose (a refused rename) goes through."""
    def wrap(fn):
        @functools.wraps(fn)
        def handler(ls: SdfServer, params):
            try:
                return fn(ls, params)
            except navigate.RenameRefused:
                raise
            except Exception:  # noqa: BLE001 - an internal error, not the user's
                ls.report(what)
                return empty
        return handler
    return wrap


server = SdfServer()


@server.feature(types.TEXT_DOCUMENT_DID_OPEN)
def did_open(ls: SdfServer, params: types.DidOpenTextDocumentParams):
    ls.views.changed()
    ls.schedule(params.text_document.uri, 0)
    for uri in ls.dependents(params.text_document.uri):
        ls.schedule(uri)


@server.feature(types.TEXT_DOCUMENT_DID_CHANGE)
def did_change(ls: SdfServer, params: types.DidChangeTextDocumentParams):
    uri = params.text_document.uri
    ls.views.changed()
    ls.schedule(uri)
    for other in ls.dependents(uri):
        ls.schedule(other, 2 * DEBOUNCE)


@server.feature(types.TEXT_DOCUMENT_DID_SAVE)
def did_save(ls: SdfServer, params: types.DidSaveTextDocumentParams):
    ls.views.changed()
    for other in ls.dependents(params.text_document.uri):
        ls.schedule(other)


@server.feature(types.TEXT_DOCUMENT_DID_CLOSE)
def did_close(ls: SdfServer, params: types.DidCloseTextDocumentParams):
    uri = params.text_document.uri
    ls.views.changed()
    task = ls.pending.pop(uri, None)
    if task is not None:
        task.cancel()
    ls.checked.pop(uri, None)
    ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=uri, diagnostics=[]))
    for other in ls.dependents(uri):
        ls.schedule(other)


def _doc(ls: SdfServer, params):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return doc, Lines(doc.source)


@server.feature(types.TEXT_DOCUMENT_HOVER)
@guarded("answering a hover")
def on_hover(ls: SdfServer, params: types.HoverParams):
    doc, lines = _doc(ls, params)
    offset = lines.offset(params.position)
    found = hover.hover(ls.views.view(doc.uri, doc.source), offset, ls.checked.get(doc.uri))
    if found is None:
        return None
    text, (start, end) = found
    return types.Hover(contents=types.MarkupContent(kind=types.MarkupKind.Markdown, value=text),
                       range=lines.range(start, end))


@server.feature(types.TEXT_DOCUMENT_COMPLETION,
                types.CompletionOptions(trigger_characters=[".", "(", ",", "=", '"', "/", " "]))
@guarded("completing", empty=types.CompletionList(is_incomplete=False, items=[]))
def on_completion(ls: SdfServer, params: types.CompletionParams):
    doc, lines = _doc(ls, params)
    offset = lines.offset(params.position)
    view = ls.views.view(doc.uri, doc.source)
    ctx = complete.context(doc.source, offset)
    path = uri_path(doc.uri)
    found = complete.items(ctx, view.visible_at(offset), view.def_params(),
                           path.parent if path is not None else None)
    edit_range = lines.range(ctx.word_start, offset)
    for item in found:
        item.text_edit = types.TextEdit(range=edit_range, new_text=item.insert_text or item.label)
        if item.insert_text_format is None:
            item.insert_text = None
    return types.CompletionList(is_incomplete=False, items=found)


@server.feature(types.TEXT_DOCUMENT_DEFINITION)
@guarded("finding a definition")
def on_definition(ls: SdfServer, params: types.DefinitionParams):
    doc, lines = _doc(ls, params)
    return ls.views.definition(doc.uri, doc.source, lines.offset(params.position))


@server.feature(types.TEXT_DOCUMENT_REFERENCES)
@guarded("finding references")
def on_references(ls: SdfServer, params: types.ReferenceParams):
    doc, lines = _doc(ls, params)
    return ls.views.references(doc.uri, doc.source, lines.offset(params.position),
                               params.context.include_declaration, ls.workspace_files())


@server.feature(types.TEXT_DOCUMENT_PREPARE_RENAME)
@guarded("preparing a rename")
def on_prepare_rename(ls: SdfServer, params: types.PrepareRenameParams):
    doc, lines = _doc(ls, params)
    return ls.views.prepare_rename(doc.uri, doc.source, lines.offset(params.position))


@server.feature(types.TEXT_DOCUMENT_RENAME)
@guarded("renaming")
def on_rename(ls: SdfServer, params: types.RenameParams):
    doc, lines = _doc(ls, params)
    return ls.views.rename(doc.uri, doc.source, lines.offset(params.position), params.new_name,
                           ls.workspace_files())


@server.feature(types.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
@guarded("listing symbols", empty=[])
def on_symbols(ls: SdfServer, params: types.DocumentSymbolParams):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return ls.views.symbols(doc.uri, doc.source)


@server.feature(types.TEXT_DOCUMENT_FORMATTING)
@guarded("formatting")
def on_formatting(ls: SdfServer, params: types.DocumentFormattingParams):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return actions.format_edits(doc.source, doc.uri)


@server.feature(types.TEXT_DOCUMENT_CODE_ACTION,
                types.CodeActionOptions(code_action_kinds=[types.CodeActionKind.QuickFix]))
@guarded("offering quick fixes", empty=[])
def on_code_action(ls: SdfServer, params: types.CodeActionParams):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return actions.quick_fixes(doc.uri, doc.source, params.context.diagnostics)


@server.feature(types.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL,
                types.SemanticTokensLegend(token_types=list(navigate.TOKEN_TYPES),
                                           token_modifiers=list(navigate.TOKEN_MODIFIERS)))
@guarded("colouring names")
def on_semantic_tokens(ls: SdfServer, params: types.SemanticTokensParams):
    doc = ls.workspace.get_text_document(params.text_document.uri)
    return types.SemanticTokens(data=ls.views.semantic_tokens(doc.uri, doc.source))


class _Refusals(logging.Filter):
    """pygls logs every error answer with its traceback; a refused rename is no error."""

    def filter(self, record: logging.LogRecord) -> bool:
        exc = record.exc_info[1] if record.exc_info else None
        return not isinstance(exc, navigate.RenameRefused)


def main() -> int:
    """Serve over stdin/stdout until the client says exit."""
    logging.basicConfig(level=logging.WARNING)
    for name in ("pygls.protocol.json_rpc", "pygls.server"):
        logging.getLogger(name).addFilter(_Refusals())
    server.start_io()
    return 0
