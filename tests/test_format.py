"""The formatter (sdflang/syntax/format.py) and `sdflang fmt`: the formatted text parses to the
same AST, formatting it again changes nothing, and its comments are the source's, in their order
(found by the parser's lexer, so a `//` in a string is not one) — on every example, on programs
generated from the grammar and from ASTs with comments put between random tokens, and on a
golden file with every placement of a comment; then the command line: in place, --check, --diff,
stdin, and a file with a syntax error."""
from __future__ import annotations

import io
import os
import re
import subprocess
import sys

import pytest
from cli_helpers import cli
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import sdflang
from sdflang import diagnostics as dg
from sdflang.diagnostics import Source
from sdflang.syntax import ast
from sdflang.syntax.format import COMMENTS, comment_text, format_text
from sdflang.syntax.parser import lex
from sdflang.syntax.printer import to_text

try:
    from .test_fuzz import bounded_programs
    from .test_printer import EXAMPLES, GEN, ROOT, STMT, parse_text
except ImportError:  # tests/ is not a package
    from test_fuzz import bounded_programs
    from test_printer import EXAMPLES, GEN, ROOT, STMT, parse_text


def fmt(text: str) -> str:
    return format_text(Source("<t>", text))


def comments(text: str) -> list[str]:
    """The comments of `text`, as the parser's lexer finds them."""
    return [text[start:end] for typ, start, end in lex(text) if typ in COMMENTS]


def assert_formats(text: str) -> str:
    """format(text): it parses to text's AST, formats to itself, and has text's comments."""
    prog = parse_text(text)
    out = fmt(text)
    assert parse_text(out) == prog, f"the formatted text is another program:\n{out}"
    assert fmt(out) == out, f"formatting is not idempotent:\n{out}"
    assert comments(out) == [comment_text(c) for c in comments(text)], out
    assert not any(line.endswith((" ", "\t")) for line in out.split("\n")), out
    assert out == "" or out.endswith("\n")
    return out


# ----------------------------------------------------------------------------- the examples
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_examples(path):
    text = path.read_text(encoding="utf-8")
    assert comments(text), "every example has comments"
    assert_formats(text)


# ------------------------------------------------------------------------- every placement
GOLDEN_IN = """\
// the file's first comment
/* a block comment
   on two lines */


let a = 1;    // after a statement
let b = 2;  /* a block comment */  // then a line comment   
import "lib//parts.sdf"; // a `//` in a string is not a comment



param r = f(1, // between the arguments
            2 /* inline */) in 0 .. 2;
union {   // on the line of the `{`
  sphere(r);


  // before a statement, after a blank line
  box(1);
  /* at the end of the block */
}
let t = f(translate(1, 0, 0) union { a; } /* after the block, inside the statement */, 2);
if a > 0 { x; } // between `}` and `else`
else if b { } else { /* alone in a block */ }
def g() { // an empty block
};
for i in range(3) /* in the head */ for j in [1, 2] sphere(i);
def h() {
  union {
    a;
        /* indented
           by hand */
  }
}
// the last comment
"""

GOLDEN_OUT = """\
// the file's first comment
/* a block comment
   on two lines */

let a = 1; // after a statement
let b = 2; /* a block comment */ // then a line comment
import "lib//parts.sdf"; // a `//` in a string is not a comment

// between the arguments
/* inline */
param r = f(1, 2) in 0 .. 2;
union { // on the line of the `{`
  sphere(r);

  // before a statement, after a blank line
  box(1);
  /* at the end of the block */
}
let t = f(translate(1, 0, 0) union {
  a;
  /* after the block, inside the statement */
}, 2);
if a > 0 {
  x;
  // between `}` and `else`
} else if b {} else { /* alone in a block */ }
def g() { // an empty block
}
/* in the head */
for i in range(3) for j in [1, 2] sphere(i);
def h() {
  union {
    a;
    /* indented
           by hand */
  }
}
// the last comment
"""


def test_every_placement():
    assert assert_formats(GOLDEN_IN) == GOLDEN_OUT


@pytest.mark.parametrize("src, out", [
    ("", ""),
    ("\n\n", ""),
    ("// only a comment", "// only a comment\n"),
    ("/* one */ /* two */\n\n\n// three\n", "/* one */\n/* two */\n\n// three\n"),
    ("a; /* x */ b;", "a; /* x */\nb;\n"),  # a comment on the line of a statement's end
    ("a; /* x\n */ // y\nb;", "a; /* x\n */ // y\nb;\n"),
    ("union { /* x */ a; }", "union { /* x */\n  a;\n}\n"),
    ("union { a; /* x */ }", "union {\n  a; /* x */\n}\n"),
    ("def f() { a; } /* x */ ;", "def f() {\n  a;\n  /* x */\n}\n"),
    ("let a = f(union {} // x\n  , 1);", "let a = f(union {\n  // x\n}, 1);\n"),
    ("let a = 1;\r\n// x  \r\nlet b = 2; /* y \r\n */\r\n", "let a = 1;\n// x\nlet b = 2; /* y\n */\n"),
    ("\ufeff// x\nsphere;", "// x\nsphere;\n"),
])
def test_placements(src, out):
    assert fmt(src) == out
    if src.startswith("\ufeff"):
        src = src[1:]
    assert_formats(src)


def test_the_example_of_the_docs():
    doc = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    section = doc[doc.index("### Formatting"):]
    before, after = re.findall(r"^```\n(.*?)^```", section, flags=re.M | re.S)[:2]
    assert fmt(before) == after


def test_without_comments_or_blank_lines_it_is_the_printer():
    text = "let a = (1 + 2) * 3;   union { sphere(a); box(1, round = 0.1); }"
    assert fmt(text) == to_text(parse_text(text))


@pytest.mark.parametrize("text, kind", [
    ("sphere(1)\n// x\n", dg.SyntaxErr),
    ("/* never closed\nsphere;", dg.SyntaxErr),
    ("sphere;\0", dg.InputError),
    ("let a = " + "-" * 60_000 + "1;", dg.LimitError),  # deeper than the printer's stack
])
def test_errors_are_diagnostics(text, kind):
    with pytest.raises(sdflang.SdfError) as e:
        fmt(text)
    assert isinstance(e.value.diagnostics[0], kind)
    assert e.value.diagnostics[0].span is not None


# --------------------------------------------------------------------------- generated text
# comments put between tokens: each form is surrounded by spaces or newlines, so that it never
# touches a `/` (`/ /* c */`), and numbered, so that the order is checked
FORMS = [" // {}\n", " /* {} */ ", "\n/* {}\n   on two lines */\n", "\n\n// {}\n\n",
         " /* {} // not a line comment */ ", ' // {} "not a string" /* nor a comment */\n']


@st.composite
def with_comments(draw, texts):
    """(text, text with comments put between some of its tokens)."""
    text = draw(texts)
    tokens = list(lex(text))
    # a comment may go before each token and at the end, but not on the line of a `//` comment
    places = [start for i, (_, start, _) in enumerate(tokens)
              if i == 0 or tokens[i - 1][0] != "LINE_COMMENT"]
    if not tokens or tokens[-1][0] != "LINE_COMMENT":
        places.append(len(text))
    chosen = draw(st.lists(st.tuples(st.sampled_from(places), st.sampled_from(FORMS)),
                           max_size=8))
    out, pos = [], 0
    for k, (at, form) in enumerate(sorted(chosen, key=lambda c: c[0])):
        out += [text[pos:at], form.format(f"c{k}")]
        pos = at
    return text, "".join(out) + text[pos:]


def check_generated(text: str, commented: str) -> None:
    try:
        prog = parse_text(text)
    except sdflang.SdfError:
        assume(False)  # tokens glued together by an empty separator, say
    assert parse_text(commented) == prog, "the test put a comment where it changes the program"
    assert_formats(commented)


@settings(GEN, max_examples=200)
@given(with_comments(bounded_programs()))
def test_grammar_programs(texts):
    check_generated(*texts)


@settings(GEN, max_examples=200)
@given(with_comments(st.lists(STMT, max_size=4).map(tuple).map(ast.Program).map(to_text)))
def test_generated_asts(texts):
    check_generated(*texts)


# ------------------------------------------------------------------------- the command line
UGLY = "let  a=1;   // one\nunion{sphere(a);}\n"
PRETTY = "let a = 1; // one\nunion {\n  sphere(a);\n}\n"


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A tmp dir (the cwd) with ugly.sdf (UGLY), pretty.sdf (PRETTY) and bad.sdf (a syntax
    error)."""
    (tmp_path / "ugly.sdf").write_text(UGLY)
    (tmp_path / "pretty.sdf").write_text(PRETTY)
    (tmp_path / "bad.sdf").write_text("let a = 1;\nsphere(a\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def stdin(monkeypatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


def test_in_place(work, capsys):
    (work / "ugly.sdf").chmod(0o600)
    before = os.stat(work / "pretty.sdf").st_mtime_ns
    rc, out, err = cli(capsys, "fmt", "ugly.sdf", "pretty.sdf")
    assert (rc, out, err) == (0, "", "ugly.sdf: reformatted\n")
    assert (work / "ugly.sdf").read_text() == PRETTY
    assert os.stat(work / "ugly.sdf").st_mode & 0o777 == 0o600, "the file keeps its permissions"
    assert os.stat(work / "pretty.sdf").st_mtime_ns == before, "a formatted file is not written"
    assert sorted(p.name for p in work.iterdir()) == ["bad.sdf", "pretty.sdf", "ugly.sdf"]


def test_in_place_through_a_link(work, capsys):
    (work / "link.sdf").symlink_to("ugly.sdf")
    assert cli(capsys, "fmt", "link.sdf")[0] == 0
    assert (work / "link.sdf").is_symlink() and (work / "ugly.sdf").read_text() == PRETTY


def test_check(work, capsys):
    assert cli(capsys, "fmt", "--check", "pretty.sdf") == (0, "", "")
    rc, out, err = cli(capsys, "fmt", "--check", "pretty.sdf", "ugly.sdf")
    assert (rc, out, err) == (1, "", "ugly.sdf: would be reformatted\n")
    assert (work / "ugly.sdf").read_text() == UGLY


def test_diff(work, capsys):
    rc, out, err = cli(capsys, "fmt", "--diff", "ugly.sdf", "pretty.sdf")
    assert (rc, err) == (0, "")
    assert out == ("--- ugly.sdf\n+++ ugly.sdf\n@@ -1,2 +1,4 @@\n"
                   "-let  a=1;   // one\n-union{sphere(a);}\n"
                   "+let a = 1; // one\n+union {\n+  sphere(a);\n+}\n")
    assert (work / "ugly.sdf").read_text() == UGLY
    rc, out, _ = cli(capsys, "fmt", "--diff", "--check", "ugly.sdf")
    assert rc == 1 and out.startswith("--- ugly.sdf\n")


def test_diff_of_a_last_line_without_newline(work, capsys):
    (work / "last.sdf").write_text("sphere;")
    rc, out, _ = cli(capsys, "fmt", "--diff", "last.sdf")
    assert out.endswith("-sphere;\n\\ No newline at end of file\n+sphere;\n")


def test_stdin(work, capsys, monkeypatch):
    stdin(monkeypatch, UGLY.encode())
    assert cli(capsys, "fmt", "-") == (0, PRETTY, "")
    stdin(monkeypatch, PRETTY.encode())
    assert cli(capsys, "fmt", "-") == (0, PRETTY, "")
    stdin(monkeypatch, UGLY.encode())
    assert cli(capsys, "fmt", "--check", "-") == (1, "", "<stdin>: would be reformatted\n")
    stdin(monkeypatch, UGLY.encode())
    rc, out, _ = cli(capsys, "fmt", "--diff", "-")
    assert rc == 0 and out.startswith("--- <stdin>\n+++ <stdin>\n")


def test_syntax_error(work, capsys):
    rc, out, err = cli(capsys, "fmt", "ugly.sdf", "bad.sdf")
    assert (rc, out) == (1, "")
    assert err == ("ugly.sdf: reformatted\n"
                   "bad.sdf:2:7: error[E001]: this `(` is never closed\n"
                   "  2 | sphere(a\n"
                   "    |       ^\n"
                   "    = help: add `)` to close it\n")
    assert (work / "bad.sdf").read_text() == "let a = 1;\nsphere(a\n", "left as it was"
    assert cli(capsys, "fmt", "--check", "bad.sdf")[0] == 1


@pytest.mark.parametrize("args, words", [
    (["fmt"], "missing argument"),
    (["fmt", "missing.sdf"], "missing.sdf: no such file"),
    (["fmt", "-", "-"], "`-` (stdin) may be given once"),
], ids=lambda a: " ".join(a) if isinstance(a, list) else None)
def test_usage_errors(work, capsys, args, words):
    rc, out, err = cli(capsys, *args)
    assert (rc, out) == (2, "")
    assert err.startswith("sdflang: error[E030]: ") and words in err.lower()


def test_a_read_only_file_is_a_usage_error(work, capsys, monkeypatch):
    (work / "ugly.sdf").chmod(0o444)
    access = os.access  # as a user other than root sees it
    monkeypatch.setattr(os, "access", lambda p, mode: access(p, mode) and not (
        os.path.basename(p) == "ugly.sdf" and mode & os.W_OK))
    rc, _, err = cli(capsys, "fmt", "ugly.sdf", "pretty.sdf")
    assert rc == 2 and "ugly.sdf: it is read-only" in err
    assert (work / "ugly.sdf").read_text() == UGLY


def test_the_command_line_imports_the_parser_only_to_format():
    # a scene parsed before is read from the cache without lark (syntax/reader.py)
    code = "import sys, sdflang.cli; print('lark' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, PYTHONPATH=str(ROOT)),
                       capture_output=True, text=True, check=True, timeout=120)
    assert p.stdout.strip() == "False"


def test_the_command_as_a_user_runs_it(work):
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONIOENCODING="utf-8")
    p = subprocess.run([sys.executable, "-m", "sdflang", "fmt", "ugly.sdf", "bad.sdf"],
                       cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1 and "Traceback" not in p.stdout + p.stderr
    assert "bad.sdf:2:7: error[E001]: this `(` is never closed" in p.stderr
    assert (work / "ugly.sdf").read_text() == PRETTY
