"""The command line's geometry commands (`sdflang mesh | contour | bake`, docs/geometry.md) and
the options they share: the box, the cell size, params, back end and device."""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import click

from . import cli_cluster, diagnostics as dg
from .console import Console, Phases, Progress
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

    def __init__(self, scene_path: str, output: str | None, sets, what: str, default_ext: str):
        if Path(scene_path).suffix.lower() in (".npz", ".nvdb"):
            raise click.UsageError(f"{scene_path} is a bake: {what} takes a scene (.sdf); "
                                   f"a bake is rendered or evaluated (sdflang render, eval)")
        _need_scene(scene_path)
        self.params = parse_set(sets)
        if output is None:  # as render's: the scene's stem, in the working directory
            output = Path(scene_path).stem + default_ext
        _a_file_name(output)
        _not_an_input(Path(output), [(scene_path, "the scene")])
        self.out = _target(output)
        self.scene = _load(scene_path)
        _not_an_input(self.out, _imports(self.scene))
        if self.scene.root is None:
            raise _SceneFailed([dg.TypeErr(None, f"{scene_path} has no shapes to {what}")])

    def lattice(self, bounds_text, voxel, resolution, float32=True):
        from .geometry.job import job_lattice, parse_bounds

        with reported():
            box = None if bounds_text is None else parse_bounds(bounds_text, self.scene.dim)
            return job_lattice(self.scene, box, voxel=voxel, resolution=resolution,
                               float32=float32)

    def field(self, backend, device, engine, work=None):
        from .field import field_of

        with reported():
            on_cluster = cli_cluster.field(self.scene, self.params, backend, device, engine)
            if on_cluster is not None:  # --scheduler / --workers: evaluated on Dask
                return on_cluster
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
        cluster = sys.modules.get(__package__ + ".cluster")  # imported by a cluster's job
        known = (BackendUnavailable, DeviceError, EngineError) + (
            (cluster.ClusterError,) if cluster is not None else ())
        if isinstance(e, known):
            raise click.UsageError(str(e)) from None
        return False


# ---------------------------------------------------------------------------- bake
BAKE_FORMATS = (".npz", ".nvdb")  # what `bake -o` writes, by extension


def BakeProgress(console) -> Progress:
    """Render's progress line (console.Progress), for a bake: `baking  42% (1.5 of 3.7 M
    samples), 3 s left`."""
    return Progress(console, "baking")


@cli.command()
@click.argument("scene")
@click.option("-o", "--output", metavar="OUT.npz|OUT.nvdb", help="the bake to write: .npz (sdflang's "
              "sparse grid) or .nvdb (a NanoVDB level set)  [default: SCENE's stem + .npz]")
@click.option("--band", type=float, default=3.0, show_default=True, metavar="CELLS",
              help="keep the samples within this many cells of the surface")
@click.option("--colors", is_flag=True, help="also keep the material colours at the samples")
@geometry_options
def bake(scene, output, band, colors, voxel, resolution, bounds_text, sets, backend, device,
         engine, quiet):
    """Bake SCENE's field into a narrow-band sparse grid (docs/geometry.md, "Bakes")."""
    from .scene import MAX_BAND

    if not (math.isfinite(band) and 0 < band <= MAX_BAND):
        raise click.UsageError(f"--band takes a number of cells above 0 and at most "
                               f"{MAX_BAND}, not {band:g}")
    job = Job(scene, output, sets, "bake", ".npz")
    if job.out.suffix.lower() not in BAKE_FORMATS:
        raise click.UsageError(f"cannot write {job.out}: a bake is written as "
                               f"{' or '.join(BAKE_FORMATS)}, by the extension of -o")
    nvdb = job.out.suffix.lower() == ".nvdb"
    if nvdb and colors:
        raise click.UsageError(f"cannot write {job.out} with --colors: a NanoVDB file holds "
                               f"the distances only; the colours are kept in a .npz bake")
    if nvdb and job.scene.dim != 3:
        raise click.UsageError(f"cannot write {job.out}: a NanoVDB grid is 3D; a 2D scene's "
                               f"bake is written as .npz")
    lat = job.lattice(bounds_text, voxel, resolution, float32=backend != "python")
    console = Console(quiet)
    progress = BakeProgress(console)
    start = time.perf_counter()
    try:
        with reported():
            grid = job.scene.bake(voxel=lat.h, bounds=(lat.lo, lat.hi), band=band,
                                  colors=colors, params=job.params, backend=backend,
                                  device=device, engine=engine, progress=progress)
    finally:
        progress.close()
    seconds = time.perf_counter() - start
    if not len(grid.coords):
        side = "inside the shapes" if (grid.sides < 0).all() else "outside the shapes"
        raise _SceneFailed([dg.UsageErr(None, f"the bake is empty: no surface comes within "
                                       f"{band:g} cells of the box's samples (it is all "
                                       f"{side})", help="check --bounds: the box must meet "
                                       "the shapes' surface")])
    try:
        if nvdb:
            from .geometry.nanovdb import write_nanovdb

            write_nanovdb(job.out, grid, name=Path(job.scene.source.name).stem or "sdf")
        else:
            grid.save(job.out)
    except OSError as e:  # atomic.WriteError: it names the file
        raise click.UsageError(str(e)) from None
    meta = grid.meta
    on = f"{meta['device']}, {meta['engine']} engine" if meta.get("engine") else meta["device"]
    size = job.out.stat().st_size if nvdb else grid.nbytes  # an .npz holds the arrays as they are
    console.note(f"{job.out}: {len(grid.coords)} bricks, {size / 2**20:.1f} MiB, "
                 f"{seconds:.2f} s on {on}")
    return 0



# ---------------------------------------------------------------------------- mesh
def _mesh_formats() -> str:
    from .geometry import meshfiles

    return ", ".join("." + e for e in meshfiles.FORMATS)



@cli.command()
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help=f"the mesh file: {_mesh_formats()}, by its extension  [default: SCENE's "
                   f"stem + .stl]")
@click.option("--method", type=click.Choice(["mc", "dual"]), default="mc", show_default=True,
              help="marching cubes, or dual contouring (sharp edges and corners)")
@geometry_options
@cli_cluster.cluster_options
def mesh(scene, output, method, voxel, resolution, bounds_text, sets, backend, device, engine,
         quiet):
    """Write a closed triangle mesh of the 3D SCENE's surface (marching cubes, or dual
    contouring with --method dual)."""
    from .console import Console
    from .geometry import meshfiles
    from .geometry.mesh import expected_evaluations, mesh as make_mesh

    if output is not None and output != "" and meshfiles.format_of(output) is None:
        raise click.UsageError(f"cannot write {output}: a mesh is written as {_mesh_formats()} "
                               f"(by the extension)")
    job = Job(scene, output, sets, "mesh", ".stl")
    if job.scene.dim != 3:
        raise click.UsageError(f"{scene} is a 2D scene: `mesh` takes a 3D one (`contour` "
                               f"draws a 2D scene's outlines)")
    lat = job.lattice(bounds_text, voxel, resolution)
    field = job.field(backend, device, engine, work=expected_evaluations(lat))
    console = Console(quiet)
    progress = Phases(console, "meshing")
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



def _on(field) -> str:
    """Where a field ran, for the closing note."""
    if field.backend != "opencl":
        return "python (numpy float64 oracle)"
    from .opencl import runtime

    return f"{runtime.get_runtime(field.device).describe()}, {field.engine} engine"


@cli.command()
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False), metavar="OUT.svg",
              help="the SVG file to write  [default: SCENE's stem + .svg]")
@geometry_options
@cli_cluster.cluster_options
def contour(scene, output, voxel, resolution, bounds_text, sets, backend, device, engine,
            quiet):
    """Write the closed outlines of the 2D SCENE as SVG (docs/geometry.md)."""
    from .console import Console
    from .geometry import svg
    from .geometry.contour import contours

    if output is not None and svg.format_of(output) is None:
        raise click.UsageError(f"cannot write {output}: contour writes SVG, to a .svg file")
    job = Job(scene, output, sets, "contour", ".svg")
    if job.scene.dim != 2:
        raise click.UsageError(f"{scene} is a 3D scene: contour takes a 2D one (a 3D scene "
                               f"makes a mesh: sdflang mesh)")
    lat = job.lattice(bounds_text, voxel, resolution, float32=backend != "python")
    field = job.field(backend, device, engine, work=150.0 * max(lat.cells))
    console = Console(quiet)
    progress = Phases(console, "contouring")
    try:
        with reported():
            result = contours(field, lat, progress=progress)
    finally:
        progress.close()
    if not result.paths:
        (x0, y0), (x1, y1) = lat.lo, lat.hi
        raise _SceneFailed([dg.UsageErr(
            None, f"no outline in the box ({x0:g},{y0:g})-({x1:g},{y1:g}): the scene is "
                  f"outside it everywhere sampled", help="check --bounds (X0,Y0,X1,Y1)")])
    for w in result.warnings:
        console.diagnostic(w)
    svg.write_svg(job.out, result)
    st = result.stats
    paths = f"{st['paths']} path" + ("s" if st["paths"] != 1 else "")
    console.note(f"{job.out}: {paths}, {st['points']} points, "
                 f"{lat.cells[0]}x{lat.cells[1]} cells of {lat.h:.3g}, {st['seconds']:.2f} s "
                 f"on {_on(field)}")
    return 0
