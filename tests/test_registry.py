"""The op registry's conformance, generated from the registry and the spec table: every row is
complete for every layer, every op is reached by some built-in's example, and every example
agrees through the oracle, the compiled engine and the tape at random points, with its box
containing its solid. A new row is covered here with no edit."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

import sdflang
from sdflang import bounds, spec
from sdflang.ir import Node
from sdflang.library import CORE_OPS, FAMILY_OF, KERNEL_FILES, OPS
from sdflang.opencl import codegen, tape
from sdflang.registry import COMBINATOR, GROUP, MATERIAL, POINT, PRIMITIVE
from sdflang.resources import read_text

SHAPE_KINDS = ("shape3", "shape2", "operator", "modifier")
# the IR ops that no entry's own example reaches (a form of an entry, or bvh's)
EXTRA = {
    "scale": "scale(2) box(1);",
    "triangle2": "triangle((-0.8, -0.6), (0.8, -0.5), (0.1, 0.7));",
    "repeat_limited": "repeat(3, 2) sphere(1);",
    "material": "color((1, 0, 0)) sphere(1);",
    "displace_noise": "displace(0.1, noise(0.6)) sphere(1);",
    "repeat_mirror": "repeat_mirror((2, 0, 1.5)) translate(0.3, 0, 0.2) cone(0.5, 0, 1);",
    "rect_corners": "rect((1.6, 1), [0.45, 0.1, 0.3, 0]);",
    "uneven_capsule_ab": "uneven_capsule((-0.6, -0.2), (0.5, 0.4), 0.35, 0.15);",
    "bound": "union { for i in range(9) { translate(i * 3, 0, 0) sphere(1); } }",
    "ring_bound": "repeat_polar(6) translate(3, 0, 0) union { sphere(1); box(1); "
                  "translate(0, 1, 0) sphere(0.5); translate(0, 2, 0) sphere(0.5); "
                  "translate(0, 3, 0) sphere(0.5); translate(0, 4, 0) sphere(0.5); }",
}
# the smooth booleans' kernels other than quadratic (ops of the core entries' `kernel`
# argument): one scene per kernel reaches its three forms
EXTRA.update({
    f"smooth_{k}": f"smooth_union(0.3, {k}) {{ translate(1.2, 0, 0) box(1); "
                   f"smooth_intersection(0.4, {k}) {{ box(1.6); smooth_difference(0.3, {k}) {{ "
                   f"sphere(1); translate(0.6, 0.5, 0) sphere(0.5); }} }} }}"
    for k in spec.SMOOTH_KERNELS[1:]})


ENTRIES = [e for e in spec.ENTRIES if e.kind in SHAPE_KINDS]
SOURCES = {e.name: spec.example_of(e) for e in ENTRIES} | {f"ir:{k}": v for k, v in EXTRA.items()}


def reached(root: Node) -> set:
    seen, stack, out = set(), [root], set()
    while stack:
        n = stack.pop()
        if id(n) not in seen:
            seen.add(id(n))
            out.add(n.op)
            stack.extend(n.children)
    return out


_LOADED: dict = {}


def load(name):
    if name not in _LOADED:
        _LOADED[name] = sdflang.load(SOURCES[name])
    return _LOADED[name]


# ------------------------------------------------------------------ completeness
@pytest.mark.parametrize("name", sorted(OPS), ids=str)
def test_every_row_is_complete_for_every_layer(name):
    op = OPS[name]
    assert op.name == name
    if op.kind in (PRIMITIVE, COMBINATOR, POINT, MATERIAL):
        assert op.numpy is not None, "no oracle formula"
    if op.kind == PRIMITIVE:
        assert op.box is not None, "a primitive needs its box rule (None for unbounded: a " \
            "function returning None)"
        assert len(op.dims) == 1
    if op.kind == COMBINATOR:
        assert op.material in ("nearer", "farther", "blend", "first")
    if op.generic:
        files = ("sdf.cl", "ops.cl") if name in CORE_OPS else (KERNEL_FILES[FAMILY_OF[name]],)
        text = "".join(read_text("kernels", f) for f in files)
        for fn in (op.kernel, op.post):
            if fn:
                assert re.search(rf"\b{fn}\s*\(", text), f"{fn} is not in kernels/{files}"
        assert op.operands is not None or op.arity == 0
    else:
        # emitted by hand: both engines must know it
        if op.kind == PRIMITIVE:
            assert name in codegen.PRIMS and name in tape.PRIMS
        elif op.kind == COMBINATOR:
            assert name in tape.COMBINE
        elif op.kind == GROUP:
            assert name in ("bound", "ring_bound")


def test_every_op_is_reached_by_an_example():
    ops = set()
    for name in SOURCES:
        ops |= reached(load(name).root)
    missing = sorted(set(OPS) - ops)
    assert not missing, f"no built-in's example reaches {missing}: give its entry an example"


def test_the_tape_dispatch_is_generated_for_every_generic_op():
    text = tape.cases(frozenset(OPS))
    for op in OPS.values():
        if op.generic:
            own = tape.case(op)
            assert own in text
            assert f"case OP_{op.name.upper()}:" in own
            # a primitive's case takes its flags' operands after its own N (PRIM_DONE, N); any
            # case reads its own operands, no more, and goes on to the next instruction (whose
            # place the encoder's length gives: tape.LEN_SHIFT)
            if op.kind == "primitive":
                assert f", {op.arity}) break;" in own, op.name
            else:
                assert "pc = next;" in own and f"a[{op.arity}]" not in own, op.name
                assert op.arity == 0 or f"a[{op.arity - 1}]" in own, op.name


@pytest.mark.parametrize("name", sorted(SOURCES), ids=str)
def test_operand_counts_match_the_rows(name):
    """A generic row's arity is what its operands give, on its example's actual args."""
    stack, seen = [load(name).root], set()
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        op = OPS[n.op]
        if op.generic:
            assert len(op.operand_list(n.args)) == op.arity, n.op
        stack.extend(n.children)


# ------------------------------------------------------------------ the three back ends agree
# The examples are evaluated in batches, one scene per family and dimension holding every
# bounded example side by side (a build per batch rather than per example: the engines' builds
# are most of this file's time); an unbounded one is a batch of its own.
SPACING = 12.0


def _family(name: str) -> str:
    if name.startswith("ir:"):
        return "core"
    e = spec.BY_NAME[name]
    ops = [o for o in e.lowers_to if o in FAMILY_OF]
    return FAMILY_OF[ops[0]] if ops else "core"


def _batches() -> dict:
    """batch id -> [(name, offset)]: the bounded examples of a family and dimension on a grid
    in the xz (2D: xy) plane, SPACING apart; each unbounded one alone at the origin."""
    out: dict = {}
    for name in sorted(SOURCES):
        scene = load(name)
        box = bounds.info(scene.root).box
        if box is None or not bounds.finite(box) or max(
                max(abs(x) for x in box[0]), max(abs(x) for x in box[1])) > SPACING / 2 - 1:
            out[name] = [(name, 0.0, 0.0)]
            continue
        items = out.setdefault(f"{_family(name)}-{scene.dim}d", [])
        k = len(items)
        items.append((name, SPACING * (k % 8), SPACING * (k // 8)))
    return out


BATCHES = _batches()


def _batch_scene(batch):
    if len(batch) == 1 and batch[0][1:] == (0.0, 0.0):
        return load(batch[0][0])
    dim = load(batch[0][0]).dim
    parts = []
    for name, u, v in batch:
        move = f"translate({u}, 0, {v})" if dim == 3 else f"translate({u}, {v})"
        parts.append(f"{move} {SOURCES[name]}")
    return sdflang.load("union {\n" + "\n".join(parts) + "\n}")


def _batch_points(batch, dim, rng):
    pts = []
    for name, u, v in batch:
        box = bounds.info(load(name).root).box
        if box is None:
            lo, hi = -np.full(dim, 3.0), np.full(dim, 3.0)
        else:
            lo = np.array([max(x, -6.0) for x in box[0]]) - 0.5
            hi = np.array([min(x, 6.0) for x in box[1]]) + 0.5
        shift = np.array([u, 0.0, v] if dim == 3 else [u, v])
        pts.append(rng.uniform(lo, hi, (300, dim)) + shift)
        pts.append(rng.normal(0, 2, (60, dim)) + shift)
    return np.concatenate(pts)


@pytest.mark.parametrize("batch", sorted(BATCHES), ids=str)
def test_oracle_compiled_and_tape_agree(batch, device):
    items = BATCHES[batch]
    scene = _batch_scene(items)
    p = _batch_points(items, scene.dim, np.random.default_rng(7))
    want = scene.eval(p)
    assert np.all(np.isfinite(want))
    tol = 1e-5 * (1 + np.linalg.norm(p, axis=1)) * max(1.0, float(np.max(np.abs(want)) / 10))
    want_col = scene.color(p)
    for engine in ("compiled", "tape"):
        got = scene.eval(p, backend="opencl", engine=engine)
        bad = np.abs(got - want) > 20 * tol
        assert not bad.any(), (engine, p[bad][:3], got[bad][:3], want[bad][:3])
        col = scene.color(p, backend="opencl", engine=engine)
        assert np.allclose(col, want_col, atol=1e-4), engine


@pytest.mark.parametrize("name", sorted(SOURCES), ids=str)
def test_the_box_contains_the_solid(name):
    scene = load(name)
    box = bounds.info(scene.root).box
    if box is None:
        return
    lo, hi = np.array(box[0], dtype=float), np.array(box[1], dtype=float)
    rng = np.random.default_rng(3)
    span = np.where(np.isfinite(hi - lo), hi - lo, 10.0)
    with np.errstate(invalid="ignore"):
        centre = np.where(np.isfinite(lo + hi), (lo + hi) / 2, 0.0)
    p = centre + rng.uniform(-1, 1, (6000, scene.dim)) * span
    d = scene.eval(p)
    inside = d < -1e-9
    within = np.all((p >= lo - 1e-9) & (p <= hi + 1e-9), axis=1)
    assert not np.any(inside & ~within), p[inside & ~within][:3]
    lip = bounds.info(scene.root).lipschitz
    assert isinstance(lip, float) and lip >= 1.0 and math.isfinite(lip)
