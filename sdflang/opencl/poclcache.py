"""PoCL's own disk cache, checked before it is trusted.

PoCL keeps a built program (program.bc) and each kernel's machine code (a .so it loads) in its
cache directory, and reads them back without checking: a damaged one kills the process with a
signal, which nothing in the process can catch. So sdflang keeps PoCL's cache in a directory of
its own, named with a layout version (LAYOUT: a new version leaves every older entry unread),
and records, after a program has been built and its kernels launched, the length and sha256 of
every file PoCL wrote for it (a manifest per program, sealed: cachedir.seal). Before the next
process lets PoCL near that program, the files are checked against the manifest; a directory
with any difference is removed, so PoCL builds it again (from sdflang's binary of the program,
itself checked, or else from the source), and the user is told once.

Which of PoCL's directories a program uses is seen, not computed: PoCL touches a directory's
`last_accessed` file whenever it uses the program in it, so the directories new or touched
between before the build and after the launches are the program's. A directory PoCL writes
without a manifest yet is one PoCL wrote whole (it writes each file beside and renames it).
"""
from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import stat
from pathlib import Path

from .. import cachedir

LAYOUT = "pocl-1"
OLD_LAYOUTS = ("pocl",)  # PoCL's directories of earlier versions, never read: removed
_SUMS = LAYOUT + ".sums"
_TOUCHED = "last_accessed"  # PoCL's; touched at every use, never read
_MANAGED: list = []  # [the PoCL cache directory sdflang set], once set


def configure() -> None:
    """Point PoCL at sdflang's directory for it (before pyopencl is imported): the cache on,
    or, in a private directory standing in for an unusable cache, off."""
    d = cachedir.root() / LAYOUT
    if os.environ.get("POCL_CACHE_DIR", str(d)) != str(d):
        return  # the user's own: theirs to look after (a build's process inherits sdflang's)
    kept = cachedir.persistent() and cachedir.usable_subdir(LAYOUT) is not None
    if not kept:  # PoCL needs a directory to work in even with its cache off
        d = cachedir.private_dir() / LAYOUT
        d.mkdir()
    os.environ["POCL_CACHE_DIR"] = str(d)
    for old in OLD_LAYOUTS:
        if os.path.lexists(d.parent / old):
            cachedir.remove(d.parent / old)
    os.environ["POCL_KERNEL_CACHE"] = "1" if kept else "0"
    if kept:
        _MANAGED.append(d)
        _sweep(d)


STALE_TEMP_S = 3600


def _sweep(d: Path) -> None:
    """Remove the temporaries PoCL leaves at the top of its directory (an empty `tempfile_…`
    per process) once they are an hour old: without this they pile up for ever."""
    import time

    old = time.time() - STALE_TEMP_S
    try:
        for e in os.scandir(d):
            if e.name.startswith("tempfile_") and e.is_file(follow_symlinks=False) \
                    and e.stat(follow_symlinks=False).st_mtime < old:
                os.unlink(e.path)
    except OSError:
        pass


def _pocl() -> Path | None:
    return _MANAGED[0] if _MANAGED else None


def _sums() -> Path:
    """Beside the PoCL cache directory sdflang set (in this process: the first one)."""
    return _MANAGED[0].parent / _SUMS


def _manifest(key: str) -> Path:
    return _sums() / f"{key}.json"


def snapshot() -> dict[str, int]:
    """Each of PoCL's program directories ("device/program") -> its last use (ns)."""
    base = _pocl()
    out: dict[str, int] = {}
    if base is None:
        return out
    try:
        devices = list(os.scandir(base))
    except OSError:
        return out
    for dev in devices:
        if not dev.is_dir(follow_symlinks=False) or dev.name == "uncached":
            continue
        try:
            programs = list(os.scandir(dev.path))
        except OSError:
            continue
        for p in programs:
            if p.is_dir(follow_symlinks=False):
                try:
                    t = os.stat(os.path.join(p.path, _TOUCHED)).st_mtime_ns
                except OSError:
                    t = -1
                out[f"{dev.name}/{p.name}"] = t
    return out


def _files(d: Path) -> dict[str, os.stat_result]:
    """The files PoCL keeps in program directory `d` (relative path -> lstat), without its
    temporaries and its last-use file."""
    out = {}
    for top, dirs, names in os.walk(d):
        for name in names:
            if name == _TOUCHED or name.endswith(".temp") or name.startswith("tempfile_"):
                continue
            full = os.path.join(top, name)
            try:
                out[os.path.relpath(full, d)] = os.lstat(full)
            except OSError:
                pass
    return out


def _sha256(path: str) -> str | None:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW)
    except OSError:
        return None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return None
        h = hashlib.sha256()
        while chunk := os.read(fd, 1 << 20):
            h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None
    finally:
        os.close(fd)


class _Damaged(Exception):
    pass


def _load(key: str) -> dict:
    """The manifest of `key`: {program directory: {file: [length, sha256]}}; {} when there is
    none; _Damaged when there is one that is not whole."""
    path = _manifest(key)
    if not os.path.lexists(path):
        return {}
    data = cachedir.read_sealed(path)
    try:
        m = json.loads(data) if data is not None else None
    except ValueError:
        m = None
    if not isinstance(m, dict) or not all(
            _NAME.fullmatch(d) and isinstance(v, dict) and all(
                _FILE.fullmatch(rel) and ".." not in rel.split("/") and isinstance(e, list)
                and len(e) == 2 and type(e[0]) is int and isinstance(e[1], str)
                for rel, e in v.items())
            for d, v in m.items()):
        raise _Damaged
    return m


# what a manifest may name: a program directory ("device/program") and a file in it
_NAME = re.compile(r"[A-Za-z0-9_-]+/[A-Za-z0-9_-]+")
_FILE = re.compile(r"[A-Za-z0-9_.+-]+(/[A-Za-z0-9_.+-]+)*")


def _intact(d: Path, files: dict) -> bool:
    for rel, (length, digest) in files.items():
        full = d / rel
        try:
            st = os.lstat(full)
        except OSError:
            return False
        if not stat.S_ISREG(st.st_mode) or st.st_size != length or _sha256(str(full)) != digest:
            return False
    return True


def verify(key: str, what: str) -> None:
    """Check PoCL's directories of the program `key` against its manifest, before PoCL reads
    them: remove every one that differs (PoCL then builds it again) and say so once. A
    damaged manifest cannot say which directories are the program's: then every directory no
    whole manifest vouches for is removed."""
    try:
        _verify(key, what)
    except OSError:  # a cache that cannot be checked is not trusted
        base = _pocl()
        if base is not None:
            for d in snapshot():
                shutil.rmtree(base / d, ignore_errors=True)


def _verify(key: str, what: str) -> None:
    base = _pocl()
    if base is None:
        return
    try:
        m = _load(key)
    except _Damaged:
        cachedir.remove(_manifest(key))
        _purge_unclaimed(base)
        cachedir.damaged(what)
        return
    bad = [d for d, files in m.items() if (base / d).is_dir() and not _intact(base / d, files)]
    if not bad:
        return
    for d in bad:
        shutil.rmtree(base / d, ignore_errors=True)
        del m[d]
    _store(key, m)
    cachedir.damaged(what)


def _purge_unclaimed(base: Path) -> None:
    claimed: set = set()
    try:
        names = os.listdir(_sums())
    except OSError:
        names = []
    for name in names:
        try:
            claimed.update(_load(name[:-5]) if name.endswith(".json") else ())
        except _Damaged:
            pass
    for d in snapshot():
        if d not in claimed:
            shutil.rmtree(base / d, ignore_errors=True)


def record(key: str, before: dict[str, int]) -> dict[str, int]:
    """After a program's build and launches: add to its manifest the directories PoCL used for
    it since `before` (a snapshot) and every file in them the manifest does not list yet (a
    listed file keeps the checksum it had: one changed since is caught by the next verify).
    Returns the snapshot taken now, the `before` of the next record."""
    base = _pocl()
    if base is None:
        return before
    try:
        m = _load(key)
    except _Damaged:
        m = {}
    now = snapshot()
    dirs = set(m) | {d for d, t in now.items() if before.get(d) != t and _NAME.fullmatch(d)}
    changed = False
    for d in sorted(dirs):
        if not (base / d).is_dir():
            changed |= m.pop(d, None) is not None
            continue
        listed = m.setdefault(d, {})
        for rel, st in _files(base / d).items():
            if rel in listed or not stat.S_ISREG(st.st_mode) or not _FILE.fullmatch(rel):
                continue  # (a name a manifest may not hold is left to PoCL: never seen yet)
            digest = _sha256(str(base / d / rel))
            if digest is not None:
                listed[rel] = [st.st_size, digest]
                changed = True
    if changed:
        _store(key, m)
    return now


def _store(key: str, m: dict) -> None:
    cachedir.write_sealed(_manifest(key), json.dumps(m, sort_keys=True).encode())
