#!/usr/bin/env python3
"""sdflang's geometry benchmark: meshes, bakes, contours and mesh files, beside the peers
(fidget and fogleman/sdf, installed outside the repository) run in the same invocation, since
this machine's speed drifts and only figures from one run compare. A script, not a test.

    python bench/geometry.py --fidget-cli $PEERS/fidget/target/release/fidget-cli \\
        --sdfcad-python $PEERS/sdfcad-venv/bin/python --json bench/latest-geometry.json

($PEERS: a directory outside the checkout where the peers are installed, bench/README.md,
"Geometry"; without the two flags, or $FIDGET_CLI and $SDFCAD_PYTHON, they are skipped.)

What it measures (the issue's targets; bench/README.md, "Geometry"):
  mesh N      scene A's geometry without its floor (a_mesh.sdf) over the cube [-10/3, 10/3]^3,
              `Scene.mesh(bounds=..., resolution=N)` at N = 256 and 512: median of --reps
              calls after a first warm-up one (field + extraction + welded mesh in memory),
              with its triangle count
  cold 256    a whole `python -m sdflang mesh a_mesh.sdf -o x.stl --bounds ... --resolution
              256` process with a fresh, empty SDFLANG_CACHE_DIR (PoCL's build included), then
              the same process again on the caches it left
  evals 512   the field evaluations of the 512 mesh (its `stats`)
  bake 512    the memory of `Scene.bake(bounds=..., resolution=512, band=3)` (SparseGrid.nbytes)
  contour     `Scene.contours(bounds=FLAT_BOX, resolution=4096)` of examples/flat2d.sdf, warm
              (median)
  writers     binary STL and 3MF of the 512 mesh (geometry.meshfiles.write_mesh, median)
  peers       fidget's CLI (dual contouring, octree depth 8 and 9 = 256 and 512 cells) through
              ../shared/bench/peers/fidget/run_fidget.py, and fogleman/sdf (its PyPI fork
              sdfcad) through ../shared/bench/peers/fogleman_sdf/mesh_scene_a.py --grid N,
              each with its triangle count; skipped, with a note, where not given or absent.

Each sdflang part is skipped with a note where the API or command it needs is not there.
It prints a markdown table (job, sdflang, target, fidget, fogleman/sdf), then the notes, and
writes every figure, the date and the machine as JSON (--json).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# the shared bench files: beside the checkout (as bench/bench.py looks), or beside the folder
# of worktrees it sits in
DEFAULT_SHARED = next((d for d in (ROOT.parent / "shared" / "bench",
                                   ROOT.parent.parent / "shared" / "bench") if d.is_dir()),
                      ROOT.parent / "shared" / "bench")

BOUNDS_TEXT = "-3.3333,-3.3333,-3.3333,3.3333,3.3333,3.3333"
BOX = ((-3.3333,) * 3, (3.3333,) * 3)
# flat2d's box is given: the language cannot promise one for it (a `round` of a difference)
FLAT_BOX = ((-2.8, -2.2), (2.8, 2.0))
SIZES = (256, 512)
PARTS = ("mesh", "cold", "bake", "contour", "writers", "fidget", "sdf")
FIDGET_DEPTH = {256: 8, 512: 9}  # fidget's octree depth: 2^depth cells along the cube

# (key, job, target text, target value, unit of the value) in the table's order
TARGETS = (
    ("mesh_256", "mesh 256³, warm", "≤ 0.15 s", 0.15, "s"),
    ("mesh_512", "mesh 512³, warm", "≤ 0.4 s", 0.4, "s"),
    ("cold_256", "mesh 256³, cold (whole process, PoCL build)", "≤ 1.5 s", 1.5, "s"),
    ("process_256", "mesh 256³, whole process, caches warm", "—", None, "s"),
    ("evaluations_512", "field evaluations, 512³", "≤ 6 M", 6e6, "count"),
    ("bake_512", "bake 512³, band ±3 cells, memory", "≤ 16 MiB", 16 * 2 ** 20, "bytes"),
    ("contour_4096", "contour 4096², flat2d.sdf, warm", "≤ 0.1 s", 0.1, "s"),
    ("write_stl_512", "write binary STL, 512³ mesh", "≤ 0.1 s", 0.1, "s"),
    ("write_3mf_512", "write 3MF, 512³ mesh", "≤ 1 s", 1.0, "s"),
)


# ------------------------------------------------------------------------------- arguments
def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5, help="timed calls per warm figure")
    ap.add_argument("--parts", default=",".join(PARTS),
                    help=f"what to run, of {','.join(PARTS)} (sdf: fogleman/sdf)")
    ap.add_argument("--shared", type=Path, default=DEFAULT_SHARED,
                    help="the shared bench directory (scenes/, peers/)  [default: "
                         "../shared/bench beside the checkout]")
    ap.add_argument("--sdfcad-python", default=os.environ.get("SDFCAD_PYTHON"),
                    help="a Python whose `import sdf` is fogleman/sdf (e.g. a venv with "
                         "sdfcad)  [default: $SDFCAD_PYTHON; skipped without it]")
    ap.add_argument("--fidget-cli", default=os.environ.get("FIDGET_CLI"),
                    help="fidget's CLI binary  [default: $FIDGET_CLI; skipped without it]")
    ap.add_argument("--json", default=str(HERE / "latest-geometry.json"),
                    help="write the figures here ('' for nowhere)  [default: %(default)s]")
    args = ap.parse_args(argv)
    parts = [p.strip() for p in args.parts.split(",") if p.strip()]
    unknown = [p for p in parts if p not in PARTS]
    if unknown:
        ap.error(f"unknown part(s) {', '.join(unknown)}; the parts are {', '.join(PARTS)}")
    if args.reps < 1:
        ap.error("--reps must be at least 1")
    args.parts = parts
    return args


# ------------------------------------------------------------------------------- helpers
def skipped(why: str) -> dict:
    return {"skipped": why}


_SCRATCH: list = []  # the temporary directories of a run, removed at its end


def scratch() -> Path:
    _SCRATCH.append(Path(tempfile.mkdtemp(prefix="sdflang-geometry-")))
    return _SCRATCH[-1]


def guarded(part, *args) -> dict:
    """`part(*args)`, or a note of why it failed: one broken part does not lose the others'
    figures (the peers' above all)."""
    try:
        return part(*args)
    except Exception as e:  # noqa: BLE001 - reported in the table's notes and the JSON
        return skipped(f"failed: {type(e).__name__}: {str(e).strip()[:300]}")


def timed(call, reps: int):
    """(median seconds, all seconds, the last result, median CPU seconds of this process's
    threads) of `reps` calls of `call()`."""
    times, cpus, out = [], [], None
    for _ in range(reps):
        c0, t0 = time.process_time(), time.perf_counter()
        out = call()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(times), times, out, statistics.median(cpus)


def child_cpu() -> float:
    """CPU seconds of the finished child processes so far (for a peer's whole process)."""
    import resource

    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def jsonable(v):
    """Figures as JSON can hold them (numpy scalars and arrays, tuples, paths)."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if hasattr(v, "tolist"):
        return jsonable(v.tolist())
    if isinstance(v, float):
        return round(v, 6)
    if v is None or isinstance(v, (bool, int, str)):
        return v
    return str(v)


def evaluation_parts(stats: dict) -> dict:
    """The parts of the evaluations a job's stats name (`evaluations_lattice`, …), by part."""
    return {k[len("evaluations_"):]: int(v) for k, v in stats.items()
            if str(k).startswith("evaluations_") and isinstance(v, (int, float))}


def evaluations_of(stats: dict):
    """The field evaluations a geometry job reports in its stats, or None."""
    for key in ("evaluations", "field_evaluations", "evals"):
        if isinstance(stats.get(key), (int, float)):
            return int(stats[key])
    for key, v in stats.items():
        if "evaluation" in str(key) and isinstance(v, (int, float)):
            return int(v)
    return None


def machine() -> dict:
    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    out = {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(),
           "python": platform.python_version()}
    try:
        out["load_average"] = [round(x, 2) for x in os.getloadavg()]
    except OSError:
        pass
    return out


def last_json_line(text: str):
    for line in reversed(text.splitlines()):
        if line.startswith("{"):
            try:
                return json.loads(line)
            except ValueError:
                return None
    return None


# ------------------------------------------------------------------------------- sdflang
def sdflang_mesh(scene, n: int, reps: int) -> tuple[dict, object]:
    if not hasattr(scene, "mesh"):
        return skipped("Scene.mesh is not available in this checkout"), None
    call = lambda: scene.mesh(bounds=BOX, resolution=n)  # noqa: E731
    call()  # warm-up: the program's build and first launch
    med, times, mesh, cpu = timed(call, reps)
    stats = dict(getattr(mesh, "stats", {}) or {})
    return {"seconds": med, "all_s": times, "cpu_s": cpu, "triangles": int(len(mesh.faces)),
            "vertices": int(len(mesh.vertices)), "stats": stats,
            "call": f"sdflang.load(a_mesh.sdf).mesh(bounds={BOX}, resolution={n})"}, mesh


def sdflang_processes(scene_path: Path, n: int) -> tuple[dict, dict]:
    """The whole `sdflang mesh` process twice: with a fresh, empty SDFLANG_CACHE_DIR (cold:
    PoCL's build and the parser's tables included), then again on the caches it left (once
    any background build it started is over)."""
    tmp = scratch()
    cache = tmp / "cache"
    cache.mkdir()
    out = tmp / "x.stl"
    cmd = [sys.executable, "-m", "sdflang", "mesh", str(scene_path), "-o", str(out),
           "--bounds", BOUNDS_TEXT, "--resolution", str(n)]
    # PoCL's cache goes with sdflang's: drop the one this process's sdflang pointed PoCL at
    env = {k: v for k, v in os.environ.items() if not k.startswith("POCL_")}
    env.update(PYTHONPATH=str(ROOT), SDFLANG_CACHE_DIR=str(cache))
    shown = "sdflang mesh a_mesh.sdf -o x.stl --bounds %s --resolution %d" % (BOUNDS_TEXT, n)

    def once(what: str) -> dict:
        c0, t0 = child_cpu(), time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        wall, cpu = time.perf_counter() - t0, child_cpu() - c0
        if p.returncode != 0:
            if "no such command" in p.stderr.lower():
                return skipped("the `sdflang mesh` command is not available in this checkout")
            first = next((line for line in p.stderr.splitlines() if line.strip()), "")
            return skipped(f"`{shown}` failed (exit {p.returncode}): {first.strip()}")
        result = {"seconds": wall, "process_cpu_s": cpu, "cmd": shown, "cache": what}
        if out.exists():
            result["triangles"] = (out.stat().st_size - 84) // 50
        return result

    cold = once("fresh empty SDFLANG_CACHE_DIR")
    if "skipped" in cold:
        return cold, skipped("no cold run")
    cold["cache_files_after"] = sum(1 for p in cache.rglob("*") if p.is_file())
    deadline = time.time() + 120
    while list(cache.rglob("*.building")) and time.time() < deadline:
        time.sleep(0.1)
    return cold, once("the caches the cold run left")


def sdflang_bake(scene, n: int, band: int) -> dict:
    if not hasattr(scene, "bake"):
        return skipped("Scene.bake is not available in this checkout")
    t0 = time.perf_counter()
    grid = scene.bake(bounds=BOX, resolution=n, band=band)
    seconds = time.perf_counter() - t0
    out = {"bytes": int(grid.nbytes), "mib": grid.nbytes / 2 ** 20, "seconds": seconds,
           "band": band, "call": f"Scene.bake(bounds={BOX}, resolution={n}, band={band})"}
    if getattr(grid, "coords", None) is not None:
        out["bricks"] = int(len(grid.coords))
    return out


def sdflang_contour(scene2d, n: int, reps: int) -> dict:
    if not hasattr(scene2d, "contours"):
        return skipped("Scene.contours is not available in this checkout")
    call = lambda: scene2d.contours(bounds=FLAT_BOX, resolution=n)  # noqa: E731
    call()
    med, times, c, cpu = timed(call, reps)
    return {"seconds": med, "all_s": times, "cpu_s": cpu, "paths": len(c.paths),
            "points": int(sum(len(p) for p in c.paths)),
            "call": f"sdflang.load(examples/flat2d.sdf).contours(bounds={FLAT_BOX}, "
                    f"resolution={n})"}


def sdflang_writer(mesh, ext: str, reps: int) -> dict:
    from sdflang.geometry import meshfiles

    if mesh is None:
        return skipped("no 512³ mesh to write")
    if meshfiles.format_of("x" + ext) is None:
        return skipped(f"no {ext} writer in sdflang.geometry.meshfiles in this checkout")
    tmp = scratch()
    path = tmp / ("a" + ext)
    meshfiles.write_mesh(path, mesh)  # warm-up (imports, the page cache)
    med, times, _, _ = timed(lambda: meshfiles.write_mesh(path, mesh), reps)
    return {"seconds": med, "all_s": times, "bytes": path.stat().st_size,
            "triangles": int(len(mesh.faces))}


# ------------------------------------------------------------------------------- peers
def fidget_mesh(cli: str | None, script: Path, n: int) -> dict:
    if not cli:
        return skipped("fidget: no --fidget-cli / $FIDGET_CLI given")
    if not os.access(cli, os.X_OK):
        return skipped(f"fidget: {cli} is not an executable")
    if not script.exists():
        return skipped(f"fidget: {script} is not there")
    tmp = str(scratch())
    cmd = [sys.executable, str(script), "--jobs", f"mesh{FIDGET_DEPTH[n]}", "--threads",
           str(os.cpu_count() or 2), "--frames", "3", "--out", tmp]
    p = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "FIDGET_CLI": cli})
    res = last_json_line(p.stdout)
    if p.returncode != 0 or not res or res.get("ms_per_frame") is None:
        return skipped(f"fidget failed: {(p.stderr or p.stdout).strip()[-300:]}")
    # its own figure: the mean of 3 iterations of shape build + octree + dual contouring, in
    # one process (the first iteration's JIT included); the process's CPU time is all three
    return {"seconds": res["ms_per_frame"] / 1000, "triangles": res.get("triangles"),
            "cmd": f"FIDGET_CLI=… python {script.name} " + " ".join(cmd[2:-2]), "raw": res}


def fogleman_mesh(python: str | None, script: Path, n: int) -> dict:
    if not python:
        return skipped("fogleman/sdf: no --sdfcad-python / $SDFCAD_PYTHON given")
    if not os.access(python, os.X_OK):
        return skipped(f"fogleman/sdf: {python} is not an executable")
    if not script.exists():
        return skipped(f"fogleman/sdf: {script} is not there")
    cmd = [python, str(script), "--grid", str(n)]
    c0, t0 = child_cpu(), time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, child_cpu() - c0
    res = last_json_line(p.stdout)
    if p.returncode != 0 or not res or "generate_s" not in res:
        return skipped(f"fogleman/sdf failed: {(p.stderr or p.stdout).strip()[-300:]}")
    # its own figure: sdf.generate (field + marching cubes, a triangle soup); the process's
    # wall and CPU time include Python's start-up, the imports and its np.unique of the vertices
    return {"seconds": res["generate_s"], "triangles": res.get("triangles"),
            "process_wall_s": wall, "process_cpu_s": cpu,
            "cmd": f"python {script.name} --grid {n}", "raw": res}


# ------------------------------------------------------------------------------- the table
def _count(v) -> str:
    if v is None:
        return "?"
    return f"{v / 1e6:.2f}M" if v >= 1e6 else f"{v / 1e3:.0f}k" if v >= 1e3 else str(v)


def cell(entry, unit: str = "s") -> str:
    """One figure of the table: '0.123 s (137k triangles)', '5.21 M', '12.3 MiB', or '—'."""
    if entry is None or (isinstance(entry, dict) and "skipped" in entry):
        return "—"
    if unit == "count":
        if not isinstance(entry, dict):
            return f"{entry / 1e6:.2f} M"
        parts = ", ".join(f"{v / 1e6:.2f} M {k}" for k, v in entry.get("parts", {}).items())
        return f"{entry['count'] / 1e6:.2f} M" + (f" ({parts})" if parts else "")
    if unit == "bytes":
        return f"{entry['bytes'] / 2 ** 20:.1f} MiB"
    sec = entry["seconds"]
    text = f"{sec:.3f} s" if sec >= 0.01 else f"{sec * 1000:.2f} ms"
    if entry.get("triangles") is not None:
        text += f" ({_count(entry['triangles'])} triangles)"
    return text


def value_of(entry, unit: str):
    if entry is None or (isinstance(entry, dict) and "skipped" in entry):
        return None
    if unit == "count":
        return entry["count"] if isinstance(entry, dict) else entry
    return entry["bytes"] if unit == "bytes" else entry["seconds"]


def table(figures: dict) -> str:
    """The markdown table of a run's figures (the structure main() builds)."""
    ours, fid, fog = (figures.get(k, {}) for k in ("sdflang", "fidget", "fogleman/sdf"))
    lines = ["| job | sdflang | target | fidget | fogleman/sdf |", "|---|---|---|---|---|"]
    for key, job, target_text, target, unit in TARGETS:
        v = value_of(ours.get(key), unit)
        mark = "" if v is None or target is None else " ✓" if v <= target else " ✗"
        lines.append(f"| {job} | {cell(ours.get(key), unit)}{mark} | {target_text} | "
                     f"{cell(fid.get(key), unit)} | {cell(fog.get(key), unit)} |")
    return "\n".join(lines)


def notes(figures: dict) -> list[str]:
    out = []
    for who in ("sdflang", "fidget", "fogleman/sdf"):
        for key, entry in figures.get(who, {}).items():
            if isinstance(entry, dict) and "skipped" in entry:
                out.append(f"{who} {key}: {entry['skipped']}")
            elif isinstance(entry, dict) and entry.get("cmd"):
                out.append(f"{who} {key}: `{entry['cmd']}`")
    return out


def met(figures: dict) -> dict:
    ours = figures.get("sdflang", {})
    out = {}
    for key, _, _, target, unit in TARGETS:
        if target is None:
            continue
        v = value_of(ours.get(key), unit)
        out[key] = None if v is None else bool(v <= target)
    return out


# ------------------------------------------------------------------------------- main
def run(args) -> dict:
    shared = args.shared
    scene_path = shared / "scenes" / "a_mesh.sdf"
    ours, fid, fog = {}, {}, {}
    parts = set(args.parts)
    scene = mesh512 = None
    if parts & {"mesh", "bake", "writers", "cold"}:
        if not scene_path.exists():
            sys.exit(f"{scene_path} is not there: give the shared bench directory (--shared)")
    if parts & {"mesh", "bake", "writers"}:
        import sdflang

        scene = sdflang.load(scene_path)
    fidget_script = shared / "peers" / "fidget" / "run_fidget.py"
    sdf_script = shared / "peers" / "fogleman_sdf" / "mesh_scene_a.py"
    # each size's sdflang and peer figures taken one after the other: the machine drifts
    for n in SIZES:
        key = f"mesh_{n}"
        if "mesh" in parts or ("writers" in parts and n == 512):
            got = guarded(sdflang_mesh, scene, n, args.reps)
            ours[key], mesh = (got, None) if isinstance(got, dict) else got
            if n == 512:
                mesh512 = mesh
                if "skipped" not in ours[key]:
                    ev = evaluations_of(ours[key]["stats"])
                    ours["evaluations_512"] = skipped(
                        "the mesh's stats name no field evaluations") if ev is None else {
                        "count": ev, "parts": evaluation_parts(ours[key]["stats"])}
                else:
                    ours["evaluations_512"] = skipped("no 512³ mesh")
            print(f"# sdflang {key}: {cell(ours[key])}", file=sys.stderr, flush=True)
        if "fidget" in parts:
            fid[key] = guarded(fidget_mesh, args.fidget_cli, fidget_script, n)
            print(f"# fidget {key}: {cell(fid[key])}", file=sys.stderr, flush=True)
        if "sdf" in parts:
            fog[key] = guarded(fogleman_mesh, args.sdfcad_python, sdf_script, n)
            print(f"# fogleman/sdf {key}: {cell(fog[key])}", file=sys.stderr, flush=True)
    if "writers" in parts:
        ours["write_stl_512"] = guarded(sdflang_writer, mesh512, ".stl", args.reps)
        ours["write_3mf_512"] = guarded(sdflang_writer, mesh512, ".3mf", args.reps)
    mesh512 = None
    if "bake" in parts:
        ours["bake_512"] = guarded(sdflang_bake, scene, 512, 3)
    if "contour" in parts:
        import sdflang

        flat = sdflang.load(ROOT / "examples" / "flat2d.sdf")
        ours["contour_4096"] = guarded(sdflang_contour, flat, 4096, args.reps)
    if "cold" in parts:
        # byte-compile the package as `pip install` does, so the cold process does not
        subprocess.run([sys.executable, "-m", "compileall", "-q", str(ROOT / "sdflang")],
                       check=True)
        got = guarded(sdflang_processes, scene_path, 256)
        ours["cold_256"], ours["process_256"] = (got, got) if isinstance(got, dict) else got
    return {"sdflang": ours, "fidget": fid, "fogleman/sdf": fog}


def main(argv=None) -> int:
    args = parse_args(argv)
    sys.path.insert(0, str(ROOT))
    started = datetime.datetime.now(datetime.timezone.utc)
    mach = machine()
    try:
        from sdflang.opencl import runtime

        mach["opencl_device"] = runtime.get_runtime().describe()
    except Exception as e:  # noqa: BLE001 - the device is a note, not a requirement
        mach["opencl_device"] = f"none ({type(e).__name__}: {e})"
    try:
        figures = run(args)
    finally:
        import shutil

        for d in _SCRATCH:
            shutil.rmtree(d, ignore_errors=True)
    mach["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    print(f"# geometry benchmark, {started:%Y-%m-%d %H:%M} UTC, {mach['cpu']}, "
          f"{mach['cores']} cores, load {mach.get('load_average')}; only same-run ratios compare")
    print(table(figures))
    for line in notes(figures):
        print(f"- {line}")
    if args.json:
        doc = {"date": started.isoformat(timespec="seconds"), "machine": mach,
               "command": "python bench/geometry.py " + " ".join(argv if argv is not None
                                                                 else sys.argv[1:]),
               "bounds": BOUNDS_TEXT, "reps": args.reps, "targets_met": met(figures),
               "figures": figures}
        Path(args.json).write_text(json.dumps(jsonable(doc), indent=1, ensure_ascii=False) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
