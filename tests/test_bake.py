"""Bakes: the narrow-band sparse grid (geometry/bake.py), its file (geometry/sparse.py),
Scene.bake and `sdflang bake` (docs/geometry.md, "Bakes" and "The bake file")."""
from __future__ import annotations

import json
import os
import zipfile

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang.field import PythonField, field_of, lattice_points
from sdflang.geometry import sparse
from sdflang.geometry.bake import bake
from sdflang.geometry.job import job_lattice
from sdflang.geometry.lattice import BRICK, descend
from cli_helpers import cli

SHAPES = """
let red = material(color = (0.9, 0.1, 0.1));
let blue = material(color = (0.1, 0.2, 0.9));
red { translate(-0.8, 0, 0.2) sphere(0.6); }
blue { translate(0.6, -0.1, 0) box(0.9); }
translate(0.3, 0.5, -0.4) torus(0.5, 0.15);
"""
BOX3 = ((-1.6, -1.2, -1.2), (1.6, 1.2, 1.2))
CIRCLE = "circle(0.7); translate(0.5, 0.2) rect((0.6, 0.4));"


def scene(text=SHAPES):
    return sdflang.load(text)


def oracle(text=SHAPES):
    s = scene(text)
    return s, PythonField(s, s.param_values())


def lat_of(s, box=BOX3, resolution=40):
    return job_lattice(s, box, resolution=resolution)


def every_brick(lat) -> np.ndarray:
    return np.stack(np.meshgrid(*[np.arange(n) for n in lat.bricks], indexing="ij"),
                    -1).reshape(-1, lat.dim).astype(np.int32)


def dense(field, lat) -> np.ndarray:
    """The field on every brick's own samples, as one array over bricks*8 samples an axis."""
    coords = every_brick(lat)
    v = field.lattice(lat.brick_origins(coords), lat.h, BRICK)
    return assemble(lat, coords, v, np.nan)


def assemble(lat, coords, blocks, fill) -> np.ndarray:
    out = np.full(tuple(BRICK * n for n in lat.bricks), fill, dtype=np.float64)
    for c, b in zip(coords, blocks):
        out[tuple(slice(BRICK * a, BRICK * (a + 1)) for a in c)] = b
    return out


def expanded(grid) -> np.ndarray:
    """The grid as a dense array: kept bricks' values, every other sample side*band*h."""
    lat = grid.lattice
    limit = np.float32(grid.band * lat.h)
    out = np.repeat(grid.sides.astype(np.float32) * limit, BRICK, axis=0)
    for a in range(1, lat.dim):
        out = np.repeat(out, BRICK, axis=a)
    for c, b in zip(grid.coords, grid.values):
        out[tuple(slice(BRICK * a, BRICK * (a + 1)) for a in c)] = b
    return out


# ------------------------------------------------------------------ what is kept
@pytest.mark.parametrize("text,box,band", [(SHAPES, BOX3, 3.0), (SHAPES, BOX3, 1.5),
                                           (CIRCLE, ((-1.2, -1.0), (1.4, 1.0)), 3.0)])
def test_sparse_equals_dense_on_the_band_exactly(text, box, band):
    s, f = oracle(text)
    lat = lat_of(s, box, 40 if s.dim == 3 else 150)
    grid = bake(f, lat, band)
    limit = band * lat.h
    full = dense(PythonField(s, s.param_values()), lat)
    assert np.array_equal(expanded(grid), np.clip(full, -limit, limit).astype(np.float32))
    # and the band is all there: every sample within it is in a kept brick
    kept = np.repeat(grid.sides == 0, BRICK, axis=0)
    for a in range(1, lat.dim):
        kept = np.repeat(kept, BRICK, axis=a)
    assert np.all(kept[np.abs(full) <= limit])
    assert 0 < len(grid.coords) < np.prod(lat.bricks)


def test_dropped_bricks_are_outside_the_band():
    s, f = oracle()
    lat = lat_of(s, resolution=48)
    band = 2.0
    grid = bake(f, lat, band)
    limit = band * lat.h
    full = dense(PythonField(s, s.param_values()), lat)
    side = np.repeat(grid.sides, BRICK, axis=0)
    for a in range(1, lat.dim):
        side = np.repeat(side, BRICK, axis=a)
    dropped = side != 0
    assert dropped.any()
    # every sample of a dropped brick is farther than the band, on the brick's side
    assert np.all(np.abs(full[dropped]) > limit)
    assert np.all(np.sign(full[dropped]) == side[dropped])
    # the bricks the descent dropped are empty everywhere, not only at their samples
    kept_by_descent, _ = descend(f, lat, band, signs=True)
    by_descent = np.ones(lat.bricks, bool)
    by_descent[tuple(kept_by_descent.T)] = False
    coords = np.argwhere(by_descent)
    rng = np.random.default_rng(1)
    p = (lat.brick_origins(coords)[:, None, :]
         + rng.random((len(coords), 64, 3)) * BRICK * lat.h).reshape(-1, 3)
    d = f.distance(p).reshape(len(coords), 64)
    assert np.all(np.abs(d) > limit)
    assert np.all(np.sign(d) == grid.sides[tuple(coords.T)][:, None])


def test_opencl_bricks_equal_oracle_bricks(device):
    s, f = oracle()
    lat = lat_of(s, resolution=40)
    ocl = field_of(s, backend="opencl")
    g32, g64 = bake(ocl, lat, 3.0), bake(f, lat, 3.0)
    assert g32.values.dtype == np.float32 and len(g32.coords)
    # the same bricks but where a sample sits on the band's edge within float32's error
    a, b = {tuple(c) for c in g32.coords}, {tuple(c) for c in g64.coords}
    assert len(a ^ b) <= 0.02 * len(b)
    limit = 3.0 * lat.h
    exact = np.clip(f.lattice(lat.brick_origins(g32.coords), lat.h, BRICK), -limit, limit)
    p = lattice_points(lat.brick_origins(g32.coords), lat.h, BRICK)
    scale = 1e-5 * (1 + np.abs(p).max(axis=1)).reshape(exact.shape)
    assert np.all(np.abs(g32.values - exact) <= scale)
    assert np.array_equal(np.abs(g32.sides), np.abs(g64.sides)) or len(a ^ b)


def test_memory_follows_the_area():
    s, f = oracle("sphere(1);")
    box = ((-1.3,) * 3, (1.3,) * 3)
    small = bake(f, job_lattice(s, box, resolution=64), 3.0)
    large = bake(f, job_lattice(s, box, resolution=128), 3.0)
    ratio = large.nbytes / small.nbytes
    assert 3.0 < ratio < 5.0, ratio
    # and the grid is a small part of the dense lattice's samples
    assert large.values.size < 0.25 * np.prod(large.lattice.samples)


def trilinear(grid, full, p):
    """The interpolant of the expanded grid `full` and its gradient at points p (N, 3)."""
    lat = grid.lattice
    u = (p - np.asarray(lat.origin)) / lat.h
    i = np.floor(u).astype(int)
    t = u - i
    v = np.zeros(len(p))
    g = np.zeros((len(p), 3))
    for corner in np.ndindex(2, 2, 2):
        c = np.array(corner)
        w = np.where(c, t, 1 - t)
        val = full[tuple((i + c).T)]
        v += np.prod(w, axis=1) * val
        for a in range(3):
            dw = np.prod(np.delete(w, a, axis=1), axis=1) * (1 if c[a] else -1) / lat.h
            g[:, a] += dw * val
    return v, g


def test_the_lipschitz_bound_holds():
    s, f = oracle()
    lat = lat_of(s, resolution=40)
    grid = bake(f, lat, 3.0)
    full = expanded(grid)
    rng = np.random.default_rng(2)
    n = np.array(full.shape) - 1  # cells of the grid
    p = np.asarray(lat.origin) + rng.random((200_000, 3)) * n * lat.h
    _, g = trilinear(grid, full, p)
    norms = np.linalg.norm(g, axis=1)
    assert norms.max() <= grid.lipschitz * (1 + 1e-9)
    assert norms.max() > 0.7 * grid.lipschitz  # and a bound that means something
    # finite differences of the interpolant agree
    e = 1e-4 * lat.h
    for a in range(3):
        step = np.zeros(3)
        step[a] = e
        q = p[:1000]
        inside = np.all((q + step - np.asarray(lat.origin)) / lat.h < n, axis=1)
        q = q[inside]
        fd = (trilinear(grid, full, q + step)[0] - trilinear(grid, full, q)[0]) / e
        assert np.all(np.abs(fd) <= grid.lipschitz * (1 + 1e-6))


def test_lipschitz_counts_the_cells_next_to_kept_bricks():
    """A kept brick's lower neighbour, dropped, has cells reaching the kept samples: they
    count (a surface just above a brick boundary)."""
    s = scene("translate(0, 0, 0) box((2, 2, 0.2));")
    f = PythonField(s, s.param_values())
    lat = job_lattice(s, ((-1.5,) * 3, (1.5,) * 3), resolution=48)
    grid = bake(f, lat, 1.0)
    full = expanded(grid)
    steps = [np.abs(np.diff(full, axis=a)).max() / lat.h for a in range(3)]
    assert max(steps) <= grid.lipschitz


def test_colors_are_the_materials_at_the_samples():
    s, f = oracle()
    lat = lat_of(s, resolution=24)
    grid = bake(f, lat, 2.0, colors=True)
    assert grid.colors.dtype == np.float16
    assert grid.colors.shape == grid.values.shape + (3,)
    p = lattice_points(lat.brick_origins(grid.coords), lat.h, BRICK)
    want = s.color(p).reshape(grid.colors.shape)
    assert np.allclose(grid.colors, want, atol=1e-3)
    assert bake(f, lat, 2.0).colors is None


TWO_COLOURS_2D = """
material(color = (0.9, 0.1, 0.1)) translate((-0.5, 0)) circle(0.6);
material(color = (0.1, 0.2, 0.9)) translate((0.6, 0.1)) rect((0.5, 0.6));
"""


@pytest.mark.parametrize("text,box,resolution", [
    (SHAPES, BOX3, 96), (TWO_COLOURS_2D, ((-1.2, -0.8), (1.2, 0.8)), 160)])
def test_inside_colors_are_the_materials_at_the_brick_centres(text, box, resolution):
    s, f = oracle(text)
    lat = lat_of(s, box, resolution)
    grid = bake(f, lat, 2.0, colors=True)
    ic = grid.inside_colors
    assert ic.dtype == np.float16 and ic.shape == tuple(lat.bricks) + (3,)
    inner = np.argwhere(grid.sides < 0)
    assert len(inner) >= 2  # the test sees bricks dropped inside
    centres = lat.brick_origins(inner) + lat.h * (BRICK - 1) / 2
    assert np.all(s.eval(centres) < -grid.band * lat.h)
    assert np.allclose(ic[tuple(inner.T)], s.color(centres), atol=1e-3)
    # both materials are inside somewhere, and nothing but them
    seen = {tuple(np.round(c, 1)) for c in ic[tuple(inner.T)].astype(float)}
    assert len(seen) == 2 and seen <= {(0.9, 0.1, 0.1), (0.1, 0.2, 0.9)}
    assert np.all(ic[grid.sides >= 0] == 0)
    assert bake(f, lat, 2.0).inside_colors is None


def test_clearance_is_the_distance_at_the_brick_corners_rounded_down():
    s, f = oracle()
    lat = lat_of(s, resolution=24)
    grid = bake(f, lat, 2.0)
    c = grid.clearance
    assert c.dtype == np.float16 and c.shape == tuple(n + 1 for n in lat.bricks)
    corners = np.stack(np.meshgrid(*[np.arange(n) for n in c.shape], indexing="ij"), -1)
    want = np.abs(s.eval(lat.brick_origins(corners.reshape(-1, 3)))) / f.lipschitz
    got = c.reshape(-1).astype(np.float64)
    assert np.all(got <= want) and np.allclose(got, want, rtol=1e-3, atol=0)


def test_a_2d_bake():
    s, f = oracle(CIRCLE)
    grid = bake(f, job_lattice(s, ((-1.2, -1.0), (1.4, 1.0)), resolution=200), 2.0)
    assert grid.dim == 2 and grid.values.shape[1:] == (BRICK, BRICK)
    assert len(grid.coords)


# ------------------------------------------------------------------ Scene.bake
def test_scene_bake_fills_meta_with_the_resolved_settings():
    s = scene("""
param r = 0.5 in 0.2..1;
camera(eye = (0, 1, -4 - r), target = (0, 0, 0), fov = 40);
light(direction = (-1, -1, 0.5), intensity = 0.8 + r);
background(top = (0.1, 0.2, 0.3), bottom = (0.4, 0.5, 0.6));
render(width = 320, height = 200, shadows = soft);
sphere(r);
""")
    grid = s.bake(resolution=24, params={"r": 0.75}, backend="python",
                  bounds=((-1.2,) * 3, (1.2,) * 3))
    m = grid.meta
    assert m["params"] == {"r": [0.75]}
    assert m["camera"] == {"eye": [0.0, 1.0, -4.75], "target": [0.0, 0.0, 0.0],
                           "up": [0.0, 1.0, 0.0], "fov": 40.0}
    assert m["lights"] == [{"kind": "directional", "vector": [-1.0, -1.0, 0.5],
                            "color": [1.0, 1.0, 1.0], "intensity": 1.55}]
    assert m["background"] == {"top": [0.1, 0.2, 0.3], "bottom": [0.4, 0.5, 0.6]}
    assert m["render"]["width"] == 320 and m["render"]["shadows"] == "soft"
    assert m["backend"] == "python" and m["scene"] == s.source.name
    assert len(m["source_sha256"]) == 64
    json.dumps(m)
    # the surface is the one of r = 0.75
    lat = grid.lattice
    p = lattice_points(lat.brick_origins(grid.coords), lat.h, BRICK)
    r = np.linalg.norm(p, axis=1)
    assert np.allclose(grid.values.ravel(), np.clip(r - 0.75, -3 * lat.h, 3 * lat.h))


def test_scene_bake_refuses_bad_input():
    s = scene("sphere(1);")
    for band in (0, -1, float("nan"), 1000, True, "3"):
        with pytest.raises(dg.SdfError, match="band"):
            s.bake(resolution=16, band=band, backend="python")
    with pytest.raises(dg.SdfError, match="finite box"):
        scene("plane((0, 1, 0), 0);").bake(resolution=16, backend="python")
    with pytest.raises(dg.SdfError, match="resolution"):
        s.bake(resolution=0, backend="python")
    grid = scene("plane((0, 1, 0), 0);").bake(resolution=16, bounds=((-1,) * 3, (1,) * 3),
                                             backend="python")
    assert len(grid.coords)


FAR = ((999.99, -0.01, -0.01), (1000.01, 0.01, 0.01))


def test_a_cell_float32_cannot_resolve_is_refused():
    # cells of 2.6 float32 spacings: vertices a third of a cell off the surface
    with pytest.raises(dg.SdfError, match="finer than float32 resolves"):
        job_lattice(scene(), FAR, resolution=128)
    assert job_lattice(scene(), FAR, resolution=32).h >= 8 * np.spacing(np.float32(1000.01))
    # the float64 oracle's positions are float64: a bake or contours may go finer
    assert job_lattice(scene(), FAR, resolution=128, float32=False).h < 2e-4
    # a tiny cell, whose square underflows, is refused on every back end (it made a mesh of
    # 800,000 triangles all at 0)
    for float32 in (True, False):
        with pytest.raises(dg.SdfError, match="is below 1e-12"):
            job_lattice(scene(), ((0,) * 3, (1e-300,) * 3), resolution=8, float32=float32)


def test_a_python_bake_far_from_the_origin_keeps_float64_positions():
    s = sdflang.load("translate(1000, 0, 0) sphere(0.01);")
    grid = s.bake(bounds=FAR, resolution=128, backend="python")
    assert len(grid.coords)
    with pytest.raises(dg.SdfError, match="finer than float32"):
        s.mesh(bounds=FAR, resolution=128, backend="python")


# ------------------------------------------------------------------ the file
def test_the_file_round_trips(tmp_path):
    s = scene()
    grid = s.bake(resolution=24, bounds=BOX3, colors=True, backend="python")
    path = tmp_path / "g.npz"
    grid.save(path)
    back = sparse.load(path)
    assert back.lattice == grid.lattice
    assert back.band == grid.band and back.lipschitz == grid.lipschitz
    assert np.array_equal(back.coords, grid.coords)
    assert np.array_equal(back.values, grid.values)
    assert np.array_equal(back.sides, grid.sides)
    assert np.array_equal(back.colors, grid.colors)
    assert np.array_equal(back.inside_colors, grid.inside_colors)
    assert np.array_equal(back.clearance, grid.clearance)
    assert back.meta == grid.meta
    # a reader needs only numpy: the docs' snippet
    z = np.load(path)
    h, origin, coords, values = z["voxel"], z["origin"], z["coords"], z["values"]
    m, (i, j, k) = 5, (3, 4, 2)
    p = origin + h * (8 * coords[m] + (i, j, k))
    assert np.isclose(values[m, i, j, k], np.clip(s.eval(p), -3 * h, 3 * h), atol=1e-6)


def write_arrays(path, arrays):
    with open(path, "wb") as f:
        np.savez(f, **arrays)


def damaged(tmp_path, damage, colors=False):
    """The diagnostic of loading a small bake whose arrays `damage` changed."""
    grid = scene().bake(resolution=16, bounds=BOX3, backend="python", colors=colors)
    arrays = {k: np.array(v) for k, v in grid.arrays().items()}
    damage(arrays)
    path = tmp_path / "bad.npz"
    write_arrays(path, arrays)
    with pytest.raises(dg.SdfError) as e:
        sparse.load(path)
    return e.value.diagnostics[0]


@pytest.mark.parametrize("damage,why", [
    (lambda a: a.update(values=a["values"][:, :4]), "`values` has the shape"),
    (lambda a: a.update(coords=a["coords"][:, :2]), "`coords` has the shape"),
    (lambda a: a["coords"].__setitem__((0, 0), 10_000), "outside the lattice"),
    (lambda a: a["coords"].__setitem__((0, 1), -1), "outside the lattice"),
    (lambda a: a["values"].__setitem__((0, 1, 2, 3), np.nan), "not a number"),
    (lambda a: a.update(sides=a["sides"][:-1]), "`sides` has the shape"),
    (lambda a: a.pop("voxel"), "no `voxel`"),
    (lambda a: a.update(voxel=np.float64(np.nan)), "not a valid number"),
    (lambda a: a.update(format=np.array("something else")), "format"),
    (lambda a: a.update(meta=np.array("{not json")), "not JSON"),
    (lambda a: a.update(colors=a["values"][..., None]), "`colors` has the shape"),
    (lambda a: a["values"].__setitem__((0, 1, 2, 3), np.inf), "within the band"),
    (lambda a: a["values"].__setitem__((0, 1, 2, 3), 1e3), "within the band"),
    (lambda a: a.update(sides=a["sides"] + 5), "`sides`"),
    (lambda a: a.update(band=np.float64(1e300)), "not a valid number"),
    (lambda a: a.update(origin=a["origin"] + 100), "not those of its box and voxel"),
    (lambda a: a.update(voxel=a["voxel"] * 1e-9), "not those of its box and voxel"),
    (lambda a: a.update(colors=np.full(a["values"].shape + (3,), np.nan, np.float16)),
     "colour is not a finite"),
])
def test_load_refuses_a_damaged_file(tmp_path, damage, why):
    d = damaged(tmp_path, damage)
    assert d.code == "E002" and why in d.message and "bad.npz" in d.message


def test_load_never_trusts_a_smaller_lipschitz_than_the_values(tmp_path):
    grid = scene().bake(resolution=16, bounds=BOX3, backend="python")
    arrays = {k: np.array(v) for k, v in grid.arrays().items()}
    arrays["lipschitz"] = np.float64(1e-30)  # a renderer stepping by it would skip the surface
    write_arrays(tmp_path / "g.npz", arrays)
    assert sparse.load(tmp_path / "g.npz").lipschitz == grid.lipschitz


def test_load_refuses_a_zip_bomb_before_unpacking_it(tmp_path, monkeypatch):
    grid = scene().bake(resolution=16, bounds=BOX3, backend="python")
    arrays = {k: np.array(v) for k, v in grid.arrays().items()}
    arrays["values"] = np.zeros((1 << 14,) + (8, 8, 8), np.float32)  # 32 MiB, packed to ~32 KiB
    path = tmp_path / "bomb.npz"
    np.savez_compressed(path, **arrays)
    assert path.stat().st_size < (1 << 20)
    monkeypatch.setattr(sparse, "MAX_UNPACKED_BYTES", 1 << 24)
    unpacked = []
    monkeypatch.setattr(np, "load", lambda *a, **k: unpacked.append(1))
    with pytest.raises(dg.SdfError, match="unpacked"):
        sparse.load(path)
    assert not unpacked

@pytest.mark.parametrize("damage,why", [
    (lambda a: a.update(inside_colors=a["inside_colors"][:-1]), "`inside_colors` has the shape"),
    (lambda a: a["inside_colors"].__setitem__((0, 0, 0, 1), np.inf), "not a finite number"),
    (lambda a: a.update(inside_colors=a["sides"]), "`inside_colors` is int8"),
    (lambda a: a.pop("colors"), "`inside_colors` without `colors`"),
    (lambda a: a.update(clearance=a["clearance"][1:]), "`clearance` has the shape"),
    (lambda a: a["clearance"].__setitem__((0, 0, 0), -1.0), "negative or not a number"),
    (lambda a: a["clearance"].__setitem__((0, 0, 0), np.nan), "negative or not a number"),
])
def test_load_refuses_damaged_inside_colors_and_clearances(tmp_path, damage, why):
    assert why in damaged(tmp_path, damage, colors=True).message


def test_a_bake_without_inside_colors_still_loads(tmp_path):
    """A file of version 1 from before `inside_colors` (colours only in the kept bricks)
    loads, and its dropped bricks' samples are grey."""
    from sdflang.geometry.sampler import Sampler

    grid = scene().bake(resolution=96, bounds=BOX3, backend="python", colors=True)
    arrays = {k: np.array(v) for k, v in grid.arrays().items()}
    arrays.pop("inside_colors")
    arrays.pop("clearance")
    path = tmp_path / "old.npz"
    write_arrays(path, arrays)
    back = sparse.load(path)
    assert back.inside_colors is None and back.colors is not None and back.clearance is None
    inner = np.argwhere(back.sides < 0)
    assert len(inner)
    centres = back.lattice.brick_origins(inner) + back.lattice.h * (BRICK - 1) / 2
    assert np.allclose(Sampler(back).color(centres), 0.8, atol=1e-3)  # (a float16 0.8)
    assert not np.allclose(Sampler(grid).color(centres), 0.8, atol=0.05)


def test_load_refuses_a_truncated_or_foreign_file(tmp_path):
    grid = scene().bake(resolution=16, bounds=BOX3, backend="python")
    path = tmp_path / "g.npz"
    grid.save(path)
    data = path.read_bytes()
    for name, content in (("cut.npz", data[: len(data) // 2]), ("empty.npz", b""),
                          ("text.npz", b"sphere(1);\n"), ("noise.npz", b"PK" + bytes(300))):
        bad = tmp_path / name
        bad.write_bytes(content)
        with pytest.raises(dg.SdfError) as e:
            sparse.load(bad)
        assert e.value.diagnostics[0].code == "E002", name
        assert "is not a bake sdflang can read" in e.value.diagnostics[0].message
    zip_ok = tmp_path / "other.npz"
    with zipfile.ZipFile(zip_ok, "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(dg.SdfError, match="format|npz"):
        sparse.load(zip_ok)


# ------------------------------------------------------------------ the command line
@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "s.sdf"
    path.write_text(SHAPES)
    return path


def test_cli_bake_writes_a_file_that_loads(capsys, tmp_path, scene_file):
    out = tmp_path / "b.npz"
    rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--resolution", 24, "--band", 2,
                     "--colors", "--backend", "python")
    assert rc == 0, err
    grid = sparse.load(out)
    assert grid.band == 2.0 and grid.colors is not None
    assert grid.meta["scene"] == str(scene_file)
    assert f"{out}: {len(grid.coords)} bricks, " in err and " MiB, " in err
    assert "on python (numpy float64 oracle)" in err
    # the scene's own box grown by 2 cells: the same lattice as Scene.bake's
    assert grid.lattice == sdflang.load(scene_file).bake(resolution=24, backend="python",
                                                         band=2).lattice


def test_cli_bake_without_o_writes_the_scenes_stem_here(capsys, tmp_path, scene_file,
                                                        monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    rc, _, err = cli(capsys, "bake", scene_file, "--resolution", 16, "--backend", "python")
    assert rc == 0, err
    assert os.listdir(work) == [scene_file.stem + ".npz"]
    assert len(sparse.load(work / (scene_file.stem + ".npz")).coords)


def test_cli_bake_with_bounds_and_set(capsys, tmp_path):
    path = tmp_path / "p.sdf"
    path.write_text("param r = 0.5 in 0.1..2; sphere(r); plane((0, 1, 0), 1);")
    out = tmp_path / "p.npz"
    rc, _, err = cli(capsys, "bake", path, "-o", out, "--bounds", "-1,-1,-1,1,1,1",
                     "--voxel", 0.05, "--set", "r=0.7", "--backend", "python", "-q")
    assert rc == 0 and err == "", err
    grid = sparse.load(out)
    assert grid.meta["params"] == {"r": [0.7]} and grid.lattice.h == 0.05


@pytest.mark.parametrize("args,message", [
    (["--resolution", 0], "resolution must be a whole number"),
    (["--resolution", 1000000], "resolution must be a whole number"),
    (["--voxel", 50], "larger than the box"),
    (["--voxel", 0.1, "--resolution", 8], "not both"),
    (["--band", 0], "--band takes"),
    (["--band", "inf"], "--band takes"),
    (["--bounds", "1,2,3"], "--bounds takes 6 numbers"),
    (["--bounds", "1,1,1,0,0,0"], "bounds are empty"),
    (["--set", "nope=1"], "no param `nope`"),
])
def test_cli_bake_refuses_bad_options(capsys, tmp_path, scene_file, args, message):
    out = tmp_path / "b.npz"
    rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--backend", "python", *args)
    assert rc == 2 and "error[E030]" in err and message in err, err
    assert not out.exists() and os.listdir(tmp_path) == ["s.sdf"]


def test_cli_bake_refuses_bad_outputs(capsys, tmp_path, scene_file):
    def refused(out, message, *more):
        rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--resolution", 16,
                         "--backend", "python", *more)
        assert rc == 2 and message in err, err

    plane = tmp_path / "plane.sdf"
    plane.write_text("plane((0, 1, 0), 0);")
    rc, _, err = cli(capsys, "bake", plane, "-o", tmp_path / "p.npz", "--backend", "python")
    assert rc == 2 and "no finite box" in err and "--bounds" in err
    refused(tmp_path / "b.stl", "a bake is written as .npz")
    refused(tmp_path / "b", "a bake is written as .npz")
    refused(tmp_path / "nowhere" / "b.npz", "its directory does not exist")
    refused(scene_file / "b.npz", "is not a directory")
    refused(scene_file, "it is the scene")
    assert scene_file.read_text() == SHAPES
    assert sorted(os.listdir(tmp_path)) == ["plane.sdf", "s.sdf"]


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes into any directory")
def test_cli_bake_refuses_an_unwritable_directory(capsys, tmp_path, scene_file):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        rc, _, err = cli(capsys, "bake", scene_file, "-o", locked / "b.npz", "--backend",
                         "python", "--resolution", 16)
        assert rc == 2 and "not writable" in err
        assert os.listdir(locked) == []
    finally:
        locked.chmod(0o700)


def test_cli_bake_opencl(capsys, tmp_path, scene_file, device):
    out = tmp_path / "b.npz"
    rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--resolution", 24)
    assert rc == 0, err
    grid = sparse.load(out)
    assert grid.meta["backend"] == "opencl" and grid.meta["engine"] in ("compiled", "tape")
    assert f" s on {grid.meta['device']}, {grid.meta['engine']} engine" in err


def test_bake_progress_line():
    from sdflang.cli_geometry import BakeProgress
    from sdflang.console import Console

    class Tty:
        def __init__(self):
            self.text = ""

        def write(self, s):
            self.text += s

        def flush(self):
            pass

        def isatty(self):
            return True

    stream = Tty()
    p = BakeProgress(Console(stream=stream))
    p.start -= 5  # as if the bake had run for 5 s
    p(1_000_000, 4_000_000)
    p(2_000_000, 4_000_000)
    p.close()
    assert "baking  50% (2.0 of 4.0 M samples)" in stream.text


# ------------------------------------------------------------------ NanoVDB
# An independent reader: NanoVDB's own header code (Debian's libnanovdb-dev) reads the file,
# validates it (layout, pointers, checksum) and answers values at index coordinates.
PROBE = r"""
#include <nanovdb/util/IO.h>
#include <nanovdb/util/GridValidator.h>
#include <iostream>
int main(int argc, char** argv) {
    try {
        auto handle = nanovdb::io::readGrid(argv[1]);
        auto* grid = handle.grid<float>();
        if (!grid) { std::cout << "not a float grid\n"; return 3; }
        std::string err = nanovdb::GridValidator<float>::check(*grid, true);
        std::cout << (err.empty() ? "valid" : err) << "\n";
        std::cout << grid->tree().background() << " " << grid->activeVoxelCount() << " "
                  << int(grid->gridClass()) << " " << grid->gridName() << "\n";
        auto acc = grid->getAccessor();
        std::cout.precision(17);
        int i, j, k;
        while (std::cin >> i >> j >> k) {
            auto w = grid->indexToWorld(nanovdb::Vec3d(i, j, k));
            std::cout << acc.getValue(nanovdb::Coord(i, j, k)) << " "
                      << acc.isActive(nanovdb::Coord(i, j, k)) << " "
                      << w[0] << " " << w[1] << " " << w[2] << "\n";
        }
    } catch (const std::exception& e) { std::cout << "error " << e.what() << "\n"; return 2; }
    return 0;
}
"""


@pytest.fixture(scope="session")
def nanovdb_reader(tmp_path_factory):
    import shutil
    import subprocess

    header = "/usr/include/nanovdb/NanoVDB.h"
    if not os.path.exists(header) or shutil.which("g++") is None:
        # .ci/run installs them: under CI their absence is a failure, not a skip
        (pytest.fail if os.environ.get("CI") else pytest.skip)(
            "no NanoVDB headers (apt-get install libnanovdb-dev) or no g++")
    d = tmp_path_factory.mktemp("nanovdb")
    (d / "probe.cpp").write_text(PROBE)
    r = subprocess.run(["g++", "-O1", "-std=c++17", str(d / "probe.cpp"), "-o",
                        str(d / "probe")], capture_output=True, text=True)
    if r.returncode:
        pytest.skip(f"the NanoVDB probe does not build here: {r.stderr[-500:]}")

    def read(path, coords):
        text = "\n".join(" ".join(str(int(x)) for x in c) for c in coords)
        out = subprocess.run([str(d / "probe"), str(path)], input=text, capture_output=True,
                             text=True, check=True).stdout.split("\n")
        bg, active, cls, name = out[1].split()
        rows = np.array([[float(x) for x in line.split()] for line in out[2:] if line.strip()])
        return out[0], float(bg), int(active), int(cls), name, rows.reshape(-1, 5)

    return read


@pytest.mark.parametrize("text", [SHAPES, "translate(0, 0, 0) box((2, 1.9, 1.8));"])
def test_nanovdb_is_read_back_by_nanovdb(tmp_path, nanovdb_reader, text):
    from sdflang.geometry.nanovdb import write_nanovdb

    s = scene(text)
    grid = s.bake(resolution=40, bounds=BOX3, band=2, backend="python")
    path = tmp_path / "g.nvdb"
    write_nanovdb(path, grid, name="shapes")
    lat = grid.lattice
    full = expanded(grid)
    everywhere = np.argwhere(np.ones(full.shape, bool))  # every sample of every brick
    status, bg, active, cls, name, rows = nanovdb_reader(path, everywhere)
    assert status == "valid" and name == "shapes" and cls == 1  # a level set
    limit = np.float32(grid.band * lat.h)
    assert bg == pytest.approx(float(limit), rel=1e-6)
    values = rows[:, 0].reshape(full.shape)
    assert np.allclose(values, full, rtol=1e-7, atol=0)  # printed with 17 digits
    assert active == np.count_nonzero(np.abs(grid.values) < limit)
    assert np.array_equal(rows[:, 1].reshape(full.shape).astype(bool), np.abs(full) < limit)
    world = np.asarray(lat.origin) + lat.h * everywhere
    assert np.allclose(rows[:, 2:], world, atol=1e-12)
    # past the lattice: the background
    past = [(BRICK * n + 5, 0, 0) for n in lat.bricks[:1]] + [(-3, -40, 7000)]
    _, _, _, _, _, rows = nanovdb_reader(path, past)
    assert np.all(rows[:, 0] == np.float32(limit))
    # and the reader is a real check: a byte changed in the root's records fails it
    data = bytearray(path.read_bytes())
    data[16 + 176 + len(b"shapes") + 1 + 672 + 64 + 8] ^= 0x10
    path.write_bytes(bytes(data))
    assert nanovdb_reader(path, [])[0] != "valid"


def test_nanovdb_validate_accepts_it(tmp_path):
    import shutil
    import subprocess

    if shutil.which("nanovdb_validate") is None:
        (pytest.fail if os.environ.get("CI") else pytest.skip)(
            "no nanovdb_validate (apt-get install libnanovdb-tools)")
    from sdflang.geometry.nanovdb import write_nanovdb

    path = tmp_path / "g.nvdb"
    write_nanovdb(path, scene().bake(resolution=32, bounds=BOX3, backend="python"))
    r = subprocess.run(["nanovdb_validate", "-v", str(path)], capture_output=True, text=True)
    assert r.returncode == 0 and "passed" in r.stdout, r.stdout + r.stderr
    r = subprocess.run(["nanovdb_print", "-l", str(path)], capture_output=True, text=True)
    assert r.returncode == 0 and "float" in r.stdout and "SDF" in r.stdout, r.stdout


def test_cli_bake_writes_nanovdb(capsys, tmp_path, scene_file):
    out = tmp_path / "b.nvdb"
    rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--resolution", 24,
                     "--backend", "python")
    assert rc == 0, err
    data = out.read_bytes()
    assert data[:8] == b"NanoVDB0" and int.from_bytes(data[12:14], "little") == 1
    assert f"{out}: " in err and " bricks, " in err
    flat = tmp_path / "flat.sdf"
    flat.write_text(CIRCLE)
    rc, _, err = cli(capsys, "bake", flat, "-o", tmp_path / "f.nvdb", "--backend", "python")
    assert rc == 2 and "a NanoVDB grid is 3D" in err
    assert not (tmp_path / "f.nvdb").exists()
    # colours asked for and not kept: said, not dropped silently
    rc, _, err = cli(capsys, "bake", scene_file, "-o", tmp_path / "c.nvdb", "--colors",
                     "--resolution", 24, "--backend", "python")
    assert rc == 2 and "holds the distances only" in err
    assert not (tmp_path / "c.nvdb").exists()


def test_cli_bake_refuses_an_empty_bake(capsys, tmp_path, scene_file):
    out = tmp_path / "e.npz"
    rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--bounds", "5,5,5,6,6,6",
                     "--resolution", 16, "--backend", "python")
    assert rc == 2 and "the bake is empty" in err and "all outside the shapes" in err, err
    assert not out.exists()
    rc, _, err = cli(capsys, "bake", scene_file, "-o", out, "--bounds",
                     "0.5,-0.2,-0.1,0.7,0,0.1", "--resolution", 16, "--band", 1,
                     "--backend", "python")
    assert rc == 2 and "all inside the shapes" in err, err
    assert not out.exists()
    # the API gives the empty grid (a valid one: it says which side the box is on)
    grid = scene().bake(resolution=16, bounds=((5,) * 3, (6,) * 3), backend="python")
    assert len(grid.coords) == 0 and np.all(grid.sides == 1)


def test_the_api_refuses_what_is_not_a_path_or_a_flag():
    """load_bake(5) would read file descriptor 5; colors="yes" is not a flag."""
    from sdflang.geometry.bakeview import load_bake

    with pytest.raises(TypeError, match="takes a path"):
        load_bake(5)
    with pytest.raises(dg.SdfError, match="colors is True or False"):
        scene().bake(resolution=16, bounds=BOX3, backend="python", colors="yes")


def test_a_bake_too_big_is_refused_in_a_bakes_words(tmp_path, monkeypatch):
    grid = scene().bake(resolution=16, bounds=BOX3, backend="python")
    grid.save(tmp_path / "g.npz")
    monkeypatch.setattr(sparse, "MAX_FILE_BYTES", 1000)
    with pytest.raises(dg.SdfError) as e:
        sparse.load(tmp_path / "g.npz")
    message = e.value.diagnostics[0].message
    assert "the most such a file may have" in message and "scene file" not in message
