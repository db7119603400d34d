"""The narrow-band sparse grid: a field's samples kept only in bricks near its surface, and its
file (`.npz`, readable with numpy alone; docs/geometry.md, "The bake file").

Every array of the file:

| name | dtype, shape | what |
|---|---|---|
| `format` | str | "sdflang-sparse-grid" |
| `version` | int64 | 1 |
| `dim` | int64 | 3 (or 2) |
| `voxel` | float64 | h, the distance between neighbouring samples |
| `origin` | float64 (dim,) | where sample index 0 is |
| `samples` | int64 (dim,) | samples along each axis (the lattice's, lattice.py) |
| `box_lo`, `box_hi` | float64 (dim,) | the box sampled |
| `brick` | int64 | 8: samples along each side of a brick |
| `band` | float64 | the band's half-width, in cells |
| `coords` | int32 (M, dim) | the bricks kept, lexicographic, unique |
| `values` | float32 (M, 8, …, 8) | distances at sample 8*coords + (i, j, k), clamped to ±band*h |
| `sides` | int8 (bricks…) | over every brick: 0 kept, -1 dropped inside, +1 dropped outside |
| `lipschitz` | float64 | a bound of the gradient of the grid's trilinear interpolant |
| `colors` | float16 (M, 8, …, 8, 3), optional | linear RGB material colours at the samples |
| `inside_colors` | float16 (bricks…, 3), optional (only with `colors`) | over every brick: the linear RGB material colour at the centre of a brick dropped inside (its samples' colour); 0 for the others (unused) |
| `clearance` | float16 (bricks… + 1), optional | at every brick corner b (0 to bricks along each axis), at origin + 8*h*b: a lower bound of the distance to the surface, abs(f)/L there, rounded down (for the tracer's steps far from the band) |
| `meta` | str | JSON: the scene's name and sha256, params, settings (for rendering a bake; bakemeta.py) |
"""
from __future__ import annotations

import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import diagnostics as dg
from .lattice import BRICK, Lattice

FORMAT = "sdflang-sparse-grid"
VERSION = 1
MAX_FILE_BYTES = 1 << 31  # what load reads at most: a bake is tens of MiB
MAX_UNPACKED_BYTES = MAX_FILE_BYTES  # and what its arrays may take once unpacked
MAX_BAND = 64  # cells (scene.MAX_BAND, what a bake may have)


@dataclass
class SparseGrid:
    lattice: Lattice
    band: float  # cells
    coords: np.ndarray  # (M, dim) int32
    values: np.ndarray  # (M, 8, ..., 8) float32
    sides: np.ndarray  # int8 over lattice.bricks
    lipschitz: float
    colors: np.ndarray | None = None  # (M, 8, ..., 8, 3) float16
    meta: dict | None = None
    inside_colors: np.ndarray | None = None  # (bricks..., 3) float16, only with colors
    clearance: np.ndarray | None = None  # (bricks + 1...) float16, at the bricks' corners

    @property
    def dim(self) -> int:
        return self.lattice.dim

    @property
    def nbytes(self) -> int:
        """The memory its arrays take."""
        return sum(a.nbytes for a in (self.coords, self.values, self.sides, self.colors,
                                      self.inside_colors, self.clearance) if a is not None)

    def arrays(self) -> dict:
        lat = self.lattice
        out = {"format": np.array(FORMAT), "version": np.int64(VERSION),
               "dim": np.int64(lat.dim), "voxel": np.float64(lat.h),
               "origin": np.array(lat.origin, dtype=np.float64),
               "samples": np.array(lat.samples, dtype=np.int64),
               "box_lo": np.array(lat.lo, dtype=np.float64),
               "box_hi": np.array(lat.hi, dtype=np.float64),
               "brick": np.int64(BRICK), "band": np.float64(self.band),
               "coords": self.coords.astype(np.int32), "values": self.values.astype(np.float32),
               "sides": self.sides.astype(np.int8), "lipschitz": np.float64(self.lipschitz),
               "meta": np.array(json.dumps(self.meta or {}))}
        if self.clearance is not None:
            out["clearance"] = self.clearance.astype(np.float16)
        if self.colors is not None:
            out["colors"] = self.colors.astype(np.float16)
            if self.inside_colors is not None:
                out["inside_colors"] = self.inside_colors.astype(np.float16)
        return out

    def save(self, path) -> None:
        """Write the file whole or not at all (atomic.write_atomic)."""
        from ..atomic import write_atomic

        arrays = self.arrays()

        def write(tmp):
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)

        write_atomic(Path(path), write)


def _bad(name: str, why: str) -> dg.SdfError:
    return dg.SdfError([dg.InputError(None, f"{dg.printable(name)} is not a bake sdflang can "
                                      f"read: {why}")])


def load(path) -> SparseGrid:
    """The grid of a bake file; SdfError (InputError) for a file that is not one, whatever is
    in it (the file is checked whole: shapes, dtypes, sizes, that every brick is in range)."""
    from .. import files

    name = str(path)
    try:
        data = files.read(path, cap=MAX_FILE_BYTES)
    except files.Refused as e:
        raise _bad(name, e.message) from None
    except OSError as e:
        raise _bad(name, files.error_text(e)) from None
    if not data.startswith(b"PK"):
        raise _bad(name, "it is not an .npz (zip) archive")
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            unpacked = sum(info.file_size for info in archive.infolist())
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as e:
        raise _bad(name, f"not an .npz archive of arrays ({e})") from None
    if unpacked > MAX_UNPACKED_BYTES:  # a zip bomb: its sizes are checked as it is read
        raise _bad(name, f"its arrays take {unpacked:,} bytes unpacked, more than "
                         f"{MAX_UNPACKED_BYTES:,}")
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            a = {k: z[k] for k in z.files}
    except (ValueError, OSError, zipfile.BadZipFile, EOFError, KeyError) as e:
        raise _bad(name, f"not an .npz archive of arrays ({e})") from None
    return from_arrays(a, name)


def _get(a: dict, key: str, name: str, kind: str, shape=None):
    if key not in a:
        raise _bad(name, f"it has no `{key}` array")
    v = a[key]
    if kind and v.dtype.kind not in kind:
        raise _bad(name, f"`{key}` is {v.dtype}")
    if shape is not None and v.shape != tuple(shape):
        raise _bad(name, f"`{key}` has the shape {v.shape}, not {tuple(shape)}")
    return v


def from_arrays(a: dict, name: str = "the bake") -> SparseGrid:
    if str(a.get("format", "")) != FORMAT:
        raise _bad(name, f"its `format` is not {FORMAT}")
    version = int(_get(a, "version", name, "iu", ()))
    if version != VERSION:
        raise _bad(name, f"it is version {version}; this sdflang reads version {VERSION}")
    dim = int(_get(a, "dim", name, "iu", ()))
    if dim not in (2, 3):
        raise _bad(name, f"its dimension is {dim}")
    if int(_get(a, "brick", name, "iu", ())) != BRICK:
        raise _bad(name, f"its bricks are not {BRICK} samples a side")
    h = float(_get(a, "voxel", name, "f", ()))
    origin = _get(a, "origin", name, "f", (dim,)).astype(np.float64)
    samples = _get(a, "samples", name, "iu", (dim,)).astype(np.int64)
    lo = _get(a, "box_lo", name, "f", (dim,)).astype(np.float64)
    hi = _get(a, "box_hi", name, "f", (dim,)).astype(np.float64)
    band = float(_get(a, "band", name, "f", ()))
    lip = float(_get(a, "lipschitz", name, "f", ()))
    finite = np.all(np.isfinite(np.concatenate([origin, lo, hi, [h, band, lip]])))
    if not finite or h <= 0 or not 0 < band <= MAX_BAND or lip <= 0 or np.any(hi <= lo):
        raise _bad(name, "its voxel, band, Lipschitz factor or box is not a valid number")
    if np.any(samples < 3) or np.any(samples > 65536 + 2):
        raise _bad(name, "its sample counts are out of range")
    lat = Lattice(dim, tuple(lo), tuple(hi), h, tuple(origin), tuple(int(s) for s in samples))
    own = _lattice_of(lo, hi, h, dim)
    if own is None or own.samples != lat.samples or \
            not np.allclose(own.origin, origin, rtol=0, atol=1e-6 * h):
        raise _bad(name, "its origin and sample counts are not those of its box and voxel")
    coords = _get(a, "coords", name, "iu")
    if coords.ndim != 2 or coords.shape[1] != dim:
        raise _bad(name, f"`coords` has the shape {coords.shape}")
    m = len(coords)
    values = _get(a, "values", name, "f", (m,) + (BRICK,) * dim).astype(np.float32)
    sides = _get(a, "sides", name, "iu", lat.bricks).astype(np.int8)
    coords = coords.astype(np.int64)
    if m and (np.any(coords < 0) or np.any(coords >= np.array(lat.bricks))):
        raise _bad(name, "a brick lies outside the lattice")
    if m and len(np.unique(coords, axis=0)) != m:
        raise _bad(name, "a brick is there twice")
    limit = np.float32(band * h)
    if not np.all(np.abs(values) <= limit):  # (False for a NaN)
        raise _bad(name, f"a value is not a number within the band, ±{float(limit):g}")
    if not np.all((sides >= -1) & (sides <= 1)):
        raise _bad(name, "`sides` holds a value other than -1, 0 and 1")
    if m and np.any(sides[tuple(coords.T)] != 0):
        raise _bad(name, "`sides` does not mark the bricks kept")
    colors = None
    if "colors" in a:
        colors = _get(a, "colors", name, "f", values.shape + (3,)).astype(np.float16)
        if not np.all(np.isfinite(colors)):
            raise _bad(name, "a colour is not a finite number")
    inside = None
    if "inside_colors" in a:
        if colors is None:
            raise _bad(name, "it has `inside_colors` without `colors`")
        inside = _get(a, "inside_colors", name, "f", tuple(lat.bricks) + (3,)).astype(np.float16)
        if not np.all(np.isfinite(inside)):
            raise _bad(name, "an inside colour is not a finite number")
    clearance = None
    if "clearance" in a:
        corners = tuple(n + 1 for n in lat.bricks)
        clearance = _get(a, "clearance", name, "f", corners)
        if not np.all((clearance >= 0) & (clearance <= np.finfo(np.float16).max)):  # (no NaN)
            raise _bad(name, "a clearance is negative or not a number")
        clearance = clearance.astype(np.float16)
    try:
        meta = json.loads(str(a.get("meta", "{}")))
    except ValueError:
        raise _bad(name, "its `meta` is not JSON") from None
    if not isinstance(meta, dict):
        raise _bad(name, "its `meta` is not a JSON object")
    grid = SparseGrid(lat, band, coords.astype(np.int32), values, sides, lip, colors, meta,
                      inside, clearance)
    # the renderer steps by it: never trust a smaller bound than the values' own (bake.py)
    from .bake import interpolant_lipschitz

    grid.lipschitz = max(lip, interpolant_lipschitz(grid))
    return grid


def _lattice_of(lo, hi, h: float, dim: int) -> Lattice | None:
    """The lattice lattice_for makes of the box and voxel (None if it makes none)."""
    from .lattice import lattice_for

    try:
        return lattice_for((tuple(lo), tuple(hi)), dim, voxel=h)
    except (dg.SdfError, OverflowError, ValueError):
        return None
