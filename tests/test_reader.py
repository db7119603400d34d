"""The cache of parsed files (sdflang/syntax/reader.py): a file parsed before is read back, with
its spans pointing at the file as it is now, and nothing stale is ever used."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang.syntax import parser, reader

from conftest import ROOT


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SDFLANG_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / reader.FOLDER


@pytest.fixture
def parses(monkeypatch):
    """The texts lark parses from now on."""
    seen = []
    real = parser.parse

    def counting(source):
        seen.append(source.text)
        return real(source)

    monkeypatch.setattr(parser, "parse", counting)
    return seen


def test_a_file_is_parsed_once_and_read_back_the_same(cache, parses, tmp_path):
    path = tmp_path / "s.sdf"
    path.write_text("let r = 0.5;\ntranslate(1, 0, 0) sphere(r);\nplane((0, 1, 0), -1);\n")
    first = sdflang.load(path)
    assert len(parses) == 1 and len(list(cache.glob(f"*{reader.SUFFIX}"))) == 1
    second = sdflang.load(path)
    assert len(parses) == 1  # from the cache
    assert repr(second.root) == repr(first.root) and second.node_count == first.node_count
    path.write_text("translate(2, 0, 0) sphere(0.5);\n")  # a new text is parsed anew
    third = sdflang.load(path)
    assert len(parses) == 2 and repr(third.root) != repr(first.root)


def test_imported_files_are_kept_too(cache, parses, tmp_path):
    (tmp_path / "lib.sdf").write_text("def ball(r = 1) = sphere(r);\n")
    (tmp_path / "main.sdf").write_text('import "lib.sdf";\nball(2);\n')
    sdflang.load(tmp_path / "main.sdf")
    assert len(parses) == 2
    sdflang.load(tmp_path / "main.sdf")
    assert len(parses) == 2


def test_spans_after_a_cache_hit_name_the_file_as_it_is_loaded(cache, parses, tmp_path):
    # a scene that parses but does not elaborate: its AST is kept, and the error read back
    # from it shows the name, line and caret of this load
    text = "sphere(1);\nbox(-2);\n"
    for name in ("a.sdf", "b.sdf", "b.sdf"):
        (tmp_path / name).write_text(text)
        with pytest.raises(dg.SdfError) as e:
            sdflang.load(tmp_path / name, name=name)
        shown = dg.render(e.value.diagnostics[0])
        assert shown.startswith(f"{name}:2:") and "box(-2);" in shown and "^" in shown
    assert len(parses) == 2  # the second b.sdf came from the cache; a.sdf's entry is its own


def test_syntax_errors_are_never_kept(cache, parses, tmp_path):
    path = tmp_path / "bad.sdf"
    path.write_text("sphere(1;\n")
    for _ in range(2):
        with pytest.raises(dg.SdfError):
            sdflang.load(path)
    assert len(parses) == 2 and not list(cache.glob(f"*{reader.SUFFIX}"))


def test_text_given_directly_is_not_kept(cache, parses):
    sdflang.load("sphere(1);")
    sdflang.load("sphere(1);")
    assert len(parses) == 2 and not cache.exists()


def test_a_damaged_entry_is_parsed_again(cache, parses, tmp_path):
    path = tmp_path / "s.sdf"
    path.write_text("sphere(1);\n")
    sdflang.load(path)
    (entry,) = cache.glob(f"*{reader.SUFFIX}")
    entry.write_bytes(b"not an entry")
    assert sdflang.load(path).node_count >= 1
    assert len(parses) == 2
    sdflang.load(path)  # and it was written again whole
    assert len(parses) == 2


def test_the_key_follows_the_parser_itself(cache, parses, tmp_path, monkeypatch):
    path = tmp_path / "s.sdf"
    path.write_text("sphere(1);\n")
    sdflang.load(path)
    monkeypatch.setattr(reader, "parser_key", lambda: b"another grammar")
    sdflang.load(path)
    assert len(parses) == 2


def test_the_cache_keeps_a_bounded_number_of_files(cache, parses, tmp_path, monkeypatch):
    monkeypatch.setattr(reader, "KEEP", 4)
    for i in range(7):
        (tmp_path / f"s{i}.sdf").write_text(f"sphere({i + 1});\n")
        sdflang.load(tmp_path / f"s{i}.sdf")
    assert len(list(cache.glob(f"*{reader.SUFFIX}"))) <= 4


def test_a_second_process_does_not_import_lark(tmp_path):
    env = {**os.environ, "SDFLANG_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    code = ("import sys, sdflang; sdflang.load(sys.argv[1]); "
            "print('lark' in sys.modules)")
    scene = str(ROOT / "examples" / "showcase.sdf")
    runs = [subprocess.run([sys.executable, "-c", code, scene], env=env, capture_output=True,
                           text=True, check=True).stdout.strip() for _ in range(2)]
    assert runs == ["True", "False"]
