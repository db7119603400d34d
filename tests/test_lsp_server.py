"""The language server's dealings with pygls, in process (tests/test_lsp.py drives it end to
end): the position encoding it negotiates."""
from __future__ import annotations

from lsprotocol import types
from pytest_lsp import client_capabilities

from sdflang.lsp import server


def test_positions_are_utf16_whatever_encoding_the_client_prefers():
    # Neovim and Helix list UTF-8 first; positions.py counts UTF-16 code units
    ls = server.SdfServer()
    caps = client_capabilities("neovim")
    assert caps.general.position_encodings[0] == "utf-8"
    init = ls.protocol.lsp_initialize(types.InitializeParams(capabilities=caps,
                                                              root_uri="file:///tmp"))
    try:
        next(init)
    except StopIteration as done:
        result = done.value
    assert result.capabilities.position_encoding == types.PositionEncodingKind.Utf16
    assert ls.workspace.position_encoding == types.PositionEncodingKind.Utf16
