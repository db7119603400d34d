"""Soft shadows (docs/rendering.md, "Shading"): no penumbra from the surface a shadow ray
leaves, the penumbra term at a point light, and the exits kept exact, in both back ends."""
from __future__ import annotations

import math

import numpy as np
import pytest

import sdflang
from sdflang.render import render

LUMA = np.array([0.2126, 0.7152, 0.0722])

# a camera looking down at a floor it fills, lit at grazing angles
PLANE = ("camera(eye = (0, 3, 3), target = (0, 0, -1), fov = 50); plane((0, 1, 0), 0);"
         " render(ao = false); {light}")
GRAZING = [f"light(direction = ({math.cos(math.radians(a))}, {-math.sin(math.radians(a))}, 0.3));"
           for a in (1, 3, 6)] + ["light(position = (0, 0.3, -30));",
                                  "light(position = (-12, 0.15, 1));"]


@pytest.mark.parametrize("light", GRAZING)
@pytest.mark.parametrize("backend", ["python", "opencl"])
def test_an_unoccluded_plane_is_lit_alike_by_soft_and_hard_shadows(light, backend, device):
    scene = sdflang.load(PLANE.format(light=light))
    soft, hard = (render(scene, width=48, height=27, backend=backend, shadows=mode).rgba
                  for mode in ("soft", "hard"))
    assert hard[..., 3].all()  # the floor fills the picture
    assert (hard[..., :3] > 0.01).any()  # and the light reaches it
    assert np.abs(soft - hard).max() <= 1 / 255


# a room (a difference of two boxes) with a checker floor, lit by one lamp near its ceiling
ROOM = """
camera(eye = (0, 1.2, 3.4), target = (0, 1, 0), fov = 70);
light(position = (0.6, 1.7, 0.5));
render(shadows = {shadows}, ao = false);
difference {{
  translate(0, 1, 0) box((4.4, 2.4, 8.4));
  translate(0, 1, 0) box((4, 2, 8));
}}
color(checker(0.5, (0.9, 0.9, 0.9), (0.3, 0.3, 0.3))) translate(0, 0.05, 0) box((4, 0.1, 8));
"""


def _room(shadows, backend="opencl", w=160, h=120, **kw):
    return render(sdflang.load(ROOM.format(shadows=shadows)), width=w, height=h, aov=True,
                  backend=backend, **kw)


def test_the_walls_of_a_room_are_smoothly_lit(device):
    # nothing stands in the room, so its walls have no shadows: along each row of a wall the
    # soft image's luminance varies hardly more than the hard image's (the lamp near the
    # ceiling gives a smooth penumbra), and without steps: a row's second differences, large at
    # the edges of the marbled contour bands that the last sample short of the light made,
    # stay near the hard image's (the penumbra's clamp at 1 leaves a kink of some 5/255)
    images = {m: _room(m, engine="tape") for m in ("hard", "soft")}
    normal = images["hard"].aov[..., 1:4]
    for axis, sign in ((0, 1), (0, -1), (2, 1)):  # the left, right and back walls
        wall = np.abs(normal[..., axis] - sign) < 1e-3
        assert wall.sum() > 500
        both = wall[:, 1:] & wall[:, :-1]
        three = both[:, 1:] & both[:, :-1]
        tv, step = {}, {}
        for m, r in images.items():
            lum = r.rgba[..., :3] @ LUMA
            tv[m] = np.abs(np.diff(lum, axis=1))[both].sum()
            step[m] = np.abs(lum[:, 2:] - 2 * lum[:, 1:-1] + lum[:, :-2])[three].max()
        assert tv["soft"] <= 1.5 * tv["hard"], (axis, sign, tv)
        assert step["soft"] <= step["hard"] + 8 / 255, (axis, sign, step)


def test_the_room_renders_alike_in_both_back_ends(device):
    a = _room("soft", "opencl", 48, 36, engine="compiled")
    b = _room("soft", "python", 48, 36)
    assert np.mean(np.abs(a.rgba - b.rgba) > 2 / 255) < 0.01
    assert np.abs(a.rgba - b.rgba).max() < 0.05


def test_the_penumbra_term_leaves_out_the_receivers_own_horizon():
    from sdflang.shading import penumbra

    k, s = 8.0, np.array([0.5, 2.0, 10.0])
    t = 0.001 + 0.05 * s  # a grazing ray: its height over the tangent plane
    np.testing.assert_array_equal(penumbra(k, t, s, t), 1.0)  # the flat receiver itself
    np.testing.assert_allclose(penumbra(k, t / 2, s, t), np.minimum(1, k * t / s / 2)
                               / np.minimum(1, k * t / s))  # an occluder nearer than that
    assert (penumbra(k, t / 2, s, t) >= np.clip(k * t / 2 / s, 0, 1)).all()  # never below Quilez's
    assert penumbra(k, np.array([0.0]), s[:1], t[:1])[0] == 0.0  # down to 0 at an occluder
