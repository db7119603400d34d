#!/usr/bin/env python3
"""Where a mesh job's time goes: each phase of geometry/mesh.py (mesh.stats), and how much of
the whole is the field's own evaluation (the back end's distance, colour, lattice and gradient
calls) rather than the extraction around it, warm (the program built, a first job run before).

    python bench/mesh_phases.py                        # the benchmark scene at 256 and 512
    python bench/mesh_phases.py --resolution 512 --reps 9 --engine compiled

The scene is ../shared/bench/scenes/a_mesh.sdf beside the checkout over the cube
[-10/3, 10/3]^3 (as `sdflang mesh a_mesh.sdf --bounds -3.3333,…,3.3333 --resolution N`).
Each figure is the best of --reps runs (this machine is shared and its speed drifts).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import sdflang  # noqa: E402
from sdflang.field import field_of  # noqa: E402
from sdflang.geometry.job import job_lattice  # noqa: E402
from sdflang.geometry.mesh import expected_evaluations, mesh  # noqa: E402

# beside the checkout (or a worktree of it, one level deeper)
SCENES = [d / "shared" / "bench" / "scenes" / "a_mesh.sdf" for d in ROOT.parents[:2]]
BOX = ((-3.3333,) * 3, (3.3333,) * 3)


def run(path: Path, resolution: int, reps: int, backend: str, engine: str | None) -> None:
    scene = sdflang.load(path.read_text(encoding="utf-8"))
    lat = job_lattice(scene, BOX, resolution=resolution)
    field = field_of(scene, backend=backend, engine=engine, work=expected_evaluations(lat))
    spent = [0.0]

    def timed(fn):
        def call(*args):
            t = time.perf_counter()
            try:
                return fn(*args)
            finally:
                spent[0] += time.perf_counter() - t
        return call

    field._distance, field._color = timed(field._distance), timed(field._color)
    for name in ("lattice", "gradient"):  # OpenCL's own (the oracle's call _distance)
        if name in type(field).__dict__:
            setattr(field, name, timed(getattr(field, name)))
    mesh(field, lat)  # warm
    runs = []
    for _ in range(reps):
        spent[0], field.evaluations = 0.0, 0
        t = time.perf_counter()
        m = mesh(field, lat)
        runs.append((time.perf_counter() - t, spent[0], m.stats))
    best = {k: min(r[2][k] for r in runs) for k in runs[0][2] if k.startswith("seconds_")}
    total = min(r[0] for r in runs)
    field_s = min(r[1] for r in runs)
    rest = min(r[0] - r[1] for r in runs)
    st = runs[-1][2]
    on = f"{backend}, {field.engine} engine" if backend == "opencl" else backend
    print(f"N={resolution} ({on}): {total:.3f} s in all; the back end's evaluations "
          f"{field_s:.3f} s, the rest {rest:.3f} s")
    print("  phases (ms): " + ", ".join(f"{k[len('seconds_'):]} {v * 1e3:.0f}"
                                        for k, v in best.items()))
    print(f"  {st['bricks']} bricks, {st['cells']} cells, {st['vertices']} vertices, "
          f"{st['triangles']} triangles; evaluations {st['evaluations'] / 1e6:.2f} M "
          f"(lattice {st['evaluations_lattice'] / 1e6:.2f} M, refinement "
          f"{st['evaluations_refine'] / 1e6:.2f} M, the rest normals and colours)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, action="append")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--backend", default="opencl", choices=["opencl", "python"])
    ap.add_argument("--engine", choices=["auto", "compiled", "tape"])
    ap.add_argument("--scene", type=Path, help="[default: ../shared/bench/scenes/a_mesh.sdf]")
    args = ap.parse_args()
    path = args.scene or next((p for p in SCENES if p.is_file()), None)
    if path is None:
        sys.exit(f"mesh_phases: no {SCENES[0]}: give --scene")
    for n in args.resolution or [256, 512]:
        run(path, n, args.reps, args.backend, args.engine)


if __name__ == "__main__":
    main()
