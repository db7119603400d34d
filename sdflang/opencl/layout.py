"""The uniform buffer U's header: one table of its fields, from which come the `#define U_…`
offsets every program starts with (kernels/prelude.cl, kernels/trace.cl and kernels/tape.cl
read U by them), the offsets the host writes (program.uniforms) and the layout the standalone
file's header describes. The scene's own slots follow at SCENE_BASE (codegen.py)."""
from __future__ import annotations

from typing import NamedTuple

from .codegen import SCENE_BASE

LIGHT_STRIDE = 8  # floats per light


class Field(NamedTuple):
    name: str  # U_<name> in the kernels
    at: int
    size: int
    doc: str

    @property
    def slice(self) -> slice:
        return slice(self.at, self.at + self.size)


def _fields(rows) -> dict[str, Field]:
    out, at = {}, 0
    for row in rows:
        name, size, doc, *fixed = row
        at = fixed[0] if fixed else at
        out[name] = Field(name, at, size, doc)
        at += size
    return out


# (name, floats, doc[, fixed offset])
FIELDS: dict[str, Field] = _fields((
    ("EYE", 3, "eye"),
    ("FWD", 3, "forward (unit)"),
    ("RIGHT", 3, "right (unit)"),
    ("UP", 3, "up (unit, orthogonal to forward)"),
    ("TAN", 1, "tan(fov/2)"),
    ("EPS", 1, "epsilon"),
    ("TMAX", 1, "max distance"),
    ("SHADOWS", 1, "shadows (0 none, 1 hard, 2 soft)"),
    ("SOFT", 1, "shadow softness"),
    ("AMBIENT", 1, "ambient"),
    ("BG_TOP", 3, "background top"),
    ("BG_BOTTOM", 3, "background bottom"),
    ("NLIGHTS", 1, "number of lights"),
    ("AO", 1, "ambient occlusion on"),
    ("FOG", 1, "fog density"),
    ("CONTRACT", 1, "1 for the contract's distances (set it for eval_dist/eval_color; 0, the "
                    "tracer's tighter bounds outside groups' boxes, for render)"),
    ("FLAT", 4, "a 2D scene without a camera, shown flat: the window's centre xy and "
                "half-extents (half-height max([31], [30]*H/W); either half-extent > 0: flat)"),
    ("LIGHTS", 8 * LIGHT_STRIDE, f"light i at +{LIGHT_STRIDE}*i: kind (0 directional, 1 point), "
                                 "xyz (unit vector towards the light, or position), "
                                 "rgb * intensity", 32),
    ("ESC", 1, "1: shadow rays may stop early (the block up to U_FLOOR)", 96),
    ("ESC_BOX", 1, "1: the top-level bounded shapes have a box"),
    ("ESC_LO", 3, "its lo corner"),
    ("ESC_HI", 3, "its hi corner"),
    ("ESC_PLANES", 1, "number of top-level planes"),
    ("ESC_PLANE", 24, "plane i at +4*i: its unit normal and offset"),
    ("ABOVE", 1, "1: soft shadow rays may stop too (the top-level shapes are never nearer "
                 "than their boxes)"),
    ("SPANS", 1, "1: primary rays march only inside the box and land on the planes (the same "
                 "condition)"),
    ("FLOOR", 1, "1: shadow rays take the one plane's steps in one go"),
))
HEADER_SIZE = max(f.at + f.size for f in FIELDS.values())
assert HEADER_SIZE <= SCENE_BASE, "the header overlaps the scene's slots"


def defines() -> str:
    """The `#define U_…` lines every program starts with."""
    lines = [f"#define U_{f.name} {f.at}" for f in FIELDS.values()]
    lines += [f"#define LIGHT_STRIDE {LIGHT_STRIDE}", f"#define U_SCENE {SCENE_BASE}"]
    return "\n".join(lines) + "\n"


def describe(prefix: str = "//   ") -> str:
    """The layout as comment lines, one field a line."""
    rows = []
    for f in FIELDS.values():
        where = f"[{f.at}]" if f.size == 1 else f"[{f.at}:{f.at + f.size}]"
        rows.append(f"{prefix}{where} U_{f.name}: {f.doc}")
    return "\n".join(rows)
