"""The command line: `sdflang check | eval | …`; `main(argv) -> exit status`.

Exit status: 0 ok, 1 an error in the scene, 2 a usage error. No traceback reaches a user.
"""
from __future__ import annotations

import hashlib
import os
import re
import sys
from pathlib import Path

import click
import numpy as np

from . import (__version__, atomic, cachedir, cli_animate, cli_bake, cli_cluster,
               diagnostics as dg, files)
from .atomic import write_atomic
from .console import Console, Progress
from .frontend import load
from .opencl import prebuild
from .opencl.program import EngineError
from .opencl.runtime import DeviceError  # pyopencl itself is imported only when needed
from .scene import BackendUnavailable
from .settings import bounds
from .stopping import Terminated, terminable


class _SceneFailed(Exception):
    def __init__(self, diagnostics):
        self.diagnostics = diagnostics


def _report(diags) -> int:
    console = Console()
    for d in diags:
        console.diagnostic(d)
    usage_only = all(isinstance(d, dg.UsageErr) for d in diags)
    return 2 if usage_only else 1


STDIN = "<stdin>"  # the name of the scene read from stdin (`check -`)


IMPORT_PATH = "sdflang.import_path"  # click's context meta: the command's --import-path


def _keep_import_path(ctx, param, value):
    ctx.meta[IMPORT_PATH] = value


def import_path_option(f):
    """`--import-path DIR` (repeatable) of every command that loads a scene, kept in the
    context for _load."""
    return click.option("--import-path", multiple=True, metavar="DIR", expose_value=False,
                        callback=_keep_import_path, type=click.Path(file_okay=False),
                        help="one more directory imports may be read from, besides SCENE's "
                        "own (also $SDFLANG_PATH); repeatable")(f)


def _need_scene(path: str) -> None:
    """A usage error unless `path` can be a scene file: it exists and is a regular file."""
    why = files.problem(path)
    if why is not None:
        raise click.UsageError(f"{path}: {why}")


def _load(path: str):
    """The scene of `path`; its warnings are written to stderr (they leave the status alone)."""
    ctx = click.get_current_context(silent=True)
    import_path = ctx.meta.get(IMPORT_PATH, ()) if ctx is not None else ()
    try:
        if path == STDIN:
            try:
                data = files.read_stream(sys.stdin.buffer)
            except files.Refused as e:
                raise dg.SdfError([dg.InputError(None, f"cannot read {STDIN}: {e.message}")]) from None
            scene = load(data, name=STDIN, import_path=import_path)
        else:
            scene = load(Path(path), name=path, import_path=import_path)
    except dg.SdfError as e:
        for w in e.warnings:
            Console().diagnostic(w)
        raise _SceneFailed(e.diagnostics) from None
    for w in scene.warnings:
        Console().diagnostic(w)
    return scene


def _prepare(scene, engine: str, device: str | None, points: int) -> None:
    """Build the program `eval` will run on, saying so first when this machine has not built
    it before (as `render` does: opencl/runtime.BUILD_NOTES)."""
    from .opencl.scene_program import SceneProgram

    SceneProgram(scene, scene.param_values(), device, engine, work=points, frames=False).build(
        announce=lambda text: Console().note(f"sdflang: {text}…"), frames=False)


def _is_stdout(output) -> bool:
    return output is None or output == "-"


def _target(output: str) -> Path:
    """`-o OUTPUT` as the path to write, or a usage error before any work is done: an empty
    name, or a place that cannot be written (atomic.problem)."""
    _a_file_name(output)
    why = atomic.problem(output)
    if why:
        raise click.UsageError(why)
    return Path(output)


def _a_file_name(output: str | None) -> None:
    """A usage error unless `-o`'s OUTPUT (if given) names a file: not '', not a directory's
    name."""
    if output == "":
        raise click.UsageError("-o takes a file name (or - for stdout), not an empty one")
    if output and output.endswith(("/", os.sep)):
        raise click.UsageError(f"cannot write {output}: -o takes a file name, not a directory")


def _same_file(a: Path, b) -> bool:
    try:
        return os.path.samefile(a, b)  # through symlinks and hard links
    except OSError:
        return False


def _not_an_input(out: Path, inputs) -> None:
    """A usage error when `out` is one of `inputs` ((path, what it is) pairs): a command never
    overwrites the scene, a file it imports or its points."""
    for path, what in inputs:
        if _same_file(out, path):
            raise click.UsageError(f"cannot write {out}: it is {what}, an input of this command")


def _imports(scene) -> list:
    """The files the loaded `scene` imports, as inputs for `_not_an_input`."""
    return [(f, f"{_shown(f)}, which the scene imports") for f in scene.files[1:]]


def _shown(path: Path) -> str:
    """`path` relative to the working directory when it is below it."""
    rel = os.path.relpath(path)
    return path.as_posix() if rel.startswith("..") else rel


# `eval -o`: how each extension is written (text: one point a line, 17 significant digits)
EVAL_FORMATS = {".npy": "npy", ".txt": "txt", ".csv": "csv"}


# a number of --set: the language's (NUMBER in grammar/sdf.lark), with an optional sign
SET_NUMBER = re.compile(r"[+-]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?", re.ASCII)


def _set_number(text: str) -> float:
    text = text.strip()
    if not SET_NUMBER.fullmatch(text):
        raise ValueError(text)
    return float(text)


def parse_set(values) -> dict:
    """`NAME=VALUE` options -> {name: float or tuple}; a vector VALUE is written `1,2,3` or
    `(1,2,3)`; each number as the language writes one, with an optional sign (no `1_0`, `inf`
    or `nan`)."""
    out = {}
    for item in values:
        name, eq, raw = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise click.UsageError(f"--set takes NAME=VALUE, not `{item}`")
        text = raw.strip()
        if text.startswith("(") and text.endswith(")"):
            text = text[1:-1]
        try:
            nums = tuple(_set_number(x) for x in text.split(","))
        except ValueError as e:
            if e.args and e.args[0].lower().lstrip("+-") in ("inf", "infinity", "nan"):
                raise click.UsageError(f"--set {name}: `{raw}` is not a finite number") from None
            raise click.UsageError(f"--set {name}: `{raw}` is not a number or a vector like 1,2,3 or (1,2,3)") from None
        out[name] = nums[0] if len(nums) == 1 else nums
    return out


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="sdflang")
def cli():
    """sdflang: compile signed-distance-field scenes (.sdf files)."""
    cachedir.quiet_notes(False)  # until a command's --quiet says otherwise


@cli.command()
@click.argument("scenes", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-q", "--quiet", is_flag=True, callback=lambda c, p, v: cachedir.quiet_notes(v),
              help="only the errors and warnings, no `ok` lines")
@import_path_option
def check(scenes, quiet):
    """Report every error in SCENE… (nothing is rendered); `-` reads a scene from stdin."""
    status = 0
    if list(scenes).count("-") > 1:
        raise click.UsageError("`-` (stdin) may be given once")
    for path in scenes:
        if path == "-":
            path = STDIN
        elif (why := files.problem(path)) is not None:
            Console().usage_error(f"{path}: {why}")
            status = 2
            continue
        try:
            s = _load(path)
        except _SceneFailed as f:
            status = max(status, _report(f.diagnostics))
            continue
        params = f", {len(s.params)} param{'s' if len(s.params) != 1 else ''}" if s.params else ""
        shapes = "no shapes" if s.root is None else f"{s.dim}D scene"
        if not quiet:
            click.echo(f"{dg.printable(path)}: ok ({shapes}, {s.node_count} IR nodes{params})")
    return status


@cli.command("eval")
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("--points", "points_path", required=True, type=click.Path(dir_okay=False),
              help="a .npy array of numbers of shape (..., 3) ((..., 2) for a 2D scene)")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="by the extension: .npy (the leading axes kept), .txt or .csv (one point "
              "a line); -: print it  [default: print it]")
@click.option("--backend", type=click.Choice(["opencl", "python"]), default="python",
              show_default=True, help="opencl: the kernels (float32); python: the float64 oracle")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
              help="set a param (a vector as 1,2,3 or (1,2,3)); repeatable")
@click.option("--color", is_flag=True, help="the material colour (linear RGB, (..., 3)) instead")
@click.option("--device", help="OpenCL device: P:D or part of its name  [default: "
              "$SDFLANG_DEVICE, else the first CPU]")
@click.option("--engine", type=click.Choice(["auto", "compiled", "tape"]), default="auto",
              show_default=True, help="OpenCL: the scene's own compiled code, the shared tape "
              "interpreter, or by the scene's size")
@import_path_option
def eval_cmd(scene, points_path, output, backend, sets, color, device, engine):
    """Evaluate SCENE's distance (or colour) at the points of a .npy file. SCENE may be a
    bake (BAKE.npz, from `sdflang bake`): its grid's field is evaluated."""
    _need_scene(scene)
    params = parse_set(sets)
    _a_file_name(output)
    if not _is_stdout(output):
        _not_an_input(Path(output), [(scene, "the scene"),
                                     (points_path, "the points file")])
    fmt = "txt" if _is_stdout(output) else EVAL_FORMATS.get(Path(output).suffix.lower())
    if fmt is None:
        raise click.UsageError(f"cannot write {output}: -o takes a .npy, .txt or .csv file "
                               f"(or - for stdout)")
    out = None if _is_stdout(output) else _target(output)
    try:
        what = files.kind(os.stat(points_path).st_mode)
        if what is not None:  # a FIFO or a device would block np.load, or never end
            raise click.UsageError(f"cannot read the points file {points_path}: it is {what}, "
                                   f"not a regular file")
        pts = np.load(points_path, allow_pickle=False)
    except OSError as e:
        raise click.UsageError(f"cannot read the points file {points_path}: {e.strerror or e}") from None
    except ValueError:
        raise click.UsageError(f"{points_path} is not a .npy file of numbers") from None
    s = cli_bake.load(scene, params, engine) if cli_bake.is_bake(scene) else _load(scene)
    if out is not None:
        _not_an_input(out, _imports(s))
    if pts.ndim == 0 or pts.shape[-1] != s.dim or not np.issubdtype(pts.dtype, np.number):
        raise click.UsageError(f"{points_path} must hold an array of numbers of shape "
                               f"(..., {s.dim}) for this {s.dim}D scene, not {pts.dtype} "
                               f"{pts.shape}")
    try:
        if backend == "opencl" and s.root is not None:
            _prepare(s, engine, device, int(np.prod(pts.shape[:-1])))
        fn = s.color if color else s.eval
        result = fn(pts, params=params, backend=backend, device=device, engine=engine)
    except dg.SdfError as e:
        raise _SceneFailed(e.diagnostics) from None
    except (BackendUnavailable, DeviceError, EngineError) as e:
        raise click.UsageError(str(e)) from None
    if fmt == "npy":
        write_atomic(out, lambda tmp: _save_npy(tmp, result))
        return 0
    rows = result.reshape(-1, 3) if color else result.reshape(-1)
    delimiter = "," if fmt == "csv" else " "
    if _is_stdout(output):
        np.savetxt(sys.stdout, rows, fmt="%.17g", delimiter=delimiter)
    else:
        write_atomic(out, lambda tmp: np.savetxt(tmp, rows, fmt="%.17g", delimiter=delimiter))
    return 0


_RENDER_EPILOG = """\b
Background builds: after a render on the interpreter (the tape engine), `auto` builds the
scene's own compiled program in a detached, low-priority process for its next render (and
after a machine's first render, which compiles the scene, it builds the interpreter for the
next new scene). That process reads no input, writes nothing to this terminal and runs in /.
SDFLANG_BACKGROUND_BUILD=0 turns it off, =1 turns it on under CI (off when $CI is set).
"""


@cli.command(epilog=_RENDER_EPILOG)
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="png, jpg, tif or exr by the extension  [default: SCENE's stem + .png]")
@click.option("--width", type=click.IntRange(*bounds("width")),
              help="pixels; alone, the height follows the scene's aspect ratio  "
                   "[default: the scene's render(width), 640]")
@click.option("--height", type=click.IntRange(*bounds("height")),
              help="pixels; alone, the width follows the scene's aspect ratio  "
                   "[default: the scene's render(height), 360]")
@click.option("--aa", type=click.IntRange(*bounds("aa")),
              help="N×N samples per pixel  [default: the scene's render(aa), 1]")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
              help="set a param (a vector as 1,2,3 or (1,2,3)); repeatable")
@click.option("--aov", "aov_list", default="", metavar="LIST",
              help="EXR only: depth,normal,steps as extra float channels  [default: none]")
@click.option("--backend", type=click.Choice(["opencl", "python"]), default="opencl",
              show_default=True, help="the OpenCL kernels, or the numpy float64 oracle")
@click.option("--device", help="OpenCL device: P:D or part of its name  [default: "
              "$SDFLANG_DEVICE, else the first CPU]")
@click.option("--view", type=click.Choice(["beauty", "normals", "depth", "steps", "material"]),
              default="beauty", show_default=True, help="a debug view instead of the picture")
@click.option("--engine", type=click.Choice(["auto", "compiled", "tape"]), default="auto",
              show_default=True, help="OpenCL: the scene's own compiled code, the shared tape "
              "interpreter, or by the scene's size")
@cli_animate.options  # --frames, --animate, --ease, --fps
@click.option("-q", "--quiet", is_flag=True, callback=lambda c, p, v: cachedir.quiet_notes(v),
              help="nothing on stderr but errors and warnings")
@import_path_option
@cli_cluster.cluster_options
def render(scene, output, width, height, aa, sets, aov_list, backend, device, view, engine,
           quiet, **animation):
    """Render SCENE to an image, or with --frames and --animate to frames or a video
    (docs/animation.md). SCENE may be a bake (BAKE.npz, from `sdflang bake`): its grid is
    rendered with the settings it was baked with."""
    from . import image
    from .render import render as do_render

    _need_scene(scene)
    params = parse_set(sets)
    aovs = tuple(a.strip() for a in aov_list.split(",") if a.strip())
    for a in aovs:
        if a not in image.AOVS:
            raise click.UsageError(f"--aov takes {','.join(image.AOVS)}, not `{a}`")
    _a_file_name(output)
    if cli_animate.wanted(output, **animation):  # an animation: cli_animate.py
        return cli_animate.render(scene, output, params, aovs, width=width, height=height,
                                  aa=aa, backend=backend, device=device, view=view,
                                  engine=engine, quiet=quiet, scene_meta=render_meta,
                                  **animation)
    out = image_target(scene, output, aovs)
    if cli_bake.is_bake(scene):  # a bake: its own settings, no params (cli_bake.py)
        cli_cluster.not_for("a bake (it renders on this machine)")
        return cli_bake.render(scene, out, params, aovs, quiet, width=width, height=height,
                               aa=aa, backend=backend, device=device, view=view, engine=engine)
    s = _load(scene)
    _not_an_input(out, _imports(s))
    if s.root is None:
        raise _SceneFailed([dg.TypeErr(None, f"{scene} has no shapes to render")])
    console = Console(quiet)
    progress = Progress(console)
    chosen = engine
    if engine == "auto" and backend == "opencl" and prebuild.first_compiled(s):
        chosen = "compiled"  # a machine's first scene; the interpreter is built next
    do_render = cli_cluster.renderer(do_render)  # in bands on Dask with --workers/--scheduler
    try:
        r = do_render(s, width=width, height=height, aa=aa, params=params, backend=backend,
                      aov=bool(aovs), device=device, progress=progress, view=view,
                      engine=chosen)
    except dg.SdfError as e:
        raise _SceneFailed(e.diagnostics) from None
    except (DeviceError, EngineError) as e:
        raise click.UsageError(str(e)) from None
    finally:
        progress.close()
    write_rendered(out, r, aovs, render_meta(scene, s, r, params), view, console, "engine")
    if r.engine and engine == "auto":
        prebuild.start(s, scene, device, r.engine,  # what the next render will want
                       import_path=click.get_current_context().meta.get(IMPORT_PATH, ()))
    return 0


def image_target(scene: str, output: str | None, aovs: tuple = ()) -> Path:
    """`-o OUTPUT` of a command that writes SCENE's image (default: SCENE's stem + .png in the
    working directory), checked before any work is done: usage errors."""
    from . import image

    _a_file_name(output)
    out = Path(output) if output is not None else Path(Path(scene).stem + ".png")
    _not_an_input(out, [(scene, "the scene")])
    try:
        image.check_target(out, aovs)
    except image.ImageError as e:
        raise click.UsageError(str(e)) from None
    return out


def render_meta(scene: str, s, r, params) -> dict:
    """The metadata of a rendered image (`r`: render.Rendered or animation.Frame) of the scene
    `s` read from `scene` with `params`: the same for a frame of an animation and for watch."""
    return {"scene": scene, "source_sha256": hashlib.sha256(s.source.text.encode()).hexdigest(),
            "device": r.device, "engine": r.engine, "render_seconds": f"{r.seconds:.3f}",
            "settings": ", ".join(f"{k}={v}" for k, v in sorted(r.settings.items())),
            "params": ", ".join(f"{k}={','.join(f'{x:g}' for x in v)}"
                                for k, v in s.param_values(params).items())}


def write_rendered(out: Path, r, aovs, meta: dict, view: str, console, kind: str) -> None:
    """Write a render's image (with its AOVs and metadata) and say so, as render does for a
    scene and for a bake: `OUT: WxH, S s on DEVICE, ENGINE <kind>`."""
    from . import image

    try:
        image.write(out, r.rgba, r.aov, aovs, {**meta, "view": view}, display=r.display)
    except image.ImageError as e:
        raise click.UsageError(str(e)) from None
    h, w = r.rgba.shape[:2]
    on = f"{r.device}, {r.engine} {kind}" if r.engine else r.device
    console.note(f"{out}: {w}x{h}, {r.seconds:.2f} s on {on}")


@cli.command()
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="the .cl file; -: stdout  [default: stdout]")
@import_path_option
def compile(scene, output):
    """Write SCENE as one self-contained OpenCL C file."""
    _need_scene(scene)
    out = None
    if not _is_stdout(output):
        _a_file_name(output)
        _not_an_input(Path(output), [(scene, "the scene")])
        if Path(output).suffix.lower() != ".cl":
            raise click.UsageError(f"cannot write {output}: compile writes OpenCL C, to a .cl "
                                   f"file (or - for stdout)")
        out = _target(output)
    s = _load(scene)
    if s.root is None:
        raise _SceneFailed([dg.TypeErr(None, f"{scene} has no shapes to compile")])
    if out is not None:
        _not_an_input(out, _imports(s))
    text = s.opencl_source()
    if out is not None:
        write_atomic(out, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    else:
        click.echo(text, nl=False)
    return 0


@cli.command()
@click.option("--device", help="the device to mark as in use")
def devices(device):
    """List the OpenCL devices and the one sdflang uses."""
    from .opencl import runtime

    found = runtime.all_devices()
    if not found:
        raise click.UsageError("no OpenCL device found (pip install pocl-binary-distribution)")
    try:
        chosen = runtime.choose(device)[0]
    except DeviceError as e:
        raise click.UsageError(str(e)) from None
    for ident, p, d in found:
        mark = "*" if ident == chosen else " "
        click.echo(f"{mark} {ident}  {d.name.strip()}  [{p.name.strip()}, {p.version.strip()}]")
    return 0


@cli.group()
def cache():
    """sdflang's cache (PoCL binaries, parser tables, parsed scene files)."""


@cache.command("clear")
def cache_clear():
    """Delete the cache directory."""
    from .opencl import runtime

    d, existed, failed = runtime.clear_cache()
    if failed:
        more = f" and {len(failed) - 3} more" if len(failed) > 3 else ""
        Console().write(f"sdflang: did not remove {d}: " + "; ".join(failed[:3]) + more)
        return 1
    click.echo(f"removed {d}" if existed else f"nothing to remove: {d} does not exist")
    return 0


@cache.command("dir")
def cache_dir_cmd():
    """Print the cache directory."""
    from .opencl import runtime

    click.echo(str(runtime.cache_dir()))
    return 0


from . import cli_geometry  # noqa: E402 - registers mesh, contour and bake
from . import cli_watch  # noqa: E402 - registers watch

del cli_geometry, cli_watch

from . import cli_serve  # noqa: E402 - registers serve
from . import cli_fmt  # noqa: E402 - registers fmt
from . import cli_lsp  # noqa: E402 - registers lsp

del cli_serve, cli_fmt, cli_lsp


def _save_npy(tmp: str, arr) -> None:
    with open(tmp, "wb") as f:
        np.save(f, arr)


def _usage_error(e: click.ClickException) -> None:
    """click's errors in the form of every other diagnostic: `sdflang: error[E030]: …`, a
    suggestion as `= help:`, else where the options are listed."""
    text = e.format_message().strip()
    message, _, hint = text.partition(" Did you mean ")
    message = message.rstrip(".")
    if message[:1].isupper() and message[1:2].islower():
        message = message[0].lower() + message[1:]
    ctx = getattr(e, "ctx", None)
    if hint:
        help = f"did you mean {hint}"
    elif ctx is not None and type(e) is not click.UsageError:  # click's own parse errors:
        help = f"`{ctx.command_path} --help` lists what it takes"  # not a command's own
    else:
        help = None
    Console().usage_error(message, help)


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    try:
        with terminable():
            rv = cli.main(args=argv, prog_name="sdflang", standalone_mode=False)
        return rv if isinstance(rv, int) else 0
    except _SceneFailed as f:
        return _report(f.diagnostics)
    except click.exceptions.Exit as e:
        return e.exit_code
    except click.ClickException as e:
        _usage_error(e)
        return 2
    except click.exceptions.Abort:  # click's form of Ctrl-C
        click.echo("interrupted", err=True)
        return 1
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        return 1
    except Terminated as t:  # SIGTERM, SIGHUP: every file being written is removed
        click.echo(f"terminated ({t.name})", err=True)
        return t.status
    except atomic.WriteError as e:  # found while writing (a full disk): named as the target
        Console().usage_error(str(e))
        return 2
    except Exception as e:  # noqa: BLE001 - the last line of defence: no traceback for users
        click.echo(dg.printable(f"sdflang: internal error: {type(e).__name__}: {e}"), err=True)
        return 1


def run() -> None:
    """The `sdflang` command: main(), then, once every output is flushed, the end of the
    process without Python's and OpenCL's teardown (some 45 ms of releasing what the system
    takes back anyway: contexts, programs, buffers, every module)."""
    status = main()
    cachedir.cleanup()  # a private directory standing in for an unusable cache
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more can be said there
            pass
    os._exit(status)


if __name__ == "__main__":
    run()
