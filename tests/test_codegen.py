"""The generated OpenCL text: golden files, determinism, mangling, literals (no device)."""
from __future__ import annotations

import numpy as np
import pytest

import sdflang
from sdflang.opencl.codegen import SCENE_BASE, emit_scene, lit
from sdflang.opencl.program import full_source

from conftest import EXAMPLES, ROOT, check_golden

GOLDEN = ROOT / "tests" / "golden" / "cl"


@pytest.mark.parametrize("name", ["primitives", "booleans", "params", "materials", "flat2d"])
def test_emitted_scene_code_matches_golden(name, bless):
    scene = sdflang.load(ROOT / "examples" / f"{name}.sdf")
    check_golden(GOLDEN / f"{name}.cl", emit_scene(scene.root, scene.dim).source, bless)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_emission_is_deterministic(path):
    a = sdflang.load(path)
    b = sdflang.load(path)
    assert full_source(a) == full_source(b)


@pytest.mark.parametrize("x", [0.1, 1.0, -2.5, 1e-5, 3.4e38, 1 / 3, 123456789.0, -0.0])
def test_literals_read_back_as_the_same_float32(x):
    text = lit(x)
    assert text.endswith("f") or text.endswith("f)")
    assert np.float32(float(text.strip("()").rstrip("f"))) == np.float32(x)


def test_params_are_uniform_slots_not_literals():
    scene = sdflang.load("param r = 1.2345; sphere(r * 2);")
    code = emit_scene(scene.root, scene.dim)
    assert "2.469" not in code.source and f"U[{SCENE_BASE}]" in code.source
    assert len(code.slots) == 1


def test_repeated_subscene_is_emitted_once():
    scene = sdflang.load("let s = translate(1, 2, 3) sphere(0.5); union { s; s; box; }")
    code = emit_scene(scene.root, scene.dim).source
    dist = code.split("FN VT scene_mat")[0]
    assert dist.count("sd_sphere") == 1
