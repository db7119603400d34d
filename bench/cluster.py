#!/usr/bin/env python3
"""Frames per second of an animation on Dask workers (docs/cluster.md, "Figures"). A script,
not a test.

    python bench/cluster.py [--frames 120] [--width 640] [--height 360] [--workers 1,2]
                            [--json bench/latest-cluster.json]

The animation is examples/hello.sdf's `blend` from 0 to 1 (its own aa 2), frames kept in
memory (nothing written: the frames' rendering and their trip to the client only). It
measures, in one invocation (this machine's speed drifts):
  serial      a plain loop of animation.render_frames on the compiled engine, warm (its
              program built by a first frame), in this process
  N workers   cluster.iter_frames on a local cluster of N worker processes (one thread each),
              warm (each worker has rendered a frame: its program loaded); and the cluster's
              start and close, which a `--workers N` job pays on top
  cli         whole `sdflang render ... --frames N -o DIR/f_####.png` processes, serial
              (--engine compiled) and with --workers N: start, frames, PNG files, close
Every frame is checked equal to the serial one (the same engine: the same bytes).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SCENE = ROOT / "examples" / "hello.sdf"
PARAM = "blend"


def serial(scene, values, size):
    from sdflang import animation

    list(animation.render_frames(scene, 1, {PARAM: (0.0, 0.0)}, engine="compiled", **size))
    start = time.perf_counter()
    frames = [f.rgba for f in animation.render_frames(scene, len(values), {PARAM: (0.0, 1.0)},
                                                      engine="compiled", **size)]
    return time.perf_counter() - start, frames


def on_cluster(scene, values, size, workers, reference):
    from sdflang import cluster

    t0 = time.perf_counter()
    c = cluster.Cluster(workers=workers)
    up = time.perf_counter() - t0
    try:
        cluster.render_frames(c, scene, [values[0]] * (2 * workers), **size)  # warm
        start = time.perf_counter()
        got = dict(cluster.iter_frames(c, scene, values, **size))
        secs = time.perf_counter() - start
    finally:
        t1 = time.perf_counter()
        c.close()
        down = time.perf_counter() - t1
    same = all(np.array_equal(got[k].rgba, reference[k]) for k in range(len(values)))
    return secs, up, down, same


def cli(frames, size, workers=None):
    with tempfile.TemporaryDirectory() as d:
        args = [sys.executable, "-m", "sdflang", "render", str(SCENE), "--frames", str(frames),
                "--animate", f"{PARAM}=0..1", "--width", str(size["width"]), "--height",
                str(size["height"]), "-q", "-o", f"{d}/f_####.png"]
        args += ["--workers", str(workers)] if workers else ["--engine", "compiled"]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        start = time.perf_counter()
        subprocess.run(args, check=True, env=env)
        return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--workers", default="1,2", help="the cluster sizes, comma-separated")
    ap.add_argument("--no-cli", action="store_true", help="skip the whole-process runs")
    ap.add_argument("--json", help="also write the figures as JSON here")
    args = ap.parse_args()

    import sdflang
    from sdflang import animation

    scene = sdflang.load(SCENE)
    size = {"width": args.width, "height": args.height}
    values = animation.plan(scene, args.frames, {PARAM: (0.0, 1.0)})
    n = args.frames
    rows = []
    secs, reference = serial(scene, values, size)
    rows.append({"job": "serial loop (compiled, warm)", "seconds": secs, "fps": n / secs})
    for w in [int(x) for x in args.workers.split(",") if x]:
        secs, up, down, same = on_cluster(scene, values, size, w, reference)
        rows.append({"job": f"{w} local worker{'s' if w > 1 else ''} (warm)", "seconds": secs,
                     "fps": n / secs, "start_s": up, "close_s": down, "identical": same})
    if not args.no_cli:
        secs = cli(n, size)
        rows.append({"job": "cli serial (--engine compiled)", "seconds": secs, "fps": n / secs})
        for w in [int(x) for x in args.workers.split(",") if x]:
            secs = cli(n, size, w)
            rows.append({"job": f"cli --workers {w}", "seconds": secs, "fps": n / secs})

    print(f"{n} frames {args.width}x{args.height} of {SCENE.name} ({PARAM} 0..1, aa "
          f"{scene.settings.render.aa}), {os.cpu_count()} cores, load "
          f"{os.getloadavg()[0]:.1f}\n")
    print("| job | seconds | frames/s | cluster start + close (s) | identical |")
    print("|---|---:|---:|---:|---|")
    for r in rows:
        extra = f"{r['start_s']:.1f} + {r['close_s']:.1f}" if "start_s" in r else ""
        same = {True: "yes", False: "NO"}.get(r.get("identical"), "")
        print(f"| {r['job']} | {r['seconds']:.2f} | {r['fps']:.1f} | {extra} | {same} |")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "date": datetime.date.today().isoformat(), "machine": platform.processor() or
            platform.machine(), "cores": os.cpu_count(), "frames": n, "width": args.width,
            "height": args.height, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
