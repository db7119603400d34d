"""The limits of docs/language.md's Limits table: each at the limit (it passes), one past it (the
error, its code and position) and far past it (the error within a generous time bound, and for
the cases that once ran out of memory, within a cap on the process's memory)."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
import time

import pytest

import sdflang
from sdflang import elaborate
from sdflang.builtins import MAX_POLYGON_POINTS
from sdflang.diagnostics import Source
from sdflang.syntax import guard
from sdflang.syntax.parser import parse

MIB = 1024 * 1024
SLOW = 30  # seconds: far more than any limit should cost (a few seconds on a quiet machine)


def err(src):
    with pytest.raises(sdflang.SdfError) as e:
        sdflang.load(src)
    return e.value.diagnostics[0]


def timed_err(src, bound=SLOW):
    t = time.perf_counter()
    d = err(src)
    took = time.perf_counter() - t
    assert took < bound, f"{took:.1f} s to reach {d.code}: {d.message}"
    return d


_CHILD = textwrap.dedent(r"""
    import json, resource, sys, time
    resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[2]) * 1024 * 1024,) * 2)
    import sdflang
    from pathlib import Path
    path = Path(sys.argv[1])
    out = []
    for src in ([path] if sys.argv[3] == "file" else [path.read_text()]):
        t = time.perf_counter()
        try:
            sdflang.load(src)
            res = {"ok": True}
        except sdflang.SdfError as e:
            d = e.diagnostics[0]
            res = {"code": d.code, "line": d.span and d.span.line, "col": d.span and d.span.col,
                   "message": d.message}
        res["s"] = time.perf_counter() - t
        out.append(res)
    # the peak of this process's memory (getrusage's ru_maxrss would start at its parent's)
    hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0]
    out[-1]["peak_mib"] = int(hwm.split()[1]) / 1024
    print(json.dumps(out[-1]))
""")


def in_child(tmp_path, text, how="text", mem_mib=1536):
    """Load `text` (as text, or as a file) in a fresh process whose address space is capped."""
    path = tmp_path / "big.sdf"
    path.write_text(text)
    env = dict(os.environ, SDFLANG_CACHE_DIR=str(tmp_path / "cache"))
    p = subprocess.run([sys.executable, "-c", _CHILD, str(path), str(mem_mib), how],
                       capture_output=True, text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- block comments
def test_block_comment_of_16_mib_takes_little_memory(tmp_path):
    # the old terminal kept a backtracking frame per character: 3.6 GB for this comment
    r = in_child(tmp_path, "/*" + "x\n" * (8 * MIB) + "*/ sphere;")
    assert r.get("ok") and r["s"] < SLOW and r["peak_mib"] < 400, r


def test_block_comment_of_stars_takes_little_memory(tmp_path):
    r = in_child(tmp_path, "/*" + "* " * (8 * MIB) + "*/ sphere;")
    assert r.get("ok") and r["peak_mib"] < 400, r


def test_unterminated_block_comment_is_positioned(tmp_path):
    r = in_child(tmp_path, "sphere;\n  /*" + "* x" * (5 * MIB))
    assert (r["code"], r["line"], r["col"]) == ("E001", 2, 3) and "never closed" in r["message"], r
    assert r["peak_mib"] < 400, r


@pytest.mark.parametrize("text", ["/**/ sphere;", "/***/ sphere;", "/* a ** b * / c */ sphere;",
                                  "/* x\n * y\n **/ sphere; /* * */"])
def test_block_comments_still_end_at_the_first_close(text):
    assert sdflang.load(text).eval([[0, 0, 0]])[0] == -1
    assert err(text.replace("sphere;", "sphere; */ box;", 1)).code == "E001"


# ----------------------------------------------------------------------------- bracket nesting
@pytest.mark.parametrize("opening, closing, body", [("union { ", " }", "sphere;"),
                                                    ("(", ")", "1"), ("[", "]", "1")])
def test_nesting_limit(opening, closing, body):
    def nested(n):
        inner = opening * n + body + closing * n
        return inner if opening == "union { " else f"let a = {inner};\nsphere;"
    n = guard.MAX_NESTING
    sdflang.load(nested(n))
    d = err(nested(n + 1))
    assert d.code == "E003" and "256" in d.message
    at = nested(n + 1).index(opening.strip()[-1]) + n * len(opening)  # the 257th opening
    assert d.span.start == at and d.span.end == at + 1
    d = timed_err(nested(40 * n), bound=10)
    assert d.code == "E003" and d.span.start == at


def test_deep_scopes_without_brackets_look_names_up_at_once():
    # `for` bodies nest scopes without brackets; each level looks up `x`, defined at the top
    # (the scope walk made this quadratic: 10 s to elaborate, not counting the parse; now 0.2 s)
    from sdflang.deep import run_deep
    n = 12000
    src = Source("<input>", "let x = 1;\n" + "".join(f"for a{i} in [x] " for i in range(n))
                 + "sphere;")
    prog = parse(src)
    t = time.perf_counter()
    run_deep(elaborate.Elaborator().program, prog, elaborate.FileCtx(src, None))
    assert time.perf_counter() - t < 2


# ----------------------------------------------------------------------------- tokens
def test_token_limit(monkeypatch):
    monkeypatch.setattr(guard, "MAX_TOKENS", 1000)
    sdflang.load("sphere;" * 500)  # 1000 tokens
    d = err("sphere;" * 500 + "\nbox;")
    assert d.code == "E003" and "1000 tokens" in d.message
    assert (d.span.line, d.span.col, d.span.end - d.span.start) == (2, 1, 3)


def test_token_limit_holds_while_parsing_too(monkeypatch):
    # the count made while parsing is the exact one; the count before parsing only makes a file
    # far past the limit fail fast
    monkeypatch.setattr(guard, "MAX_TOKENS", 1000)
    monkeypatch.setattr(guard, "past_limit", lambda text: None)
    sdflang.load("sphere;" * 500)
    d = err("sphere;" * 500 + "\nbox;")
    assert d.code == "E003" and (d.span.line, d.span.col) == (2, 1)


def test_a_file_at_the_token_limit_parses_in_seconds():
    # the largest file the token limit lets through: about 4 s to parse on a quiet machine
    # (lark's parse tree, then the AST made of it: 25 to 35 s and 580 MiB)
    lines = guard.MAX_TOKENS // 13
    text = "translate(1, 0, 0) sphere(0.5);\n" * lines
    assert guard.past_limit(text) is None
    t = time.perf_counter()
    prog = parse(Source("big.sdf", text))
    took = time.perf_counter() - t
    last = prog.stmts[-1]
    assert len(prog.stmts) == lines and (last.span.line, last.span.col) == (lines, 1)
    assert took < 15, f"{took:.1f} s to parse {guard.MAX_TOKENS} tokens"


@pytest.mark.parametrize("how", ["text", "file"])
def test_16_mib_of_shapes_stops_at_the_token_limit(tmp_path, how):
    r = in_child(tmp_path, "sphere(1);\n" * (16 * MIB // 11), how)
    assert r["code"] == "E003" and "tokens" in r["message"], r
    assert r["line"] == guard.MAX_TOKENS // 5 + 1 and r["s"] < SLOW and r["peak_mib"] < 600, r


# ----------------------------------------------------------------------------- expansion steps
def _steps(src):
    e = elaborate.Elaborator()
    s = Source("<input>", src)
    e.program(parse(s), elaborate.FileCtx(s, None))
    return e.steps


@pytest.mark.parametrize("src", [
    "let a = range(50);\nlet b = range(60);\nsphere;",
    "for i in range(30) translate(i, 0, 0) sphere;",
    "def f(x) = [x, x, x];\nfor i in range(20) let a = f(i);\nsphere;",
])
def test_step_budget_is_exact(monkeypatch, src):
    used = _steps(src)
    monkeypatch.setattr(elaborate, "MAX_STEPS", used)
    sdflang.load(src)
    monkeypatch.setattr(elaborate, "MAX_STEPS", used - 1)
    d = err(src)
    assert d.code == "E003" and f"{used - 1} steps" in d.message and d.span is not None


@pytest.mark.parametrize("src, steps", [
    # the elaborator's fast paths (calls by position, plain numbers and vectors, a def body of
    # one shape) count the steps the general paths count
    ("def g(n) { n > 0 ? union { g(n - 1); translate(1, 0, 0) g(n - 1); } : sphere(0.1); }\n"
     "g(6);", 9610),
    ("def f(a, b = 2) = a * b;\nfor i in range(5) translate(x = f(i), y = f(b = 1, a = i)) "
     "rotate(angle = 90, axis = (0, 0, 1)) box((1, 2, 3), 0.1);", 768),
    ("let v = (1, 2, 3);\nfor i in range(4) translate(v * i + v.x - sin(v)) scale(v.y) "
     "color(v.z < 2 ? (1, 0, 0) : (0, 1, 0)) sphere(0.5);", 821),
])
def test_step_counts_of_common_calls(src, steps):
    assert _steps(src) == steps


def test_range_items_count_in_the_budget():
    # 13 million range items: once 2.4 GB and 20 s
    d = timed_err("".join(f"let a{i} = range(100000);\n" for i in range(130)))
    assert d.code == "E003" and "steps" in d.message
    per_let = 100_000 * elaborate.RANGE_ITEM_STEPS + 2  # the items, the call, its argument
    assert d.span.line == elaborate.MAX_STEPS // per_let + 1 and d.span.col == 1


def test_a_range_in_a_long_loop_counts_in_the_budget():
    # 10^10 range items in 46 bytes: once hours
    d = timed_err("for i in range(100000) let a = range(100000);\n")
    assert d.code == "E003" and "steps" in d.message and (d.span.line, d.span.col) == (1, 1)


def test_many_shapes_reach_the_budget_in_seconds():
    # 100,000 iterations of three shapes each: the old node cap took 49 s to reach
    d = timed_err("for i in range(100000) union { sphere(i + 1); translate(i, 0, 0) box(i + 1);"
                  " rotate(i, 0, 0) torus(i + 2, 1); }")
    assert d.code == "E003" and "steps" in d.message and d.span.line == 1


# ----------------------------------------------------------------------------- loops, ranges
def test_loop_iteration_limit():
    sdflang.load("for i in range(100000) let a = i;\nsphere;")
    d = err("for i in range(100001) let a = i;\nsphere;")
    assert d.code == "E003" and (d.span.line, d.span.col) == (1, 10) and "100001 items" in d.message
    d = timed_err("for i in range(4000000) sphere;", bound=5)
    assert d.code == "E003" and "4000000 items" in d.message


@pytest.mark.parametrize("call, shown", [
    ("range(0, 1, 1e-320)", "more than 1e+308"), ("range(-1e308, 1e308)", "more than 1e+308"),
    ("range(1e308)", "about 1e+308"), ("range(0, 3e12)", "about 3e+12"),
])
def test_huge_ranges_are_positioned_and_readable(call, shown):
    d = err(f"for i in {call} sphere;")
    assert d.code == "E003" and (d.span.line, d.span.col) == (1, 10)
    assert f"`range` of {shown} items" in d.message and len(d.message) < 100


def test_ranges_still_count_right():
    s = sdflang.load("for i in range(5, 0, -2) translate(i, 0, 0) sphere(0.5);")
    assert [s.eval([[x, 0, 0]])[0] < 0 for x in (5, 4, 3, 1)] == [True, False, True, True]
    for empty in ("range(0, 1e308, -1e308)", "range(-1e308, 1e308, -1)", "range(1e308, -1e308)"):
        assert sdflang.load(f"for i in {empty} sphere;").root is None  # no items


# ----------------------------------------------------------------------------- polygons
def _polygon(n):
    return "polygon([" + ", ".join(f"({math.cos(i / n * 6.283):.4f}, {math.sin(i / n * 6.283):.4f})"
                                   for i in range(n)) + "]);"


def test_polygon_vertex_limit():
    n = MAX_POLYGON_POINTS
    assert sdflang.load(_polygon(n)).dim == 2
    d = err(_polygon(n + 1))
    assert d.code == "E014" and (d.span.line, d.span.col) == (1, 9)
    d = timed_err(_polygon(40 * n))  # a literal list that long passes the token limit first
    assert d.code == "E003" and "tokens" in d.message


# ----------------------------------------------------------------------------- syntax errors
def test_recovering_from_many_syntax_errors_scans_a_big_text_once():
    # each of the 20 errors once scanned the whole text again, character by character
    from sdflang.syntax import parser
    text = "sphere(1);\n" * 200_000 + "let a = ;\n" * 30
    t = time.perf_counter()
    for i in range(40):
        assert parser._unclosed(text, 11 * i * 1000 + 8) == 11 * i * 1000 + 6  # in `sphere(1`
        assert parser._next_statement(text, len(text) - 10 * (i % 30) - 3) == \
            len(text) - 10 * (i % 30) - 1
    assert time.perf_counter() - t < 5


def test_a_capped_address_space_still_loads_nested_scenes(tmp_path):
    """Where the address space is too small for the big-stack thread (`ulimit -v`), the front
    end runs on a smaller stack instead of failing with "can't start new thread"."""
    res = in_child(tmp_path, "union {\n" * 200 + "sphere(1);\n" + "}\n" * 200, mem_mib=400)
    assert res.get("ok"), res


def test_syntax_errors_after_a_long_name_are_found_at_once():
    """The other-language constructs are looked for in the text just before each syntax error,
    not in all of it: a `$`-anchored search over a 40,000-letter name retried every start of it
    for each of the 20 errors (minutes)."""
    src = "sphere(" + "a" * 40000 + " b = 1);" + "r = 0.5);" * 25 + "\n"
    t = time.perf_counter()
    diags = sdflang.check(src)
    assert time.perf_counter() - t < 5
    assert [d.code for d in diags][:20] == ["E001"] * 20, diags


def test_param_dependent_work_counts_in_the_budget():
    """Arithmetic on params stays symbolic (a Sym for every scalar, checked again at run time):
    each Sym made is SYM_STEPS steps, so a loop of param-dependent transforms reaches the budget
    in seconds (15 s when only the expressions were counted)."""
    src = ("param a = 1;\nparam b = 2;\nfor i in range(60000) translate(a * i + b, a + i * b, "
           "a - i / b) rotate(angle = a * 10 + i, axis = (b, a, 1)) sphere(a + 0.1 * i * b);\n")
    d = timed_err(src, bound=8)
    assert d.code == "E003" and "steps" in d.message, d.message
    # a few param-dependent shapes are nowhere near it
    sdflang.load(src.replace("range(60000)", "range(50)"))
