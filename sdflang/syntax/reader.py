"""Source files -> AST, keeping what was parsed: bytes are decoded and checked here, and the AST
of a file is stored in sdflang's cache directory (as Python keeps .pyc files), under a key made
of the file's name and text and of the parser itself (the grammar, parser.py, ast.py and lark's
version). A file parsed before with the same key is read back without importing lark at all —
a tenth of a second of a small scene's start. Only files parse through the cache (text given
directly does not), and only successful parses are kept; a syntax error is always found anew.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import pickle
from pathlib import Path

from .. import diagnostics as dg
from ..atomic import write_atomic
from ..cachedir import cache_dir
from ..diagnostics import Source
from ..resources import read_text
from . import ast

FOLDER = "ast"
KEEP = 400  # files; beyond that the oldest half is removed when one more is written


def decode(data: bytes, name: str) -> Source:
    """Bytes of a file -> Source, or SdfError for input that is not a program."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        ok = data[: e.start].decode("utf-8")
        src = Source(name, ok)
        sp = dg.span_at(src, len(ok), len(ok))
        raise dg.SdfError([dg.InputError(
            sp, f"the file is not valid UTF-8 (byte 0x{data[e.start]:02x} at offset {e.start})")])
    if text.startswith("\ufeff"):
        text = text[1:]
    return check_text(Source(name, text))


def check_text(source: Source) -> Source:
    if source.text.startswith("\ufeff"):  # a byte-order mark is not part of the program
        source = Source(source.name, source.text[1:])
    nul = source.text.find("\0")
    if nul >= 0:
        raise dg.SdfError([dg.InputError(dg.span_at(source, nul, nul + 1),
                                         "the file contains a NUL byte")])
    return source


@functools.cache
def parser_key() -> bytes:
    """What the parse of a text depends on besides the text: the grammar, this package's parser
    and AST modules, and lark (its __init__, which carries its version)."""
    h = hashlib.sha256(read_text("grammar", "sdf.lark").encode())
    here = Path(__file__).resolve().parent
    for name in ("parser.py", "guard.py", "ast.py", "reader.py"):
        h.update((here / name).read_bytes())
    spec = importlib.util.find_spec("lark")
    if spec is not None and spec.origin:
        h.update(Path(spec.origin).read_bytes())
    return h.digest()


class _Pickler(pickle.Pickler):
    """Pickles an AST without its Source: every span's source is the one being parsed."""

    def __init__(self, f, source: Source):
        super().__init__(f, protocol=pickle.HIGHEST_PROTOCOL)
        self.source = source

    def persistent_id(self, obj):
        return "source" if obj is self.source else None


class _Unpickler(pickle.Unpickler):
    def __init__(self, f, source: Source):
        super().__init__(f)
        self.source = source

    def persistent_load(self, pid):
        if pid != "source":
            raise pickle.UnpicklingError(f"unknown reference {pid!r}")
        return self.source


def _entry(source: Source) -> Path:
    h = hashlib.sha256(parser_key())
    h.update(source.name.encode("utf-8", "surrogatepass") + b"\0")
    h.update(source.text.encode("utf-8", "surrogatepass"))
    return cache_dir() / FOLDER / f"{h.hexdigest()[:32]}.pickle"


def _recall(path: Path, source: Source) -> ast.Program | None:
    try:
        with open(path, "rb") as f:
            prog = _Unpickler(f, source).load()
    except FileNotFoundError:
        return None
    except Exception:  # noqa: BLE001 - a damaged or foreign entry is parsed again
        return None
    if not isinstance(prog, ast.Program):
        return None
    try:
        os.utime(path)  # the oldest entries are the ones removed
    except OSError:
        pass
    return prog


def _keep(path: Path, source: Source, prog: ast.Program) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)

        def write(tmp):
            with open(tmp, "wb") as f:
                _Pickler(f, source).dump(prog)

        write_atomic(path, write)
        entries = list(path.parent.glob("*.pickle"))
        if len(entries) > KEEP:
            entries.sort(key=lambda p: p.stat().st_mtime)
            for old in entries[: len(entries) // 2]:
                old.unlink(missing_ok=True)
    except (OSError, RecursionError, pickle.PicklingError):
        pass  # the cache is an optimisation: a scene that cannot be kept is parsed next time


def parse(source: Source, cached: bool = False) -> ast.Program:
    """Parse one source (parser.parse: SdfError with every syntax error found); with `cached`,
    through the cache of parsed files."""
    check_text(source)
    if not cached:
        from .parser import parse as parse_text

        return parse_text(source)
    path = _entry(source)
    prog = _recall(path, source)
    if prog is None:
        from .parser import parse as parse_text

        prog = parse_text(source)
        _keep(path, source, prog)
    return prog
