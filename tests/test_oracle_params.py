"""Oracle tests of run-time parameters (docs/language.md, Statements and Compile time and run time): default values, overrides through
``eval(points, params=...)``, vector params, params in transforms, in smooth k, in a numeric
``?:``; loading from a path; and the errors of params used where a compile-time count is needed."""

import pathlib

import numpy as np
import pytest
from numpy.testing import assert_allclose

try:
    from .oracle_helpers import (SQ5, assert_error_at, check_color, check_many, group,
                                 load_error, names)
except ImportError:  # tests/ is not a package
    from oracle_helpers import (SQ5, assert_error_at, check_color, check_many, group,
                                load_error, names)

import sdflang

P_R = "param r = 1 in 0.5 .. 3; sphere(r);"
P_TRANSLATE = "param c = (1,0,0); translate(c) sphere(1);"
P_ROT = "param a = 0; rotate(z = a) box((2,1,1));"
P_SU = "param k = 1; smooth_union(k) { sphere(1); translate(3,0,0) sphere(1); }"
P_SD = "param k = 1; smooth_difference(k) { sphere(1); translate(1,0,0) sphere(1); }"
P_TWO = "param a = 1; param b = 3; union { sphere(a); translate(b,0,0) sphere(a); }"

PARAMS = [
    # (source, point, params or None for the defaults, expected)
    (P_R, (2, 0, 0), None, 1.0),
    (P_R, (2, 0, 0), {"r": 2.0}, 0.0),
    (P_R, (0, 0, 0), {"r": 0.5}, -0.5),
    (P_R, (0, 0, -1), {"r": 3}, -2.0),
    ("param r = 1 + 0.5; sphere(r);", (0, 0, 0), None, -1.5),
    # vector params
    (P_TRANSLATE, (1, 0, 0), None, -1.0),
    (P_TRANSLATE, (0, 2, 0), {"c": (0.0, 2.0, 0.0)}, -1.0),
    (P_TRANSLATE, (1, 0, 0), {"c": (0.0, 2.0, 0.0)}, SQ5 - 1),
    ("param c = (1,2,3); sphere(c.y);", (0, 0, 0), None, -2.0),
    ("param c = (1,2,3); sphere(c.y);", (0, 0, 0), {"c": (1.0, 0.5, 3.0)}, -0.5),
    ("param x = 0; translate(x, 0, 0) sphere(1);", (-2.5, 0, 0), {"x": -2.5}, -1.0),
    # params in transforms
    (P_ROT, (0, 1.5, 0), None, 1.0),
    (P_ROT, (0, 1.5, 0), {"a": 90.0}, 0.5),
    (P_ROT, (0, 1.5, 0), {"a": -90.0}, 0.5),
    (P_ROT, (1.5, 0, 0), None, 0.5),
    (P_ROT, (1.5, 0, 0), {"a": 90.0}, 1.0),
    ("param a = 90; rotate(angle = a, axis = (0,0,1)) translate(2,0,0) sphere(0.5);",
     (0, 2, 0), None, -0.5),
    ("param a = 90; rotate(angle = a, axis = (0,0,1)) translate(2,0,0) sphere(0.5);",
     (-2, 0, 0), {"a": 180.0}, -0.5),
    ("param s = 1; scale(s) sphere(1);", (4, 0, 0), None, 3.0),
    ("param s = 1; scale(s) sphere(1);", (4, 0, 0), {"s": 2.0}, 2.0),
    ("param w = 2; box((w, 1, 1));", (3, 0, 0), None, 2.0),
    ("param w = 2; box((w, 1, 1));", (3, 0, 0), {"w": 4.0}, 1.0),
    ("param c = 2; repeat((c,0,0)) sphere(0.5);", (-2.9, 0, 0), None, 0.4),
    ("param c = 2; repeat((c,0,0)) sphere(0.5);", (-2.9, 0, 0), {"c": 3.0}, -0.4),
    # params in smooth k, including k = 0 at run time (the hard operation, no 0/0)
    (P_SU, (1.5, 0, 0), None, 0.25),
    (P_SU, (1.5, 0, 0), {"k": 2.0}, 0.0),
    (P_SU, (1.5, 0, 0), {"k": 0.0}, 0.5),
    (P_SU, (1.2, 0, 0), {"k": 0.0}, 0.2),
    (P_SD, (-0.5, 0, 0), None, -0.25),
    (P_SD, (-0.5, 0, 0), {"k": 0.0}, -0.5),
    # numeric ?: with a param-dependent condition
    ("param big = 0; sphere(big > 0.5 ? 2 : 1);", (3, 0, 0), None, 2.0),
    ("param big = 0; sphere(big > 0.5 ? 2 : 1);", (3, 0, 0), {"big": 1.0}, 1.0),
    ("param t = 0.2; sphere(t < 0.5 && t > 0 ? t + 1 : 3);", (0, 0, 0), None, -1.2),
    ("param t = 0.2; sphere(t < 0.5 && t > 0 ? t + 1 : 3);", (0, 0, 0), {"t": 0.7}, -3.0),
    ("param t = 0.2; sphere(t < 0.5 && t > 0 ? t + 1 : 3);", (0, 0, 0), {"t": -1.0}, -3.0),
    ("param side = 1; translate(side >= 0 ? 2 : -2, 0, 0) sphere(1);", (2, 0, 0), None, -1.0),
    ("param side = 1; translate(side >= 0 ? 2 : -2, 0, 0) sphere(1);", (2, 0, 0),
     {"side": -1.0}, 3.0),
    # expressions, functions, let and def over params
    ("param r = 1; sphere(2*r + 0.5);", (0, 0, 0), None, -2.5),
    ("param r = 1; sphere(2*r + 0.5);", (0, 0, 0), {"r": 0.25}, -1.0),
    ("param r = 1; sphere(max(r, 1.5));", (0, 0, 0), None, -1.5),
    ("param r = 1; sphere(max(r, 1.5));", (0, 0, 0), {"r": 2.0}, -2.0),
    ("param r = 1; let rr = r * 3; sphere(rr);", (0, 0, 0), {"r": 0.5}, -1.5),
    ("param q = 1; def ball(r) = sphere(r); ball(q + 1);", (0, 0, 0), None, -2.0),
    ("param q = 1; def ball(r) = sphere(r); ball(q + 1);", (0, 0, 0), {"q": 0.5}, -1.5),
    # several params, one overridden
    (P_TWO, (3, 0, 0), None, -1.0),
    (P_TWO, (3, 0, 0), {"b": 5.0}, 1.0),
    (P_TWO, (3, 0, 0), {"a": 2.0}, -2.0),
]


@pytest.mark.parametrize("src, pts, expected, params",
                         group([(src, p, e, params) for src, p, params, e in PARAMS]))
def test_param(src, pts, expected, params):
    check_many(src, pts, expected, params=params)


def test_override_does_not_stick():
    scene = sdflang.load(P_R)
    pts = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    assert_allclose(scene.eval(pts, params={"r": 2.0}), [0.0, -2.0], rtol=0, atol=1e-12)
    assert_allclose(scene.eval(pts), [1.0, -1.0], rtol=0, atol=1e-12)


@pytest.mark.parametrize("params, expected", [
    (None, (1.0, 0.0, 0.0)),
    ({"g": 1.0}, (1.0, 1.0, 0.0)),
])
def test_param_in_colour(params, expected):
    check_color("param g = 0; color(1, g, 0) sphere;", (0, 0, 0), expected, params=params)


def test_load_from_path(tmp_path):
    f = tmp_path / "scene.sdf"
    f.write_text("param r = 1;\nsphere(r);\n")
    scene = sdflang.load(pathlib.Path(f))
    assert scene.dim == 3
    pts = np.array([[3.0, 0.0, 0.0]])
    assert_allclose(scene.eval(pts), [2.0], rtol=0, atol=1e-12)
    assert_allclose(scene.eval(pts, params={"r": 2.5}), [0.5], rtol=0, atol=1e-12)


def test_load_from_path_error_span(tmp_path):
    f = tmp_path / "bad.sdf"
    f.write_text("// a comment\nsphere(1);\n  box(1, 0.6);\n")
    with pytest.raises(sdflang.SdfError) as info:
        sdflang.load(f)
    d = info.value.diagnostics[0]
    assert (d.span.line, d.span.col) == (3, 10)


# ---------------------------------------------------------------------------------- errors
@pytest.mark.parametrize("src, name, line, cols", [
    ("param n = 3; repeat_polar(n) sphere;", "n", 1, (27,)),
    ("param zork = 3; repeat_polar(zork) sphere;", "zork", 1, (30,)),
    ("param cnt = 2; repeat((2,0,0), (cnt,1,1)) sphere;", "cnt", 1, (32, 33)),
    ("param m = 3;\nfor i in range(m) sphere;", "m", 2, (10, 16)),
])
def test_param_as_count_is_an_error_naming_it(src, name, line, cols):
    d = assert_error_at(src, line, cols)
    assert names(d.message, name), f"the message {d.message!r} does not name {name!r}"


def test_param_condition_selecting_shapes_is_an_error():
    d = load_error("param t = 0; t > 0 ? sphere : box;")[0]
    assert d.span.line == 1


def test_param_redefined_in_same_scope_is_an_error():
    d = load_error("param r = 1;\nsphere(r);\nparam r = 2;")[0]
    assert d.span.line == 3
