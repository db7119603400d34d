"""Contours as SVG (docs/geometry.md, "Contours"), written whole or not at all.

- One `<path>` per colour, holding the closed subpaths (`M … Z`) of that colour's outlines, with
  `fill-rule="evenodd"`: a hole's outline takes the colour of the outline around it
  (contour._colors), so each filled region is one colour and even-odd fills exactly the inside
  of every region, however regions of other colours nest in its holes.
- The colours are the materials' linear RGB encoded as sRGB hex (image.linear_to_srgb).
- Coordinates are scene units, y negated (the scene's y points up, SVG's down), and the viewBox
  is the sampled box (x0, -y1, width, height) in those units; `width` and `height` give a
  display size, DISPLAY pixels along the longest side.
- Numbers are rounded to DECIMALS(h) decimal places (an error of at most h/200); each subpath
  is its first point then relative steps (`l dx dy …`) between the rounded points, so the
  rounding never accumulates.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..atomic import write_atomic
from ..image import linear_to_srgb

DISPLAY = 1000  # pixels along the longest side of the displayed picture


def decimals(h: float) -> int:
    """Decimal places that keep a coordinate within h / 200 of its value."""
    return max(0, math.ceil(-math.log10(h / 100)))


def _num(n: int, d: int) -> str:
    """The integer n (in units of 10^-d) as a short decimal: 1250 → `.0125` for d = 5."""
    if d == 0:
        return str(n)
    s = f"{abs(n):0{d + 1}d}"
    whole, frac = s[:-d].lstrip("0"), s[-d:].rstrip("0")
    text = whole + ("." + frac if frac else "") or "0"
    return "-" + text if n < 0 and text != "0" else text


def _value(x: float, d: int) -> str:
    return _num(int(round(x * 10 ** d)), d)


def hex_color(rgb) -> str:
    """Linear RGB (3,) as sRGB `#rrggbb`."""
    c = np.round(255 * linear_to_srgb(np.asarray(rgb, dtype=np.float64))).astype(int)
    return "#" + "".join(f"{v:02x}" for v in c)


def path_data(paths, d: int) -> str:
    """The `d` attribute of closed polylines (scene coordinates, y up) in SVG's (y down)."""
    scale = 10 ** d
    out = []
    for p in paths:
        q = np.round(np.asarray(p, dtype=np.float64) * (scale, -scale)).astype(np.int64)
        step = np.diff(q, axis=0)
        step = step[np.any(step != 0, axis=1)]
        nums = [_num(int(v), d) for v in step.ravel()]
        text = f"M{_num(int(q[0, 0]), d)} {_num(int(q[0, 1]), d)}"
        if nums:
            text += "l" + " ".join(nums)
        out.append((text + "Z").replace(" -", "-"))
    return "".join(out)


def svg_text(contours, h: float | None = None) -> str:
    """The SVG document of `contours` (types.Contours) sampled with cells of size h (default:
    its stats' `voxel`)."""
    d = decimals(h if h is not None else contours.stats["voxel"])
    (x0, y0), (x1, y1) = contours.box
    w, hh = x1 - x0, y1 - y0
    k = DISPLAY / max(w, hh)
    groups: dict = {}
    colors = contours.colors if contours.colors is not None else np.zeros((len(contours.paths), 3))
    for p, c in zip(contours.paths, colors):
        groups.setdefault(hex_color(c), []).append(p)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             f'<svg xmlns="http://www.w3.org/2000/svg" version="1.1" '
             f'width="{max(1, round(w * k))}" height="{max(1, round(hh * k))}" '
             f'viewBox="{_value(x0, d)} {_value(-y1, d)} {_value(w, d)} {_value(hh, d)}">']
    for color, ps in groups.items():
        lines.append(f'<path fill="{color}" fill-rule="evenodd" d="{path_data(ps, d)}"/>')
    lines.append("</svg>")
    return "\n".join(lines) + "\n"


def write_svg(path, contours, h: float | None = None) -> None:
    """Write `contours` to `path` as SVG, whole or not at all (atomic.write_atomic)."""
    text = svg_text(contours, h)
    write_atomic(Path(path), lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


WRITERS = {".svg": write_svg}
FORMATS = tuple(WRITERS)


def format_of(path) -> str | None:
    """The contour format of `path` by its extension (lower case), or None."""
    ext = Path(path).suffix.lower()
    return ext if ext in WRITERS else None
