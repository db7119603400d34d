"""The sampler of bakes (sdflang/geometry/sampler.py): values at samples, trilinear between,
the background in dropped bricks, and the empty-space bound."""
import numpy as np
import pytest

import sdflang
from sdflang.field import field_of
from sdflang.geometry import sparse
from sdflang.geometry.lattice import BRICK, brick_values, descend, lattice_for
from sdflang.geometry.sampler import Sampler, _brick_gaps

BAND = 3.0


def _grid(source, dim=3, resolution=48):
    scene = sdflang.load(source)
    f = field_of(scene, backend="python")
    box = ((-1.5,) * dim, (1.5,) * dim)
    lat = lattice_for(box, dim, resolution=resolution)
    coords, sides = descend(f, lat, BAND, signs=True)
    bg = BAND * lat.h
    values = np.clip(brick_values(f, lat, coords, n=BRICK), -bg, bg).astype(np.float32)
    return f, sparse.SparseGrid(lat, BAND, coords, values, sides, 1.0)


@pytest.fixture(scope="module")
def sphere(tmp_path_factory):
    path = tmp_path_factory.mktemp("s") / "s.sdf"
    path.write_text("translate(0.1, -0.2, 0.05) sphere(0.9);\n")
    return _grid(path)


def test_samples_are_the_stored_values(sphere):
    f, grid = sphere
    s = Sampler(grid)
    lat = grid.lattice
    pts = lat.brick_origins(grid.coords)[:, None, :] + lat.h * np.array(
        [[0, 0, 0], [7, 3, 5], [2, 7, 1]])[None]
    got = s.distance(pts.reshape(-1, 3)).reshape(len(grid.coords), 3)
    want = grid.values[:, [0, 7, 2], [0, 3, 7], [0, 5, 1]]
    np.testing.assert_array_equal(got, want.astype(np.float64))


def test_between_samples_is_trilinear_of_the_clamped_field(sphere):
    f, grid = sphere
    s = Sampler(grid)
    rng = np.random.default_rng(3)
    p = rng.uniform(-1.4, 1.4, (4000, 3))
    bg = grid.band * grid.lattice.h
    exact = f.distance(p)
    near = np.abs(exact) < bg - 2 * grid.lattice.h  # the clamp's kink is not interpolated
    assert near.sum() > 100
    # a sphere's distance is smooth: trilinear interpolation is within h^2/R of it, plus float32
    err = np.abs(s.distance(p[near]) - exact[near])
    assert err.max() < grid.lattice.h ** 2 / 0.9 + 1e-6


def test_dropped_bricks_hold_the_background_with_their_side(sphere):
    f, grid = sphere
    s = Sampler(grid)
    bg = grid.band * grid.lattice.h
    assert s.distance(np.array([[0.1, -0.2, 0.05]]))[0] == pytest.approx(-bg)  # dropped inside
    assert s.distance(np.array([[1.4, 1.4, 1.4]]))[0] == pytest.approx(bg)  # dropped outside
    assert s.distance(np.array([[5.0, 0, 0]]))[0] > bg  # beyond the samples: empty


def test_skip_is_a_lower_bound_of_the_distance(sphere):
    f, grid = sphere
    s = Sampler(grid)
    rng = np.random.default_rng(4)
    p = rng.uniform(-1.5, 1.5, (20000, 3))
    skip = s.skip(p)
    assert s.skip(np.array([[1.49, 1.49, 1.49]]))[0] > 0  # it does skip, far from the sphere
    assert np.all(skip <= np.abs(f.distance(p)))


def test_brick_gaps_match_brute_force():
    rng = np.random.default_rng(5)
    kept = rng.random((7, 6, 5)) < 0.05
    kept[0, 0, 0] = True
    got = _brick_gaps(kept)
    ks = np.argwhere(kept)
    for idx in np.ndindex(kept.shape):
        d = np.maximum(np.abs(ks - np.array(idx)) - 1, 0)
        assert got[idx] == pytest.approx(np.sqrt((d ** 2).sum(1)).min())
