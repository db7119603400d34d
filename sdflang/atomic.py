"""Files written whole or not at all: a temporary file beside the target, renamed into place.

The temporary file is `.NAME.PID.XXXXXXXX.EXT` in the target's directory (NAME and EXT the
target's name and extension, PID the writer's process id). A writer that fails or is stopped
(an exception, Ctrl-C, SIGTERM or SIGHUP while the command line runs) removes it; one killed
outright (SIGKILL, a power cut) cannot, and the next write of the same target removes it: the
temporary files of that target (in that form) whose writer is no longer running, and any older
than a day.
"""
from __future__ import annotations

import os
import re
import stat
import tempfile
import time
from pathlib import Path

from .stopping import held

STALE_SECONDS = 24 * 3600  # a temporary file this old is stale whoever wrote it


class WriteError(OSError):
    """The target could not be written; the message names the target, never the temporary
    file."""

    def __init__(self, path, cause: OSError):
        super().__init__(cause.errno, cause.strerror or str(cause), str(path))

    def __str__(self) -> str:
        return f"cannot write {self.filename}: {self.strerror}"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def problem(path) -> str | None:
    """Why `path` cannot be written, or None: its directory must exist and be writable, and
    the target, if it exists, be a regular file that is not read-only. For checking a target
    before the work that makes its contents."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        return f"cannot write {path}: it is a directory"
    directory = path.parent
    try:
        if not stat.S_ISDIR(os.stat(directory).st_mode):
            return f"cannot write {path}: {directory} is not a directory"
    except FileNotFoundError:
        return f"cannot write {path}: its directory does not exist"
    except NotADirectoryError:
        return f"cannot write {path}: a part of its directory is a file, not a directory"
    except OSError as e:
        return f"cannot write {path}: {e.strerror or e}"
    if not os.access(directory, os.W_OK | os.X_OK):
        return f"cannot write {path}: its directory is not writable"
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return None  # a new file (or a link to nothing, which the file replaces)
    except OSError as e:
        return f"cannot write {path}: {e.strerror or e}"
    if stat.S_ISDIR(mode):
        return f"cannot write {path}: it is a directory"
    if not stat.S_ISREG(mode):
        return f"cannot write {path}: it is not a regular file"
    if not os.access(path, os.W_OK):
        return f"cannot write {path}: it is read-only"
    return None


def _temp_names(path: Path) -> re.Pattern:
    # `.NAME.PID.XXXXXXXX.EXT` (tempfile's random part: 8 of [a-z0-9_]); without the PID the
    # form would also match a user's own `.out.png.original.png`, which is not ours to remove
    return re.compile(rf"\.{re.escape(path.name)}\.(\d+)\.[a-z0-9_]{{8}}"
                      rf"{re.escape(path.suffix)}", re.ASCII)


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # someone else's process, or no way to tell: running
        return True
    return True


def sweep(path) -> list[str]:
    """Remove the stale temporary files of `path` (the writer is gone, or the file is older
    than a day); returns their names. A live writer's temporary file is left alone."""
    path = Path(path)
    names = _temp_names(path)
    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return removed
    for entry in entries:
        m = names.fullmatch(entry.name)
        if m is None:
            continue
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            pid = m.group(1)
            gone = os.name == "posix" and not _running(int(pid))
            if gone or now - entry.stat(follow_symlinks=False).st_mtime > STALE_SECONDS:
                os.unlink(entry.path)
                removed.append(entry.name)
        except (OSError, ValueError, OverflowError):
            continue
    return removed


def write_atomic(path: Path, write, mode: int | None = None) -> None:
    """`write(tmp_path)` fills a temporary file beside `path` (same extension), which then
    replaces `path` with the permissions `mode` (default: those a new file gets); on any failure
    the temporary file is removed and an existing `path` is left as it was. An OSError (no
    space, no permission) is raised as WriteError, naming `path`. Stale temporary files of
    `path` are removed first."""
    path = Path(path)
    sweep(path)
    tmp = None
    try:
        try:
            with held():  # a signal waits until the temporary file is in this block's care
                fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.",
                                           suffix=path.suffix, dir=path.parent)
                os.close(fd)
            write(tmp)
            os.chmod(tmp, (0o666 & ~_umask()) if mode is None else mode)
            os.replace(tmp, path)
        except WriteError:
            raise
        except OSError as e:
            raise WriteError(path, e) from None
    except BaseException:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        raise
