"""The `meta` of a bake: what `sdflang render BAKE.npz` needs of the scene that was baked, its
settings resolved for the params (docs/geometry.md, "The bake file"):

| key | what |
|---|---|
| `scene` | the scene's name (its file name as given) |
| `source_sha256` | the sha256 of the scene's source text (UTF-8) |
| `params` | {name: [components]}: every param's value the bake used |
| `backend`, `device`, `engine` | what evaluated the field |
| `camera` | {eye: [x, y, z], target: [...], up: [...], fov: degrees} |
| `lights` | [{kind: "directional" or "point", vector: [...], color: [r, g, b], intensity}] (vector: the direction the light travels, or the position; the default light when the scene names none) |
| `background` | {top: [r, g, b], bottom: [r, g, b]} (linear RGB) |
| `render` | {name: value}: every render setting (settings.RenderSettings), resolved |
| `given` | the settings the scene sets itself (camera, light, background, render) |
"""
from __future__ import annotations

import hashlib

from ..ir import eval_sym


def _num(x, params, memo) -> float:
    return float(eval_sym(x, params, memo))


def _vec(v, params, memo) -> list:
    return [_num(x, params, memo) for x in v]


def settings_meta(scene, values: dict) -> dict:
    """The scene's settings resolved for the param values `values` (Scene.param_values)."""
    st, memo = scene.settings, {}
    cam = st.camera
    camera = {k: _vec(cam[k], values, memo) for k in ("eye", "target", "up")}
    camera["fov"] = _num(cam["fov"], values, memo)
    lights = [{"kind": li.kind, "vector": _vec(li.vector, values, memo),
               "color": _vec(li.color, values, memo),
               "intensity": _num(li.intensity, values, memo)} for li in st.all_lights()]
    top, bottom = st.background
    render = dict(st.render.resolved(values).items())
    return {"camera": camera, "lights": lights,
            "background": {"top": _vec(top, values, memo), "bottom": _vec(bottom, values, memo)},
            "render": render, "given": sorted(st.given)}


def bake_meta(scene, values: dict, field) -> dict:
    """The whole `meta` of a bake of `scene` with the param values `values` by `field`."""
    sha = hashlib.sha256(scene.source.text.encode()).hexdigest()
    return {"scene": scene.source.name, "source_sha256": sha,
            "params": {k: [float(x) for x in v] for k, v in values.items()},
            "backend": field.backend, "device": device_of(field),
            "engine": getattr(field, "engine", "") or "", **settings_meta(scene, values)}


def device_of(field) -> str:
    """The device's description, as render's note gives it."""
    if field.backend != "opencl":
        return "python (numpy float64 oracle)"
    from ..opencl.runtime import get_runtime

    return get_runtime(field.device).describe()
