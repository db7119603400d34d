"""Which files a scene reads (sdflang/files.py; docs/language.md, decision (j) and Limits):
only regular files of at most 16 MiB, a device or FIFO refused without blocking, imports
confined to `.sdf` files under the scene's directory and the allowed import path, a file that
does not look like a scene never quoted, and every message free of raw control characters.
"""
from __future__ import annotations

import io
import os
import threading
from pathlib import Path

import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang import files
from sdflang.cli import main
from sdflang.console import Console

SECRET = "root:$6$Zq8SECRETsalt$hashhashhash:19000:0:99999:7:::\nbin:*:19000:0:99999:7:::\n"


def within(seconds, fn, *args, **kwargs):
    """fn(*args, **kwargs) on a daemon thread that must finish within `seconds`: a read that
    blocks (a FIFO) fails the test instead of hanging it."""
    box = {}

    def target():
        try:
            box["value"] = fn(*args, **kwargs)
        except BaseException as e:  # noqa: BLE001 - carried to the test
            box["error"] = e

    t = threading.Thread(target=target, daemon=True)
    t.start()
    t.join(seconds)
    assert not t.is_alive(), f"still running after {seconds} s (blocked?)"
    if "error" in box:
        raise box["error"]
    return box["value"]


def check(*args, **kwargs):
    return within(20, sdflang.check, *args, **kwargs)


def cli(capsys, *args):
    rc = within(20, main, [str(a) for a in args])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err, out + err
    return rc, out, err


def importing(tmp_path, what: str, name="main.sdf") -> Path:
    main_file = tmp_path / name
    main_file.write_text(f'import "{what}";\nsphere(1);\n')
    return main_file


def only(diags, cls=dg.ImportErr):
    assert [type(d) for d in diags] == [cls], diags
    return diags[0]


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.sdf"
    os.mkfifo(path)
    return path


# ------------------------------------------------------------------ regular files only


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
def test_an_import_of_a_device_is_refused_by_the_regular_file_rule(tmp_path, device):
    d = only(check(importing(tmp_path, device)))
    assert "character device" in d.message and "regular file" in d.message
    assert (d.span.line, d.span.col) == (1, 1)


def test_an_import_of_a_fifo_or_a_link_to_one_does_not_block(tmp_path, fifo):
    (tmp_path / "link.sdf").symlink_to(fifo)
    for name in ("pipe.sdf", "link.sdf"):
        d = only(check(importing(tmp_path, name)))
        assert "FIFO" in d.message and "regular file" in d.message, d.message


def test_a_fifo_or_device_as_the_scene_says_what_it_is(tmp_path, fifo, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "link.sdf").symlink_to(fifo)
    rc, _, err = cli(capsys, "check", "pipe.sdf", "link.sdf", "/dev/zero")
    assert rc == 2
    lines = err.splitlines()
    assert lines[0].startswith("sdflang: error[E030]: pipe.sdf: a FIFO (named pipe), not a "
                               "scene file: scenes are read only from regular files"), err
    assert lines[1].startswith("sdflang: error[E030]: link.sdf: a FIFO"), err
    assert lines[2].startswith("sdflang: error[E030]: /dev/zero: a character device"), err
    for command in (["render"], ["compile"], ["eval", "--points", "p.npy"]):
        rc, _, err = cli(capsys, *command, "pipe.sdf")
        assert rc == 2 and "pipe.sdf: a FIFO (named pipe), not a scene file" in err, err
    # from Python: an input error, not a hang
    d = only(check(fifo), dg.InputError)
    assert "FIFO" in d.message


def test_a_fifo_as_the_points_file_does_not_block(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.sdf").write_text("sphere(1);\n")
    os.mkfifo(tmp_path / "p.npy")
    rc, _, err = cli(capsys, "eval", "s.sdf", "--points", "p.npy", "--backend", "python")
    assert rc == 2 and "p.npy: it is a FIFO (named pipe), not a regular file" in err, err


def test_stdin_is_still_read_by_check_dash(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b"sphere(1);\n")))
    rc, out, _ = cli(capsys, "check", "-")
    assert rc == 0 and out.startswith("<stdin>: ok")


def test_stdin_beyond_the_cap_is_an_input_error(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(files, "MAX_BYTES", 100)
    monkeypatch.setattr("sys.stdin", io.TextIOWrapper(io.BytesIO(b" " * 101)))
    rc, _, err = cli(capsys, "check", "-")
    assert rc == 1 and "error[E002]" in err and "more than 100 bytes" in err, err


def test_a_symlink_loop_is_an_import_error(tmp_path, capsys, monkeypatch):
    (tmp_path / "a.sdf").symlink_to(tmp_path / "b.sdf")
    (tmp_path / "b.sdf").symlink_to(tmp_path / "a.sdf")
    d = only(check(importing(tmp_path, "a.sdf")))
    assert d.message == "cannot read `a.sdf`: too many levels of symbolic links"
    monkeypatch.chdir(tmp_path)
    rc, _, err = cli(capsys, "check", "a.sdf")
    assert rc == 2 and "a.sdf: cannot read it: too many levels of symbolic links" in err


# ------------------------------------------------------------------ the size cap


def test_a_file_beyond_the_cap_is_refused_and_one_at_it_is_not(tmp_path):
    cap = files.MAX_BYTES
    assert cap == 16 * 1024 * 1024  # as documented
    body = b"let a = 1;\n"
    lib = tmp_path / "lib.sdf"
    lib.write_bytes(body + b" " * (cap - len(body) - 1) + b"\n")  # exactly the cap
    main_file = tmp_path / "main.sdf"
    main_file.write_text('import "lib.sdf";\nsphere(a);\n')
    assert check(main_file) == []
    with open(lib, "ab") as f:
        f.write(b" ")  # cap + 1
    d = only(check(main_file))
    assert d.message == "cannot import `lib.sdf`: it is more than 16 MiB, the most a scene " \
                        "file may have"
    d = only(check(lib), dg.InputError)  # the main scene follows the same rule
    assert "more than 16 MiB" in d.message


def test_at_most_the_cap_plus_one_byte_is_ever_read():
    # a regular file that says it is empty but is not (as /proc's files do)
    proc = Path("/proc/self/maps")
    if proc.is_file() and os.stat(proc).st_size == 0:
        with pytest.raises(files.Refused):
            within(5, files.read, proc, cap=10)
    # an endless stream on stdin (`check - < /dev/zero`)
    with open("/dev/zero", "rb") as f:
        with pytest.raises(files.Refused, match="more than 1,000 bytes"):
            within(5, files.read_stream, f, cap=1000)


# ------------------------------------------------------------------ confinement


def test_an_import_outside_the_scenes_tree_is_refused(tmp_path):
    (tmp_path / "common").mkdir()
    (tmp_path / "common" / "lib.sdf").write_text("let k = 2;\n")
    (tmp_path / "proj").mkdir()
    main_file = (tmp_path / "proj" / "main.sdf")
    main_file.write_text('import "../common/lib.sdf";\nsphere(k);\n')
    d = only(check(main_file))
    assert "is not under the scene's directory" in d.message
    assert f"--import-path {tmp_path / 'common'}" in d.help and "SDFLANG_PATH" in d.help


def test_import_path_and_sdflang_path_allow_a_directory(tmp_path, capsys, monkeypatch):
    common = tmp_path / "common"
    common.mkdir()
    (common / "lib.sdf").write_text("let k = 2;\n")
    (tmp_path / "proj").mkdir()
    main_file = tmp_path / "proj" / "main.sdf"
    main_file.write_text('import "../common/lib.sdf";\nsphere(k);\n')
    monkeypatch.delenv(files.ENV, raising=False)
    assert check(main_file, import_path=[common]) == []
    assert check(main_file, import_path=str(common)) == []
    rc, out, err = cli(capsys, "check", "--import-path", common, main_file)
    assert rc == 0 and ": ok" in out, err
    rc, _, err = cli(capsys, "check", main_file)
    assert rc == 1 and "error[E020]" in err
    monkeypatch.setenv(files.ENV, os.pathsep.join([str(tmp_path / "nothere"), str(common)]))
    assert check(main_file) == []
    rc, out, err = cli(capsys, "check", main_file)
    assert rc == 0, err


def test_every_scene_command_takes_import_path(capsys):
    for command in ("check", "render", "compile", "eval"):
        rc, out, _ = cli(capsys, command, "--help")
        assert rc == 0 and "--import-path DIR" in out, command


def test_a_file_not_named_sdf_is_refused_even_inside_the_tree(tmp_path):
    (tmp_path / "notes.txt").write_text("let a = 1;\n")
    (tmp_path / "notes.sdf").symlink_to(tmp_path / "notes.txt")
    for name in ("notes.txt", "notes.sdf"):
        d = only(check(importing(tmp_path, name)))
        assert "is not a `.sdf` file" in d.message, d.message


def test_links_are_resolved_before_containment(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "lib.sdf").write_text("let a = 1;\n")
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "lib.sdf").symlink_to(outside / "lib.sdf")  # inside by name, outside in fact
    d = only(check(importing(proj, "lib.sdf")))
    assert "is not under the scene's directory" in d.message
    # a main scene reached through a link: the tree is the one it lies in
    (proj / "real.sdf").write_text("let b = 1;\n")
    (outside / "main.sdf").write_text('import "real.sdf";\nsphere(b);\n')
    (proj / "entry.sdf").symlink_to(outside / "main.sdf")
    d = only(check(proj / "entry.sdf"))  # real.sdf is looked for beside the real main.sdf
    assert "no such file" in d.message
    (outside / "real.sdf").write_text("let b = 1;\n")
    assert check(proj / "entry.sdf") == []


def test_text_and_bytes_import_from_the_working_directory(tmp_path, monkeypatch):
    (tmp_path / "lib.sdf").write_text("let a = 1;\n")
    (tmp_path / "sub").mkdir()
    monkeypatch.chdir(tmp_path)
    assert check('import "lib.sdf";\nsphere(a);\n') == []
    assert check(b'import "lib.sdf";\nsphere(a);\n') == []
    monkeypatch.chdir(tmp_path / "sub")
    d = only(check('import "../lib.sdf";\nsphere(a);\n'))
    assert "not under the scene's directory" in d.message


def test_a_library_importing_beside_the_scene_is_within_the_tree(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "colours.sdf").write_text("let red = (1, 0, 0);\n")
    (tmp_path / "lib" / "parts.sdf").write_text('import "../colours.sdf";\nlet r = red;\n')
    (tmp_path / "main.sdf").write_text('import "lib/parts.sdf";\ncolor(r) sphere(1);\n')
    assert check(tmp_path / "main.sdf") == []


# ------------------------------------------------------------------ never quoted


def test_a_file_that_is_not_a_scene_is_never_quoted(tmp_path, capsys, monkeypatch):
    (tmp_path / "shadow.sdf").write_text(SECRET)
    importing(tmp_path, "shadow.sdf")
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "check", "main.sdf")
    assert rc == 1
    assert "does not look like a scene" in err and "none of it is shown" in err, err
    for piece in ("$6$", "SECRET", "hashhash", "19000", "bin", ":::"):
        assert piece not in out + err, err
    assert err.count("error[") == 1  # the one E020 at the import
    assert "shadow.sdf:" not in err  # no diagnostic placed in it


@pytest.mark.parametrize("data", [b"\xff\xfeSECRET", b"password=SECRET\xff\n", b"SECRET\0x"],
                         ids=["binary", "not-utf8-later", "nul"])
def test_a_file_that_does_not_decode_is_never_quoted(tmp_path, capsys, monkeypatch, data):
    (tmp_path / "blob.sdf").write_bytes(data)
    importing(tmp_path, "blob.sdf")
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "check", "main.sdf")
    assert rc == 1 and "does not look like a scene" in err, err
    assert "SECRET" not in out + err and "password" not in out + err, err


def test_a_library_with_a_mistake_is_still_shown(tmp_path, capsys, monkeypatch):
    (tmp_path / "lib.sdf").write_text("let a = 1;\nlet b = 2\nlet c = 3;\n")
    importing(tmp_path, "lib.sdf")
    monkeypatch.chdir(tmp_path)
    rc, _, err = cli(capsys, "check", "main.sdf")
    assert rc == 1 and "lib.sdf:2:" in err and "let b = 2" in err, err


@pytest.mark.parametrize("text, scene", [
    ("root:x:0:0", False), ("for the record: x", False), ("letter = 3", False), ("", False),
    ("let a = 1", True), ("// a library\nzz zz", True), ("/* */ zz", True),
    ('import "a.sdf"', True), ("def f(a) = x", True), ("param r = 2", True),
    ("for i in range(3) x", True), ("sphere(1); box(1) x", True),
    ("union { sphere(1); } x", True),
])
def test_what_looks_like_a_scene(text, scene):
    assert files.looks_like_scene(text, len(text)) is scene


# ------------------------------------------------------------------ no raw control characters


OSC = "\x1b]0;pwned\x07"


def test_control_characters_of_an_import_string_are_escaped(tmp_path, capsys, monkeypatch):
    importing(tmp_path, f"{OSC}.sdf")
    monkeypatch.chdir(tmp_path)
    rc, out, err = cli(capsys, "check", "main.sdf")
    assert rc == 1
    assert "\x1b" not in out + err and "\x07" not in out + err, repr(err)
    assert "cannot read `\\x1b]0;pwned\\x07.sdf`" in err, err


def test_control_characters_of_a_file_name_are_escaped(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = f"bad{OSC}.sdf"
    (tmp_path / bad).write_text("sphere(1);\nbox(-2);\n")
    good = f"good{OSC}\u202e.sdf"
    (tmp_path / good).write_text("sphere(1);\n")
    rc, out, err = cli(capsys, "check", bad, good, f"missing{OSC}.sdf")
    assert rc == 2
    for text in (out, err):
        assert "\x1b" not in text and "\x07" not in text and "\u202e" not in text, repr(text)
    assert "bad\\x1b]0;pwned\\x07.sdf:2:5: error[E014]" in err, err  # the header
    assert "good\\x1b]0;pwned\\x07\\u202e.sdf: ok" in out, out  # the ok line
    assert "missing\\x1b]0;pwned\\x07.sdf: no such file" in err, err  # a usage error
    # an import of a file whose name has them: the file name in the imported file's header
    lib = f"lib{OSC}.sdf"
    (tmp_path / lib).write_text("let a = 1 / 0;\n")
    (tmp_path / "m.sdf").write_text(f'import "{lib}";\nsphere(1);\n')
    rc, out, err = cli(capsys, "check", "m.sdf")
    assert rc == 1 and "lib\\x1b]0;pwned\\x07.sdf:1:" in err and "\x1b" not in err, repr(err)


def test_notes_and_messages_are_escaped_and_source_lines_keep_their_columns():
    stream = io.StringIO()
    Console(stream=stream).note(f"out{OSC}.png: 2x2")
    assert stream.getvalue() == "out\\x1b]0;pwned\\x07.png: 2x2\n"
    src = dg.Source(f"s{OSC}.sdf", "\tsphere(\x1b);\n")
    text = dg.render(dg.SyntaxErr(dg.span_at(src, 8, 9), f"unexpected `{OSC}`",
                                  help=f"remove `{OSC}`"))
    assert "\x1b" not in text and "\x07" not in text
    head, line, caret, help_line = text.split("\n")
    assert head == "s\\x1b]0;pwned\\x07.sdf:1:9: error[E001]: unexpected `\\x1b]0;pwned\\x07`"
    assert line == "  1 | \tsphere(\ufffd);" and caret == "    | \t       ^"
    assert help_line == "    = help: remove `\\x1b]0;pwned\\x07`"
    assert dg.printable("plain text") == "plain text"


def test_a_background_build_allows_the_same_imports(tmp_path, monkeypatch):
    from sdflang.opencl import prebuild

    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(files.ENV, "rel")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(prebuild, "next_build", lambda scene, engine: "compiled")
    monkeypatch.setattr(prebuild, "compiled_source", lambda scene: ("", "d" * 64))
    seen = []
    monkeypatch.setattr(prebuild.subprocess, "Popen", lambda cmd, **kw: seen.append(kw))
    assert prebuild.start(None, tmp_path / "m.sdf", import_path=["lib"])
    # the process runs in /: the directories are absolute
    assert seen[0]["env"][files.ENV] == os.pathsep.join([str(tmp_path / "lib"),
                                                         str(tmp_path / "rel")])
