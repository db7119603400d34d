#!/usr/bin/env python3
"""Regenerate the TextMate grammar of `.sdf` files: editors/sdf.tmLanguage.json, and its copy in
the VS Code extension, editors/vscode/syntaxes/sdf.tmLanguage.json.

    python editors/make_grammar.py

Nothing of the grammar is kept by hand but the scope names. The keywords, operators and
punctuation are the string terminals of grammar/sdf.lark (read by lark), the number, string and
name patterns its NUMBER, STRING and NAME terminals; the built-in names are the spec table's
(sdflang/spec.py: the entries by kind, the math functions and constants), and the enum words
those of its parameter types (`enum:a|b|c`). A keyword or a symbol that the grammar gains and
the tables below do not name is an error here: its scope is chosen by a person. The JSON is
written in a fixed order, every word list sorted, so that the same sources make the same bytes;
tests/test_editors.py checks that both files are what this script writes now.

TextMate grammars match one line at a time with Oniguruma regular expressions, the first match
in the line winning (the first pattern in the list where two start at the same place). The
patterns are context-free, so a name is highlighted by what it is called, not by what it means
where it stands (a `let` that shadows a built-in keeps the built-in's colour): the language
server's semantic tokens (`sdflang lsp`) correct that in editors that ask for them.
"""
from __future__ import annotations

import functools
import json
import re
import sys
from pathlib import Path

import lark

EDITORS = Path(__file__).resolve().parent
ROOT = EDITORS.parent
sys.path.insert(0, str(ROOT))

from sdflang import spec  # noqa: E402
from sdflang.syntax.parser import grammar_text  # noqa: E402

GRAMMAR = EDITORS / "sdf.tmLanguage.json"
# the VS Code extension's copy (an extension packs only the files under its own folder)
COPIES = (EDITORS / "vscode" / "syntaxes" / "sdf.tmLanguage.json",)
SCOPE = "source.sdf"

KEYWORD_SCOPES = {
    "let": "storage.type.let.sdf",
    "param": "storage.type.param.sdf",
    "def": "storage.type.function.sdf",
    "for": "keyword.control.loop.sdf",
    "in": "keyword.control.in.sdf",
    "if": "keyword.control.conditional.sdf",
    "else": "keyword.control.conditional.sdf",
    "import": "keyword.control.import.sdf",
    "true": "constant.language.boolean.true.sdf",
    "false": "constant.language.boolean.false.sdf",
}
SYMBOL_SCOPES = {
    "=": "keyword.operator.assignment.sdf",
    "..": "keyword.operator.range.sdf",
    "?": "keyword.operator.ternary.sdf", ":": "keyword.operator.ternary.sdf",
    "||": "keyword.operator.logical.sdf", "&&": "keyword.operator.logical.sdf",
    "!": "keyword.operator.logical.sdf",
    "<": "keyword.operator.comparison.sdf", "<=": "keyword.operator.comparison.sdf",
    ">": "keyword.operator.comparison.sdf", ">=": "keyword.operator.comparison.sdf",
    "==": "keyword.operator.comparison.sdf", "!=": "keyword.operator.comparison.sdf",
    "+": "keyword.operator.arithmetic.sdf", "-": "keyword.operator.arithmetic.sdf",
    "*": "keyword.operator.arithmetic.sdf", "/": "keyword.operator.arithmetic.sdf",
    "%": "keyword.operator.arithmetic.sdf",
    ";": "punctuation.terminator.statement.sdf",
    ",": "punctuation.separator.comma.sdf",
    ".": "punctuation.accessor.sdf",
    "(": "punctuation.section.parens.begin.sdf", ")": "punctuation.section.parens.end.sdf",
    "[": "punctuation.section.brackets.begin.sdf", "]": "punctuation.section.brackets.end.sdf",
    "{": "punctuation.section.block.begin.sdf", "}": "punctuation.section.block.end.sdf",
}
# the spec table's kinds (Entry.kind; "function" and "constant" are also spec.FUNCTIONS and
# spec.CONSTANTS), in the order that decides a name of two kinds (`round`: a modifier and a
# function)
KIND_SCOPES = {
    "shape3": "support.function.shape.3d.sdf",
    "shape2": "support.function.shape.2d.sdf",
    "operator": "support.function.operator.sdf",
    "modifier": "support.function.modifier.sdf",
    "texture": "support.function.texture.sdf",
    "material": "support.function.material.sdf",
    "setting": "keyword.other.setting.sdf",
    "function": "support.function.math.sdf",
    "constant": "support.constant.math.sdf",
}
ENUM_SCOPE = "support.constant.enum.sdf"
# `KEYWORD NAME`: the name it defines
DEFINITIONS = {
    "let": "entity.name.variable.let.sdf",
    "param": "entity.name.variable.param.sdf",
    "def": "entity.name.function.sdf",
}
LOOP_VARIABLE = "entity.name.variable.loop.sdf"
ARGUMENT = "variable.parameter.sdf"
PROPERTY = "variable.other.property.sdf"
NUMBER = "constant.numeric.sdf"
STRING = "string.quoted.double.sdf"
COMMENT_PUNCTUATION = "punctuation.definition.comment.sdf"


# --------------------------------------------------------------------------- the sources
@functools.cache
def parser() -> lark.Lark:
    """grammar/sdf.lark, loaded by lark (its terminals; its lexer for the tests)."""
    return lark.Lark(grammar_text(), parser="lalr", lexer="basic")


def terminals() -> dict[str, lark.lexer.Pattern]:
    """The grammar's terminals by name (an anonymous string's is lark's: LET, __ANON_0)."""
    return {t.name: t.pattern for t in parser().terminals}


def strings() -> list[str]:
    """The text of every string terminal of the grammar: keywords, operators, punctuation."""
    return sorted(p.value for p in terminals().values() if isinstance(p, lark.lexer.PatternStr))


def regex_of(name: str) -> str:
    """The regular expression of the grammar's terminal `name` (NAME, NUMBER, STRING)."""
    pattern = terminals()[name]
    assert isinstance(pattern, lark.lexer.PatternRE) and not pattern.flags, name
    return pattern.value


def keywords() -> list[str]:
    """The grammar's keywords: its string terminals that the NAME terminal would match."""
    return [s for s in strings() if re.fullmatch(regex_of("NAME"), s)]


def symbols() -> list[str]:
    """The grammar's operators and punctuation: its other string terminals."""
    return [s for s in strings() if s not in keywords()]


def builtin_kinds() -> dict[str, str]:
    """Every built-in name of the spec table, by kind (a name of two kinds under the first of
    KIND_SCOPES)."""
    named = [(e.name, e.kind) for e in spec.ENTRIES]
    named += [(n, "function") for n in spec.FUNCTIONS] + [(n, "constant") for n in spec.CONSTANTS]
    kinds: dict[str, str] = {}
    for name, kind in sorted(named, key=lambda nk: list(KIND_SCOPES).index(nk[1])):
        kinds.setdefault(name, kind)
    return kinds


def enum_words() -> list[str]:
    """The bare words that enum parameters of the spec table accept (`soft`, `xz`)."""
    return sorted({w for e in spec.ENTRIES for form in e.forms for p in form
                   for w in spec.enum_words(p.type)})


# --------------------------------------------------------------------------- the grammar
def check_tables() -> None:
    """The scope tables name exactly the grammar's keywords and symbols, and every kind of the
    spec table."""
    problems = []
    for what, table, found in (("keyword", KEYWORD_SCOPES, keywords()),
                               ("symbol", SYMBOL_SCOPES, symbols())):
        if missing := sorted(set(found) - set(table)):
            problems.append(f"grammar/sdf.lark has {what}s with no scope here: {missing}")
        if gone := sorted(set(table) - set(found)):
            problems.append(f"{what}s here that grammar/sdf.lark does not have: {gone}")
    if missing := sorted({e.kind for e in spec.ENTRIES} - set(KIND_SCOPES)):
        problems.append(f"kinds of the spec table with no scope here: {missing}")
    if problems:
        raise SystemExit("editors/make_grammar.py: " + "; ".join(problems))


def words(names) -> str:
    """One regex for a list of words: `\\b(?:a|b|c)\\b`, sorted."""
    return r"\b(?:" + "|".join(sorted(names)) + r")\b"


def escape(text: str) -> str:
    """`text` as a regex that matches it literally (only the metacharacters escaped)."""
    return re.sub(r"([\\.^$|?*+()\[\]{}])", r"\\\1", text)


def symbol_regex(symbol: str, others) -> str:
    """`symbol` as a regex that does not match the start of a longer symbol (`<` is not the
    start of `<=`, `.` not of `..`), so that the operators' patterns may come in any order."""
    longer = sorted(o[len(symbol):] for o in others if o != symbol and o.startswith(symbol))
    return escape(symbol) + "".join(f"(?!{escape(rest)})" for rest in longer)


def by_scope(table: dict, found) -> dict[str, list[str]]:
    """{scope: its words, sorted}, the scopes sorted."""
    groups: dict[str, list[str]] = {}
    for word in sorted(found):
        groups.setdefault(table[word], []).append(word)
    return dict(sorted(groups.items()))


def repository() -> dict:
    """The grammar's rules by name, in the order the top level includes them."""
    name = regex_of("NAME")
    comments = [
        {"name": "comment.block.sdf", "begin": r"/\*", "end": r"\*/",
         "beginCaptures": {"0": {"name": COMMENT_PUNCTUATION}},
         "endCaptures": {"0": {"name": COMMENT_PUNCTUATION}}},
        {"name": "comment.line.double-slash.sdf", "match": r"(//).*",
         "captures": {"1": {"name": COMMENT_PUNCTUATION}}},
    ]
    definitions = [
        {"match": rf"\b({keyword})\s+({name})",
         "captures": {"1": {"name": KEYWORD_SCOPES[keyword]}, "2": {"name": scope}}}
        for keyword, scope in sorted(DEFINITIONS.items())]
    definitions.append(  # `for NAME in`, `for (NAME in`
        {"match": rf"\b(for)\s*(\()?\s*({name})\s+(?=in\b)",
         "captures": {"1": {"name": KEYWORD_SCOPES["for"]}, "2": {"name": SYMBOL_SCOPES["("]},
                      "3": {"name": LOOP_VARIABLE}}})
    kinds = builtin_kinds()
    return {
        "comments": {"patterns": comments},
        # only `import` takes one, but a stray string is shown as one too
        "strings": {"patterns": [{"name": STRING, "match": regex_of("STRING")}]},
        "definitions": {"patterns": definitions},
        "keywords": {"patterns": [{"name": scope, "match": words(ws)}
                                  for scope, ws in by_scope(KEYWORD_SCOPES, keywords()).items()]},
        # `name = value` in a call (and a parameter's default in a `def`): before the built-ins,
        # so that `box(1, round = 0.1)` names an argument, not the modifier
        "arguments": {"patterns": [
            {"match": rf"\b({name})\s*(=)(?!=)",
             "captures": {"1": {"name": ARGUMENT}, "2": {"name": SYMBOL_SCOPES["="]}}}]},
        # an enum word where it is an argument: after `(`, `,` or `=`, before `,`, `)` or the
        # line's end (`render(shadows = soft)`, `mirror(x)`; `march = sphere` is not the shape)
        "enum-words": {"patterns": [
            {"match": rf"(?<=[(,=])\s*({words(enum_words())})(?=\s*(?:[,)]|$))",
             "captures": {"1": {"name": ENUM_SCOPE}}}]},
        "builtins": {"patterns": [
            {"name": scope, "match": words(n for n, k in kinds.items() if k == kind)}
            for kind, scope in KIND_SCOPES.items() if kind in kinds.values()]},
        # not the digits of a name (`p2`); `0..2` is 0, `..`, 2 as in the grammar
        "numbers": {"patterns": [{"name": NUMBER, "match": rf"(?<!\w){regex_of('NUMBER')}"}]},
        "members": {"patterns": [
            {"match": rf"(\.)\s*({name})",
             "captures": {"1": {"name": SYMBOL_SCOPES["."]}, "2": {"name": PROPERTY}}}]},
        "operators": {"patterns": [
            {"name": scope, "match": "|".join(symbol_regex(s, symbols()) for s in group)}
            for scope, group in by_scope(SYMBOL_SCOPES, symbols()).items()]},
    }


def grammar() -> dict:
    """The TextMate grammar, as JSON data."""
    check_tables()
    rules = repository()
    return {
        "name": "sdflang",
        "scopeName": SCOPE,
        "fileTypes": ["sdf"],
        "comment": "Generated by `python editors/make_grammar.py` from grammar/sdf.lark and "
                   "sdflang/spec.py; do not edit by hand.",
        "patterns": [{"include": f"#{rule}"} for rule in rules],
        "repository": rules,
    }


def text() -> str:
    """The grammar file's text as the script writes it now."""
    return json.dumps(grammar(), indent=2) + "\n"


def main() -> int:
    out = text()
    for path in (GRAMMAR, *COPIES):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(out, encoding="utf-8")
        print(path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())
