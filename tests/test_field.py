"""The field program (kernels/field.cl through opencl/scene_program.SceneProgram) against the
oracle, for both engines, 3D and 2D; the uniform layout's one table (defines, packing, the
standalone header); and a field job, which never computes the frame's part of U."""
from __future__ import annotations

import re

import numpy as np
import pytest

import sdflang
from sdflang.field import GRADIENT_POINTS, PythonField, field_of, lattice_points, normal_step
from sdflang.opencl import layout, program
from sdflang.opencl.codegen import SCENE_BASE

from conftest import ROOT

EXAMPLES = [ROOT / "examples" / name for name in ("primitives.sdf", "booleans.sdf", "flat2d.sdf")]
ENGINES = ("compiled", "tape")


def _points(scene, n: int, seed: int = 0) -> np.ndarray:
    """Points around the scene, exact in float32 (both back ends see the same points)."""
    rng = np.random.default_rng(seed)
    p = np.concatenate([rng.uniform(-4, 4, (n, scene.dim)), rng.normal(0, 30, (n // 4, scene.dim))])
    return p.astype(np.float32).astype(np.float64)


def _scale(p: np.ndarray) -> np.ndarray:
    return 1.0 + np.linalg.norm(p, axis=-1)


@pytest.fixture(scope="module", params=EXAMPLES, ids=lambda p: p.stem)
def scene(request):
    return sdflang.load(request.param)


@pytest.mark.parametrize("engine", ENGINES)
def test_distances_colours_and_gradients_match_the_oracle(scene, engine, device):
    cl, py = field_of(scene, engine=engine), field_of(scene, backend="python")
    assert cl.engine == engine and cl.dtype == np.float32 and py.dtype == np.float64
    p = _points(scene, 400)
    d = cl.distance(p)
    assert d.dtype == np.float32 and d.shape == (len(p),)
    assert np.all(np.abs(d - py.distance(p)) <= 1e-5 * _scale(p))
    # colours: equal away from a colour jump, which float32 may put on the other side
    same = np.all(np.abs(cl.color(p) - py.color(p)) <= 1e-4, axis=1)
    assert same.mean() > 0.98
    g = cl.gradient(p)
    assert g.dtype == np.float32 and g.shape == (len(p), scene.dim)
    # float32's rounding of the distances, over the step 2h
    tol = 2e-6 * _scale(p) / normal_step(p) + 1e-4
    assert np.all(np.abs(g - py.gradient(p)) <= tol[:, None])
    assert cl.evaluations == 2 * len(p) + GRADIENT_POINTS * len(p)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("n", [9, 8, 3])
def test_the_device_lattice_matches_the_oracle(scene, engine, n, device):
    """Bricks whose point count is and is not a multiple of the packet (9^3, 9^2 and 3^d have
    tails), next to each other in the output; out[m, i, j(, k)] at origins[m] + h*(i, j(, k))."""
    cl, py = field_of(scene, engine=engine), field_of(scene, backend="python")
    rng = np.random.default_rng(n)
    origins = rng.uniform(-3, 2, (5, scene.dim)).astype(np.float32).astype(np.float64)
    h = 0.125  # exact: the points are exact in float32 too
    got = cl.lattice(origins, h, n)
    assert got.shape == (5,) + (n,) * scene.dim and got.dtype == np.float32
    want = py.lattice(origins, h, n)
    pts = lattice_points(origins, h, n).reshape(want.shape + (scene.dim,))
    assert np.all(np.abs(got - want) <= 1e-5 * _scale(pts))
    # the order is lattice_points': the last axis fastest
    flat = lattice_points(origins, h, n)
    np.testing.assert_allclose(got.ravel(), cl.distance(flat), atol=1e-6, rtol=1e-6)
    assert cl.evaluations == 2 * 5 * n ** scene.dim
    assert cl.lattice(np.zeros((0, scene.dim)), h, n).shape == (0,) + (n,) * scene.dim


def test_the_lattice_off_the_origin_is_exact_in_its_points(device):
    """Points made on the device from (origin, h, index): the index split into (i, j, k)
    exactly at every brick size up to the float bound (here a plane shows each point's y)."""
    scene = sdflang.load("plane((0, 1, 0), 0);")
    f = field_of(scene, engine="tape")
    for n in (2, 17, 40):
        got = f.lattice(np.array([[0.0, 0.0, 0.0]]), 1.0, n)[0]
        np.testing.assert_array_equal(got, np.broadcast_to(np.arange(n)[None, :, None], (n,) * 3))


# ---------------------------------------------------------------- the uniform layout
def test_the_table_gives_the_defines_the_packing_and_the_header():
    defined = dict(re.findall(r"#define (U_\w+) (\d+)", layout.defines()))
    assert {k: int(v) for k, v in defined.items()} == {
        **{f"U_{f.name}": f.at for f in layout.FIELDS.values()}, "U_SCENE": SCENE_BASE}
    # packing puts each field at its offsets, the slots from U_SCENE, and nothing else
    values = {name: np.arange(f.size) + 1000.0 * i
              for i, (name, f) in enumerate(layout.FIELDS.items())}
    u = layout.pack(values, slots=[7.0, 8.0])
    assert u.dtype == np.float32 and len(u) == SCENE_BASE + 2
    covered = np.zeros(len(u), bool)
    for name, f in layout.FIELDS.items():
        np.testing.assert_array_equal(u[f.slice], values[name])
        assert not covered[f.slice].any()
        covered[f.slice] = True
    np.testing.assert_array_equal(u[SCENE_BASE:], [7.0, 8.0])
    assert not u[:SCENE_BASE][~covered[:SCENE_BASE]].any()
    with pytest.raises(KeyError):
        layout.pack({"EYE": (1, 2, 3)}, parts=("field",))
    # the standalone file's header names every field at its place, and its program starts
    # from the same defines
    scene = sdflang.load(ROOT / "examples" / "primitives.sdf")
    src = scene.opencl_source()
    for f in layout.FIELDS.values():
        where = f"[{f.at}]" if f.size == 1 else f"[{f.at}:{f.at + f.size}]"
        assert f"//     {where} U_{f.name}: " in src
    assert layout.defines() in src
    # and its sdf_fill_uniforms writes each field only within its own offsets
    for at, name in re.findall(r"u\[(\d+)\] = [^;]*;  /\* U_(\w+) \*/", src):
        assert int(at) in range(*layout.FIELDS[name].slice.indices(SCENE_BASE)), name


def test_the_two_parts_make_the_renders_buffer(device):
    scene = sdflang.load(ROOT / "examples" / "params.sdf")
    values = scene.param_values()
    st = scene.settings.render.resolved(values)
    whole = program.uniforms(scene, values, st)
    field = program.field_uniforms(scene, values)
    frame = [f.slice for f in layout.FIELDS.values() if f.part == "frame"]
    assert all(not field[s].any() for s in frame)
    assert field[layout.FIELDS["CONTRACT"].at] == 1 and whole[layout.FIELDS["CONTRACT"].at] == 0
    np.testing.assert_array_equal(whole[SCENE_BASE:], field[SCENE_BASE:])
    assert len(whole) > SCENE_BASE  # the scene has param-dependent slots
    assert whole[layout.FIELDS["EYE"].slice].any()


# ---------------------------------------------------------------- a field job has no frame
@pytest.mark.parametrize("engine", ENGINES)
def test_a_field_job_never_computes_the_frame(engine, device, monkeypatch):
    def no_frame(*args, **kwargs):
        raise AssertionError("a field job computed the frame's part of U")

    from sdflang.opencl import scene_program

    for name in ("frame_values", "camera_basis", "lights", "flat_view", "uniforms"):
        monkeypatch.setattr(program, name, no_frame)
    monkeypatch.setattr(scene_program, "uniforms", no_frame)
    for src in ("translate(0.5, 0, 0) sphere(1);", "circle(1);"):
        scene = sdflang.load(src)
        f = field_of(scene, engine=engine)
        p = np.zeros((3, scene.dim))
        assert np.allclose(f.distance(p), PythonField(scene, f.values).distance(p), atol=1e-6)
        f.color(p)
        f.gradient(p)
        f.lattice(p, 0.5, 3)
        scene.eval(p, backend="opencl", engine=engine)


def test_warming_launches_every_kernel(device, monkeypatch):
    """The background build (prebuild._warm) launches each kernel a job may run: the tracer's
    and the field's, so that a mesh or an eval after it starts at full speed too."""
    from sdflang.opencl.scene_program import SceneProgram

    launched = []
    real = SceneProgram.launch

    def launch(self, name, *args):
        launched.append(name)
        return real(self, name, *args)

    monkeypatch.setattr(SceneProgram, "launch", launch)
    scene = sdflang.load("sphere(1);")
    SceneProgram(scene, scene.param_values(), engine="tape").warm()
    assert set(launched) == {"render", "eval_dist", "eval_color", "eval_gradient",
                             "eval_lattice"}


# ---------------------------------------------------------------- render takes a field
def test_render_goes_through_the_fields_trace(monkeypatch):
    from sdflang import render

    traced = []
    real = PythonField.trace

    def trace(self, *args, **kwargs):
        traced.append(args[:2])
        return real(self, *args, **kwargs)

    monkeypatch.setattr(PythonField, "trace", trace)
    scene = sdflang.load("circle(1);")
    r = render.render(scene, width=8, height=6, aa=2, backend="python", aov=True)
    assert traced == [(16, 12), (8, 6)] and r.aov.shape == (6, 8, 5)
    assert r.device == "python (numpy float64 oracle)" and r.engine == ""
    with pytest.raises(ValueError, match="back end"):
        render.render(scene, backend="cuda")
