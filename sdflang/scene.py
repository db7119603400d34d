"""An elaborated scene: its IR, params, settings, and evaluation through a back end."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import diagnostics as dg, float32
from .ir import Node


@dataclass(frozen=True)
class ParamInfo:
    name: str
    default: tuple  # one float per component
    lo: tuple | None
    hi: tuple | None
    span: object
    file: str

    @property
    def dim(self) -> int:
        return len(self.default)


class BackendUnavailable(Exception):
    """The asked-for back end cannot run here (yet)."""


BACKENDS = ("python", "opencl")


@dataclass
class Scene:
    """A loaded scene (made by `sdflang.load`): its shapes, params and settings.

    - `eval(points)` / `color(points)`: the signed distances and material colours at points
      of shape (..., dim); `render(width, height, ...)`: an RGBA image; `opencl_source()`:
      the scene as one self-contained OpenCL C file.
    - `dim` is 3, or 2 for a 2D scene; `params` maps each param's name to its declaration
      (`ParamInfo`: default, range); `param_values(overrides)` checks a set of values;
      `settings` holds the camera, lights, background and the render settings
      (`settings.render`, a frozen `RenderSettings`).
    - `files`: the resolved paths of the files read, the scene's own first (if it is a file),
      then every file it imports.
    """

    root: Node | None
    dim: int
    params: dict
    settings: object
    checks: tuple
    source: dg.Source
    node_count: int = 0
    warnings: tuple = ()  # dg.Warn diagnostics: reported, but the scene is fine
    spans: dict | None = None  # IR Node -> the span of the call that made it (primitives, onion)
    files: tuple = ()  # Paths: the scene's file, then its imports

    # ------------------------------------------------------------------ params
    def param_values(self, overrides: dict | None = None) -> dict[str, np.ndarray]:
        """Every param's value (float64 components): defaults, then `overrides` by name.
        Raises SdfError (UsageErr) for an unknown name, a wrong size or a value out of range,
        and (InvalidValue) when a value makes an argument invalid."""
        values = {n: np.array(p.default, dtype=np.float64) for n, p in self.params.items()}
        for name, raw in (overrides or {}).items():
            info = self.params.get(name)
            if info is None:
                hint = dg.similar(name, self.params)
                known = ", ".join(f"`{n}`" for n in self.params) or "none"
                raise dg.SdfError([dg.UsageErr(None, f"the scene has no param `{name}`",
                                               help=f"did you mean `{hint}`?" if hint else
                                               f"its params are: {known}")])
            v = np.atleast_1d(np.asarray(raw, dtype=np.float64))
            if v.ndim != 1 or len(v) != info.dim:
                kind = "a number" if info.dim == 1 else f"a vector of {info.dim} numbers"
                raise dg.SdfError([dg.UsageErr(None, f"the param `{name}` is {kind}")])
            if not np.all(np.isfinite(v)):
                raise dg.SdfError([dg.UsageErr(None, f"the value of `{name}` is not finite")])
            if float32.problem(v.tolist()):
                raise dg.SdfError([dg.UsageErr(None, f"the param `{name}` = {_fmt(v)} is "
                                               f"{float32.RANGE}")])
            if info.lo is not None and (np.any(v < info.lo) or np.any(v > info.hi)):
                rng = f"{_fmt(info.lo)} .. {_fmt(info.hi)}"
                raise dg.SdfError([dg.UsageErr(None, f"the param `{name}` = {_fmt(v)} is outside "
                                               f"its range {rng}")])
            values[name] = v
        errors = [d for d in (check.diagnose(values) for check in self.checks) if d is not None]
        if errors:
            raise dg.SdfError(errors)
        return values

    # ------------------------------------------------------------------ evaluation
    def _points(self, points) -> np.ndarray:
        """`points` (..., dim) as float64 (N, dim); ValueError for another shape."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim == 0 or p.shape[-1] != self.dim:
            raise ValueError(f"points must be an (..., {self.dim}) array for this {self.dim}D "
                             f"scene, not {p.shape}")
        with np.errstate(invalid="ignore"):
            bad = ~(np.abs(p) <= float32.FLT_MAX)
        if bad.any():
            x = p[bad].flat[0]
            what = "not a finite number" if not np.isfinite(x) else f"{x:g}, {float32.RANGE}"
            raise dg.SdfError([dg.UsageErr(None, f"a coordinate of the points is {what}")])
        return p.reshape(-1, self.dim)

    def _need_root(self):
        if self.root is None:
            raise dg.SdfError([dg.TypeErr(None, f"{self.source.name} has no shapes to evaluate")])

    def eval(self, points, params: dict | None = None, backend: str = "python",
             device: str | None = None, engine: str | None = None) -> np.ndarray:
        """The signed distances at `points`, an array-like of shape (..., dim) (dim 3, or 2 for
        a 2D scene): an array of shape (...), float64 from the python back end (the oracle),
        float32 from opencl. Every coordinate must be finite and within float32's range (at most
        3.4028235e38 in size, for both back ends), else SdfError.

        `params` maps param names to values (a number, or a sequence for a vector param); the
        others keep their defaults. An unknown param, a value of the wrong size or out of its
        range, or one that makes an argument invalid raises SdfError; points of another shape
        raise ValueError. `device` and `engine` (auto, compiled or tape) choose how opencl
        runs."""
        return self._evaluate(points, params, backend, device, color=False, engine=engine)

    def color(self, points, params: dict | None = None, backend: str = "python",
              device: str | None = None, engine: str | None = None) -> np.ndarray:
        """The linear RGB material colour at `points` (..., dim), after the boolean rules: an
        array of shape (..., 3). The arguments are those of `eval`."""
        return self._evaluate(points, params, backend, device, color=True, engine=engine)

    def _evaluate(self, points, params, backend, device, color: bool, engine=None) -> np.ndarray:
        self._need_root()
        lead = np.shape(points)[:-1]
        out = self._evaluate_flat(self._points(points), params, backend, device, color, engine)
        return out.reshape(lead + out.shape[1:])

    def _evaluate_flat(self, p, params, backend, device, color: bool, engine) -> np.ndarray:
        from .field import field_of

        field = field_of(self, params, backend, device, engine, work=len(p))
        return field.color(p) if color else field.distance(p)

    def render(self, width: int | None = None, height: int | None = None,
               backend: str = "opencl", params: dict | None = None, aa: int | None = None,
               device: str | None = None, engine: str | None = None, **settings) -> np.ndarray:
        """Render the scene: an (H, W, 4) float array of linear RGB and coverage (A), float32
        from opencl, float64 from python.

        `width`, `height`, `aa` and `**settings` override the scene's `render(...)` settings
        (by the names of the language's `render` setting, e.g. `shadows="hard"`, `fog=0.1`;
        `settings.RenderSettings.names()` lists them); `params` maps param names to values.
        An unknown setting or a bad value raises SdfError (with a did-you-mean), as on the
        command line; `device` and `engine` (auto, compiled, tape) choose how opencl runs."""
        self._need_root()
        if backend not in BACKENDS:
            _unavailable(backend)
        from .render import render
        return render(self, width=width, height=height, aa=aa, params=params, backend=backend,
                      device=device, engine=engine, **settings).rgba

    def render_frames(self, frames: int, animate, ease: bool = False,
                      params: dict | None = None, width: int | None = None,
                      height: int | None = None, aa: int | None = None,
                      engine: str | None = None, device: str | None = None,
                      backend: str = "opencl", **settings):
        """Yield the frames of an animation (docs/animation.md): `frames` of them, each an
        `animation.Frame` (`.index`, `.params` — the values it was rendered with, `.rgba` —
        (H, W, 4) linear RGB and coverage as `render` returns it, `.engine`, `.seconds`).

        `animate` maps param names to (FROM, TO) — numbers, or sequences for a vector param —
        (or is a list of `"NAME=FROM..TO"` strings, as on the command line); frame k of N has
        t = k/(N-1) (t = 0 for one frame), linear from FROM to TO, or the smoothstep 3t²-2t³
        with `ease`. A param the camera uses animates the camera. `params` sets other params;
        the other arguments are those of `render`. On OpenCL, `engine` auto (the default)
        renders the first frames on the tape at once while the scene's compiled program is
        built beside them, and the frames after it is ready on it; nothing is rebuilt from
        frame to frame. An unknown param, a value of the wrong size or outside the param's
        range raise SdfError before any frame is rendered.

            for f in scene.render_frames(120, {"angle": (0, 357)}, width=640, height=360):
                save(f.index, f.rgba)

        `animation.Output.of("out_####.png", 120).write(frames)` writes them as
        `sdflang render` does (frame files or a video, all or none)."""
        self._need_root()
        from .animation import render_frames
        return render_frames(self, frames, animate, ease=ease, params=params, width=width,
                             height=height, aa=aa, engine=engine, device=device,
                             backend=backend, **settings)

    def bake(self, voxel: float | None = None, resolution: int | None = None, bounds=None,
             band: float = 3, colors: bool = False, params: dict | None = None,
             backend: str = "opencl", device: str | None = None, engine: str | None = None,
             progress=None):
        """The field's narrow-band sparse grid (geometry.sparse.SparseGrid; `.save(path)`
        writes it), docs/geometry.md, "Bakes": samples of the lattice over `bounds` ((lo, hi);
        default: the scene's own box and 2 cells around it) with cells of size `voxel`, or
        `resolution` cells along its longest side (default 256 in 3D, 1024 in 2D), kept in the
        bricks within `band` cells of the surface, clamped to ±band*voxel; with `colors`, the
        material colours at the kept samples too. `params`, `backend`, `device` and `engine`
        are those of `eval`; `progress(done, total)` is told the samples evaluated. SdfError
        (usage) for what cannot be baked: an unbounded scene without `bounds`, a bad size or
        band."""
        import math
        import time

        from .field import field_of
        from .geometry.bake import bake
        from .geometry.bakemeta import bake_meta
        from .geometry.job import check_box, job_lattice

        self._need_root()
        if isinstance(band, bool) or not isinstance(band, (int, float, np.integer, np.floating)) \
                or not (math.isfinite(band) and 0 < band <= MAX_BAND):
            raise dg.SdfError([dg.UsageErr(None, f"the band must be a number of cells above 0 "
                                           f"and at most {MAX_BAND:g}, not {band!r}")])
        if not isinstance(colors, (bool, np.bool_)):
            raise dg.SdfError([dg.UsageErr(None, f"colors is True or False, not {colors!r}")])
        box = None if bounds is None else check_box(bounds, self.dim)
        lat = job_lattice(self, box, voxel=voxel, resolution=resolution,
                          float32=backend != "python")
        field = field_of(self, params, backend, device=device, engine=engine,
                         work=_bake_work(lat, band))
        start = time.perf_counter()
        grid = bake(field, lat, float(band), colors=colors, progress=progress)
        grid.meta = bake_meta(self, field.values, field)
        grid.meta["bake_seconds"] = round(time.perf_counter() - start, 4)
        grid.meta["evaluations"] = field.evaluations
        return grid

    def contours(self, voxel: float | None = None, resolution: int | None = None, bounds=None,
                 params: dict | None = None, backend: str = "opencl", device: str | None = None,
                 engine: str | None = None, progress=None):
        """The closed outlines of a 2D scene (`geometry.types.Contours`: paths counter-clockwise
        around the inside, clockwise around holes, with the colour inside each), by marching
        squares over the cells near the outline (docs/geometry.md, "Contours").

        The box is `bounds` ((x0, y0), (x1, y1)), else the scene's own box grown by 2 cells; the
        cell size is `voxel`, or the box's longest side over `resolution` cells (default 1024);
        `params`, `backend`, `device` and `engine` are those of `render`; `progress(done,
        total)` is called after each phase. A 3D scene, an unbounded one without `bounds`, or a
        bad size raise SdfError; no outline in the box gives no paths."""
        self._need_root()
        if self.dim != 2:
            raise dg.SdfError([dg.UsageErr(None, "contours are made of 2D scenes; this scene "
                                           "is 3D", help="a 3D scene makes a mesh "
                                           "(sdflang mesh)")])
        if backend not in BACKENDS:
            _unavailable(backend)
        from .field import field_of
        from .geometry.contour import contours
        from .geometry.job import job_lattice

        lat = job_lattice(self, bounds, voxel=voxel, resolution=resolution,
                          float32=backend != "python")
        # a rough count of the points the job evaluates: tiles two deep along a few box sides
        work = 150.0 * max(lat.cells)
        field = field_of(self, params, backend, device=device, engine=engine, work=work)
        return contours(field, lat, progress=progress)

    def mesh(self, voxel: float | None = None, resolution: int | None = None, bounds=None,
             params: dict | None = None, backend: str = "opencl", device: str | None = None,
             engine: str | None = None, progress=None, method: str = "mc"):
        """A closed triangle mesh of the 3D scene's surface (a `geometry.types.Mesh`: vertices,
        faces counter-clockwise from outside, normals, colours, warnings, stats) by marching
        cubes on the lattice of cell size `voxel`, or `resolution` cells along the box's
        longest side (default 256). `bounds` ((x0, y0, z0), (x1, y1, z1)) is the box, by
        default the scene's own grown by 2 cells; a shape it cuts is closed on its faces.
        SdfError for what cannot be meshed (an unbounded scene without bounds, a bad size, a
        2D scene, no surface in the box); `progress(done, total)` is called as it goes.
        `method`: "mc" (marching cubes) or "dual" (dual contouring: sharp edges and corners)."""
        self._need_root()
        if backend not in BACKENDS:
            _unavailable(backend)
        if self.dim != 3:
            raise dg.SdfError([dg.UsageErr(None, "a mesh is made of a 3D scene; a 2D scene "
                                           "has contours")])
        from .field import field_of
        from .geometry.job import job_lattice
        from .geometry.mesh import METHODS, expected_evaluations, mesh

        if method not in METHODS:
            raise dg.SdfError([dg.UsageErr(None, f"unknown mesh method "
                                           f"`{dg.printable(str(method))}` (one of: "
                                           f"{', '.join(METHODS)})")])
        lat = job_lattice(self, bounds, voxel=voxel, resolution=resolution)
        field = field_of(self, params, backend, device=device, engine=engine,
                         work=expected_evaluations(lat))
        return mesh(field, lat, progress=progress, method=method)

    def with_camera(self, eye=None, target=None, up=None, fov=None) -> "Scene":
        """The same scene seen through another camera: each of `eye`, `target`, `up` (3
        numbers) and `fov` (degrees, 0 < fov < 180) that is given replaces the scene's. Nothing
        is compiled again (the camera is a uniform of the program: the copy shares the
        scene's programs and tape). SdfError (usage) for a value that makes no camera: not
        finite, eye at the target, up along the view."""
        import dataclasses

        cam = dict(self.settings.camera)
        for name, v in (("eye", eye), ("target", target), ("up", up)):
            if v is None:
                continue
            a = np.asarray(v, dtype=np.float64).ravel()
            if a.shape != (3,) or not np.all(np.isfinite(a)) or float32.problem(a.tolist()):
                raise dg.SdfError([dg.UsageErr(None, f"the camera's {name} is 3 finite "
                                               f"numbers, not {v!r}")])
            cam[name] = tuple(float(x) for x in a)
        if fov is not None:
            f = float(fov)
            if not (0.0 < f < 180.0):
                raise dg.SdfError([dg.UsageErr(None, f"the camera's fov is above 0 and below "
                                               f"180 degrees, not {fov!r}")])
            cam["fov"] = f
        new = dataclasses.replace(self, settings=dataclasses.replace(self.settings, camera=cam))
        from .shading import camera_basis

        with np.errstate(invalid="ignore", divide="ignore"):
            basis = camera_basis(new.settings, self.param_values())
        if not all(np.all(np.isfinite(b)) for b in basis):
            raise dg.SdfError([dg.UsageErr(None, "the camera's eye is at its target, or its up "
                                           "is along the view: no picture")])
        # what was derived from the shapes (programs' text, tape, sizes) holds for the copy
        new.__dict__.update({k: v for k, v in self.__dict__.items() if k.startswith("_")})
        return new

    def opencl_source(self) -> str:
        """The scene as one self-contained OpenCL C file (what `sdflang compile` writes): the
        library, this scene's functions, the tracer and the kernels, with a header saying how a
        host builds and runs it, and `sdf_fill_uniforms(u, params)` to fill its uniform buffer
        from param values."""
        self._need_root()
        from .opencl.program import standalone_source
        return standalone_source(self)


MAX_BAND = 64  # cells: a wider band is a dense grid by another name


def _bake_work(lat, band: float) -> float:
    """About how many points a bake evaluates (for the OpenCL engine's choice): a band of
    2*band cells (and a brick's width) over a surface of the order of the box's faces."""
    cells = max(lat.cells)
    return min(float(np.prod(lat.cells)), 6.0 * cells ** (lat.dim - 1) * (2 * band + 8))


def _unavailable(backend: str):
    raise BackendUnavailable(f"unknown back end `{backend}` (one of: {', '.join(BACKENDS)})")


def _fmt(v) -> str:
    return ",".join(f"{x:g}" for x in np.atleast_1d(v))
