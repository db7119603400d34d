#!/usr/bin/env python3
"""sdflang's benchmark: build, first launch and render times of scenes, beside the hand-written
yardstick tracer (looked for at ../shared/bench/ref/run_ref.py beside the checkout) run in the
same invocation.

    python bench/bench.py                      # the yardstick scenes a, b, c and every example
    python bench/bench.py --scenes a,b,c       # just the yardstick scenes
    python bench/bench.py --json bench/latest.json

For each scene, at 1280x720 (aa 1) unless told otherwise:
  build   clBuildProgram of the scene's program, PoCL's cache cold (a fresh cache directory)
  first   the first launch (PoCL generates the real code then), minus a warm render
  render  median of --reps warm renders; Mrays/s; primary steps per pixel; CPU-seconds
  load    parse and elaborate (and group) the scene
  cold    compile-to-first-pixel in this process, PoCL's cache cold: load + build + the first
          tile of pixels (about half a megapixel of whole rows); c+f: to the whole first frame
  warm    compile-to-first-pixel in a second process (PoCL's disk cache warm, so the compiled
          engine's program and the tape interpreter are both built already); proc: that whole
          process after Python's start-up, imports included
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
from sdflang.opencl.program import engine_for, scene_tape  # noqa: E402
from sdflang.render import merged_settings  # noqa: E402

WARM_SNIPPET = """
import sys, time
t0 = time.perf_counter()
import sdflang
from sdflang.opencl import runtime
runtime.get_runtime()
t1 = time.perf_counter()
s = sdflang.load(sys.argv[1])
st = s.settings.render
f = runtime.render(s, int(sys.argv[2]), int(sys.argv[3]), s.param_values(), st, engine=sys.argv[4])
t2 = time.perf_counter()
print(t2 - t1 - f.seconds + f.first_tile_s, t2 - t0)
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


LARGE_N = (100, 1000, 5000, 20000)
LARGE_SIZE = (640, 360)
DENSE_N = (100, 1000, 5000, 20000)  # the dense scenes: small spheres in a fixed box


def large_scene(n: int) -> str:
    """n spheres and boxes over an 80 x 80 field, placed by a sine hash of the index."""
    return f"""// {n} spheres and boxes scattered by a sine hash of the index
camera(eye = (0, 30, 60), target = (0, 0, 0), fov = 45);
render(shadows = hard, ao = false);
def rnd(i) = fract(sin((i, i + 0.37, i + 0.71) * (12.9898, 78.233, 37.719)) * 43758.5453);
plane((0, 1, 0), -1);
for i in range({n}) {{
  let r = rnd(i);
  let q = rnd(i + 0.5);
  let s = q.x < 0.5 ? sphere(0.3 + 0.4 * q.y) : box(0.4 + 0.6 * q.y);
  translate((r.x * 80 - 40, r.y * 6 - 0.5, r.z * 80 - 40)) color(q) s;
}}
"""


def dense_scene(n: int) -> str:
    """n small spheres (radius 0.1 to 0.2) scattered uniformly by a sine hash of the index in a
    fixed 20 x 4 x 20 box over a floor, the camera 20 units from the box's centre, no
    shadows: the more objects, the more of them near every ray."""
    return f"""// {n} small spheres in a 20 x 4 x 20 box over a floor
camera(eye = (0, 7, 19.36), target = (0, 2, 0), fov = 45);
render(shadows = none, ao = false);
def rnd(i) = fract(sin((i, i + 0.37, i + 0.71) * (12.9898, 78.233, 37.719)) * 43758.5453);
plane((0, 1, 0), 0);
for i in range({n}) {{
  let r = rnd(i);
  translate((r.x * 20 - 10, r.y * 4 + 0.2, r.z * 20 - 10)) color((r.y, r.z, r.x))
    sphere(0.1 + 0.1 * fract(r.x * 7.31));
}}
"""


def timed_renders(scene, width, height, params, st, reps, engine=None):
    times, cpus, frame = [], [], None
    for _ in range(reps):
        c0 = time.process_time()
        frame = runtime.render(scene, width, height, params, st, aov=False, engine=engine)
        times.append(frame.seconds)
        cpus.append(time.process_time() - c0)
    return times, cpus, frame


def measure(path: Path, width: int, height: int, reps: int, ref: bool, engine: str = "auto",
            text: str | None = None) -> dict:
    t0 = time.perf_counter()
    scene = sdflang.load(text, str(path)) if text is not None else sdflang.load(path)
    load = time.perf_counter() - t0
    rt = runtime.get_runtime()
    st = merged_settings(scene, width=width, height=height, aa=1)
    params = scene.param_values()
    t0 = time.perf_counter()
    engine = engine_for(scene, engine, runtime.render_work(scene, width, height, params, st))
    rt.program(scene, engine=engine)
    if engine == "tape":
        scene_tape(scene)  # the encoding is this engine's compile
    build = time.perf_counter() - t0
    first_frame = runtime.render(scene, width, height, params, st, engine=engine)
    first = first_frame.seconds
    times, cpus, frame = timed_renders(scene, width, height, params, st, reps, engine)
    yard = []
    if ref:
        # the machine's speed drifts: alternate yardstick and sdflang runs, compare medians
        for _ in range(2):
            r = yardstick(path.stem, reps)
            if r:
                yard += r["render_all_s"]
            t, c, frame = timed_renders(scene, width, height, params, st, reps, engine)
            times += t
            cpus += c
    med = statistics.median(times)
    # once more, for the step counts
    frame = runtime.render(scene, width, height, params, st, engine=engine)
    # params and the camera change: no rebuild
    builds = rt.builds
    for name, info in scene.params.items():
        runtime.render(scene, 64, 36, {**params, name: params[name] * 0.9 + 0.01}, st,
                       engine=engine)
    scene.settings.camera = {**scene.settings.camera,
                             "fov": float(scene.settings.camera["fov"]) * 0.9}
    runtime.render(scene, 64, 36, params, st, engine=engine)
    warm_first = warm_total = float("nan")
    if text is None:
        warm = subprocess.run([sys.executable, "-c", WARM_SNIPPET, str(path), str(width),
                               str(height), engine], capture_output=True, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT)})
        warm_first, warm_total = (float(x) for x in (warm.stdout.split() or ["nan", "nan"]))
    return {
        "scene": path.stem, "engine": engine, "size": f"{width}x{height}",
        "load_s": round(load, 3),
        "build_s": round(build, 3), "first_launch_s": round(first - med, 3),
        # the first tile of pixels written (a tile is about half a megapixel of whole rows)
        "cold_first_pixel_s": round(load + build + first_frame.first_tile_s, 3),
        "cold_first_frame_s": round(load + build + first, 3),
        "compile_first_frame_s": round(load + build + first, 3),
        # a second process, PoCL's cache warm: build + first frame, and the whole process
        "warm_first_pixel_s": round(warm_first, 3), "warm_process_s": round(warm_total, 3),
        "render_median_s": round(med, 4), "mrays_s": round(width * height / med / 1e6, 2),
        "steps_px": round(float(frame.aov[..., 4].mean()), 2),
        "cpu_s": round(statistics.median(cpus), 4), "rebuilds": rt.builds - builds,
        **({"yardstick_render_s": round(statistics.median(yard), 5),
            "ratio": round(med / statistics.median(yard), 2)} if yard else {}),
    }


def evaluations_per_pixel(scene, width: int, height: int) -> float:
    """Distance evaluations per pixel of the picture (primary steps, normals, occlusion taps,
    shadow steps; the material at the hit not counted), counted on the oracle, which traces
    the same way as the kernels, at `width` x `height`."""
    from sdflang.deep import run_deep
    from sdflang.oracle import field, trace

    count, depth, real = [0], [0], field.Field.distance

    def counting(self, node, p, *rest):  # (rest: the tracer's division, oracle/field.py)
        if depth[0] == 0:  # the scene's own calls, not the nodes' inner ones
            count[0] += len(p)
        depth[0] += 1
        try:
            return real(self, node, p, *rest)
        finally:
            depth[0] -= 1

    field.Field.distance = counting
    try:
        st = merged_settings(scene, width=width, height=height, aa=1)
        run_deep(trace.render, scene, width, height, scene.param_values(), st)
    finally:
        field.Field.distance = real
    return count[0] / (width * height)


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


def cli_seconds(path: Path, width: int, height: int) -> float:
    """Wall time of a whole `sdflang render` process, warm: the best of two after a first run
    and the background build of the scene's compiled program that it may start
    (sdflang/opencl/prebuild.py) are over."""
    out = Path(tempfile.mkdtemp(prefix="sdflang-bench-")) / "out.png"
    cmd = [sys.executable, "-m", "sdflang", "render", str(path), "--width", str(width),
           "--height", str(height), "-o", str(out)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(cmd, capture_output=True, env=env, check=True)
    building = runtime.cache_dir() / "compiled"
    deadline = time.time() + 120
    while list(building.glob("*.building")) and time.time() < deadline:
        time.sleep(0.1)
    best = float("inf")
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, env=env, check=True)
        best = min(best, time.perf_counter() - t0)
    return best


COLUMNS = (("scene", "{:<14}"), ("engine", "{:<8}"), ("load_s", "{:6.2f}"), ("build_s", "{:6.2f}"),
           ("first_launch_s", "{:6.2f}"), ("render_median_s", "{:9.4f}"), ("mrays_s", "{:7.2f}"),
           ("steps_px", "{:6.1f}"), ("cold_first_pixel_s", "{:6.2f}"),
           ("compile_first_frame_s", "{:6.2f}"), ("warm_first_pixel_s", "{:6.2f}"),
           ("warm_process_s", "{:6.2f}"), ("rebuilds", "{:>4}"), ("yardstick_render_s", "{:9.4f}"),
           ("ratio", "{:6.2f}"), ("evals_px", "{:6.1f}"), ("fp_issue_fraction", "{:6.2f}"))
HEADS = ("scene", "engine", "load", "build", "first", "render s", "Mray/s", "steps", "cold", "c+f",
         "warm", "proc", "rb", "yard s", "ratio", "evals", "FP-bnd")

# scene A: 62 flops / 63 FP instructions per SDF evaluation, a peak
# of 392 GFLOP/s; the yardstick's algorithm makes 48.6 evaluations per pixel (13.8 ms at the
# FP-issue bound). sdflang's own count (evals_px) is what its fraction is taken of.
FP_OPS_PER_EVAL_A = 63
PEAK_FLOPS = 392e9
EVALS_SIZE = (320, 180)  # where the oracle counts the evaluations


def print_row(row: dict) -> None:
    cells = []
    for key, fmt in COLUMNS:
        v = row.get(key)
        missing = v is None or (isinstance(v, float) and v != v)
        cells.append(f"{'-':>{len(fmt.format(0.0))}}" if missing else fmt.format(v))
    print(" ".join(cells), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", default="all",
                    help="a,b,c, examples, all, large, dense, or paths")
    ap.add_argument("--engines", default="auto", help="auto, compiled, tape, or a list")
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--json", help="also write the rows as JSON here")
    ap.add_argument("--no-ref", action="store_true", help="skip the yardstick")
    ap.add_argument("--cli", action="store_true",
                    help="also time `sdflang render examples/showcase.sdf` at 640x360, whole process")
    args = ap.parse_args(argv)
    # byte-compile the package as `pip install` does, so that the processes timed below do not
    # compile it again (where PYTHONDONTWRITEBYTECODE is set, nothing else writes the .pyc files)
    subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "sdflang")], check=True)
    rt = runtime.get_runtime()
    print(f"# device: {rt.describe()}; PoCL cache cold in {runtime.cache_dir()}")
    print(" ".join(f"{h:>{len(f.format(0.0))}}" for (_, f), h in zip(COLUMNS, HEADS)))
    rows = []
    engines = args.engines.split(",")
    names = [n for n in args.scenes.split(",") if n not in ("large", "dense")]  # (generated)
    for path in scene_paths(",".join(names)) if names else []:
        with_ref = not args.no_ref and path.parent == SHARED / "scenes"
        for engine in engines:
            row = measure(path, args.width, args.height, args.reps, with_ref, engine)
            if with_ref:
                row["evals_px"] = round(evaluations_per_pixel(sdflang.load(path), *EVALS_SIZE), 2)
            if row["scene"] == "a" and row.get("render_median_s") and with_ref:
                ops = row["evals_px"] * args.width * args.height * FP_OPS_PER_EVAL_A
                row["fp_issue_fraction"] = round(ops / row["render_median_s"] / PEAK_FLOPS, 2)
            rows.append(row)
            print_row(row)
    generated = {"large": (LARGE_N, large_scene), "dense": (DENSE_N, dense_scene)}
    for family in (f for f in generated if f in args.scenes.split(",")):
        counts, make = generated[family]
        for n in counts:
            for engine in engines:
                row = measure(Path(f"{family}-{n}.sdf"), *LARGE_SIZE, args.reps, False, engine,
                              text=make(n))
                row["instances"] = n
                rows.append(row)
                print_row(row)
    extra = {}
    if args.cli:
        extra["showcase_640x360_process_s"] = round(
            cli_seconds(ROOT / "examples" / "showcase.sdf", 640, 360), 3)
        print(f"# sdflang render examples/showcase.sdf --width 640 --height 360: "
              f"{extra['showcase_640x360_process_s']:.2f} s (whole process, warm)")
    if args.json:
        Path(args.json).write_text(json.dumps({"device": rt.describe(), "rows": rows, **extra},
                                              indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
