"""Source files -> AST, keeping what was parsed: bytes are decoded and checked here, and the AST
of a file is stored in sdflang's cache directory (as Python keeps .pyc files), under a key made
of the file's name and text and of the parser itself (the grammar, parser.py, ast.py and lark's
version). A file parsed before with the same key is read back without importing lark at all —
a tenth of a second of a small scene's start. Only files parse through the cache (text given
directly does not), and only successful parses are kept; a syntax error is always found anew.
An entry is JSON that can only be read back into the AST's classes (astcode.py: reading one
runs nothing, whatever a file planted there holds), sealed with its length and sha256
(cachedir.seal): a damaged entry is removed, said once, and the file parsed again.
"""
from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
from pathlib import Path

from .. import diagnostics as dg
from .. import cachedir
from ..diagnostics import Source
from ..resources import read_text
from . import ast, astcode

FOLDER = "ast"
SUFFIX = ".ast"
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
    for name in ("parser.py", "lalr.py", "guard.py", "ast.py", "reader.py", "astcode.py"):
        h.update((here / name).read_bytes())
    spec = importlib.util.find_spec("lark")
    if spec is not None and spec.origin:
        h.update(Path(spec.origin).read_bytes())
    return h.digest()


def _entry(source: Source) -> Path:
    h = hashlib.sha256(parser_key())
    h.update(source.name.encode("utf-8", "surrogatepass") + b"\0")
    h.update(source.text.encode("utf-8", "surrogatepass"))
    return cachedir.root() / FOLDER / f"{h.hexdigest()[:32]}{SUFFIX}"


def _recall(path: Path, source: Source) -> ast.Program | None:
    data = cachedir.read_sealed(path)
    try:
        if data is None:
            raise ValueError("not whole")
        prog = astcode.decode(data, source)
    except RecursionError:  # nested beyond this stack (a deeper one than the writer's)
        return None
    except ValueError:  # not an entry this reader made: parsed again
        if os.path.lexists(path):
            cachedir.remove(path)
            cachedir.damaged("a parsed file")
        return None
    try:
        os.utime(path)  # the oldest entries are the ones removed
    except OSError:
        pass
    return prog


def _keep(path: Path, prog: ast.Program) -> None:
    if not cachedir.persistent():
        return
    try:
        data = astcode.encode(prog)
    except (RecursionError, TypeError):
        return  # the cache is an optimisation: a scene that cannot be kept is parsed next time
    if not cachedir.write_sealed(path, data):
        return
    try:
        entries = [p for p in path.parent.iterdir()]
        stale = [p for p in entries if p.suffix != SUFFIX]  # another format's: never read
        entries = [p for p in entries if p.suffix == SUFFIX]
        if len(entries) > KEEP:
            entries.sort(key=lambda p: p.stat().st_mtime)
            stale += entries[: len(entries) // 2]
        for old in stale:
            if not old.name.startswith("."):  # (a temporary file being written)
                old.unlink(missing_ok=True)
    except OSError:
        pass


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
        _keep(path, prog)
    return prog
