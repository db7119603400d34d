"""Rendering a scene with either back end: settings merged with overrides, supersampling, AOVs.

`aa = N` traces N x N samples per pixel on a regular grid (the image at N times the size, each
N x N block averaged); the AOVs come from a separate pass of the pixel-centre rays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np


@dataclass
class Rendered:
    rgba: np.ndarray  # (H, W, 4) linear RGB and coverage A
    aov: np.ndarray | None  # (H, W, 5): t (inf on a miss), normal xyz, steps
    seconds: float
    device: str
    settings: dict


def merged_settings(scene, **overrides) -> dict:
    st = dict(scene.settings.render)
    for k, v in overrides.items():
        if v is not None:
            st[k] = v
    return st


def _downsample(img: np.ndarray, n: int) -> np.ndarray:
    if n == 1:
        return img
    h, w, c = img.shape
    return img.reshape(h // n, n, w // n, n, c).mean(axis=(1, 3))


def render(scene, *, width=None, height=None, aa=None, params=None, backend="opencl",
           aov=False, device=None, progress=None, **settings) -> Rendered:
    """Render `scene`; returns linear RGBA (and the AOVs when `aov`)."""
    st = merged_settings(scene, width=width, height=height, aa=aa, **settings)
    w, h, n = int(st["width"]), int(st["height"]), int(st["aa"])
    values = scene.param_values(params)
    t0 = time.perf_counter()
    if backend == "python":
        from .deep import run_deep
        from .oracle import trace

        rgba, aovs = run_deep(trace.render, scene, w * n, h * n, values, st)
        if n > 1 and aov:
            _, aovs = run_deep(trace.render, scene, w, h, values, st)
        dev = "python (numpy float64 oracle)"
    elif backend == "opencl":
        from .opencl import runtime

        frame = runtime.render(scene, w * n, h * n, values, st, device, progress,
                               aov=aov and n == 1)
        rgba, aovs = frame.rgba, frame.aov
        if n > 1 and aov:
            aovs = runtime.render(scene, w, h, values, st, device).aov
        dev = runtime.get_runtime(device).describe()
    else:
        raise ValueError(f"unknown back end `{backend}`")
    rgba = _downsample(rgba, n)
    from .shading import tone

    rgba = np.concatenate([tone(rgba[..., :3], float(st["exposure"]), st["tonemap"]),
                           rgba[..., 3:]], axis=-1).astype(rgba.dtype)
    return Rendered(rgba, aovs if aov else None, time.perf_counter() - t0, dev, st)
