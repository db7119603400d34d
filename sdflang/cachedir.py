"""sdflang's own cache directory: PoCL's compiled kernels, the program binaries, the parser's
tables and the parsed scene files (syntax/reader.py).

The cache is an optimisation and never stops work: a cache directory that cannot be created or
written (a read-only one, a path that is a regular file or under one) is replaced by a private
temporary directory for the process, removed at its end (`cleanup`), and the user is told once.
Every entry sdflang writes itself is sealed (`seal`): a header with its length and sha256,
checked (`unseal`) before anything reads the entry; a damaged entry is treated as absent.
"""
from __future__ import annotations

import atexit
import hashlib
import os
import shutil
import stat
import struct
import tempfile
from pathlib import Path

ENV_CACHE = "SDFLANG_CACHE_DIR"

_MAGIC = b"sdfcache"
_HEADER = struct.Struct("<8sQ32s")  # magic, length, sha256 of what follows


def cache_dir() -> Path:
    """$SDFLANG_CACHE_DIR, else $XDG_CACHE_HOME/sdflang, else ~/.cache/sdflang: the directory
    configured (`usable_dir` is the one to use), made absolute from the working directory: a
    background build (prebuild.py) runs in / and PoCL is given this path, so a relative one
    would name another directory there."""
    base = os.environ.get(ENV_CACHE) or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sdflang")
    return Path(os.path.abspath(base))


_USABLE: dict = {}  # configured path -> (directory used, whether it is the configured one)
_NOTED: set = set()


_QUIET: list = [False]


def quiet_notes(quiet: bool) -> bool:
    """The command line's --quiet: no notes (the option's callback; returns `quiet`)."""
    _QUIET[0] = bool(quiet)
    return bool(quiet)


def note_once(text: str) -> None:
    """A one-line note on stderr, once per process for the same text (not under --quiet)."""
    if text in _NOTED:
        return
    _NOTED.add(text)
    from .console import Console

    Console(quiet=_QUIET[0]).note(f"sdflang: {text}")


def damaged(what: str) -> None:
    """Say (once) that a damaged entry of the cache was found, and removed: `what` is made
    again from its source."""
    note_once(f"removed a damaged cache entry ({what}); making it again")


def _why_unusable(d: Path) -> str | None:
    """Why `d` cannot be the cache directory, or None when it can."""
    try:
        d.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        return "it is not a directory"
    except OSError as e:
        return e.strerror or type(e).__name__
    if not d.is_dir():
        return "it is not a directory"
    if not os.access(d, os.W_OK | os.X_OK):
        return "it is not writable"
    return None


def usable_dir() -> tuple[Path, bool]:
    """(the cache directory to use, whether it is the configured one, kept across runs): the
    configured one if it can be created and written, else a private temporary directory (said
    once)."""
    configured = cache_dir()
    got = _USABLE.get(configured)
    if got is None:
        why = _why_unusable(configured)
        if why is None:
            got = (configured, True)
        else:
            note_once(f"cannot use the cache directory {_printable(str(configured))} ({why}); "
                      f"working without a cache")
            got = (private_dir(), False)
        _USABLE[configured] = got
    return got


def usable_subdir(name: str) -> Path | None:
    """The directory `name` in root(), made if need be (anything else in its place, sdflang's
    own, removed), or None if it cannot be made there."""
    d = root() / name
    try:
        if os.path.lexists(d) and not d.is_dir():
            remove(d)
        d.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return d if d.is_dir() and os.access(d, os.W_OK | os.X_OK) else None


_PRIVATE: list = []


def private_dir() -> Path:
    """A private temporary directory, removed at the end of the process (cleanup)."""
    d = Path(tempfile.mkdtemp(prefix="sdflang-cache-"))
    atexit.register(shutil.rmtree, d, True)
    _PRIVATE.append(d)
    return d


def root() -> Path:
    """The cache directory to use (usable_dir)."""
    return usable_dir()[0]


def persistent() -> bool:
    """Whether what is written in root() is kept for the next process."""
    return usable_dir()[1]


def cleanup() -> None:
    """Remove the private directories made in place of an unusable cache: at the end of the
    process (cli.run, which ends it without Python's exit handlers; else at exit)."""
    for configured, (d, kept) in list(_USABLE.items()):
        if not kept:
            del _USABLE[configured]
    while _PRIVATE:
        shutil.rmtree(_PRIVATE.pop(), ignore_errors=True)


def seal(data: bytes) -> bytes:
    """`data` behind a header of its length and sha256 (unseal checks both)."""
    return _HEADER.pack(_MAGIC, len(data), hashlib.sha256(data).digest()) + data


def unseal(blob: bytes) -> bytes | None:
    """The data `seal` wrapped, or None if `blob` is not exactly that (truncated, longer,
    altered, not an entry of this form)."""
    if len(blob) < _HEADER.size:
        return None
    magic, length, digest = _HEADER.unpack_from(blob)
    data = blob[_HEADER.size:]
    if magic != _MAGIC or length != len(data) or hashlib.sha256(data).digest() != digest:
        return None
    return data


def read_sealed(path: Path) -> bytes | None:
    """The checked contents of a sealed regular file, else None (absent, damaged, not a
    regular file: a FIFO is not waited on)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        with os.fdopen(fd, "rb", closefd=False) as f:
            return unseal(f.read())
    except OSError:
        return None
    finally:
        os.close(fd)


def write_sealed(path: Path, data: bytes) -> bool:
    """Write `data` sealed to `path`, whole or not at all (atomic.py); False if it could not be
    (the cache is an optimisation)."""
    from .atomic import write_atomic

    try:
        if os.path.lexists(path.parent) and not path.parent.is_dir():
            remove(path.parent)  # (sdflang's own folder of entries: something else in its way)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir() and not path.is_symlink():  # not an entry: in the entry's way
            shutil.rmtree(path)
        write_atomic(path, lambda tmp: Path(tmp).write_bytes(seal(data)))
        return True
    except OSError:
        return False


def remove(path: Path) -> None:
    """Remove an entry, whatever it is (a directory in the place of a file too)."""
    try:
        if os.path.isdir(path) and not os.path.islink(path):
            shutil.rmtree(path, ignore_errors=True)
        else:
            os.unlink(path)
    except OSError:
        pass


def _printable(text: str) -> str:
    return "".join(ch if ch.isprintable() else f"\\x{ord(ch):02x}" for ch in text)
