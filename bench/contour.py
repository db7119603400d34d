#!/usr/bin/env python3
"""The contour target: a warm 2D contour of examples/flat2d.sdf (docs/geometry.md, "Contours").

    python bench/contour.py [--resolution 4096] [--backend opencl] [--reps 7]

Prints the median of --reps warm runs (after one that builds and warms everything) of
`contours(field, lattice)` — field evaluations and extraction together — and of each phase
(descend: the quadtree; values: the tiles' corners; cells: the marching-squares cases and the
saddles' centres; points: the edge points and their refinement; chain: the closed paths and
their colours); then the same runs with the field's answers (points and lattices) replayed
from the first run, which is the extraction alone (the numpy work around the field; its CPU seconds too, which a busy
machine disturbs less than the wall clock). flat2d's box is not one the
language can promise (a `round` of a difference), so the box is given: BOUNDS.
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import sdflang
from sdflang.field import field_of
from sdflang.geometry.contour import contours
from sdflang.geometry.job import job_lattice, parse_bounds

SCENE = Path(__file__).resolve().parent.parent / "examples" / "flat2d.sdf"
BOUNDS = "-2.8,-2.2,2.8,2.0"


def _runs(field, lat, reps, before=None):
    totals, cpu, phases, out = [], [], {}, None
    for _ in range(reps):
        if before is not None:
            before()
        t, c = time.perf_counter(), time.process_time()
        out = contours(field, lat)
        totals.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        for k, v in out.stats["phases"].items():
            phases.setdefault(k, []).append(v)
    return (statistics.median(totals), statistics.median(cpu),
            {k: statistics.median(v) for k, v in phases.items()}, out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolution", type=int, default=4096)
    ap.add_argument("--backend", default="opencl", choices=("opencl", "python"))
    ap.add_argument("--engine", default=None)
    ap.add_argument("--reps", type=int, default=7)
    a = ap.parse_args()
    scene = sdflang.load(SCENE)
    lat = job_lattice(scene, parse_bounds(BOUNDS, 2), resolution=a.resolution)
    field = field_of(scene, backend=a.backend, engine=a.engine)
    recorded = []
    distance, color, lattice = field._distance, field._color, field.lattice
    field._distance = lambda p: recorded.append(distance(p)) or recorded[-1]
    field._color = lambda p: recorded.append(color(p)) or recorded[-1]
    field.lattice = lambda *a: recorded.append(lattice(*a)) or recorded[-1].copy()
    contours(field, lat)  # builds the program, warms the caches, records the field's answers
    field._distance, field._color, field.lattice = distance, color, lattice
    total, _, phases, out = _runs(field, lat, a.reps)
    st = out.stats
    print(f"flat2d {lat.cells[0]}x{lat.cells[1]} cells of {lat.h:.4g} ({a.backend}"
          f"{', ' + field.engine + ' engine' if a.backend == 'opencl' else ''}): "
          f"{st['tiles']} tiles, {st['cells']} cells crossed, {st['saddles']} saddles, "
          f"{st['points']} points in {st['paths']} paths, {st['evaluations']} evaluations")
    print(f"  warm, field + extraction: {total:.4f} s  " +
          "  ".join(f"{k} {v:.4f}" for k, v in phases.items()))
    answers = iter(())

    def rewind():
        nonlocal answers
        answers = iter(recorded)

    field._distance = field._color = lambda p: next(answers)
    field.lattice = lambda *a: next(answers).copy()  # (the contour writes into its values)
    total, cpu, phases, _ = _runs(field, lat, a.reps, before=rewind)
    print(f"  extraction alone (field replayed): {total:.4f} s ({cpu:.4f} CPU-s)  " +
          "  ".join(f"{k} {v:.4f}" for k, v in phases.items()))


if __name__ == "__main__":
    main()
