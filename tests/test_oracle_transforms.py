"""Oracle tests of the modifiers (docs/language.md, Modifiers): translate, rotate, scale, repeat (infinite,
limited, polar), round, onion, materials and solid textures, with hand-computed values."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

try:
    from .oracle_helpers import (BLACK, BLUE, DEFAULT_COLOR, GREEN, RED, SQ2, WHITE, assert_error_at,
                                 box3, check, check_colors, check_many, ev, group, load_error, rot)
except ImportError:  # tests/ is not a package
    from oracle_helpers import (BLACK, BLUE, DEFAULT_COLOR, GREEN, RED, SQ2, WHITE, assert_error_at,
                                box3, check, check_colors, check_many, ev, group, load_error, rot)

# -------------------------------------------------------------------------------- translate
TRANSLATE = [
    ("translate(1,0,0) sphere(1);", (1, 0, 0), -1.0),
    ("translate(1,0,0) sphere(1);", (3, 0, 0), 1.0),
    ("translate(1,0,0) sphere(1);", (-1, 0, 0), 1.0),
    ("translate((1,2,3)) sphere(1);", (1, 2, 3), -1.0),
    ("translate((1,2,3)) sphere(1);", (1, 2, 5), 1.0),
    ("translate((1,2,3)) sphere(1);", (0, 0, 0), math.sqrt(14) - 1),
    ("translate(0,-2,0) translate(3,0,0) sphere(1);", (3, -2, 0), -1.0),
    ("let lift = translate(0, 1, 0); lift sphere(1);", (0, 1, 0), -1.0),
]

# ----------------------------------------------------------------------------------- rotate
# box((2,4,6)) has half extents (1,2,3); each rotation moves them to other world axes.
ROTATE = [
    ("rotate(z = 90) box((2,1,1));", (0, 1.5, 0), 0.5),        # long axis now y
    ("rotate(z = 90) box((2,1,1));", (1.5, 0, 0), 1.0),
    ("rotate(x = 90) box((2,4,6));", (0, 4, 0), 1.0),          # world half (1,3,2)
    ("rotate(x = 90) box((2,4,6));", (0, 0, 3), 1.0),
    ("rotate(y = 90) box((2,4,6));", (4, 0, 0), 1.0),          # world half (3,2,1)
    ("rotate(y = 90) box((2,4,6));", (0, 0, 2), 1.0),
    ("rotate(0, 0, 90) box((2,4,6));", (3, 0, 0), 1.0),        # world half (2,1,3)
    ("rotate(0, 0, 90) box((2,4,6));", (0, 2, 0), 1.0),
    # positive angles are right-handed: x -> y about z, y -> z about x, z -> x about y
    ("rotate(z = 90) translate(2,0,0) sphere(0.5);", (0, 2, 0), -0.5),
    ("rotate(z = 90) translate(2,0,0) sphere(0.5);", (2, 0, 0), 2 * SQ2 - 0.5),
    ("rotate(x = 90) translate(0,2,0) sphere(0.5);", (0, 0, 2), -0.5),
    ("rotate(y = 90) translate(0,0,2) sphere(0.5);", (2, 0, 0), -0.5),
    ("rotate(z = -90) translate(2,0,0) sphere(0.5);", (0, -2, 0), -0.5),
    # R = Rz*Ry*Rx: about x first, then z.  World half extents (3,1,2)
    ("rotate(x = 90, z = 90) box((2,4,6));", (4, 0, 0), 1.0),
    ("rotate(x = 90, z = 90) box((2,4,6));", (0, 3, 0), 2.0),
    ("rotate(x = 90, z = 90) box((2,4,6));", (0, 0, 5), 3.0),
    # axis-angle: 120 degrees about (1,1,1) maps x -> y -> z -> x: world half (3,1,2)
    ("rotate(angle = 120, axis = (1,1,1)) box((2,4,6));", (4, 0, 0), 1.0),
    ("rotate(angle = 120, axis = (1,1,1)) box((2,4,6));", (0, 2, 0), 1.0),
    ("rotate(angle = 120, axis = (1,1,1)) box((2,4,6));", (0, 0, 3), 1.0),
    ("rotate(angle = 90, axis = (0,0,2)) translate(2,0,0) sphere(0.5);", (0, 2, 0), -0.5),
    # application right to left: rotate first, then translate
    ("translate(1,0,0) rotate(y = 90) box((2,1,1));", (1, 0, 1.5), 0.5),
    ("translate(1,0,0) rotate(y = 90) box((2,1,1));", (1, 0, 0), -0.5),
    ("translate(1,0,0) rotate(y = 90) box((2,1,1));", (0, 0, 0), 0.5),
    ("translate(1,0,0) rotate(y = 90) box((2,1,1));", (2.5, 0, 0), 1.0),
]


@pytest.mark.parametrize("src, pts, expected", group(TRANSLATE + ROTATE))
def test_translate_rotate(src, pts, expected):
    check_many(src, pts, expected)


@pytest.mark.parametrize("p", [(1.0, 2.0, 3.0), (-2.5, 0.5, 1.0), (0.3, -3.0, -0.7)])
def test_rotate_general(p):
    # an arbitrary rotation: f(transpose(Rz(60) Ry(45) Rx(30)) p), with numpy's own matrices
    expected = box3(rot(30, 45, 60).T @ np.asarray(p), (2, 4, 6))
    check("rotate(30, 45, 60) box((2,4,6));", p, expected)


# ------------------------------------------------------------------------------------ scale
SCALE = [
    ("scale(2) sphere(1);", (4, 0, 0), 2.0),
    ("scale(2) sphere(1);", (0, 0, 0), -2.0),
    ("scale(2) box(1);", (0, 0, 0), -1.0),
    ("scale(0.5) sphere(2);", (0, 3, 0), 2.0),
    ("scale(2) translate(1,0,0) sphere(1);", (2, 0, 0), -2.0),
    ("scale(2) translate(1,0,0) sphere(1);", (5, 0, 0), 1.0),
    # non-uniform: f(p/s)*min(s), a bound
    ("scale((4,2,8)) sphere(1);", (0, 0, 16), 2.0),
    ("scale((4,2,8)) sphere(1);", (8, 0, 0), 2.0),
    ("scale((4,2,8)) sphere(1);", (0, 0, 0), -2.0),
    ("scale((1,2,4)) box(2);", (0, 6, 0), 2.0),
]

# ----------------------------------------------------------------------------- round, onion
ROUND_ONION = [
    ("round(0.5) box(2);", (2, 0, 0), 0.5),
    ("round(0.5) box(2);", (1.5, 0, 0), 0.0),
    ("round(0.5) box(2);", (0, 0, 0), -1.5),
    ("onion(0.1) sphere(1);", (0, 0, 0), 0.9),
    ("onion(0.1) sphere(1);", (1, 0, 0), -0.1),
    ("onion(0.1) sphere(1);", (0, -1.05, 0), -0.05),
    ("onion(0.1) sphere(1);", (2, 0, 0), 0.9),
    ("onion(0.2) round(0.3) sphere(1);", (1.3, 0, 0), -0.2),   # round first
    ("onion(0.2) round(0.3) sphere(1);", (0, 0, 0), 1.1),
    ("round(0.3) onion(0.2) sphere(1);", (0, 0, 0), 0.5),      # onion first
    ("round(0.3) onion(0.2) sphere(1);", (1, 0, 0), -0.5),
]


@pytest.mark.parametrize("src, pts, expected", group(SCALE + ROUND_ONION))
def test_scale_round_onion(src, pts, expected):
    check_many(src, pts, expected)


# ----------------------------------------------------------------------------------- repeat
R2 = "repeat((2,0,0)) sphere(0.5);"
R2_OFF = "repeat((2,0,0)) translate(0.5,0,0) sphere(0.25);"     # asymmetric in its cell
REPEAT = [
    (R2, (0, 0, 0), -0.5),
    (R2, (4, 0, 0), -0.5),
    (R2, (-2.9, 0, 0), 0.4),        # floor mod: the cell of -2, local x = -0.9
    (R2, (5.5, 0, 0), 0.0),
    (R2, (1, 0, 0), 0.5),           # cell border
    (R2, (-1, 0, 0), 0.5),
    (R2, (0, 3, 0), 2.5),           # period 0 leaves y alone
    (R2, (4, 0.3, -0.4), 0.0),
    (R2, (0.2, -3, 0), math.sqrt(9.04) - 0.5),
    (R2_OFF, (0.5, 0, 0), -0.25),
    (R2_OFF, (-1.5, 0, 0), -0.25),
    (R2_OFF, (-3.3, 0, 0), -0.05),  # floor mod: local 0.7 (truncating fmod: -1.3, 1.55)
    (R2_OFF, (1, 0, 0), 1.25),      # border: mod(x + 1, 2) - 1 = -1
    (R2_OFF, (-1, 0, 0), 1.25),
    (R2_OFF, (3, 0, 0), 1.25),
    ("repeat((2,2,2)) sphere(0.5);", (2.2, -3.9, 6.1), math.sqrt(0.06) - 0.5),
]

# limited: i = clamp(round(p/c + (n-1)/2), 0, n-1), round(x) = floor(x + 0.5)
L3 = "repeat((3,1,1), (3,1,1)) sphere(0.5);"                   # copies at x = -3, 0, 3
L3_OFF = "repeat((3,1,1), (3,1,1)) translate(0.5,0,0) sphere(0.25);"
L2 = "repeat((2,1,1), (2,1,1)) sphere(0.5);"                   # copies at x = -1, +1
L2_OFF = "repeat((2,1,1), (2,1,1)) translate(0.25,0,0) sphere(0.25);"
LIMITED = [
    (L3, (3, 0, 0), -0.5),
    (L3, (-3, 0, 0), -0.5),
    (L3, (0, 0, 0), -0.5),
    (L3, (1.5, 0, 0), 1.0),
    (L3, (7, 0, 0), 3.5),            # beyond the last copy: distance to the copy at 3
    (L3, (-10, 0, 0), 6.5),
    (L3, (0, 2, 0), 1.5),            # count 1 on y: one copy
    (L3_OFF, (1.5, 0, 0), 1.75),     # round(1.5) = 2: the copy at 3
    (L3_OFF, (-1.5, 0, 0), 1.75),    # round(0.5) = 1 (not 0): the copy at 0
    (L2, (1, 0, 0), -0.5),
    (L2, (-1, 0, 0), -0.5),
    (L2, (0, 0, 0), 0.5),            # between the two copies
    (L2, (5, 0, 0), 3.5),
    (L2, (-4, 0, 0), 2.5),
    (L2_OFF, (0, 0, 0), 1.0),        # round(0.5) = 1: the copy at +1
    (L2_OFF, (1.25, 0, 0), -0.25),
    (L2_OFF, (-0.75, 0, 0), -0.25),
    ("repeat((2,2,1), (2,3,1)) sphere(0.25);", (1, 2, 0), -0.25),
    ("repeat((2,2,1), (2,3,1)) sphere(0.25);", (1, 4, 0), 1.75),
    ("repeat((2,2,1), (2,3,1)) sphere(0.25);", (-1, -2, 0.5), 0.25),
]

# polar: the copy at angle 0 lies on +x
P4 = "repeat_polar(4) translate(2,0,0) sphere(0.5);"
P3 = "repeat_polar(3) translate(2,0,0) sphere(0.5);"
POLAR = [
    (P4, (2, 0, 0), -0.5),
    (P4, (0, 0, 2), -0.5),
    (P4, (-2, 0, 0), -0.5),
    (P4, (0, 0, -2), -0.5),
    (P4, (SQ2, 0, SQ2), math.sqrt(8 - 4 * SQ2) - 0.5),    # on the border between copies
    (P4, (2, 1, 0), 0.5),
    (P4, (0, 5, 0), math.sqrt(29) - 0.5),                 # on the axis
    (P3, (2, 0, 0), -0.5),
    (P3, (-1, 0, math.sqrt(3)), -0.5),                    # the copy at 120 degrees
    (P3, (-1, 0, -math.sqrt(3)), -0.5),
    (P3, (-2, 0, 0), 1.5),                                # border between 120 and 240
    (P3, (0, 0, 2), math.sqrt(8 - 4 * math.sqrt(3)) - 0.5),
    ("repeat_polar(2) translate(2,0,0) sphere(0.5);", (-2, 0, 0), -0.5),
    ("repeat_polar(2) translate(2,0,0) sphere(0.5);", (0, 0, 2), 2 * SQ2 - 0.5),
]


@pytest.mark.parametrize("src, pts, expected", group(REPEAT + LIMITED + POLAR))
def test_repeat(src, pts, expected):
    check_many(src, pts, expected)


def test_repeat_batch_negative_coordinates():
    xs = [-6.0, -5.0, -4.5, -2.0, -0.5]
    d = ev(R2, *[(x, 0, 0) for x in xs])
    # local x = mod(x + 1, 2) - 1: 0, -1, -0.5, 0, -0.5
    assert_allclose(d, [-0.5, 0.5, 0.0, -0.5, 0.0], rtol=0, atol=1e-12)


# -------------------------------------------------------------------------------- materials
MATERIALS = [
    ("sphere;", (0, 0, 0), DEFAULT_COLOR),
    ("color(1,0,0) sphere;", (5, 0, 0), RED),
    ("color((0,0,1)) sphere;", (0, 0, 0), BLUE),
    ("color(1,0,0) color(0,1,0) sphere;", (0, 0, 0), GREEN),     # the nearest wins
    ("color(1,0,0) color(0,1,0) sphere;", (3, 0, 0), GREEN),
    ("color(1,0,0) { sphere; translate(3,0,0) color(0,0,1) sphere; }", (0, 0, 0), RED),
    ("color(1,0,0) { sphere; translate(3,0,0) color(0,0,1) sphere; }", (-1, 0, 0), RED),
    ("color(1,0,0) { sphere; translate(3,0,0) color(0,0,1) sphere; }", (1.4, 0, 0), RED),
    ("color(1,0,0) { sphere; translate(3,0,0) color(0,0,1) sphere; }", (1.6, 0, 0), BLUE),
    ("color(1,0,0) { sphere; translate(3,0,0) color(0,0,1) sphere; }", (4, 0, 0), BLUE),
    ("translate(5,0,0) color(0,1,0) sphere;", (0, 0, 0), GREEN),
    ("material((0,1,0), 0.5, 10) sphere;", (0, 0, 0), GREEN),
    ("material() sphere;", (0, 0, 0), DEFAULT_COLOR),
    ("color(1,0,0) material((0,0,1)) sphere;", (0, 0, 0), BLUE),
    ("material(color = (0,0,1)) color(1,0,0) sphere;", (0, 0, 0), RED),
]

# textures: evaluated in the frame where the material is applied
CHK = "checker(1, (1,1,1), (0,0,0))"
CHK3 = "checker(3, (1,1,1), (0,0,0))"
STX = "stripes(x, 0.5, (1,0,0), (0,0,1))"
STY = "stripes(y, 1, (1,0,0), (0,0,1))"
TEXTURES = [
    (f"color({CHK}) sphere(1);", (0.5, 0.5, 0.5), WHITE),        # sum of floors 0: even
    (f"color({CHK}) sphere(1);", (-0.5, 0.5, 0.5), BLACK),       # -1: odd
    (f"color({CHK}) sphere(1);", (1.5, 0.5, 0.5), BLACK),
    (f"color({CHK}) sphere(1);", (1.5, 1.5, 0.5), WHITE),
    (f"color({CHK}) sphere(1);", (-0.5, -0.5, 0.5), WHITE),      # -2: even
    (f"color({CHK}) sphere(1);", (0.5, 0.5, -2.5), BLACK),       # -3: odd
    (f"color({CHK3}) sphere(1);", (2.5, 0.5, 0.5), WHITE),       # size 3: floor(2.5/3) = 0
    (f"color({CHK3}) sphere(1);", (3.5, 0.5, 0.5), BLACK),
    # the texture moves with the object
    (f"translate(10,0,0) color({CHK}) sphere(1);", (10.5, 0.5, 0.5), WHITE),
    (f"translate(10,0,0) color({CHK}) sphere(1);", (9.5, 0.5, 0.5), BLACK),
    (f"translate(10,0,0) color({CHK3}) sphere(1);", (10.5, 0.5, 0.5), WHITE),  # world: black
    (f"translate(1,0,0) color({CHK}) sphere(1);", (1.5, 0.5, 0.5), WHITE),     # world: black
    (f"scale(2) color({CHK}) sphere(1);", (1.5, 0.5, 0.5), WHITE),            # world: black
    # a material applied outside the translate is evaluated in the world frame
    (f"color({CHK3}) translate(10,0,0) sphere(1);", (10.5, 0.5, 0.5), BLACK),
    (f"material({CHK}) sphere(1);", (-0.5, 0.5, 0.5), BLACK),
    (f"material(color = {CHK}) sphere(1);", (0.5, 0.5, 0.5), WHITE),
    (f"color({STX}) sphere;", (0.25, 0, 0), RED),
    (f"color({STX}) sphere;", (0.75, 0, 0), BLUE),
    (f"color({STX}) sphere;", (-0.25, 0, 0), BLUE),             # floor(-0.5) = -1
    (f"color({STX}) sphere;", (1.1, 5, -3), RED),               # floor(2.2) = 2
    (f"color({STY}) sphere;", (1.5, 0.5, 0), RED),              # only y matters
    (f"color({STY}) sphere;", (0.5, 1.5, 0), BLUE),
    (f"color({STY}) sphere;", (0, -1.5, 7), RED),               # floor(-1.5) = -2
    ("color(stripes(z, 2, (1,0,0), (0,0,1))) sphere;", (0, 0, -1), BLUE),
    ("rotate(z = 90) color(stripes(x, 1, (1,0,0), (0,0,1))) sphere;", (0.5, 1.5, 0), BLUE),
]


@pytest.mark.parametrize("src, pts, expected", group(MATERIALS + TEXTURES))
def test_material_colour(src, pts, expected):
    check_colors(src, pts, expected)


# ---------------------------------------------------------------------------------- errors
@pytest.mark.parametrize("src, line, col", [
    ("rotate(angle = 30, axis = (0,0,0)) box;", 1, (20, 27)),   # the axis argument
    ("scale(0) sphere;", 1, 7),
    ("scale(-2) sphere;", 1, 7),
])
def test_transform_argument_error(src, line, col):
    assert_error_at(src, line, col)


def test_repeat_polar_zero_copies_is_an_error():
    d = load_error("repeat_polar(0) sphere;")[0]
    assert d.span.line == 1
