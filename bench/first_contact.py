#!/usr/bin/env python3
"""A new user's first command, measured: `sdflang render examples/showcase.sdf` on a machine
that has built nothing (a fresh cache directory: no PoCL kernels, parser tables or parsed
files), the whole process, beside the hand-written yardstick's whole cold process
(`run_ref.py --scene a --reps 1 --warmup 0 --no-count`, PoCL's cache off), the two run
alternately.

    python bench/first_contact.py                 # 3 rounds
    python bench/first_contact.py --rounds 5 --json bench/first-contact.json

Each round also times the parts of the same first render in a process of its own (again on a
fresh cache): Python's imports, load (parse, elaborate), OpenCL start, the build
(clBuildProgram), the first launch (PoCL generates the machine code then: a 8 x 6 frame) and the
render of the frame itself. Wall seconds, and CPU-seconds of the whole process (this machine is
shared and its speed drifts: compare within one run).
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
REF = ROOT.parent / "shared" / "bench" / "ref" / "run_ref.py"

PARTS = """
import os, sys, time, resource
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
marks = [("start", time.perf_counter(), cpu())]
def mark(name):
    marks.append((name, time.perf_counter(), cpu()))
import sdflang
from sdflang.opencl import program, runtime
from sdflang.render import merged_settings, render
mark("imports")
scene = sdflang.load(sys.argv[1])
mark("load")
rt = runtime.get_runtime()
mark("opencl_start")
st = merged_settings(scene)
n = st.aa
# what the command line's render picks (cli.render): a machine's first scene is compiled
engine = "compiled" if program.first_of_machine(scene) else program.engine_for(
    scene, None, runtime.render_work(scene, st.width * n, st.height * n, scene.param_values(), st))
rt.program(scene, None, engine)
mark("build")
runtime.render(scene, 8, 6, scene.param_values(), st, engine=engine)
mark("first_launch")
render(scene, engine=engine)
mark("render")
print(engine, rt.lanes, " ".join(f"{n}={t - marks[i][1]:.3f}/{c - marks[i][2]:.3f}"
                                 for i, (n, t, c) in enumerate(marks[1:])))
"""


def timed(cmd, env, cwd=None) -> tuple[float, float, str]:
    """Wall and CPU seconds of a whole child process, and its stdout."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{p.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, p.stdout + p.stderr


def fresh_env(tmp: Path) -> dict:
    """A new user's environment (background builds on, as on their machine) with an empty
    cache directory of its own."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("POCL_", "PYOPENCL_", "SDFLANG_")) and k != "CI"}
    env.update(SDFLANG_CACHE_DIR=str(tmp / "cache"), PYTHONPATH=str(ROOT))
    return env


def wait_for_background_builds(cache: Path, limit_s: float = 300.0) -> None:
    """The background build a first render starts (opencl/prebuild.py) holds a lock file until
    it is done: wait for it, so that it does not run during the next measurement."""
    t0 = time.perf_counter()
    time.sleep(0.5)  # (it takes its lock before the render's process ends; this is slack)
    while list((cache / "compiled").glob("*.building")) and time.perf_counter() - t0 < limit_s:
        time.sleep(0.2)


def sdflang_first(scene: Path) -> dict:
    with tempfile.TemporaryDirectory(prefix="sdflang-first-") as d:
        tmp = Path(d)
        wall, cpu, out = timed([sys.executable, "-m", "sdflang", "render", str(scene), "-o",
                                str(tmp / "out.png")], fresh_env(tmp))
        wait_for_background_builds(tmp / "cache")
    return {"wall_s": wall, "cpu_s": cpu, "said": out.strip().splitlines()}


def sdflang_parts(scene: Path) -> dict:
    with tempfile.TemporaryDirectory(prefix="sdflang-parts-") as d:
        tmp = Path(d)
        _, _, out = timed([sys.executable, "-c", PARTS, str(scene)], fresh_env(tmp))
    line = next(ln for ln in out.splitlines() if ln.startswith(("compiled ", "tape ")))
    engine, lanes, *parts = line.split()
    row = {"engine": engine, "lanes": int(lanes)}
    for p in parts:
        name, v = p.split("=")
        wall, cpu = v.split("/")
        row[name] = {"wall_s": float(wall), "cpu_s": float(cpu)}
    return row


def yardstick() -> dict | None:
    if not REF.exists():
        return None
    env = {k: v for k, v in os.environ.items() if not k.startswith(("POCL_", "PYOPENCL_"))}
    env["POCL_KERNEL_CACHE"] = "0"
    wall, cpu, out = timed([sys.executable, str(REF), "--scene", "a", "--reps", "1",
                            "--warmup", "0", "--no-count"], env, cwd=REF.parent)
    line = next((ln for ln in out.splitlines() if ln.startswith("{")), "{}")
    info = json.loads(line)
    return {"wall_s": wall, "cpu_s": cpu, "build_s": info.get("build_s"),
            "first_launch_s": info.get("first_launch_minus_render_s"),
            "render_s": info.get("render_median_s")}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "examples" / "showcase.sdf"))
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json", help="also write the rounds and medians here")
    args = ap.parse_args(argv)
    scene = Path(args.scene)
    rounds = []
    for i in range(args.rounds):
        row = {"sdflang": sdflang_first(scene), "yardstick": yardstick(),
               "parts": sdflang_parts(scene)}
        rounds.append(row)
        s, y = row["sdflang"], row["yardstick"]
        ys = f"yardstick {y['wall_s']:.2f} s ({y['cpu_s']:.2f} CPU-s)" if y else "no yardstick"
        print(f"round {i + 1}: sdflang {s['wall_s']:.2f} s ({s['cpu_s']:.2f} CPU-s), {ys}",
              flush=True)
        parts = row["parts"]
        print("  parts (" + parts["engine"] + f", {parts['lanes']} lanes): " + ", ".join(
            f"{k} {v['wall_s']:.2f} s" for k, v in parts.items() if isinstance(v, dict)),
            flush=True)
    med = {"sdflang_wall_s": statistics.median(r["sdflang"]["wall_s"] for r in rounds)}
    if all(r["yardstick"] for r in rounds):
        med["yardstick_wall_s"] = statistics.median(r["yardstick"]["wall_s"] for r in rounds)
        med["ratio"] = med["sdflang_wall_s"] / med["yardstick_wall_s"]
    names = [k for k, v in rounds[0]["parts"].items() if isinstance(v, dict)]
    med["parts_wall_s"] = {k: statistics.median(r["parts"][k]["wall_s"] for r in rounds)
                           for k in names}
    print("median: sdflang {sdflang_wall_s:.2f} s".format(**med) + (
        ", yardstick {yardstick_wall_s:.2f} s, ratio {ratio:.2f}".format(**med)
        if "ratio" in med else ""))
    print("  parts: " + ", ".join(f"{k} {v:.2f} s" for k, v in med["parts_wall_s"].items()))
    if args.json:
        Path(args.json).write_text(json.dumps({"rounds": rounds, "median": med}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
