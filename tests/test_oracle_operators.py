"""Oracle tests of the booleans and smooth booleans (docs/language.md, Booleans): distances as a left fold
in source order, k = 0 as the hard operation, the material rules, and the booleans' errors."""

import numpy as np
import pytest

try:
    from .oracle_helpers import (BLUE, DEFAULT_COLOR, GREEN, RED, assert_error_at, check, check_colors,
                                 check_many, group, load_error, sd, si, su)
except ImportError:  # tests/ is not a package
    from oracle_helpers import (BLUE, DEFAULT_COLOR, GREEN, RED, assert_error_at, check, check_colors,
                                check_many, group, load_error, sd, si, su)

TWO = "union { sphere(1); translate(3,0,0) sphere(1); }"
DIFF3 = "difference { sphere(2); sphere(1); translate(2,0,0) sphere(1); }"

HARD = [
    (TWO, (1.5, 0, 0), 0.5),
    (TWO, (3, 0, 0), -1.0),
    (TWO, (-1, 0, 0), 0.0),
    (TWO, (2.2, 0, 0), -0.2),
    ("sphere(1); translate(3,0,0) sphere(1);", (2.2, 0, 0), -0.2),    # top level is a union
    ("union { sphere(1); translate(3,0,0) sphere(1); translate(0,0,-4) sphere(0.5); }",
     (0, 0, -4), -0.5),
    ("union { box(2); }", (3, 0, 0), 2.0),
    ("translate(1,0,0) { sphere(1); translate(3,0,0) sphere(1); }", (4, 0, 0), -1.0),
    ("intersection { sphere(2); box(2); }", (0, 0, 0), -1.0),
    ("intersection { sphere(2); box(2); }", (1.5, 0, 0), 0.5),
    ("intersection { sphere(2); box(2); }", (0, 0, -3), 2.0),
    ("intersection { sphere(2); box(3); translate(1,0,0) sphere(2); }", (-1.2, 0, 0), 0.2),
    ("intersection { sphere(2); box(3); translate(1,0,0) sphere(2); }", (0, 0, 0), -1.0),
    # difference: the first child minus each following one, max(max(a,-b),-c)
    (DIFF3, (0, 0, 0), 1.0),
    (DIFF3, (1.8, 0, 0), 0.8),     # a right fold max(a, -max(b,-c)) would give -0.2
    (DIFF3, (0, 1.5, 0), -0.5),
    (DIFF3, (-1.5, 0, 0), -0.5),
    (DIFF3, (0, 0, 3), 1.0),
    ("difference { sphere(1); sphere(2); }", (0, 0, 0), 2.0),   # order matters
]


@pytest.mark.parametrize("src, pts, expected", group(HARD))
def test_hard_boolean(src, pts, expected):
    check_many(src, pts, expected)


@pytest.mark.parametrize("p, expected", [
    ((0, 0), 0.5),
    ((0.75, 0), -0.25),
    ((0, 2), 1.0),
])
def test_2d_difference(p, expected):
    check("difference { rect((2,2)); circle(0.5); }", p, expected)


def su_scene(k):
    return f"smooth_union({k}) {{ sphere(1); translate(3,0,0) sphere(1); }}"


def si_scene(k):
    return f"smooth_intersection({k}) {{ sphere(1); translate(1,0,0) sphere(1); }}"


def sd_scene(k):
    return f"smooth_difference({k}) {{ sphere(1); translate(1,0,0) sphere(1); }}"


SMOOTH = [
    # smooth_union, two unit spheres 3 apart: h strictly inside (0, 1)
    (su_scene(1), (1.5, 0, 0), 0.25),          # a = b = 0.5, h = 0.5
    (su_scene(1), (1.2, 0, 0), 0.16),          # a = 0.2, b = 0.8, h = 0.8
    (su_scene(2), (1, 0, 0), -0.125),          # a = 0, b = 1, h = 0.75
    (su_scene(2), (1.5, 0, 0), 0.0),
    (su_scene(0.5), (-2, 0, 0), 1.0),          # h clamped to 1: min
    ("smooth_union(k = 1) { sphere(1); translate(3,0,0) sphere(1); }", (1.5, 0, 0), 0.25),
    # smooth_intersection, two unit spheres 1 apart
    (si_scene(1), (0.5, 0, 0), -0.25),         # a = b = -0.5, h = 0.5
    (si_scene(1), (0.2, 0, 0), -0.16),         # a = -0.8, b = -0.2, h = 0.2
    (si_scene(0.5), (-1, 0, 0), 1.0),          # h clamped to 0: max
    # smooth_difference
    (sd_scene(1), (-0.5, 0, 0), -0.25),        # a = -0.5, b = 0.5, h = 0.5
    (sd_scene(1), (-0.2, 0, 0), -0.16),        # a = -0.8, b = 0.2, h = 0.8
    (sd_scene(0.25), (0, 0, 0), 0.0),          # h clamped to 1: -b
]


@pytest.mark.parametrize("src, pts, expected", group(SMOOTH))
def test_smooth_boolean(src, pts, expected):
    check_many(src, pts, expected)


# k = 0 is exactly the hard operation, also where the formula would divide 0 by 0
K_ZERO = [
    (su_scene(0), (1.5, 0, 0), 0.5),       # a == b
    (su_scene(0), (1.2, 0, 0), 0.2),
    (su_scene(0), (3, 0, 0), -1.0),
    (si_scene(0), (0.5, 0, 0), -0.5),      # a == b
    (si_scene(0), (0.2, 0, 0), -0.2),
    (si_scene(0), (-1, 0, 0), 1.0),
    (sd_scene(0), (-0.5, 0, 0), -0.5),     # a + b == 0
    (sd_scene(0), (0.5, 0, 0), 0.5),
    (sd_scene(0), (-0.2, 0, 0), -0.2),
]


@pytest.mark.parametrize("src, pts, expected", group(K_ZERO))
def test_smooth_k_zero_is_hard(src, pts, expected):
    check_many(src, pts, expected)       # a NaN from 0/0 fails the comparison


# ----------------------------------------------------------- three children: a left fold
def _three(p, centres_radii):
    p = np.asarray(p, dtype=np.float64)
    return [float(np.linalg.norm(p - np.asarray(c, dtype=np.float64)) - r)
            for c, r in centres_radii]


FOLDS = [
    # (source, point, children (centre, radius), k, op, fold of the contract, other folds)
    ("smooth_union(1) { sphere(1); sphere(1.5); sphere(1.2); }", (0, 0, 0),
     [((0, 0, 0), 1), ((0, 0, 0), 1.5), ((0, 0, 0), 1.2)], 1, su),
    ("smooth_union(1) { sphere(1); sphere(1.5); sphere(1.2); }", (0.3, 0, 0),
     [((0, 0, 0), 1), ((0, 0, 0), 1.5), ((0, 0, 0), 1.2)], 1, su),
    ("smooth_intersection(1) { sphere(1); sphere(1.5); sphere(1.2); }", (0, 0, 0),
     [((0, 0, 0), 1), ((0, 0, 0), 1.5), ((0, 0, 0), 1.2)], 1, si),
    ("smooth_difference(2) { sphere(2); translate(1.5,0,0) sphere(1); "
     "translate(-1.5,0,0) sphere(1); }", (-0.2, 0.1, 0.2),
     [((0, 0, 0), 2), ((1.5, 0, 0), 1), ((-1.5, 0, 0), 1)], 2, sd),
    ("smooth_difference(2) { sphere(2); translate(1.5,0,0) sphere(1); "
     "translate(-1.5,0,0) sphere(1); }", (0.2, 0.3, 0),
     [((0, 0, 0), 2), ((1.5, 0, 0), 1), ((-1.5, 0, 0), 1)], 2, sd),
]


@pytest.mark.parametrize("src, p, children, k, op", FOLDS)
def test_smooth_left_fold(src, p, children, k, op):
    a, b, c = _three(p, children)
    expected = op(op(a, b, k), c, k)
    # the test discriminates: other plausible folds give other values
    others = [op(a, op(b, c, k), k), op(op(a, c, k), b, k)]
    if op is sd:
        others.append(sd(a, su(b, c, k), k))
    for other in others:
        assert abs(other - expected) > 1e-6
    check(src, p, expected)


# ------------------------------------------------------------------------------- materials
UNION_COL = "union { color(1,0,0) sphere; translate(3,0,0) color(0,0,1) sphere; }"
INTER_COL = "intersection { color(1,0,0) sphere(1); translate(1,0,0) color(0,0,1) sphere(1); }"
DIFF_COL = "difference { color(1,0,0) sphere(1); translate(1,0,0) color(0,0,1) sphere(1); }"
SU_COL = "smooth_union(1) { color(1,0,0) sphere(1); translate(3,0,0) color(0,0,1) sphere(1); }"
UNION3_COL = ("union { color(1,0,0) sphere; translate(3,0,0) color(0,1,0) sphere; "
              "translate(6,0,0) color(0,0,1) sphere; }")

COLOURS = [
    # union: the nearer child's
    (UNION_COL, (1, 0, 0), RED),
    (UNION_COL, (1.4, 0, 0), RED),
    (UNION_COL, (2, 0, 0), BLUE),
    (UNION_COL, (10, 0, 0), BLUE),
    (UNION_COL, (-5, 0, 0), RED),
    (UNION3_COL, (3.4, 0, 0), GREEN),
    (UNION3_COL, (5, 0, 0), BLUE),
    ("union { sphere; translate(3,0,0) color(0,1,0) sphere; }", (0, 0, 0), DEFAULT_COLOR),
    ("union { sphere; translate(3,0,0) color(0,1,0) sphere; }", (3, 0, 0), GREEN),
    # intersection: the child whose distance is the larger
    (INTER_COL, (-0.5, 0, 0), BLUE),
    (INTER_COL, (0.2, 0, 0), BLUE),
    (INTER_COL, (0.8, 0, 0), RED),
    (INTER_COL, (1.5, 0, 0), RED),
    # difference: the first child's everywhere
    (DIFF_COL, (1, 0, 0), RED),
    (DIFF_COL, (0.6, 0, 0), RED),
    (DIFF_COL, (-0.5, 0, 0), RED),
    (DIFF_COL, (5, 0, 0), RED),
    # smooth union: mix(colour_b, colour_a, h) with h of the distance formula
    (SU_COL, (1.5, 0, 0), (0.5, 0, 0.5)),    # h = 0.5
    (SU_COL, (1.2, 0, 0), (0.8, 0, 0.2)),    # h = 0.8
    (SU_COL, (1.8, 0, 0), (0.2, 0, 0.8)),    # h = 0.2
    (SU_COL, (-1, 0, 0), RED),               # h = 1
    (SU_COL, (5, 0, 0), BLUE),               # h = 0
]


@pytest.mark.parametrize("src, pts, expected", group(COLOURS))
def test_boolean_colour(src, pts, expected):
    check_colors(src, pts, expected)


# ---------------------------------------------------------------------------------- errors
@pytest.mark.parametrize("src, line, col", [
    ("smooth_union(-1) { sphere; box; }", 1, 14),
    ("smooth_intersection(-0.5) { sphere; box; }", 1, 21),
    ("smooth_difference(k = -1) { sphere; box; }", 1, (19, 23)),
    ("sphere;\nsmooth_union(-2) {\n  sphere;\n  box;\n}", 2, 14),
])
def test_negative_k_error(src, line, col):
    assert_error_at(src, line, col)


@pytest.mark.parametrize("src, line, cols", [
    ("union { }", 1, (1, 7)),
    ("difference { }", 1, (1, 12)),
    ("smooth_union(0.5) { }", 1, (1, 19)),
    ("union { let a = 1; }", 1, (1, 7)),     # a block with no shapes
])
def test_empty_block_error(src, line, cols):
    assert_error_at(src, line, cols)


@pytest.mark.parametrize("src, lines", [
    ("circle(1); sphere(1);", (1,)),
    ("union { circle(1); sphere(1); }", (1,)),
    ("circle(1);\nsphere(1);", (1, 2)),
    ("difference { box(1); rect((1,1)); }", (1,)),
])
def test_mixing_2d_and_3d_error(src, lines):
    d = load_error(src)[0]
    assert d.span.line in lines
