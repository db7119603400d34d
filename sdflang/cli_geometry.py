"""The command line's geometry commands (`sdflang mesh | contour | bake`, docs/geometry.md) and
the options they share: the box, the cell size, params, back end and device."""
from __future__ import annotations

from pathlib import Path

import click

from . import diagnostics as dg
from .cli import (_SceneFailed, _a_file_name, _imports, _load, _need_scene, _not_an_input,
                  _target, cli, import_path_option, parse_set)  # noqa: F401 - cli: the group
from .opencl.program import EngineError
from .opencl.runtime import DeviceError
from .scene import BackendUnavailable


def geometry_options(f):
    """--voxel, --resolution, --bounds, --set, --backend, --device, --engine, --quiet and
    --import-path: the options every geometry command takes."""
    from . import cachedir

    for opt in reversed((
        click.option("--voxel", type=float, metavar="H",
                     help="the cell size, in scene units  [default: from --resolution]"),
        click.option("--resolution", type=int, metavar="N",
                     help="cells along the box's longest side  [default: 256 in 3D, 1024 "
                          "in 2D]"),
        click.option("--bounds", "bounds_text", metavar="X0,Y0,Z0,X1,Y1,Z1",
                     help="the box to sample (X0,Y0,X1,Y1 in 2D)  [default: the scene's own "
                          "box and 2 cells around it; needed for an unbounded scene]"),
        click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
                     help="set a param (a vector as 1,2,3 or (1,2,3)); repeatable"),
        click.option("--backend", type=click.Choice(["opencl", "python"]), default="opencl",
                     show_default=True, help="the OpenCL kernels, or the numpy float64 oracle"),
        click.option("--device", help="OpenCL device: P:D or part of its name  [default: "
                     "$SDFLANG_DEVICE, else the first CPU]"),
        click.option("--engine", type=click.Choice(["auto", "compiled", "tape"]),
                     default="auto", show_default=True,
                     help="OpenCL: the scene's own compiled code, the shared tape "
                          "interpreter, or by the scene's size"),
        click.option("-q", "--quiet", is_flag=True,
                     callback=lambda c, p, v: cachedir.quiet_notes(v),
                     help="nothing on stderr but errors and warnings"),
    )):
        f = opt(f)
    return import_path_option(f)


class Job:
    """What a geometry command has once its options are checked: the scene, its params, the
    output's path, and how to make its field and lattice (SdfError and the OpenCL errors
    become what every command reports)."""

    def __init__(self, scene_path: str, output: str | None, sets, what: str):
        _need_scene(scene_path)
        self.params = parse_set(sets)
        if output is None:
            raise click.UsageError(f"{what} needs -o OUT")
        _a_file_name(output)
        _not_an_input(Path(output), [(scene_path, "the scene")])
        self.out = _target(output)
        self.scene = _load(scene_path)
        _not_an_input(self.out, _imports(self.scene))
        if self.scene.root is None:
            raise _SceneFailed([dg.TypeErr(None, f"{scene_path} has no shapes to {what}")])

    def lattice(self, bounds_text, voxel, resolution):
        from .geometry.job import job_lattice, parse_bounds

        with reported():
            box = None if bounds_text is None else parse_bounds(bounds_text, self.scene.dim)
            return job_lattice(self.scene, box, voxel=voxel, resolution=resolution)

    def field(self, backend, device, engine, work=None):
        from .field import field_of

        with reported():
            return field_of(self.scene, self.params, backend, device=device, engine=engine,
                            work=work)


class reported:
    """A context in which SdfError is the scene's (or the options') diagnostics and a back
    end's or device's error a usage error, as every command reports them."""

    def __enter__(self):
        return self

    def __exit__(self, kind, e, tb):
        if isinstance(e, dg.SdfError):
            raise _SceneFailed(e.diagnostics) from None
        if isinstance(e, (BackendUnavailable, DeviceError, EngineError)):
            raise click.UsageError(str(e)) from None
        return False


# ---------------------------------------------------------------------------- bake


# ---------------------------------------------------------------------------- mesh
def _mesh_formats() -> str:
    from .geometry import meshfiles

    return ", ".join("." + e for e in meshfiles.FORMATS)


class _MeshProgress:
    """The share of a mesh job done as the progress line, on a terminal once it has taken a
    second (as console.Progress)."""

    def __init__(self, console):
        from .console import Progress

        self.line = Progress(console)

    def __call__(self, done: int, total: int) -> None:
        import time

        line = self.line
        if time.perf_counter() - line.start >= line.SHOW_AFTER_S and done < total:
            line.console.status(f"meshing {100 * done / total:3.0f}%")

    def close(self) -> None:
        self.line.close()


@cli.command()
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help=f"the mesh file: {_mesh_formats()}, by its extension")
@click.option("--method", type=click.Choice(["mc", "dual"]), default="mc", show_default=True,
              help="marching cubes, or dual contouring (sharp edges and corners)")
@geometry_options
def mesh(scene, output, method, voxel, resolution, bounds_text, sets, backend, device, engine,
         quiet):
    """Write a closed triangle mesh of the 3D SCENE's surface (marching cubes)."""
    from .console import Console
    from .geometry import meshfiles
    from .geometry.mesh import expected_evaluations, mesh as make_mesh

    if output is not None and output != "" and meshfiles.format_of(output) is None:
        raise click.UsageError(f"cannot write {output}: a mesh is written as {_mesh_formats()} "
                               f"(by the extension)")
    job = Job(scene, output, sets, "mesh")
    if job.scene.dim != 3:
        raise click.UsageError(f"{scene} is a 2D scene: `mesh` takes a 3D one (`contour` "
                               f"draws a 2D scene's outlines)")
    lat = job.lattice(bounds_text, voxel, resolution)
    field = job.field(backend, device, engine, work=expected_evaluations(lat))
    console = Console(quiet)
    progress = _MeshProgress(console)
    try:
        with reported():
            m = make_mesh(field, lat, progress=progress, method=method)
    finally:
        progress.close()
    for w in m.warnings:
        console.diagnostic(w)
    meshfiles.write_mesh(job.out, m)
    if backend == "opencl":
        from .opencl import runtime

        with reported():
            on = f"{runtime.get_runtime(device).describe()}, {field.engine} engine"
    else:
        on = "python (numpy float64 oracle)"
    console.note(f"{job.out}: {len(m.faces)} triangles, {len(m.vertices)} vertices, "
                 f"{m.stats['seconds']:.2f} s on {on}")
    return 0



# ---------------------------------------------------------------------------- contour
