"""The whole OpenCL program of a scene: the hand-written library and tracer around the
generated scene functions, and the uniform buffer that feeds it."""
from __future__ import annotations

import numpy as np

from ..ir import eval_sym
from ..resources import read_text
from ..shading import AMBIENT, SHADOW_MODES, SHADOW_SOFTNESS, camera_basis, lights, vec
from .codegen import SCENE_BASE, Emitted, emit_scene

LIBRARY = ("prelude.cl", "sdf.cl", "ops.cl")
TRACER = "trace.cl"
LIGHT_BASE, LIGHT_STRIDE = 32, 8
PACKET = (8, 2, 3)  # TX, TY, packets per work-item (PERFORMANCE.md)


def scene_code(scene) -> Emitted:
    cached = getattr(scene, "_emitted", None)
    if cached is None:
        cached = emit_scene(scene.root, scene.dim)
        scene._emitted = cached
    return cached


def full_source(scene, header: str = "") -> str:
    """One self-contained OpenCL C text: library, scene, tracer and kernels."""
    parts = [header] if header else []
    for name in LIBRARY:
        parts.append(f"// ---- kernels/{name}\n" + read_text("kernels", name))
    parts.append("// ---- the scene\n" + scene_code(scene).source)
    parts.append(f"// ---- kernels/{TRACER}\n" + read_text("kernels", TRACER))
    return "\n".join(parts)


def uniforms(scene, params: dict, render: dict) -> np.ndarray:
    """The uniform buffer U (float32): the tracer's header (kernels/trace.cl) then the scene's
    param-dependent slots."""
    code = scene_code(scene)
    u = np.zeros(SCENE_BASE + len(code.slots), dtype=np.float64)
    st = scene.settings
    if scene.dim == 3:
        eye, fwd, right, up, tan_half = camera_basis(st, params)
        u[0:3], u[3:6], u[6:9], u[9:12], u[12] = eye, fwd, right, up, tan_half
    u[13] = render["epsilon"]
    u[14] = render["max_distance"]
    u[15] = SHADOW_MODES[render["shadows"]]
    u[16] = SHADOW_SOFTNESS
    u[17] = AMBIENT
    memo: dict = {}
    top, bottom = st.background
    u[18:21] = vec(top, params, memo)
    u[21:24] = vec(bottom, params, memo)
    ls = lights(st, params) if scene.dim == 3 else []
    u[24] = len(ls)
    for i, (kind, v, rgb) in enumerate(ls):
        base = LIGHT_BASE + i * LIGHT_STRIDE
        u[base], u[base + 1:base + 4], u[base + 4:base + 7] = kind, v, rgb
    for i, x in enumerate(code.slots):
        u[SCENE_BASE + i] = float(eval_sym(x, params, memo))
    return u.astype(np.float32)
