"""Fuzz tests of the whole front end (`sdflang.load`): whatever the input, it either loads or
raises `SdfError` whose diagnostics point inside the text (docs/language.md, The command line: no Python traceback
reaches a user for any input).

(a) programs generated from the project's own grammar with `hypothesis.extra.lark.from_lark`
    (names mix built-ins, plain identifiers and C/OpenCL words; numbers in every literal form);
(b) token-level mutants (delete, duplicate, insert, swap) of every example file, seeded;
(c) robustness: a NUL byte, invalid UTF-8, a 1 MB file, 5,000-deep nesting of parentheses and
    blocks, a 20,000-shape union and a 20,000-term sum, with their results checked.

Any other exception (RecursionError, KeyError, AssertionError inside sdflang, …) fails the test.
"""
from __future__ import annotations

import contextlib
import random
import signal
import threading
import time
from pathlib import Path

import lark
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark
from lark.grammar import Terminal

import sdflang
from sdflang.syntax.parser import grammar_text

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.sdf")) + sorted((ROOT / "examples/lib").glob("*.sdf"))
GRAMMAR = lark.Lark(grammar_text(), parser="lalr", lexer="basic")
CASE_SECONDS = 10  # one generated program or mutant; the examples load in well under 0.1 s

# ------------------------------------------------------------------------------ terminals
BUILTIN_NAMES = ["sphere", "box", "torus", "cylinder", "plane", "circle", "rect", "polygon",
                 "union", "intersection", "difference", "smooth_union", "translate", "rotate",
                 "scale", "repeat", "repeat_polar", "round", "onion", "extrude", "revolve",
                 "color", "material", "checker", "stripes", "noise", "range", "pi", "tau", "deg",
                 "sin", "cos", "sqrt", "min", "max", "length", "mix", "camera", "light",
                 "render", "background", "soft", "x", "y", "z", "r", "k"]
PLAIN_NAMES = ["a", "b", "f", "g", "v", "_t", "foo", "n2"]
C_NAMES = ["kernel", "__kernel", "float", "float3", "int", "main", "NAN", "INFINITY", "void",
           "return", "if", "while", "struct", "global", "constant", "double", "get_global_id",
           "M_PI", "fabs", "sdf_scene", "p", "d"]
NUMBERS = ["0", "1", "2", "3", "7", "10", "0.5", "1.25", ".5", "2.", "1e-3", "2.5E+2", "1e3",
           "00", "1e9", "1e999", "0.0001"]
STRINGS = ['"lib/parts.sdf"', '"x.sdf"', '""', '"missing.sdf"', '"examples/lib/parts.sdf"',
           '"../x"']
# what follows each token: mostly a space, sometimes nothing (tokens may then lex together), a
# newline or a comment, so that comments and positions on later lines are exercised
SEPARATORS = [" ", " ", " ", "\n", "", "\t", " /* c */ ", " // c\n"]


def _tokens(values) -> st.SearchStrategy[str]:
    return st.sampled_from([v + sep for v in values for sep in SEPARATORS])


def explicit_terminals() -> dict[str, st.SearchStrategy[str]]:
    """A strategy for every terminal of the grammar: keywords and punctuation as themselves,
    NAME / NUMBER / STRING from the pools above, each followed by a separator."""
    strategies = {t.name: _tokens([t.pattern.value]) for t in GRAMMAR.terminals
                  if t.pattern.type == "str"}
    strategies.update(NAME=_tokens(BUILTIN_NAMES + PLAIN_NAMES + C_NAMES),
                      NUMBER=_tokens(NUMBERS), STRING=_tokens(STRINGS),
                      WS=st.sampled_from([" ", "\n", "\t", "\r\n"]),
                      LINE_COMMENT=st.just("// note\n"), BLOCK_COMMENT=st.just("/* a\nb */"))
    return strategies


PROGRAMS = from_lark(GRAMMAR, explicit=explicit_terminals())


def bounded_programs(budget: int = 20) -> st.SearchStrategy[str]:
    """Like PROGRAMS (the same from_lark rule table and terminal strategies), but once `budget`
    tokens are out every rule takes its smallest expansion. Plain from_lark draws trees that
    mostly overrun Hypothesis's buffer, so it yields few, tiny programs, slowly."""
    lark_strategy = PROGRAMS.wrapped_strategy
    terminals = lark_strategy.terminal_strategies
    rules = {name: tuple(s.elements) for name, s in lark_strategy.nonterminal_strategies.items()}
    size: dict = {}
    changed = True
    while changed:  # the fewest tokens each rule can produce (a fixpoint)
        changed = False
        for name, alts in rules.items():
            for alt in alts:
                if all(isinstance(s, Terminal) or s.name in size for s in alt):
                    n = sum(1 if isinstance(s, Terminal) else size[s.name] for s in alt)
                    if n < size.get(name, float("inf")):
                        size[name], changed = n, True
    smallest = {name: min(alts, key=lambda a: sum(1 if isinstance(s, Terminal) else size[s.name]
                                                   for s in a)) for name, alts in rules.items()}
    choose = {name: st.sampled_from(alts) for name, alts in rules.items()}

    @st.composite
    def program(draw):
        out: list[str] = []

        def symbol(sym):
            if isinstance(sym, Terminal):
                out.append(draw(terminals[sym.name]))
                return
            alt = smallest[sym.name] if len(out) > budget else draw(choose[sym.name])
            for s in alt:
                symbol(s)

        symbol(lark_strategy.start.elements[0])
        return "".join(out)

    return program()


# ------------------------------------------------------------------------------ the property
def check_diagnostics(err: sdflang.SdfError, allow_unpositioned: bool = False) -> None:
    """Every diagnostic has a span inside its source (or, if allowed, is an explicit limit)."""
    assert err.diagnostics, "SdfError without diagnostics"
    for d in err.diagnostics:
        assert isinstance(d, sdflang.Diagnostic), d
        assert isinstance(d.message, str) and d.message, d
        d.render()  # the CLI prints it: rendering must not fail either
        if d.span is None:
            assert allow_unpositioned and type(d).__name__ == "LimitError", \
                f"diagnostic without a position: {d!r}"
            continue
        text = d.span.source.text
        lines = text.split("\n")
        assert d.span.line >= 1 and d.span.col >= 1, d
        assert d.span.line <= len(lines) + 1, f"{d!r}: line beyond the {len(lines)} lines"
        if d.span.line <= len(lines):
            assert d.span.col <= len(lines[d.span.line - 1]) + 1, f"{d!r}: column beyond the line"
        assert 0 <= d.span.start <= d.span.end <= len(text), f"{d!r}: offsets outside the text"


class Hang(Exception):
    """The front end ran past the time allowed for one fuzz case."""


@contextlib.contextmanager
def time_limit(seconds: float | None):
    """Raise Hang in the main thread after `seconds` (where SIGALRM exists), so that an input
    that makes the front end run away fails the test instead of stalling the whole run."""
    if not seconds or not hasattr(signal, "setitimer") \
            or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum, frame):
        raise Hang(f"the front end ran for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def front_end(src, allow_unpositioned: bool = False, limit: float | None = CASE_SECONDS):
    """Load `src`; returns the Scene, or None after checking the SdfError's diagnostics."""
    try:
        with time_limit(limit):
            return sdflang.load(src)
    except sdflang.SdfError as e:
        check_diagnostics(e, allow_unpositioned)
        return None


FUZZ = settings(deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much, HealthCheck.large_base_example])


@settings(FUZZ, max_examples=60)
@given(PROGRAMS)
def test_from_lark_programs(text):
    front_end(text)


@settings(FUZZ, max_examples=1000)
@given(bounded_programs())
def test_bounded_grammar_programs(text):
    front_end(text)


# ------------------------------------------------------------------------------ mutants
MUTANTS_PER_FILE = 125
TOKEN_POOL = [";", "{", "}", "(", ")", ",", "=", "+", "-", "*", ".", "..", "?", ":", "[", "]",
              "let", "def", "for", "in", "param", "import", "1", "2.5", "0", "sphere", "union",
              "translate", "x", '"x"']


def mutants(text: str, rng: random.Random, count: int):
    """`count` token-level mutants of `text`, keeping the layout and comments between tokens."""
    toks = list(GRAMMAR.lex(text))
    lead = text[: toks[0].start_pos]
    gaps = [text[t.end_pos: n.start_pos] for t, n in zip(toks, toks[1:])] + [text[toks[-1].end_pos:]]
    base = [[str(t), g] for t, g in zip(toks, gaps)]
    for _ in range(count):
        pieces = [list(p) for p in base]
        for _ in range(rng.choice((1, 1, 1, 2, 3))):
            i = rng.randrange(len(pieces))
            op = rng.randrange(4)
            if op == 0 and len(pieces) > 1:  # delete a token (its gap joins the previous one)
                _, gap = pieces.pop(i)
                if i > 0:
                    pieces[i - 1][1] = (pieces[i - 1][1] + gap) or " "
            elif op == 1:  # duplicate a token
                pieces.insert(i + 1, [" " + pieces[i][0], pieces[i][1] or " "])
                pieces[i][1] = ""
            elif op == 2:  # insert a token from the pool
                pieces.insert(i, [" " + rng.choice(TOKEN_POOL) + " ", ""])
            else:  # swap two tokens
                j = rng.randrange(len(pieces))
                pieces[i][0], pieces[j][0] = f" {pieces[j][0].strip()} ", f" {pieces[i][0].strip()} "
        yield lead + "".join(tok + gap for tok, gap in pieces)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_mutated_examples(path, monkeypatch):
    monkeypatch.chdir(path.parent)  # so that the examples' imports resolve
    rng = random.Random(f"sdflang-mutants-{path.name}")
    count = 0
    for text in mutants(path.read_text(encoding="utf-8"), rng, MUTANTS_PER_FILE):
        try:
            front_end(text)
        except BaseException as e:
            raise AssertionError(f"mutant #{count} of {path.name} crashed the front end:\n"
                                 f"{text}") from e
        count += 1
    assert count == MUTANTS_PER_FILE


def test_enough_mutants():
    assert len(EXAMPLES) * MUTANTS_PER_FILE >= 2000


# ------------------------------------------------------------------------------ robustness
def timed(name: str, fn):
    start = time.perf_counter()
    try:
        return fn()
    finally:
        print(f"\nrobustness {name}: {time.perf_counter() - start:.2f} s")


def error_of(src) -> list:
    with pytest.raises(sdflang.SdfError) as info:
        sdflang.load(src)
    check_diagnostics(info.value)
    return info.value.diagnostics


def loaded_or_limited(name: str, src):
    """The Scene, or None if the front end refused it with a positioned or limit diagnostic."""
    return timed(name, lambda: front_end(src, allow_unpositioned=True, limit=None))


def test_nul_byte(tmp_path):
    (d,) = timed("NUL text", lambda: error_of("sphere(1);\nlet a\0 = 1;\n"))
    assert (type(d).__name__, d.span.line, d.span.col) == ("InputError", 2, 6)
    f = tmp_path / "nul.sdf"
    f.write_bytes(b"\0sphere(1);")
    (d,) = timed("NUL file", lambda: error_of(f))
    assert (type(d).__name__, d.span.line, d.span.col) == ("InputError", 1, 1)


def test_invalid_utf8(tmp_path):
    f = tmp_path / "latin1.sdf"
    f.write_bytes(b"sphere(1);\n// caf\xe9\nbox(1);\n")
    (d,) = timed("invalid UTF-8", lambda: error_of(f))
    assert (type(d).__name__, d.span.line, d.span.col) == ("InputError", 2, 7)
    f.write_bytes(b"sphere(1); \xc3")  # truncated sequence at the very end
    (d,) = error_of(f)
    assert (d.span.line, d.span.col) == (1, 12)


def test_one_megabyte_file(tmp_path):
    lines, size, i = [], 0, 0
    while size < 1_000_000:
        lines.append(f"translate({i}, 0, 0) sphere(0.5);\n")
        size += len(lines[-1])
        i += 1
    f = tmp_path / "big.sdf"
    f.write_text("".join(lines), encoding="utf-8")
    scene = loaded_or_limited(f"1 MB file ({i} statements)", f)
    assert scene is not None
    d = scene.eval(np.array([[0, 0, 0], [i - 1, 0, 0], [1234, 0.5, 0], [-3, 0, 0],
                             [i + 1.5, 0, 0]], float))
    np.testing.assert_allclose(d, [-0.5, -0.5, 0, 2.5, 2], atol=1e-12)


def test_deep_parentheses():
    text = "let a = " + "(" * 5000 + "1" + ")" * 5000 + ";\nsphere(a);\n"
    scene = loaded_or_limited("5,000-deep parentheses", text)
    if scene is not None:
        np.testing.assert_allclose(scene.eval(np.array([[3.0, 0, 0]])), [2.0], atol=1e-12)


def test_deep_blocks():
    text = "translate(1, 0, 0) {\n" * 5000 + "sphere(1);\n" + "}\n" * 5000
    scene = loaded_or_limited("5,000 nested translate blocks", text)
    if scene is not None:
        d = scene.eval(np.array([[5000.0, 0, 0], [0, 0, 0], [5000, 3, 0]]))
        np.testing.assert_allclose(d, [-1, 4999, 2], atol=1e-9)


def test_deep_application_chain():
    text = "translate(1, 0, 0) " * 5000 + "sphere(1);\n"
    scene = loaded_or_limited("5,000-item application", text)
    if scene is not None:
        np.testing.assert_allclose(scene.eval(np.array([[5000.0, 0, 0]])), [-1], atol=1e-9)


def test_deep_unary_and_conditional():
    text = ("let a = " + "-" * 5000 + "2;\n" + "let b = " + "true ? " * 3000 + "1"
            + " : 0" * 3000 + ";\nsphere(a + b);\n")
    scene = loaded_or_limited("5,000 unary minus, 3,000 nested ?:", text)
    if scene is not None:
        np.testing.assert_allclose(scene.eval(np.array([[0.0, 0, 0]])), [-3], atol=1e-12)


def test_wide_union():
    body = "".join(f"translate({i % 200},{i // 200},0)s;\n" for i in range(20_000))
    text = "let s = sphere(0.25);\nunion {\n" + body + "}\n"
    scene = loaded_or_limited("20,000-shape union", text)
    assert scene is not None
    pts = np.array([[0, 0, 0], [57, 33, 0], [57.5, 33, 0], [10, 10, 1], [-2, -2, 0],
                    [199.5, 99.5, 0.5]], float)
    i = np.arange(20_000)
    centres = np.stack([i % 200, i // 200, 0 * i], axis=1).astype(float)
    want = np.linalg.norm(pts[:, None, :] - centres[None], axis=2).min(axis=1) - 0.25
    np.testing.assert_allclose(scene.eval(pts), want, atol=1e-12)


def test_long_sum():
    text = "let a = " + "+".join(["1"] * 20_000) + ";\nsphere(a);\n"
    scene = loaded_or_limited("20,000-term sum", text)
    if scene is not None:
        np.testing.assert_allclose(scene.eval(np.array([[0.0, 0, 0]])), [-20_000], atol=1e-9)
