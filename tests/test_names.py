"""The language server's source analysis (sdflang/lsp/names.py): definitions and uses resolved by
the elaborator's scoping rules, tolerant parsing of half-typed text, imports across files, and
renames; a Hypothesis property compares the index with the names the elaborator looks up."""
from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sdflang
from sdflang import elaborate
from sdflang.diagnostics import SdfError, Source
from sdflang.lsp import names
from sdflang.lsp.names import Definition, Reference, Workspace, parse_tolerant
from sdflang.syntax import ast, parser
from sdflang.syntax.printer import to_text

try:
    from .fuzzing import Mutator
    from .test_fuzz import bounded_programs
    from .test_printer import STMT
except ImportError:  # tests/ is not a package
    from fuzzing import Mutator
    from test_fuzz import bounded_programs
    from test_printer import STMT

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.sdf")) + sorted((ROOT / "examples/lib").glob("*.sdf"))
GEN = settings(deadline=None, database=None,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                      HealthCheck.data_too_large])


def index_of(text: str, path: Path | None = None) -> names.Index:
    source = Source(str(path) if path else "<test>", text)
    prog, _ = parse_tolerant(source)
    return names.index(prog, source, path)


def _parse_errors(source: Source) -> list:
    """What parser.parse reports."""
    try:
        parser.parse(source)
    except SdfError as e:
        return e.diagnostics
    return []


def check_spans(prog: ast.Program, source: Source) -> None:
    """Every statement's span lies in `source` and begins where its text does."""
    text = source.text
    for st in prog.stmts:
        assert st.span.source is source and 0 <= st.span.start < st.span.end <= len(text)
        assert st.span.line == text.count("\n", 0, st.span.start) + 1


def uses(ix: names.Index, name: str) -> list[Reference]:
    return [r for r in ix.references if r.name == name]


def defined_at(text: str, snippet: str, name: str) -> int:
    """The offset of `name` in the first occurrence of `snippet`."""
    return text.index(snippet) + snippet.index(name)


def target(r: Reference):
    """What a use refers to, compactly: (kind, offset of the definition's name), the
    built-in's name, or None."""
    if r.definition is None:
        return r.builtin
    return r.definition.kind, r.definition.span.start


# ------------------------------------------------------------------------ definitions, uses
def test_lets_shadowed_in_nested_blocks():
    text = ("let r = 1;\nsphere(r);\nunion {\n  sphere(r);\n  let r = 2;\n  sphere(r);\n"
            "  intersection { sphere(r); let r = 3; }\n}\nsphere(r);\nlet q = q;\n")
    ix = index_of(text)
    top, inner = defined_at(text, "let r = 1", "r"), defined_at(text, "let r = 2", "r")
    assert [target(r) for r in uses(ix, "r")] == [
        ("let", top), ("let", top), ("let", inner), ("let", inner), ("let", top)]
    assert [target(r) for r in uses(ix, "q")] == [None]  # its own value comes before it
    assert all(target(r) == "sphere" for r in uses(ix, "sphere"))
    by_name = {(d.name, d.span.start): d for d in ix.definitions}
    assert [text[d.span.start:d.span.end] for d in ix.definitions] == ["r", "r", "r", "q"]
    # the outer r is seen after its statement, except where the inner one shadows it
    outer = by_name["r", top]
    assert outer.scope == ((text.index("\nsphere(r)"), text.index("let r = 2") + 10),
                           (text.index("\n}") + 2, len(text)))
    assert outer.top_level and not by_name["r", inner].top_level


def test_def_parameters_shadow_lets_and_defaults_see_the_parameters_before():
    text = ("let r = 1;\nlet b = 3;\ndef ring(n, r = n * 2, k = r) = n + r + k;\n"
            "def f(a = b, b = 1) = a + b;\nring(1);\n")
    ix = index_of(text)
    n, r, k = (defined_at(text, snippet, x) for snippet, x in (("(n,", "n"), (" r = n", "r"),
                                                               ("k = r)", "k")))
    assert [target(x) for x in uses(ix, "n")] == [("argument", n)] * 2
    assert [target(x) for x in uses(ix, "r")] == [("argument", r)] * 2
    assert [target(x) for x in uses(ix, "k")] == [("argument", k)]
    # a default sees the parameters before it, not those after: `b` is the top-level let there
    b_let, b_param = defined_at(text, "let b", "b"), defined_at(text, "b = 1", "b")
    assert [target(x) for x in uses(ix, "b")] == [("let", b_let), ("argument", b_param)]
    ring = next(d for d in ix.definitions if d.name == "ring")
    assert [p.detail for p in ring.parameters] == ["n", "r = n * 2", "k = r"]
    assert ring.detail == "def ring(n, r = n * 2, k = r)"
    assert {p.container for p in ring.parameters} == {"ring"}


def test_a_def_blocks_lets_share_its_parameters_scope():
    text = "def f(r) {\n  let r = 2;\n  let s = r;\n  sphere(s);\n}\nf(1);\n"
    ix = index_of(text)
    second = next(d for d in ix.definitions if d.kind == "let" and d.name == "r")
    assert second.redefinition and second.scope == ()  # the elaborator's E011; the first stays
    assert [target(x) for x in uses(ix, "r")] == [("argument", defined_at(text, "f(r)", "r"))]


def test_recursion_and_names_defined_after_a_def():
    text = ("def even(n) = n == 0 ? true : odd(n - 1);\n"
            "def odd(n) = n == 0 ? false : even(n - 1);\n"
            "def size() = unit * 2;\nlet unit = 0.5;\nsphere(size());\n")
    ix = index_of(text)
    assert [target(x) for x in uses(ix, "odd")] == [("def", defined_at(text, "def odd", "odd"))]
    assert [target(x) for x in uses(ix, "even")] == [("def", defined_at(text, "def even",
                                                                        "even"))]
    # a def's body runs when it is called: it sees the names of its scope defined after it
    assert [target(x) for x in uses(ix, "unit")] == [("let", defined_at(text, "let unit",
                                                                        "unit"))]
    unit = next(d for d in ix.definitions if d.name == "unit")
    bodies = [(d.span.end, d.node.span.end) for d in ix.definitions if d.kind == "def"]
    assert unit.scope == (*bodies, (text.index("\nsphere"), len(text)))
    # examples/recursion.sdf: `tree` calls itself, `fib` twice
    path = ROOT / "examples" / "recursion.sdf"
    rec = index_of(path.read_text(encoding="utf-8"), path)
    for name in ("tree", "fib"):
        (d,) = [d for d in rec.definitions if d.name == name]
        inside = [r for r in uses(rec, name) if d.node.span.start < r.span.start < d.node.span.end]
        assert inside and all(r.definition is d for r in uses(rec, name))
    assert all(r.definition is not None or r.builtin for r in rec.references)


def test_for_loops_and_list_generators():
    text = ("let n = 3;\nfor i in range(n) { let y = i; sphere(y); }\n"
            "for (p in [for j in range(n) (j, 0, 0)]) translate(p) sphere(1);\n"
            "let pts = [for i in range(3) for j in range(i) if (j > 0) (i, j)];\n"
            "for i in range(2) { let i = 5; sphere(i); }\nsphere(i + j);\n")
    ix = index_of(text)
    loops = [d for d in ix.definitions if d.kind == "loop"]
    assert [(d.name, d.detail) for d in loops] == [
        ("i", "for i in range(n)"), ("p", "for p in [for j in range(n) (j, 0, 0)]"),
        ("j", "for j in range(n)"), ("i", "for i in range(3)"), ("j", "for j in range(i)"),
        ("i", "for i in range(2)")]
    assert all(isinstance(d.node, (ast.For, ast.ListFor)) for d in loops)
    i1, _, j1, i2, j2, i3 = (d.span.start for d in loops)
    assert [target(x) for x in uses(ix, "n")] == [("let", 4)] * 2
    assert [target(x) for x in uses(ix, "i")] == [
        ("loop", i1), ("loop", i2), ("loop", i2),  # `range(i)` is in the outer generator
        ("let", defined_at(text, "let i = 5", "i")), None]  # a body may shadow its variable
    assert [target(x) for x in uses(ix, "j")] == [("loop", j1), ("loop", j2), ("loop", j2), None]
    assert [target(x) for x in uses(ix, "y")] == [("let", defined_at(text, "let y", "y"))]
    assert not any(d.redefinition for d in ix.definitions)
    assert [target(x) for x in uses(ix, "range")] == ["range"] * 5
    assert i3 > i2


def test_named_arguments_and_members_are_not_uses_of_variables():
    text = ("let r = 1;\nlet v = (1, 2, 3);\nsphere(r = v.x);\n"
            "def part(size = 1) = box(size);\npart(size = v.y);\nlet size = 2;\n")
    ix = index_of(text)
    assert [r.name for r in ix.references] == ["sphere", "v", "box", "size", "part", "v"]
    assert target(uses(ix, "size")[0])[0] == "argument"
    r_let = next(d for d in ix.definitions if d.name == "r")
    assert ix.references_to(r_let) == []
    # the name of a named argument of a call of a def refers to the def's parameter
    (named,) = ix.named_arguments
    param = next(d for d in ix.definitions if d.kind == "argument")
    assert named.definition is param and isinstance(named.node, ast.Arg)
    assert text[named.span.start:named.span.end] == "size"
    assert ix.references_to(param) == [uses(ix, "size")[0], named]


def test_an_enum_parameters_bare_words_are_not_uses():
    text = ("let soft = 1;\nrender(shadows = soft);\nsmooth_union(0.3, kernel = cubic) { "
            "sphere(soft); }\ndef mark(shadows) = shadows;\nsphere(mark(shadows = soft));\n")
    ix = index_of(text)
    assert [r.span.start for r in uses(ix, "soft")] == [text.index("sphere(soft)") + 7,
                                                        text.rindex("soft")]
    assert uses(ix, "cubic") == []


def test_built_ins_settings_and_unknown_names():
    text = ("camera(eye = (0, 0, 5));\nsphere(pi * deg);\nlet xs = range(3);\n"
            "let m = len(xs) + round(1.5);\nround(0.1) box(1);\nzzz;\n"
            "let box = 2;\nsphere(box);\n")
    ix = index_of(text)
    got = {r.name: target(r) for r in ix.references}
    assert got["camera"] == "camera" and got["pi"] == "pi" and got["deg"] == "deg"
    assert got["range"] == "range" and got["len"] == "len" and got["round"] == "round"
    assert got["zzz"] is None
    assert [target(r) for r in uses(ix, "box")] == ["box", ("let", defined_at(text, "let box",
                                                                              "box"))]


def test_at_finds_the_name_under_the_cursor():
    text = "let radius = 1;\nsphere(radius);\n"
    ix = index_of(text)
    d = ix.at(text.index("radius"))
    assert isinstance(d, Definition) and d.name == "radius"
    use = text.index("(radius") + 1
    for offset in (use, use + 3, use + 6):  # its start, inside, just after
        r = ix.at(offset)
        assert isinstance(r, Reference) and r.definition is d
    assert ix.at(text.index("=")) is None and ix.at(0) is None
    assert ix.at(len(text)) is None


def test_visible_at_offers_what_a_name_written_there_may_refer_to():
    text = ("let a = 1;\nlet r = 2;\ndef f(r, k = 1) {\n  let b = k;\n  sphere(b);\n  "
            "let late = 1;\n}\nlet after = 3;\nunion { let u = 1; }\n")
    ix = index_of(text)
    inside = text.index("sphere(b)")
    visible = [(d.name, d.kind) for d in ix.visible_at(inside)]
    # innermost first; a def's body sees its whole scope, later names too; the outer r is
    # shadowed by the parameter; `late` comes after this statement in the same scope
    assert visible == [("r", "argument"), ("k", "argument"), ("b", "let"), ("a", "let"),
                       ("f", "def"), ("after", "let")]
    assert [d.name for d in ix.visible_at(text.index("let r"))] == ["a"]
    assert [d.name for d in ix.visible_at(len(text))] == ["a", "r", "f", "after"]
    block = text.index("let u") + len("let u = 1;")
    assert [d.name for d in ix.visible_at(block)] == ["u", "a", "r", "f", "after"]


def test_visible_at_the_cursor_of_an_unclosed_block_being_typed():
    text = "let a = 1;\ndef f(x) {\n  let k = x;\n  tr"
    ix = index_of(text)
    assert [d.name for d in ix.visible_at(len(text))] == ["x", "k", "a", "f"]
    text = "for i in range(3) {\n  let y = i;\n  translate(y, "
    assert [d.name for d in index_of(text).visible_at(len(text))] == ["y", "i"]


def test_details_and_containers():
    long = " + ".join(f"value_{i}" for i in range(20))
    text = (f"param t = 0 in 0 .. 1;\nlet s = union {{\n  sphere(1);\n}};\nlet big = {long};\n"
            "def ring(n) { let k = n; }\n")
    ix = index_of(text)
    details = {d.name: d.detail for d in ix.definitions}
    assert details["t"] == "param t = 0 in 0 .. 1"
    assert details["s"] == "let s = union { sphere(1); }"
    assert details["big"].startswith("let big = value_0 + value_1") and details["big"].endswith("…")
    assert len(details["big"]) <= len("let big = ") + names.DETAIL_WIDTH
    assert {d.name: d.container for d in ix.definitions} == {"t": None, "s": None, "big": None,
                                                            "ring": None, "n": "ring", "k": "ring"}


def test_the_outline():
    text = ('import "missing.sdf";\nlet a = 1;\nparam p = 2;\ndef f(x, y = 1) {\n  let k = x;\n'
            '  union { let inner = 1; }\n}\nfor i in range(3) {\n  let y = i;\n}\n'
            'if a > 0 { let z = 1; }\nlet s = union { let w = 1; sphere(w); };\n')
    ix = index_of(text)

    def tree(symbols):
        return [(s.kind, s.name, tree(s.children)) for s in symbols]
    assert tree(ix.symbols()) == [
        ("import", "missing.sdf", []), ("let", "a", []), ("param", "p", []),
        ("def", "f", [("argument", "x", []), ("argument", "y", []), ("let", "k", []),
                      ("let", "inner", [])]),
        ("loop", "for i in range(3)", [("let", "y", [])]),
        ("let", "z", []), ("let", "s", [("let", "w", [])])]
    f = ix.symbols()[3]
    assert text[f.span.start:f.span.end].startswith("def f(") and text[f.span.end - 1] == "}"
    assert text[f.selection.start:f.selection.end] == "f"
    imp = ix.symbols()[0]
    assert text[imp.selection.start:imp.selection.end] == '"missing.sdf"'


# ------------------------------------------------------------------------------------ imports
def write(tmp_path: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text, encoding="utf-8")


THREE = {
    "lib/c.sdf": "let base = 1;\ndef part(s = base) = sphere(s);\n",
    "lib/b.sdf": 'import "c.sdf";\nlet mid = base + 1;\n',
    "a.sdf": 'import "lib/b.sdf";\npart(mid);\nsphere(base);\n',
}


def test_imports_bring_the_names_of_the_imported_file_and_its_imports(tmp_path):
    write(tmp_path, THREE)
    a = tmp_path / "a.sdf"
    text = a.read_text()
    ix = index_of(text, a)
    (imp,) = ix.imports
    assert imp.path == (tmp_path / "lib/b.sdf").resolve() and imp.index is not None
    assert text[imp.span.start:imp.span.end] == '"lib/b.sdf"'
    assert sorted(d.name for d in imp.names) == ["base", "mid", "part"]  # c's names through b
    assert all(d.kind == "import" and d.imported == imp.path for d in imp.names)
    c = (tmp_path / "lib/c.sdf").resolve()
    for name, file in (("part", c), ("mid", imp.path), ("base", c)):
        (r,) = uses(ix, name)
        assert r.definition.kind == "import" and r.definition.detail == 'import "lib/b.sdf"'
        origin = r.definition.origin
        assert origin.file == file and origin.kind in ("let", "def") and origin.name == name
        assert origin.span.source.text[origin.span.start:origin.span.end] == name
    # the chain: a's import of `base` -> b's import of it -> c's let
    (r,) = uses(ix, "base")
    assert r.definition.target.kind == "import" and r.definition.target.target.kind == "let"
    assert ix.at(text.index('"lib')) is None  # an import's path is no name


def test_workspace_definition_and_references_across_files(tmp_path):
    write(tmp_path, THREE)
    ws = Workspace(names.read_file)
    a, b, c = (tmp_path / p for p in ("a.sdf", "lib/b.sdf", "lib/c.sdf"))
    text = a.read_text()
    part = ws.definition(a, text.index("part"))
    assert part.kind == "def" and part.file == c.resolve() and part.name == "part"
    base = ws.definition(a, text.index("base"))
    refs = ws.references(base, [a, b, c])
    assert [(Path(r.span.source.name).name, r.span.source.text[r.span.start:r.span.end])
            for r in refs] == [("c.sdf", "base"), ("a.sdf", "base"), ("b.sdf", "base")]
    # a local name is only looked for in its own file
    s = ws.index(c).definitions[2]
    assert s.kind == "argument" and [r.span.start for r in ws.references(s, [a, b, c])] == [
        c.read_text().index("sphere(s)") + 7]
    assert ws.definition(a, text.index("sphere")) is None  # a built-in


def test_an_editors_text_is_read_instead_of_the_file(tmp_path):
    write(tmp_path, THREE)
    c = (tmp_path / "lib/c.sdf").resolve()
    texts = {c: "let base = 1;\nlet extra = 2;\ndef part(s = base) = sphere(s);\n"}
    ws = Workspace(lambda p: texts.get(p) or names.read_file(p))
    ix = ws.index(tmp_path / "a.sdf")
    assert sorted(d.name for d in ix.imports[0].names) == ["base", "extra", "mid", "part"]


def test_import_cycles_missing_files_and_imports_in_blocks(tmp_path):
    write(tmp_path, {"x.sdf": 'import "y.sdf";\nlet from_x = from_y;\n',
                     "y.sdf": 'import "x.sdf";\nlet from_y = 1;\nsphere(from_x);\n',
                     "z.sdf": 'import "nope.sdf";\nunion { import "y.sdf"; sphere(from_y); }\n'})
    x = index_of((tmp_path / "x.sdf").read_text(), tmp_path / "x.sdf")
    assert [target(r)[0] for r in uses(x, "from_y")] == ["import"]
    (inner,) = x.imports[0].index.imports  # y's import of x closes the cycle: it brings nothing
    assert inner.index is None and inner.names == ()
    y = index_of((tmp_path / "y.sdf").read_text(), tmp_path / "y.sdf")
    assert [target(r)[0] for r in uses(y, "from_x")] == ["import"]
    z = index_of((tmp_path / "z.sdf").read_text(), tmp_path / "z.sdf")
    assert [(i.index, i.names) for i in z.imports] == [(None, ()), (None, ())]
    assert [target(r) for r in uses(z, "from_y")] == [None]


def test_one_definition_imported_twice_is_no_redefinition(tmp_path):
    write(tmp_path, {"c.sdf": "let shared = 1;\n", "a.sdf": 'import "c.sdf";\nlet one = 1;\n',
                     "b.sdf": 'import "c.sdf";\nlet one = 2;\nlet two = 2;\n',
                     "main.sdf": 'import "a.sdf";\nimport "b.sdf";\nsphere(shared + one + two);\n'})
    ix = index_of((tmp_path / "main.sdf").read_text(), tmp_path / "main.sdf")
    redefined = sorted(d.name for d in ix.definitions if d.redefinition)
    # `one` is defined by both a and b: an error, and b's import stops there (no `two`)
    assert redefined == ["one"]
    assert [d.name for d in ix.imports[1].names] == ["shared"]
    assert [target(r) for r in uses(ix, "two")] == [None]
    (shared,) = uses(ix, "shared")
    assert shared.definition.origin.file == (tmp_path / "c.sdf").resolve()


# ------------------------------------------------------------------------------------- rename
def apply(edits: dict, texts: dict) -> dict:
    out = dict(texts)
    for doc, changes in edits.items():
        text = out[doc]
        for span, new in sorted(changes, key=lambda e: -e[0].start):
            text = text[:span.start] + new + text[span.end:]
        out[doc] = text
    return out


def structure(ix: names.Index) -> list:
    """The uses of an index in order, each with the name and kind of what it refers to and the
    number of the definition among those of its file (renaming keeps all of that but names)."""
    order = {d.key: k for k, d in enumerate(ix.definitions)}
    out = []
    for r in (*ix.references, *ix.named_arguments):
        d = r.definition
        out.append(r.builtin if d is None else (d.kind, order.get(d.key)))
    return out


def rename_in_text(text: str, offset: int, new: str):
    ws = Workspace(lambda p: None)
    ix = index_of(text)
    return ws.rename(ix.at(offset), new, []), ix


def test_rename_refuses_bad_names_built_ins_and_clashes():
    text = ("let r = 1;\nlet k = 2;\ndef f(x) { let y = x; sphere(y + r); }\n"
            "union { let inner = 1; sphere(r + inner); }\nsphere(r);\n")
    r = text.index("r")
    for new, why in (("1x", "is not a name"), ("let", "keyword"), ("sphere", "built-in"),
                     ("k", "already defined"), ("f", "already defined")):
        got, _ = rename_in_text(text, r, new)
        assert isinstance(got, str) and why in got, (new, got)
    got, _ = rename_in_text(text, text.index("sphere"), "ball")
    assert got == "`sphere` is a built-in: it cannot be renamed"
    got, _ = rename_in_text(text, text.index("(x)") + 1, "y")  # a def's block shares its scope
    assert "already defined" in got
    # `inner` renamed to `r` would capture the use of the outer r beside it
    got, _ = rename_in_text(text, text.index("inner"), "r")
    assert "would change what the name at line 4" in got
    got, _ = rename_in_text("sphere(zzz);", 8, "a")
    assert got == "`zzz` is not defined: it cannot be renamed"


def test_rename_edits_keep_what_every_name_refers_to():
    text = ("let r = 1;\ndef ring(n, size = r) {\n  for i in range(n) { translate(i, 0, 0) "
            "sphere(size); }\n}\nring(3, size = 2);\nring(n = 2);\nlet xs = [for i in range(3) "
            "i * r];\n")
    for snippet, name, new in (("let r", "r", "radius"), ("size =", "size", "s"),
                               ("ring", "ring", "hoop"), ("(n,", "n", "count"),
                               ("[for i", "i", "k"), ("(i,", "i", "k")):
        edits, ix = rename_in_text(text, defined_at(text, snippet, name), new)
        assert isinstance(edits, dict), edits
        (changes,) = edits.values()
        assert all(text[sp.start:sp.end] == name for sp, _ in changes)
        renamed = apply(edits, {"<test>": text})["<test>"]
        again = index_of(renamed)
        assert structure(again) == structure(ix)
        assert parser.parse(Source("<r>", renamed)) is not None
    # renaming a parameter renames the named arguments that name it
    edits, _ = rename_in_text(text, text.index("size"), "s")
    assert "ring(3, s = 2)" in apply(edits, {"<test>": text})["<test>"]


def test_rename_across_files(tmp_path):
    write(tmp_path, THREE)
    paths = [tmp_path / p for p in THREE]
    ws = Workspace(names.read_file)
    a = tmp_path / "a.sdf"
    use = next(r for r in ws.index(a).references if r.name == "base")
    edits = ws.rename(use, "ground", paths)  # from a use of the name where it is imported
    texts = {p.resolve(): p.read_text() for p in paths}
    assert sorted(p.name for p in edits) == ["a.sdf", "b.sdf", "c.sdf"]
    after = apply(edits, texts)
    assert after[(tmp_path / "lib/c.sdf").resolve()].startswith("let ground = 1;\ndef part(s = "
                                                                "ground)")
    assert "ground + 1" in after[(tmp_path / "lib/b.sdf").resolve()]
    ws2 = Workspace(lambda p: after.get(p))
    for p in paths:
        assert structure(ws2.index(p)) == structure(ws.index(p))
    # renaming a parameter of an imported def renames the named arguments that name it
    write(tmp_path, {"a.sdf": THREE["a.sdf"] + "part(s = 2);\n"})
    s = ws.index(tmp_path / "lib/c.sdf").definitions[2]
    edits = ws.rename(s, "size", paths)
    after = apply(edits, {p.resolve(): p.read_text() for p in paths})
    assert "part(size = 2)" in after[a.resolve()] and "sphere(size)" in after[
        (tmp_path / "lib/c.sdf").resolve()]
    # a clash in an importing file is found there
    write(tmp_path, {"a.sdf": THREE["a.sdf"] + "let ground = 0;\n"})
    got = ws.rename(use, "ground", paths)
    assert isinstance(got, str) and "already defined" in got and "a.sdf" in got
    # a definition from an index of an older text
    write(tmp_path, {"lib/c.sdf": "\n\n" + THREE["lib/c.sdf"]})
    got = ws.rename(use, "level", paths)
    assert isinstance(got, str) and "no longer defined" in got


# ------------------------------------------------------------------------- tolerant parsing
def test_a_half_typed_statement_leaves_the_others_defined():
    text = ("let a = 1;\nlet b = \nlet c = a + 1;\ndef f(x) {\n  let k = x;\n  sph\n}\n"
            "for i in range(c) { translate(i, 0, 0) sphere(1, ; }\nsphere(c);\n")
    source = Source("<t>", text)
    prog, diagnostics = parse_tolerant(source)
    assert [d.message for d in diagnostics] == [d.message for d in _parse_errors(source)]
    ix = names.index(prog, source)
    assert [(d.name, d.kind) for d in ix.definitions] == [
        ("a", "let"), ("c", "let"), ("f", "def"), ("x", "argument"), ("k", "let"), ("i", "loop")]
    for d in ix.definitions:
        assert text[d.span.start:d.span.end] == d.name
        assert d.span.line == text.count("\n", 0, d.span.start) + 1
    assert [target(r)[0] for r in uses(ix, "a") + uses(ix, "c")] == ["let"] * 3


@pytest.mark.parametrize("text", [
    "", "   \n", "let", "let a", "let a =", "let a = 1", "def f(", "def f(a, b = ) = 1;",
    "sphere(1));\nbox(1);", "}\nlet a = 1;", "union { sphere(1); ",
    'import "x.sdf"', "let a = \"abc;\nlet b = 1;", "sphere(1); /* open\nlet x = 1;",
    "\ufefflet a = 1;", "let a = 1;\0let b = 2;", "let a = 1;\x0b", "let \u2028 a = 1;",
    "if c { a; } else b;\nlet q = 1;", "let s = union { a; } oops;\nlet w = 2;",
    "for i in range(3) sphere(1); )", "[" * 300, "(" * 257 + ")" * 257 + ";", "{" * 300,
    "union { " * 300 + "sphere(1);" + "}" * 300, "let x = " + "-" * 100000 + "1;",
    "let x = 1" + " + 1" * 30000 + ";", "if a {} " + "else if a {} " * 3000 + "\nlet ok = 1;",
    "for i in range(3) " * 2000 + "sphere(i);\nlet ok = 1;",
    "let a = 1;\n" + "let = ;\n" * 40 + "let z = 2;",
])
def test_any_text_parses_and_indexes(text):
    source = Source("<t>", text)
    prog, diagnostics = parse_tolerant(source)
    assert [d.render() for d in diagnostics] == [d.render() for d in _parse_errors(source)]
    check_spans(prog, source)
    ix = names.index(prog, source)
    ix.symbols()
    ix.visible_at(len(text))
    for d in ix.definitions:
        d.detail, d.scope


def test_a_text_past_the_token_limit_gives_an_empty_program():
    source = Source("<big>", "x;" * 250_001)
    t = time.perf_counter()
    prog, diagnostics = parse_tolerant(source)
    assert prog.stmts == () and "tokens" in diagnostics[0].message
    assert time.perf_counter() - t < 5


def blanked(text: str) -> str:
    return "\n".join(" " * len(line) for line in text.split("\n"))


def _blocks(st) -> list[tuple]:
    """The statement lists within a statement."""
    if isinstance(st, ast.Def):
        return [st.block] if st.block else []
    if isinstance(st, ast.For):
        return [st.body]
    if isinstance(st, ast.If):
        return [st.then] + ([st.other] if st.other else [])
    value = st.expr if isinstance(st, ast.ExprStmt) else getattr(st, "value", None)
    return [value.body] if isinstance(value, ast.BlockApp) and value.body else []


def truncations(text: str, stmts: tuple, first: int = 0):
    """(text, cut) for every offset `cut` from `first` to the end of the last of `stmts` and
    within the statements in their blocks: `text` with the statements before the cut's own
    statement in its block blanked, at each level — the parser is in the same state at the
    start of a statement whatever statements precede it in its block, so that each cut parses
    only the heads of the blocks it is in and its own statement."""
    for k, st in enumerate(stmts):
        begin = first if k == 0 else stmts[k - 1].span.end
        base = text[:first] + blanked(text[first:begin]) + text[begin:]
        blocks = _blocks(st)
        inner = {c for block in blocks
                 for c in range(block[0].span.start + 1, block[-1].span.end + 1)}
        yield from ((base, c) for c in range(begin + 1, st.span.end + 1) if c not in inner)
        for block in blocks:
            yield from truncations(base, block, block[0].span.start)


TRIVIA = re.compile(r"(?:[ \t\f\r\n]++|//[^\n]*+|/\*[^*]*+\*++(?:[^/*][^*]*+\*++)*+/)++")


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_truncation_of_the_examples(path):
    """Each example cut at every offset (`truncations`) — but deep in a run of spaces and
    comments, where a cut reads as one a few characters in (the same spaces, a comment begun
    at the same place), only its first three and last two — and the whole file cut every
    61st offset (its imports read): parse_tolerant and index never raise, and the statements
    complete before the cut are kept."""
    text = path.read_text(encoding="utf-8")
    full = parser.parse(Source(path.name, text))
    end = full.stmts[-1].span.end
    alike = {c for m in TRIVIA.finditer(text) for c in range(m.start() + 4, m.end() - 1)}
    cuts = [(blanked(text[:end]) + text[end:], cut) for cut in range(end + 1, len(text) + 1)]
    cuts = [(w, c) for w, c in [*truncations(text, full.stmts), *cuts] if c not in alike]
    assert {c for _, c in cuts} | alike == set(range(1, len(text) + 1))
    cuts += [(text, cut) for cut in range(0, len(text), 61)]
    for whole, cut in cuts:
        source = Source(path.name, whole[:cut])
        prog, _ = parse_tolerant(source)
        check_spans(prog, source)
        ix = names.index(prog, source, path if whole is text else None)  # (imports read)
        for d in ix.definitions:
            assert source.text[d.span.start:d.span.end] == (
                d.name if d.kind != "import" else f'"{d.node.path}"')
        if whole is text:
            complete = [st for st in full.stmts if st.span.end <= cut]
            assert prog.stmts[:len(complete)] == tuple(complete)


def test_the_parsers_diagnostics_on_broken_examples():
    """Deleting a token of an example here and there: the diagnostics are parser.parse's."""
    for path in EXAMPLES[:8]:
        text = path.read_text(encoding="utf-8")
        for k in range(7, len(text), 97):
            broken = text[:k] + text[k + 3:]
            source = Source(path.name, broken)
            prog, diagnostics = parse_tolerant(source)
            assert [d.render() for d in diagnostics] == [d.render() for d in
                                                          _parse_errors(source)]


def test_mutants_of_the_fuzzers_corpus():
    """tests/fuzzing.py's mutants (a fixed seed): parse_tolerant keeps the parser's diagnostics,
    and the index and its questions never raise."""
    mutator = Mutator("names")
    for i in range(400):
        what, data = mutator.make(i)
        text = data.decode("utf-8", "replace")
        source = Source("<mutant>", text)
        prog, diagnostics = parse_tolerant(source)
        assert [d.render() for d in diagnostics] == [d.render() for d in _parse_errors(source)], \
            what
        check_spans(prog, source)
        ix = names.index(prog, source)
        for offset in range(0, len(text) + 1, max(1, len(text) // 8)):
            ix.at(offset)
            ix.visible_at(offset)
        ix.symbols()


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_the_examples_index_completely_and_quickly(path):
    text = path.read_text(encoding="utf-8")
    t = time.perf_counter()
    source = Source(str(path), text)
    prog, diagnostics = parse_tolerant(source)
    ix = names.index(prog, source, path)
    elapsed = time.perf_counter() - t
    assert diagnostics == [] and prog == parser.parse(source)
    assert all(r.definition is not None or r.builtin for r in ix.references), [
        r.name for r in ix.references if r.definition is None and not r.builtin]
    assert elapsed < 0.25  # a few ms; the bound leaves room for a loaded machine


def test_a_100_kb_file_parses_and_indexes_quickly():
    parts, k = [], 0
    while sum(map(len, parts)) < 100_000:
        parts += [f"let v{k}_{i} = {i} * 0.5;\ndef f{k}_{i}(a, b = v{k}_{i}) {{\n"
                  f"  for j in range(3) {{ translate(j, a, b) sphere(v{k}_{i}); }}\n}}\n"
                  for i in range(50)]
        k += 1
    text = "".join(parts)
    for variant in (text, text[:50_000] + "\nlet = ;\n" + text[50_000:]):
        t = time.perf_counter()
        source = Source("<big>", variant)
        prog, _ = parse_tolerant(source)
        ix = names.index(prog, source)
        assert len(ix.definitions) > 2000
        assert time.perf_counter() - t < 1.0  # some 0.15 s; the bound catches a quadratic cost


# --------------------------------------------------------------------------------- properties
def elaborated_lookups(scene) -> dict:
    """The definitions the elaborator finds for the Names it evaluates in `scene` (a text, or a
    file's path): (the name of the Name's source, its offset) -> the set of the offsets of the
    definitions' names (an import's: of the import statement; None: none, a built-in or an
    unknown name; "poisoned": a definition that failed)."""
    found: dict = {}
    handlers = elaborate._EXPR_HANDLERS
    name_handler, call_handler = handlers[ast.Name], handlers[ast.Call]

    def note(node, scope):
        s = scope
        while s is not None and node.id not in s.names:
            s = s.parent
        if s is None:
            where = None
        elif s.names[node.id] is elaborate._POISON:
            where = "poisoned"
        else:
            where = s.spans[node.id].start
        found.setdefault((node.span.source.name, node.span.start), set()).add(where)

    def on_name(self, e, scope, ctx):
        note(e, scope)
        return name_handler(self, e, scope, ctx)

    def on_call(self, e, scope, ctx):
        if isinstance(e.func, ast.Name):
            note(e.func, scope)
        return call_handler(self, e, scope, ctx)

    handlers[ast.Name], handlers[ast.Call] = on_name, on_call
    try:
        sdflang.load(scene)
    except SdfError:
        pass
    finally:
        handlers[ast.Name], handlers[ast.Call] = name_handler, call_handler
    return found


# programs made to elaborate far enough that their names are looked up: numbers named by lets,
# defs with parameters and defaults called with named arguments, loops, list generators,
# blocks and `if`s, over a few names (a def's among a variable's), so that uses, shadowing and
# redefinitions meet
VAR = st.sampled_from(["a", "b", "i"])
FUN = st.sampled_from(["f", "g", "a"])


def _call(f, args):
    return ast.Call(ast.Name(f), tuple(args))


def _range(k):
    return _call("range", [ast.Arg(None, ast.Number(float(k)))])


def _positional(items):
    return st.lists(items.map(lambda x: ast.Arg(None, x)), max_size=2)


LEAF = st.integers(0, 3).map(float).map(ast.Number)
NUM = st.recursive(LEAF | VAR.map(ast.Name), lambda inner: st.one_of(
    st.builds(ast.Binary, st.sampled_from("+-*"), inner, inner),
    st.builds(_call, FUN, _positional(inner)),
    st.builds(_call, FUN, st.lists(st.builds(ast.Arg, VAR, inner), max_size=1)),
    st.builds(lambda v, k, item: ast.Index(ast.ListLit((ast.ListFor(v, _range(k), item),)),
                                           ast.Number(0.0)), VAR, st.integers(1, 2), inner)),
    max_leaves=3)
DECLS = st.lists(st.builds(ast.Decl, VAR, st.none() | NUM), max_size=2).map(tuple)
SHAPE = st.one_of(
    NUM.map(lambda x: ast.Application((_call("translate", [ast.Arg(None, x)] + [
        ast.Arg(None, ast.Number(0.0))] * 2), _call("sphere", [ast.Arg(None, ast.Number(1.0))])))),
    st.builds(_call, FUN, _positional(NUM)))
BODY = st.deferred(lambda: st.lists(SCOPED, min_size=1, max_size=3).map(tuple))
SCOPED = st.deferred(lambda: st.one_of(
    st.builds(ast.Let, VAR, LEAF), st.builds(ast.Let, VAR, NUM),
    st.builds(ast.Def, FUN, DECLS, NUM, st.none()),
    st.builds(lambda f, ps, b: ast.Def(f, ps, None, b), FUN, DECLS, BODY),
    SHAPE.map(ast.ExprStmt), SHAPE.map(ast.ExprStmt),
    st.builds(lambda v, k, b: ast.For(v, _range(k), b), VAR, st.integers(0, 2), BODY),
    st.builds(lambda b: ast.ExprStmt(ast.BlockApp((ast.Name("union"),), b)), BODY),
    st.builds(lambda x, y, b, o: ast.If(ast.Binary("<", x, y), b, o), NUM, NUM, BODY,
              st.none() | BODY)))
CALLED = st.builds(lambda f, ps, body, args: [ast.Def(f, ps, body, None), ast.ExprStmt(
    ast.Application((_call("translate", [ast.Arg(None, _call(f, args))] + [
        ast.Arg(None, ast.Number(0.0))] * 2), _call("sphere", [ast.Arg(None, ast.Number(1.0))])))
)], FUN, st.lists(st.builds(ast.Decl, VAR, LEAF | NUM), max_size=2).map(tuple), NUM,
    st.lists(st.builds(ast.Arg, st.none() | VAR, LEAF), max_size=1))
SCOPED_PROGRAMS = st.builds(lambda lets, rest: lets + [s for part in rest for s in part],
                            st.lists(st.builds(ast.Let, VAR, LEAF), min_size=1, max_size=3),
                            st.lists(SCOPED.map(lambda s: [s]) | CALLED, max_size=6))
PROGRAMS = st.one_of(SCOPED_PROGRAMS, st.lists(STMT, max_size=5))


@settings(GEN, max_examples=500)
@given(PROGRAMS.map(tuple).map(ast.Program))
def test_the_index_resolves_names_as_the_elaborator_does(prog):
    """For a generated program (made to elaborate, or test_printer's), every Name the
    elaborator evaluates refers to the definition the index gives it (or, for both, to none: a
    built-in or an unknown name). Left aside: a use in a def's body of a name its scope defines
    later (the elaborator's lookup depends on when the def is called, the index takes the
    definition), a name whose definition failed, and a repeated parameter name (`def f(a, a)`,
    whose binding depends on the call)."""
    text = to_text(prog)
    ix = index_of(text)
    assert all(r.definition is not None or r.builtin is not None or r.name not in
               names._BUILTINS for r in ix.references)
    assert_resolved_alike(ix, elaborated_lookups(text))


def assert_resolved_alike(ix: names.Index, lookups: dict) -> int:
    """Each lookup the elaborator made in `ix`'s source found what the index gives (the cases
    left aside as above); returns how many were compared."""
    by_offset = {r.span.start: r for r in ix.references}
    repeated = {p.key for d in ix.definitions if d.kind == "def"
                for p in d.parameters if [q.name for q in d.parameters].count(p.name) > 1}
    compared = 0
    for (source, offset), wheres in lookups.items():
        if source != ix.source.name:
            continue
        r = by_offset[offset]
        d = r.definition
        if "poisoned" in wheres or (d is not None and (d.span.start > offset
                                                      or d.key in repeated)):
            continue
        got = None if d is None else (d.node.span.start if d.kind == "import" else d.span.start)
        assert wheres == {got}, (ix.source.text, r.name, offset, wheres, got)
        compared += 1
    return compared


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_the_examples_names_resolve_as_the_elaborator_resolves_them(path):
    ix = index_of(path.read_text(encoding="utf-8"), path)
    lookups = elaborated_lookups(path)
    assert assert_resolved_alike(ix, lookups) == len(
        [k for k in lookups if k[0] == ix.source.name]) > 0


@settings(GEN, max_examples=300)
@given(bounded_programs(), st.integers(min_value=0))
def test_generated_texts_and_their_truncations_parse_and_index(text, cut):
    for t in (text, text[: cut % (len(text) + 1)]):
        source = Source("<gen>", t)
        prog, diagnostics = parse_tolerant(source)
        assert [d.render() for d in diagnostics] == [d.render() for d in _parse_errors(source)]
        check_spans(prog, source)
        ix = names.index(prog, source)
        for r in ix.references:
            assert t[r.span.start:r.span.end] == r.name
        ix.symbols()
        ix.visible_at(cut % (len(t) + 1))
