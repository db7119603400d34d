"""The loop of `sdflang watch` (docs/watch.md): run an attempt (load and render) whenever the
contents of the watched files change.

The directories of the watched files are watched (watchfiles: the system's notifications,
not recursive). A burst of events (an editor's save: a temporary file written, then renamed
over the scene) is gathered until it has been quiet for STEP_MS; then the watched files'
contents are compared with those seen at the last attempt, and only a change runs the next
attempt — events that changed nothing (the output written beside the scene, a save of the
same text, the second half of a save already seen) run none. Every POLL_MS without events the
contents are compared all the same: that covers a directory deleted and made again, or the
moment a new watcher starts.

An attempt returns (loaded, files): after a load, the files it read (the scene's, then its
imports), which are watched from then on in place of the others; after a failed load, the
files its diagnostics name (an import with an error), watched from then on besides the others.
"""
from __future__ import annotations

import hashlib
import os
import stat
import time
from contextlib import closing
from pathlib import Path
from typing import Callable, Iterable, Iterator

from .stopping import last_stop

STEP_MS = 100  # a burst of events is over after this long without another
DEBOUNCE_MS = 2_000  # the longest a burst is gathered for
POLL_MS = 1_000  # the contents are compared at least this often


def fingerprint(paths: Iterable[Path]) -> dict:
    """Each path's SHA-256 (hex) of its contents; None when it is not a regular file that can
    be read (deleted, say)."""
    out = {}
    for p in paths:
        try:
            with open(p, "rb") as f:
                if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                    raise OSError  # a FIFO would block, a directory is no scene
                out[p] = hashlib.file_digest(f, "sha256").hexdigest()
        except OSError:
            out[p] = None
    return out


MTIME_SLACK_NS = 50_000_000  # file times may lag the clock by a tick or so


def _unchanged_since(t_ns: int, paths) -> dict:
    """The fingerprint of `paths` as an attempt begun at `t_ns` saw them, as far as it can be
    told now: a file modified since (or about then) gets "?" (no hash), so that the next
    check takes it for a change rather than miss a save made while the attempt ran."""
    out = fingerprint(paths)
    for p in out:
        try:
            if os.stat(p).st_mtime_ns >= t_ns - MTIME_SLACK_NS:
                out[p] = "?"
        except OSError:
            pass
    return out


class Watch:
    """The files of one scene and the contents seen at the last attempt. `attempt()` loads and
    renders, returning (loaded, files) (the module's text); `say(text)` tells the user
    something."""

    def __init__(self, scene: Path, attempt: Callable[[], tuple[bool, list]],
                 say: Callable[[str], None]):
        self.scene = Path(os.path.abspath(scene))
        self.attempt = attempt
        self.say = say
        self.files: tuple = (self.scene,)
        self.seen: dict | None = None  # the fingerprint of the last attempt

    def check(self) -> bool:
        """Attempt once more if a watched file's contents changed since the last attempt (or
        there was none yet): whether something was done."""
        started = time.time_ns()
        now = fingerprint(self.files)
        if now == self.seen:
            return False
        self.seen = now
        if now[self.scene] is None:
            self.say(f"{os.path.relpath(self.scene)}: deleted (or unreadable); waiting for it")
            return True
        loaded, read = self.attempt()
        read = [Path(os.path.abspath(f)) for f in read]
        files = (self.scene, *read) if loaded else (*self.files, *read)
        self.files = tuple(dict.fromkeys(files))
        # the files hashed before the attempt keep that hash (a save during it is a change);
        # those new to the set are hashed now, unless saved since the attempt began
        self.seen = {**_unchanged_since(started, (f for f in self.files if f not in now)),
                     **{f: h for f, h in now.items() if f in self.files}}
        return True

    def directories(self) -> list:
        """The existing directories of the watched files."""
        return sorted({str(f.parent) for f in self.files if f.parent.is_dir()})

    def _watched(self, change, path: str) -> bool:
        return Path(path) in self.files

    def run(self) -> None:
        """The first attempt, then one after each change, until interrupted (Ctrl-C:
        KeyboardInterrupt)."""
        self.check()
        while True:
            dirs = self.directories()
            if not dirs:  # nothing to watch: the scene's directory is gone, for now
                time.sleep(POLL_MS / 1000)
                self.check()
                continue
            with closing(_changes(dirs, self._watched)) as changes:
                for _ in changes:
                    self.check()
                    if self.directories() != dirs:
                        break  # new imports elsewhere, or a directory gone or back


def _changes(dirs: list, keep) -> Iterator[set]:
    """watchfiles' bursts of events in `dirs` (not below them) on the files `keep(change,
    path)` keeps, and an empty one every POLL_MS without events; it ends when a directory is
    gone as the watcher starts. Ctrl-C raises KeyboardInterrupt, SIGTERM or SIGHUP Terminated
    (the watcher takes any signal for Ctrl-C: stopping.last_stop says which it was)."""
    import watchfiles

    before = last_stop()
    try:
        yield from watchfiles.watch(*dirs, watch_filter=keep, recursive=False, step=STEP_MS,
                                    debounce=DEBOUNCE_MS, rust_timeout=POLL_MS,
                                    yield_on_timeout=True)
    except OSError:  # a directory deleted as the watcher started: the caller looks again
        time.sleep(POLL_MS / 1000)
    except KeyboardInterrupt:
        stop = last_stop()
        raise (stop if stop is not before else KeyboardInterrupt()) from None
