"""The language server's latency: `sdflang lsp` driven over stdio by a real client (pytest-lsp's,
tests/lsp_client.py) through random edits of the examples.

    python bench/lsp_latency.py [--edits 1000] [--seed 16] [--json FILE]

For each edit (an insertion or deletion at a random place, as tests/test_lsp.py makes them) one
request at a random position — hover, completion, definition, document symbols in turn — is
timed from send to answer; every answer must come without a server error. Then each example is
opened alone and the time from didOpen to its diagnostics (a whole check by the front end) is
timed. Prints median, p90 and maximum per request kind. Target: every answer within 0.2 s.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import random
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from lsp_client import Session, random_edit  # noqa: E402

PIECES = ["(", ")", "{", "}", "[", "]", ";", ",", "=", ".", "..", '"', "/*", "*/", "//", "\n",
          " ", "let ", "def ", "for ", "if ", "in ", "else ", "import ", "sphere", "union",
          "translate(", "1", "0.5", "-", "x", "param p = 1 in 0 .. 2;"]
KINDS = ("hover", "completion", "definition", "symbols")


def summary(xs: list[float]) -> dict:
    xs = sorted(xs)
    return {"n": len(xs), "median_ms": round(1000 * statistics.median(xs), 2),
            "p90_ms": round(1000 * xs[int(0.9 * (len(xs) - 1))], 2),
            "max_ms": round(1000 * xs[-1], 2)}


async def run(edits: int, seed: int) -> dict:
    work = Path(tempfile.mkdtemp(prefix="sdflang-lsp-bench-"))
    shutil.copytree(ROOT / "examples", work / "examples")
    examples = sorted((work / "examples").glob("*.sdf"))
    lsp = await Session.start(work)
    rng = random.Random(seed)
    times = {k: [] for k in KINDS}
    try:
        per_file = max(1, edits // len(examples))
        done = 0
        for path in examples:
            if done >= edits:
                break
            uri = lsp.open(path)
            await lsp.diagnostics(uri)
            for k in range(min(per_file, edits - done)):
                start, end, new = random_edit(rng, lsp.docs[uri][1], PIECES)
                lsp.edit(uri, start, end, new)
                pos = lsp.position(uri, rng.randrange(len(lsp.docs[uri][1]) + 1))
                kind = KINDS[k % 4]
                t0 = time.perf_counter()
                if kind == "hover":
                    await lsp.hover(uri, pos)
                elif kind == "completion":
                    await lsp.completion(uri, pos)
                elif kind == "definition":
                    await lsp.definition(uri, pos)
                else:
                    await lsp.symbols(uri)
                times[kind].append(time.perf_counter() - t0)
                done += 1
            lsp.close(uri)
        checks = []
        for path in examples:
            t0 = time.perf_counter()
            uri = lsp.open(path)
            await lsp.diagnostics(uri)
            checks.append(time.perf_counter() - t0)
            lsp.close(uri)
        errors = lsp.errors_logged()
    finally:
        await lsp.stop()
        shutil.rmtree(work, ignore_errors=True)
    out = {k: summary(v) for k, v in times.items() if v}
    out["all_requests"] = summary([x for v in times.values() for x in v])
    out["open_to_diagnostics"] = summary(checks)
    out["server_errors"] = len(errors)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edits", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    result = asyncio.run(run(args.edits, args.seed))
    print(f"{'':22s} {'n':>5s} {'median':>9s} {'p90':>9s} {'max':>9s}")
    for k, v in result.items():
        if isinstance(v, dict):
            print(f"{k:22s} {v['n']:5d} {v['median_ms']:7.1f}ms {v['p90_ms']:7.1f}ms "
                  f"{v['max_ms']:7.1f}ms")
    print(f"server errors: {result['server_errors']}")
    if args.json:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
    return 0 if result["server_errors"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
