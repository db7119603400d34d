"""What the command line says on stderr: usage errors in the diagnostics' form, colour only on a
terminal without NO_COLOR, --quiet, the build note and the progress line, --set (1,2,3), and a
lone --width or --height keeping the scene's aspect ratio."""
from __future__ import annotations

import io
import re

import pytest

import sdflang
from sdflang import console
from sdflang.cli import main, parse_set
from sdflang.render import merged_settings

SCENE = "render(width = 400, height = 100);\ncamera(eye = (0, 1, 5));\nsphere(1);\n"


class Tty(io.StringIO):
    def isatty(self):
        return True


@pytest.fixture
def work(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scene.sdf").write_text(SCENE)
    return tmp_path


@pytest.mark.parametrize("argv, message, help", [
    (["render", "--wdth", "3", "scene.sdf"], "no such option '--wdth'", "did you mean '--width'?"),
    (["rendr"], "no such command 'rendr'", "did you mean 'render'?"),
    (["render", "scene.sdf", "--aa", "0"], "invalid value for '--aa': 0 is not in the range",
     "`sdflang render --help` lists what it takes"),
    (["eval", "scene.sdf"], "missing option '--points'", "`sdflang eval --help`"),
    (["render", "nothere.sdf"], "nothere.sdf: no such file", None),
])
def test_every_usage_error_has_one_form(work, capsys, argv, message, help):
    assert main(argv) == 2
    err = capsys.readouterr().err
    first, *rest = err.splitlines()
    assert first.startswith("sdflang: error[E030]: " + message), err
    assert "Usage:" not in err and "Error:" not in err and "Try '" not in err
    if help:
        assert rest and rest[0].startswith("  = help: " + help), err


def test_colour_only_on_a_terminal_and_never_with_no_color(monkeypatch):
    d = sdflang.SdfError
    try:
        sdflang.load("sphere(1);\nbox(-2);\n", "s.sdf")
    except d as e:
        diag = e.diagnostics[0]
    plain = console.Console(stream=io.StringIO())
    plain.diagnostic(diag)
    assert "\x1b[" not in plain.stream.getvalue()
    monkeypatch.delenv("NO_COLOR", raising=False)
    tty = console.Console(stream=Tty())
    tty.diagnostic(diag)
    text = tty.stream.getvalue()
    assert "\x1b[1;31merror[E" in text and "\x1b[1;31m^" in text
    # stripped of its colours it is the plain text
    import re
    assert re.sub(r"\x1b\[[0-9;]*m", "", text) == plain.stream.getvalue()
    monkeypatch.setenv("NO_COLOR", "1")
    assert not console.Console(stream=Tty()).color


def test_quiet_keeps_errors_only(work, capsys):
    assert main(["render", "scene.sdf", "-o", "a.png", "--width", "40", "--quiet"]) == 0
    assert capsys.readouterr().err == ""
    (work / "bad.sdf").write_text("box(-2);\n")
    assert main(["render", "bad.sdf", "--quiet"]) == 1
    assert "error[E" in capsys.readouterr().err


def test_the_build_note_is_said_at_once_terminal_or_not():
    out = io.StringIO()
    p = console.Progress(console.Console(stream=out))
    p.building("building the OpenCL interpreter for this machine")
    assert out.getvalue() == "sdflang: building the OpenCL interpreter for this machine…\n"
    p(10, 100)  # not a terminal: no progress line
    p.close()
    assert out.getvalue().count("\n") == 1 and "\r" not in out.getvalue()
    quiet = io.StringIO()
    console.Progress(console.Console(quiet=True, stream=quiet)).building("x")
    assert quiet.getvalue() == ""


def test_the_progress_line_counts_samples_with_the_time_left_and_is_cleared(monkeypatch):
    tty = Tty()
    p = console.Progress(console.Console(stream=tty))
    clock = iter([10.0, 10.5, 12.0])
    monkeypatch.setattr(console.time, "perf_counter", lambda: next(clock))
    p.start = 9.0
    p(1_000_000, 4_000_000)  # the first tile (code generation too): no estimate yet
    p(2_000_000, 4_000_000)  # 1 M samples in 0.5 s: 2 M more take 1 s
    p(4_000_000, 4_000_000)  # done: nothing more to show
    p.close()
    text = tty.getvalue()
    assert "\rrendering  25% (1.0 of 4.0 M samples)\x1b[K" in text
    assert "\rrendering  50% (2.0 of 4.0 M samples), 1 s left\x1b[K" in text
    assert text.endswith("\r\x1b[K")  # the line is gone at the end


def test_phases_show_the_share_done_after_a_second(monkeypatch):
    """A mesh's or contour's line (console.Phases): the share only, after a second, cleared at
    the end."""
    tty = Tty()
    p = console.Phases(console.Console(stream=tty), "meshing")
    p(1, 4)  # at once: nothing yet
    assert tty.getvalue() == ""
    p.start -= 2
    p(3, 4)
    p(4, 4)  # done: no 100% line
    p.close()
    assert tty.getvalue() == "\rmeshing  75%\x1b[K\r\x1b[K"


def test_progress_text():
    # 400 samples in 2 s: the 1,600 left take 8 s
    assert console.progress_text(500, 2100, (0.0, 100), 2.0) == \
        "rendering  24% (500 of 2,100 samples), 8 s left"


@pytest.mark.parametrize("raw, value", [("1,2,3", (1.0, 2.0, 3.0)), ("(0, 1, 0)", (0.0, 1.0, 0.0)),
                                        ("(2)", 2.0), ("0.5", 0.5)])
def test_set_takes_a_vector_with_or_without_parentheses(raw, value):
    assert parse_set([f"c={raw}"]) == {"c": value}


def test_a_lone_width_or_height_keeps_the_aspect_ratio():
    scene = sdflang.load(SCENE)
    st = merged_settings(scene, width=200, height=None)
    assert (st.width, st.height) == (200, 50)
    st = merged_settings(scene, width=None, height=30)
    assert (st.width, st.height) == (120, 30)
    st = merged_settings(scene, width=10, height=10)
    assert (st.width, st.height) == (10, 10)
    st = merged_settings(scene, width=3, height=None)  # never 0 pixels
    assert st.height == 1


@pytest.mark.parametrize("command, options", [
    ("render", ("-o, --output", "--width", "--height", "--aa", "--aov", "--backend", "--device",
                "--view", "--engine")),
    ("eval", ("-o, --output", "--backend", "--device", "--engine")),
    ("compile", ("-o, --output",)),
])
def test_help_shows_every_options_default(capsys, command, options):
    assert main([command, "--help"]) == 0
    text = capsys.readouterr().out
    for option in options:
        line = text[text.index(option):]
        nxt = re.search(r"\n  -", line[2:])  # the next option's line
        assert "[default: " in line[:nxt.start() + 2 if nxt else 400], option
    if command == "render":
        assert "SDFLANG_BACKGROUND_BUILD" in text and "CI" in text


def test_check_quiet_and_a_missing_file_in_the_one_form(work, capsys):
    assert main(["check", "scene.sdf", "--quiet"]) == 0
    out = capsys.readouterr()
    assert out.out == "" and out.err == ""
    assert main(["check", "scene.sdf", "nothere.sdf"]) == 2
    out = capsys.readouterr()
    assert out.out.startswith("scene.sdf: ok")
    assert out.err.startswith("sdflang: error[E030]: nothere.sdf: no such file")


def test_stdin_once_and_a_commands_own_usage_error_without_the_options_hint(work, capsys):
    assert main(["check", "-", "-"]) == 2
    assert "`-` (stdin) may be given once" in capsys.readouterr().err
    assert main(["render", "scene.sdf", "-o", "nodir/x.png"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sdflang: error[E030]: ") and "--help" not in err


def test_the_side_that_follows_the_aspect_ratio_is_bounded():
    tall = sdflang.load("render(width = 100, height = 1000); sphere(1);")
    with pytest.raises(sdflang.SdfError, match="makes the height 20000 pixels"):
        merged_settings(tall, width=2000, height=None)
    assert merged_settings(tall, width=1000, height=None).height == 10000


def test_check_returns_the_warnings_too():
    (w,) = sdflang.check("translate(1, 2) sphere(1);")
    assert w.code == "W001"
    diags = sdflang.check("translate(1, 2) sphere(1);\nbox(-1);\n")
    assert [d.code[0] for d in diags] == ["E", "W"]


def test_eval_says_before_a_build_this_machine_has_not_made(work, capsys, monkeypatch, tmp_path):
    import numpy as np

    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "cache"))  # nothing built here
    (work / "e.sdf").write_text("sphere(1.375);\n")  # a program no other test builds
    np.save(work / "p.npy", np.zeros((4, 3)))
    assert main(["eval", "e.sdf", "--points", "p.npy", "--backend", "opencl",
                 "--engine", "compiled"]) == 0
    out = capsys.readouterr()
    assert out.err == "sdflang: compiling the scene for this machine (once per scene, a few " \
                      "seconds)…\n"
    assert [float(x) for x in out.out.split()] == [-1.375] * 4
    assert main(["eval", "e.sdf", "--points", "p.npy", "--backend", "opencl",
                 "--engine", "compiled"]) == 0
    assert capsys.readouterr().err == ""  # built now: nothing to say
