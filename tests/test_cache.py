"""The cache is an optimisation that can never break a run (sdflang/cachedir.py,
opencl/poclcache.py, syntax/reader.py, opencl/prebuild.py): a damaged entry of any kind is
found before anything reads it, removed, made again and said once; an unusable cache directory
gives way to a private one; nothing read from the cache can run code; `cache clear` says what
it did not remove; background builds are capped per cache directory.

The damage runs are subprocesses, so that a crash by signal shows as a negative status. They
share one cache built once for the module (copied for each run)."""
from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sdflang
from sdflang import cachedir
from sdflang.cli import main
from sdflang.opencl import prebuild, program
from sdflang.syntax import reader
from sdflang.syntax.ast import Node

from conftest import ROOT

SCENE = ("camera(eye = (0, 1, 4));\n"
         "color(0.9, 0.2, 0.1) sphere(0.8);\nplane((0, 1, 0), -1);\n")
NOTE = "damaged cache entry"


def _env(cache: Path, **extra) -> dict:
    """The environment of a run: its own cache, no background builds, none of PoCL's or
    pyopencl's settings that this process may have (its own runtime sets them)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("POCL_", "PYOPENCL_"))}
    env.update(SDFLANG_CACHE_DIR=str(cache), SDFLANG_BACKGROUND_BUILD="0", CI="true",
               PYTHONPATH=str(ROOT), **extra)
    return env


def _run(args, cache: Path, cwd: Path, **extra) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sdflang", *args], cwd=cwd,
                          env=_env(cache, **extra), capture_output=True, text=True, timeout=300)


POINTS = np.array([[0, 0, 0], [0, 0.5, 0], [1, 0, 0], [0, -1, 0], [2, 2, 2]], dtype=float)
# the scene's compiled program built and kept as a binary (as a background build does), its
# eval kernel launched (PoCL makes its machine code then), the build marked
BUILD = """import sys, numpy as np, sdflang
from sdflang.opencl import program, runtime
scene = sdflang.load(sys.argv[1])
runtime.get_runtime().program(scene, engine="compiled", keep=True)
runtime.evaluate(scene, np.zeros((16, 3)), scene.param_values(), engine="compiled")
program.mark_built(program.compiled_source(scene)[1])
"""


def _eval(cache: Path, where: Path, **extra):
    return _run(["eval", "scene.sdf", "--points", "points.npy", "--backend", "opencl",
                 "--engine", "compiled"], cache, where, **extra)


def _scene(where: Path) -> None:
    (where / "scene.sdf").write_text(SCENE)
    np.save(where / "points.npy", POINTS)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A cache with every kind of entry: the scene's compiled program built and kept as a
    binary, its marker, PoCL's program.bc and kernel .so files with their manifest, the parsed
    scene and the parser's tables; then an eval from it (which records what it launched); and
    what the eval printed."""
    base = tmp_path_factory.mktemp("built")
    _scene(base)
    cache = base / "cache"
    r = subprocess.run([sys.executable, "-c", BUILD, "scene.sdf"], env=_env(cache), cwd=base,
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        pytest.skip(f"no OpenCL build here: {r.stderr[-300:]}")
    r = _eval(cache, base)
    assert r.returncode == 0, r.stderr
    r = _eval(cache, base)  # a settled cache: nothing to say
    assert r.returncode == 0 and r.stderr == "", r.stderr
    for pattern in ("binaries/*.bin", "pocl-1/**/program.bc", "pocl-1/**/*.so", "ast/*.ast",
                    "pocl-1.sums/*.json", "parser-*.json"):
        assert list(cache.glob(pattern)), pattern
    return base, r.stdout


def _markers(cache: Path):
    return [p for p in (cache / "compiled").iterdir() if len(p.name) == 40]


KINDS = {
    "binary": lambda c: list(c.glob("binaries/*.bin")),
    "marker": _markers,
    "program.bc": lambda c: list(c.glob("pocl-1/**/program.bc")),
    "kernel.so": lambda c: list(c.glob("pocl-1/**/*.so")),
    "ast": lambda c: list(c.glob("ast/*.ast")),
    "manifest": lambda c: list(c.glob("pocl-1.sums/*.json")),
    "tables": lambda c: list(c.glob("parser-*.json")),  # (read when a file is parsed anew)
}


def _truncate(p: Path):
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])


def _flip(p: Path):
    data = bytearray(p.read_bytes())
    at = len(data) // 2
    data[at:at + 64] = bytes(b ^ 0xA5 for b in data[at:at + 64])
    p.write_bytes(bytes(data))


def _zero(p: Path):
    p.write_bytes(b"")


def _wrong_type(p: Path):
    p.unlink()
    p.mkdir()
    (p / "x").write_bytes(b"not a file")


DAMAGE = {"truncate": _truncate, "flip": _flip, "zero-length": _zero, "wrong-type": _wrong_type}


@pytest.mark.parametrize("damage", DAMAGE)
@pytest.mark.parametrize("kind", KINDS)
def test_a_damaged_entry_is_made_again_and_said_once(built, kind, damage, tmp_path):
    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    _scene(tmp_path)
    entries = KINDS[kind](cache)
    assert entries
    for p in entries:
        DAMAGE[damage](p)
    if kind == "tables":
        shutil.rmtree(cache / "ast")
    r = _eval(cache, tmp_path)
    assert r.returncode == 0, (r.returncode, r.stderr)  # a signal: negative
    assert "internal error" not in r.stderr
    notes = [line for line in r.stderr.splitlines() if NOTE in line]
    assert len(notes) == 1 and notes[0].startswith("sdflang: removed a damaged"), r.stderr
    assert r.stdout == expected
    if damage == "truncate":  # made again whole: the next run has nothing to say
        r = _eval(cache, tmp_path)
        assert r.returncode == 0 and NOTE not in r.stderr and r.stdout == expected, r.stderr


@pytest.mark.parametrize("kind", ["program.bc", "kernel.so"])
def test_a_damaged_pocl_entry_without_a_binary_is_built_from_the_source(built, kind, tmp_path):
    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    shutil.rmtree(cache / "binaries")
    _scene(tmp_path)
    for p in KINDS[kind](cache):
        _flip(p)
    r = _eval(cache, tmp_path)
    assert r.returncode == 0 and r.stdout == expected, (r.returncode, r.stderr)
    assert r.stderr.count(NOTE) == 1, r.stderr


def test_files_in_the_place_of_the_cache_s_folders(built, tmp_path):
    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    _scene(tmp_path)
    for name in ("binaries", "compiled", "pocl-1", "pocl-1.sums", "ast"):
        shutil.rmtree(cache / name)
        (cache / name).write_text("not a folder")
    for _ in range(2):  # the folders are made again (the second run reads what the first kept)
        r = _eval(cache, tmp_path)
        assert r.returncode == 0 and r.stdout == expected, (r.returncode, r.stderr)
        assert "internal error" not in r.stderr
    assert all((cache / name).is_dir() for name in ("pocl-1", "pocl-1.sums", "ast"))


def test_what_a_process_killed_while_writing_leaves(built, tmp_path):
    """Half-written files where writers put them before renaming them into place (atomic.py's
    temporaries beside the entry; PoCL's `….temp` and `tempfile_…`) are never read."""
    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    _scene(tmp_path)
    for kind in ("binary", "ast", "manifest", "program.bc", "kernel.so"):
        for p in KINDS[kind](cache):
            half = p.read_bytes()[: p.stat().st_size // 2]
            (p.parent / f".{p.name}.k1ll3d{p.suffix}").write_bytes(half)
            (p.parent / f"{p.name}_k1ll3d.temp").write_bytes(half)
    r = _eval(cache, tmp_path)
    assert r.returncode == 0 and r.stdout == expected and r.stderr == "", r.stderr


@pytest.mark.parametrize("after_s", [1.0, 2.5])
def test_a_build_killed_part_way(built, after_s, tmp_path):
    _, expected = built
    _scene(tmp_path)
    cache = tmp_path / "cache"
    p = subprocess.Popen([sys.executable, "-c", BUILD, "scene.sdf"], env=_env(cache),
                         cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        p.wait(after_s)
    except subprocess.TimeoutExpired:
        p.kill()
    p.wait()
    for _ in range(2):
        r = _eval(cache, tmp_path)
        assert r.returncode == 0 and r.stdout == expected, (r.returncode, r.stderr)
        assert "internal error" not in r.stderr


def test_a_manifest_naming_something_outside_pocl_s_directory(built, tmp_path):
    import json

    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    _scene(tmp_path)
    victim = tmp_path / "victim"
    (victim / "x").mkdir(parents=True)
    for p in KINDS["manifest"](cache):
        m = {"../../victim": {"x": [1, "0" * 64]}, "EI/../../victim": {}}
        p.write_bytes(cachedir.seal(json.dumps(m).encode()))
    r = _eval(cache, tmp_path)
    assert r.returncode == 0 and r.stdout == expected, r.stderr
    assert r.stderr.count(NOTE) == 1 and (victim / "x").is_dir()


def test_pocl_s_old_temporaries_are_swept(built, tmp_path):
    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    _scene(tmp_path)
    old, new = cache / "pocl-1" / "tempfile_old", cache / "pocl-1" / "tempfile_new"
    old.write_bytes(b"")
    new.write_bytes(b"")
    os.utime(old, (1e9, 1e9))
    r = _eval(cache, tmp_path)
    assert r.returncode == 0 and r.stdout == expected, r.stderr
    assert not old.exists() and new.exists()


def test_quiet_keeps_the_note_off_stderr(built, tmp_path):
    base, expected = built
    cache = tmp_path / "cache"
    shutil.copytree(base / "cache", cache, symlinks=True)
    _scene(tmp_path)
    for p in KINDS["ast"](cache):
        _flip(p)
    r = _run(["render", "scene.sdf", "-o", "out.png", "--width", "8", "--height", "6",
              "--engine", "compiled", "--quiet"], cache, tmp_path)
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert not KINDS["ast"](cache)[0].is_dir()  # and the entry was made again


def test_an_entry_with_the_right_length_and_a_wrong_checksum_is_refused(tmp_path):
    blob = bytearray(cachedir.seal(b"program binary"))
    assert cachedir.unseal(bytes(blob)) == b"program binary"
    blob[-1] ^= 1
    assert cachedir.unseal(bytes(blob)) is None
    assert cachedir.unseal(bytes(blob[:-1])) is None and cachedir.unseal(b"") is None
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    assert cachedir.read_sealed(fifo) is None  # not waited on


# ----------------------------------------------------------------- an unusable cache directory
def _unusable_run(cache: Path, tmp_path: Path):
    (tmp_path / "scene.sdf").write_text(SCENE)
    private = tmp_path / "tmp"
    private.mkdir()
    np.save(tmp_path / "p.npy", np.zeros((3, 3)))
    r = _run(["eval", "scene.sdf", "--points", "p.npy", "--backend", "opencl", "--engine",
              "compiled"], cache, tmp_path, TMPDIR=str(private))
    assert r.returncode == 0, r.stderr
    assert [float(x) for x in r.stdout.split()] == pytest.approx([-0.8] * 3, abs=1e-5)
    notes = [line for line in r.stderr.splitlines() if "cannot use the cache directory" in line]
    assert len(notes) == 1 and "working without a cache" in notes[0], r.stderr
    assert "internal error" not in r.stderr
    assert not list(private.iterdir())  # the private stand-in is gone


def test_a_cache_path_that_is_a_regular_file(tmp_path):
    cache = tmp_path / "cache"
    cache.write_text("mine")
    _unusable_run(cache, tmp_path)
    assert cache.read_text() == "mine"


def test_a_cache_that_cannot_be_created(tmp_path):
    (tmp_path / "file").write_text("")
    _unusable_run(tmp_path / "file" / "cache", tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into a read-only directory")
def test_a_read_only_cache(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    cache.chmod(0o555)
    try:
        _unusable_run(cache, tmp_path)
    finally:
        cache.chmod(0o755)


def test_a_read_only_cache_as_seen_by_any_user(tmp_path, monkeypatch, capsys):
    """What a read-only directory is to a user who is not root (os.access says so), in this
    process: nothing is written there, and one line says so."""
    cache = tmp_path / "cache"
    cache.mkdir()
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(cache))
    real = os.access
    monkeypatch.setattr(cachedir.os, "access",
                        lambda p, mode: False if Path(p) == cache else real(p, mode))
    (tmp_path / "s.sdf").write_text("sphere(1);\n")
    assert main(["check", str(tmp_path / "s.sdf")]) == 0
    err = capsys.readouterr().err
    assert "cannot use the cache directory" in err and "(it is not writable)" in err
    assert not list(cache.iterdir())


def test_an_unusable_cache_in_process(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "file" / "cache"))
    (tmp_path / "file").write_text("")
    (tmp_path / "s.sdf").write_text("sphere(1);\n")
    assert main(["check", str(tmp_path / "s.sdf")]) == 0
    assert main(["check", str(tmp_path / "s.sdf")]) == 0
    assert capsys.readouterr().err.count("cannot use the cache directory") == 1
    assert not cachedir.persistent()  # (its private directory goes at exit)


# ------------------------------------------------------------------- nothing read runs code
class _Plant:
    """A pickle that makes a directory when it is unpickled."""

    def __init__(self, flag: Path):
        self.flag = flag

    def __reduce__(self):
        return (os.mkdir, (str(self.flag),))


def test_a_planted_entry_is_never_executed(tmp_path, monkeypatch, capsys):
    cache = tmp_path / "cache"
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(cache))
    scene = tmp_path / "s.sdf"
    scene.write_text("sphere(1);\n")
    source = reader.decode(scene.read_bytes(), str(scene))
    evil = pickle.dumps(_Plant(tmp_path / "ran"))
    entry = reader._entry(source)
    entry.parent.mkdir(parents=True)
    planted = {entry: cachedir.seal(evil),  # the right seal around a pickle
               entry.with_suffix(".pickle"): evil}
    import lark
    from sdflang.syntax import tables
    for p in cache.glob("parser-*"):
        p.unlink()
    for suffix, blob in ((".json", cachedir.seal(evil)), (".lark", b"x\n" + evil + evil)):
        for name in {f"parser-{h}{suffix}" for h in _parser_keys(lark, tables)}:
            planted[cache / name] = blob
    for p, blob in planted.items():
        p.write_bytes(blob)
    r = subprocess.run([sys.executable, "-m", "sdflang", "check", str(scene)],
                       env=_env(cache), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert not (tmp_path / "ran").exists()
    assert sdflang.load(scene).node_count >= 1 and not (tmp_path / "ran").exists()


def _parser_keys(lark, tables):
    import hashlib

    from sdflang.resources import read_text

    text = read_text("grammar", "sdf.lark")
    return [hashlib.sha256(f"{lark.__version__}\0start\0{tables.FORMAT}\0{text}".encode())
            .hexdigest()[:20],
            hashlib.sha256(f"{lark.__version__}\0start\0{text}".encode()).hexdigest()[:20]]


def test_every_example_reads_back_the_same_from_the_cache(tmp_path, monkeypatch):
    from sdflang.syntax import astcode, parser

    for path in sorted((ROOT / "examples").rglob("*.sdf")):
        source = reader.decode(path.read_bytes(), str(path))
        prog = parser.parse(source)
        back = astcode.decode(astcode.encode(prog), source)
        assert back == prog and repr(back) == repr(prog)
        spans = [(n.span.start, n.span.end, n.span.line, n.span.col) for n in _walk(back)]
        assert spans == [(n.span.start, n.span.end, n.span.line, n.span.col)
                         for n in _walk(prog)]


def _walk(node):
    stack = [node]
    while stack:
        n = stack.pop()
        if isinstance(n, tuple):
            stack.extend(n)
        elif isinstance(n, Node) and n.span is not None:
            yield n
            stack.extend(getattr(n, f) for f in n.__dataclass_fields__ if f != "span")


@pytest.mark.parametrize("blob", [b"[]", b'[0, 1, 2]', b'[999]', b'{"a": 1}', b"[-1]",
                                  b'["Program"]', b"null"])
def test_an_entry_that_is_not_an_ast_is_refused(blob):
    from sdflang.diagnostics import Source
    from sdflang.syntax import astcode

    with pytest.raises(ValueError):
        astcode.decode(blob, Source("s", "sphere(1);"))


# ------------------------------------------------------------------------------- cache clear
def test_cache_clear_says_what_it_did(tmp_path, monkeypatch, capsys):
    cache = tmp_path / "cache"
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(cache))
    assert main(["cache", "clear"]) == 0
    assert "nothing to remove" in capsys.readouterr().out
    (cache / "ast").mkdir(parents=True)
    (cache / "ast" / "x.ast").write_text("")
    assert main(["cache", "clear"]) == 0
    assert capsys.readouterr().out == f"removed {cache}\n" and not cache.exists()
    cache.write_text("a file of mine")
    assert main(["cache", "clear"]) == 1
    err = capsys.readouterr().err
    assert "did not remove" in err and "not a directory" in err
    assert cache.read_text() == "a file of mine"


@pytest.mark.skipif(os.geteuid() == 0, reason="root removes from a read-only directory")
def test_cache_clear_says_what_it_could_not_remove(tmp_path, monkeypatch, capsys):
    cache = tmp_path / "cache"
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(cache))
    (cache / "ast").mkdir(parents=True)
    (cache / "ast" / "x.ast").write_text("")
    (cache / "ast").chmod(0o555)
    try:
        assert main(["cache", "clear"]) == 1
        captured = capsys.readouterr()
        assert "removed" not in captured.out and "x.ast" in captured.err
    finally:
        (cache / "ast").chmod(0o755)


# -------------------------------------------------------------------- background build slots
@pytest.fixture
def builds(tmp_path, monkeypatch):
    """Background builds on, in a private cache; each started process is a sleeper (and
    killed at the end)."""
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(prebuild.ENV, "1")
    started = []
    real = subprocess.Popen

    def popen(cmd, **kw):
        p = real([sys.executable, "-c", "import time; time.sleep(60)"], **kw)
        started.append(p)
        return p

    monkeypatch.setattr(prebuild.subprocess, "Popen", popen)
    yield started
    for p in started:
        p.kill()
        p.wait()


def _new_scenes(tmp_path, n):
    for i in range(n):
        path = tmp_path / f"s{i}.sdf"
        path.write_text(f"sphere({i + 1});\n")
        yield sdflang.load(path), path


def test_at_most_two_background_builds_at_a_time(builds, tmp_path):
    results = [prebuild.start(s, p, engine="tape") for s, p in _new_scenes(tmp_path, 8)]
    assert results == [True] * prebuild.SLOTS + [False] * (8 - prebuild.SLOTS)
    assert len(builds) == prebuild.SLOTS
    assert prebuild.take_slot() is None  # the builds' processes hold the slots
    # a dropped build left no lock behind: the next render of its scene starts it
    (scene, path), = list(_new_scenes(tmp_path, 3))[2:]
    assert not prebuild._lock(program.compiled_source(scene)[1]).exists()
    builds[0].kill()
    builds[0].wait()
    assert prebuild.start(scene, path, engine="tape")
    assert len(builds) == prebuild.SLOTS + 1


def test_a_slot_is_free_again_when_its_build_ends(builds, tmp_path):
    (a, pa), (b, pb) = _new_scenes(tmp_path, 2)
    held = [prebuild.take_slot() for _ in range(prebuild.SLOTS)]
    assert None not in held
    assert not prebuild.start(a, pa, engine="tape") and not builds
    os.close(held.pop())
    assert prebuild.start(a, pa, engine="tape") and len(builds) == 1
    for fd in held:
        os.close(fd)


def test_no_background_build_for_a_cache_that_is_not_kept(builds, tmp_path, monkeypatch):
    (tmp_path / "file").write_text("")
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "file" / "cache"))
    ((scene, path),) = _new_scenes(tmp_path, 1)
    assert not prebuild.start(scene, path, engine="tape") and not builds


def test_a_relative_cache_dir_is_the_same_directory_for_a_background_build(tmp_path,
                                                                            monkeypatch):
    # the build's process runs in /: a relative $SDFLANG_CACHE_DIR (or a relative POCL_CACHE_DIR
    # made of it) would name another directory there, and its lock would outlive it
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SDFLANG_CACHE_DIR", "rel-cache")
    monkeypatch.delenv("SDFLANG_PATH", raising=False)
    assert cachedir.cache_dir() == tmp_path / "rel-cache"
    seen = {}
    monkeypatch.setattr(prebuild, "next_build", lambda scene, engine: "tape")
    monkeypatch.setattr(prebuild.subprocess, "Popen", lambda cmd, **kw: seen.update(kw))
    try:
        assert prebuild.start(sdflang.load("sphere(1);"), tmp_path / "s.sdf")
    finally:
        cachedir.cleanup()
    child = Path(seen["cwd"], seen["env"]["SDFLANG_CACHE_DIR"])
    assert child == tmp_path / "rel-cache"
