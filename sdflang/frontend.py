"""The front end as one call: text or file -> parsed, elaborated Scene (or SdfError)."""
from __future__ import annotations

import gc
import os
from pathlib import Path

from . import diagnostics as dg
from .deep import TooDeep, run_deep
from .elaborate import Elaborator, FileCtx
from .scene import Scene
from .syntax.reader import check_text, decode, parse


def is_path(src) -> bool:
    """Whether `load` takes `src` for a file's path: a PathLike, or a str that ends in `.sdf`
    and has no newline (every other str is source text)."""
    return isinstance(src, os.PathLike) or (isinstance(src, str) and "\n" not in src
                                            and src.endswith(".sdf"))


def _source_of(src: str | bytes | os.PathLike, name: str | None):
    if isinstance(src, (bytes, bytearray)):
        return decode(bytes(src), name or "<input>"), None
    if is_path(src):
        path = Path(src)
        try:
            data = path.read_bytes()
        except OSError as e:
            raise dg.SdfError([dg.InputError(None, f"cannot read {path}: {e.strerror or e}")]) from None
        return decode(data, name or str(path)), path.resolve()
    return check_text(dg.Source(name or "<input>", str(src))), None


def _front(source: dg.Source, path: Path | None) -> Scene:
    prog = parse(source, cached=path is not None)
    return Elaborator().program(prog, FileCtx(source, path))


def load(src: str | bytes | os.PathLike, name: str | None = None) -> Scene:
    """Parse and elaborate a scene into a `Scene`.

    `src` is a path (an `os.PathLike`, or a str that ends in `.sdf` and has no newline), the
    bytes of a file (UTF-8), or else the source text itself; `name` is the file name
    diagnostics show (default: the path, or `<input>`). Imports are found relative to the
    file, or to the working directory for bytes and text. A path that cannot be read, and
    every error in the scene, raise `SdfError` carrying all the diagnostics found
    (`e.diagnostics`)."""
    source, path = _source_of(src, name)
    # elaboration makes millions of small objects and no cycles worth collecting: the cyclic
    # collector's passes over them cost a fifth of a big scene's time
    collecting = gc.isenabled()
    gc.disable()
    try:
        return run_deep(_front, source, path)
    except TooDeep:
        raise dg.SdfError([dg.LimitError(dg.span_at(source, 0, 0),
                                         "the scene is nested too deeply to compile")]) from None
    finally:
        if collecting:
            gc.enable()


def check(src: str | bytes | os.PathLike, name: str | None = None) -> list[dg.Diagnostic]:
    """Every diagnostic of a scene, `src` and `name` as for `load`: a list of `Diagnostic`,
    its errors, then its warnings (empty when the scene is fine); `str(d)` or `d.render()`
    gives the text the command line prints."""
    try:
        scene = load(src, name)
    except dg.SdfError as e:
        return [*e.diagnostics, *e.warnings]
    return list(scene.warnings)
