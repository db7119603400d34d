"""What makes geometry jobs start and run fast, tested as behaviour (nothing here is timed; the
figures are bench/geometry.py's and bench/contour.py's): a job without frames builds the scene's
field program (no tracer) and, on a machine without the interpreter, compiles a small scene;
PoCL's files are recorded after a kernel's first launch only; the bake's Lipschitz bound and
the descent's sides, made by array operations, equal sample-by-sample references; the parser's
tables are built without lark's collision check and leave lark as it was."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

import sdflang
from sdflang.field import PythonField, field_of
from sdflang.geometry import bake as bakes
from sdflang.geometry.lattice import BRICK, _mark_sides, descend, lattice_for
from sdflang.opencl import poclcache, program, runtime
from sdflang.opencl.scene_program import SceneProgram

from test_engines import big_scene


# ---------------------------------------------------------------- the engine and the program
def test_a_field_job_on_a_new_machine_compiles_a_small_scene(tmp_path, monkeypatch):
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))  # nothing built on this "machine"
    small = sdflang.load("sphere(1.125);")
    big = sdflang.load(big_scene(200), "big.sdf")
    assert program.engine_for(small, frames=False) == "compiled"
    assert program.engine_for(small) == "tape"  # a render: as before
    assert program.engine_for(big, frames=False) == "tape"  # too big to compile at all
    program.mark_built(program.tape_program(3)[1])  # the interpreter is built from now on
    assert program.engine_for(small, frames=False) == "tape"  # it starts at once
    assert program.engine_for(small, work=program.COMPILE_FROM_WORK, frames=False) == "compiled"
    # the scene's field program built once: auto takes it for a field job, not for a render
    program.mark_built(program.field_source(small)[1])
    assert program.engine_for(small, frames=False) == "compiled"
    assert program.engine_for(small) == "tape"
    assert program.engine_for(small, "tape", frames=False) == "tape"  # a request stands


def test_the_field_program_has_no_tracer(device):
    scene = sdflang.load("translate(0.25, 0, 0) box(0.75);")
    text, digest = program.field_source(scene)
    whole, whole_digest = program.compiled_source(scene)
    assert "kernels/field.cl" in text and "kernels/trace.cl" not in text
    assert "kernels/trace.cl" in whole and digest != whole_digest
    assert program.source_of(scene, "compiled", frames=False) == (text, digest)
    assert program.source_of(scene, "tape", frames=False) == program.tape_program(3)


def test_a_field_job_builds_the_field_program_unless_the_whole_one_is_built(
        device, tmp_path, monkeypatch):
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))
    scene = sdflang.load("translate(0.125, 0, 0) sphere(0.875);")
    values = scene.param_values()
    p = np.random.default_rng(1).uniform(-2, 2, (100, 3)).astype(np.float32).astype(np.float64)
    oracle = PythonField(scene, values)
    f = field_of(scene, engine="compiled")  # a field job
    assert np.allclose(f.distance(p), oracle.distance(p), atol=1e-5)
    kernels = f.program.build(frames=False)
    assert "render" not in kernels and {"eval_dist", "eval_lattice"} <= set(kernels)
    assert (program.field_source(scene)[1], f.program.lanes) in device.programs
    assert program.field_is_built(scene) and not program.compiled_is_built(scene)
    # a render builds the whole program; a field job after it runs there (no build of its own)
    assert "render" in SceneProgram(scene, values, engine="compiled").build()
    builds = device.builds
    g = field_of(scene, engine="compiled")
    assert np.allclose(g.color(p), oracle.color(p), atol=1e-5)
    assert "render" in g.program.build(frames=False) and device.builds == builds


def test_eval_on_the_command_line_prepares_the_program_it_runs(device, tmp_path, monkeypatch):
    """`sdflang eval` builds (announcing it) the very program its evaluation then uses."""
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))
    from sdflang import cli

    scene = sdflang.load("sphere(1.0625);")
    cli._prepare(scene, None, None, 10)
    builds = device.builds
    assert scene.eval(np.zeros((3, 3))).shape == (3,)
    assert device.builds == builds


# ---------------------------------------------------------------- PoCL's files, recorded once
def test_pocl_files_are_recorded_after_first_launches_only(device, monkeypatch):
    walks = []
    real = poclcache.record

    def record(key, before):
        walks.append(key)
        return real(key, before)

    monkeypatch.setattr(poclcache, "record", record)
    scene = sdflang.load("translate(0, 0.0625, 0) sphere(1);")
    f = field_of(scene, engine="compiled")
    p = np.zeros((4, 3))
    f.distance(p)  # the build and eval_dist's first launch: recorded
    first = len(walks)
    assert first >= 1
    for _ in range(5):
        f.distance(p)
    assert len(walks) == first  # nothing new to record
    f.color(p)  # another kernel's first launch
    assert len(walks) > first
    now = len(walks)
    f.color(p)
    f.lattice(p, 0.5, 2)  # eval_lattice's first
    assert len(walks) > now


# ---------------------------------------------------------------- the bake's Lipschitz bound
def _reference_shells(grid) -> np.ndarray:
    """Sample by sample: every kept brick's samples -1..8 along each axis, from the stored
    values, side*band*h in a dropped brick, NaN past the grid."""
    lat, dim = grid.lattice, grid.dim
    limit = np.float64(np.float32(grid.band * lat.h))
    rows = {tuple(c): i for i, c in enumerate(grid.coords.tolist())}
    out = np.empty((len(grid.coords),) + (BRICK + 2,) * dim)
    for m, c in enumerate(grid.coords.tolist()):
        for pos in itertools.product(range(BRICK + 2), repeat=dim):
            sample = [BRICK * a + q - 1 for a, q in zip(c, pos)]
            brick = tuple(s // BRICK for s in sample)
            if any(b < 0 or b >= n for b, n in zip(brick, lat.bricks)):
                out[(m,) + pos] = np.nan
            elif brick in rows:
                out[(m,) + pos] = grid.values[(rows[brick],) + tuple(s % BRICK for s in sample)]
            else:
                out[(m,) + pos] = grid.sides[brick] * limit
    return out


def _reference_bound(shells, h, dim) -> float:
    best = 1e-30
    for block in shells:
        for cell in itertools.product(range(BRICK + 1), repeat=dim):
            corners = block[tuple(slice(q, q + 2) for q in cell)]
            if np.isnan(corners).any():
                continue
            total = 0.0
            for a in range(dim):
                total += (np.abs(np.diff(corners, axis=a)).max() / h) ** 2
            best = max(best, float(np.sqrt(total)))
    return best


@pytest.mark.parametrize("src, box, resolution", [
    ("translate(0.3, 0, 0) sphere(0.8); box(0.35);", ((-1.2,) * 3, (1.2,) * 3), 40),
    ("translate(0.25, 0) circle(0.7);", ((-1.0, -1.0), (1.0, 1.0)), 70),
], ids=["3d", "2d"])
def test_the_shells_and_the_bound_equal_a_sample_by_sample_reference(src, box, resolution,
                                                                     monkeypatch):
    scene = sdflang.load(src)
    dim = scene.dim
    lat = lattice_for(box, dim, resolution=resolution)
    grid = bakes.bake(field_of(scene, backend="python"), lat, band=2.0)
    assert 0 < len(grid.coords) < np.prod(lat.bricks)  # some kept, some dropped
    index = np.full(lat.bricks, -1, dtype=np.int64)
    index[tuple(grid.coords.T.astype(np.int64))] = np.arange(len(grid.coords))
    expected = _reference_shells(grid)
    got = bakes.shells(grid, np.arange(len(grid.coords)), index)
    assert np.array_equal(got, expected, equal_nan=True)
    if dim == 2:  # (the 3D reference bound is slow in pure Python; the shells are the same)
        assert bakes.interpolant_lipschitz(grid) == _reference_bound(expected, lat.h, dim)
    monkeypatch.setattr(bakes, "LIPSCHITZ_CHUNK", 3)  # many chunks, a short last one
    assert bakes.interpolant_lipschitz(grid) == grid.lipschitz


# ---------------------------------------------------------------- the descent's sides
@pytest.mark.parametrize("shape, span", [((13, 7, 9), 4), ((5, 11), 2), ((6, 6), 1)])
def test_marking_dropped_nodes_equals_marking_them_one_by_one(shape, span):
    rng = np.random.default_rng(len(shape) * 10 + span)
    nodes_shape = tuple(-(-n // span) for n in shape)
    every = np.array(list(itertools.product(*map(range, nodes_shape))))
    nodes = every[rng.random(len(every)) < 0.4]
    signs = rng.choice(np.array([-1, 1], dtype=np.int8), len(nodes))
    side = np.zeros(shape, dtype=np.int8)
    _mark_sides(side, nodes, signs, span)
    expected = np.zeros(shape, dtype=np.int8)
    for node, s in zip(nodes, signs):
        expected[tuple(slice(a * span, (a + 1) * span) for a in node)] = s
    assert np.array_equal(side, expected)


def test_the_descents_sides_are_the_sides_of_every_sample(tmp_path):
    scene = sdflang.load("translate(0.2, -0.1, 0) sphere(0.9);")
    lat = lattice_for(((-1.5,) * 3, (1.5,) * 3), 3, resolution=60)
    f = field_of(scene, backend="python")
    kept, side = descend(f, lat, 1.0, signs=True)
    assert np.all(side[tuple(kept.T)] == 0)
    dropped = np.argwhere(side != 0)
    assert len(dropped) + len(kept) == np.prod(lat.bricks)
    origins = lat.brick_origins(dropped)
    values = f.lattice(origins, lat.h, BRICK).reshape(len(dropped), -1)
    signs = side[tuple(dropped.T)]
    assert np.all(np.sign(values) == signs[:, None])


# ---------------------------------------------------------------- the parser's tables
def test_the_parsers_tables_are_built_without_the_collision_check_and_lark_is_left_as_it_was(
        tmp_path, monkeypatch):
    from lark import lexer

    from sdflang.syntax import parser

    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))
    seen = []

    def check(*args, **kwargs):  # lark's check, where interegular is installed
        seen.append(args)

    monkeypatch.setattr(lexer, "_check_regex_collisions", check)
    before = lexer.has_interegular
    built = parser._build(parser.grammar_text(), "start")
    assert seen == [] and lexer.has_interegular is before
    assert built.parse("sphere(1);") is not None


def test_the_shipped_tables_are_the_grammars_and_a_first_parse_reads_them(tmp_path,
                                                                          monkeypatch):
    """grammar/sdf-tables.json (tables.SHIPPED) is made for this grammar and lark (else: run
    `python -m sdflang.syntax.tables`), a machine's first parse reads it instead of building
    the tables, and it parses every example as the built tables do."""
    import lark

    from sdflang.resources import read_text
    from sdflang.syntax import lalr, parser, tables

    from conftest import EXAMPLES

    text = parser.grammar_text()
    blob = read_text("grammar", tables.SHIPPED)
    shipped = tables.loads_shipped(blob, parser.tables_key(text))
    assert shipped is not None, "grammar/sdf-tables.json is stale: python -m sdflang.syntax.tables"
    assert tables.loads_shipped(blob, "another key") is None
    build = parser._build
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(parser, "_build", lambda *a: pytest.fail("the tables were built"))
    parser._lark.cache_clear()
    try:
        assert isinstance(parser._lark(), lark.Lark)
        assert list(tmp_path.glob("parser-*.json"))  # kept in the cache as before
    finally:
        parser._lark.cache_clear()
    ours = lalr.Tables(shipped, parser._RULES)
    built = lalr.Tables(build(text, "start"), parser._RULES)
    for path in EXAMPLES:
        src = path.read_text(encoding="utf-8")
        assert repr(lalr.parse(ours, src, parser._Builders(None).table())) == \
            repr(lalr.parse(built, src, parser._Builders(None).table())), path.name
