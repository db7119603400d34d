"""Times sdflang's mesh writers on a synthetic mesh the size of the 512³ benchmark mesh.

    python bench/meshfiles.py [--rows 419] [--repeat 3] [--colors materials|gradient|none]

The mesh is a latitude-longitude sphere of radius 3 (scene units) with `rows` rings of
2*rows vertices (rows=419: 351,000 vertices and 702,000 triangles, like scene A's mesh at
N = 512), unit normals, and per-vertex linear colours: three materials by octant (`materials`,
what a scene's mesh has), a distinct colour per vertex (`gradient`: the worst case for 3MF's
colour group and OBJ's colour columns) or none. Each writer runs `repeat` times into a
temporary directory (through write_mesh: atomic, as the `mesh` command writes); the table gives
the best wall-clock time, the best CPU time of the process (all its threads: the 3MF writer
deflates in a second thread; on a shared machine the CPU time moves less than the wall clock)
and the file's size.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sdflang.geometry.meshfiles import FORMATS, write_mesh  # noqa: E402
from sdflang.geometry.types import Mesh  # noqa: E402


def sphere(rows: int, radius: float = 3.0, colors: str = "materials") -> Mesh:
    """A closed latitude-longitude sphere: `rows` rings of 2*rows vertices plus the two poles,
    faces counter-clockwise seen from outside."""
    cols = 2 * rows
    theta = np.pi * (np.arange(rows) + 1) / (rows + 1)  # polar angle of each ring
    phi = 2 * np.pi * np.arange(cols) / cols
    t, p = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], -1)
    unit = np.concatenate([[[0, 1, 0]], ring.reshape(-1, 3), [[0, -1, 0]]])
    south = len(unit) - 1
    idx = 1 + np.arange(rows * cols).reshape(rows, cols)
    nxt = np.roll(idx, -1, axis=1)
    # rings run from the north pole (y = 1) down; seen from outside, phi runs clockwise around
    # +y with z = -sin(phi), so (this, below, next) is counter-clockwise from outside
    quads_a = np.stack([idx[:-1], idx[1:], nxt[:-1]], -1).reshape(-1, 3)
    quads_b = np.stack([nxt[:-1], idx[1:], nxt[1:]], -1).reshape(-1, 3)
    north = np.stack([np.zeros(cols, int), idx[0], nxt[0]], -1)
    south_cap = np.stack([idx[-1], np.full(cols, south), nxt[-1]], -1)
    faces = np.concatenate([north, quads_a, quads_b, south_cap]).astype(np.int32)
    rgb = None
    if colors == "materials":
        palette = np.array([[0.8, 0.1, 0.1], [0.1, 0.5, 0.9], [0.9, 0.9, 0.9]], np.float32)
        rgb = palette[(unit[:, 0] > 0).astype(int) + (unit[:, 1] > 0)]
    elif colors == "gradient":
        rgb = (0.5 + 0.5 * unit).astype(np.float32)
    return Mesh(vertices=(radius * unit).astype(np.float32), faces=faces,
                normals=unit.astype(np.float32), colors=rgb)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=419)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--colors", choices=("materials", "gradient", "none"), default="materials")
    args = ap.parse_args()
    mesh = sphere(args.rows, colors=args.colors)
    print(f"mesh: {len(mesh.vertices):,} vertices, {len(mesh.faces):,} triangles, "
          f"colours: {args.colors}; best of {args.repeat}")
    print("| format | wall s | CPU s | MB |\n|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for fmt in FORMATS:
            path = Path(tmp) / f"bench.{fmt}"
            wall = cpu = float("inf")
            for _ in range(args.repeat):
                start, start_cpu = time.perf_counter(), time.process_time()
                write_mesh(path, mesh)
                wall = min(wall, time.perf_counter() - start)
                cpu = min(cpu, time.process_time() - start_cpu)
            print(f"| {fmt} | {wall:.3f} | {cpu:.3f} | {os.path.getsize(path) / 1e6:.1f} |")


if __name__ == "__main__":
    main()
