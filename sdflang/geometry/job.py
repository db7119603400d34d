"""What every geometry command and API call shares: the box it samples (the scene's own, or the
one given), the cell size, and their checks (docs/geometry.md, "Box and cell size").

- The box is `bounds` when given, else the scene's box grown by MARGIN cells on every side
  (so that no surface touches it); a scene without a finite box (a plane, an infinite
  repetition, a size that depends on a param) needs `bounds`.
- The cell size is `voxel`, or the box's longest side over `resolution` cells (default
  DEFAULT_RESOLUTION); at most MAX_RESOLUTION cells along the longest side, and, for a job
  whose positions are float32 (OpenCL's samples, a mesh's vertices), no finer than float32
  resolves at the box's coordinates (F32_CELLS, MIN_VOXEL).
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from .. import diagnostics as dg
from .lattice import Lattice, lattice_for

MARGIN = 2  # cells around the scene's own box
DEFAULT_RESOLUTION = {3: 256, 2: 1024}
MAX_RESOLUTION = {3: 4096, 2: 65536}
F32_CELLS = 8  # float32 spacings a cell spans at least (so a vertex sits within 1/8 cell)
MIN_VOXEL = 1e-12


def _usage(message: str, help: str | None = None) -> dg.SdfError:
    return dg.SdfError([dg.UsageErr(None, message, help=help)])


def parse_bounds(text: str, dim: int) -> tuple:
    """`X0,Y0,Z0,X1,Y1,Z1` (`X0,Y0,X1,Y1` in 2D) as (lo, hi); SdfError (usage) otherwise."""
    form = "X0,Y0,Z0,X1,Y1,Z1" if dim == 3 else "X0,Y0,X1,Y1"
    parts = [s.strip() for s in str(text).split(",")]
    try:
        xs = [float(s) for s in parts]
    except ValueError:
        xs = []
    if len(xs) != 2 * dim or not all(math.isfinite(x) for x in xs):
        raise _usage(f"--bounds takes {2 * dim} numbers, {form}, not `{dg.printable(text)}`")
    return check_box((tuple(xs[:dim]), tuple(xs[dim:])), dim)


def check_box(box, dim: int) -> tuple:
    """`box` as (lo, hi) tuples of floats: given as (lo, hi) or as the 2*dim numbers of
    --bounds, (x0, y0, z0, x1, y1, z1); SdfError (usage) for anything else."""
    form = "((x0, y0, z0), (x1, y1, z1))" if dim == 3 else "((x0, y0), (x1, y1))"
    try:
        flat = np.asarray(box, dtype=np.float64)
    except (TypeError, ValueError):
        flat = None
    if flat is None or flat.size != 2 * dim or flat.ndim not in (1, 2) or \
            (flat.ndim == 2 and flat.shape != (2, dim)):
        raise _usage(f"the bounds of a {dim}D scene are {form}, or their {2 * dim} numbers "
                     f"in that order, not {dg.printable(repr(box))}")
    flat = flat.reshape(2, dim)
    lo, hi = tuple(float(x) for x in flat[0]), tuple(float(x) for x in flat[1])
    if not all(math.isfinite(x) and abs(x) <= 1e30 for x in lo + hi):
        raise _usage("the bounds must be finite numbers (at most 1e30 in size)")
    if any(b <= a for a, b in zip(lo, hi)):
        raise _usage("the bounds are empty: each upper coordinate must be above the lower one",
                     help="give the lower corner first, then the upper")
    return lo, hi


def job_lattice(scene, box=None, voxel: float | None = None,
                resolution: int | None = None, float32: bool = True) -> Lattice:
    """The lattice of a geometry job on `scene` (see the module's docstring). `box` is (lo, hi)
    or None (the scene's own); SdfError (usage) for what cannot be sampled. `float32`: whether
    the job's positions are float32 (an OpenCL field's samples, a mesh's vertices), so that
    the cell must be one float32 resolves in the box (_check_float32)."""
    from .. import bounds

    dim = scene.dim
    for name, value in (("voxel size", voxel), ("resolution", resolution)):
        if value is not None and (isinstance(value, bool) or
                                  not isinstance(value, numbers.Real)):
            raise _usage(f"the {name} is a number, not {dg.printable(repr(value))}")
    if voxel is not None and resolution is not None:
        raise _usage("give the cell size either as --voxel or as --resolution, not both")
    if resolution is not None:
        if int(resolution) != resolution or not 1 <= resolution <= MAX_RESOLUTION[dim]:
            raise _usage(f"the resolution must be a whole number of cells from 1 to "
                         f"{MAX_RESOLUTION[dim]}, not {resolution:g}")
        resolution = int(resolution)
    if voxel is not None and not (math.isfinite(voxel) and voxel > 0):
        raise _usage(f"the voxel size must be a positive number, not {voxel:g}")
    own = box is None
    if own:
        info = bounds.info(scene.root)
        if info.box is None or not bounds.finite(info.box):
            raise _usage(*_no_box(scene))
        box = check_box(info.box, dim)
    else:
        box = check_box(box, dim)
    longest = max(b - a for a, b in zip(*box))
    if voxel is None:
        n = resolution or DEFAULT_RESOLUTION[dim]
        if own:  # the margin's cells are part of the resolution: n cells span the grown box
            if n <= 2 * MARGIN:
                raise _usage(f"the resolution must be above {2 * MARGIN} cells for the scene's "
                             f"own box (it keeps {MARGIN} cells around the shapes)")
            voxel = longest / (n - 2 * MARGIN)
        else:
            voxel = longest / n
    elif voxel > longest:
        raise _usage(f"the voxel size {voxel:g} is larger than the box (its longest side is "
                     f"{longest:g})", help=f"try --voxel {longest / 64:.3g}")
    if own:
        box = (tuple(a - MARGIN * voxel for a in box[0]), tuple(b + MARGIN * voxel for b in box[1]))
        longest += 2 * MARGIN * voxel
    if longest / voxel > MAX_RESOLUTION[dim] * (1 + 1e-9):
        raise _usage(f"the voxel size {voxel:g} makes {math.ceil(longest / voxel)} cells along "
                     f"the box's longest side (at most {MAX_RESOLUTION[dim]})",
                     help=f"try --voxel {longest / MAX_RESOLUTION[dim]:.3g} or larger")
    _check_fine(box, voxel, float32)
    return lattice_for(box, dim, voxel=voxel)


def _check_fine(box, voxel: float, float32: bool) -> None:
    """A usage error for a cell below MIN_VOXEL (its square underflows float32), or, when the
    job's positions are float32 (the OpenCL field makes its samples in float32; a mesh's
    vertices are float32), one below F32_CELLS of float32's spacing at the box's farthest
    coordinate, which float32 cannot resolve."""
    if voxel < MIN_VOXEL:
        raise _usage(f"the voxel size {voxel:g} is below {MIN_VOXEL:g}",
                     help="scale the scene up, or give a larger voxel")
    far = max(abs(x) for x in box[0] + box[1])
    finest = F32_CELLS * float(np.spacing(np.float32(far)))
    if float32 and voxel < finest:
        raise _usage(f"the voxel size {voxel:g} is finer than float32 resolves in this box "
                     f"(its coordinates reach {far:g}; the samples or the mesh's vertices are "
                     f"float32)", help=f"try --voxel {finest:.3g} or larger, or move the "
                     f"scene nearer the origin (or --backend python, for a bake or contours)")


def _no_box(scene) -> tuple[str, str]:
    """The message and help of a scene without a finite box: which of its top-level shapes has
    none (where it is written), and a box around the others to try."""
    from .. import bounds

    form = "X0,Y0,Z0,X1,Y1,Z1" if scene.dim == 3 else "X0,Y0,X1,Y1"
    root = scene.root
    tops = list(root.children) if root.op == "union" else [root]
    spans = getattr(scene, "spans", None) or {}
    unbounded, boxes = [], []
    for node in tops:
        box = bounds.info(node).box
        if box is not None and bounds.finite(box):
            boxes.append(box)
        else:
            unbounded.append(node)
    named = [str(s) for s in (_first_span(n, spans) for n in unbounded) if s is not None]
    where = f" (the shape at {', '.join(named[:3])})" if named else ""
    message = (f"the scene has no finite box to sample{where}: a plane, an infinite "
               f"repetition, a size that depends on a param, or a bound whose extent sdflang "
               f"cannot promise (a rounded or smoothly blended bound)")
    if boxes and unbounded and len(tops) > 1:
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        pad = 0.05 * float(np.max(hi - lo))
        nums = ",".join(f"{x:.4g}" for x in (*(lo - pad), *(hi + pad)))
        return message, (f"give the box: --bounds {form}; the other shapes lie within "
                         f"--bounds {nums}")
    return message, f"give the box: --bounds {form}"


def _first_span(node, spans):
    """The source span of the first node at or below `node` that has one."""
    stack = [node]
    while stack:
        n = stack.pop()
        if n in spans:
            return spans[n]
        stack.extend(reversed(n.children))
    return None
