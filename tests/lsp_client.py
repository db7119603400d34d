"""A language client for the tests and the benchmark: `sdflang lsp` started over stdio, driven
by pytest-lsp's client (which keeps the diagnostics and log messages the server sends), with
offsets in place of positions."""
from __future__ import annotations

import asyncio
import os
import sys
from pathlib import Path

from lsprotocol import types
from pygls import uris
from pygls.protocol import default_converter
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities
from pytest_lsp.client import DEFAULT_CLIENT_FEATURES, register_lsp_features

from sdflang.lsp.positions import Lines

ROOT = Path(__file__).resolve().parent.parent


class Session:
    """One server and the documents this client has open (uri -> [version, text])."""

    def __init__(self, client):
        self.client = client
        self.docs: dict[str, list] = {}
        self.published: dict[str, list] = {}  # uri -> [(version, diagnostics), …]
        self._waiters: list = []

        def on_diagnostics(client: LanguageClient, params: types.PublishDiagnosticsParams):
            diagnostics = list(params.diagnostics)
            client.diagnostics[params.uri] = diagnostics
            self.published.setdefault(params.uri, []).append((params.version, diagnostics))
            for w in list(self._waiters):
                uri, version, fut = w
                if uri == params.uri and (version is None or params.version == version):
                    if not fut.done():
                        fut.set_result(diagnostics)
                    self._waiters.remove(w)

        register_lsp_features(client, {**DEFAULT_CLIENT_FEATURES,
                                       types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS: on_diagnostics})

    @classmethod
    async def start(cls, root: Path) -> "Session":
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        config = ClientServerConfig(server_command=[sys.executable, "-m", "sdflang", "lsp"],
                                    server_env=env, client_factory=lambda: LanguageClient(
                                        converter_factory=default_converter))
        client = await config.start()
        session = cls(client)
        await client.initialize_session(types.InitializeParams(
            capabilities=client_capabilities("visual-studio-code"),
            root_uri=uris.from_fs_path(str(root)),
            workspace_folders=[types.WorkspaceFolder(uri=uris.from_fs_path(str(root)),
                                                     name=root.name)]))
        return session

    async def stop(self) -> None:
        await self.client.shutdown_session()
        await self.client.stop()

    def errors_logged(self) -> list[str]:
        return [m.message for m in self.client.log_messages
                if m.type == types.MessageType.Error]

    # ------------------------------------------------------------------ documents
    def open(self, path: Path, text: str | None = None) -> str:
        uri = uris.from_fs_path(str(path))
        text = path.read_text(encoding="utf-8") if text is None else text
        self.docs[uri] = [1, text]
        self.published.pop(uri, None)  # what an earlier opening was told
        self.client.diagnostics.pop(uri, None)
        self.client.text_document_did_open(types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="sdf", version=1,
                                                 text=text)))
        return uri

    def close(self, uri: str) -> None:
        self.docs.pop(uri)
        self.client.text_document_did_close(types.DidCloseTextDocumentParams(
            text_document=types.TextDocumentIdentifier(uri=uri)))

    def edit(self, uri: str, start: int, end: int, new: str) -> int:
        """Replace [start, end) of the document by `new` (an incremental change)."""
        doc = self.docs[uri]
        lines = Lines(doc[1])
        rng = lines.range(start, end)
        doc[0] += 1
        doc[1] = doc[1][:start] + new + doc[1][end:]
        self.client.text_document_did_change(types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=doc[0]),
            content_changes=[types.TextDocumentContentChangePartial(range=rng, text=new)]))
        return doc[0]

    def replace(self, uri: str, text: str) -> int:
        return self.edit(uri, 0, len(self.docs[uri][1]), text)

    async def diagnostics(self, uri: str, version: int | None = None, timeout: float = 20):
        """The diagnostics published for `uri` at `version` (the newest text by default)."""
        version = self.docs[uri][0] if version is None else version
        for v, d in reversed(self.published.get(uri, [])):
            if v == version:
                return d
        fut = asyncio.get_running_loop().create_future()
        self._waiters.append((uri, version, fut))
        return await asyncio.wait_for(fut, timeout)

    def position(self, uri: str, offset: int) -> types.Position:
        return Lines(self.docs[uri][1]).position(offset)

    def offset(self, uri: str, pos: types.Position) -> int:
        return Lines(self.docs[uri][1]).offset(pos)

    def at(self, uri: str, needle: str, nth: int = 0, delta: int = 0) -> types.Position:
        """The position of the nth occurrence of `needle` in the document (plus `delta`)."""
        text, i = self.docs[uri][1], -1
        for _ in range(nth + 1):
            i = text.index(needle, i + 1)
        return self.position(uri, i + delta)

    def ident(self, uri: str):
        return types.TextDocumentIdentifier(uri=uri)

    # ------------------------------------------------------------------ requests
    async def hover(self, uri, pos):
        return await self.client.text_document_hover_async(
            types.HoverParams(text_document=self.ident(uri), position=pos))

    async def completion(self, uri, pos):
        return await self.client.text_document_completion_async(
            types.CompletionParams(text_document=self.ident(uri), position=pos))

    async def definition(self, uri, pos):
        return await self.client.text_document_definition_async(
            types.DefinitionParams(text_document=self.ident(uri), position=pos))

    async def references(self, uri, pos, declaration=True):
        return await self.client.text_document_references_async(types.ReferenceParams(
            text_document=self.ident(uri), position=pos,
            context=types.ReferenceContext(include_declaration=declaration)))

    async def rename(self, uri, pos, new_name):
        return await self.client.text_document_rename_async(types.RenameParams(
            text_document=self.ident(uri), position=pos, new_name=new_name))

    async def symbols(self, uri):
        return await self.client.text_document_document_symbol_async(
            types.DocumentSymbolParams(text_document=self.ident(uri)))

    async def formatting(self, uri):
        return await self.client.text_document_formatting_async(types.DocumentFormattingParams(
            text_document=self.ident(uri),
            options=types.FormattingOptions(tab_size=2, insert_spaces=True)))

    async def code_actions(self, uri, diagnostics):
        rng = diagnostics[0].range if diagnostics else types.Range(
            start=types.Position(line=0, character=0), end=types.Position(line=0, character=0))
        return await self.client.text_document_code_action_async(types.CodeActionParams(
            text_document=self.ident(uri), range=rng,
            context=types.CodeActionContext(diagnostics=list(diagnostics))))

    async def semantic_tokens(self, uri):
        return await self.client.text_document_semantic_tokens_full_async(
            types.SemanticTokensParams(text_document=self.ident(uri)))


def apply_edits(text: str, edits) -> str:
    """`text` with LSP TextEdits applied (non-overlapping; applied from the last)."""
    lines = Lines(text)
    spans = sorted(((lines.offset(e.range.start), lines.offset(e.range.end), e.new_text)
                    for e in edits), reverse=True)
    for start, end, new in spans:
        text = text[:start] + new + text[end:]
    return text


def random_edit(rng, text: str, pieces) -> tuple[int, int, str]:
    """A random keystroke-like edit of `text`: an insertion of a piece (a character, a
    token, a fragment of the text itself) or a deletion of up to a dozen characters, at a
    random position."""
    pos = rng.randrange(len(text) + 1)
    if text and rng.random() < 0.45:
        end = min(len(text), pos + rng.randint(1, 12))
        return pos, end, ""
    if rng.random() < 0.3 and text:
        a = rng.randrange(len(text))
        return pos, pos, text[a:a + rng.randint(1, 20)]
    return pos, pos, rng.choice(pieces)
