"""The tape engine against the oracle (the compiled engine is held to it in test_opencl.py),
the two engines against each other, large scenes, and how `auto` picks."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

import sdflang
from sdflang.cli import main as cli_main
from sdflang.opencl import program
from sdflang.render import render

from conftest import ROOT
from test_opencl import SCENES, _compare_renders, sample_points, shapes


def big_scene(n: int, shadows: str = "hard") -> str:
    """n spheres and boxes scattered by a sine hash of the index (the benchmark's generator)."""
    return f"""
camera(eye = (0, 14, 26), target = (0, 0, 0), fov = 50);
render(shadows = {shadows}, ao = false);
def rnd(i) = fract(sin((i, i + 0.37, i + 0.71) * (12.9898, 78.233, 37.719)) * 43758.5453);
plane((0, 1, 0), -1);
for i in range({n}) {{
  let r = rnd(i);
  let q = rnd(i + 0.5);
  let s = q.x < 0.5 ? sphere(0.2 + 0.3 * q.y) : box(0.3 + 0.4 * q.y, round = 0.05);
  translate((r.x * 30 - 15, r.y * 3 - 0.5, r.z * 30 - 15)) color(q) s;
}}"""


# the renders first: each example's whole compiled program is built for them, and the
# colours below are evaluated on it (no field-only build of their own)
@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_tape_renders_match_the_compiled_engine(path, device):
    # the compiled engine is held to the oracle's renders (test_opencl.py); the tape engine
    # must give the compiled engine's image: the same hits, depths, normals and colours
    scene = sdflang.load(path)
    a = render(scene, width=160, height=90, aa=1, aov=True, engine="compiled")
    b = render(scene, width=160, height=90, aa=1, aov=True, engine="tape")
    hit_a, hit_b = a.rgba[..., 3] > 0.5, b.rgba[..., 3] > 0.5
    assert np.mean(hit_a != hit_b) <= 1e-3
    both = hit_a & hit_b
    ta, tb = a.aov[..., 0][both], b.aov[..., 0][both]
    assert np.mean(np.abs(ta - tb) <= 1e-4 * (1 + tb)) > 0.999
    cos = np.sum(a.aov[..., 1:4] * b.aov[..., 1:4], axis=-1)[both]
    assert np.mean(cos >= np.cos(np.radians(0.5))) > 0.999
    mse = np.mean((np.clip(a.rgba[..., :3], 0, 1) - np.clip(b.rgba[..., :3], 0, 1)) ** 2)
    assert mse == 0 or 10 * np.log10(1 / mse) >= 50


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_tape_distances_and_colours_agree_with_the_oracle(path, device):
    scene = sdflang.load(path)
    pts = sample_points(scene, 20_000).astype(np.float32).astype(np.float64)
    d = scene.eval(pts, backend="opencl", engine="tape")
    err = np.abs(d - scene.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5, f"worst at {pts[err.argmax()]}"
    # colours: the compiled engine computes the same float32 operations in the same order,
    # so the two engines agree exactly wherever both are away from a colour jump
    c_tape = scene.color(pts, backend="opencl", engine="tape")
    c_comp = scene.color(pts, backend="opencl", engine="compiled")
    same = np.all(np.abs(c_tape - c_comp) <= 1e-5, axis=1)
    assert same.mean() > 0.999


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=shapes())
def test_tape_on_generated_scenes(body, device):
    scene = sdflang.load(f"plane((0, 1, 0), -2); {body}")
    pts = sample_points(scene, 4000, seed=3)
    d = scene.eval(pts, backend="opencl", engine="tape")
    err = np.abs(d - scene.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5


@pytest.mark.parametrize("engine", ["compiled", "tape"])
def test_a_large_scene_agrees_with_the_oracle(engine, device):
    scene = sdflang.load(big_scene(300), "big.sdf")
    pts = sample_points(scene, 20_000, seed=5)
    d = scene.eval(pts, backend="opencl", engine=engine)
    err = np.abs(d - scene.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5
    # soft shadows: at this low resolution one hard-shadow pixel that a grazing shadow ray
    # sees differently in float32 would be most of the error budget
    _compare_renders(sdflang.load(big_scene(300, "soft"), "big.sdf"), 64, 36, engine=engine)


def test_the_tape_runs_the_nearer_of_two_groups_first_with_the_same_distances(device,
                                                                               monkeypatch):
    # a pair of bvh's groups is one ORDER instruction in the tape; the order it picks changes
    # what is skipped, never the distance (a union's min): the tape of the tree's fixed order
    # gives the same float32 distances bit for bit, and the same colours but at exact ties
    from sdflang.opencl import tape

    text = big_scene(300)
    pairs = []
    pair = tape._Encoder.pair
    monkeypatch.setattr(tape._Encoder, "pair", lambda self, n: (pairs.append(n), pair(self, n)))
    tape.encode(sdflang.load(text, "big.sdf").root, 3)
    assert len(pairs) >= 2 * 25  # (the distance tape's and the material tape's)
    pts = sample_points(sdflang.load(text, "big.sdf"), 20_000, seed=11)
    d1 = sdflang.load(text, "big.sdf").eval(pts, backend="opencl", engine="tape")
    c1 = sdflang.load(text, "big.sdf").color(pts, backend="opencl", engine="tape")
    monkeypatch.setattr(tape._Encoder, "ordered", lambda self, n: False)
    fixed = sdflang.load(text, "big2.sdf")
    pairs.clear()
    tape.encode(fixed.root, 3)
    assert not pairs
    d0 = fixed.eval(pts, backend="opencl", engine="tape")
    c0 = fixed.color(pts, backend="opencl", engine="tape")
    np.testing.assert_array_equal(d1, d0)
    assert np.mean(np.all(c1 == c0, axis=1)) > 0.999



def fused_scene(seed: int) -> str:
    """Translated primitives (some rotated, rounded, hollowed, coloured, textured in their
    own frame) in unions, smooth unions, differences and an extrusion of translated 2D
    shapes."""
    rng = np.random.default_rng(seed)
    prims = ["sphere(0.4)", "box(0.6, round = 0.05)", "torus(0.4, 0.12)", "cylinder(0.3, 0.8)",
             "capsule((0, -0.3, 0), (0.2, 0.4, 0.1), 0.2)", "octahedron(0.5)"]

    def item():
        v = ", ".join(f"{x:.2f}" for x in rng.uniform(-3, 3, 3))
        p = prims[rng.integers(len(prims))]
        c = rng.random()
        wrap = (f"color({rng.random():.2f}, 0.5, 0.3) " if c < 0.4 else
                "color(checker(0.3, (1, 0, 0), (0, 0, 1))) " if c < 0.55 else "")
        turn = rng.random()
        if turn < 0.3:
            wrap = f"rotate({rng.integers(-90, 90)}, {rng.integers(-90, 90)}, 10) {wrap}"
        elif turn < 0.4:
            wrap = f"{wrap}onion(0.04) "
        elif turn < 0.5:
            wrap = f"round(0.03) {wrap}"
        return f"translate({v}) {wrap}{p};"

    items = lambda n: " ".join(item() for _ in range(n))  # noqa: E731
    return f"""
plane((0, 1, 0), -2);
{items(6)}
smooth_union(0.3) {{ {items(5)} }}
rotate(0, 30, 0) box(0.4);
rotate(20, 0, 0) round(0.05) onion(0.02) sphere(0.6);
translate(0, 3, 0) scale(0.7) union {{ sphere(0.5); translate(0.8, 0, 0) sphere(0.3); }}
translate(-3, 1, 1) rotate(0, 0, 30) scale(1.5) box(0.3);
difference {{ translate(0, 1, 0) box(2.5); {items(3)} }}
difference {{ translate(3, 0, 0) box(1.2); translate(3, 0.5, 0) sphere(0.7); }}
translate(0, -1, 0) extrude(0.3) union {{ translate((0.5, 0.2)) circle(0.3); translate((-1, 0)) rect((0.4, 0.6)); }}
"""


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fused_primitives_give_the_same_distances_and_colours(seed, device, monkeypatch):
    # a translate or rotate of a primitive, a round or onion of it, and the union, smooth
    # union or difference that takes it, are flags of the primitive's instruction, and a POP
    # is a flag of the instruction after it (tape.FLAGS): the same float32 operations as the separate
    # TRANSLATE, primitive, POP and UNION instructions, so the same values bit for bit
    from sdflang.opencl import tape

    text = fused_scene(seed)
    fused = sdflang.load(text, "fused.sdf")
    words = tape.encode(fused.root, 3).template
    flagged = [w for w in words if w == int(w) and w >= tape.FLAGS["F_AT"]
               and w < 256 * tape.FLAGS["F_AT"]]
    assert len(flagged) >= 20
    assert sum(1 for w in flagged if int(w) & tape.FLAGS["F_POP"]) >= 2
    pts = sample_points(fused, 20_000, seed=seed)
    d1 = fused.eval(pts, backend="opencl", engine="tape")
    c1 = fused.color(pts, backend="opencl", engine="tape")
    monkeypatch.setattr(tape, "FOLDS", False)
    plain = sdflang.load(text, "plain.sdf")
    d0 = plain.eval(pts, backend="opencl", engine="tape")
    c0 = plain.color(pts, backend="opencl", engine="tape")
    assert len(tape.encode(plain.root, 3)) > len(words)
    np.testing.assert_array_equal(d1, d0)
    np.testing.assert_array_equal(c1, c0)
    err = np.abs(d1 - fused.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5

CSG_GROUPS = """
def dots(n) { for i in range(n) { translate(i * 0.7 - 3, 0.3 * sin(i), 0.4 * cos(2 * i)) sphere(0.3); } }
plane((0, 1, 0), -1);
difference { box((8, 4, 4)); dots(10); }
translate(0, 2, 0) intersection { dots(12); box((5, 1, 1)); }
translate(0, -0.5, 3) difference { dots(9); translate(0, 0.2, 0) dots(8); }
translate(0, 0, -3) round(0.3) dots(10);
translate(0, 3, -3) scale(0.5) dots(10);
translate(0, 4, 1) scale((2, 1, 3)) dots(10);
translate(0, -0.6, -6) onion(0.2) dots(10);
translate(0, -3, 2) extrude(0.4) union { for i in range(9) { translate((i * 0.5 - 2, 0)) circle(0.2); } }
"""


@pytest.mark.parametrize("engine", ["compiled", "tape"])
def test_thresholds_through_intersections_and_differences(engine, device):
    # a group is skipped below an intersection and a difference's first child with the
    # enclosing union's threshold, in a difference's later children (negated) with minus
    # what the difference has so far, below round(r) with thr + r, below a scaling by s with
    # thr / s, below an extrusion with thr (a lower threshold would change the distances)
    scene = sdflang.load(CSG_GROUPS, "csg.sdf")
    assert sum(n.op == "bound" for n in _nodes(scene.root)) >= 8
    pts = sample_points(scene, 20_000, seed=9)
    d = scene.eval(pts, backend="opencl", engine=engine)
    err = np.abs(d - scene.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5, f"worst at {pts[err.argmax()]}"
    _compare_renders(scene, 64, 36, engine=engine)


def _nodes(root):
    seen, stack = {}, [root]
    while stack:
        n = stack.pop()
        if id(n) not in seen:
            seen[id(n)] = n
            stack.extend(n.children)
    return list(seen.values())


def test_the_engines_make_the_same_image(device):
    scene = sdflang.load(ROOT / "examples" / "chess.sdf")
    a = render(scene, width=160, height=90, aa=1, engine="compiled").rgba
    b = render(scene, width=160, height=90, aa=1, engine="tape").rgba
    assert np.mean(np.abs(a - b) > 1e-3) < 1e-3


def test_auto_picks_by_size_work_and_what_is_built(device, tmp_path, monkeypatch):
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))  # nothing built on this "machine"
    small = sdflang.load("sphere(1.25);")  # a program no other test builds in this process
    big = sdflang.load(big_scene(200), "big.sdf")
    # a machine's first scene: the command line's render compiles it (and builds the
    # interpreter next, in the background); auto itself builds the interpreter
    assert program.first_of_machine(small) and not program.first_of_machine(big)
    assert program.engine_for(small) == "tape"  # a new scene, a small job: no compile
    program.mark_built(program.tape_program(3)[1])  # the interpreter is built from now on
    assert not program.first_of_machine(small)
    assert program.engine_for(big) == "tape"  # too big to compile at all
    assert program.engine_for(small, work=1e3) == "tape"
    assert program.engine_for(small, work=program.COMPILE_FROM_WORK) == "compiled"
    # once its compiled program is built, auto takes it for any job
    render(small, width=16, height=9, engine="compiled")
    assert program.compiled_is_built(small)
    assert program.engine_for(sdflang.load("sphere(1.25);")) == "compiled"
    assert render(small, width=16, height=9).engine == "compiled"


def test_the_tape_program_is_built_once(device):
    big = sdflang.load(big_scene(200), "big.sdf")
    assert program.ir_size(big) >= program.TAPE_FROM_NODES
    assert program.engine_for(big) == "tape"
    render(big, width=32, height=18)
    builds = device.builds
    other = sdflang.load(big_scene(250), "other.sdf")
    render(other, width=32, height=18, engine="tape")
    render(sdflang.load("plane((0, 1, 0), 0); sphere(2);"), width=32, height=18, engine="tape")
    assert device.builds == builds  # one interpreter for every 3D scene


def test_a_scene_too_deep_for_the_tape_falls_back_or_is_refused(device, tmp_path, capsys,
                                                                monkeypatch):
    src = "sphere(1);"
    for _ in range(40):
        src = f"translate(0.01, 0, 0) smooth_union(0.1) {{ sphere(0.5); {src} }}"
    scene = sdflang.load(src)
    monkeypatch.setattr(program, "TAPE_FROM_NODES", 1)  # auto would take the tape
    assert program.engine_for(scene) == "compiled"
    with pytest.raises(program.EngineError, match="deeper"):
        program.engine_for(scene, "tape")
    f = tmp_path / "deep.sdf"
    f.write_text(src)
    assert cli_main(["render", str(f), "--engine", "tape", "-o", str(tmp_path / "x.png"),
                     "--width", "8", "--height", "8"]) == 2
    assert "deeper" in capsys.readouterr().err
    # an instruction's length is in its first word's bits above the flags: a polygon of the
    # most vertices the language takes is one instruction of 8,195 words; one longer than
    # the field holds would be refused (here with the field made short)
    from sdflang.opencl import tape

    n = 4096
    ring = ", ".join(f"({math.cos(k * 2 * math.pi / n):.5f}, {math.sin(k * 2 * math.pi / n):.5f})"
                     for k in range(n))
    big = sdflang.load(f"polygon([{ring}]);", "big.sdf")
    assert max(tape.encode(big.root, 2).lengths) == 3 + 2 * n
    pts = np.random.default_rng(3).uniform(-1.5, 1.5, (5000, 2))
    d = big.eval(pts, backend="opencl", engine="tape")
    assert np.abs(d - big.eval(pts)).max() <= 1e-5
    monkeypatch.setattr(tape, "MAX_LEN", 3 + 2 * n - 1)
    long = sdflang.load(f"polygon([{ring}]);", "long.sdf")
    with pytest.raises(tape.TooLong):
        tape.encode(long.root, 2)
    assert program.engine_for(long) == "compiled"
    with pytest.raises(program.EngineError, match="longer than the tape interpreter's"):
        program.engine_for(long, "tape")


def test_tape_follows_params_without_rebuilding(device):
    scene = sdflang.load(ROOT / "examples" / "params.sdf")
    pts = sample_points(scene, 5000, seed=9)
    render(scene, width=16, height=9, engine="tape")
    builds = device.builds
    for name, info in scene.params.items():
        values = {name: [x * 0.8 + 0.05 for x in info.default]}
        if info.lo is not None:
            values = {name: [min(max(x * 0.8 + 0.05, lo), hi)
                             for x, lo, hi in zip(info.default, info.lo, info.hi)]}
        d = scene.eval(pts, params=values, backend="opencl", engine="tape")
        err = np.abs(d - scene.eval(pts, params=values)) / (1 + np.linalg.norm(pts, axis=1))
        assert err.max() <= 1e-5, name
    assert device.builds == builds


@pytest.mark.parametrize("engine", ["compiled", "tape"])
def test_each_frame_is_written_into_arrays_of_its_own(engine, device):
    # the render kernel writes a frame's pixels and AOVs straight into the arrays the frame
    # returns (no copy afterwards): the next frame, of another scene, leaves them as they were,
    # and the same frame rendered again has the same pixels
    from sdflang.opencl import runtime
    from sdflang.render import merged_settings

    scene = sdflang.load(ROOT / "examples" / "primitives.sdf")
    st = merged_settings(scene, width=48, height=30, aa=1)
    first = runtime.render(scene, 48, 30, scene.param_values(), st, engine=engine)
    kept = first.rgba.copy(), first.aov.copy()
    other = sdflang.load(ROOT / "examples" / "chess.sdf")
    second = runtime.render(other, 48, 30, other.param_values(),
                            merged_settings(other, width=48, height=30, aa=1), engine=engine)
    assert not np.shares_memory(first.rgba, second.rgba)
    assert not np.array_equal(first.rgba, second.rgba)
    np.testing.assert_array_equal(first.rgba, kept[0])
    np.testing.assert_array_equal(first.aov, kept[1])
    again = runtime.render(scene, 48, 30, scene.param_values(), st, engine=engine)
    np.testing.assert_array_equal(again.rgba, kept[0])
    # without AOVs a whole packet's pixels are written by four vector stores (write_packet);
    # the same pixels as lane by lane (the packets at the right and bottom edges, 48 x 30,
    # are partial)
    bare = runtime.render(scene, 48, 30, scene.param_values(), st, engine=engine, aov=False)
    assert bare.aov is None
    np.testing.assert_array_equal(bare.rgba, kept[0])
    assert first.rgba[..., 3].max() == 1.0 and np.isfinite(first.aov[..., 1:]).all()


@pytest.mark.parametrize("text", [None, big_scene(300, "soft")], ids=["examples", "big-soft"])
def test_the_wide_interpreter_gives_the_packets_own_pictures(text, device, monkeypatch):
    # the tracer's steps of a work-item's packets in one run of the wide interpreter
    # (kernels/tape_run.cl, U_WIDE) give each packet the distances of a run of its own: its
    # groups run if any packet's do and ORDER orders by all the packets, but a skip never
    # changes a union's value. So the pictures are the same (the examples and the benchmark's
    # scenes: groups, ORDER pairs, smooth booleans, textures, soft and hard shadows, point
    # lights, occlusion): the same bits but where the two copies of the interpreter, compiled
    # with fast math, round an operation differently (a few pixels of a few scenes, by a
    # float32 ulp or two)
    from sdflang.opencl import layout, tape

    source = program.tape_source(3)
    assert "tape_run_wide" in source and "#define SCENE_WIDE 1" in source
    lanes = device.lanes
    assert lanes > 1 and program.PACKET_SHAPES[lanes][2] > 1  # (so the wide one is built)
    scenes = ([sdflang.load(p) for p in SCENES] if text is None
              else [sdflang.load(text, "big.sdf")])
    for scene in scenes:
        frames = {}
        for wide in (True, False):
            monkeypatch.setattr(tape, "WIDE", wide)
            u = program.uniforms(scene, scene.param_values(),
                                 scene.settings.render.resolved(scene.param_values()), "tape")
            assert u[layout.FIELDS["WIDE"].at] == float(wide)
            frames[wide] = render(scene, width=96, height=54, aa=1, aov=True, engine="tape")
        a, b, name = frames[True], frames[False], scene.source.name
        same = np.all(a.rgba == b.rgba, axis=-1) & np.all(a.aov == b.aov, axis=-1)
        assert same.mean() >= 0.98, (name, same.mean())
        assert np.mean(np.abs(a.rgba - b.rgba).max(axis=-1) <= 1e-5) >= 0.999, name
        assert np.mean(a.aov[..., 4] == b.aov[..., 4]) >= 0.999, name  # the steps
        np.testing.assert_array_equal(a.rgba[..., 3], b.rgba[..., 3], err_msg=name)


@pytest.mark.parametrize("text", [
    "plane((0, 1, 0), -1); sphere(1); translate(2, 0, 0) box(1);",  # the default material
    "material(color = checker(0.5, (1, 0, 0), (0, 0, 1)), specular = 0.3) {"
    " plane((0, 1, 0), -1); smooth_union(0.3) { sphere(1); translate(1, 0, 0) box(1); } }",
    "color(0.2, 0.4, 0.6) material(color = (0.8, 0.7, 0.6), specular = 0) union {"
    " plane((0, 1, 0), -1); repeat((3, 0, 3)) sphere(0.5); }",
])
def test_one_material_everywhere_is_its_colour_without_the_distances(text, device,
                                                                       monkeypatch):
    # a scene with one material wrapped around it all (or none) has the same material at
    # every point: the material tape is that material alone, none of the shapes' distances,
    # and gives the whole tape's colours exactly
    from sdflang.opencl import tape

    scene = sdflang.load(text, "one.sdf")
    t = tape.encode(scene.root, 3)
    ops = [tape.OPCODES[int(t.template[s]) & (tape.FLAGS["F_AT"] - 1)] for s in t.starts]
    mat = ops[ops.index("END") + 1:]
    assert "PLANE" in mat and mat.count("PLANE") == 1 and len(mat) <= 12
    pts = sample_points(scene, 3000, seed=8)
    short = scene.color(pts, backend="opencl", engine="tape")
    monkeypatch.setattr(tape, "_one_material", lambda root: None)
    whole = sdflang.load(text, "one2.sdf")
    t2 = tape.encode(whole.root, 3)
    ops2 = [tape.OPCODES[int(x) & (tape.FLAGS["F_AT"] - 1)] for x in t2.template[t2.starts]]
    assert len(ops2[ops2.index("END") + 1:]) > len(mat)
    np.testing.assert_array_equal(whole.color(pts, backend="opencl", engine="tape"), short)
    a = render(scene, width=64, height=36, aa=1, engine="tape")
    b = render(whole, width=64, height=36, aa=1, engine="tape")
    np.testing.assert_array_equal(a.rgba, b.rgba)
