"""Offsets in a text <-> LSP positions: lines end at `\\n` (as diagnostics count them, a `\\r`
before it is part of the line), and a position's character is counted in UTF-16 code units
(the protocol's default encoding; an astral character is two)."""
from __future__ import annotations

import bisect

from lsprotocol import types


class Lines:
    """The line starts of one text, to convert offsets (code points) and positions."""

    def __init__(self, text: str):
        self.text = text
        self.starts = [0]
        find = text.find
        i = find("\n")
        while i >= 0:
            self.starts.append(i + 1)
            i = find("\n", i + 1)

    def position(self, offset: int) -> types.Position:
        offset = max(0, min(offset, len(self.text)))
        line = bisect.bisect_right(self.starts, offset) - 1
        start = self.starts[line]
        return types.Position(line=line, character=units(self.text[start:offset]))

    def range(self, start: int, end: int) -> types.Range:
        return types.Range(start=self.position(start), end=self.position(max(start, end)))

    def offset(self, pos: types.Position) -> int:
        """The offset of a client's position; a line or character past the end is clamped."""
        if pos.line >= len(self.starts):
            return len(self.text)
        start = self.starts[pos.line]
        end = self.starts[pos.line + 1] - 1 if pos.line + 1 < len(self.starts) else len(self.text)
        if self.text[start:end].isascii():
            return min(start + pos.character, end)
        n = 0
        for i in range(start, end):
            if n >= pos.character:
                return i
            n += 2 if ord(self.text[i]) > 0xFFFF else 1
        return end


def units(s: str) -> int:
    """The length of `s` in UTF-16 code units."""
    if s.isascii():
        return len(s)
    return len(s) + sum(1 for ch in s if ord(ch) > 0xFFFF)
