"""The reliability suite (issue 12, "Keep it so"): sdflang's promises under hostile input, at its
limits, under concurrency and when killed, each checked the way a user would see it.

(a) the mutation fuzzer of bench/fuzz.py (its parts are tests/fuzzing.py) with a fixed seed,
    a few thousand inputs split into shards for pytest-xdist: every input loads or fails with
    positioned diagnostics free of control characters, no other exception, no numpy warning;
(b) every crash reproducer ever found, one file each under tests/crashes/ (a header names what
    it caught and what must happen now), each run in a forked child with a memory cap and a
    timeout so that a regression fails the test instead of taking the machine;
(c) each limit of docs/language.md's Limits table (the value read from the table, so the two
    cannot drift) at the limit, one past it and 40 times it: the message code and a generous
    time bound, in a capped child as in (b);
(d) concurrency: eight command-line processes of one new scene sharing one fresh cache;
(e) kill tests: SIGINT, SIGTERM, SIGHUP and SIGKILL while loading, rendering and writing: the
    old output intact, no temporary file left (after SIGKILL, the next write sweeps it).
The cache-corruption matrix is tests/test_cache.py. The command line runs as
`sys.executable -m sdflang` with a private SDFLANG_CACHE_DIR and CI=true; only (d) and (e) need
OpenCL, everything else is the front end and the python back end.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import re
import resource
import signal
import subprocess
import sys
import time
import traceback
import warnings
from pathlib import Path

import numpy as np
import pytest

import fuzzing

ROOT = Path(__file__).resolve().parent.parent
CRASHES = ROOT / "tests" / "crashes"
LANGUAGE_MD = ROOT / "docs" / "language.md"
TIME_BOUND = 10.0        # CPU seconds: reaching any limit, loading any reproducer
MEMORY_MIB = 2048        # MiB a capped child may add to its address space (a 16 MiB file fits
                         # well inside; a runaway input fails with MemoryError, not the machine)


# ------------------------------------------------------------------------------ a capped child
def _case(src, cwd: Path | None) -> dict:
    """Load `src` (a path, bytes or text) and, if it loads, evaluate a few points and write its
    OpenCL C: what happened, as plain data."""
    import sdflang

    if cwd is not None:
        os.chdir(cwd)
    out = {"status": "ok", "codes": [], "text": "", "problems": [], "crash": ""}
    # the front end's CPU time (all threads of this process), not the wall clock's: the bound
    # is on sdflang's work, and xdist's other workers share the cores
    start = time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            try:
                scene = sdflang.load(src)
            finally:
                out["load_seconds"] = time.process_time() - start
            if scene.root is not None:
                scene.eval(fuzzing.points_for(scene.dim, __import__("random").Random(0)))
                scene.opencl_source()
        except sdflang.SdfError as e:
            out.update(status="error", codes=[d.code for d in e.diagnostics], text=str(e)[:20000],
                       problems=fuzzing.diagnostic_problems(e.diagnostics))
        except BaseException as e:  # noqa: BLE001 - what the test reports
            out.update(status="crash", crash=f"{type(e).__name__}: {str(e)[:500]}\n"
                       + traceback.format_exc()[-3000:])
    out["problems"] += [f"RuntimeWarning: {w.message} ({Path(w.filename).name}:{w.lineno})"
                        for w in caught if issubclass(w.category, RuntimeWarning)]
    return out


def capped(src, cwd: Path | None = None, timeout: float = TIME_BOUND * 3,
           memory_mib: int = MEMORY_MIB) -> dict:
    """`_case(src, cwd)` in a forked child with its address space capped and a timeout; adds
    `seconds`, and status "hang" (killed after `timeout`) or "died" (a signal)."""
    ctx = mp.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def child():
        fuzzing.cap_memory(memory_mib)
        try:
            send.send(_case(src, cwd))
        except MemoryError:
            send.send({"status": "crash", "crash": "MemoryError", "codes": [], "text": "",
                       "problems": [], "load_seconds": 0.0})

    start = time.perf_counter()
    p = ctx.Process(target=child, daemon=True)
    p.start()
    send.close()
    try:
        if recv.poll(timeout):
            try:
                result = recv.recv()
            except EOFError:
                result = None
        else:
            result = {"status": "hang"}
    finally:
        if p.is_alive():
            p.kill()
        p.join()
    if result is None:
        result = {"status": "died", "crash": f"exit code {p.exitcode}"}
    result["seconds"] = time.perf_counter() - start
    return result


def describe(r: dict) -> str:
    load = f" (loaded in {r['load_seconds']:.1f} s)" if "load_seconds" in r else ""
    return (f"{r['status']} in {r['seconds']:.1f} s{load}, codes {r.get('codes')}\n"
            f"{r.get('crash', '')}{r.get('text', '')[:1500]}\n{r.get('problems', '')}")


# ------------------------------------------------------------------------------ (a) the fuzzer
FUZZ_SEED = 12          # fixed: CI never fails at random
FUZZ_INPUTS = 2400
FUZZ_SHARDS = 8         # parallel-friendly: xdist spreads the shards over its workers
FUZZ_CASE_SECONDS = 10  # one input; every seed loads in well under a second


@pytest.mark.parametrize("shard", range(FUZZ_SHARDS))
def test_fixed_seed_fuzz(shard):
    """One shard of the fixed-seed run, in one worker process (tests/fuzzing.py's WorkerPool:
    an input that runs away is killed with its process, not left running on a thread)."""
    mutator = fuzzing.Mutator(FUZZ_SEED)
    pool = fuzzing.WorkerPool(mutator, jobs=1, timeout=FUZZ_CASE_SECONDS, eval_every=4,
                              memory_mib=MEMORY_MIB)
    found: dict[str, str] = {}
    try:
        for index, outcome, _, _ in pool.run(range(shard, FUZZ_INPUTS, FUZZ_SHARDS)):
            if outcome is None:
                continue
            origin, data = mutator.make(index)
            if outcome == "hang" and not _hangs_alone(mutator, index):
                continue  # slow only while the machine was busy (xdist's other workers)
            if isinstance(outcome, str):  # a hang, or the worker died
                key, what = outcome.split(":")[0], outcome
            else:
                key, what = fuzzing.Finding(**outcome).key, outcome["what"] + "\n" + \
                    outcome["detail"][-1500:]
            found.setdefault(key, f"input {index} ({origin}): {what}\n{data[:300]!r}")
    finally:
        pool.close()
    assert not found, (f"{len(found)} distinct findings (python bench/fuzz.py --seed "
                       f"{FUZZ_SEED} --inputs {FUZZ_INPUTS} finds them too; keep each under "
                       "tests/crashes/):\n\n" + "\n\n".join(f"{k}\n{v}" for k, v in found.items()))


def _hangs_alone(mutator, index) -> bool:
    """Whether input `index` runs past the bound again, run alone in a fresh worker with three
    times the time (a hang is confirmed so, as bench/fuzz.py confirms its hangs)."""
    pool = fuzzing.WorkerPool(mutator, jobs=1, timeout=3 * FUZZ_CASE_SECONDS, eval_every=4,
                              memory_mib=MEMORY_MIB)
    try:
        return any(outcome == "hang" for _, outcome, _, _ in pool.run([index]))
    finally:
        pool.close()


def test_fuzz_inputs_are_deterministic():
    a, b = fuzzing.Mutator(FUZZ_SEED), fuzzing.Mutator(FUZZ_SEED)
    assert [a.make(i) for i in range(0, 3000, 97)] == [b.make(i) for i in range(0, 3000, 97)]
    assert fuzzing.Mutator(FUZZ_SEED + 1).make(5) != a.make(5)


# ------------------------------------------------------------------------------ (b) crashes
def _header(path: Path) -> dict[str, list[str]]:
    """The `// key: value` lines at the top of a reproducer."""
    fields: dict[str, list[str]] = {}
    for line in path.read_bytes().decode("utf-8", "replace").splitlines():
        m = re.match(r"//\s*(caught|expect|forbid|fuzz):\s*(.*)", line)
        if m:
            fields.setdefault(m[1], []).append(m[2].strip())
        elif line.strip() and not line.startswith("//"):
            break
    return fields


REPRODUCERS = sorted(CRASHES.glob("*.sdf"))


def test_reproducers_have_headers():
    assert len(REPRODUCERS) >= 20
    for path in REPRODUCERS:
        h = _header(path)
        assert h.get("caught") and h.get("expect"), f"{path.name}: needs // caught: and // expect:"


def check_expected(r: dict, expect: str, forbid=()) -> None:
    """`expect`: what may happen, `ok` (loads and evaluates), `any` (the promise only) or
    the codes the first error may have (`E016`, `E014 E019`, `ok E003`)."""
    assert r["status"] not in ("crash", "hang", "died"), describe(r)
    assert not r["problems"], describe(r)
    allowed = expect.split()
    if r["status"] == "ok":
        assert "ok" in allowed or "any" in allowed, f"expected {expect}: {describe(r)}"
    elif "any" not in allowed:
        assert r["codes"][0] in allowed, f"expected {expect}: {describe(r)}"
    for text in forbid:  # a string, or /a regular expression/
        found = (re.search(text[1:-1], r.get("text", "")) if len(text) > 2 and text[0] == "/"
                 == text[-1] else text in r.get("text", ""))
        assert not found, f"the messages show {text!r}: {describe(r)}"
    # the bound is on the front end (a limit is reached in seconds); evaluating and writing
    # the C of what loaded is bounded by capped()'s timeout
    assert r["load_seconds"] < TIME_BOUND, f"loading took {r['load_seconds']:.1f} CPU-s: {describe(r)}"


@pytest.mark.parametrize("path", REPRODUCERS, ids=lambda p: p.stem)
def test_crash_reproducer(path):
    h = _header(path)
    check_expected(capped(path, cwd=path.parent), h["expect"][0], h.get("forbid", ()))


def _special_files(tmp: Path) -> dict[str, str]:
    """Scenes that import what no reproducer file can hold: a FIFO, a symlink to a device, a
    symlink loop (each name -> the scene's text)."""
    os.mkfifo(tmp / "fifo.sdf")
    (tmp / "zero.sdf").symlink_to("/dev/zero")
    (tmp / "loop_a.sdf").symlink_to(tmp / "loop_b.sdf")
    (tmp / "loop_b.sdf").symlink_to(tmp / "loop_a.sdf")
    return {"fifo": 'import "fifo.sdf";\nsphere(1);\n',
            "symlink-to-dev-zero": 'import "zero.sdf";\nsphere(1);\n',
            "symlink-loop": 'import "loop_a.sdf";\nsphere(1);\n',
            "directory": 'import "sub";\nsphere(1);\n'}


@pytest.mark.parametrize("case", ["fifo", "symlink-to-dev-zero", "symlink-loop", "directory"])
def test_import_of_special_file(case, tmp_path):
    """Issue 12 §1, §3: only regular files are read, a refusal is E020 saying why."""
    (tmp_path / "sub").mkdir()
    scene = tmp_path / "scene.sdf"
    scene.write_text(_special_files(tmp_path)[case], encoding="utf-8")
    r = capped(scene, cwd=tmp_path)
    check_expected(r, "E020")
    if case == "symlink-loop":
        assert "symbolic links" in r["text"], describe(r)


@pytest.mark.parametrize("case", ["fifo", "symlink-to-dev-zero", "/dev/zero", "/dev/urandom"])
def test_special_file_as_scene(case, tmp_path):
    """Issue 12 §1, §3: the main SCENE likewise (today a device is "no such file")."""
    _special_files(tmp_path)
    path = case if case.startswith("/") else tmp_path / {"fifo": "fifo.sdf",
                                                         "symlink-to-dev-zero": "zero.sdf"}[case]
    r = capped(Path(path), cwd=tmp_path)
    check_expected(r, "E002")  # the scene itself: it cannot be read as a program
    assert "no such file" not in r["text"].lower(), describe(r)


@pytest.mark.parametrize("case", ["fifo", "/dev/zero"])
def test_special_file_as_scene_on_the_command_line(case, tmp_path):
    """Issue 12 §3: `sdflang check` of a FIFO or a device says which rule refused it (today:
    "no such file")."""
    _special_files(tmp_path)
    try:
        p = cli(tmp_path, "check", "fifo.sdf" if case == "fifo" else case, timeout=TIME_BOUND * 3,
                memory_mib=MEMORY_MIB)
    except subprocess.TimeoutExpired:
        pytest.fail(f"`sdflang check {case}` still running after {TIME_BOUND * 3:.0f} s")
    assert p.returncode in (1, 2), p.stderr[-2000:]  # a scene error, or a usage error
    assert "E020" in p.stderr or "regular file" in p.stderr, p.stderr[-2000:]
    assert "no such file" not in p.stderr.lower() and "internal error" not in p.stderr, p.stderr


# ------------------------------------------------------------------------------ (c) limits
def documented_limits() -> dict[str, tuple[int, str]]:
    """docs/language.md's Limits table: "what | value" of each row (lower case) -> (the value
    as a number, its error)."""
    text = LANGUAGE_MD.read_text(encoding="utf-8")
    section = text.split("## Limits", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 3 and re.match(r"[\d,.]+", cells[1]):
            m = re.match(r"([\d,.]+)\s*(MiB|KiB)?", cells[1])
            value = float(m[1].replace(",", "")) * {None: 1, "KiB": 1024, "MiB": 2**20}[m[2]]
            rows[f"{cells[0]} | {cells[1]}".lower()] = (int(value), cells[2])
    return rows


def limit(*words: str, default: int) -> int:
    """The value of the row whose text has all `words`, else the issue's figure `default`."""
    for row, (value, _) in documented_limits().items():
        if all(w in row for w in words):
            return value
    return default


# each family: (the documented row's words, the figure, scene(n) for n of the counted
# thing, the code past the limit). At the limit the scene must load (its first error, where it
# must have one by construction, is given instead).
def _recursion(n):  # n nested calls being expanded at once
    return f"def f(n) = n <= 0 ? 0 : f(n - 1);\nsphere(1 + f({n - 1}));\n"


def _range(n):
    return f"let a = range({n});\nsphere(1);\n"


def _loop(n):  # n iterations, each making a shape (one: more would reach the step budget first)
    return f"for i in range({n}) sphere(0.25);\n"


def _errors(n):
    return "sphere(-1);\n" * n


def _polygon(n):
    pts = ", ".join(f"({np.cos(2 * np.pi * k / n):.6f}, {np.sin(2 * np.pi * k / n):.6f})"
                    for k in range(n))
    return f"polygon([{pts}]);\n"


def _lights(n):
    return "light(direction = (0, -1, 0));\n" * n + "sphere(1);\n"


def _blocks(n):  # n brackets open at once: n - 1 blocks, then the call's parenthesis
    return "union {\n" * (n - 1) + "sphere(1);\n" + "}\n" * (n - 1)


def _parentheses(n):
    return "let a = " + "(" * n + "1" + ")" * n + ";\nsphere(a);\n"


def _render_width(n):
    return f"render(width = {n}, height = 16);\nsphere(1);\n"


FAMILIES = {
    "recursion": (("recursion",), 256, _recursion, "E021"),
    "range-items": (("items of one `range`",), 100_000, _range, "E003"),
    "loop-iterations": (("loop iterations",), 100_000, _loop, "E003"),
    "errors": (("errors reported",), 20, _errors, "E003"),
    "polygon": (("vertices",), 4096, _polygon, "E014 E003"),
    "lights": (("light",), 8, _lights, "E003"),
    "nesting-blocks": (("nesting",), 256, _blocks, "E003"),
    "nesting-parentheses": (("nesting",), 256, _parentheses, "E003"),
    "render-width": (("width",), 16384, _render_width, "E014 E019"),
}


@pytest.mark.parametrize("at", ["limit", "limit+1", "40x"])
@pytest.mark.parametrize("family", FAMILIES)
def test_limit(family, at):
    words, default, make, code = FAMILIES[family]
    n = limit(*words, default=default)
    count = {"limit": n, "limit+1": n + 1, "40x": 40 * n}[at]
    r = capped(make(count))
    if family == "errors":  # the limit is on what is reported: 20 errors, then one E003
        assert r["status"] == "error", describe(r)
        assert r["codes"][:min(count, n)] == ["E014"] * min(count, n), describe(r)
        assert r["codes"][n:] in ([], ["E003"]) if at == "limit" else r["codes"][n:] == ["E003"]
        assert r["load_seconds"] < TIME_BOUND and not r["problems"], describe(r)
    else:
        check_expected(r, "ok" if at == "limit" else code)
    if at != "limit":
        assert not re.search(r"\d{12}", r["text"]), f"an unreadable count: {describe(r)}"


def test_documented_limits():
    """The limits issue 12 asks for have rows in docs/language.md's Limits table."""
    rows = " / ".join(documented_limits())
    for words in (("nesting",), ("mib",), ("width",)):
        assert any(all(w in row for w in words) for row in documented_limits()), \
            f"no row of docs/language.md's Limits mentions {words}: {rows}"


def _padded(size: int) -> bytes:
    """A scene of exactly `size` bytes: one sphere, then line comments."""
    head = b"sphere(1);\n"
    line = b"// " + b"x" * 60 + b"\n"
    body = line * ((size - len(head)) // len(line))
    rest = size - len(head) - len(body)
    return head + body + (b"//" + b"y" * (rest - 3) + b"\n" if rest >= 3 else b"\n" * rest)


@pytest.mark.parametrize("at", ["limit", "limit+1", "40x"])
def test_file_size_limit(at, tmp_path):
    """Issue 12 §1: a size cap on every file read (16 MiB); a scene past it is E002, refused
    without reading it (an import past it is E020: tests/test_files.py)."""
    n = limit("mib", default=16 * 2**20)
    f = tmp_path / "big.sdf"
    if at == "40x":  # sparse: refused by its size, never read (today: 640 MiB read)
        with open(f, "wb") as out:
            out.truncate(40 * n)
    else:
        f.write_bytes(_padded(n if at == "limit" else n + 1))
    check_expected(capped(f, cwd=tmp_path), "ok" if at == "limit" else "E002")


def test_sixteen_megabyte_block_comment():
    """Issue 12 §1: memory linear in the input (today a 16 MB comment takes 3.6 GB)."""
    text = "/*" + "c" * 16_000_000 + "*/\nsphere(1);\n"
    check_expected(capped(text, memory_mib=1024), "ok")


@pytest.mark.parametrize("name", ["ir-nodes-40x", "wide-file", "50-megabytes"])
def test_work_budget(name, tmp_path):
    """Issue 12 §1: hitting the expansion budget costs seconds, also from a flat file (today:
    49 s for 1,000,000 IR nodes, no answer after 300 s at 3.4 GB for 50 MB of `sphere(1);`);
    the reproducers under tests/crashes/ hold the small files that ran away."""
    n = limit("ir nodes", default=1_000_000)
    f = tmp_path / "w.sdf"
    if name == "ir-nodes-40x":  # a binary tree of about 40 times the budget's nodes
        depth = int(np.ceil(np.log2(40 * n)))
        f.write_text("def g(n) { n > 0 ? union { g(n - 1); translate(1, 0, 0) g(n - 1); } "
                     f": sphere(0.1); }}\ng({depth});\n", encoding="utf-8")
    else:  # 1.5 million statements under the file size cap, 5 million over it
        f.write_bytes(b"sphere(1);\n" * (1_500_000 if name == "wide-file" else 5_000_000))
    check_expected(capped(f, cwd=tmp_path), "E003" if name != "50-megabytes" else "E002")


def test_cli_render_size_cap(tmp_path):
    """Issue 12 §1: --width 16384 --height 16384 --aa 16 (1 TiB) is a usage error."""
    (tmp_path / "s.sdf").write_text("sphere(1);\n", encoding="utf-8")
    p = cli(tmp_path, "render", "s.sdf", "--backend", "python", "--width", "16384", "--height",
            "16384", "--aa", "16", "-o", "s.png", timeout=30, memory_mib=MEMORY_MIB)
    assert p.returncode == 2 and "E030" in p.stderr, p.stderr[-2000:]


# ------------------------------------------------------------------------------ the command line
def cli_env(cache: Path) -> dict:
    env = dict(os.environ, SDFLANG_CACHE_DIR=str(cache), CI="true", SDFLANG_BACKGROUND_BUILD="0",
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return env


def _cap(memory_mib):
    def pre():  # in the new process before it runs Python: its size is small and known
        limit = memory_mib * 1024 * 1024
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    return pre


def cli(cwd: Path, *args, cache: Path | None = None, timeout=120, memory_mib=None):
    return subprocess.run([sys.executable, "-m", "sdflang", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=cli_env(cache or cwd / "cache"),
                          preexec_fn=_cap(memory_mib) if memory_mib else None)


CONCURRENT_SCENE = ("camera(eye = (0, 1, 4), target = (0, 0, 0));\n"
                    "color(0.8, 0.3, 0.2) smooth_union(0.3) {{ sphere(0.8); "
                    "translate(0.9, 0, 0) box(0.7); }}\n"
                    "color(0.7, 0.7, 0.7) plane((0, 1, 0), -1);\n// {}\n")


def _pixels(path: Path) -> bytes:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert not buf.has_error and pixels.size, f"{path.name} is not a whole image"
    return pixels.tobytes()


def test_concurrent_processes(tmp_path):
    """Issue 12: eight processes of one new scene, one fresh cache: all succeed, alike."""
    scene = tmp_path / "c.sdf"
    scene.write_text(CONCURRENT_SCENE.format(tmp_path.name), encoding="utf-8")
    np.save(tmp_path / "p.npy", np.random.default_rng(1).uniform(-2, 2, (500, 3)))
    env = cli_env(tmp_path / "cache")
    runs = []
    for k in range(8):
        args = (["render", "c.sdf", "-o", f"r{k}.png", "--width", "96", "--height", "64", "-q"]
                if k % 2 else ["eval", "c.sdf", "--points", "p.npy", "--backend", "opencl",
                               "-o", f"e{k}.npy"]) + ["--engine", "compiled"]
        runs.append(subprocess.Popen([sys.executable, "-m", "sdflang", *args], cwd=tmp_path,
                                     env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE))
    results = [(p.wait(timeout=300), p.stderr.read().decode()) for p in runs]
    for p in runs:
        p.stdout.close()
        p.stderr.close()
    assert [rc for rc, _ in results] == [0] * 8, results
    renders = {_pixels(tmp_path / f"r{k}.png") for k in range(1, 8, 2)}  # (the metadata
    # holds each render's time)
    evals = {(tmp_path / f"e{k}.npy").read_bytes() for k in range(0, 8, 2)}
    assert len(renders) == 1 and len(evals) == 1
    assert not [f.name for f in tmp_path.iterdir() if f.name.startswith(".")]


# ------------------------------------------------------------------------------ (e) kill tests
KILL_SIZE = ("--width", "1600", "--height", "1600")
KILL_SCENE = ("camera(eye = (0, 0, 3), target = (0, 0, 0));\n"
              "material(color = checker(0.05, (0.9, 0.2, 0.1), (0.1, 0.3, 0.9))) "
              "box((3, 3, 0.2));\n")


@pytest.fixture(scope="module")
def kill_dir(tmp_path_factory):
    """A scene, its whole render at the kill tests' size (made first, which also warms the
    cache that the kill tests share), and the old output a killed render must leave alone."""
    d = tmp_path_factory.mktemp("kill")
    (d / "k.sdf").write_text(KILL_SCENE, encoding="utf-8")
    cache = tmp_path_factory.getbasetemp() / "kill-cache"
    start = time.perf_counter()
    p = cli(d, "render", "k.sdf", "-o", "whole.png", *KILL_SIZE, "-q", cache=cache)
    assert p.returncode == 0, p.stderr
    p = cli(d, "render", "k.sdf", "-o", "old.png", "--width", "32", "-q", cache=cache)
    assert p.returncode == 0, p.stderr
    return d, cache, time.perf_counter() - start


def _temp_files(d: Path, name: str) -> list[str]:
    return [f.name for f in d.iterdir() if f.name.startswith(f".{name}.")]


def _default_action(sig):
    """For the child: `sig` back to its default action. A test run under `nohup` (or a CI
    runner that ignores SIGHUP) hands its children an ignored SIGHUP, and sdflang leaves a signal
    it started out ignoring ignored, as a user under nohup wants."""
    def reset():
        if sig != signal.SIGKILL:
            signal.signal(sig, signal.SIG_DFL)
    return reset


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM", "SIGHUP", "SIGKILL"])
def test_kill_during_render(sig, kill_dir, tmp_path):
    d, cache, warm = kill_dir
    sig = getattr(signal, sig)
    old = (d / "old.png").read_bytes()
    whole = _pixels(d / "whole.png")
    (tmp_path / "k.sdf").write_bytes((d / "k.sdf").read_bytes())
    landed = []
    for point in ("load", "render", "write"):
        out = tmp_path / "out.png"
        out.write_bytes(old)
        p = subprocess.Popen([sys.executable, "-m", "sdflang", "render", "k.sdf", "-o", "out.png",
                              *KILL_SIZE, "-q"], cwd=tmp_path, env=cli_env(cache),
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             preexec_fn=_default_action(sig))
        start = time.perf_counter()
        if point == "load":
            time.sleep(0.3)
        elif point == "render":
            time.sleep(min(2.0, warm / 4))
        else:  # the moment the temporary file beside the output appears
            while p.poll() is None and not _temp_files(tmp_path, "out.png") \
                    and time.perf_counter() - start < 120:
                time.sleep(0.002)
        during = p.poll() is None
        if during:
            p.send_signal(sig)
        rc = p.wait(timeout=120)
        err = p.stderr.read().decode()
        p.stderr.close()
        now = out.read_bytes()
        if during and rc != 0 and now == old:
            landed.append(point)
        elif during and rc != 0:  # the signal came after the output was renamed into place,
            # before the process ended: the new output, whole (a loaded machine's timing)
            assert _pixels(out) == whole, \
                f"{signal.Signals(sig).name} at {point}: an output neither old nor whole\n{err}"
        else:  # the signal came too late: the render finished, and whole
            assert rc == 0 and _pixels(out) == whole, \
                f"{point}: rc {rc}, an output neither old nor whole\n{err}"
        left = _temp_files(tmp_path, "out.png")
        if sig != signal.SIGKILL:
            assert not left, f"{signal.Signals(sig).name} at {point} left {left}\n{err}"
        elif left:  # nothing can clean up after SIGKILL: the next write of out.png sweeps it
            q = cli(tmp_path, "render", "k.sdf", "-o", "out.png", "--width", "32", "-q",
                    cache=cache)
            assert q.returncode == 0, q.stderr
            assert not _temp_files(tmp_path, "out.png"), "the next write left the stale temp file"
    assert "load" in landed and len(landed) >= 2, f"the signal landed only at {landed}"
