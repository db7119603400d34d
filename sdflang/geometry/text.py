"""Numbers as ASCII text, a whole column at a time (the text mesh formats: OBJ, 3MF).

A row of text is a sequence of pieces: literal bytes, the same on every row, and columns of
numbers. Each column becomes a block of character slots (N, W) with a mask of the slots in use;
the blocks are laid side by side and the used slots read out row by row: no Python loop over
the rows, no per-number string formatting. Digits come four at a time from a table of the
10,000 four-digit strings.
"""
from __future__ import annotations

import math

import numpy as np

_FOUR = np.frombuffer("".join(f"{i:04d}" for i in range(10000)).encode(),
                      dtype=np.uint8).reshape(10000, 4).copy().view(np.uint32)[:, 0]


class Column:
    """Characters (N, W) uint8 and the mask of those in use ((N, W) or (1, W) bool), for one
    piece of a row."""

    def __init__(self, chars: np.ndarray, used: np.ndarray):
        self.chars, self.used = chars, used


def _padded(q: np.ndarray, width: int) -> np.ndarray:
    """The non-negative int64 `q` (< 10**width) as `width` decimal digits with leading zeros,
    (N, width) uint8."""
    groups = -(-width // 4)
    out = np.empty((len(q), groups), dtype=np.uint32)
    for g in range(groups):
        part = q // 10 ** (4 * (groups - 1 - g)) if g < groups - 1 else q
        out[:, g] = _FOUR[part % 10000]
    return out.view(np.uint8).reshape(len(q), 4 * groups)[:, 4 * groups - width:]


def _digits(q: np.ndarray) -> Column:
    """The decimal digits of the non-negative int64 `q`, without leading zeros ("0" for 0)."""
    top = int(q.max()) if q.size else 0
    width = len(str(top))
    count = np.ones(len(q), dtype=np.int8)
    for k in range(1, width):
        count += q >= 10 ** k
    return Column(_padded(q, width), np.arange(width) >= (width - count)[:, None])


def integers(values) -> Column:
    """Non-negative integers in decimal."""
    q = np.asarray(values, dtype=np.int64).ravel()
    if q.size and q.min() < 0:
        raise ValueError("integers() takes non-negative values")
    return _digits(q)


def hex6(values) -> Column:
    """Integers below 2**24 as six upper-case hexadecimal digits (#RRGGBB without the #)."""
    q = np.asarray(values, dtype=np.int64).ravel()
    shifts = np.arange(20, -1, -4, dtype=np.int64)
    chars = np.frombuffer(b"0123456789ABCDEF", dtype=np.uint8)[q[:, None] >> shifts & 15]
    return Column(chars, np.ones((1, 6), dtype=bool))


def decimals_for(values) -> int:
    """The number of decimals for writing float32 `values` in fixed point so that the rounding
    error is at most half float32's spacing at the largest |value| (what the values can hold at
    that size); negative for values so large that whole units are below that spacing."""
    values = np.asarray(values, dtype=np.float32)
    top = float(np.abs(values).max()) if values.size else 0.0
    if top == 0.0:
        return 0
    spacing = float(np.spacing(np.float32(top)))
    return math.ceil(-math.log10(spacing))


def fixed(values, decimals: int) -> list[Column]:
    """Finite floats in fixed point with `decimals` digits after the point, trailing zeros (and
    a point with nothing after it) dropped, "-" for negative values ("-0" never). Outside
    0..15 decimals (values so large or so small that the digits would not fit an int64) they
    are rounded to units of 10**-decimals and written as `Ne<-decimals>`."""
    x = np.asarray(values, dtype=np.float64).ravel()
    if not 0 <= decimals <= 15:
        q = np.rint(x / 10.0 ** -decimals).astype(np.int64)
        return [_sign(q), _digits(np.abs(q)), literal(f"e{-decimals}".encode(), len(q))]
    q = np.rint(x * 10.0 ** decimals).astype(np.int64)
    a = np.abs(q)
    whole = _digits(a // 10 ** decimals)
    if decimals == 0:
        return [_sign(q), whole]
    frac = a % 10 ** decimals
    trailing = np.zeros(len(q), dtype=np.int8)
    for k in range(1, decimals + 1):
        trailing += frac % 10 ** k == 0
    point = Column(np.full((1, 1), ord("."), dtype=np.uint8), (trailing < decimals)[:, None])
    digits = Column(_padded(frac, decimals),
                    np.arange(decimals) < (decimals - trailing)[:, None])
    return [_sign(q), whole, point, digits]


def _sign(q: np.ndarray) -> Column:
    return Column(np.full((1, 1), ord("-"), dtype=np.uint8), (q < 0)[:, None])


def literal(text: bytes, n: int) -> Column:
    """The same bytes on each of `n` rows."""
    return Column(np.frombuffer(text, dtype=np.uint8)[None, :],
                  np.ones((1, len(text)), dtype=bool))


def rows(pieces: list, n: int) -> bytes:
    """`n` rows, each the concatenation of `pieces` (bytes, a Column of n rows, or a list of
    Columns). The slots not in use are set to NUL and deleted from the text in one pass (a
    NUL is never part of the text)."""
    if n == 0:
        return b""
    cols = []
    for p in pieces:
        if isinstance(p, bytes):
            cols.append(literal(p, n))
        elif isinstance(p, Column):
            cols.append(p)
        else:
            cols.extend(p)
    width = sum(c.chars.shape[1] for c in cols)
    chars = np.empty((n, width), dtype=np.uint8)
    at = 0
    for c in cols:
        w = c.chars.shape[1]
        np.multiply(c.chars, c.used, out=chars[:, at:at + w])
        at += w
    return chars.tobytes().translate(None, b"\0")
