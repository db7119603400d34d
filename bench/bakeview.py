#!/usr/bin/env python3
"""Rendering from a bake against rendering the scene (docs/geometry.md, "Rendering and
evaluating a bake"). A script, not a test:

    python bench/bakeview.py [SCENE] [--resolution 256] [--width 640 --height 360] [--reps 3]

bakes SCENE (default: a_mesh.sdf of the shared bench directory beside the checkout) as
`sdflang bake SCENE -o BAKE.npz --resolution N --colors` does, renders the bake and the scene with the
scene's camera on OpenCL (one warm-up each, then the median of --reps), and prints the depth
difference at the pixels where both hit, in units of the voxel h, and both render times.
"""
from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import sdflang
from sdflang.render import render

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "bench" / "scenes" / "a_mesh.sdf"


def timed(fn, reps: int):
    fn()  # the warm-up: builds and PoCL's first launches
    runs = []
    for _ in range(reps):
        t0 = time.perf_counter()
        r = fn()
        runs.append(time.perf_counter() - t0)
    return r, statistics.median(runs)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scene", nargs="?", default=str(DEFAULT))
    ap.add_argument("--resolution", type=int, default=256)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    scene = sdflang.load(Path(a.scene))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bake.npz"
        t0 = time.perf_counter()
        scene.bake(resolution=a.resolution, colors=True).save(path)
        bake_s = time.perf_counter() - t0
        bake = sdflang.load_bake(path)
    h = bake.grid.lattice.h
    rs, ts_s = timed(lambda: render(scene, width=a.width, height=a.height, aov=True), a.reps)
    rb, tb_s = timed(lambda: bake.rendered(a.width, a.height, aov=True), a.reps)
    ts, tb = rs.aov[..., 0], rb.aov[..., 0]
    hs, hb = np.isfinite(ts), np.isfinite(tb)
    both = hs & hb
    d = np.abs(ts[both] - tb[both]) / h
    print(f"{Path(a.scene).name} at resolution {a.resolution}: h = {h:.5f}, "
          f"{len(bake.grid.coords)} bricks, baked in {bake_s:.2f} s")
    print(f"{a.width}x{a.height}: hits scene {hs.sum()}, bake {hb.sum()}, both {both.sum()}, "
          f"one only {np.sum(hs != hb)}")
    print(f"|t_bake - t_scene| / h: median {np.median(d):.4f}, mean {d.mean():.4f}, "
          f"p99 {np.percentile(d, 99):.4f}, p99.9 {np.percentile(d, 99.9):.4f}, "
          f"max {d.max():.2f}; within h/2: {np.mean(d <= 0.5) * 100:.2f} %")
    print(f"render (median of {a.reps}, warm): scene {ts_s:.3f} s ({rs.engine} engine), "
          f"bake {tb_s:.3f} s (grid program); primary steps per pixel: scene "
          f"{rs.aov[..., 4].mean():.1f}, bake {rb.aov[..., 4].mean():.1f}")


if __name__ == "__main__":
    main()
