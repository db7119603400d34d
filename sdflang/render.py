"""Rendering a scene's field (field.Field, either back end: each traces its own frames):
settings merged with overrides, supersampling, AOVs, debug views.

`aa = N` traces N x N samples per pixel on a regular grid (the image at N times the size, each
N x N block averaged); the AOVs come from a separate pass of the pixel-centre rays.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from . import spec


@dataclass
class Rendered:
    rgba: np.ndarray  # (H, W, 4) linear RGB and coverage A
    aov: np.ndarray | None  # (H, W, 5): t (inf on a miss), normal xyz, steps
    seconds: float
    device: str
    settings: object  # the RenderSettings used, resolved for the params
    display: bool = False  # a debug view: display values, not linear light
    engine: str = ""  # OpenCL: "compiled" or "tape"


def merged_settings(scene, params: dict | None = None, **overrides):
    """The scene's RenderSettings with `overrides` (None: the scene's value), validated
    (SdfError), resolved for the param values `params` (default: the params' defaults). A width
    given without a height (or a height without a width) keeps the scene's aspect ratio."""
    base = scene.settings.render
    st = base.overridden(**overrides)
    w, h = overrides.get("width"), overrides.get("height")
    if w is not None and h is None:
        st = st.overridden(height=_follow(st.width * base.height / base.width, "height", w))
    elif h is not None and w is None:
        st = st.overridden(width=_follow(st.height * base.width / base.height, "width", h))
    return st.resolved(scene.param_values() if params is None else params)


MAX_FOLLOWING_SIDE = spec.MAX_SIDE  # the limit of render(width, height), --width and --height


def _follow(size: float, side: str, given) -> int:
    """The side that follows the aspect ratio: at least 1 pixel, at most MAX_FOLLOWING_SIDE."""
    n = max(1, round(size))
    if n > MAX_FOLLOWING_SIDE:
        from . import diagnostics as dg

        raise dg.SdfError([dg.UsageErr(None, f"keeping the scene's aspect ratio, {given} makes "
                                       f"the {side} {n} pixels (at most {MAX_FOLLOWING_SIDE})",
                                       help=f"give the {side} too")])
    return n


def _check_numbers(rgba: np.ndarray) -> None:
    """SdfError when a pixel is not a number: what overflowing float32 arithmetic makes of a
    scene whose lights, colours or exposure are near float32's limit (every value that reaches
    a kernel is within it: float32.py)."""
    bad = int(np.count_nonzero(np.isnan(rgba)))
    if bad:
        from . import diagnostics as dg

        raise dg.SdfError([dg.ArithmeticErr(None, f"{bad} values of the image are not a number "
                                            "(NaN): the scene's values overflow float32",
                                            help="lights, colours and exposure far above 1 "
                                            "overflow first")])


def _downsample(img: np.ndarray, n: int) -> np.ndarray:
    """The mean of each n x n block, summed in row-major order of the block (a strided add per
    sample: several times faster than a mean over two axes)."""
    if n == 1:
        return img
    h, w, c = img.shape
    blocks = img.reshape(h // n, n, w // n, n, c)
    out = blocks[:, 0, :, 0].copy()
    for i in range(n):
        for j in range(n):
            if i or j:
                out += blocks[:, i, :, j]
    out *= 1.0 / (n * n)
    return out


VIEWS = ("beauty", "normals", "depth", "steps", "material")


def frame_work(scene, width: int, height: int, params: dict, render_settings) -> float:
    """Rays times (1 + shadow-casting lights): a frame's work, by which OpenCL's `auto` engine
    chooses (opencl/program.COMPILE_FROM_WORK)."""
    shadowed = 0
    if scene.dim == 3 and render_settings.shadows != "none":
        from .shading import lights

        shadowed = len(lights(scene.settings, params))
    return float(width * height * (1 + shadowed))


def view_image(view: str, field, rgba, aov, st, rows=None) -> np.ndarray:
    """A debug view (H, W, 4) made from the pixel-centre AOVs, the same for both back ends, in
    display values (written without sRGB encoding): normals as 0.5 + 0.5*n, depth as
    1 - log(1 + t)/log(1 + t_far) (t_far the farthest hit), steps as a blue-to-red heat map of
    steps/max_steps, material as the unlit material colour (from `field`, a field.Field)."""
    scene, params = field.scene, field.values
    hit = aov[..., 0] < np.inf
    out = np.zeros(rgba.shape, dtype=np.float64)
    out[..., 3] = hit
    if view == "normals":
        out[..., :3] = np.where(hit[..., None], 0.5 + 0.5 * aov[..., 1:4], 0.0)
    elif view == "depth":
        t = np.where(hit, aov[..., 0], 0.0)
        far = t.max() if hit.any() else 1.0
        out[..., :3] = np.where(hit, 1.0 - np.log1p(t) / max(np.log1p(far), 1e-30), 0.0)[..., None]
    elif view == "steps":
        s = np.clip(aov[..., 4] / float(st.max_steps), 0.0, 1.0)
        out[..., 0] = np.clip(2 * s, 0, 1)
        out[..., 1] = np.clip(2 - np.abs(4 * s - 2), 0, 1) * 0.8
        out[..., 2] = np.clip(1 - 2 * s, 0, 1)
        out[..., 3] = 1.0
    elif view == "material":
        idx = np.nonzero(hit.ravel())[0]
        if len(idx) and scene.dim == 3:
            from .oracle.trace import primary_rays

            h, w = hit.shape
            eye, dirs = primary_rays(scene.settings, params, w, st.height if rows else h)
            if rows:  # a band's rows of the frame's rays
                dirs = dirs.reshape(st.height, w, 3)[rows[0]:rows[1]].reshape(-1, 3)
            p = eye + dirs[idx] * aov[..., 0].ravel()[idx, None]
            flat = out[..., :3].reshape(-1, 3)
            flat[idx] = field.color(p)
        elif len(idx):
            out[..., :3] = np.where(hit[..., None], rgba[..., :3], 0.0)
    else:
        raise ValueError(f"unknown view `{view}` (one of {', '.join(VIEWS)})")
    return out.astype(rgba.dtype)


def render(scene, *, width=None, height=None, aa=None, params=None, backend="opencl",
           aov=False, device=None, progress=None, view="beauty", engine=None, rows=None,
           **settings) -> Rendered:
    """Render `scene`; returns linear RGBA (and the AOVs when `aov`), or a debug `view`.
    `settings` override the scene's render settings (settings.RenderSettings; SdfError for an
    unknown one or a bad value); `engine` (OpenCL only): auto, compiled or tape; `rows`
    (y0, y1): only those rows of the image (render_field)."""
    from .field import field_of
    from .scene import BACKENDS

    if view not in VIEWS:
        raise ValueError(f"unknown view `{view}` (one of {', '.join(VIEWS)})")
    if backend not in BACKENDS:
        raise ValueError(f"unknown back end `{backend}`")
    values = scene.param_values(params)
    st = merged_settings(scene, values, width=width, height=height,
                         aa=aa if view == "beauty" else 1, **settings)
    work = frame_work(scene, st.width * st.aa, st.height * st.aa, values, st)
    field = field_of(scene, values, backend, device, engine, work=work, frames=True)
    return render_field(field, st, aov=aov, progress=progress, view=view, rows=rows)


def render_field(field, st, aov: bool = False, progress=None, view: str = "beauty",
                 rows: tuple[int, int] | None = None) -> Rendered:
    """Render the scene of `field` (field.Field) with its params and the resolved render
    settings `st`: what `render` does once it has the field. `rows` (y0, y1): only the image's
    rows y0 <= y < y1 (a band: Rendered.rgba is (y1 - y0, W, 4)), each pixel the same as in
    the whole image — a frame cut in bands and put together is the frame (cluster.py). Debug
    views other than the depth view (whose scale is the frame's farthest hit) allow bands."""
    h0 = st.height
    if rows is not None:
        rows = (int(rows[0]), int(rows[1]))
        if not 0 <= rows[0] < rows[1] <= h0:
            raise ValueError(f"rows {rows[0]}..{rows[1]} are not a band of an image {h0} high")
        if view == "depth":
            raise ValueError("the depth view is scaled by the whole frame: it has no bands")
    if view != "beauty":
        r = render_field(field, st, aov=True, progress=progress, rows=rows)
        img = view_image(view, field, r.rgba, r.aov, r.settings, rows=rows)
        return Rendered(img, r.aov if aov else None, r.seconds, r.device, r.settings, True,
                        r.engine)
    w, h, n = st.width, st.height, st.aa
    band = None if rows is None else (rows[0] * n, rows[1] * n)
    t0 = time.perf_counter()
    rgba, aovs = field.trace(w * n, h * n, st, progress, aov=aov and n == 1, rows=band)
    if n > 1 and aov:
        _, aovs = field.trace(w, h, st, rows=rows)
    rgba = _downsample(rgba, n)  # a fresh array (or the frame's own): changed in place
    exposure, tonemap = st.exposure, st.tonemap
    if exposure != 1.0 or tonemap != "none":  # else the image is already final
        from .shading import tone

        with np.errstate(over="ignore"):  # too bright for float32 is inf: white
            rgba[..., :3] = tone(rgba[..., :3], exposure, tonemap)
    _check_numbers(rgba)
    return Rendered(rgba, aovs if aov else None, time.perf_counter() - t0, field.describe(), st,
                    engine=field.engine)
