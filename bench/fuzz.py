"""A long-run mutation fuzzer of sdflang's front end, with fresh seeds (a script, not a test).

    python bench/fuzz.py                                  # 100,000 inputs, a fresh seed
    python bench/fuzz.py --inputs 20000 --seed 7 --jobs 1 --timeout 5

Inputs are mutants of the examples, of the snippets in tests/fuzzing.py and of the crash
reproducers under tests/crashes/ (tests/fuzzing.py makes them, and states the promise each
must keep; tests/test_reliability.py runs the same mutations with a fixed seed in CI). Each goes
through `sdflang.load` in one of J worker processes; for a fraction of those that load
(--eval-fraction), a few points are evaluated on the python back end and the scene's OpenCL C is
written, and with --opencl the kernels are built and run too. A worker that runs past
--timeout on one input is killed and its input counted as a hang; a worker's address space is
capped (--memory) so that a runaway input fails with MemoryError instead of taking the machine.

It prints the figures (inputs, scenes, distinct findings, hangs, peak worker RSS, inputs/s) and
writes a reproducer of each distinct finding and of each hang to --findings (default
bench/fuzz-findings/, ignored by git): NAME.sdf is the input, NAME.txt what it did. A
reproducer worth keeping goes to tests/crashes/ with a comment naming what it caught.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import resource
import signal
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import fuzzing  # noqa: E402 - tests/fuzzing.py, found through the path above


def confirm(mutator, index: int, timeout: float) -> bool:
    """Whether input `index` runs past `timeout` again, alone in a fresh process (a hang seen
    in the pool may be a machine busy with other work)."""
    ctx = mp.get_context("fork")

    def run():
        os.chdir(fuzzing.EXAMPLES_DIR)
        fuzzing.check_input(mutator.make(index)[1], evaluate=True, rng_seed=index)

    p = ctx.Process(target=run, daemon=True)
    p.start()
    p.join(timeout)
    hung = p.is_alive()
    if hung:
        p.kill()
        p.join()
    return hung


def _stop(signum, frame):
    raise KeyboardInterrupt


def save(findings_dir: Path, name: str, data: bytes, note: str) -> None:
    findings_dir.mkdir(parents=True, exist_ok=True)
    (findings_dir / f"{name}.sdf").write_bytes(data)
    (findings_dir / f"{name}.txt").write_text(note, encoding="utf-8")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--inputs", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=None, help="default: a fresh one, printed")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--timeout", type=float, default=5.0, help="seconds per input")
    ap.add_argument("--eval-fraction", type=float, default=0.25,
                    help="of the inputs, the share whose Scene is evaluated and written as C")
    ap.add_argument("--opencl", action="store_true", help="also build and run the kernels")
    ap.add_argument("--opencl-fraction", type=float, default=0.01)
    ap.add_argument("--memory", type=int, default=3072, help="MiB of address space per worker")
    ap.add_argument("--findings", type=Path, default=ROOT / "bench" / "fuzz-findings")
    ap.add_argument("--max-hangs-saved", type=int, default=50)
    ap.add_argument("--json", type=Path, help="also write the figures here")
    args = ap.parse_args(argv)
    seed = args.seed if args.seed is not None else int.from_bytes(os.urandom(4), "little")
    mutator = fuzzing.Mutator(seed)
    signal.signal(signal.SIGINT, _stop)  # also where a shell started this in the background
    signal.signal(signal.SIGTERM, _stop)
    print(f"fuzz: seed {seed}, {args.inputs} inputs, {args.jobs} jobs, timeout {args.timeout} s, "
          f"{len(mutator.seeds)} seeds; findings to {args.findings}", flush=True)

    pool = fuzzing.WorkerPool(
        mutator, jobs=args.jobs, timeout=args.timeout,
        eval_every=round(1 / args.eval_fraction) if args.eval_fraction > 0 else 0,
        opencl_every=(round(1 / args.opencl_fraction)
                      if args.opencl and args.opencl_fraction > 0 else 0),
        memory_mib=args.memory)
    done, started = 0, time.perf_counter()
    distinct: dict[str, dict] = {}
    hangs, died, peak_kib, slowest = [], [], 0, (0.0, -1)
    last_report = started
    try:
        for index, outcome, elapsed, rss in pool.run(range(args.inputs)):
            done += 1
            peak_kib = max(peak_kib, rss)
            if outcome == "hang":
                hangs.append(index)
                if len(hangs) <= args.max_hangs_saved:
                    origin, data = mutator.make(index)
                    save(args.findings, f"hang-{index}", data, f"hang: over {args.timeout} s\n"
                         f"seed {seed} index {index}\nmade from: {origin}\n")
            elif outcome is not None:
                if isinstance(outcome, str):  # the worker died on it
                    died.append(index)
                    key, name, what, detail = f"{outcome} (a signal?)", f"died-{index}", outcome, ""
                else:
                    key = fuzzing.Finding(**outcome).key
                    name, what, detail = (f"{outcome['kind']}-{index}", outcome["what"],
                                          outcome["detail"])
                if key not in distinct:
                    origin, data = mutator.make(index)
                    distinct[key] = {"count": 0, "index": index, "origin": origin, "what": what}
                    save(args.findings, name, data, f"{key}\n{what}\nseed {seed} index "
                         f"{index}\nmade from: {origin}\n\n{detail}\n")
                distinct[key]["count"] += 1
            else:
                slowest = max(slowest, (elapsed, index))
            now = time.perf_counter()
            if now - last_report > 30:
                last_report = now
                print(f"  {done} inputs, {len(distinct)} distinct findings, {len(hangs)} hangs, "
                      f"{done / (now - started):.1f} inputs/s", flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    finally:
        pool.close()
    seconds = time.perf_counter() - started
    confirmed = [i for i in hangs[:args.max_hangs_saved] if confirm(mutator, i, args.timeout)]
    children_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    figures = {"seed": seed, "inputs": done, "seconds": round(seconds, 1),
               "inputs_per_s": round(done / seconds, 1) if seconds else 0.0,
               "distinct_findings": len(distinct),
               "findings": sum(d["count"] for d in distinct.values()),
               "hangs_over_timeout": len(hangs), "timeout_s": args.timeout,
               "hangs_confirmed_alone": len(confirmed), "hangs_confirmed": confirmed,
               "workers_died": len(died),
               "peak_worker_rss_mib": round(max(peak_kib, children_kib) / 1024, 1),
               "slowest_kept_s": round(slowest[0], 2), "slowest_index": slowest[1],
               "by_key": distinct}
    print(f"\n{done} inputs in {seconds:.0f} s ({figures['inputs_per_s']} inputs/s), seed {seed}")
    print(f"distinct findings: {len(distinct)} ({figures['findings']} inputs); hangs over "
          f"{args.timeout} s: {len(hangs)} ({len(confirmed)} of the first "
          f"{min(len(hangs), args.max_hangs_saved)} again when run alone); workers died: "
          f"{len(died)}")
    print(f"peak worker RSS: {figures['peak_worker_rss_mib']} MiB; slowest input that finished: "
          f"{slowest[0]:.2f} s (index {slowest[1]})")
    for key, d in sorted(distinct.items(), key=lambda kv: -kv[1]["count"]):
        print(f"  {d['count']:6}  {key}   [index {d['index']}: {d['origin']}]")
    for i in confirmed:
        print(f"  hang    index {i}: {mutator.make(i)[0]}")
    if args.json:
        args.json.write_text(json.dumps(figures, indent=1) + "\n", encoding="utf-8")
    return 1 if distinct or confirmed else 0


if __name__ == "__main__":
    sys.exit(main())
