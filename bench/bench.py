#!/usr/bin/env python3
"""sdflang's benchmark: build, first launch and render times of scenes, beside the hand-written
yardstick tracer (../shared/bench/ref/run_ref.py) run in the same invocation.

    python bench/bench.py                      # the yardstick scenes a, b, c and every example
    python bench/bench.py --scenes a,b,c       # just the yardstick scenes
    python bench/bench.py --json bench/latest.json

For each scene, at 1280x720 (aa 1) unless told otherwise:
  build   clBuildProgram of the scene's program, PoCL's cache cold (a fresh cache directory)
  first   the first launch (PoCL generates the real code then), minus a warm render
  render  median of --reps warm renders; Mrays/s; primary steps per pixel; CPU-seconds
  cold    compile-to-first-pixel in this process: build + first frame, PoCL's cache cold
  warm    the same in a second process (PoCL's disk cache warm); proc: that whole process
  rebuilds  programs built while params and the camera changed (must be 0)
and, for the yardstick scenes, the yardstick's median render and the ratio sdflang / yardstick
(the two are run alternately, twice, and all their renders pooled, since this machine's speed
drifts from minute to minute).
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SHARED = ROOT.parent / "shared" / "bench"
os.environ["SDFLANG_CACHE_DIR"] = tempfile.mkdtemp(prefix="sdflang-bench-")  # cold PoCL cache
sys.path.insert(0, str(ROOT))


import sdflang  # noqa: E402
from sdflang.opencl import runtime  # noqa: E402
from sdflang.render import merged_settings  # noqa: E402

WARM_SNIPPET = """
import sys, time
t0 = time.perf_counter()
import sdflang
from sdflang.opencl import runtime
s = sdflang.load(sys.argv[1])
st = dict(s.settings.render)
runtime.get_runtime()
t1 = time.perf_counter()
runtime.render(s, int(sys.argv[2]), int(sys.argv[3]), s.param_values(), st)
t2 = time.perf_counter()
print(t2 - t1, t2 - t0)
"""


def scene_paths(names: str) -> list[Path]:
    out = []
    for name in names.split(","):
        name = name.strip()
        if name == "all":
            out += sorted(SHARED.joinpath("scenes").glob("*.sdf")) + sorted(ROOT.joinpath("examples").glob("*.sdf"))
        elif name in ("a", "b", "c"):
            out.append(SHARED / "scenes" / f"{name}.sdf")
        elif name == "examples":
            out += sorted(ROOT.joinpath("examples").glob("*.sdf"))
        else:
            out.append(Path(name))
    return out


def timed_renders(scene, width, height, params, st, reps):
    times, cpus, frame = [], [], None
    for _ in range(reps):
        c0 = time.process_time()
        frame = runtime.render(scene, width, height, params, st, aov=False)
        times.append(frame.seconds)
        cpus.append(time.process_time() - c0)
    return times, cpus, frame


def measure(path: Path, width: int, height: int, reps: int, ref: bool) -> dict:
    scene = sdflang.load(path)
    rt = runtime.get_runtime()
    st = merged_settings(scene, width=width, height=height, aa=1)
    params = scene.param_values()
    t0 = time.perf_counter()
    rt.program(scene)
    build = time.perf_counter() - t0
    first = runtime.render(scene, width, height, params, st).seconds
    times, cpus, frame = timed_renders(scene, width, height, params, st, reps)
    yard = []
    if ref:
        # the machine's speed drifts: alternate yardstick and sdflang runs, compare medians
        for _ in range(2):
            r = yardstick(path.stem, reps)
            if r:
                yard += r["render_all_s"]
            t, c, frame = timed_renders(scene, width, height, params, st, reps)
            times += t
            cpus += c
    med = statistics.median(times)
    frame = runtime.render(scene, width, height, params, st)  # once more, for the step counts
    # params and the camera change: no rebuild
    builds = rt.builds
    for name, info in scene.params.items():
        runtime.render(scene, 64, 36, {**params, name: params[name] * 0.9 + 0.01}, st)
    scene.settings.camera = {**scene.settings.camera,
                             "fov": float(scene.settings.camera["fov"]) * 0.9}
    runtime.render(scene, 64, 36, params, st)
    warm = subprocess.run([sys.executable, "-c", WARM_SNIPPET, str(path), str(width), str(height)],
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    warm_first, warm_total = (float(x) for x in (warm.stdout.split() or ["nan", "nan"]))
    return {
        "scene": path.stem, "engine": "straight-line", "size": f"{width}x{height}",
        "build_s": round(build, 3), "first_launch_s": round(first - med, 3),
        "cold_first_pixel_s": round(build + first, 3),
        # a second process, PoCL's cache warm: build + first frame, and the whole process
        "warm_first_pixel_s": round(warm_first, 3), "warm_process_s": round(warm_total, 3),
        "render_median_s": round(med, 4), "mrays_s": round(width * height / med / 1e6, 2),
        "steps_px": round(float(frame.aov[..., 4].mean()), 2),
        "cpu_s": round(statistics.median(cpus), 4), "rebuilds": rt.builds - builds,
        **({"yardstick_render_s": round(statistics.median(yard), 5),
            "ratio": round(med / statistics.median(yard), 2)} if yard else {}),
    }


def yardstick(scene: str, reps: int) -> dict | None:
    ref = SHARED / "ref" / "run_ref.py"
    if not ref.exists():
        return None
    p = subprocess.run([sys.executable, str(ref), "--scene", scene, "--reps", str(reps),
                        "--no-count"], capture_output=True, text=True)
    for line in p.stdout.splitlines():
        if line.startswith("{"):
            return json.loads(line)
    return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default="all", help="a,b,c, examples, all, or paths")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--json", help="also write the rows as JSON here")
    ap.add_argument("--no-ref", action="store_true", help="skip the yardstick")
    args = ap.parse_args(argv)
    rt = runtime.get_runtime()
    print(f"# device: {rt.describe()}; PoCL cache cold in {runtime.cache_dir()}")
    rows = []
    head = (f"{'scene':<12} {'build':>6} {'first':>6} {'render':>8} {'Mray/s':>7} {'steps':>6} "
            f"{'cpu':>7} {'cold':>6} {'warm':>6} {'proc':>6} {'rebuild':>7} {'yard':>8} {'ratio':>6}")
    print(head)
    for path in scene_paths(args.scenes):
        with_ref = not args.no_ref and path.parent == SHARED / "scenes"
        row = measure(path, args.width, args.height, args.reps, with_ref)
        rows.append(row)
        yard = f"{row['yardstick_render_s'] * 1000:7.1f}ms" if "yardstick_render_s" in row else f"{'-':>8}"
        ratio = f"{row['ratio']:6.2f}" if "ratio" in row else f"{'-':>6}"
        print(f"{row['scene']:<12} {row['build_s']:6.2f} {row['first_launch_s']:6.2f} "
              f"{row['render_median_s'] * 1000:6.1f}ms {row['mrays_s']:7.2f} {row['steps_px']:6.1f} "
              f"{row['cpu_s']:7.3f} {row['cold_first_pixel_s']:6.2f} {row['warm_first_pixel_s']:6.2f} "
              f"{row['warm_process_s']:6.2f} {row['rebuilds']:>7} "
              f"{yard} {ratio}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"device": rt.describe(), "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
