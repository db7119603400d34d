"""The command line's outputs: never an input, checked before any work, whole or absent also
when the process is stopped (SIGTERM, SIGHUP) or killed (the next write sweeps what was left),
and `--set` numbers as the language writes them."""
from __future__ import annotations

import errno
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import cli

import sdflang
from sdflang import atomic
from sdflang.cli import parse_set

LIB = "let r = 0.8;\n"
SCENE = ('import "lib.sdf";\ncamera(eye = (0, 1, 4)); light((-0.5, -1, -0.4));\n'
         "render(width = 32, height = 18);\nparam blend = 1;\nsphere(r * blend);\n")
PTS = np.array([[0, 0, 0], [3, 0, 0]], dtype=np.float64)




@pytest.fixture
def work(tmp_path, monkeypatch):
    (tmp_path / "lib.sdf").write_text(LIB)
    (tmp_path / "scene.sdf").write_text(SCENE)
    np.save(tmp_path / "pts.npy", PTS)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _temps(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


def _no_work(monkeypatch):
    """Loading the scene (the first of the work) fails the test."""
    import sdflang.cli

    def loaded(*args, **kwargs):
        raise AssertionError("the scene was loaded before the output was refused")

    monkeypatch.setattr(sdflang.cli, "_load", loaded)


# ------------------------------------------------------------------ outputs that are inputs
def test_scene_lists_the_files_it_read(work):
    s = sdflang.load(work / "scene.sdf")
    assert s.files == ((work / "scene.sdf").resolve(), (work / "lib.sdf").resolve())
    assert sdflang.load("sphere(1);").files == ()


@pytest.mark.parametrize("make, args", [
    (None, ["compile", "scene.sdf", "-o", "scene.sdf"]),
    ("symlink scene", ["compile", "scene.sdf", "-o", "out.cl"]),
    ("hardlink scene", ["compile", "scene.sdf", "-o", "out.cl"]),
    ("hardlink lib", ["compile", "scene.sdf", "-o", "out.cl"]),
    ("symlink lib", ["compile", "scene.sdf", "-o", "out.cl"]),
    (None, ["eval", "scene.sdf", "--points", "pts.npy", "-o", "scene.sdf"]),
    (None, ["eval", "scene.sdf", "--points", "pts.npy", "-o", "pts.npy"]),
    ("hardlink scene", ["eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy"]),
    ("symlink lib", ["eval", "scene.sdf", "--points", "pts.npy", "-o", "out.txt"]),
    ("hardlink lib", ["eval", "scene.sdf", "--points", "pts.npy", "-o", "out.csv"]),
    (None, ["render", "scene.sdf", "--backend", "python", "-o", "scene.sdf"]),
    ("symlink scene", ["render", "scene.sdf", "--backend", "python", "-o", "out.png"]),
    ("hardlink lib", ["render", "scene.sdf", "--backend", "python", "-o", "out.png"]),
    ("symlink lib", ["render", "scene.sdf", "--backend", "python", "-o", "sub/../out.exr"]),
], ids=lambda x: x if isinstance(x, str) else " ".join(x) if x else "same name")
def test_an_output_never_replaces_an_input(work, capsys, monkeypatch, make, args):
    import sdflang.render

    (work / "sub").mkdir()
    if make:
        kind, which = make.split()
        src = work / f"{which}.sdf"
        out = work / Path(args[-1]).name
        (os.symlink if kind == "symlink" else os.link)(src, out)
    before = {p.name: p.read_bytes() for p in work.iterdir() if p.is_file()}

    def rendered(*a, **k):
        raise AssertionError("rendered before the output was refused")

    monkeypatch.setattr(sdflang.render, "render", rendered)
    rc, out, err = cli(capsys, *args)
    assert rc == 2, err
    assert re.match(r"sdflang: error\[E030\]: cannot write \S+: it is (the scene|the points "
                    r"file|lib\.sdf, which the scene imports), an input", err), err
    assert {p.name: p.read_bytes() for p in work.iterdir() if p.is_file()} == before
    assert _temps(work) == []


def test_an_output_beside_the_inputs_is_still_written(work, capsys):
    rc, _, err = cli(capsys, "compile", "scene.sdf", "-o", "scene.cl")
    assert rc == 0, err
    assert (work / "scene.cl").read_text() == sdflang.load(work / "scene.sdf", name="scene.sdf").opencl_source()
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", "d.npy")
    assert rc == 0, err
    np.testing.assert_allclose(np.load(work / "d.npy"), [-0.8, 2.2])
    rc, out, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", "-")
    assert rc == 0 and out.split() == ["-0.80000000000000004", "2.2000000000000002"], err
    rc, out, _ = cli(capsys, "compile", "scene.sdf", "-o", "-")
    assert rc == 0 and out == sdflang.load(work / "scene.sdf", name="scene.sdf").opencl_source()
    assert _temps(work) == []


# ------------------------------------------------------------------ names -o refuses
# the three commands that write an -o file, without their -o
WRITING_COMMANDS = [
    ["compile", "scene.sdf"],
    ["eval", "scene.sdf", "--points", "pts.npy"],
    ["render", "scene.sdf", "--backend", "python"],
]


@pytest.mark.parametrize("args", WRITING_COMMANDS, ids=lambda a: a[0])
def test_empty_output_name_is_a_usage_error(work, capsys, monkeypatch, args):
    _no_work(monkeypatch)
    rc, out, err = cli(capsys, *args, "-o", "")
    assert rc == 2 and "-o takes a file name" in err and out == ""
    assert sorted(p.name for p in work.iterdir()) == ["lib.sdf", "pts.npy", "scene.sdf"]


@pytest.mark.parametrize("args", WRITING_COMMANDS, ids=lambda a: a[0])
def test_an_output_name_ending_in_a_slash_is_a_usage_error(work, capsys, monkeypatch, args):
    _no_work(monkeypatch)
    name = {"compile": "x.cl/", "eval": "x.npy/", "render": "x.png/"}[args[0]]
    rc, _, err = cli(capsys, *args, "-o", name)
    assert rc == 2 and "-o takes a file name, not a directory" in err, err
    assert sorted(p.name for p in work.iterdir()) == ["lib.sdf", "pts.npy", "scene.sdf"]


@pytest.mark.parametrize("name", ["x.png", "x.npy", "x.c", "x", "x.cl.txt"])
def test_compile_writes_only_cl_files(work, capsys, monkeypatch, name):
    _no_work(monkeypatch)
    rc, _, err = cli(capsys, "compile", "scene.sdf", "-o", name)
    assert rc == 2 and f"cannot write {name}: compile writes OpenCL C, to a .cl file" in err
    assert not (work / name).exists()


def test_compile_takes_cl_in_any_case(work, capsys):
    assert cli(capsys, "compile", "scene.sdf", "-o", "X.CL")[0] == 0
    assert (work / "X.CL").read_text() == sdflang.load(work / "scene.sdf", name="scene.sdf").opencl_source()


# ------------------------------------------------------------------ unwritable places, early
def _commands(out: str):
    return [["compile", "scene.sdf", "-o", f"{out}.cl"],
            ["eval", "scene.sdf", "--points", "pts.npy", "-o", f"{out}.npy"],
            ["render", "scene.sdf", "--backend", "python", "-o", f"{out}.png"]]


@pytest.mark.parametrize("i", range(3), ids=["compile", "eval", "render"])
@pytest.mark.parametrize("place, words", [
    ("missing/out", "its directory does not exist"),
    ("afile/out", "afile is not a directory"),
    ("afile/deeper/out", "a part of its directory is a file"),
    ("adir", "is a directory"),  # click's own check of -o
])
def test_an_unwritable_place_is_refused_before_any_work(work, capsys, monkeypatch, i, place,
                                                        words):
    (work / "afile").write_text("a file")
    args = _commands(place)[i]
    (work / Path(args[-1]).name if place == "adir" else work / "nothing").mkdir()
    _no_work(monkeypatch)
    t = time.perf_counter()
    rc, _, err = cli(capsys, *args)
    assert rc == 2 and err.startswith("sdflang: error[E030]: ") and args[-1] in err, err
    assert words in err and time.perf_counter() - t < 2
    assert (work / "afile").read_text() == "a file"


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0,
                    reason="root writes anywhere")
@pytest.mark.parametrize("i", range(3), ids=["compile", "eval", "render"])
def test_a_read_only_directory_or_target_is_refused_before_any_work(work, capsys, monkeypatch, i):
    (work / "ro").mkdir()
    (work / "ro").chmod(0o500)
    (work / "locked").write_bytes(b"old")
    try:
        _no_work(monkeypatch)
        args = _commands("ro/out")[i]
        rc, _, err = cli(capsys, *args)
        assert rc == 2 and f"cannot write {args[-1]}: its directory is not writable" in err, err
        args = _commands("locked")[i]
        os.replace(work / "locked", work / args[-1])
        (work / args[-1]).chmod(0o444)
        rc, _, err = cli(capsys, *args)
        assert rc == 2 and f"cannot write {args[-1]}: it is read-only" in err, err
        assert (work / args[-1]).read_bytes() == b"old"
    finally:
        (work / "ro").chmod(0o700)


@pytest.mark.parametrize("i", range(3), ids=["compile", "eval", "render"])
def test_what_access_refuses_is_refused_before_any_work(work, capsys, monkeypatch, i):
    """The read-only test's checks, for a root that may write anywhere: what os.access says."""
    (work / "ro").mkdir()
    real = os.access
    denied = {"ro", "locked.cl", "locked.npy", "locked.png"}
    monkeypatch.setattr(atomic.os, "access", lambda p, mode: real(p, mode) and not (
        mode & os.W_OK and Path(p).name in denied))
    _no_work(monkeypatch)
    args = _commands("ro/out")[i]
    rc, _, err = cli(capsys, *args)
    assert rc == 2 and f"cannot write {args[-1]}: its directory is not writable" in err, err
    args = _commands("locked")[i]
    (work / args[-1]).write_bytes(b"old")
    rc, _, err = cli(capsys, *args)
    assert rc == 2 and f"cannot write {args[-1]}: it is read-only" in err, err
    assert (work / args[-1]).read_bytes() == b"old"


def test_a_write_that_fails_late_names_the_target(work, capsys, monkeypatch):
    import sdflang.cli

    (work / "out.npy").write_bytes(b"old")
    seen = []

    def full(tmp, arr):
        seen.append(tmp)
        with open(tmp, "wb") as f:
            f.write(b"part")
        raise OSError(errno.ENOSPC, "No space left on device", tmp)

    monkeypatch.setattr(sdflang.cli, "_save_npy", full)
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy")
    assert rc == 2, err
    assert err == "sdflang: error[E030]: cannot write out.npy: No space left on device\n"
    assert seen and Path(seen[0]).name not in err
    assert (work / "out.npy").read_bytes() == b"old" and _temps(work) == []


def test_a_directory_gone_during_the_render_is_reported_as_the_target(work, capsys,
                                                                     monkeypatch):
    import shutil

    import sdflang.render

    real = sdflang.render.render
    (work / "sub").mkdir()

    def render_then_lose_the_directory(*args, **kwargs):
        r = real(*args, **kwargs)
        shutil.rmtree(work / "sub")
        return r

    monkeypatch.setattr(sdflang.render, "render", render_then_lose_the_directory)
    rc, _, err = cli(capsys, "render", "scene.sdf", "--backend", "python", "-o", "sub/a.png")
    assert rc == 2, err
    assert err.startswith("sdflang: error[E030]: cannot write sub/a.png: "), err
    assert ".a.png." not in err and "internal" not in err


# ------------------------------------------------------------------ stopped and killed writers
# runs the command line with every atomic write held, after its temporary file is written,
# until a signal comes ("writing TMP" on stderr says it is there)
HOLD = """\
import sys, time
import sdflang.atomic, sdflang.cli, sdflang.image
real = sdflang.atomic.write_atomic
def held(path, write):
    def w(tmp):
        write(tmp)
        print("writing", tmp, file=sys.stderr, flush=True)
        time.sleep(60)
    real(path, w)
sdflang.cli.write_atomic = sdflang.image.write_atomic = held
sys.argv[0] = "sdflang"
sdflang.cli.run()
"""


def _env():
    where = str(Path(sdflang.__file__).resolve().parent.parent)  # the sdflang under test
    env = dict(os.environ, PYTHONPATH=where, CI="true", SDFLANG_BACKGROUND_BUILD="0")
    env.pop("NO_COLOR", None)
    return env


def _default_signals():  # as on a terminal, whatever the test runner's parent ignores
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


def _held(work, *args):
    """The command line in a process held inside its write; (process, temporary file)."""
    (work / "hold.py").write_text(HOLD)
    p = subprocess.Popen([sys.executable, "hold.py", *args], cwd=work, env=_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=_default_signals)
    line = p.stderr.readline()
    assert line.startswith("writing "), line + p.stderr.read()
    tmp = Path(work / line.split(" ", 1)[1].strip())
    assert tmp.exists()
    return p, tmp


@pytest.mark.skipif(not hasattr(signal, "SIGHUP"), reason="POSIX signals")
@pytest.mark.parametrize("sig", ["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.parametrize("args", [
    ["render", "scene.sdf", "--backend", "python", "-o", "out.png"],
    ["eval", "scene.sdf", "--points", "pts.npy", "-o", "out.npy"],
    ["compile", "scene.sdf", "-o", "out.cl"],
], ids=lambda a: a[0])
def test_a_signal_during_the_write_leaves_the_old_file_and_no_temporary_one(work, sig, args):
    out = work / args[-1]
    out.write_bytes(b"old")
    p, tmp = _held(work, *args)
    assert tmp.name.startswith(f".{out.name}.{p.pid}.")
    p.send_signal(getattr(signal, sig))
    _, err = p.communicate(timeout=30)
    if sig == "SIGINT":
        assert p.returncode == 1 and "interrupted" in err
    else:
        assert p.returncode == 128 + getattr(signal, sig), err
        assert err == f"terminated ({sig})\n"
    assert out.read_bytes() == b"old"
    assert not tmp.exists() and _temps(work) == []


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX signals")
def test_the_next_write_sweeps_what_a_killed_writer_left(work, capsys):
    out = work / "out.png"
    out.write_bytes(b"old")
    p, tmp = _held(work, "render", "scene.sdf", "--backend", "python", "-o", "out.png")
    p.kill()
    p.communicate(timeout=30)
    assert tmp.exists() and out.read_bytes() == b"old"  # what no handler can clean
    rc, _, err = cli(capsys, "render", "scene.sdf", "--backend", "python", "-o", "out.png")
    assert rc == 0, err
    assert not tmp.exists() and _temps(work) == []
    assert out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.skipif(not hasattr(signal, "SIGTERM") or os.name != "posix", reason="POSIX")
def test_sigterm_at_any_moment_of_a_render_leaves_a_whole_file_or_the_old_one(work):
    """A real render, signalled at several moments (starting, rendering, writing): the status
    says which, and the file is the old one or a whole new one, never a temporary file."""
    out = work / "out.png"
    statuses = set()
    for delay in (0.0, 0.3, 0.6, 0.9, 1.2):
        out.write_bytes(b"old")
        p = subprocess.Popen([sys.executable, "-m", "sdflang", "render", "scene.sdf",
                              "--backend", "python", "--width", "320", "-o", "out.png"],
                             cwd=work, env=_env(), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True,
                             preexec_fn=_default_signals)
        time.sleep(delay)
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
        assert "Traceback" not in err
        # -15: before the command line started (the interpreter's own start-up)
        assert p.returncode in (0, 128 + signal.SIGTERM, -signal.SIGTERM), err
        statuses.add(p.returncode)
        if p.returncode == 0:
            assert out.read_bytes()[:4] == b"\x89PNG"
        else:
            assert out.read_bytes() == b"old"
        assert _temps(work) == []
    assert statuses & {128 + signal.SIGTERM, -signal.SIGTERM}


def test_sweep_removes_only_stale_temporary_files(work):
    target = work / "out.png"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        names = {
            f".out.png.{dead}.abcd1234.png": False,          # its writer is gone
            f".out.png.{live.pid}.abcd1234.png": True,       # a writer at work
            f".out.png.{os.getpid()}.zz_z9999.png": True,    # this process's own
            ".out.png.q1w2e3r4.png": True,                   # no pid, recent
            ".out.png.oldoldol.png": True,                   # no pid: not ours, however old
            ".out.png.original.png": True,                   # a user's own file of that form
            f".out.png.{live.pid}.oldoldol.png": False,      # a live pid, older than a day
            f".other.png.{dead}.abcd1234.png": True,         # another target's
            f".out.png.{dead}.abcd1234.jpg": True,           # not this name
            "out.png.keep": True,
        }
        for n in names:
            (work / n).write_bytes(b"x")
        day = time.time() - atomic.STALE_SECONDS - 60
        for n in (".out.png.oldoldol.png", ".out.png.original.png",
                  f".out.png.{live.pid}.oldoldol.png"):
            os.utime(work / n, (day, day))
        os.symlink(work / "out.png.keep", work / f".out.png.{dead}.linklink.png")
        removed = atomic.sweep(target)
        assert sorted(removed) == sorted(n for n, keep in names.items() if not keep)
        for n, keep in names.items():
            assert (work / n).exists() == keep, n
        assert (work / f".out.png.{dead}.linklink.png").is_symlink()  # not a regular file
    finally:
        live.kill()
        live.wait()


def test_a_stopping_signal_that_was_ignored_stays_ignored():
    from sdflang.stopping import terminable

    old = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with terminable():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN  # nohup
            assert signal.getsignal(signal.SIGTERM) not in (signal.SIG_DFL, signal.SIG_IGN)
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, old)


# ------------------------------------------------------------------ --set numbers
@pytest.mark.parametrize("text, value", [
    ("1", 1.0), ("1.5", 1.5), (".5", 0.5), ("2.", 2.0), ("1e-3", 1e-3), ("2.5E+2", 250.0),
    ("-1", -1.0), ("+2", 2.0), (" 3 ", 3.0), ("1,2,3", (1.0, 2.0, 3.0)),
    ("(1, -2, 3.5)", (1.0, -2.0, 3.5)), ("( 1,2 )", (1.0, 2.0)),
])
def test_set_takes_the_languages_numbers(text, value):
    assert parse_set([f"v={text}"]) == {"v": value}


@pytest.mark.parametrize("text", ["1_0", "1__0", "inf", "-inf", "nan", "infinity", "Infinity",
                                  "0x10", "1e", "e3", "1.5.2", "--1", "1 0", "\u0661",
                                  "1,2_0,3", "(1,2,3", "", "(,)", "1j"])
def test_set_refuses_what_the_language_does_not_write(text):
    import click

    with pytest.raises(click.UsageError):
        parse_set([f"v={text}"])


def test_set_blend_1_0_is_a_usage_error_not_10(work, capsys, monkeypatch):
    rc, _, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "--set", "blend=1_0")
    assert rc == 2 and "`1_0` is not a number" in err
    rc, out, err = cli(capsys, "eval", "scene.sdf", "--points", "pts.npy", "--set", "blend=10")
    assert rc == 0 and float(out.split()[0]) == pytest.approx(-8.0), err


_WINDOW = r"""
import os, signal, sys, tempfile
from pathlib import Path
from sdflang import atomic
from sdflang.stopping import Terminated, held, terminable

sig = getattr(signal, sys.argv[1])
order = []
made = tempfile.mkstemp


def mkstemp(*a, **k):  # the signal lands just after the temporary file is made
    out = made(*a, **k)
    os.kill(os.getpid(), sig)
    order.append("made")
    return out


tempfile.mkstemp = mkstemp
try:
    with terminable():
        with held():
            os.kill(os.getpid(), sig)
            order.append("inside held")
        order.append("not reached")
except (Terminated, KeyboardInterrupt) as e:
    order.append(type(e).__name__)
try:
    with terminable():
        atomic.write_atomic(Path("out.txt"), lambda tmp: Path(tmp).write_text("new"))
except (Terminated, KeyboardInterrupt) as e:
    order.append(type(e).__name__)
print(" ".join(order), *sorted(os.listdir(".")))
"""


@pytest.mark.parametrize("sig, stop", [("SIGTERM", "Terminated"), ("SIGHUP", "Terminated"),
                                       ("SIGINT", "KeyboardInterrupt")])
def test_a_signal_as_the_temporary_file_is_made_still_removes_it(tmp_path, sig, stop):
    """A stopping signal that arrives between the temporary file's making and the code that
    removes it on failure waits for that code (stopping.held): nothing is left beside the
    target, and the old file stays."""
    (tmp_path / "out.txt").write_text("old")
    p = subprocess.run([sys.executable, "-c", _WINDOW, sig], cwd=tmp_path, env=_env(),
                       capture_output=True, text=True, timeout=60, preexec_fn=_default_signals)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["inside", "held", stop, "made", stop, "out.txt"], p.stdout
    assert (tmp_path / "out.txt").read_text() == "old"
