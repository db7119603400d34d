"""The limit files of docs/language.md's Limits table, each loaded in a fresh process: the time
to the first diagnostic, the peak memory, and what was reported. A script, not a test
(tests/test_limits.py checks the same cases at limit, limit + 1 and 40 times the limit).

    python bench/limits.py                 # every case
    python bench/limits.py comment union   # the cases whose names contain a word
    python bench/limits.py --file          # give each case as a file (through the parse cache)

Each case runs with a timeout (--timeout, default 120 s) and an address-space cap (--mem-gb,
default 4), so a case that is still unbounded shows as `timeout` or `MemoryError`.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

MIB = 1024 * 1024


def _polygon(n: int) -> str:
    pts = ", ".join(f"({math.cos(6.283 * i / n):.4f}, {math.sin(6.283 * i / n):.4f})"
                    for i in range(n))
    return f"polygon([{pts}]);"


# each is 40 times a limit or more (or, for the comments, a file at the 16 MiB file-size cap)
CASES = {
    "comment_16MiB": lambda: "/*" + "x" * (16 * MIB - 16) + "*/ sphere;",
    "comment_unterminated_16MiB": lambda: "sphere;\n/*" + "x" * (16 * MIB - 16),
    "let_range_x130": lambda: "".join(f"let a{i} = range(100000);\n" for i in range(130)),
    "for_range_in_range": lambda: "for i in range(100000) let a = range(100000);\n",
    "nodes_1M": lambda: "for i in range(100000) union { sphere(i + 1); translate(i, 0, 0) "
                        "box(i + 1); rotate(i, 0, 0) torus(i + 2, 1); }\n",
    "loop_100k": lambda: "for i in range(100000) translate(i, 0, 0) sphere(1);\n",
    "union_nest_10240": lambda: "union { " * 10240 + "sphere;" + " }" * 10240 + "\n",
    "polygon_163840": lambda: _polygon(163840) + "\n",
    "sphere_16MiB": lambda: "sphere(1);\n" * (16 * MIB // 11),
    "range_tiny_step": lambda: "for i in range(0, 1, 1e-320) sphere;\n",
    "range_huge_span": lambda: "for i in range(-1e308, 1e308) sphere;\n",
    "range_1e308": lambda: "for i in range(1e308) sphere;\n",
    "def_tree_26": lambda: "def g(n) { n > 0 ? union { g(n - 1); translate(1, 0, 0) g(n - 1); } "
                           ": sphere(0.1); }\ng(26);\n",
    "param_loop_60000": lambda: "param a = 1;\nparam b = 2;\nfor i in range(60000) translate("
                                "a * i + b, a + i * b, a - i / b) rotate(angle = a * 10 + i, "
                                "axis = (b, a, 1)) sphere(a + 0.1 * i * b);\n",
    "syntax_errors_long_name": lambda: "sphere(" + "a" * 40000 + " b = 1);" + "r = 0.5);" * 25,
    # not past a limit: the largest file the token limit lets through, 13 tokens a line
    "at_token_limit": lambda: "translate(1, 0, 0) sphere(0.5);\n" * (500_000 // 13),
}

_CHILD = r"""
import json, resource, sys, time
resource.setrlimit(resource.RLIMIT_AS, (int(float(sys.argv[2]) * 2**30),) * 2)
import sdflang
from pathlib import Path
arg = sys.argv[1]
src = Path(arg) if sys.argv[3] == "file" else Path(arg).read_text()
t = time.perf_counter()
try:
    sdflang.load(src)
    out = "ok"
except sdflang.SdfError as e:
    d = e.diagnostics[0]
    sp = d.span
    out = f"{d.code} {sp.line}:{sp.col} " if sp else f"{d.code} "
    out += d.message[:100]
except BaseException as e:
    out = f"{type(e).__name__}: {str(e)[:80]}"
dt = time.perf_counter() - t
# the peak of this process's memory (getrusage's ru_maxrss would start at its parent's)
rss = int([l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0].split()[1]) / 1024
print(json.dumps({"s": round(dt, 2), "MiB": round(rss), "result": out}))
"""


def run(name: str, text: str, timeout: float, mem_gb: float, as_file: bool) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{name}.sdf"
        path.write_text(text)
        env = dict(os.environ, SDFLANG_CACHE_DIR=str(Path(tmp) / "cache"))
        try:
            p = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(mem_gb),
                                "file" if as_file else "text"], capture_output=True, text=True,
                               timeout=timeout, env=env, cwd=tmp)
        except subprocess.TimeoutExpired:
            return {"s": timeout, "MiB": None, "result": "timeout"}
        lines = p.stdout.strip().splitlines()
        if p.returncode or not lines:
            return {"s": None, "MiB": None, "result": f"exit {p.returncode}: {p.stderr[-200:]}"}
        return json.loads(lines[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("words", nargs="*")
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--mem-gb", type=float, default=4)
    ap.add_argument("--file", action="store_true")
    a = ap.parse_args()
    for name, make in CASES.items():
        if a.words and not any(w in name for w in a.words):
            continue
        text = make()
        r = run(name, text, a.timeout, a.mem_gb, a.file)
        print(f"{name:28} {len(text) / MIB:7.2f} MiB  {r['s']!s:>7} s  {r['MiB']!s:>6} MiB peak  "
              f"{r['result']}", flush=True)


if __name__ == "__main__":
    main()
