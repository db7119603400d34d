"""Rendering and evaluating a bake (sdflang/geometry/bakeview.py, opencl/grid.py,
kernels/grid.cl, cli_bake.py): the grid program's values against the Sampler, pictures from a
bake against the scene's, steps that never pass the surface, and the command line."""
import numpy as np
import pytest

import sdflang
from sdflang.geometry import sparse
from sdflang.geometry.bakeview import BakeScene, step_bound
from sdflang.geometry.lattice import BRICK
from sdflang.geometry.sampler import Sampler
from sdflang.render import render

from cli_helpers import cli

SCENE_3D = """
material(color = (0.9, 0.4, 0.2)) translate(-0.6, 0, 0) sphere(0.7);
translate(0.7, -0.1, 0.1) rotate(y = 30) box((0.9, 0.7, 0.8));
camera(eye = (0.4, 1.1, 2.9), target = (0, 0, 0), fov = 45);
render(shadows = hard, ao = false);
"""
SCENE_2D = """
material(color = (0.2, 0.6, 0.9)) translate((-0.5, 0.2)) circle(0.8);
translate((0.8, -0.3)) rect((0.9, 0.5));
"""
W, H = 64, 36


@pytest.fixture(scope="module")
def bake3(tmp_path_factory):
    scene = sdflang.load(SCENE_3D)
    grid = scene.bake(resolution=48, backend="python", colors=True)
    path = tmp_path_factory.mktemp("b3") / "b3.npz"
    grid.save(path)
    return scene, sdflang.load_bake(path), path


@pytest.fixture(scope="module")
def bake2(tmp_path_factory):
    scene = sdflang.load(SCENE_2D)
    grid = scene.bake(resolution=64, backend="python", colors=True)
    path = tmp_path_factory.mktemp("b2") / "b2.npz"
    grid.save(path)
    return scene, sdflang.load_bake(path), path


def _points(bake, n=4000, seed=0):
    """Points over the box and beyond it: near the surface, in dropped bricks, past the
    samples."""
    lo, hi = (np.array(x) for x in bake.box)
    rng = np.random.default_rng(seed)
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    return mid + rng.uniform(-1.3, 1.3, (n, bake.dim)) * half


def _float32_tol(p, bake):
    # float32: the point's coordinates relative to the origin, in cells, times the gradient
    return 2e-6 + 4e-7 * bake.grid.lipschitz * np.linalg.norm(p, axis=1)


@pytest.mark.parametrize("which", ["bake3", "bake2"])
def test_opencl_eval_equals_the_sampler(which, request, device):
    _, bake, _ = request.getfixturevalue(which)
    p = _points(bake)
    want = Sampler(bake.grid).distance(p)
    got = bake.eval(p, backend="opencl")
    assert got.dtype == np.float32
    assert np.all(np.abs(got - want) <= _float32_tol(p, bake))
    # the python back end is the Sampler itself
    assert np.array_equal(bake.eval(p), want)
    # and the colours: interpolated float16 samples, grey in dropped bricks
    cw = Sampler(bake.grid).color(p)
    assert np.abs(bake.color(p, backend="opencl") - cw).max() <= 1e-5
    assert np.abs(cw - 0.8).max() > 0.3  # the material's colour is there


def test_eval_keeps_the_leading_axes(bake3, device):
    _, bake, _ = bake3
    p = _points(bake, 24).reshape(2, 3, 4, 3)
    assert bake.eval(p).shape == (2, 3, 4)
    assert bake.color(p, backend="opencl").shape == (2, 3, 4, 3)


def _depths(r):
    return r.aov[..., 0]


@pytest.mark.parametrize("backend", ["python", "opencl"])
def test_depth_from_a_bake_matches_the_scene(bake3, backend, device):
    """At pixels where both hit, |t_bake - t_scene| <= h/2 for at least 98 % of them: the
    trilinear surface lies within a small fraction of a cell of the true one, and the pixels
    that may differ more are the silhouettes', where one ray grazes an edge that the other
    misses and lands on what is behind (a few pixels of a 64x36 image)."""
    scene, bake, _ = bake3
    h = bake.grid.lattice.h
    ts = _depths(render(scene, width=W, height=H, backend=backend, aov=True))
    tb = _depths(bake.rendered(W, H, backend=backend, aov=True))
    hs, hb = np.isfinite(ts), np.isfinite(tb)
    both = hs & hb
    assert both.sum() > 0.15 * W * H  # some 500 pixels
    assert np.mean(hs != hb) < 0.02  # the silhouettes agree but for a few pixels
    d = np.abs(ts[both] - tb[both])
    assert np.mean(d <= h / 2) >= 0.98  # measured: 99.2 %, the rest silhouette pixels
    assert np.median(d) < h / 10  # measured: h/70


def test_python_and_opencl_renders_of_a_bake_agree(bake3, device):
    _, bake, _ = bake3
    rp = bake.rendered(W, H, backend="python", aov=True)
    rc = bake.rendered(W, H, backend="opencl", aov=True)
    tp, tc = _depths(rp), _depths(rc)
    assert np.array_equal(np.isfinite(tp), np.isfinite(tc))
    hit = np.isfinite(tp)
    assert np.abs(tp[hit] - tc[hit]).max() < 1e-3
    bad = np.abs(rp.rgba - rc.rgba).max(axis=-1) > 2e-3
    assert bad.mean() < 0.01  # (a shadow ray's fate may flip at a float32 step)


@pytest.mark.parametrize("backend", ["python", "opencl"])
def test_the_trace_never_passes_the_surface(bake3, backend, device):
    """Steps are lower bounds: at every hit the grid's value is near 0 (within the hit's
    threshold), and along every ray, up to its hit or its end, the value never changes sign
    (sampled a twentieth of a cell apart)."""
    from sdflang.oracle.trace import primary_rays

    _, bake, _ = bake3
    s = Sampler(bake.grid)
    h = bake.grid.lattice.h
    st = bake.settings.render
    t = _depths(bake.rendered(W, H, backend=backend, aov=True)).ravel()
    eye, dirs = primary_rays(bake.settings, {}, W, H)
    hit = np.isfinite(t)
    at = eye + dirs[hit] * t[hit, None]
    slack = st.epsilon * np.maximum(t[hit], 1) * bake.grid.lipschitz + 1e-5
    assert np.all(np.abs(s.distance(at)) <= slack)
    lo, hi = (np.array(x) for x in bake.box)
    far = np.max(np.linalg.norm(np.stack([lo, hi]) - eye, axis=1)) + h
    rays = np.nonzero(hit)[0][::3]
    for i in rays:
        ts = np.arange(0.0, min(t[i], far), h / 20)
        v = s.distance(eye + dirs[i] * ts[:, None])
        assert np.all(v[:-1] > 0), f"ray {i} crossed the surface before its hit"
    for i in np.nonzero(~hit)[0][::5]:  # a miss: nothing along the ray inside the box
        ts = np.arange(0.0, far, h / 4)
        assert np.all(s.distance(eye + dirs[i] * ts[:, None]) > 0)


def _zero_set(bake):
    """Points of the interpolant's zero set, found on a grid half a cell fine (where its sign
    changes), and that spacing."""
    s = Sampler(bake.grid)
    lo, hi = (np.array(x) for x in bake.box)
    d = bake.grid.lattice.h / 2
    axes = [np.arange(a, b, d) for a, b in zip(lo, hi)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1)
    v = s.distance(g.reshape(-1, 3)).reshape(g.shape[:-1])
    zero = []
    for a in range(3):
        lo_, hi_ = [slice(None)] * 3, [slice(None)] * 3
        lo_[a], hi_[a] = slice(0, -1), slice(1, None)
        change = np.sign(v[tuple(lo_)]) != np.sign(v[tuple(hi_)])
        zero.append(((g[tuple(lo_)] + g[tuple(hi_)]) / 2)[change])
    return np.concatenate(zero), d


def test_step_bound_is_a_lower_bound_of_the_distance(bake3):
    """The tracer's bound at points everywhere against the distance to the zero set of the
    interpolant."""
    _, bake, _ = bake3
    s = Sampler(bake.grid)
    zero, d = _zero_set(bake)
    p = _points(bake, 600, seed=3)
    bound = np.abs(step_bound(s, bake.grid.lipschitz, p))
    dist = np.array([np.sqrt(((zero - q) ** 2).sum(axis=1).min()) for q in p])
    assert np.all(bound <= dist + d)
    assert np.mean(bound > 0.5 * bake.grid.band * bake.grid.lattice.h) > 0.3  # not trivially 0


def test_the_far_bound_is_a_lower_bound_that_grows_smoothly(bake3):
    """The clearance's bound (opencl/grid.py, far_bounds) alone, at points inside the samples'
    hull: below the distance to the zero set; larger than the band's and the gaps' bounds far
    from the surface; continuous across the bricks' faces; and the step bound without
    clearances (a bake made before them) is no larger."""
    from sdflang.opencl.grid import far_bound, far_bounds

    scene, _, _ = bake3
    # a box with room around the shapes: far points
    bake = BakeScene(scene.bake(bounds=((-3, -2.5, -2.5), (3, 2.5, 2.5)), resolution=48,
                                backend="python"))
    grid, lat = bake.grid, bake.grid.lattice
    assert grid.clearance is not None and grid.clearance.shape == tuple(n + 1 for n in lat.bricks)
    s = Sampler(grid)
    zero, d = _zero_set(bake)
    top = np.asarray(lat.origin) + (np.asarray(lat.samples) - 1) * lat.h
    p = np.random.default_rng(7).uniform(lat.origin, top, (600, 3))
    table = far_bounds(grid)
    far = far_bound(grid, table, p)
    dist = np.array([np.sqrt(((zero - q) ** 2).sum(axis=1).min()) for q in p])
    assert np.all(far <= dist + d)
    with_far = np.abs(step_bound(s, grid.lipschitz, p))
    import dataclasses

    old = Sampler(dataclasses.replace(grid, clearance=None))
    without = np.abs(step_bound(old, grid.lipschitz, p))
    assert np.all(without <= with_far)
    assert np.mean(with_far > without + lat.h) > 0.3  # it is what bounds most far points
    # continuous across a brick's face: either side of x = a face, the same bound
    face = np.asarray(lat.origin)[0] + BRICK * lat.h * 2
    q = p[:50].copy()
    q[:, 0] = face
    eps = np.array([1e-9, 0, 0])
    assert np.allclose(far_bound(grid, table, q - eps), far_bound(grid, table, q + eps),
                       atol=1e-6)


def test_2d_bake_renders_flat_like_its_scene(bake2, device):
    scene, bake, _ = bake2
    for backend in ("python", "opencl"):
        rs = render(scene, width=W, height=H, backend=backend, aov=True)
        rb = bake.rendered(W, H, backend=backend, aov=True)
        # the window is framed on the grid's inside, within a cell of the shapes' box
        agree = np.isfinite(_depths(rs)) == np.isfinite(_depths(rb))
        assert agree.mean() > 0.98


@pytest.mark.parametrize("which", ["bake3", "bake2"])
def test_a_bake_is_coloured_inside_like_its_scene(which, request, device):
    """Inside the shapes, past the band (where the bricks were dropped), the bake's colour
    is the scene's (sparse.py's inside_colors), not grey, on both back ends."""
    scene, bake, _ = request.getfixturevalue(which)
    p = _points(bake, 20000, seed=5)
    deep = scene.eval(p) < -bake.grid.band * bake.grid.lattice.h
    assert deep.sum() > 50
    want = scene.color(p[deep])
    for backend in ("python", "opencl"):
        got = bake.color(p[deep], backend=backend)
        close = np.all(np.abs(got - want) <= 0.02, axis=1)
        assert close.mean() > 0.95, backend  # all but where a material's edge is inside


def test_settings_come_from_the_meta(bake3, tmp_path):
    scene, bake, _ = bake3
    assert bake.settings.camera["eye"] == (0.4, 1.1, 2.9)
    assert bake.settings.render.shadows == "hard" and not bake.settings.render.ao
    grid = bake.grid
    bare = sparse.SparseGrid(grid.lattice, grid.band, grid.coords, grid.values, grid.sides,
                             grid.lipschitz, None, {})
    plain = BakeScene(bare)
    assert plain.settings.camera == sdflang.load("sphere(1);").settings.camera
    assert plain.settings.render.shadows == sdflang.load("sphere(1);").settings.render.shadows
    assert np.all(plain.color(_points(plain, 10)) == 0.8)
    with pytest.raises(sdflang.SdfError, match="fixed when it was baked"):
        bake.eval(np.zeros((1, 3)), params={"r": 1})


def test_cli_renders_and_evaluates_a_bake(bake3, tmp_path, capsys, device):
    _, bake, path = bake3
    out = tmp_path / "b.exr"
    rc, _, err = cli(capsys, "render", path, "-o", out, "--width", 32, "--height", 18,
                     "--aov", "depth")
    assert rc == 0, err
    assert out.exists() and "grid program" in err
    rc, _, err = cli(capsys, "render", path, "-o", tmp_path / "n.png", "--width", 16,
                     "--backend", "python", "--view", "normals", "--aa", 2)
    assert rc == 0, err
    pts = _points(bake, 20)
    np.save(tmp_path / "p.npy", pts)
    rc, out_text, err = cli(capsys, "eval", path, "--points", tmp_path / "p.npy")
    assert rc == 0, err
    assert np.allclose(np.loadtxt(out_text.splitlines()), Sampler(bake.grid).distance(pts),
                       rtol=0, atol=1e-15)
    rc, _, err = cli(capsys, "eval", path, "--points", tmp_path / "p.npy", "--backend", "opencl",
                     "--color", "-o", tmp_path / "c.npy")
    assert rc == 0, err
    assert np.load(tmp_path / "c.npy").shape == (20, 3)


def test_cli_refuses_what_a_bake_cannot_do(bake3, tmp_path, capsys):
    _, _, path = bake3
    np.save(tmp_path / "p.npy", np.zeros((2, 3)))
    rc, _, err = cli(capsys, "render", path, "-o", tmp_path / "x.png", "--set", "r=1")
    assert rc == 2 and "error[E030]" in err and "fixed when it was baked" in err
    rc, _, err = cli(capsys, "eval", path, "--points", tmp_path / "p.npy", "--set", "r=1")
    assert rc == 2 and "fixed when it was baked" in err
    rc, _, err = cli(capsys, "render", path, "-o", tmp_path / "x.png", "--engine", "tape")
    assert rc == 2 and "grid program" in err
    assert not (tmp_path / "x.png").exists()
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(path.read_bytes()[:3000])
    for args in (("render", damaged, "-o", tmp_path / "d.png"),
                 ("eval", damaged, "--points", tmp_path / "p.npy")):
        rc, _, err = cli(capsys, *args)
        assert rc == 1 and "error[E002]" in err and "is not a bake sdflang can read" in err
    assert not (tmp_path / "d.png").exists()
    nvdb = tmp_path / "b.nvdb"
    nvdb.write_bytes(b"NanoVDB0")
    rc, _, err = cli(capsys, "render", nvdb, "-o", tmp_path / "v.png")
    assert rc == 2 and "does not read them back" in err and ".npz" in err
    rc, _, err = cli(capsys, "eval", nvdb, "--points", tmp_path / "p.npy")
    assert rc == 2 and "does not read them back" in err


def test_one_grid_program_per_dimension_serves_every_bake(bake3, bake2, tmp_path, device):
    from sdflang.opencl.grid import GridProgram, grid_program
    from sdflang.opencl.program import source_of

    _, b3, _ = bake3
    _, b2, _ = bake2
    other = BakeScene(sdflang.load("sphere(0.5);").bake(resolution=16, backend="python"))
    assert source_of(b3, "grid") == source_of(other, "grid") == grid_program(3)
    assert grid_program(2) != grid_program(3)
    assert "#define SCENE_2D 1" in grid_program(2)[0]
    for bake in (b3, b2):  # the background build's warm-up: every kernel launched once
        GridProgram(bake).warm()
    # the field's brick kernel on the grid gives the kept bricks' samples back (but on and
    # past the last sample along an axis, where the field is the background plus the
    # distance beyond, and the hull's side is a matter of rounding)
    g = b3.grid
    got = b3.field("opencl").lattice(g.lattice.brick_origins(g.coords), g.lattice.h, 8)
    index = g.coords[:, None, None, None, :] * 8 + np.stack(
        np.meshgrid(*[np.arange(8)] * 3, indexing="ij"), -1)[None]
    inner = np.all(index < np.array(g.lattice.samples) - 1, axis=-1)
    assert inner.mean() > 0.75
    assert np.abs(got - g.values)[inner].max() <= 1e-5


@pytest.mark.parametrize("damage, why", [
    (lambda m: m["camera"].update(fov=0), "gives no view"),
    (lambda m: m["camera"].update(fov=180), "gives no view"),
    (lambda m: m["camera"].update(up=[0.4, 1.1, 2.9]), "gives no view"),  # along the view
    (lambda m: m.update(lights=[{"kind": "directional", "vector": [0, 0, 0],
                                 "color": [1, 1, 1], "intensity": 1}]), "without a direction"),
    (lambda m: m.update(lights=m["lights"] * 9), "more than 8 lights"),
])
def test_a_bakes_meta_is_held_to_the_languages_camera_and_lights(bake3, damage, why):
    """What a scene may not say (a NaN camera or light), its bake's meta may not either."""
    from sdflang.geometry.bakeview import settings_from_meta

    meta = {**bake3[1].grid.meta}
    meta["camera"] = dict(meta["camera"])
    damage(meta)
    with pytest.raises(sdflang.SdfError, match=why):
        settings_from_meta(meta, 3, "b.npz")
