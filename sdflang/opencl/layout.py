"""The uniform buffer U: one table of its fields, from which come the `#define U_…` offsets
every program starts with (kernels/prelude.cl, field.cl, trace.cl and tape.cl read U by them),
the buffer the host packs (`pack`, from program.field_values and program.frame_values) and the
layout the standalone file's header describes (`describe`).

U has two parts. The field's part is what every kernel that evaluates the scene reads:
U_CONTRACT and the scene's own param-dependent slots from U_SCENE (codegen.py; the tape engine
carries its values in its buffer T instead). The frame's part is the tracer's alone (camera,
render settings, background, lights, the escape block, the flat view): a field job (eval_*,
the lattice, the gradient) packs only the field's part and leaves the frame's zero, so it never
computes a camera or a light.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .codegen import SCENE_BASE

LIGHT_STRIDE = 8  # floats per light
PARTS = ("field", "frame")


class Field(NamedTuple):
    name: str  # U_<name> in the kernels
    at: int
    size: int
    doc: str
    part: str  # "field" or "frame"

    @property
    def slice(self) -> slice:
        return slice(self.at, self.at + self.size)


def _fields(parts) -> dict[str, Field]:
    out, at = {}, 0
    for part, rows in parts:
        for row in rows:
            name, size, doc, *fixed = row
            at = fixed[0] if fixed else at
            out[name] = Field(name, at, size, doc, part)
            at += size
    return out


# (name, floats, doc[, fixed offset]), the field's part first
FIELD_PART = (
    ("CONTRACT", 1, "1 for the contract's distances (the field's kernels); 0, the tracer's "
                    "tighter bounds outside groups' boxes, for render"),
)
FRAME_PART = (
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
    ("FLAT", 4, "a 2D scene without a camera, shown flat: the window's centre xy and "
                "half-extents (half-height max([+3], [+2]*H/W); either half-extent > 0: flat)"),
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
    ("MARCH", 1, "march (0 sphere tracing, 1 fixed steps with bisection)"),
    ("STEP", 1, "the fixed march's step"),
    ("ROW0", 1, "the image row the pixel buffers start at (0; a band of a frame rendered "
                "alone, as a cluster's tile: its first row)"),
    ("WIDE", 1, "1: the tape engine runs the steps of a work-item's packets in one "
                "interpreter run (kernels/tape_run.cl's wide copy; 0 one by one, for tests)"),
)
FIELDS: dict[str, Field] = _fields((("field", FIELD_PART), ("frame", FRAME_PART)))
HEADER_SIZE = max(f.at + f.size for f in FIELDS.values())
assert HEADER_SIZE <= SCENE_BASE, "the header overlaps the scene's slots"
assert all(a.at + a.size <= b.at for a, b in zip(FIELDS.values(), list(FIELDS.values())[1:])), \
    "the fields overlap"


def defines() -> str:
    """The `#define U_…` lines every program starts with."""
    lines = [f"#define U_{f.name} {f.at}" for f in FIELDS.values()]
    lines += [f"#define LIGHT_STRIDE {LIGHT_STRIDE}", f"#define U_SCENE {SCENE_BASE}"]
    return "\n".join(lines) + "\n"


def pack(values: dict, slots=(), parts=PARTS) -> np.ndarray:
    """U as float32: `values` (field name -> its floats, a field's first floats when shorter;
    LIGHTS may hold several lights) put at the table's offsets, the scene's `slots` (floats)
    from U_SCENE, everything else 0. Only fields of `parts` may be given (KeyError else)."""
    u = np.zeros(SCENE_BASE + len(slots), dtype=np.float64)
    for name, v in values.items():
        f = FIELDS[name]
        if f.part not in parts:
            raise KeyError(f"U_{name} is the {f.part}'s, not in {parts}")
        v = np.asarray(v, dtype=np.float64).ravel()
        if len(v) > f.size:
            raise ValueError(f"{len(v)} values for U_{name} of {f.size}")
        u[f.at:f.at + len(v)] = v
    u[SCENE_BASE:] = np.asarray(slots, dtype=np.float64)
    with np.errstate(over="ignore"):  # none is beyond float32 (float32.py): else inf
        return u.astype(np.float32)


def describe(prefix: str = "//   ", slots: str | None = None) -> str:
    """The layout as comment lines, one field a line, by part; `slots`: what to say of the
    scene's slots (their values), or nothing of them."""
    rows = []
    for part in PARTS:
        rows.append(f"{prefix}the {part}'s part" + (" (every kernel):" if part == "field" else
                                                     " (render only; 0 for the others):"))
        for f in FIELDS.values():
            if f.part == part:
                where = f"[{f.at}]" if f.size == 1 else f"[{f.at}:{f.at + f.size}]"
                rows.append(f"{prefix}  {where} U_{f.name}: {f.doc}")
        if part == "field" and slots is not None:
            rows.append(f"{prefix}  [{SCENE_BASE}:] U_SCENE: the scene's param-dependent "
                        f"values, at the default params: {slots}")
    return "\n".join(rows)
