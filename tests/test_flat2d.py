"""A 2D scene without a camera is shown flat (docs/rendering.md, "2D scenes"): framed on its
shapes' box with a margin, on a neutral background, alike in both back ends; with a camera it is
seen through it as before."""
from __future__ import annotations

import numpy as np
import pytest

import sdflang
from sdflang.render import render
from sdflang.shading import FLAT_BACKGROUND, FLAT_DEFAULT, FLAT_MARGIN, flat_view

from conftest import ROOT


def _both(src, w=64, h=48):
    scene = sdflang.load(src)
    return [render(scene, width=w, height=h, backend=b, aov=True) for b in ("python", "opencl")]


def test_the_view_is_framed_on_the_shapes_box():
    assert flat_view(sdflang.load("translate((3, 1)) rect((2, 1));")) == pytest.approx(
        (3, 1, 1 + FLAT_MARGIN, 0.5 + FLAT_MARGIN))
    # round and onion of a shape whose distance is only a bound: its box grown by the radius
    assert flat_view(sdflang.load("round(0.5) difference { rect((2, 2)); circle(0.5); }")) == \
        pytest.approx((0, 0, 1.5 * (1 + FLAT_MARGIN), 1.5 * (1 + FLAT_MARGIN)))
    # infinite along x: the height frames it; infinite both ways or unknown: the default window
    assert flat_view(sdflang.load("repeat((2, 0)) circle(0.5);")) == pytest.approx(
        (0, 0, 0, 0.5 * (1 + FLAT_MARGIN)))
    assert flat_view(sdflang.load("repeat((2, 2)) circle(0.5);")) == FLAT_DEFAULT
    assert flat_view(sdflang.load("param r = 1 in 0.5 .. 2; circle(r);")) == FLAT_DEFAULT
    # a camera, or a 3D scene: no flat view
    assert flat_view(sdflang.load("camera(eye = (0, 0, 5)); circle(1);")) is None
    assert flat_view(sdflang.load("sphere(1);")) is None


def test_a_circle_fills_the_picture_on_a_grey_background(device):
    for r in _both("translate((5, -2)) circle(1);", 48, 48):
        hit = r.rgba[..., 3] > 0.5
        # the disc's share of the square window of half-size 1 + margin
        assert abs(hit.mean() - np.pi / 4 / (1 + FLAT_MARGIN) ** 2) < 0.02
        assert hit[24, 24] and hit[24, 1] and hit[1, 24] and not hit[0, 0]
        np.testing.assert_allclose(r.rgba[0, 0, :3], FLAT_BACKGROUND, atol=1e-6)
        np.testing.assert_allclose(r.rgba[24, 24, :3], 0.8, atol=1e-6)  # the default material
        np.testing.assert_allclose(r.aov[24, 24, 1:4], (0, 0, 1))


def test_a_wide_image_fits_the_window_to_its_aspect(device):
    for r in _both("rect((2, 2));", 96, 48):
        hit = r.rgba[..., 3] > 0.5
        cols = np.nonzero(hit.any(axis=0))[0]
        # the square's height fills the picture but for the margin; it sits in the middle
        assert hit[:, 48].sum() >= 44 and cols[0] == 96 - 1 - cols[-1]
        assert 40 <= len(cols) <= 48


def test_the_back_ends_agree_on_a_flat_picture(device):
    a, b = _both((ROOT / "examples" / "flat2d.sdf").read_text(), 96, 96)
    differ = np.any(np.abs(a.rgba - b.rgba) > 1e-5, axis=-1)
    assert differ.mean() < 0.01  # only where float32 falls the other side of an edge


def test_the_scenes_background_and_an_explicit_camera_are_kept(device):
    for r in _both("background((1, 1, 1)); circle(1);", 32, 32):
        np.testing.assert_allclose(r.rgba[0, 0, :3], 1.0, atol=1e-6)
    # with a camera, rays meet the plane z = 0 as before: the default sky-blue gradient
    for r in _both("camera(eye = (0, 0, 10), target = (0, 0, 0)); circle(1);", 32, 32):
        hit = r.rgba[..., 3] > 0.5
        assert 0 < hit.mean() < 0.1  # small, seen from 10 away
        np.testing.assert_allclose(r.rgba[0, 0, :3], (0.6, 0.75, 0.95), atol=1e-6)
