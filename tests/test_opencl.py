"""The OpenCL back end against the numpy oracle: distances, colours and renders of every
example, generated scenes, the compiled standalone file, rebuild counting. Everything here runs
the compiled engine (named, since `auto` may take the tape); test_engines.py holds the tape
engine to it."""
from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sdflang
from sdflang import cachedir
from sdflang.opencl import runtime
from sdflang.oracle import trace
from sdflang.render import render

from conftest import EXAMPLES, ROOT

BENCH = sorted((ROOT.parent / "shared" / "bench" / "scenes").glob("*.sdf"))
SCENES = EXAMPLES + BENCH


def sample_points(scene, n: int, seed: int = 0) -> np.ndarray:
    """Uniform in a box around the scene, pulled onto the surface, and far out."""
    rng = np.random.default_rng(seed)
    dim = scene.dim
    box = rng.uniform(-5, 5, (n // 2, dim))
    near = rng.uniform(-4, 4, (n // 3, dim))
    for _ in range(3):  # a few Newton steps towards the surface, by the oracle
        d = scene.eval(near)
        h = 1e-4
        g = np.stack([(scene.eval(near + h * e) - d) / h for e in np.eye(dim)], axis=1)
        gn = np.linalg.norm(g, axis=1, keepdims=True)
        near = near - d[:, None] * g / np.where(gn > 0, gn, 1) ** 2 * np.where(gn > 0, gn, 0)
    far = rng.normal(0, 60, (n - len(box) - len(near), dim))
    return np.concatenate([box, near, far])


# the renders come first: each example's whole program (tracer and field kernels) is then
# built once, and the distance and colour tests after them evaluate on it rather than
# compiling a field-only program of their own (the suite's time: PoCL's cold builds)
def _compare_renders(scene, w=160, h=90, aa=1, **kw):
    kw.setdefault("engine", "compiled")  # the tape is held to the compiled engine (test_engines)
    a = render(scene, width=w, height=h, aa=aa, backend="opencl", aov=True, **kw)
    b = render(scene, width=w, height=h, aa=aa, backend="python", aov=True, **kw)
    for img in (a.rgba, a.aov[..., 1:]):
        assert np.all(np.isfinite(img))
    hit_a, hit_b = a.rgba[..., 3] > 0.5, b.rgba[..., 3] > 0.5
    assert np.mean(hit_a != hit_b) <= 1e-3 + 1.5 / (w * h)
    both = hit_a & hit_b
    eps = a.settings.epsilon
    ta, tb = a.aov[..., 0][both], b.aov[..., 0][both]
    assert np.all(np.abs(ta - tb) <= 2 * eps * (1 + tb) + 1e-6)
    cos = np.sum(a.aov[..., 1:4] * b.aov[..., 1:4], axis=-1)[both]
    # within 1 degree; a few pixels may differ more where float32 central differences are
    # coarse (the horizon's far floor): PoCL's builds of sqrt and fma differ by a rounding
    off = cos < np.cos(np.radians(1.0))
    assert np.mean(off) <= 1e-3 and np.all(cos >= np.cos(np.radians(10.0))), \
        (int(off.sum()), float(np.degrees(np.arccos(np.clip(cos.min(), -1, 1)))))
    mse = np.mean((np.clip(a.rgba[..., :3], 0, 1) - np.clip(b.rgba[..., :3], 0, 1)) ** 2)
    assert mse == 0 or 10 * np.log10(1 / mse) >= 40


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_renders_agree_with_the_oracle(path, device):
    _compare_renders(sdflang.load(path))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_distances_agree_with_the_oracle(path, device):
    scene = sdflang.load(path)
    pts = sample_points(scene, 100_000)
    d_cl = scene.eval(pts, backend="opencl", engine="compiled")
    d_py = scene.eval(pts)
    assert d_cl.dtype == np.float32 and np.all(np.isfinite(d_cl))
    err = np.abs(d_cl - d_py) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5, f"worst at {pts[err.argmax()]}: {d_cl[err.argmax()]} vs {d_py[err.argmax()]}"


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_colours_agree_with_the_oracle(path, device):
    scene = sdflang.load(path)
    # the oracle gets the points as the kernel does, rounded to float32
    pts = sample_points(scene, 10_000, seed=1).astype(np.float32).astype(np.float64)
    c_cl = scene.color(pts, backend="opencl", engine="compiled")
    c_py = scene.color(pts)
    assert np.all(np.isfinite(c_cl))
    # 1e-5 in the scene's region; beyond |p| = 10 (the far samples, out to |p| ~ 200) float32
    # resolves a fine texture's lattice coordinate p/scale only to |p|/scale * 6e-8, so the
    # bound grows with |p| there, as the distance bound does everywhere
    tol = 1e-5 * np.maximum(1, np.linalg.norm(pts, axis=1, keepdims=True) / 10)
    direct = np.all(np.abs(c_cl - c_py) <= tol, axis=1)
    assert direct.mean() > 0.95
    # where the colour jumps within the distance tolerance (two children tie, as an object
    # resting on the floor does; a texture cell border), float32 may fall either side: those
    # points are compared with the oracle's colours all around them
    delta = 1e-5 * (1 + np.linalg.norm(pts, axis=1, keepdims=True))
    around = [scene.color(pts + sgn * delta * e) for e in np.eye(scene.dim) for sgn in (-1, 1)]
    near = np.stack(around)
    ok = direct | np.any(np.all(np.abs(near - c_cl[None]) <= tol[None], axis=2), axis=0)
    assert ok.all(), f"{(~ok).sum()} points differ, e.g. {pts[~ok][:3]}"


def test_camera_inside_a_solid_gives_no_nan(device):
    scene = sdflang.load("camera(eye = (0, 0, 0), target = (0, 0, -1)); box(4); sphere(0.5);")
    _compare_renders(scene, 32, 18)


@pytest.mark.parametrize("shadows", ["none", "hard", "soft"])
def test_shadow_modes_agree(shadows, device):
    scene = sdflang.load("light(position = (2, 3, 2)); light((-0.5, -1, -0.4));"
                         "plane((0, 1, 0), -1); translate(0, 0.2, 0) sphere(0.8);")
    _compare_renders(scene, shadows=shadows)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 12, 64])
def test_polar_folds_agree_near_the_axis_the_sector_edges_and_far_out(n, device):
    # the kernels fold by polynomials for atan2 and sin/cos (kernels/ops.cl, poly_atan2): a
    # child with no symmetry of its own, at points a milliradian either side of every sector
    # edge, near the axis and up to 50 away
    scene = sdflang.load(f"repeat_polar({n}) translate(2, 0.1, 0.3) box((0.4, 0.3, 0.2));")
    rng = np.random.default_rng(n)
    s = 2 * np.pi / n
    edges = (np.arange(n) + 0.5) * s
    angle = np.concatenate([edges - 1e-3, edges + 1e-3, rng.uniform(-np.pi, np.pi, 2000)])
    radius = np.concatenate([rng.uniform(1e-4, 4, len(angle) - 500), rng.uniform(4, 50, 500)])
    rng.shuffle(radius)
    pts = np.stack([radius * np.cos(angle), rng.uniform(-1, 1, len(angle)),
                    radius * np.sin(angle)], axis=1)
    for engine in ("compiled", "tape"):
        d = scene.eval(pts, backend="opencl", engine=engine)
        err = np.abs(d - scene.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
        assert err.max() <= 2e-6


# ---------------------------------------------------------------- generated scenes
_C_WORDS = ["kernel", "float3", "int", "sqrt", "main", "__kernel", "NAN", "half", "global",
            "x", "U", "d", "v1", "return"]

_PRIMS = ["sphere({r})", "box(({r}, {s}, {r}), round = 0.1)", "torus({s}, {q})",
          "cylinder({q}, {s})", "capsule((0, -{q}, 0), ({r}, {q}, 0), {q})", "cone({r}, {q}, {s})",
          "ellipsoid(({r}, {s}, {q}))", "octahedron({s})", "extrude({s}) circle({r})",
          "revolve({q}) rect(({r}, {s}))", "extrude({r}) regular_polygon(5, {s})"]
_MODS = ["translate({a}, {b}, {c})", "rotate({a}0, {b}0, {c}0)", "scale({s})",
         "scale(({s}, {r}, {s}))", "repeat(({s}3, 0, {r}3))", "repeat({s}2, 3)",
         "repeat_polar(5)", "round({q})", "onion({q})", "color({q}, {s}, 0.5)",
         "rotate(angle = {a}0, axis = ({b}, 1, {c}))"]
_OPS = ["union", "intersection", "difference", "smooth_union({q})", "smooth_intersection({q})",
        "smooth_difference({q})"]

num = st.sampled_from(["0.3", "0.5", "0.7", "1"])
sgn = st.sampled_from(["-1", "0", "1", "2"])


@st.composite
def shapes(draw, depth=0):
    fill = {k: draw(num if k in "rsq" else sgn) for k in "rsqabc"}
    if depth < 2 and draw(st.booleans()):
        kids = draw(st.lists(shapes(depth + 1), min_size=1, max_size=3))
        return f"{draw(st.sampled_from(_OPS)).format(**fill)} {{ {' '.join(kids)} }}"
    mods = draw(st.lists(st.sampled_from(_MODS), max_size=2))
    return " ".join(m.format(**fill) for m in mods) + " " + draw(st.sampled_from(_PRIMS)).format(**fill) + ";"


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(body=shapes(), name=st.sampled_from(_C_WORDS), k=st.sampled_from(["0", "0.25"]))
def test_generated_scenes_agree(body, name, k, device):
    src = f"param {name} = {k}; let {name}_s = 1; smooth_union({name}) {{ {body} sphere({name}_s); }}"
    scene = sdflang.load(src)
    text = scene.opencl_source()
    generated = text.split("// ---- the scene")[1].split("// ---- kernels/")[0]
    assert not re.search(rf"\b{name}_s\b", generated)  # user names never reach C
    pts = np.random.default_rng(3).uniform(-3, 3, (4096, 3))
    err = np.abs(scene.eval(pts, backend="opencl", engine="compiled") - scene.eval(pts)) / (1 + np.linalg.norm(pts, axis=1))
    assert err.max() <= 1e-5
    other = {name: 0.5 - float(k)}
    err = np.abs(scene.eval(pts, params=other, backend="opencl", engine="compiled") - scene.eval(pts, params=other))
    assert (err / (1 + np.linalg.norm(pts, axis=1))).max() <= 1e-5


# ---------------------------------------------------------------- building
def test_params_and_camera_change_without_rebuilding(device):
    scene = sdflang.load("param r = 1 in 0.5 .. 2; camera(eye = (0, 1, 5)); sphere(r);")
    render(scene, width=32, height=18, backend="opencl", engine="compiled")
    builds = device.builds
    for r in (0.6, 1.5):
        img = render(scene, width=32, height=18, params={"r": r}, backend="opencl", engine="compiled").rgba
        assert img[..., 3].any()
    other = sdflang.load("param r = 1 in 0.5 .. 2; camera(eye = (3, 1, 5), fov = 30); sphere(r);")
    render(other, width=32, height=18, backend="opencl", engine="compiled")
    assert device.builds == builds  # same source: one program
    d = other.eval(np.array([[0.0, 0.0, 0.0]]), params={"r": 1.5}, backend="opencl", engine="compiled")
    assert d[0] == pytest.approx(-1.5)
    assert device.builds == builds


def test_a_program_is_built_from_its_source_once_then_loaded_as_a_binary(device, tmp_path,
                                                                        monkeypatch):
    import pyopencl as cl

    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path))
    made = []
    real = cl.Program

    def spy(ctx, *args):
        made.append("source" if isinstance(args[0], str) else "binary")
        return real(ctx, *args)

    monkeypatch.setattr(cl, "Program", spy)
    scene = sdflang.load("camera(eye = (0, 1, 5)); box(1.2, 0.1); plane((0, 1, 0), -1);")
    pts = np.random.default_rng(3).uniform(-2, 2, (64, 3))

    def fresh():  # a runtime of its own: what a new process starts with
        ctx = cl.Context([device.device])
        return runtime.Runtime(device.ident, device.platform, device.device, ctx,
                               cl.CommandQueue(ctx))

    monkeypatch.setitem(runtime._RUNTIMES, device.ident, fresh())
    first = scene.eval(pts, backend="opencl", engine="compiled")
    assert not (tmp_path / "binaries").exists()  # a render or eval never waits for a binary
    monkeypatch.setitem(runtime._RUNTIMES, device.ident, fresh())
    runtime.get_runtime().program(scene, engine="compiled", keep=True)  # what prebuild.py does
    (binary,) = (tmp_path / "binaries").glob("*.bin")
    monkeypatch.setitem(runtime._RUNTIMES, device.ident, fresh())
    again = scene.eval(pts, backend="opencl", engine="compiled")
    assert made == ["source", "source", "binary"]
    np.testing.assert_array_equal(again, first)
    # a binary the device refuses is built again from the source, and replaced
    binary.write_bytes(cachedir.seal(b"not a program"))
    monkeypatch.setitem(runtime._RUNTIMES, device.ident, fresh())
    runtime.get_runtime().program(scene, engine="compiled", keep=True)
    assert made == ["source", "source", "binary", "binary", "source"]
    assert binary.stat().st_size > 1000
    # one that is not whole is never given to the device (tests/test_cache.py)
    binary.write_bytes(binary.read_bytes()[:-1])
    monkeypatch.setitem(runtime._RUNTIMES, device.ident, fresh())
    runtime.get_runtime().program(scene, engine="compiled", keep=True)
    assert made[5:] == ["source"]


def test_standalone_compile_output_runs_on_a_plain_host(device, tmp_path):
    import pyopencl as cl

    import warnings

    scene = sdflang.load(ROOT / "examples" / "primitives.sdf")
    src = scene.opencl_source()
    with warnings.catch_warnings():  # the file a user compiles builds without a warning
        warnings.simplefilter("error", cl.CompilerWarning)
        prg = cl.Program(device.ctx, src).build()
    from sdflang.opencl.program import uniforms

    u = uniforms(scene, scene.param_values(), scene.settings.render)
    n = 64
    pts = np.random.default_rng(5).uniform(-2, 2, (3, n)).astype(np.float32)
    mf = cl.mem_flags
    bufs = [cl.Buffer(device.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=np.ascontiguousarray(c))
            for c in pts]
    ub = cl.Buffer(device.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=u)
    tb = cl.Buffer(device.ctx, mf.READ_ONLY, 4)  # the tape buffer: this program never reads it
    out = np.empty(n, np.float32)
    ob = cl.Buffer(device.ctx, mf.WRITE_ONLY, out.nbytes)
    prg.eval_dist(device.queue, (n // 16,), None, *bufs, ob, ub, tb, np.int32(n))
    cl.enqueue_copy(device.queue, out, ob)
    np.testing.assert_allclose(out, scene.eval(pts.T), atol=1e-5 * 5)


def test_one_lane_evaluator_agrees(device):
    scene = sdflang.load(ROOT / "examples" / "showcase.sdf")
    pts = sample_points(scene, 2000, seed=7)
    d1 = runtime.evaluate(scene, pts, scene.param_values(), lanes=1)
    d16 = runtime.evaluate(scene, pts, scene.param_values(), lanes=16)
    np.testing.assert_allclose(d1, d16, atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("engine", ["compiled", "tape"])
def test_packets_of_8_and_16_lanes_make_the_same_frame(engine, device, monkeypatch):
    # the packet width follows the device (16 lanes with AVX-512, 8 with AVX2): both widths
    # trace the same rays, pixel for pixel, and evaluate the same distances
    scene = sdflang.load(ROOT / "examples" / "showcase.sdf")
    params = scene.param_values()
    pts = sample_points(scene, 500, seed=11)
    frames, dists = {}, {}
    for lanes in ("8", "16"):
        monkeypatch.setenv(runtime.ENV_LANES, lanes)
        assert runtime.get_runtime().lanes == int(lanes)
        frames[lanes] = runtime.render(scene, 61, 37, params, scene.settings.render,
                                       engine=engine)
        dists[lanes] = runtime.evaluate(scene, pts, params, engine=engine)
    a, b = frames["8"], frames["16"]
    np.testing.assert_array_equal(a.aov[..., 0] < np.inf, b.aov[..., 0] < np.inf)
    np.testing.assert_allclose(a.rgba, b.rgba, atol=2e-3)
    np.testing.assert_allclose(dists["8"], dists["16"], atol=1e-5, rtol=1e-5)


def test_the_packet_width_is_the_devices_own_unless_forced(device, monkeypatch):
    monkeypatch.delenv(runtime.ENV_LANES, raising=False)
    native = int(device.device.native_vector_width_float)
    assert device.lanes == (16 if native >= 16 else 8)
    for forced in ("8", "16"):
        monkeypatch.setenv(runtime.ENV_LANES, forced)
        assert device.lanes == int(forced)
        assert f"-DLANES={forced}" in device.build_options(device.lanes)
    monkeypatch.setenv(runtime.ENV_LANES, "12")  # not a width the kernels have: the device's
    assert device.lanes == (16 if native >= 16 else 8)
    for lanes, (tx, ty, _) in runtime.PACKET_SHAPES.items():
        assert tx * ty == lanes  # one pixel a lane


def test_oracle_trace_is_vectorised_and_matches_kernel_camera():
    scene = sdflang.load("camera(eye = (0, 0, 5), fov = 90); sphere(1);")
    eye, dirs = trace.primary_rays(scene.settings, scene.param_values(), 4, 2)
    # pixel (0, 0): u = (2*0.5/4 - 1) * 2 * 1 = -1.5, v = (1 - 2*0.5/2) * 1 = 0.5
    d = np.array([-1.5, 0.5, -1.0])
    np.testing.assert_allclose(dirs[0], d / np.linalg.norm(d))
    np.testing.assert_allclose(eye, [0, 0, 5])


@pytest.mark.parametrize("shadows", ["hard", "soft"])
def test_lit_plane_shows_no_shadow_acne(shadows, device):
    # one plane, one unoccluded light: every plane pixel gets exactly ambient + lambert
    scene = sdflang.load(f"camera(eye = (0, 3, 6)); light((-0.3, -1, -0.2)); "
                         f"render(shadows = {shadows}); material((1, 1, 1), specular = 0) plane((0, 1, 0), -1);")
    img = render(scene, width=160, height=90, backend="opencl", engine="compiled").rgba
    hit = img[..., 3] > 0.5
    lam = np.dot([0, 1, 0], -np.array([-0.3, -1, -0.2]) / np.linalg.norm([-0.3, -1, -0.2]))
    np.testing.assert_allclose(img[hit][:, :3], 0.15 + lam, atol=1e-5)
    assert hit.mean() > 0.3


FEATURES = ("camera(eye = (0, 1.5, 4)); light((-0.4, -1, -0.5)); light(position = (2, 2, 2), "
            "color = (1, 0.8, 0.6)); render(shadows = soft, ao = {ao}, fog = {fog});"
            "material((0.8, 0.3, 0.2), specular = {spec}, shininess = 40) sphere(0.7);"
            "plane((0, 1, 0), -0.7);")


def test_specular_ao_and_fog_agree_with_the_oracle(device):
    _compare_renders(sdflang.load(FEATURES.format(ao="true", fog=0.05, spec=0.8)))


def test_beauty_with_everything_on_and_supersampling_agrees(device):
    # AO, soft shadows from two lights, highlights, fog and 2 x 2 supersampling: PSNR >= 40 dB
    _compare_renders(sdflang.load(FEATURES.format(ao="true", fog=0.05, spec=0.8)), aa=2)


@pytest.mark.parametrize("n", [2, 3])
def test_supersampling_is_the_mean_of_each_block_of_the_bigger_image(device, n):
    scene = sdflang.load(FEATURES.format(ao="true", fog=0.05, spec=0.8))
    small = render(scene, width=40, height=24, aa=n).rgba
    big = render(scene, width=40 * n, height=24 * n, aa=1).rgba.astype(np.float64)
    np.testing.assert_allclose(small, big.reshape(24, n, 40, n, 4).mean(axis=(1, 3)), atol=1e-6)


def _img(ao="false", fog=0, spec=0):
    return render(sdflang.load(FEATURES.format(ao=ao, fog=fog, spec=spec)), width=96, height=54,
                  backend="opencl", engine="compiled").rgba


def test_each_lighting_feature_changes_the_image(device):
    base = _img()
    # occlusion darkens where the sphere meets the floor, and nothing gets brighter
    ao = _img(ao="true")
    assert (base - ao)[..., :3].max() > 0.02 and (ao - base)[..., :3].max() < 1e-6
    # a highlight brightens part of the sphere only
    spec = _img(spec=1)
    assert (spec - base)[..., :3].max() > 0.2 and (base - spec)[..., :3].max() < 1e-6
    # fog pulls far pixels towards the background more than near ones
    flat = ("background((0.2, 0.4, 0.9)); light((0, -1, 0)); render(ao = false, fog = {});"
            "material((0.9, 0.9, 0.9), specular = 0) plane((0, 1, 0), -1);")
    clear = render(sdflang.load(flat.format(0)), width=64, height=36, backend="opencl", engine="compiled")
    foggy = render(sdflang.load(flat.format(0.2)), width=64, height=36, backend="opencl", engine="compiled")
    change = np.abs(foggy.rgba - clear.rgba)[:, 32, :3].sum(axis=1)
    floor = clear.rgba[:, 32, 3] == 1
    assert floor.sum() > 10 and np.all(change[floor] > 0)
    assert np.all(np.diff(change[floor]) < 0)  # lower rows are nearer: less fog


def test_noise_lattice_values_are_bit_identical(device):
    # at lattice points the noise is the lattice value itself, k / 2^24: exact in float32
    scene = sdflang.load("color(noise(1, (0, 0, 0), (1, 1, 1))) box(100000);")
    pts = np.random.default_rng(11).integers(-40000, 40000, (100_000, 3)).astype(np.float64)
    c_cl = scene.color(pts, backend="opencl", engine="compiled")[:, 0].astype(np.float64)
    c_py = scene.color(pts)[:, 0]
    assert np.array_equal(c_cl, c_py)
    assert len(np.unique(c_py)) > 90_000  # the hash spreads the lattice


def test_shadow_softness_exposure_and_tonemap(device):
    src = ("light((-0.5, -1, -0.3)); render(shadows = soft, ao = false, shadow_softness = {s},"
           " exposure = {e}, tonemap = {m}); translate(0, 0.3, 0) sphere(0.7); plane((0, 1, 0), -1);")
    base = sdflang.load(src.format(s=8, e=1, m="none"))
    _compare_renders(sdflang.load(src.format(s=2.5, e=1, m="none")))
    a = render(base, width=96, height=54, backend="opencl", engine="compiled").rgba
    soft = render(sdflang.load(src.format(s=2, e=1, m="none")), width=96, height=54,
                  backend="opencl", engine="compiled").rgba
    assert np.abs(soft - a)[..., :3].max() > 0.02  # a wider penumbra
    bright = render(sdflang.load(src.format(s=8, e=2, m="none")), width=96, height=54,
                    backend="opencl", engine="compiled").rgba
    np.testing.assert_allclose(bright[..., :3], 2 * a[..., :3], rtol=1e-6, atol=1e-7)
    film = render(sdflang.load(src.format(s=8, e=4, m="filmic")), width=96, height=54,
                  backend="opencl", engine="compiled").rgba
    assert film[..., :3].max() <= 1.0 and film[..., :3].min() >= 0.0
    order = np.argsort(a[..., 0].ravel())
    assert np.all(np.diff(film[..., 0].ravel()[order]) >= -1e-6)  # monotone in the input


@pytest.mark.parametrize("backend", ["opencl", "python"])
def test_shadow_of_a_sphere_has_the_analytic_area(backend, device):
    # light at 45 degrees: a sphere of radius r casts an ellipse of area sqrt(2)*pi*r^2 on the
    # floor; the camera looks straight down on it, where each pixel covers the same floor area
    r, n = 0.5, 320
    scene = sdflang.load(
        "camera(eye = (3, 10, 0), target = (3, 0, 0), up = (0, 0, -1), fov = 2 * atan(0.2) / deg);"
        "light((1, -1, 0)); render(shadows = hard, ao = false);"
        f"material((1, 1, 1), specular = 0) plane((0, 1, 0), 0); translate(0, 3, 0) sphere({r});")
    img = render(scene, width=n, height=n, backend=backend).rgba
    lit = 0.15 + np.sqrt(0.5)
    shadowed = img[..., 0] < (0.15 + lit) / 2
    pixel = (4.0 / n) ** 2
    area = shadowed.sum() * pixel
    assert area == pytest.approx(np.sqrt(2) * np.pi * r * r, rel=0.03)


def test_over_relaxation_takes_fewer_steps_and_keeps_the_image(device):
    # a plain sphere-traced oracle (omega = 1) against the over-relaxed one and the kernel
    from sdflang.shading import OMEGA

    assert OMEGA > 1
    scene = sdflang.load(BENCH[0]) if BENCH else sdflang.load(ROOT / "examples" / "primitives.sdf")
    eye, dirs = trace.primary_rays(scene.settings, scene.param_values(), 96, 54)
    field = trace.Field(scene.param_values())
    st = scene.settings.render
    args = (field, scene.root, eye, dirs, st.max_steps, st.epsilon, st.max_distance)
    t1, hit1, steps1 = trace.march(*args, omega=1.0)
    tw, hitw, stepsw = trace.march(*args)
    assert stepsw.sum() < 0.95 * steps1.sum()
    # a ray whose hit changes is one that plain steps could not finish within max_steps (rays
    # grazing the floor near the horizon): over-relaxation ends more of them, on the floor
    changed = hit1 != hitw
    assert np.all(steps1[changed] == st.max_steps) and np.all(hitw[changed])
    both = hit1 & hitw
    assert np.all(np.abs(t1[both] - tw[both]) <= 2 * st.epsilon * (1 + t1[both]))
    # the kernel marches only the rays' spans (shading.ray_spans), like the oracle's render
    from sdflang.shading import ray_spans, shadow_escape

    spans = ray_spans(eye, dirs, shadow_escape(scene), st.epsilon, st.max_distance)
    ts, hits, stepss = trace.march(*args, spans=spans)
    assert stepss.sum() < 0.5 * stepsw.sum()
    assert np.all(hits[hitw])
    k = render(scene, width=96, height=54, aa=1, aov=True)
    np.testing.assert_array_equal(k.rgba[..., 3].ravel() > 0.5, hits)
    assert abs(k.aov[..., 4].mean() - stepss.mean()) < 0.02 * stepss.mean()


def test_hard_shadow_rays_stop_where_nothing_can_block_them():
    from sdflang.shading import shadow_escape

    scene = sdflang.load(BENCH[2] if len(BENCH) > 2 else ROOT / "examples" / "repetition.sdf")
    esc = shadow_escape(scene)
    assert esc is not None and esc[2]  # a box (infinite along x and z for C) and the floor
    rng = np.random.default_rng(4)
    p = rng.uniform(-4, 4, (3000, 3)) * (1, 0.3, 1) + (0, 0.2, 0)
    field = trace.Field(scene.param_values())
    keep = field.distance(scene.root, p) > 0.01
    p = p[keep]
    n = np.tile([0.0, 1.0, 0.0], (len(p), 1))
    L = rng.normal(size=(len(p), 3))
    L /= np.linalg.norm(L, axis=1, keepdims=True)
    args = (field, scene.root, p, n, np.ones(len(p)), L, np.full(len(p), 100.0), 1, 1e-4, 8.0)
    from sdflang.shading import escaped

    assert escaped(p + 3 * L, L, esc).mean() > 0.2  # the exit is taken by many of these rays
    np.testing.assert_array_equal(trace.visibility(*args), trace.visibility(*args, esc))
    # a ray that starts out of reach (above the boxes, towards the sky) evaluates nothing:
    # the exit is tested before the first step too (both back ends)
    up = np.abs(L) * (0, 1, 0) + L * (1, 0, 1)
    up[:, 1] = np.maximum(up[:, 1], 0.3)
    up /= np.linalg.norm(up, axis=1, keepdims=True)
    top = p * (1, 0, 1) + (0, 0.96, 0)
    counted = []

    class Counting(trace.Field):
        def distance(self, root, q):
            counted.append(len(q))
            return super().distance(root, q)

    vis = trace.visibility(Counting(scene.param_values()), scene.root, top, n, np.ones(len(p)),
                           up, np.full(len(p), 100.0), 1, 1e-4, 8.0, esc)
    assert np.all(vis == 1.0) and sum(counted) == 0
    # a shape without a box at the top level (a slanted moved plane) turns the early exit off
    assert shadow_escape(sdflang.load("translate(0, 1, 0) plane((1, 1, 0), 0); sphere(1);")) is None
    # an axis-aligned one is a half-space box
    esc = shadow_escape(sdflang.load("translate(0, 1, 0) plane((0, 1, 0), 0); sphere(1);"))
    assert esc.hi == (np.inf, 1.0, np.inf) and esc.lo == (-np.inf,) * 3


SOFT_SCENES = [
    # exact shapes only
    "plane((0, 1, 0), 0); translate(0, 1, 0) sphere(1); translate(2.5, 0.5, 0) box((1, 1, 1));",
    # shapes whose distance is only a bound, each put behind its box at the top level
    "plane((0, 1, 0), -1); smooth_union(0.4) { sphere(1); translate(1.2, 0, 0) sphere(0.6); }"
    " color(1, 0, 0) intersection { translate(-2, 0, 0) box((1, 1, 1)); sphere(2.3); }",
]


@pytest.mark.parametrize("src", SOFT_SCENES + ["showcase"], ids=["exact", "bounds", "showcase"])
def test_soft_shadow_rays_stop_where_no_step_can_darken_them(src):
    from sdflang.shading import settled, shadow_escape

    scene = sdflang.load(ROOT / "examples" / "showcase.sdf") if src == "showcase" else sdflang.load(src)
    esc = shadow_escape(scene)
    assert esc is not None and esc.above
    rng = np.random.default_rng(5)
    field = trace.Field(scene.param_values(), tracing=True)  # what the tracer marches
    p = rng.uniform(-3, 3, (4000, 3)) * (1, 0.5, 1)
    p = p[field.distance(scene.root, p) > 0.01]
    n = np.tile([0.0, 1.0, 0.0], (len(p), 1))
    L = rng.normal(size=(len(p), 3)) + (0, 1.5, 0)
    L /= np.linalg.norm(L, axis=1, keepdims=True)
    calls = []
    distance = field.distance
    field.distance = lambda node, q, *rest: calls.append(len(q)) or distance(node, q, *rest)
    args = (field, scene.root, p, n, np.ones(len(p)), L, np.full(len(p), 100.0), 2, 1e-4, 8.0)
    plain = trace.visibility(*args)
    marched, calls[:] = sum(calls), []
    early = trace.visibility(*args, esc)
    np.testing.assert_allclose(early, plain, rtol=0, atol=1e-12)
    assert sum(calls) < 0.6 * marched  # the exit is taken, and early
    # a point light 100 away: the term at the light is a later term as well
    np.testing.assert_allclose(trace.visibility(*args, esc, point=True),
                               trace.visibility(*args, point=True), rtol=0, atol=1e-12)
    assert 0.05 < (plain < 1).mean() < 0.95  # penumbrae and shadows are among the rays
    # the exit needs the slope to clear both the visibility and the hit threshold
    q = p + 5 * L
    assert not settled(q, L, np.full(len(q), 5.0), np.ones(len(q)), 1e-4, 1e-9, esc).any()


def test_soft_shadow_exit_needs_every_top_level_shape_at_least_its_box_distance():
    from sdflang import bvh
    from sdflang.bounds import info
    from sdflang.ir import bare
    from sdflang.shading import shadow_escape

    scene = sdflang.load(ROOT / "examples" / "showcase.sdf")
    kids = scene.root.children
    for k in kids:
        assert info(k).exact or bare(k).op == "bound" or info(k).box is None, k.op
    assert any(k.op == "bound" and not info(k.children[0]).exact for k in kids)
    # an infinite repetition of a bound has no finite box to stand behind: no soft exit
    src = "plane((0, 1, 0), -1); repeat((3, 0, 3)) smooth_union(0.3) { sphere(1); translate(1, 0, 0) sphere(0.5); }"
    esc = shadow_escape(sdflang.load(src))
    assert esc is not None and not esc.above
    assert bvh.group(None, None) is None


def test_kernel_soft_shadow_exit_keeps_the_image(device, monkeypatch):
    from sdflang import shading

    scene = sdflang.load(ROOT / "examples" / "showcase.sdf")
    on = render(scene, width=160, height=90, aa=1, engine="compiled").rgba
    monkeypatch.setattr(shading, "SOFT_EXIT", False)
    off = render(scene, width=160, height=90, aa=1, engine="compiled").rgba
    assert np.abs(on - off).max() < 1e-4


FLOOR_SCENES = ["lights", "showcase", "primitives"]


@pytest.mark.parametrize("name", FLOOR_SCENES)
def test_shadow_rays_take_the_floors_steps_in_one_go_with_the_same_visibility(name, monkeypatch):
    # the oracle: the same visibility with fewer evaluations (shading.floor_steps)
    from sdflang import shading
    from sdflang.deep import run_deep

    scene = sdflang.load(ROOT / "examples" / f"{name}.sdf")
    assert shading.floor_steps_apply(shading.shadow_escape(scene))
    calls = []
    real = trace.Field.distance

    def counting(self, node, p, *rest):
        if node is scene.root:
            calls.append(len(p))
        return real(self, node, p, *rest)

    monkeypatch.setattr(trace.Field, "distance", counting)
    st = scene.settings.render
    images = []
    for on in (True, False):
        monkeypatch.setattr(shading, "FLOOR_STEPS", on)
        calls.clear()
        images.append(run_deep(trace.render, scene, 96, 54, scene.param_values(), st)[0])
        images.append(sum(calls))
    (with_, n_with, without, n_without) = images
    assert np.abs(with_ - without).max() < 1e-9
    assert n_with < 0.97 * n_without


@pytest.mark.parametrize("engine", ["compiled", "tape"])
def test_kernel_floor_steps_keep_the_image(device, monkeypatch, engine):
    from sdflang import shading

    for name in ("lights", "showcase"):
        scene = sdflang.load(ROOT / "examples" / f"{name}.sdf")
        on = render(scene, width=160, height=90, aa=1, engine=engine).rgba
        monkeypatch.setattr(shading, "FLOOR_STEPS", False)
        off = render(scene, width=160, height=90, aa=1, engine=engine).rgba
        monkeypatch.setattr(shading, "FLOOR_STEPS", True)
        assert np.abs(on - off).max() < 1e-5


def test_the_first_launch_is_a_thin_band_and_the_tiles_make_the_frame(device, monkeypatch):
    # 1280 x 720: a first band of 36 rows (about FIRST_TILE_PIXELS), then 390-row tiles
    scene = sdflang.load(ROOT / "examples" / "primitives.sdf")
    st = scene.settings.render
    params = scene.param_values()
    calls = []
    banded = runtime.render(scene, 1280, 720, params, st, progress=lambda d, t: calls.append((d, t)),
                            aov=False, engine="compiled").rgba
    # (pixels done, pixels): whole rows of work-items of TY * PACKETS rows each
    _, ty, packets = runtime.PACKET_SHAPES[device.lanes]
    assert len(calls) == 3 and calls[-1] == (1280 * 720, 1280 * 720)
    assert 0 <= calls[0][0] - runtime.FIRST_TILE_PIXELS < 1280 * ty * packets
    monkeypatch.setattr(runtime, "FIRST_TILE_PIXELS", runtime.TILE_PIXELS)
    calls.clear()
    whole = runtime.render(scene, 1280, 720, params, st, progress=lambda d, t: calls.append((d, t)),
                           aov=False, engine="compiled").rgba
    assert len(calls) == 2 and calls[-1] == (1280 * 720, 1280 * 720)
    np.testing.assert_array_equal(banded, whole)


ROW_OF_BOXES = ("camera(eye = (0, 3, -6), target = (0, 0, 0)); plane((0, 1, 0), -1);"
                " for i in range(3) translate((i * 2.5 - 2.5, -0.5, 0)) box(1);")
RAY_LIMIT_SCENES = [
    "showcase", "blend", "primitives",
    # the eye a hair above the floor, rays grazing it: the plane's own reach decides
    "camera(eye = (0, -0.99995, -6), target = (0, -0.99995, 0)); plane((0, 1, 0), -1);"
    " translate(0, 0, 3) sphere(1);",
    # a slanted plane and a box seen edge-on
    "camera(eye = (4, 1, -5), target = (0, 0, 0)); plane(normalize((0.2, 1, 0.1)), -1);"
    " box((2, 0.01, 2));",
    # no floor: a thin far wall is the box's far face, hit just before the rays leave the box
    "camera(eye = (0, 0, -6), target = (0, 0, 0)); sphere(1); translate(0, 0, 6) box((8, 8, 0.1));",
    # a row of boxes whose tops are the top face of the box of them all (rays start just above)
    ROW_OF_BOXES,
]


@pytest.mark.parametrize("src", RAY_LIMIT_SCENES, ids=lambda s: s if len(s) < 12 else s[:30])
def test_primary_rays_march_only_their_spans(src):
    from sdflang.ir import bare
    from sdflang.shading import ray_spans, shadow_escape

    scene = sdflang.load(ROOT / "examples" / f"{src}.sdf") if len(src) < 12 else sdflang.load(src)
    esc = shadow_escape(scene)
    assert esc is not None and esc.above
    eye, dirs = trace.primary_rays(scene.settings, scene.param_values(), 160, 90)
    field = trace.Field(scene.param_values(), tracing=True)
    st = scene.settings.render
    eps, tmax, max_steps = st.epsilon, st.max_distance, st.max_steps
    args = (field, scene.root, eye, dirs, max_steps, eps, tmax)
    spans = ray_spans(eye, dirs, esc, eps, tmax)
    t0, hit0, steps0 = trace.march(*args)
    t1, hit1, steps1 = trace.march(*args, spans=spans)
    if "-0.99995" in src:  # the eye is within the hit threshold of the floor: every ray marches
        assert np.all(spans.start == 0) and np.all(spans.limit == tmax)
        assert np.all(spans.land == np.inf)
        np.testing.assert_array_equal(t1, t0)
        return
    # no hit is lost; a hit is gained only where marching from t = 0 ran out of steps or
    # stepped past max_distance
    assert np.all(hit1[hit0])
    gained = hit1 & ~hit0
    assert np.all((steps0[gained] == max_steps) | (t0[gained] >= tmax))
    assert steps1.sum() < 0.7 * steps0.sum()
    # every hit is one by the contract's rule (a landed ray is where a plane's height meets
    # the threshold), and where both hit, the same surface
    p1 = eye + dirs[hit1] * t1[hit1, None]
    d1 = field.distance(scene.root, p1)
    assert np.all(d1 <= eps * np.maximum(t1[hit1], 1.0) * (1 + 1e-9))
    both = hit0 & hit1
    assert np.all(np.abs(t1[both] - t0[both]) < 0.01 * t0[both])
    # the claim itself: outside the spans no point is within the hit threshold of anything
    # (of a shape that is not a top-level plane, or of a plane before the landing point)
    kids = bare(scene.root).children if bare(scene.root).op == "union" else (scene.root,)
    solids = [k for k in kids if bare(k).op != "plane"]
    u = np.linspace(0.0, 1.0, 41)
    ahead = np.minimum(spans.land, tmax)  # the landing point, where there is one
    marched = spans.land > spans.start
    for lo, hi in ((np.zeros(len(dirs)), np.minimum(spans.start, ahead)),
                   (np.where(marched, spans.limit, tmax), ahead)):
        free = hi > lo
        assert free.sum() > 20
        ts = lo[free, None] + (hi - lo)[free, None] * u[None, :]
        pts = (eye + dirs[free, None, :] * ts[..., None]).reshape(-1, 3)
        d = np.min([field.distance(k, pts) for k in solids], axis=0).reshape(ts.shape)
        assert np.all(d >= eps * np.maximum(ts, 1.0))
        for nrm, o in esc.planes:
            h = (pts @ np.asarray(nrm) - o).reshape(ts.shape)
            assert np.all(h[:, :-1] >= eps * np.maximum(ts[:, :-1], 1.0))
    if src == ROW_OF_BOXES:
        # a ray meeting a face of the box at its entry starts within twice its hit threshold
        # of it, not m = eps*max_distance above it: it hits within three steps
        top = hit1 & (np.abs(eye[1] + dirs[:, 1] * t1) < 2 * eps * np.maximum(t1, 1.0))
        assert top.sum() > 200
        rise = (t1[top] - spans.start[top]) * -dirs[top, 1]
        assert np.all(rise <= 2.001 * eps * np.maximum(t1[top], 1.0))
        assert np.all(steps1[top] <= 3)
    if "8, 8, 0.1" in src:  # the kernel's spans (kernels/trace.cl, ray_span) keep the wall
        _compare_renders(scene, 64, 36)
        k = render(scene, width=64, height=36, aa=1, aov=True, engine="compiled")
        assert (k.rgba[..., 3] > 0.5).mean() > 0.3
