"""Which files a scene may be read from, and reading them.

A scene, and every file it imports, is read only from a regular file of at most `MAX_BYTES`
(a FIFO, a device such as /dev/zero, a directory or a socket is refused before it is read:
it could block, or never end). An import is further confined (`ImportRoots`): to `.sdf` files
that, symbolic links resolved, lie under the main scene's directory (the working directory for a
scene given as text or bytes), or under a directory the user allows with `--import-path`,
`$SDFLANG_PATH` or `load(..., import_path=[...])`. A refusal is a `Refused` saying which rule
refused the file and how to allow it. An imported file that fails to parse and does not look
like a scene (`looks_like_scene`) is never quoted in a diagnostic.
"""
from __future__ import annotations

import errno
import os
import re
import stat
from pathlib import Path

MAX_BYTES = 16 * 1024 * 1024  # of one scene file, imports included (docs/language.md, Limits)
ENV = "SDFLANG_PATH"  # more directories imports may read from, os.pathsep-separated
SUFFIX = ".sdf"

_OPEN_FLAGS = (os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
               | getattr(os, "O_CLOEXEC", 0))

# what a file that is not a regular file is, by its type
_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
          (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
          (stat.S_ISSOCK, "a socket"))


class Refused(Exception):
    """A file sdflang will not read: `message` names the rule, `help` how to allow it."""

    def __init__(self, message: str, help: str | None = None):
        super().__init__(message)
        self.message = message
        self.help = help


def size_text(n: int) -> str:
    return f"{n // (1024 * 1024)} MiB" if n % (1024 * 1024) == 0 else f"{n:,} bytes"


def kind(mode: int) -> str | None:
    """What a file of `mode` is when it is not a regular file (None when it is one)."""
    if stat.S_ISREG(mode):
        return None
    return next((name for test, name in _KINDS if test(mode)), "not a regular file")


def error_text(e: OSError) -> str:
    """An OSError as a message's tail: `no such file or directory`."""
    if e.errno == errno.ELOOP:
        return "too many levels of symbolic links"
    text = e.strerror or str(e)
    return text[:1].lower() + text[1:]


def problem(path: str | os.PathLike) -> str | None:
    """Why `path` cannot be a scene file (`no such file`, `a FIFO (named pipe), not a regular
    file…`), or None. For the command line's check of a SCENE before it loads it."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "no such file"
    except OSError as e:
        return f"cannot read it: {error_text(e)}"
    what = kind(mode)
    if what is None:
        return None
    if what == "a directory":
        return "a directory, not a scene file"
    return f"{what}, not a scene file: scenes are read only from regular files"


def _refuse_kind(mode: int) -> None:
    what = kind(mode)
    if what is not None:
        raise Refused(f"it is {what}, not a regular file; scenes and imports are read only "
                      "from regular files")


def _refuse_size(size: int, cap: int) -> None:
    if size > cap:
        what = "a scene file" if cap == MAX_BYTES else "such a file"
        raise Refused(f"it is more than {size_text(cap)}, the most {what} may have")


def check_file(path: str | os.PathLike, cap: int | None = None) -> None:
    """Refused unless `path` is a regular file of at most `cap` bytes (default MAX_BYTES);
    OSError if it cannot be looked at."""
    cap = MAX_BYTES if cap is None else cap
    st = os.stat(path)
    _refuse_kind(st.st_mode)
    _refuse_size(st.st_size, cap)


def read(path: str | os.PathLike, cap: int | None = None) -> bytes:
    """The bytes of the regular file `path` of at most `cap` bytes (default MAX_BYTES);
    Refused for anything else, OSError if it cannot be read. Nothing is opened that could
    block: the type is known before the open, and the open does not wait (a file swapped for
    a FIFO meanwhile is refused by its fstat); at most cap + 1 bytes are read (a file that
    grows meanwhile is refused too)."""
    cap = MAX_BYTES if cap is None else cap
    check_file(path, cap)
    fd = os.open(path, _OPEN_FLAGS)
    try:
        st = os.fstat(fd)
        _refuse_kind(st.st_mode)
        _refuse_size(st.st_size, cap)
        chunks, got = [], 0
        while got <= cap:
            chunk = os.read(fd, min(1 << 20, cap + 1 - got))
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
    finally:
        os.close(fd)
    _refuse_size(got, cap)
    return b"".join(chunks)


def read_stream(stream, cap: int | None = None) -> bytes:
    """At most `cap` bytes (default MAX_BYTES) of a binary stream (stdin), or Refused."""
    cap = MAX_BYTES if cap is None else cap
    data = stream.read(cap + 1)
    _refuse_size(len(data), cap)
    return data


def resolve(path: str | os.PathLike) -> Path:
    """`path` with every symbolic link resolved; OSError if it does not exist or its links
    loop."""
    return Path(os.path.realpath(path, strict=True))


def env_dirs() -> list[str]:
    """The directories of $SDFLANG_PATH (empty entries skipped)."""
    return [d for d in os.environ.get(ENV, "").split(os.pathsep) if d]


class ImportRoots:
    """Where the imports of one scene may be read from: `.sdf` files under `base` (the main
    scene's directory, or the working directory) or under one of `allowed`, every path
    compared with its symbolic links resolved."""

    def __init__(self, base: str | os.PathLike, allowed=()):
        self.base = Path(os.path.realpath(base))
        self.allowed = [Path(os.path.realpath(d)) for d in allowed]

    @classmethod
    def of(cls, main: Path | None, import_path=()) -> "ImportRoots":
        """For a scene read from the file `main` (None: text) with the extra directories
        `import_path`, and those of $SDFLANG_PATH."""
        base = main.parent if main is not None else Path.cwd()
        return cls(base, [*import_path, *env_dirs()])

    def check(self, resolved: Path, written: str) -> None:
        """Refused unless the import `written`, which resolves to `resolved`, may be read."""
        shown = "" if str(resolved) == written else f" ({resolved})"
        if not resolved.name.endswith(SUFFIX):
            raise Refused(f"`{written}`{shown} is not a `{SUFFIX}` file; a scene imports only "
                          f"`{SUFFIX}` files", help=f"an imported file's name ends in `{SUFFIX}`")
        if any(resolved.is_relative_to(r) for r in (self.base, *self.allowed)):
            return
        where = " or a directory of the import path" if self.allowed else ""
        raise Refused(f"`{written}`{shown} is not under the scene's directory {self.base}"
                      f"{where}, where imports are read from",
                      help=f"to allow it, give `--import-path {resolved.parent}` or add the "
                      f"directory to ${ENV} (from Python: `load(..., import_path=[...])`)")


# how a scene's text may begin: a comment, or the first tokens of a statement
_SCENE_START = re.compile(r"""\s*(?://|/\*|import\s*"|(?:let|param)\s+[A-Za-z_]\w*\s*=
                              |def\s+[A-Za-z_]\w*\s*\(|for\s+[A-Za-z_]\w*\s+in\b)""", re.X)


def looks_like_scene(text: str, first_error: int) -> bool:
    """Whether a file that fails to parse (or to decode) is a scene with a mistake, judged by
    its `text` and the offset of its first error: it begins with a comment or the first tokens
    of a statement, or a whole statement (a `;` or a block's `}`) came before the error. Lines
    of a file that does not are never shown: it may be any file, a secret one too."""
    prefix = text[:first_error]
    return bool(_SCENE_START.match(text)) or ";" in prefix or "}" in prefix
