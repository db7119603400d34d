"""`sdflang watch SCENE`: render SCENE, then again after every save of it or of a file it
imports, until Ctrl-C (docs/watch.md; the loop is watch.py)."""
from __future__ import annotations

import re
from pathlib import Path

import click

from . import atomic, cli_bake, diagnostics as dg
from .cli import (_SceneFailed, _imports, _load, _need_scene, _not_an_input, _report,
                  cli, image_target, parse_set, render, render_meta,
                  write_rendered)
from .console import Console, Progress
from .opencl.program import EngineError
from .opencl.runtime import DeviceError

# render's options that watch takes too (the same click options: the same names, checks and
# help); watch renders on OpenCL only, without AOVs
RENDER_OPTIONS = ("output", "width", "height", "aa", "sets", "device", "view", "engine",
                  "quiet", "import_path")

_EPILOG = """\b
Engines: each render after an edit is on the engine that answers soonest: the scene's
compiled program if it is built already, else the tape interpreter, while the compiled
program is built in the background for the renders after it (an edit of the camera or of a
param's default keeps the program; a new number or colour in a shape makes a new one).
A broken edit prints its diagnostics and leaves the last image as it was. docs/watch.md.
"""


@cli.command(epilog=_EPILOG)
@click.argument("scene", type=click.Path(dir_okay=False))
def watch(scene, output, width, height, aa, sets, device, view, engine, quiet):
    """Render SCENE to an image, then again whenever SCENE or a file it imports is saved,
    until Ctrl-C."""
    from .live import Engines
    from .opencl import runtime
    from .watch import Watch

    _need_scene(scene)
    if cli_bake.is_bake(scene):
        raise click.UsageError(f"{scene} is a bake: watch takes a scene (.sdf)")
    params = parse_set(sets)
    out = image_target(scene, output)
    try:
        runtime.get_runtime(device)
    except DeviceError as e:
        raise click.UsageError(str(e)) from None
    console = Console(quiet)
    current = []  # the Engines of the version of the scene last rendered

    def draw(s) -> None:
        _not_an_input(out, _imports(s))
        if s.root is None:
            raise _SceneFailed([dg.TypeErr(None, f"{scene} has no shapes to render")])
        if current:
            current.pop().close()  # its background build is not needed any more
        current.append(Engines(s, device, engine))
        progress = Progress(console)
        try:
            r = current[0].render(params, progress=progress, view=view, width=width,
                                  height=height, aa=aa)
        except dg.SdfError as e:
            raise _SceneFailed(e.diagnostics) from None
        finally:
            progress.close()
        write_rendered(out, r, (), render_meta(scene, s, r, params), view, console, "engine")

    def attempt():
        try:
            s = _load(scene)
        except _SceneFailed as f:
            _report(f.diagnostics)
            return False, named_files(scene, f.diagnostics)
        try:
            draw(s)
        except _SceneFailed as f:
            _report(f.diagnostics)
        except (click.UsageError, DeviceError, EngineError, atomic.WriteError) as e:
            console.usage_error(str(e))
        return True, list(s.files)

    console.note(f"sdflang: watching {scene} and its imports (Ctrl-C stops)")
    try:
        Watch(scene, attempt, console.note).run()
    except KeyboardInterrupt:
        Console().write("stopped")
    return 0


watch.params.extend(p for p in render.params if p.name in RENDER_OPTIONS)


IMPORT = re.compile(r'\bimport\s*"([^"\\\n]*)"')  # the language's `import "PATH";`


def named_files(scene: str, diagnostics) -> list:
    """The files a failed load of `scene` may have failed for, to watch until a load succeeds:
    those its `diagnostics` are in (an import with an error), and the files that the scene and
    those import, read or not (one not made yet, say)."""
    names = {d.span.source.name for d in diagnostics if d.span is not None}
    files = dict.fromkeys([Path(scene), *(Path(n) for n in sorted(names) if Path(n).is_file())])
    for f in list(files):
        try:
            text = f.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue
        files.update(dict.fromkeys(f.parent / path for path in IMPORT.findall(text)))
    return list(files)
