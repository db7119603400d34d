"""`sdflang render BAKE.npz` and `sdflang eval BAKE.npz`: the commands take a bake where they
take a scene, recognised by its extension (docs/geometry.md, "Rendering and evaluating a
bake"); the rest of each command is cli.py's."""
from __future__ import annotations

import hashlib
from pathlib import Path

import click

BAKE_SUFFIX = ".npz"


def is_bake(path: str) -> bool:
    """Whether the input `path` is a bake (.npz); a usage error for a NanoVDB file, which
    sdflang writes but does not read."""
    suffix = Path(path).suffix.lower()
    if suffix == ".nvdb":
        raise click.UsageError(f"{path}: sdflang writes NanoVDB files but does not read them "
                               f"back; render or evaluate the .npz bake instead (sdflang bake "
                               f"SCENE -o OUT.npz)")
    return suffix == BAKE_SUFFIX


def load(path: str, params: dict, engine: str):
    """The bake at `path` (geometry.bakeview.BakeScene); usage errors for --set and --engine,
    the bake's E002 for a file that is not one."""
    from .cli import _SceneFailed
    from . import diagnostics as dg
    from .geometry.bakeview import load_bake

    if params:
        raise click.UsageError(f"--set does not apply to {path}: a bake's params were fixed "
                               f"when it was baked (bake the scene again with --set)")
    if engine not in (None, "auto"):
        raise click.UsageError(f"--engine does not apply to {path}: a bake runs on the grid "
                               f"program")
    try:
        return load_bake(path)
    except dg.SdfError as e:
        raise _SceneFailed(e.diagnostics) from None


def render(path: str, out: Path, params: dict, aovs: tuple, quiet: bool, *, width, height,
           aa, backend, device, view, engine) -> int:
    """`sdflang render BAKE.npz`: the picture with the bake's settings (its meta) and the
    options given."""
    from . import diagnostics as dg
    from .cli import _SceneFailed, write_rendered
    from .console import Console, Progress
    from .opencl.runtime import DeviceError

    bake = load(path, params, engine)
    console = Console(quiet)
    progress = Progress(console)
    try:
        r = bake.rendered(width, height, aa, backend, aov=bool(aovs), device=device,
                          progress=progress, view=view)
    except dg.SdfError as e:
        raise _SceneFailed(e.diagnostics) from None
    except DeviceError as e:
        raise click.UsageError(str(e)) from None
    finally:
        progress.close()
    meta = {"scene": path, "baked_from": str(bake.meta.get("scene", "")),
            "source_sha256": str(bake.meta.get("source_sha256", "")),
            "bake_sha256": hashlib.sha256(Path(path).read_bytes()).hexdigest(),
            "device": r.device, "engine": r.engine, "render_seconds": f"{r.seconds:.3f}",
            "settings": ", ".join(f"{k}={v}" for k, v in sorted(r.settings.items()))}
    write_rendered(out, r, aovs, meta, view, console, "program")
    return 0
