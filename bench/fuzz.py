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
from dataclasses import asdict
from multiprocessing.connection import wait
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import fuzzing  # noqa: E402 - tests/fuzzing.py, found through the path above


def _worker(conn, mutator: fuzzing.Mutator, eval_every: int, opencl_every: int,
            memory_mib: int) -> None:
    """Run inputs by index until the parent closes the pipe: reply (index, finding, kept
    as a Scene?, seconds, own peak RSS in KiB)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the run
    if memory_mib:
        limit = memory_mib * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    os.chdir(fuzzing.EXAMPLES_DIR)  # the examples' imports resolve
    conn.send("ready")  # no input's clock runs while a new worker starts
    while True:
        try:
            index = conn.recv()
        except EOFError:
            return
        _, data = mutator.make(index)
        start = time.perf_counter()
        evaluate = eval_every > 0 and index % eval_every == 0
        opencl = opencl_every > 0 and index % opencl_every == 0
        finding = fuzzing.check_input(data, evaluate=evaluate or opencl, rng_seed=index,
                                      opencl=opencl)
        elapsed = time.perf_counter() - start
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        conn.send((index, asdict(finding) if finding else None, elapsed, rss))


class Pool:
    """J workers, each with its own pipe, so that one stuck on an input can be killed alone."""

    def __init__(self, args, mutator):
        self.ctx = mp.get_context("fork")
        self.args, self.mutator = args, mutator
        self.workers: dict = {}  # connection -> [process, index or None, deadline]
        for _ in range(args.jobs):
            self._start()

    def _start(self):
        parent, child = self.ctx.Pipe()
        eval_every = round(1 / self.args.eval_fraction) if self.args.eval_fraction > 0 else 0
        opencl_every = (round(1 / self.args.opencl_fraction)
                        if self.args.opencl and self.args.opencl_fraction > 0 else 0)
        p = self.ctx.Process(target=_worker, args=(child, self.mutator, eval_every,
                                                   opencl_every, self.args.memory), daemon=True)
        p.start()
        child.close()
        self.workers[parent] = [p, None, None]
        if not parent.poll(60) or parent.recv() != "ready":
            raise SystemExit("fuzz: a worker did not start")

    def replace(self, conn):
        p = self.workers.pop(conn)[0]
        if p.is_alive():
            p.kill()
        p.join()
        conn.close()
        self._start()

    def close(self):
        for conn, (p, _, _) in list(self.workers.items()):
            conn.close()
            p.join(timeout=2)
            if p.is_alive():
                p.kill()
                p.join()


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
    import sdflang  # noqa: F401 - once, before the workers fork: they start at once
    signal.signal(signal.SIGINT, _stop)  # also where a shell started this in the background
    signal.signal(signal.SIGTERM, _stop)
    print(f"fuzz: seed {seed}, {args.inputs} inputs, {args.jobs} jobs, timeout {args.timeout} s, "
          f"{len(mutator.seeds)} seeds; findings to {args.findings}", flush=True)

    pool = Pool(args, mutator)
    next_index, done, started = 0, 0, time.perf_counter()
    distinct: dict[str, dict] = {}
    hangs, died, peak_kib, slowest = [], [], 0, (0.0, -1)
    last_report = started
    try:
        while done < args.inputs:
            now = time.perf_counter()
            for conn, slot in pool.workers.items():  # feed idle workers
                if slot[1] is None and next_index < args.inputs:
                    conn.send(next_index)
                    slot[1], slot[2] = next_index, now + args.timeout
                    next_index += 1
            busy = [s[2] for s in pool.workers.values() if s[1] is not None]
            ready = wait(list(pool.workers), timeout=max(0.0, min(busy) - now) if busy else 1)
            for conn in ready:
                slot = pool.workers[conn]
                try:
                    index, finding, elapsed, rss = conn.recv()
                except (EOFError, OSError):  # the worker died on its input: a signal
                    index, code = slot[1], slot[0].exitcode
                    pool.replace(conn)
                    if index is None:
                        continue
                    origin, data = mutator.make(index)
                    key = f"died: exit {code} ({origin.split(' | ')[0]})"
                    died.append(index)
                    if key not in distinct:
                        distinct[key] = {"count": 0, "index": index, "origin": origin}
                        save(args.findings, f"died-{index}", data,
                             f"{key}\nseed {seed} index {index}\nmade from: {origin}\n")
                    distinct[key]["count"] += 1
                    done += 1
                    continue
                slot[1] = slot[2] = None
                done += 1
                peak_kib = max(peak_kib, rss)
                slowest = max(slowest, (elapsed, index))
                if finding:
                    key = fuzzing.Finding(**finding).key
                    if key not in distinct:
                        origin, data = mutator.make(index)
                        distinct[key] = {"count": 0, "index": index, "origin": origin,
                                         "what": finding["what"]}
                        save(args.findings, f"{finding['kind']}-{index}", data,
                             f"{key}\n{finding['what']}\nseed {seed} index {index}\n"
                             f"made from: {origin}\n\n{finding['detail']}\n")
                    distinct[key]["count"] += 1
            now = time.perf_counter()
            for conn, slot in list(pool.workers.items()):  # kill the stuck ones
                if slot[1] is not None and now > slot[2]:
                    index = slot[1]
                    pool.replace(conn)
                    done += 1
                    hangs.append(index)
                    if len(hangs) <= args.max_hangs_saved:
                        origin, data = mutator.make(index)
                        save(args.findings, f"hang-{index}", data,
                             f"hang: over {args.timeout} s\nseed {seed} index {index}\n"
                             f"made from: {origin}\n")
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
