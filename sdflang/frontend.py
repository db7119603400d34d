"""The front end as one call: text or file -> parsed, elaborated Scene (or SdfError)."""
from __future__ import annotations

import os
from pathlib import Path

from . import diagnostics as dg
from . import files, gcpause
from .deep import TooDeep, run_deep
from .elaborate import Elaborator, FileCtx
from .scene import Scene
from .syntax.reader import check_text, decode, parse


def is_path(src) -> bool:
    """Whether `load` takes `src` for a file's path: a PathLike, or a str that ends in `.sdf`
    and has no newline (every other str is source text)."""
    return isinstance(src, os.PathLike) or (isinstance(src, str) and "\n" not in src
                                            and src.endswith(".sdf"))


def _source_of(src: str | bytes | os.PathLike, name: str | None, overlay):
    if isinstance(src, (bytes, bytearray)):
        return decode(bytes(src), name or "<input>"), None
    if is_path(src):
        path = Path(src)
        try:
            resolved = files.resolve(path)
            if resolved in overlay:
                return check_text(dg.Source(name or str(path), overlay[resolved])), resolved
            data = files.read(path)
        except OSError as e:
            raise dg.SdfError([dg.InputError(None, f"cannot read {path}: {files.error_text(e)}")]) from None
        except files.Refused as e:
            raise dg.SdfError([dg.InputError(None, f"cannot read {path}: {e.message}",
                                             help=e.help)]) from None
        return decode(data, name or str(path)), resolved
    return check_text(dg.Source(name or "<input>", str(src))), None


def _front(source: dg.Source, path: Path | None, roots: files.ImportRoots, overlay,
           values) -> Scene:
    prog = parse(source, cached=path is not None)
    return Elaborator(roots, overlay, values).program(prog, FileCtx(source, path))


def load(src: str | bytes | os.PathLike, name: str | None = None, *,
         import_path=(), overlay=None, values=None) -> Scene:
    """Parse and elaborate a scene into a `Scene`.

    `src` is a path (an `os.PathLike`, or a str that ends in `.sdf` and has no newline), the
    bytes of a file (UTF-8), or else the source text itself; `name` is the file name
    diagnostics show (default: the path, or `<input>`). Imports are found relative to the
    file, or to the working directory for bytes and text, and read only from `.sdf` files
    under that directory, under a directory of `import_path` (a list of paths) or of
    $SDFLANG_PATH. A scene file, and each import, is a regular file of at most 16 MiB. A
    path that cannot be read, and every error in the scene, raise `SdfError` carrying all
    the diagnostics found (`e.diagnostics`).

    For an editor: `overlay` maps resolved paths to texts read instead of those files (its
    unsaved buffers: the scene's own file, or an import), and a dict passed as `values` is
    filled with the value each `let` takes, keyed by (file name, offset of its name), and each
    `param`'s ParamInfo."""
    if isinstance(import_path, (str, os.PathLike)):
        import_path = [import_path]  # one directory
    overlay = overlay or {}
    source, path = _source_of(src, name, overlay)
    roots = files.ImportRoots.of(path, import_path)
    # elaboration makes millions of small objects and no cycles worth collecting: the cyclic
    # collector's passes over them cost a fifth of a big scene's time
    try:
        with gcpause.paused():
            return run_deep(_front, source, path, roots, overlay, values)
    except TooDeep:
        raise dg.SdfError([dg.LimitError(dg.span_at(source, 0, 0),
                                         "the scene is nested too deeply to compile")]) from None


def check(src: str | bytes | os.PathLike, name: str | None = None, *,
          import_path=(), overlay=None, values=None) -> list[dg.Diagnostic]:
    """Every diagnostic of a scene, the arguments as for `load`: a list of
    `Diagnostic`, its errors, then its warnings (empty when the scene is fine); `str(d)` or
    `d.render()` gives the text the command line prints."""
    try:
        scene = load(src, name, import_path=import_path, overlay=overlay, values=values)
    except dg.SdfError as e:
        return [*e.diagnostics, *e.warnings]
    return list(scene.warnings)
