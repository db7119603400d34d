"""`sdflang lsp` end to end: a real client (pytest-lsp's) over stdio against the server process —
initialize, open, change, diagnostics (the command line's, for every golden bad scene), hover,
completion, definition/references/rename across an import, quick fixes, outline, formatting,
semantic tokens, 1,000 random edits answered without an error, and shutdown."""
from __future__ import annotations

import asyncio
import random
import re
import shutil
import time
from pathlib import Path

import pytest
import pytest_asyncio
from lsprotocol import types
from pygls import uris

import sdflang

try:
    from .lsp_client import Session, apply_edits, random_edit
except ImportError:
    from lsp_client import Session, apply_edits, random_edit

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden" / "diagnostics"
pytestmark = pytest.mark.asyncio(loop_scope="module")

LIB = """\
// shared parts
let radius = 0.5;   // the ball's
def ring(n, r = 1) = repeat_polar(n) translate(r, 0, 0);
param spin = 30 in 0 .. 360;
"""
MAIN = """\
import "lib.sdf";
let size = 2 * radius;
ring(6) sphere(size);
rotate(0, spin, 0) box(radius);
"""


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("lsp")
    (d / "lib.sdf").write_text(LIB)
    (d / "main.sdf").write_text(MAIN)
    (d / "other.sdf").write_text('import "lib.sdf";\nring(3, r = radius) box(0.2);\n')
    shutil.copytree(ROOT / "examples", d / "examples")
    return d


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def lsp(work):
    session = await Session.start(work)
    yield session
    await session.stop()


def text_of(hover) -> str:
    assert hover is not None
    return hover.contents.value


async def test_diagnostics_follow_the_edits_with_the_command_lines_text(lsp, work):
    path = work / "typo.sdf"
    path.write_text("sphre(1);\n")
    uri = lsp.open(path)
    [d] = await lsp.diagnostics(uri)
    assert d.code == "E010" and d.source == "sdflang"
    assert d.message == "unknown name `sphre`\nhelp: there is a shape with a similar name: `sphere`"
    assert (d.range.start.line, d.range.start.character, d.range.end.character) == (0, 0, 5)
    assert d.severity == types.DiagnosticSeverity.Error
    # the quick fix the help proposes
    [fix] = await lsp.code_actions(uri, [d])
    assert fix.kind == types.CodeActionKind.QuickFix
    assert apply_edits(lsp.docs[uri][1], fix.edit.changes[uri]) == "sphere(1);\n"
    lsp.replace(uri, "sphere(1);\n")
    assert list(await lsp.diagnostics(uri)) == []
    lsp.replace(uri, "translate(1, 2) sphere(1);\n")  # a warning
    [w] = await lsp.diagnostics(uri)
    assert w.severity == types.DiagnosticSeverity.Warning and w.code == "W001"
    lsp.close(uri)


async def test_every_golden_bad_scene_gets_the_command_lines_diagnostics(lsp):
    for path in sorted(GOLDEN.glob("*.sdf")):
        try:
            path.read_bytes().decode("utf-8")
        except UnicodeDecodeError:
            continue  # not a text an editor opens as one
        expected = sdflang.check(path, str(path))
        uri = lsp.open(path)
        got = await lsp.diagnostics(uri)
        lsp.close(uri)
        here = [d for d in expected if d.span is None or d.span.source.name == str(path)]
        assert len(got) == len(expected), path.name
        for e, g in zip(expected, got):
            assert g.code == e.code, path.name
            if e in here:
                assert g.message == e.message + (f"\nhelp: {e.help}" if e.help else ""), path.name
                if e.span is not None:
                    assert (g.range.start.line + 1, g.range.start.character + 1) == \
                        (e.span.line, e.span.col), path.name
            else:  # in an imported file: at the import, naming the place
                assert e.message in g.message and g.related_information, path.name
    assert not lsp.errors_logged()


async def test_an_error_in_an_imported_buffer_shows_at_the_import(lsp, work):
    main = lsp.open(work / "main.sdf")
    assert list(await lsp.diagnostics(main)) == []
    lib = lsp.open(work / "lib.sdf")
    await lsp.diagnostics(lib)
    start = LIB.index("0.5")
    v = lsp.edit(lib, start, start + 3, "nope")  # unsaved: the disk still has 0.5
    [own] = await lsp.diagnostics(lib, v)
    assert own.code == "E010" and "`nope`" in own.message
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        diags = lsp.client.diagnostics.get(main, [])
        if diags:
            break
        await __import__("asyncio").sleep(0.05)
    [at_import] = lsp.client.diagnostics[main]
    assert at_import.range.start.line == 0 and "lib.sdf" in at_import.message
    assert "unknown name `nope`" in at_import.message
    [rel] = at_import.related_information
    assert rel.location.uri == lib and rel.location.range.start.line == 1
    lsp.edit(lib, start, start + 4, "0.5")
    deadline = time.monotonic() + 10
    while lsp.client.diagnostics.get(main) and time.monotonic() < deadline:
        await __import__("asyncio").sleep(0.05)
    assert lsp.client.diagnostics.get(main) == []
    lsp.close(lib)
    lsp.close(main)


async def test_a_path_the_uri_quotes_is_checked_with_its_open_imports(lsp, work):
    # pygls keeps documents by the unquoted URI: `my%20dir` must still find `my dir`'s buffer
    folder = work / "my dir %41"
    folder.mkdir()
    (folder / "lib.sdf").write_text("let rad = 1;\n")
    (folder / "main.sdf").write_text('import "lib.sdf";\nsphere(rad);\n')
    lib = lsp.open(folder / "lib.sdf", "let radius = 1;\n")  # unsaved: the disk has `rad`
    assert "%20" in lib and list(await lsp.diagnostics(lib, timeout=5)) == []
    main = lsp.open(folder / "main.sdf")
    [d] = await lsp.diagnostics(main, timeout=5)
    assert d.code == "E010" and "`rad`" in d.message
    lsp.close(main)
    lsp.close(lib)


async def republished(lsp, uri: str, count: int, timeout: float = 5) -> list:
    """The diagnostics of `uri` published after the first `count` publications of them."""
    deadline = time.monotonic() + timeout
    while len(lsp.published.get(uri, ())) <= count and time.monotonic() < deadline:
        await asyncio.sleep(0.02)
    return lsp.published[uri][-1][1]


async def test_importers_through_a_symbolic_link_are_checked_again(lsp, work):
    real = work / "real"
    real.mkdir()
    (real / "lib.sdf").write_text("let rad = 1;\n")
    (real / "main.sdf").write_text('import "lib.sdf";\nsphere(rad);\n')
    (work / "linked").symlink_to(real)
    main = lsp.open(work / "linked" / "main.sdf")
    assert list(await lsp.diagnostics(main)) == []
    lib = lsp.open(work / "linked" / "lib.sdf")
    await lsp.diagnostics(lib)
    lsp.replace(lib, "let radius = 1;\n")
    [d] = await republished(lsp, main, 1)
    assert d.code == "E010" and "`rad`" in d.message
    lsp.close(lib)
    lsp.close(main)


async def test_an_import_edited_during_the_importers_first_check_is_seen(lsp, work):
    (work / "slowlib.sdf").write_text("let rad = 1;\n")
    (work / "slow.sdf").write_text(  # a check of a tenth of a second
        'import "slowlib.sdf";\nlet xs = [for i in range(30000) [i, i]];\nsphere(rad);\n')
    lib = lsp.open(work / "slowlib.sdf")
    await lsp.diagnostics(lib)
    main = lsp.open(work / "slow.sdf")
    await asyncio.sleep(0.02)  # its check under way, with the buffer as it was
    lsp.replace(lib, "let radius = 1;\n")  # before any check said slow.sdf reads it
    assert list(await lsp.diagnostics(main)) == []
    [d] = await republished(lsp, main, 1)
    assert d.code == "E010" and "`rad`" in d.message
    lsp.close(lib)
    lsp.close(main)


async def test_an_edit_after_a_form_feed_lands_where_the_editor_put_it(lsp, work):
    # str.splitlines ends lines at \f, \x85, U+2028 too; the editor's lines end at \n only
    path = work / "feed.sdf"
    text = "// a\fb\u2028c\x85d\nlet radius = 1;\nsphere(radius);\n"
    path.write_text(text, newline="")
    uri = lsp.open(path, text)
    await lsp.diagnostics(uri)
    at = text.index("radius)") + 6
    lsp.edit(uri, at, at, "x")
    [d] = await lsp.diagnostics(uri)
    assert "`radiusx`" in d.message and d.range.start.line == 2
    lsp.close(uri)


async def test_hover_shows_builtins_values_params_and_defs(lsp, work):
    uri = lsp.open(work / "main.sdf")
    await lsp.diagnostics(uri)
    h = text_of(await lsp.hover(uri, lsp.at(uri, "sphere", delta=2)))
    assert "sphere(r = 1)" in h and "**exact**" in h and "`r`: number — radius" in h
    h = text_of(await lsp.hover(uri, lsp.at(uri, "size", delta=1)))
    assert "let size = 2 * radius" in h and "`1`" in h  # its value, known at compile time
    h = text_of(await lsp.hover(uri, lsp.at(uri, "spin", delta=1)))
    assert "param spin" in h and "default: `30`" in h and "0 .. 360" in h
    h = text_of(await lsp.hover(uri, lsp.at(uri, "ring", delta=1)))
    assert "def ring(n, r = 1)" in h and "lib.sdf" in h
    h = text_of(await lsp.hover(uri, lsp.at(uri, "rotate", delta=1)))
    assert "rotate" in h and "modifier" in h
    lsp.close(uri)
    other = lsp.open(work / "other.sdf")
    h = text_of(await lsp.hover(other, lsp.at(other, "r =")))
    assert "parameter" in h
    lsp.close(other)


def labels(result) -> list[str]:
    items = result.items if hasattr(result, "items") else result
    return [i.label for i in items]


async def test_completion_offers_what_fits_the_place(lsp, work):
    path = work / "typing.sdf"
    path.write_text("")
    uri = lsp.open(path, 'import "lib.sdf";\nlet k = 3;\n')
    end = len(lsp.docs[uri][1])

    async def at_end(text):
        lsp.replace(uri, 'import "lib.sdf";\nlet k = 3;\n' + text)
        return await lsp.completion(uri, lsp.position(uri, len(lsp.docs[uri][1])))

    got = labels(await at_end("translate(1, 0, 0) "))
    assert "sphere" in got and "union" in got and "ring" in got and "let" not in got
    got = labels(await at_end("sp"))
    assert {"sphere", "let", "camera", "radius", "k"} <= set(got)
    result = await at_end("sphere(")
    [r] = [i for i in result.items if i.label == "r ="]
    assert r.insert_text_format == types.InsertTextFormat.Snippet
    assert r.text_edit.new_text == "r = ${1:1}"
    got = labels(await at_end("render(shadows = "))
    assert {"none", "hard", "soft"} <= set(got)
    got = labels(await at_end("ring(4, "))
    assert "r =" in got  # a def's parameters by name
    got = labels(await at_end("box(size = 1, "))
    assert "size =" not in got and "round =" in got
    got = labels(await at_end("let v = (1, 2, 3).x"))
    assert "x" in got
    for comment in ("sphere(1); // a sp", "/* a sp", "/* a */ /* sp"):  # nothing in a comment
        assert labels(await at_end(comment)) == [], comment
    assert "sphere" in labels(await at_end("/* a */ sp"))
    lsp.replace(uri, 'import "li')
    got = labels(await lsp.completion(uri, lsp.position(uri, len(lsp.docs[uri][1]))))
    assert "lib.sdf" in got
    assert end > 0
    lsp.close(uri)


async def test_definition_references_and_rename_cross_the_import(lsp, work):
    main = lsp.open(work / "main.sdf")
    [loc] = await lsp.definition(main, lsp.at(main, "radius", delta=2))
    assert loc.uri == uris.from_fs_path(str(work / "lib.sdf"))
    assert loc.range.start.line == 1 and loc.range.start.character == 4
    [loc] = await lsp.definition(main, lsp.at(main, "size", nth=1))
    assert loc.uri == main and loc.range.start.line == 1
    refs = await lsp.references(main, lsp.at(main, "radius"))
    where = sorted((Path(uris.to_fs_path(r.uri)).name, r.range.start.line) for r in refs)
    assert where == [("lib.sdf", 1), ("main.sdf", 1), ("main.sdf", 3), ("other.sdf", 1)]
    edit = await lsp.rename(main, lsp.at(main, "radius"), "ball_r")
    changes = edit.changes
    assert set(changes) == {uris.from_fs_path(str(work / f)) for f in
                            ("lib.sdf", "main.sdf", "other.sdf")}
    renamed = apply_edits(MAIN, changes[main])
    assert renamed.count("ball_r") == 2 and "radius" not in renamed
    with pytest.raises(Exception, match="built-in|keyword"):
        await lsp.rename(main, lsp.at(main, "size"), "sphere")
    with pytest.raises(Exception):
        await lsp.rename(main, lsp.at(main, "size"), "2x")
    lsp.close(main)


async def test_outline_lists_the_definitions(lsp, work):
    uri = lsp.open(work / "lib.sdf")
    syms = await lsp.symbols(uri)
    names = [s.name for s in syms]
    assert names == ["radius", "ring", "spin"]
    [ring] = [s for s in syms if s.name == "ring"]
    assert ring.kind == types.SymbolKind.Function
    assert [c.name for c in ring.children or []][:2] == ["n", "r"]
    lsp.close(uri)


async def test_formatting_keeps_comments_and_is_idempotent(lsp, work):
    path = work / "messy.sdf"
    text = "let a=1;// one\n/* two */ union{sphere(a);box(1);}\n"
    path.write_text(text)
    uri = lsp.open(path)
    edits = await lsp.formatting(uri)
    formatted = apply_edits(text, edits)
    assert "// one" in formatted and "/* two */" in formatted and "let a = 1;" in formatted
    lsp.replace(uri, formatted)
    assert list(await lsp.formatting(uri)) == []
    lsp.replace(uri, "let a = ;")
    assert await lsp.formatting(uri) is None  # a syntax error: nothing to do
    lsp.close(uri)


async def test_semantic_tokens_mark_definitions_and_builtins(lsp, work):
    from sdflang.lsp.navigate import TOKEN_MODIFIERS, TOKEN_TYPES

    uri = lsp.open(work / "main.sdf")
    data = (await lsp.semantic_tokens(uri)).data
    assert len(data) % 5 == 0
    lines, line, char, found = MAIN.split("\n"), 0, 0, {}
    for k in range(0, len(data), 5):  # the protocol's relative encoding, decoded
        dl, dc, length, kind, mods = data[k:k + 5]
        line, char = line + dl, (char + dc if dl == 0 else dc)
        word = lines[line][char:char + length]
        found.setdefault(word, []).append(
            (TOKEN_TYPES[kind], {m for i, m in enumerate(TOKEN_MODIFIERS) if mods >> i & 1}))
    assert found["size"] == [("variable", {"declaration"}), ("variable", set())]
    assert found["sphere"] == [("type", {"defaultLibrary"})]
    assert found["rotate"] == [("function", {"defaultLibrary"})]
    assert found["ring"] == [("function", set())]
    assert found["spin"] == [("parameter", {"readonly"})]
    assert "lib" not in found and "import" not in found  # the path and keywords: the grammar's
    lsp.close(uri)


async def test_a_thousand_random_edits_are_answered_without_an_error(lsp, work):
    rng = random.Random(16)
    pieces = ["(", ")", "{", "}", "[", "]", ";", ",", "=", ".", "..", '"', "/*", "*/", "//",
              "\n", " ", "let ", "def ", "for ", "if ", "in ", "else ", "import ", "sphere",
              "union", "translate(", "1", "0.5", "-", "x", "param p = 1 in 0 .. 2;"]
    examples = sorted((work / "examples").glob("*.sdf"))
    worst = 0.0
    answered = 0
    for n in range(4):
        path = examples[(n * 7) % len(examples)]
        uri = lsp.open(path)
        for k in range(250):
            start, end, new = random_edit(rng, lsp.docs[uri][1], pieces)
            lsp.edit(uri, start, end, new)
            pos = lsp.position(uri, rng.randrange(len(lsp.docs[uri][1]) + 1))
            t0 = time.perf_counter()
            if k % 4 == 0:
                await lsp.hover(uri, pos)
            elif k % 4 == 1:
                await lsp.completion(uri, pos)
            elif k % 4 == 2:
                await lsp.definition(uri, pos)
            else:
                await lsp.symbols(uri)
            worst = max(worst, time.perf_counter() - t0)
            answered += 1
        await lsp.diagnostics(uri)  # the last text is checked
        lsp.close(uri)
    assert answered == 1000
    assert not lsp.errors_logged(), lsp.errors_logged()[0]
    print(f"worst answer {worst * 1000:.0f} ms")


@pytest.mark.asyncio(loop_scope="function")
async def test_the_recorded_transcript_is_what_the_server_says_now():
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_lsp_transcript",
                                                  ROOT / "docs" / "make_lsp_transcript.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    recorded = (ROOT / "docs" / "lsp-transcript.md").read_text(encoding="utf-8")
    assert await mod.record() == recorded, "run python docs/make_lsp_transcript.py"


async def test_a_rename_waits_for_the_syntax_errors_where_the_name_is_seen(lsp, work):
    path = work / "broken_rename.sdf"
    path.write_text("let w = 1;\nsphere(w + );\nbox(w);\n")  # `sphere(w + )` is blanked
    uri = lsp.open(path)
    with pytest.raises(Exception, match="syntax error"):
        await lsp.rename(uri, lsp.at(uri, "w"), "width")
    lsp.replace(uri, "let w = 1;\nsphere(w);\nbox(w);\n")
    edit = await lsp.rename(uri, lsp.at(uri, "w"), "width")
    assert apply_edits(lsp.docs[uri][1], edit.changes[uri]).count("width") == 3
    lsp.close(uri)


async def test_a_word_in_a_comment_or_a_string_has_no_hover(lsp, work):
    path = work / "words.sdf"
    path.write_text('// a sphere here\nimport "sphere.sdf";\nsphere(1);\n')
    uri = lsp.open(path)
    assert await lsp.hover(uri, lsp.at(uri, "sphere", delta=1)) is None
    assert await lsp.hover(uri, lsp.at(uri, "sphere", nth=1, delta=1)) is None
    assert "sphere(r = 1)" in text_of(await lsp.hover(uri, lsp.at(uri, "sphere", nth=2, delta=1)))
    lsp.close(uri)
