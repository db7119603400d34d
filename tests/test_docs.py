"""docs/language.md stays in step with the spec table and the diagnostics.

- the generated reference section is what `python -m sdflang.docgen` makes of sdflang/spec.py;
- every built-in name of the spec table appears in the document;
- the error codes documented are exactly the codes of the classes in sdflang/diagnostics.py.
"""
from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

from sdflang import diagnostics as dg
from sdflang import docgen, spec

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "language.md"


@pytest.fixture(scope="module")
def doc() -> str:
    assert DOC.is_file(), "docs/language.md is missing"
    return DOC.read_text(encoding="utf-8")


def diagnostic_classes() -> dict[str, type]:
    """Every Diagnostic class of diagnostics.py (the base included), by class name."""
    return {name: cls for name, cls in vars(dg).items()
            if inspect.isclass(cls) and issubclass(cls, dg.Diagnostic)}


def code_table(doc: str) -> dict[str, str]:
    """The rows `| E0NN | `Class` | … |` (and `W0NN`) of the error-code table: code -> class name."""
    rows = re.findall(r"^\|\s*([EW]\d{3})\s*\|\s*`(\w+)`\s*\|", doc, flags=re.M)
    return dict(rows)


# --------------------------------------------------------------------------- generated section
def test_markers_present_once(doc):
    assert doc.count(docgen.BEGIN) == 1
    assert doc.count(docgen.END) == 1
    assert doc.index(docgen.BEGIN) < doc.index(docgen.END)


def test_generated_section_is_current(doc):
    assert docgen.current_section(doc) == docgen.reference_tables(), (
        "docs/language.md is not current with sdflang/spec.py; run `python -m sdflang.docgen`")


def test_splice_is_identity_on_current_doc(doc):
    assert docgen.splice(doc) == doc


def test_check_mode_exit_status(tmp_path, doc):
    current = tmp_path / "language.md"
    current.write_text(doc, encoding="utf-8")
    assert docgen.main(["--check", "--path", str(current)]) == 0
    stale = tmp_path / "stale.md"
    stale.write_text(docgen.splice(doc, "stale\n"), encoding="utf-8")
    assert docgen.main(["--check", "--path", str(stale)]) == 1
    assert stale.read_text(encoding="utf-8") == docgen.splice(doc, "stale\n"), "--check must not write"
    assert docgen.main(["--path", str(stale)]) == 0
    assert stale.read_text(encoding="utf-8") == doc


def test_every_check_is_described():
    tables = docgen.reference_tables()
    assert docgen.UNDOCUMENTED not in tables, (
        "a check function of spec.py has no words in sdflang/docgen.py (CHECK_WORDS / "
        "ENTRY_CHECK_WORDS)")


def test_every_type_is_described():
    for e in spec.ENTRIES:
        for form in e.forms:
            for p in form:
                assert p.type in docgen.TYPE_WORDS or spec.enum_words(p.type), (
                    f"type {p.type!r} of {e.name}.{p.name} has no words in docgen.TYPE_WORDS")


def _cells(row: str) -> list[str]:
    """The cells of a Markdown table row, splitting only at unescaped `|`."""
    inner = row.strip()[1:-1]
    return re.split(r"(?<!\\)\|", inner)


def test_tables_are_well_formed():
    lines = docgen.reference_tables().splitlines()
    i = 0
    tables = 0
    while i < len(lines):
        if lines[i].startswith("|"):
            header = _cells(lines[i])
            assert re.fullmatch(r"\|(---\|)+", lines[i + 1]), lines[i + 1]
            assert lines[i + 1].count("---") == len(header)
            i += 2
            while i < len(lines) and lines[i].startswith("|"):
                assert len(_cells(lines[i])) == len(header), f"bad row: {lines[i]}"
                assert "\n" not in lines[i]
                i += 1
            tables += 1
        else:
            i += 1
    kinds = {e.kind for e in spec.ENTRIES}
    assert tables >= len(kinds) + 2  # one per kind (modifiers split further), functions, constants


def test_overloads_shown_as_separate_lines():
    tables = docgen.reference_tables()
    assert "`translate(v)`<br>`translate(x = 0, y = 0, z = 0)`" in tables
    assert "`box(size = (1, 1, 1), round = 0)`" in tables


def test_check_words():
    assert docgen.check_words(spec.positive) == "> 0"
    assert docgen.check_words(spec.nonneg) == "≥ 0"
    assert docgen.check_words(spec.nonzero) == "not zero"
    assert docgen.check_words(spec.in_range(0, 180)) == "between 0 and 180"
    assert docgen.check_words(spec.count_at_least(3)) == "whole number ≥ 3"


def test_escape():
    assert docgen.escape("a|b") == "a\\|b"
    assert docgen.escape("a\nb") == "a<br>b"


# --------------------------------------------------------------------------- names
@pytest.mark.parametrize("name", spec.all_names())
def test_every_builtin_is_documented(doc, name):
    assert re.search(r"`" + re.escape(name) + r"\b", doc), f"`{name}` is not in docs/language.md"


# --------------------------------------------------------------------------- error codes
def test_documented_codes_exist(doc):
    actual = {cls.code for cls in diagnostic_classes().values()}
    mentioned = set(re.findall(r"\bE\d{3}\b", doc))
    unknown = mentioned - actual
    assert not unknown, f"docs/language.md mentions error codes that do not exist: {sorted(unknown)}"


def test_every_code_documented(doc):
    table = code_table(doc)
    missing = {f"{name} ({cls.code})" for name, cls in diagnostic_classes().items()
               if table.get(cls.code) != name}
    assert not missing, f"error classes missing from the code table of docs/language.md: {sorted(missing)}"


def test_code_table_matches_classes(doc):
    classes = diagnostic_classes()
    for code, name in code_table(doc).items():
        assert name in classes, f"the code table names a class `{name}` that does not exist"
        assert classes[name].code == code, f"`{name}` has code {classes[name].code}, not {code}"


# --------------------------------------------------------------------------- standing alone
# The repository stands alone: a reader has only it, so nothing in it names the documents the
# project was specified from; the benchmark alone may look for the yardstick beside the checkout.
OUTSIDE = [name + ".md" for name in ("LANGUAGE", "LANGUAGE-LIBRARY", "PERFORMANCE", "STYLE")]
MILESTONE = "mile" + "stone"  # (spelt apart, so that this file does not find itself)
STALE = ["next " + MILESTONE, "materials-and-light " + MILESTONE, "/work/" + "shared"]
SHARED = ".." + "/shared"
TEXT = {".py", ".md", ".cl", ".lark", ".sdf", ".toml", ".txt", ""}


def repo_files():
    for top in ("README.md", "pyproject.toml", "sdflang", "kernels", "grammar", "docs", "examples",
                "tests", "bench", "editors", ".ci"):
        path = ROOT / top
        for p in ([path] if path.is_file() else sorted(path.rglob("*"))):
            # (not the packages `npm install` puts in the VS Code extension's folder)
            if p.is_file() and p.suffix in TEXT and not {"__pycache__", "node_modules"} & set(p.parts):
                yield p


def test_no_file_cites_what_the_repository_does_not_hold():
    found = []
    for p in repo_files():
        text = p.read_text(encoding="utf-8", errors="replace")
        for word in OUTSIDE + STALE:
            if word in text:
                found.append(f"{p.relative_to(ROOT)}: {word}")
        if SHARED in text and p.parts[len(ROOT.parts)] != "bench":
            found.append(f"{p.relative_to(ROOT)}: {SHARED}")
    assert not found, "\n".join(found)
