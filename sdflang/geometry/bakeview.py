"""Rendering and evaluating a bake (docs/geometry.md, "Rendering and evaluating a bake"):
`load_bake(path)` gives a `BakeScene`, which evaluates, colours and renders the baked grid as
a Scene does its shapes, with the settings the bake kept (`meta`: bakemeta.py).

The field is the Sampler's (sampler.py: the samples, trilinear between them, the clamped
background in dropped bricks, empty beyond the samples); `BakeField` is it in numpy float64
(the oracle), opencl/grid.GridField in float32 on the grid program. A tracer's step must be a
lower bound of the distance to the surface (the interpolant's zero set): `step_bound` is it —
the largest of |value| / lipschitz (the interpolant's gradient bound kept in the file), the
brick's gap to the kept bricks, and where the value is clamped the far bound from the file's
clearances (opencl/grid.py, far_bounds); beyond the samples the distance to them combined
with the bound at the nearest sample point.
"""
from __future__ import annotations

import math

import numpy as np

from .. import diagnostics as dg
from ..field import Field
from .lattice import BRICK
from .sampler import Sampler
from .sparse import load

BACKENDS = ("python", "opencl")


def _bad_meta(name: str, why: str) -> dg.SdfError:
    return dg.SdfError([dg.InputError(None, f"{dg.printable(name)} is not a bake sdflang can "
                                      f"render: its `meta` {why}")])


def settings_from_meta(meta: dict, dim: int, name: str = "the bake"):
    """The scene's settings (settings.Settings) as the bake kept them: camera, lights,
    background, render settings (constants); the defaults for what `meta` does not hold."""
    from ..settings import Light, RenderSettings, Settings

    st = Settings()
    try:
        if "camera" in meta:
            cam = meta["camera"]
            st.camera = {k: tuple(float(x) for x in cam[k]) for k in ("eye", "target", "up")}
            st.camera["fov"] = float(cam["fov"])
        if "lights" in meta:
            st.lights = [Light(str(li["kind"]), tuple(float(x) for x in li["vector"]),
                               tuple(float(x) for x in li["color"]), float(li["intensity"]))
                         for li in meta["lights"]]
            if any(li.kind not in ("directional", "point") for li in st.lights):
                raise ValueError("a light's kind")
        if "background" in meta:
            bg = meta["background"]
            st.background = (tuple(float(x) for x in bg["top"]),
                             tuple(float(x) for x in bg["bottom"]))
        if "render" in meta:
            known = set(RenderSettings.names())
            st.render = RenderSettings().overridden(
                **{k: v for k, v in dict(meta["render"]).items() if k in known})
        st.given = {str(x) for x in meta.get("given", ())}
    except dg.SdfError as e:
        raise _bad_meta(name, f"holds a bad render setting ({e.diagnostics[0].message})") from None
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise _bad_meta(name, f"holds bad settings ({type(e).__name__}: {e})") from None
    vectors = [st.camera["eye"], st.camera["target"], st.camera["up"], st.background[0],
               st.background[1]] + [li.vector for li in st.lights] + [li.color for li in st.lights]
    if any(len(v) != 3 or not all(math.isfinite(x) for x in v) for v in vectors) or \
            np.linalg.norm(np.subtract(st.camera["target"], st.camera["eye"])) == 0:
        raise _bad_meta(name, "holds a camera, light or background that is not three finite "
                        "numbers")
    # what the language refuses in a scene (spec.py, elaborate.camera_problem), so that a
    # bake's picture is never made of NaNs
    from ..elaborate import camera_problem
    from ..shading import MAX_LIGHTS

    problem = camera_problem(st.camera)
    if problem is not None or not 0 < st.camera["fov"] < 180:
        raise _bad_meta(name, "holds a camera that gives no view (its target is its eye, its up "
                        "is parallel to its view, or its fov is not between 0 and 180)")
    if len(st.lights) > MAX_LIGHTS or any(
            li.kind == "directional" and not any(li.vector) for li in st.lights):
        raise _bad_meta(name, f"holds more than {MAX_LIGHTS} lights, or a directional light "
                        f"without a direction")
    return st


class BakeScene:
    """A loaded bake (`load_bake`): `eval(points)`, `color(points)` and `render(width, height)`
    as a Scene's, over the baked grid; `dim`, `settings` (from the bake's meta), `grid` (the
    sparse.SparseGrid), `sampler` (its float64 field), `box` (the box baked). A bake has no
    params: they were fixed when it was baked."""

    root = None  # no shapes of its own
    files = ()
    params: dict = {}

    def __init__(self, grid, name: str = "the bake"):
        self.grid = grid
        self.name = name
        self.dim = grid.dim
        self.sampler = Sampler(grid)
        meta = grid.meta or {}
        self.meta = meta
        self.settings = settings_from_meta(meta, self.dim, name)
        lat = grid.lattice
        self.box = (tuple(lat.lo), tuple(lat.hi))
        self._escape = hull_escape(grid) if self.dim == 3 else None
        self.flat_window = None
        if self.dim == 2 and "camera" not in self.settings.given:
            from ..shading import FLAT_MARGIN

            lo, hi = solid_box(grid)
            half = [(b - a) / 2 for a, b in zip(lo, hi)]
            m = FLAT_MARGIN * max(half)
            self.flat_window = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, half[0] + m,
                                half[1] + m)

    # ------------------------------------------------------------------ params
    def param_values(self, overrides: dict | None = None) -> dict:
        """{} — or SdfError (usage) for any param given: a bake's were fixed when it was baked."""
        if overrides:
            raise dg.SdfError([dg.UsageErr(None, f"{dg.printable(self.name)} is a bake: its "
                                           "params were fixed when it was baked",
                                           help="bake the scene again with --set")])
        return {}

    # ------------------------------------------------------------------ the field
    def field(self, backend: str = "python", device: str | None = None) -> Field:
        """The bake's field on `backend`: BakeField (python) or opencl.grid.GridField."""
        if backend == "python":
            return BakeField(self)
        if backend == "opencl":
            from ..opencl.grid import GridField

            return GridField(self, device=device)
        from ..scene import _unavailable

        _unavailable(backend)

    def _evaluate(self, points, params, backend, device, engine, color: bool) -> np.ndarray:
        from ..scene import Scene

        self.param_values(params)
        _check_engine(engine)
        lead = np.shape(points)[:-1]
        p = Scene._points(self, points)
        f = self.field(backend, device)
        out = f.color(p) if color else f.distance(p)
        return out.reshape(lead + out.shape[1:])

    def eval(self, points, params: dict | None = None, backend: str = "python",
             device: str | None = None, engine: str | None = None) -> np.ndarray:
        """The grid's field at `points` (..., dim), as Scene.eval: float64 (python, the
        Sampler's values) or float32 (opencl, the same within float32)."""
        return self._evaluate(points, params, backend, device, engine, color=False)

    def color(self, points, params: dict | None = None, backend: str = "python",
              device: str | None = None, engine: str | None = None) -> np.ndarray:
        """The interpolated colours (..., 3) at `points`; grey 0.8 for a bake without colours."""
        return self._evaluate(points, params, backend, device, engine, color=True)

    # ------------------------------------------------------------------ pictures
    def rendered(self, width=None, height=None, aa=None, backend="opencl", aov=False,
                 device=None, progress=None, view="beauty", params=None, engine=None,
                 **settings):
        """render.Rendered: the picture (and AOVs, or a debug view) with the bake's settings,
        overridden as Scene.render's."""
        from ..render import VIEWS, merged_settings, render_field

        if view not in VIEWS:
            raise ValueError(f"unknown view `{view}` (one of {', '.join(VIEWS)})")
        self.param_values(params)
        _check_engine(engine)
        st = merged_settings(self, {}, width=width, height=height,
                             aa=aa if view == "beauty" else 1, **settings)
        return render_field(self.field(backend, device), st, aov=aov, progress=progress,
                            view=view)

    def render(self, width: int | None = None, height: int | None = None,
               backend: str = "opencl", params: dict | None = None, aa: int | None = None,
               device: str | None = None, engine: str | None = None, **settings) -> np.ndarray:
        """The picture (H, W, 4) of the bake, as Scene.render."""
        return self.rendered(width, height, aa, backend, device=device, params=params,
                             engine=engine, **settings).rgba


def solid_box(grid) -> tuple:
    """The box of the grid's inside, for framing a flat 2D view as the scene's own would be
    (shading.flat_view: the shapes' box): the samples at or below 0 (kept or in bricks dropped
    inside), grown by half a cell; the box baked when there are none."""
    lat = grid.lattice
    o, h = np.asarray(lat.origin), lat.h
    firsts, lasts = [], []
    if len(grid.coords):
        rows, *local = np.nonzero(grid.values <= 0)
        if len(rows):
            s = grid.coords[rows].astype(np.int64) * BRICK + np.stack(local, axis=1)
            firsts.append(s.min(axis=0))
            lasts.append(s.max(axis=0))
    inner = np.argwhere(grid.sides < 0)
    if len(inner):
        firsts.append(inner.min(axis=0) * BRICK)
        lasts.append(np.minimum(inner.max(axis=0) * BRICK + BRICK - 1, np.asarray(lat.samples) - 1))
    if not firsts:
        return tuple(lat.lo), tuple(lat.hi)
    first, last = np.min(firsts, axis=0), np.max(lasts, axis=0)
    return tuple(o + first * h - h / 2), tuple(o + last * h + h / 2)


def hull_escape(grid):
    """The rays' exits of a bake (shading.shadow_escape, what the tracers read): the box of its
    samples, grown by half a cell, holds all there is, and the field (step_bound) is never
    below the distance to it — so primary rays march only inside it and shadow rays stop once
    they leave it (shading.Escape with no planes, `above`)."""
    from ..shading import Escape

    lat = grid.lattice
    o = np.asarray(lat.origin, dtype=np.float64)
    top = o + (np.asarray(lat.samples) - 1) * lat.h
    lo = np.nextafter(np.float32(o - lat.h / 2), np.float32(-np.inf))
    hi = np.nextafter(np.float32(top + lat.h / 2), np.float32(np.inf))
    return Escape(tuple(float(x) for x in lo), tuple(float(x) for x in hi), [], True)


def _check_engine(engine) -> None:
    if engine not in (None, "auto"):
        raise dg.SdfError([dg.UsageErr(None, f"a bake runs on the grid program, not on the "
                                       f"`{engine}` engine (--engine is for scenes)")])


def load_bake(path) -> BakeScene:
    """The bake at `path` (an .npz of `sdflang bake`), ready to evaluate and render; SdfError
    (InputError, E002) for a file that is not one, TypeError for a `path` that is not a str or
    os.PathLike (an int would be read as a file descriptor)."""
    import os

    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"load_bake takes a path (str or os.PathLike), not {type(path).__name__}")
    return BakeScene(load(path), str(path))


# ---------------------------------------------------------------------- the oracle
def step_bound(sampler: Sampler, lipschitz: float, points) -> np.ndarray:
    """The tracer's signed lower bound (N,) of the distance to the grid's surface at points
    (N, dim), float64 (the same rule as kernels/grid.cl with U_CONTRACT 0)."""
    from ..opencl.grid import brick_bounds, far_bound, far_bounds

    p = np.asarray(points, dtype=np.float64).reshape(-1, sampler.dim)
    u = (p - sampler.origin) / sampler.h
    uc = np.clip(u, 0.0, sampler.samples - 1)
    outside = np.linalg.norm((u - uc) * sampler.h, axis=1)
    v = sampler.distance(sampler.origin + uc * sampler.h)
    nb = np.array(sampler.index.shape)
    b = np.minimum(np.floor(uc / BRICK).astype(np.int64), nb - 1)
    far = far_bound(sampler.grid, far_bounds(sampler.grid), sampler.origin + uc * sampler.h)
    far = np.where(np.abs(v) >= 0.999 * sampler.background, far, -np.inf)  # (clamped only)
    d = np.maximum(np.maximum(np.abs(v) / lipschitz, brick_bounds(sampler)[tuple(b.T)]), far)
    beyond = np.sqrt(outside ** 2 + np.where(v > 0, d, 0.0) ** 2)
    return np.where(outside > 0, beyond, np.where(v < 0, -d, d))


class _Traced:
    """The oracle tracer's view of a bake (oracle/trace.render's `field`): step bounds as the
    distance, the grid's values and colours as the material."""

    def __init__(self, bake: "BakeField"):
        self.bake = bake

    def distance(self, root, p):
        return step_bound(self.bake.scene.sampler, self.bake.lipschitz, p)

    def material(self, root, p, inherited):
        _, spec, shin = inherited
        s = self.bake.scene.sampler
        return step_bound(s, self.bake.lipschitz, p), (s.color(p), spec, shin)


class BakeField(Field):
    """A bake's field in numpy float64 (the Sampler), and frames traced over it by the
    oracle's tracer."""

    backend = "python"
    dtype = np.float64

    def __init__(self, scene: BakeScene):
        super().__init__(scene, {})
        self.box = scene.box
        self.lipschitz = scene.grid.lipschitz

    def _distance(self, p):
        return self.scene.sampler.distance(p)

    def _color(self, p):
        return self.scene.sampler.color(p)

    def trace(self, width, height, settings, progress=None, aov=True, rows=None):
        from ..deep import run_deep
        from ..field import band_of
        from ..oracle import trace

        return band_of(run_deep(trace.render, self.scene, width, height, {}, settings,
                                _Traced(self)), rows)

    def describe(self) -> str:
        return "python (numpy float64 oracle)"
