"""What the geometry jobs return: a triangle mesh, and a 2D scene's outlines."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Mesh:
    """A triangle mesh in scene units: `vertices` (V, 3) float32; `faces` (F, 3) int32 indices
    into them, counter-clockwise seen from outside (outward normals by the right-hand rule);
    `normals` (V, 3) float32 unit vertex normals from the field's gradient; `colors` (V, 3)
    float32 linear RGB from the materials, or None; `warnings`: dg.Warn diagnostics the job
    found (a feature thinner than the voxel); `stats`: figures of the job (bricks, field
    evaluations, seconds) for the benchmark and `--verbose`."""

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    colors: np.ndarray | None = None
    warnings: tuple = ()
    stats: dict = field(default_factory=dict)

    def save(self, path) -> None:
        """Write the mesh to `path` in the format its extension names (.stl, .ply, .obj, .glb,
        .3mf: geometry/meshfiles.py), whole or not at all."""
        from .meshfiles import write_mesh

        write_mesh(path, self)


@dataclass
class Contours:
    """A 2D scene's outlines in scene units: `paths`, a list of closed polylines, each a (K, 2)
    float64 array of its points in order (the last joined to the first, not repeated),
    counter-clockwise around the inside (clockwise around a hole); `colors` (len(paths), 3)
    float32 linear RGB of the material inside each path, or None; `box`: the (lo, hi) sampled;
    `warnings` and `stats` as for Mesh."""

    paths: list
    colors: np.ndarray | None
    box: tuple
    warnings: tuple = ()
    stats: dict = field(default_factory=dict)

    def save(self, path) -> None:
        """Write the outlines to `path` as SVG (geometry/svg.py), whole or not at all;
        ValueError for a path that does not end in .svg (as Mesh.save for its formats)."""
        from .svg import format_of, write_svg

        if format_of(path) is None:
            raise ValueError(f"cannot write {path}: contours are written as SVG, to a .svg file")
        write_svg(path, self)
