"""The mutation fuzzer's parts, shared by tests/test_reliability.py (a fixed seed, in CI) and
bench/fuzz.py (long runs with fresh seeds): the seed corpus, the mutations, and the promise
every input must keep.

The promise (docs/language.md, The command line: no Python traceback reaches a user): whatever
the bytes, `sdflang.load` returns a Scene or raises `SdfError` whose diagnostics point inside
their text (only an explicit limit or a file that cannot be read may have no position), whose
messages carry no raw control character, and no numpy `RuntimeWarning` escapes; a Scene
evaluates a few points on the python back end (the oracle) under the same promise. Anything
else is a finding, named by `Finding.key` (its kind, exception type and where it was raised),
so that one defect found a thousand times counts once.

Inputs are a pure function of (seed, index): `Mutator(seed).make(i)` gives the same bytes in
every process, so a pool of workers needs only the indices, and a hang's input is rebuilt by
the parent that killed its worker.
"""
from __future__ import annotations

import multiprocessing as mp
import os
import random
import re
import resource
import signal
import time
import traceback
import warnings
from dataclasses import asdict, dataclass
from multiprocessing.connection import wait
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES_DIR = ROOT / "examples"
CRASHES_DIR = ROOT / "tests" / "crashes"

# ------------------------------------------------------------------------------ the corpus
# short scenes at the edges of the language: every one of them must keep the promise as it is,
# and their mutants reach corners the examples do not (values at float32's and float64's ends,
# limits, degenerate transforms, render settings, imports, strings)
SNIPPETS = [
    "sphere(1e100);",
    "capsule(a = (0, 0, 0), b = (1e200, 0, 0), r = 0.5);",
    "for i in range(0, 1, 1e-320) { sphere(1); }",
    "let a = range(-1e308, 1e308);\nsphere(1);",
    "let a = range(1e308);\nsphere(1);",
    "render(width = 100000, height = 100000);\nsphere(1);",
    "render(width = 640, height = 360, aa = 16, max_steps = 100000000);\nsphere(1);",
    "param r = 1 in 0 .. 2;\nsphere(r);",
    "param t = (1, 2, 3);\ntranslate(t) box(t, 0.1);",
    "def f(n) = n <= 0 ? 1 : f(n - 1) + 1;\nsphere(f(300));",
    "def g(n) { n > 0 ? union { g(n - 1); translate(1, 0, 0) g(n - 1); } : sphere(0.1); }\ng(12);",
    "let xs = [for i in range(10) i * i];\nsphere(xs[3]);",
    "let a = 1_0;\nsphere(a);",
    "camera(eye = (0, 0, 0), target = (0, 0, 0));\nsphere(1);",
    "camera(eye = (0, 1, 0), target = (0, 0, 0), up = (0, 1, 0));\nsphere(1);",
    "light(direction = (0, 0, 0));\nsphere(1);",
    "light(position = (1, 1, 1), intensity = 1e39);\nsphere(1);",
    "smooth_union(1e39) { sphere(1); box(1); }",
    "scale(1e-320) sphere(1);",
    "scale(0) sphere(1);",
    "scale((1, 0, 1)) sphere(1);",
    "rotate(angle = 1e308, axis = (1, 1, 1)) box(1);",
    "repeat((1e-45, 1, 1)) sphere(0.1);",
    "repeat_polar(1000000) sphere(1);",
    "regular_polygon(4096, 1);",
    "regular_polygon(4097, 1);",
    "extrude(1e-40) circle(1);",
    "revolve(1e38) rect((1, 1));",
    "polygon([(0, 0), (1e39, 0), (0, 1)]);",
    "polygon([(0, 0), (1, 0)]);",
    "torus(3.4028234e38, 1);",
    "box((3.4e38, 3.4e38, 3.4e38));",
    "translate(1e38, 1e38, 1e38) sphere(1e38);",
    "color(1e39, -1, 0) sphere(1);",
    "material(color = (1, 1, 1), specular = 1e39, shininess = -1) sphere(1);",
    "checker(1e-320) sphere(1);",
    "noise(scale = 1e39) sphere(1);",
    "let v = (1, 2, 3);\nsphere(v.xyzx);",
    "let a = -0;\nsphere(1 / a);",
    "let a = 0 / 0;\nsphere(a);",
    "let a = 1e308 * 10;\nsphere(1);",
    "let a = 2 ** 1024;\nsphere(1);",
    "let a = 123456789012345678901234567890123456789;\nsphere(a);",
    "let a = sqrt(-1);\nsphere(1);",
    "let a = 1 % 0;\nsphere(1);",
    'import "missing.sdf";\nsphere(1);',
    'import "lib/parts.sdf";\nstone sphere(1);',
    'import "";',
    'import "\x1b]0;title\x07.sdf";',
    'import "../../../../etc/hostname";',
    "/* an unterminated block comment\nsphere(1);",
    "/* nested /* comments */ */ sphere(1);",
    "sphere(1); // a line comment without a newline",
    "\ufeffsphere(1);",
    "sphere(1);\r\nbox(1);\r",
    "union { }",
    "difference { sphere(1); }",
    "union { union { union { union { sphere(1); } } } }",
    "let s = sphere(1);\nlet s = box(1);\ns;",
    "def f(x) = x;\nf(f);",
    "def f() { f(); }\nf();",
    "onion(0) sphere(1);",
    "round(-1) box(1);",
]

NUMBERS = ["1e39", "-1e39", "1e308", "-1e308", "1e309", "1e-320", "1e-45", "-0", "0", "0.0",
           "3.4028234e38", "3.4028236e38", "123456789012345678901234567890", "1_0", "1__0",
           "4096", "4097", "256", "257", "100000", "100001", "1000000", "16384", "16385", "2",
           "-1", "0.5", "1e", "1.e5", ".e1", "0x10", "1e+", "9" * 400]
TOKEN_POOL = [";", "{", "}", "(", ")", "[", "]", ",", "=", "+", "-", "*", "/", "%", ".", "..",
              "?", ":", "!", "&&", "||", "==", "<", "let", "def", "for", "in", "param",
              "import", "true", "false", "sphere", "union", "translate", "range", "x", "i",
              '"x"', '"lib/parts.sdf"', "render", "camera", "light", "polygon", "extrude"]
CONTROL = ["\x00", "\x01", "\x07", "\x08", "\x0b", "\x0c", "\r", "\x1b", "\x1b[31m",
           "\x1b]0;owned\x07", "\x7f", "\x85", "\u2028", "\u202e", "\ufeff", "\ufffd",
           "\U0001f600", "\t"]
BAD_UTF8 = [b"\xff", b"\xfe", b"\xc3", b"\xe2\x82", b"\xed\xa0\x80", b"\xc0\x80",
            b"\xf4\x90\x80\x80", b"\x80"]
NESTING = [16, 64, 255, 256, 257, 300, 1000]
REPEATS = [2, 3, 10, 50, 200, 1000]
MAX_INPUT = 256 * 1024  # bytes: the fuzzer looks for wrong answers, tests/test_reliability.py
                        # for slow ones at the limits

TOKEN = re.compile(r'"[^"\n]*"?|//[^\n]*|/\*.*?(?:\*/|\Z)|(?:\d[\d_]*\.?[\d_]*|\.\d+)'
                   r'(?:[eE][+-]?\d*)?|[A-Za-z_]\w*|\.\.|&&|\|\||[=!<>]=|\s+|.', re.S)


def tokens(text: str) -> list[str]:
    """`text` cut into tokens, whitespace and comments kept as tokens of their own, so that
    "".join(tokens(text)) == text."""
    return TOKEN.findall(text)


def _is_word(tok: str) -> bool:
    return not tok.isspace() and not tok.startswith(("//", "/*"))


def corpus() -> list[tuple[str, str]]:
    """(name, text) of every seed: the examples, the snippets and the crash reproducers."""
    seeds = [(f"examples/{p.relative_to(EXAMPLES_DIR)}", p.read_text(encoding="utf-8"))
             for p in sorted(EXAMPLES_DIR.glob("*.sdf")) + sorted(EXAMPLES_DIR.glob("lib/*.sdf"))]
    seeds += [(f"snippet {i}", s) for i, s in enumerate(SNIPPETS)]
    seeds += [(f"tests/crashes/{p.name}", p.read_text(encoding="utf-8", errors="replace"))
              for p in sorted(CRASHES_DIR.glob("*.sdf")) if "// fuzz: skip" not in
              p.read_text(encoding="utf-8", errors="replace")]
    return seeds


# ------------------------------------------------------------------------------ mutations
class Mutator:
    """Mutants of the corpus: `make(i)` is input number i of the run seeded `seed`."""

    def __init__(self, seed: int | str, seeds: list[tuple[str, str]] | None = None):
        self.seed = seed
        self.seeds = seeds if seeds is not None else corpus()
        self._tokens = [tokens(text) for _, text in self.seeds]

    def make(self, index: int) -> tuple[str, bytes]:
        """(what it was made from, the input's bytes)."""
        rng = random.Random(f"{self.seed}:{index}")
        k = rng.randrange(len(self.seeds))
        toks = list(self._tokens[k]) or [" "]
        steps = rng.choice((1, 1, 1, 2, 2, 3, 5))
        names = []
        for _ in range(steps):
            op = rng.choice(TEXT_OPS)
            toks = op(self, rng, toks) or toks or [" "]
            names.append(op.__name__.lstrip("_"))
        data = "".join(toks).encode("utf-8", "surrogatepass")
        if rng.random() < 0.04:
            data, name = _bad_utf8(rng, data)
            names.append(name)
        return f"{self.seeds[k][0]} | {' '.join(names)}", data[:MAX_INPUT]

    # helpers for the operations
    @staticmethod
    def words(toks: list[str]) -> list[int]:
        return [i for i, t in enumerate(toks) if _is_word(t)] or [0]

    def other(self, rng) -> list[str]:
        return self._tokens[rng.randrange(len(self._tokens))]


def _delete(m, rng, toks):
    if len(toks) > 1:
        del toks[rng.choice(m.words(toks))]


def _duplicate(m, rng, toks):
    i = rng.choice(m.words(toks))
    toks.insert(i, toks[i] + " ")


def _insert(m, rng, toks):
    toks.insert(rng.randrange(len(toks) + 1), f" {rng.choice(TOKEN_POOL)} ")


def _swap(m, rng, toks):
    w = m.words(toks)
    i, j = rng.choice(w), rng.choice(w)
    toks[i], toks[j] = toks[j], toks[i]


def _number(m, rng, toks):
    nums = [i for i, t in enumerate(toks) if t[:1].isdigit() or t[:1] == "." and t[1:2].isdigit()]
    i = rng.choice(nums or m.words(toks))
    toks[i] = rng.choice(NUMBERS)


def _negate(m, rng, toks):
    nums = [i for i, t in enumerate(toks) if t[:1].isdigit()]
    if nums:
        i = rng.choice(nums)
        toks[i] = "-" + toks[i]


def _nest(m, rng, toks):
    """Wrap a stretch of tokens in n levels of parentheses, brackets or blocks."""
    n = rng.choice(NESTING)
    w = m.words(toks)
    i = rng.choice(w)
    j = min(len(toks), i + rng.randrange(1, 8))
    opener, closer = rng.choice((("(", ")"), ("[", "]"), ("union {", "}"), ("{", "}"),
                                 ("translate(1, 0, 0) {", "}"), ("-", ""), ("!", ""),
                                 ("true ? ", " : 0")))
    toks[i:j] = [opener * n, *toks[i:j], closer * n]


def _repeat(m, rng, toks):
    """Repeat a stretch of tokens many times."""
    i = rng.randrange(len(toks))
    j = min(len(toks), i + rng.randrange(1, 12))
    piece = "".join(toks[i:j]) or ";"
    k = min(rng.choice(REPEATS), max(1, MAX_INPUT // (4 * len(piece))))
    toks[i:j] = [piece * k]


def _control(m, rng, toks):
    """A control or otherwise unusual character inside a token, a string or between tokens."""
    c = rng.choice(CONTROL)
    strings = [i for i, t in enumerate(toks) if t.startswith('"')]
    if strings and rng.random() < 0.5:
        i = rng.choice(strings)
        s = toks[i]
        cut = rng.randrange(1, max(2, len(s)))
        toks[i] = s[:cut] + c + s[cut:]
    else:
        toks.insert(rng.randrange(len(toks) + 1), c)


def _splice(m, rng, toks):
    """Tokens of another seed put in at a random place (or in place of a stretch)."""
    other = m.other(rng)
    a = rng.randrange(len(other))
    piece = other[a: a + rng.randrange(1, 40)]
    i = rng.randrange(len(toks) + 1)
    j = i + (rng.randrange(0, 10) if rng.random() < 0.5 else 0)
    toks[i:j] = piece


def _snippet(m, rng, toks):
    """A whole snippet after a statement."""
    ends = [i + 1 for i, t in enumerate(toks) if t in (";", "}")] or [0]
    toks.insert(rng.choice(ends), "\n" + rng.choice(SNIPPETS) + "\n")


def _string(m, rng, toks):
    strings = [i for i, t in enumerate(toks) if t.startswith('"')]
    i = rng.choice(strings or m.words(toks))
    toks[i] = rng.choice(['""', '"x"', '"lib/parts.sdf"', '"missing.sdf"', '"../x.sdf"', '"."',
                          '"lib"', '"lib/"', '"imports.sdf"', '"/"', '"a\\"b"', '"' + "a" * 5000
                          + '"', '"\x1b[2J"', '"x', "'x'"])


def _truncate(m, rng, toks):
    del toks[rng.randrange(len(toks)):]


def _bad_utf8(rng, data: bytes) -> tuple[bytes, str]:
    i = rng.randrange(len(data) + 1)
    return data[:i] + rng.choice(BAD_UTF8) + data[i:], "bad_utf8"


# weights by repetition: the cheap token edits most often, the expensive ones now and then
TEXT_OPS = ([_delete, _duplicate, _insert, _swap] * 3 + [_number] * 4 + [_negate, _nest,
            _repeat, _control, _splice, _splice, _snippet, _snippet, _string, _truncate])


# ------------------------------------------------------------------------------ the promise
@dataclass
class Finding:
    kind: str       # crash (an exception other than SdfError), span, control, warning, hang
    what: str       # the exception's type and message, or what was wrong
    where: str      # file:line where it was raised (inside sdflang where possible)
    detail: str     # the traceback or the diagnostic's text

    @property
    def key(self) -> str:
        return f"{self.kind}: {self.what.split(':')[0]} at {self.where}"


PRINTABLE_OK = {"\n", "\t"}


def _where(exc: BaseException) -> str:
    """file:line of the innermost frame inside sdflang (else the innermost frame)."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if "/sdflang/" in f.filename.replace(os.sep, "/")]
    f = (ours or frames or [None])[-1]
    if f is None:
        return "?"
    path = f.filename.replace(os.sep, "/")
    short = path[path.rfind("sdflang/"):] if "/sdflang/" in path else Path(path).name
    return f"{short}:{f.lineno}"


def diagnostic_problems(diagnostics, allow_unpositioned=("E003", "E002", "E020")) -> list[str]:
    """What is wrong with `diagnostics` of an SdfError: spans outside their text, a missing
    span where the code needs one, raw control characters in what the CLI prints."""
    problems = []
    if not diagnostics:
        return ["SdfError without diagnostics"]
    for d in diagnostics:
        try:
            text_out = d.render()
        except Exception as e:  # noqa: BLE001 - a finding, reported by the caller
            problems.append(f"render() raised {type(e).__name__}: {e}")
            continue
        bad = sorted({c for c in text_out if not c.isprintable() and c not in PRINTABLE_OK})
        if bad:
            problems.append(f"control characters in the message of {d.code}: {bad!r}")
        if not isinstance(d.message, str) or not d.message:
            problems.append(f"empty message: {d!r}")
        span = d.span
        if span is None:
            if d.code not in allow_unpositioned:
                problems.append(f"{d.code} without a position: {d.message[:200]}")
            continue
        text = span.source.text
        lines = text.split("\n")
        if not (0 <= span.start <= span.end <= len(text)):
            problems.append(f"{d.code} offsets {span.start}..{span.end} outside the text")
        elif span.line < 1 or span.col < 1 or span.line > len(lines) + 1:
            problems.append(f"{d.code} at line {span.line} of {len(lines)}")
        elif span.line <= len(lines) and span.col > len(lines[span.line - 1]) + 1:
            problems.append(f"{d.code} at column {span.col} beyond the line")
        elif span.line != text.count("\n", 0, span.start) + 1:
            problems.append(f"{d.code}: line {span.line} is not the line of offset {span.start}")
    return problems


def points_for(dim: int, rng: random.Random):
    import numpy as np

    pts = [[0.0] * dim, [1.0] * dim, [-3.5] * dim, [1e3] * dim, [0.25, -7.0, 2.0][:dim]]
    pts += [[rng.uniform(-5, 5) for _ in range(dim)] for _ in range(3)]
    return np.array(pts, dtype=np.float64)


def check_input(data: bytes, evaluate: bool = True, rng_seed: int = 0,
                opencl: bool = False) -> Finding | None:
    """Load `data` (the imports resolve against the working directory) and check the promise;
    `evaluate`: also evaluate a few points of a Scene on the python back end and write its
    OpenCL C (`sdflang compile`'s text, no build); `opencl`: also evaluate them with the OpenCL
    kernels (a build: seconds). None if the promise was kept."""
    import numpy as np

    import sdflang

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        stage = "load"
        try:
            scene = sdflang.load(data, name="<fuzz>")
            if evaluate and scene.root is not None:
                stage = "eval"
                d = scene.eval(points_for(scene.dim, random.Random(rng_seed)))
                if not isinstance(d, np.ndarray) or d.shape != (8,):
                    return Finding("crash", f"eval returned {type(d).__name__} "
                                   f"{getattr(d, 'shape', '')}", "sdflang/scene.py", "")
                stage = "compile"
                scene.opencl_source()
                if opencl:
                    stage = "opencl"
                    scene.eval(points_for(scene.dim, random.Random(rng_seed)), backend="opencl")
        except sdflang.SdfError as e:
            problems = diagnostic_problems(e.diagnostics)
            if problems:
                kind = "control" if problems[0].startswith("control") else "span"
                return Finding(kind, problems[0], _where(e) if kind == "span" else "message",
                               str(e)[:4000])
        except RecursionError as e:
            return Finding("crash", f"RecursionError: {e}", _where(e), traceback.format_exc())
        except Exception as e:  # noqa: BLE001 - exactly what the fuzzer looks for
            return Finding("crash", f"{type(e).__name__}: {str(e)[:300]}", _where(e),
                           f"in {stage}:\n" + traceback.format_exc()[-6000:])
        for w in caught:
            if issubclass(w.category, RuntimeWarning):
                return Finding("warning", f"RuntimeWarning: {w.message}",
                               f"{Path(w.filename).name}:{w.lineno}", str(w.message))
    return None


# ------------------------------------------------------------------------------ the workers
def cap_memory(mib: int) -> None:
    """Let this process's address space grow by at most `mib` MiB from its size now (a forked
    child starts with its parent's mappings: an OpenCL runtime alone maps gigabytes)."""
    try:
        with open("/proc/self/statm") as f:
            now = int(f.read().split()[0]) * resource.getpagesize()
    except OSError:
        now = 0
    limit = now + mib * 1024 * 1024
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _worker(conn, mutator: Mutator, eval_every: int, opencl_every: int, memory_mib: int) -> None:
    """Run inputs by index until the pipe closes; reply (index, finding as a dict or None,
    seconds, own peak RSS in KiB)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent stops the run
    if memory_mib:
        cap_memory(memory_mib)
    os.chdir(EXAMPLES_DIR)  # the examples' imports resolve
    conn.send("ready")  # no input's clock runs while a worker starts
    while True:
        try:
            index = conn.recv()
        except EOFError:
            return
        _, data = mutator.make(index)
        start = time.perf_counter()
        opencl = opencl_every > 0 and index % opencl_every == 0
        finding = check_input(data, evaluate=opencl or (eval_every > 0 and index % eval_every == 0),
                              rng_seed=index, opencl=opencl)
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        conn.send((index, asdict(finding) if finding else None, time.perf_counter() - start, rss))


class WorkerPool:
    """`jobs` forked worker processes, each with its own pipe, so that one stuck on an input can
    be killed alone (the front end runs on a thread of its own: only a process can be stopped).
    `run(indices)` yields (index, outcome, seconds, worker's peak RSS in KiB) in the order they
    finish; outcome is a finding as a dict, None (the promise kept), "hang" (killed after
    `timeout`) or "died: exit N" (the worker ended on the input, e.g. by a signal)."""

    def __init__(self, mutator: Mutator, jobs: int = 1, timeout: float = 5.0, eval_every: int = 4,
                 opencl_every: int = 0, memory_mib: int = 3072):
        import sdflang  # noqa: F401 - once, before the workers fork: they start at once

        self.ctx = mp.get_context("fork")
        self.mutator, self.timeout = mutator, timeout
        self.options = (eval_every, opencl_every, memory_mib)
        self.workers: dict = {}  # connection -> [process, index or None, deadline]
        for _ in range(jobs):
            self._start()

    def _start(self):
        parent, child = self.ctx.Pipe()
        p = self.ctx.Process(target=_worker, args=(child, self.mutator, *self.options),
                             daemon=True)
        p.start()
        child.close()
        if not parent.poll(120) or parent.recv() != "ready":
            raise RuntimeError("a fuzz worker did not start")
        self.workers[parent] = [p, None, None]

    def _replace(self, conn):
        p = self.workers.pop(conn)[0]
        if p.is_alive():
            p.kill()
        p.join()
        conn.close()
        self._start()

    def run(self, indices):
        todo = iter(indices)
        pending = True
        while True:
            now = time.perf_counter()
            for conn, slot in self.workers.items():  # feed the idle workers
                if slot[1] is None and pending:
                    index = next(todo, None)
                    if index is None:
                        pending = False
                        break
                    conn.send(index)
                    slot[1], slot[2] = index, now + self.timeout
            busy = [s[2] for s in self.workers.values() if s[1] is not None]
            if not busy and not pending:
                return
            for conn in wait(list(self.workers), timeout=max(0.0, min(busy) - now)):
                slot = self.workers[conn]
                index = slot[1]
                try:
                    reply = conn.recv()
                except (EOFError, OSError):  # the worker died on its input
                    code = slot[0].exitcode
                    self._replace(conn)
                    if index is not None:
                        yield index, f"died: exit {code}", 0.0, 0
                    continue
                slot[1] = slot[2] = None
                yield reply
            now = time.perf_counter()
            for conn, slot in list(self.workers.items()):  # kill the stuck ones
                if slot[1] is not None and now > slot[2]:
                    index = slot[1]
                    self._replace(conn)
                    yield index, "hang", self.timeout, 0

    def close(self):
        for conn, (p, _, _) in list(self.workers.items()):
            conn.close()
            p.join(timeout=2)
            if p.is_alive():
                p.kill()
                p.join()
        self.workers.clear()
