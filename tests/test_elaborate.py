"""Elaboration: scopes, defs, imports, settings, params kept symbolic, sharing, limits."""
from __future__ import annotations

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang.ir import Sym, node_count


def err(src: str) -> dg.Diagnostic:
    with pytest.raises(sdflang.SdfError) as e:
        sdflang.load(src)
    return e.value.diagnostics[0]


def test_settings_are_stored_with_defaults():
    s = sdflang.load("camera(eye = (1, 2, 3), fov = 60); render(width = 320, shadows = hard, ao = false);"
                     "light((0, -1, 0)); light(position = (1, 1, 1), intensity = 2); "
                     "background(top = (0, 0, 1), bottom = (1, 1, 1)); sphere;")
    st = s.settings
    assert st.camera == {"eye": (1.0, 2.0, 3.0), "target": (0.0, 0.0, 0.0),
                         "up": (0.0, 1.0, 0.0), "fov": 60.0}
    assert st.render.width == 320 and st.render.height == 360
    assert st.render.shadows == "hard" and st.render.ao is False
    assert st.render.epsilon == 1e-4 and st.render.max_steps == 256
    kinds = [(li.kind, li.vector, li.intensity) for li in st.all_lights()]
    assert kinds == [("directional", (0.0, -1.0, 0.0), 1.0), ("point", (1.0, 1.0, 1.0), 2.0)]
    assert st.background == ((0.0, 0.0, 1.0), (1.0, 1.0, 1.0))


def test_default_light_and_background():
    st = sdflang.load("sphere;").settings
    assert [(li.kind, li.vector) for li in st.all_lights()] == [("directional", (-0.5, -1.0, -0.4))]
    assert st.camera["eye"] == (0.0, 2.0, 6.0) and st.camera["fov"] == 45.0


@pytest.mark.parametrize("src, code", [
    ("camera(fov = 0); sphere;", "E014"),
    ("camera(eye = (0, 0, 0), target = (0, 0, 0)); sphere;", "E014"),
    ("camera(eye = (0, 5, 0), target = (0, 0, 0)); sphere;", "E014"),  # up parallel to view
    ("render(width = 0); sphere;", "E014"),
    ("render(aa = 1.5); sphere;", "E014"),
    ("render(shadows = blurry); sphere;", "E014"),
    ("light((0, 0, 0)); sphere;", "E014"),
    ("render(); render(); sphere;", "E019"),
])
def test_invalid_settings(src, code):
    assert err(src).code == code


def test_repeated_subscenes_are_shared():
    s = sdflang.load("let s = translate(1, 0, 0) sphere(0.5);"
                     "union { s; rotate(y = 90) s; translate(1, 0, 0) sphere(0.5); }")
    union = s.root
    a, b, c = union.children
    assert a is c and b.children[0] is a
    assert node_count(s.root) == 4  # sphere, translate, rotate, union


def test_params_stay_symbolic_and_evaluate():
    s = sdflang.load("param r = 1 in 0.5 .. 3; param c = (1, 0, 0); translate(c * 2) sphere(r * 2);")
    translate = s.root
    assert all(isinstance(x, Sym) for x in translate.args[0][:1])
    p = [[2.0, 0.0, 0.0]]
    assert s.eval(p)[0] == pytest.approx(-2.0)
    assert s.eval(p, params={"r": 0.5, "c": (0, 0, 0)})[0] == pytest.approx(1.0)


def test_param_values_are_validated():
    s = sdflang.load("param r = 1 in 0 .. 3; sphere(r - 0.5);")
    with pytest.raises(sdflang.SdfError) as e:
        s.eval([[0, 0, 0]], params={"r": 5})
    assert isinstance(e.value.diagnostics[0], dg.UsageErr)
    with pytest.raises(sdflang.SdfError) as e:
        s.eval([[0, 0, 0]], params={"r": 0.25})  # radius -0.25: the argument becomes invalid
    d = e.value.diagnostics[0]
    assert isinstance(d, dg.InvalidValue) and (d.span.line, d.span.col) == (1, 31)
    with pytest.raises(sdflang.SdfError) as e:
        s.eval([[0, 0, 0]], params={"q": 1})
    assert "no param `q`" in e.value.diagnostics[0].message


def test_param_default_must_be_valid():
    assert err("param r = -1; sphere(r);").code == "E014"
    assert err("param r = 5 in 0 .. 3; sphere(r);").code == "E014"


def test_scopes_shadow_and_redefine():
    s = sdflang.load("let r = 1; union { let r = 2; sphere(r); }")
    assert s.eval([[0, 0, 0]])[0] == -2
    assert err("let r = 1; let r = 2;").code == "E011"
    # built-in names may be shadowed by user names
    s = sdflang.load("let sphere = box(2); sphere;")
    assert s.eval([[0, 0, 0]])[0] == -1


def test_defs_see_later_defs_and_defaults_see_earlier_params():
    s = sdflang.load("def f(a, b = a * 2) = g(b); def g(r) = sphere(r); f(1);")
    assert s.eval([[0, 0, 0]])[0] == -2
    s = sdflang.load("def ring(n, r = 1) { for i in range(n) rotate(y = i * 360 / n) translate(r, 0, 0) sphere(0.1); }"
                     "ring(4, r = 2);")
    assert s.eval([[0, 0, 2]])[0] == pytest.approx(-0.1)


def test_recursion_ending_at_compile_time():
    s = sdflang.load("def stack(n) = n <= 0 ? sphere(0.5) : union { sphere(0.5); translate(0, 1, 0) stack(n - 1); };"
                     "stack(10);")
    assert s.eval([[0, 10, 0]])[0] == pytest.approx(-0.5)
    assert err("def f(n) = f(n + 1); f(0);").code == "E021"


def test_conditionals_on_params():
    s = sdflang.load("param t = 0; sphere(t > 0.5 ? 2 : 1);")
    assert s.eval([[0, 0, 0]])[0] == -1
    assert s.eval([[0, 0, 0]], params={"t": 1})[0] == -2
    d = err("param t = 0; t > 0.5 ? sphere : box;")
    assert d.code == "E015" and "`t`" in d.message


def test_imports_bring_names_not_shapes(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "parts.sdf").write_text(
        "let big = 2; def ball(r = big) = sphere(r); param k = 0.5; box(100); camera(fov = 10);")
    main = tmp_path / "main.sdf"
    main.write_text('import "lib/parts.sdf"; ball; translate(0, k, 0) sphere(0.1);')
    s = sdflang.load(main)
    assert s.eval([[0, 0, 0]])[0] == -2  # box(100) was not brought in
    assert "k" in s.params and s.settings.camera["fov"] == 45.0


def test_import_cycles_and_missing_files(tmp_path):
    (tmp_path / "a.sdf").write_text('import "b.sdf"; let a = 1;')
    (tmp_path / "b.sdf").write_text('import "a.sdf"; let b = 1;')
    (tmp_path / "m.sdf").write_text('import "a.sdf"; sphere;')
    with pytest.raises(sdflang.SdfError) as e:
        sdflang.load(tmp_path / "m.sdf")
    assert any("cycle" in d.message for d in e.value.diagnostics)
    (tmp_path / "n.sdf").write_text('import "nope.sdf"; sphere;')
    with pytest.raises(sdflang.SdfError) as e:
        sdflang.load(tmp_path / "n.sdf")
    assert e.value.diagnostics[0].code == "E020"


def test_loop_iteration_cap_is_per_file():
    assert err("for i in range(100001) sphere;").code == "E003"
    d = err("for i in range(60000) let a = i; for j in range(60000) let b = j;")
    assert d.code == "E003" and d.span.line == 1 and d.span.col > 30


def test_several_independent_errors_are_reported():
    with pytest.raises(sdflang.SdfError) as e:
        sdflang.load("let a = spher(1);\nsphere(-1);\nbox(1, 0.6);\nlet b = a + 1;\ncube;")
    lines = [d.span.line for d in e.value.diagnostics]
    assert lines == [1, 2, 3, 5]  # line 4 uses the failed `a`: no cascade


def test_round_is_function_and_modifier():
    s = sdflang.load("let r = round(0.6); round(0.25) sphere(r);")
    assert s.eval([[0, 0, 0]])[0] == pytest.approx(-1.25)


def test_modifiers_are_values_and_compose():
    s = sdflang.load("let lift = translate(0, 1, 0) scale(2); lift sphere(1);")
    assert s.eval([[0, 1, 0]])[0] == pytest.approx(-2)
    assert s.eval([[0, 4, 0]])[0] == pytest.approx(1)


def test_2d_scene_and_mixing():
    s = sdflang.load("circle(1); translate((3, 0)) rect(2);")
    assert s.dim == 2
    assert np.allclose(s.eval([[0, 0], [3, 0]]), [-1, -1])
    assert err("circle(1); sphere(1);").code == "E017"
    assert err("extrude(1) sphere;").code == "E017"


def test_failing_recursion_stops_at_once():
    import time
    t = time.perf_counter()
    d = err("def t(d) = d > 0 ? union { t(d - 1); t(d + 1); } : sphere; t(1);")
    assert d.code == "E021" and "`t`" in d.message
    assert time.perf_counter() - t < 5


def test_shared_exponential_expansion_is_capped():
    d = err("def f(n) = n < 1 ? sphere : union { f(n - 1); translate(1, 0, 0) f(n - 1); };\nf(21);")
    assert d.code == "E003" and "`f`" in d.message and d.span.line == 2


def test_polygon_sizes_are_capped():
    assert err("regular_polygon(1e9);").code == "E014"
    pts = ", ".join(f"({i}, {i % 2})" for i in range(4097))
    assert err(f"polygon([{pts}]);").code == "E014"


def test_byte_order_mark_in_text_is_ignored():
    assert sdflang.load("\ufeffsphere(2);").eval([[0, 0, 0]])[0] == -2


def test_param_values_making_an_argument_infinite_are_errors():
    s = sdflang.load("param p = 2; sphere(1 / (p - 1));")
    with pytest.raises(sdflang.SdfError) as e:
        s.eval([[0, 0, 0]], params={"p": 1})
    assert "finite" in e.value.diagnostics[0].message


@pytest.mark.parametrize("src", ["f(;", "box(;"])
def test_unexpected_semicolon_in_a_call_is_not_about_strings(src):
    d = err(src)
    assert d.code == "E001" and "string" not in d.message


@pytest.mark.parametrize("src, where, message", [
    # a call no form fits reports the form it came nearest to (binding by position is a fast
    # path; its diagnostics are the general path's)
    ("translate(1, 2, 3, 4) sphere;", (1, 20),
     "too many arguments: `translate` takes at most 3 arguments"),
    ("rotate(1, 2, angle = 3) sphere;", (1, 8),
     "too many arguments: `rotate` takes at most 0 arguments by position"),
    ("translate(true) sphere;", (1, 11),
     "the argument `v` of `translate` must be a vec2 or vec3, not a bool"),
    ("box(size = 1, 2);", (1, 15), "a positional argument cannot follow a named one"),
    ("stripes(axis = w) sphere;", (1, 16), "`w` is not one of `x`, `y`, `z`"),
    ("sphere(-1);", (1, 8), "the argument `r` of `sphere` must be greater than 0"),
])
def test_binding_diagnostics_of_the_nearest_form(src, where, message):
    with pytest.raises(sdflang.SdfError) as e:
        sdflang.load(src)
    d = e.value.diagnostics[0]
    assert (d.span.line, d.span.col) == where and d.message == message
