"""Numbers as ASCII text, a whole column at a time (the text mesh formats: OBJ, 3MF).

A row of text is a sequence of pieces: literal bytes, the same on every row, and columns of
numbers. Every piece is held as 8-byte words, its text padded with NUL bytes: a column of N
numbers is an (N, k) uint64 array. The pieces are laid side by side in one (N, K) array of
words and the NULs deleted from its bytes in one pass, which leaves the rows: no Python loop
over the rows and no per-number formatting. Digits come four at a time from a table of the
10,000 four-digit strings, and a column of indices is gathered from the text of 0..n-1, made
once (`counting`).
"""
from __future__ import annotations

import math

import numpy as np

_FOUR = np.frombuffer("".join(f"{i:04d}" for i in range(10000)).encode(),
                      dtype=np.uint8).reshape(10000, 4).copy().view(np.uint32)[:, 0]


def _words(chars: np.ndarray) -> np.ndarray:
    """(N, W) uint8 characters, NUL where unused, as (N, ceil(W/8)) uint64 words."""
    n, w = chars.shape
    k = -(-w // 8)
    out = np.zeros((n, 8 * k), dtype=np.uint8)
    out[:, :w] = chars
    return out.view(np.uint64)


def _padded(q: np.ndarray, width: int) -> np.ndarray:
    """The non-negative int64 `q` (< 10**width) as `width` decimal digits with leading zeros,
    (N, width) uint8."""
    groups = -(-width // 4)
    out = np.empty((len(q), groups), dtype=np.uint32)
    for g in range(groups):
        part = q // 10 ** (4 * (groups - 1 - g)) if g < groups - 1 else q
        out[:, g] = _FOUR[part % 10000]
    return out.view(np.uint8).reshape(len(q), 4 * groups)[:, 4 * groups - width:]


def _digits(q: np.ndarray) -> np.ndarray:
    """The decimal digits of the non-negative int64 `q` without leading zeros ("0" for 0),
    right-aligned: (N, W) uint8 with NUL before the digits."""
    top = int(q.max()) if q.size else 0
    width = len(str(top))
    lead = np.full(len(q), width - 1, dtype=np.int8)  # the leading zeros to blank
    for k in range(1, width):
        lead -= q >= 10 ** k
    chars = _padded(q, width)
    return chars * (np.arange(width) >= lead[:, None])


def integers(values) -> np.ndarray:
    """Non-negative integers in decimal, as words."""
    q = np.asarray(values, dtype=np.int64).ravel()
    if q.size and q.min() < 0:
        raise ValueError("integers() takes non-negative values")
    return _words(_digits(q))


def counting(n: int, start: int = 0) -> np.ndarray:
    """The text of start, start+1, …, start+n-1 as words: index it with a column of indices
    (`counting(V)[faces[:, 0]]`) for that column's text."""
    return integers(np.arange(start, start + max(n, 1)))


def hex6(values) -> np.ndarray:
    """Integers below 2**24 as six upper-case hexadecimal digits (#RRGGBB without the #)."""
    q = np.asarray(values, dtype=np.int64).ravel()
    shifts = np.arange(20, -1, -4, dtype=np.int64)
    return _words(np.frombuffer(b"0123456789ABCDEF", dtype=np.uint8)[q[:, None] >> shifts & 15])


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


def fixed(values, decimals: int) -> np.ndarray:
    """Finite floats in fixed point with `decimals` digits after the point, trailing zeros (and
    a point with nothing after it) dropped, "-" for negative values ("-0" never), as words.
    Outside 0..15 decimals (values so large or so small that the digits would not fit an
    int64) they are rounded to units of 10**-decimals and written as `Ne<-decimals>`."""
    x = np.asarray(values, dtype=np.float64).ravel()
    exponent = not 0 <= decimals <= 15
    q = np.rint(x / 10.0 ** -decimals if exponent else x * 10.0 ** decimals).astype(np.int64)
    a = np.abs(q)
    whole = _digits(a if exponent or decimals == 0 else a // 10 ** decimals)
    tail = np.zeros((len(q), 0), dtype=np.uint8)
    if exponent:
        tail = np.broadcast_to(np.frombuffer(f"e{-decimals}".encode(), dtype=np.uint8),
                               (len(q), len(f"e{-decimals}")))
    elif decimals:
        frac = a % 10 ** decimals
        trailing = np.zeros(len(q), dtype=np.int8)
        for k in range(1, decimals + 1):
            trailing += frac % 10 ** k == 0
        point = np.where(trailing < decimals, np.uint8(ord(".")), np.uint8(0))[:, None]
        digits = _padded(frac, decimals) * (np.arange(decimals) < (decimals - trailing)[:, None])
        tail = np.concatenate([point, digits], axis=1)
    sign = np.where(q < 0, np.uint8(ord("-")), np.uint8(0))[:, None]
    return _words(np.concatenate([sign, whole, tail], axis=1))


def literal(text: bytes) -> np.ndarray:
    """The same bytes on every row, as a (1, k) row of words."""
    if b"\0" in text:
        raise ValueError("text pieces cannot hold NUL")
    return _words(np.frombuffer(text, dtype=np.uint8)[None, :])


def rows(pieces: list, n: int) -> bytes:
    """`n` rows, each the concatenation of `pieces` (bytes, or (n, k) words)."""
    if n == 0:
        return b""
    merged = []  # neighbouring literals as one: fewer words of padding
    for p in pieces:
        if isinstance(p, bytes) and merged and isinstance(merged[-1], bytes):
            merged[-1] += p
        else:
            merged.append(p)
    cols = [literal(p) if isinstance(p, bytes) else p for p in merged]
    out = np.empty((n, sum(c.shape[1] for c in cols)), dtype=np.uint64)
    at = 0
    for c in cols:
        out[:, at:at + c.shape[1]] = c
        at += c.shape[1]
    return out.tobytes().translate(None, b"\0")
