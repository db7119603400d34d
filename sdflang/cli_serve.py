"""`sdflang serve SCENE`: the preview page (docs/serve.md; the server is sdflang/serve/)."""
from __future__ import annotations

import asyncio
import errno
from pathlib import Path

import click

from .cli import _SceneFailed, _need_scene, cli, import_path_option, IMPORT_PATH, parse_set
from .console import Console

DEFAULT_PORT = 8765


@cli.command()
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("--port", type=click.IntRange(0, 65535), default=DEFAULT_PORT, show_default=True,
              help="the TCP port; 0 takes any free one")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="the address to listen on; anything but a loopback address shows the scene "
                   "to the network (docs/serve.md, Security)")
@click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
              help="a param's first value on the page (a vector as 1,2,3); repeatable")
@click.option("--device", help="OpenCL device: P:D or part of its name  [default: "
              "$SDFLANG_DEVICE, else the first CPU]")
@click.option("--engine", type=click.Choice(["auto", "compiled", "tape"]), default="auto",
              show_default=True, help="auto: the tape interpreter at once, the scene's "
              "compiled program built beside it for the next frames")
@import_path_option
def serve(scene, port, host, sets, device, engine):
    """Serve a live preview page of SCENE on http://127.0.0.1:PORT/: sliders for its params,
    orbit, pan and zoom, and a new frame on every save of the scene or a file it imports.
    Ctrl-C stops it."""
    from . import diagnostics as dg
    from .serve.server import Preview

    _need_scene(scene)
    params = parse_set(sets)
    import_path = click.get_current_context().meta.get(IMPORT_PATH, ())
    preview = Preview(Path(scene), name=scene, sets=params, engine=engine, device=device,
                      import_path=import_path, host=host, port=port)
    console = Console()

    async def run():
        try:
            await preview.start()
        except OSError as e:
            await preview.stop()
            why = "the port is in use (--port 0 takes a free one)" \
                if e.errno == errno.EADDRINUSE else (e.strerror or str(e))
            raise click.UsageError(f"cannot listen on {host}:{port}: {why}") from None
        scene_now = preview.state.scene
        if scene_now is not None and params:
            try:
                scene_now.param_values(params)
            except dg.SdfError as e:
                await preview.stop()
                raise _SceneFailed(e.diagnostics) from None
        for d in preview.state.diagnostics:
            console.write(d["text"])
        if host not in ("127.0.0.1", "localhost", "::1"):
            console.write(f"sdflang: warning: listening on {host}: the scene and its folder's "
                          f".sdf files can be read from other machines")
        console.write(f"serving {scene} at {preview.url}")
        try:
            await asyncio.Event().wait()  # until Ctrl-C
        finally:
            await preview.stop()

    try:
        asyncio.run(run())
    except KeyboardInterrupt:
        console.write("stopped")
    return 0
