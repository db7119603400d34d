"""Features thinner than the voxel: the primitives (and onion shells) whose smallest half size,
times the scale they are drawn at, is below the cell size, so that the lattice may miss them
(docs/geometry.md, "Thin features"). Sizes that depend on a param are skipped."""
from __future__ import annotations

import math

from .. import diagnostics as dg
from ..ir import Node


def _num(x):
    return float(x) if isinstance(x, (int, float)) else None


def _nums(xs):
    vals = [_num(x) for x in xs]
    return None if any(v is None for v in vals) else vals


def _min(*xs):
    xs = [x for x in xs if x is not None]
    return min(xs) if len(xs) else None


# op -> the smallest half size of the primitive from its args (None: unknown)
HALF_SIZE = {
    "sphere": lambda a: _num(a[0]),
    "box": lambda a: (lambda s: s and min(s) / 2)(_nums(a[0])),
    "torus": lambda a: _num(a[1]),
    "cylinder": lambda a: _min(_num(a[0]), (_num(a[1]) or math.inf) / 2),
    "capsule": lambda a: _num(a[2]),
    "cone": lambda a: (lambda r: r and _min(max(r[:2]), r[2] / 2))(_nums(a[:3])),
    "ellipsoid": lambda a: (lambda s: s and min(s))(_nums(a[0])),
    "octahedron": lambda a: (lambda s: s and s / math.sqrt(3))(_num(a[0])),
    "circle": lambda a: _num(a[0]),
    "rect": lambda a: (lambda s: s and min(s) / 2)(_nums(a[0])),
}


def features(scene, h: float) -> list:
    """ThinFeature warnings for `scene`'s shapes whose smallest half size is below `h`."""
    spans = getattr(scene, "spans", None) or {}
    found: dict = {}
    stack = [(scene.root, 1.0)]
    seen = set()
    while stack:
        node, scale = stack.pop()
        if not isinstance(node, Node) or (id(node), scale) in seen:
            continue
        seen.add((id(node), scale))
        size = None
        if node.op in HALF_SIZE:
            size = HALF_SIZE[node.op](node.args)
        elif node.op == "onion":
            size = _num(node.args[0])
        if size is not None and size * scale < h and node not in found:
            found[node] = size * scale
        child_scale = scale
        if node.op == "scale":
            s = _num(node.args[0])
            child_scale = None if s is None else scale * s
        elif node.op == "scale_axes":
            s = _nums(node.args[0])
            child_scale = None if s is None else scale * min(s)
        elif node.op == "round":  # rounding grows the shape: its children are no guide
            child_scale = None
        if child_scale is None:
            continue
        for c in node.children:
            stack.append((c, child_scale))
    out = []
    for node, size in sorted(found.items(), key=lambda kv: kv[1]):
        what = "an onion shell" if node.op == "onion" else f"this {node.op}"
        out.append(dg.ThinFeature(
            spans.get(node), f"{what} is thinner than the voxel: its smallest half size is "
            f"{size:.3g}, the voxel {h:.3g}, so the mesh may miss it or break it up",
            help=f"try --voxel {size / 2:.3g} or smaller"))
    return out
