"""sdflang's own mesh writers, numpy-vectorised, each file written whole or not at all
(docs/geometry.md, "Mesh files"). `write_mesh(path, mesh)` picks the format by the extension."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .types import Mesh


def _stl(f, mesh: Mesh) -> None:
    """Binary STL: an 80-byte header, the triangle count, then per triangle its facet normal
    (from the vertices, by the right-hand rule), its three corners and a zero attribute."""
    tri = mesh.vertices[mesh.faces].astype(np.float32)  # (F, 3, 3)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1), 0).astype(np.float32)
    rec = np.zeros(len(tri), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                              ("attr", "<u2")]))
    rec["n"], rec["v"] = n, tri
    f.write(b"binary STL written by sdflang".ljust(80, b" "))
    f.write(np.uint32(len(tri)).astype("<u4").tobytes())
    f.write(rec.tobytes())


WRITERS = {".stl": _stl}
FORMATS = tuple(ext[1:] for ext in WRITERS)  # the extensions -o takes


def format_of(path) -> str | None:
    """The writer's key for `path`'s extension (".stl", …), None for an unknown one."""
    ext = Path(path).suffix.lower()
    return ext if ext in WRITERS else None


def write_mesh(path, mesh: Mesh) -> None:
    """Write `mesh` to `path` in the format its extension names (ValueError for an unknown
    one), whole or not at all (atomic.write_atomic; WriteError when it cannot be written)."""
    from ..atomic import write_atomic

    ext = format_of(path)
    if ext is None:
        raise ValueError(f"cannot write {path}: a mesh is written as "
                         f"{', '.join('.' + e for e in FORMATS)}")

    def write(tmp):
        with open(tmp, "wb") as f:
            WRITERS[ext](f, mesh)

    write_atomic(Path(path), write)
