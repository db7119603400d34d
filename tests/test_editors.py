"""editors/: the TextMate grammar is what editors/make_grammar.py writes now and agrees with the
language, and the VS Code extension's files are whole.

The grammar's regexes are compiled and run by Oniguruma (onigurumacffi), the engine TextMate
editors use: a small tokenizer here applies the grammar's rules to lines the way they do (the
first match in the line wins, the first rule where two start at the same place; a begin/end
rule runs on to its end, across lines). Its scopes are compared with lark's own tokens of
every example, so the grammar's numbers, strings, comments, keywords and operators are the
language's; the keywords and built-in names checked are read from grammar/sdf.lark and the
spec table, not listed here.
"""
from __future__ import annotations

import importlib.util
import json
import re
import shutil
import subprocess
import sys
import tomllib

import lark
import onigurumacffi as onig
import pytest

from sdflang import spec
from sdflang.syntax import parser as sdf_parser

from conftest import ROOT

_spec = importlib.util.spec_from_file_location("make_grammar", ROOT / "editors" / "make_grammar.py")
make_grammar = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = make_grammar
_spec.loader.exec_module(make_grammar)

EDITORS = ROOT / "editors"
VSCODE = EDITORS / "vscode"
REGENERATE = "run `python editors/make_grammar.py`"
SOURCES = sorted((ROOT / "examples").rglob("*.sdf"))
RULE_KEYS = {"name", "match", "captures", "begin", "end", "beginCaptures", "endCaptures"}


@pytest.fixture(scope="module")
def grammar() -> dict:
    return json.loads(make_grammar.GRAMMAR.read_text(encoding="utf-8"))


# --------------------------------------------------------------------------- a tokenizer
class Tokenizer:
    """The grammar's top-level rules applied as a TextMate editor does: for each line (with its
    newline), from the current position, the earliest match of any rule (the first rule on a
    tie, Oniguruma's regset search), painted with the rule's name and its captures' names; a
    begin rule's name covers the text up to its end, on later lines if need be."""

    def __init__(self, grammar: dict):
        self.rules = [r for p in grammar["patterns"] for r in self._expand(grammar, p)]
        for r in self.rules:
            assert set(r) <= RULE_KEYS and ("match" in r) != ("begin" in r), r
        self.scanner = onig.compile_regset(*(r.get("match") or r["begin"] for r in self.rules))
        self.ends = {i: onig.compile(r["end"]) for i, r in enumerate(self.rules) if "end" in r}

    def _expand(self, grammar: dict, rule: dict) -> list[dict]:
        if "include" in rule:
            assert rule["include"].startswith("#"), rule
            return self._expand(grammar, grammar["repository"][rule["include"][1:]])
        if "patterns" in rule:
            assert set(rule) == {"patterns"}, rule
            return [r for p in rule["patterns"] for r in self._expand(grammar, p)]
        return [rule]

    def scopes(self, text: str) -> list[tuple]:
        """The scopes (outermost first) of every character of `text` (a newline's are ())."""
        out: list[tuple] = []
        inside = None  # the index of the begin rule whose end is still to come
        for line in text.split("\n"):
            s = line + "\n"
            painted = [()] * len(s)
            pos = 0
            while pos < len(s):
                if inside is not None:
                    rule = self.rules[inside]
                    m = self.ends[inside].search(s, pos)
                    stop = m.end() if m else len(s)
                    self._paint(painted, pos, stop, rule["name"])
                    if m:
                        self._captures(painted, m, rule.get("endCaptures", {}))
                        inside = None
                    pos = stop
                    continue
                i, m = self.scanner.search(s, pos)
                if m is None:
                    break
                rule = self.rules[i]
                self._paint(painted, m.start(), m.end(), rule.get("name"))
                self._captures(painted, m, rule.get("captures", rule.get("beginCaptures", {})))
                if "begin" in rule:
                    inside = i
                assert m.end() > pos, f"an empty match of {rule} in {line!r}"
                pos = m.end()
            out += painted[:len(line)] + [()]
        return out[:-1]

    @staticmethod
    def _paint(painted: list, a: int, b: int, name: str | None) -> None:
        if name:
            for k in range(a, b):
                painted[k] = painted[k] + (name,)

    def _captures(self, painted: list, m, captures: dict) -> None:
        for group, capture in captures.items():
            if m.group(int(group)):  # (an unmatched optional group is empty)
                self._paint(painted, *m.span(int(group)), capture["name"])


@pytest.fixture(scope="module")
def tok(grammar) -> Tokenizer:
    return Tokenizer(grammar)


def scope_of(tok: Tokenizer, line: str, pattern: str, last: bool = False) -> str | None:
    """The innermost scope of the first (or the last) match of the regex `pattern` in `line`
    (all of it the same)."""
    found = list(re.finditer(pattern, line))
    assert found, f"{pattern!r} is not in {line!r}"
    a, b = found[-1 if last else 0].span()
    scopes = tok.scopes(line)[a:b]
    assert len(set(scopes)) == 1, f"{pattern!r} in {line!r} is split: {scopes}"
    return scopes[0][-1] if scopes[0] else None


def alone(w: str) -> str:
    """A regex of `w` standing alone (not inside a longer name)."""
    return rf"(?<!\w){re.escape(w)}(?!\w)"


def example_line(pattern: str) -> str:
    """The first line of the examples that matches `pattern` (a regex)."""
    for path in SOURCES:
        for line in path.read_text(encoding="utf-8").splitlines():
            if re.search(pattern, line):
                return line
    raise AssertionError(f"no line of examples/ matches {pattern!r}")


# --------------------------------------------------------------------------- generated, compiles
def test_the_grammar_is_what_the_script_writes_now():
    text = make_grammar.text()
    for path in (make_grammar.GRAMMAR, *make_grammar.COPIES):
        assert path.is_file(), f"{path.relative_to(ROOT)} is missing: {REGENERATE}"
        assert path.read_text(encoding="utf-8") == text, (
            f"{path.relative_to(ROOT)} is not current: {REGENERATE}")


def test_every_regex_compiles_in_oniguruma(grammar):
    found = []

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("match", "begin", "end"):
                    found.append(value)
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk(grammar)
    assert len(found) > 20
    for regex in found:
        onig.compile(regex)  # raises OnigError


def test_the_grammar_names_its_language(grammar):
    assert grammar["scopeName"] == "source.sdf" and grammar["fileTypes"] == ["sdf"]
    repository = grammar["repository"]
    assert [p["include"] for p in grammar["patterns"]] == [f"#{name}" for name in repository]


# --------------------------------------------------------------------------- every word
def lark_strings() -> list[str]:
    """The string terminals of grammar/sdf.lark, as lark loads them."""
    return [t.pattern.value for t in make_grammar.parser().terminals
            if isinstance(t.pattern, lark.lexer.PatternStr)]


def test_every_keyword_of_the_grammar_is_highlighted(tok):
    keywords = [s for s in lark_strings() if s.isidentifier()]
    assert set(keywords) == set(sdf_parser.KEYWORDS)  # the parser's own list of them
    for word in keywords:
        assert scope_of(tok, f"{word} ", alone(word)) == make_grammar.KEYWORD_SCOPES[word], word


def test_every_operator_of_the_grammar_is_highlighted(tok):
    for symbol in (s for s in lark_strings() if not s.isidentifier()):
        scope = scope_of(tok, f"a {symbol} b", re.escape(symbol))
        assert scope == make_grammar.SYMBOL_SCOPES[symbol], symbol


def builtins() -> dict[str, set[str]]:
    """Every name of the spec table: its kinds (`round` is a modifier and a function)."""
    kinds: dict[str, set[str]] = {}
    for name, kind in [(e.name, e.kind) for e in spec.ENTRIES] + \
            [(n, "function") for n in spec.FUNCTIONS] + [(n, "constant") for n in spec.CONSTANTS]:
        kinds.setdefault(name, set()).add(kind)
    return kinds


def test_every_builtin_is_highlighted_by_its_kind(tok):
    names = builtins()
    assert set(names) == set(spec.all_names()) and len(names) > 140
    order = list(make_grammar.KIND_SCOPES)
    for name, kinds in names.items():
        expected = make_grammar.KIND_SCOPES[min(kinds, key=order.index)]
        assert scope_of(tok, f"{name}(1);", alone(name)) == expected, name
    modifier = make_grammar.KIND_SCOPES["modifier"]
    assert scope_of(tok, "round(0.1) box(1);", alone("round")) == modifier


def test_every_enum_word_is_highlighted_where_it_is_an_argument(tok):
    arguments = [(e.name, p.name, w) for e in spec.ENTRIES for form in e.forms for p in form
                 for w in spec.enum_words(p.type)]
    assert len({w for _, _, w in arguments}) > 15
    for call, param, word in arguments:
        for line in (f"{call}({param} = {word});", f"{call}(1, {word}, 2)", f"{call}({word}"):
            assert scope_of(tok, line, alone(word), last=True) == make_grammar.ENUM_SCOPE, line
        assert scope_of(tok, f"{call}({param} = {word});", alone(param)) == make_grammar.ARGUMENT
    # not where it is not an argument: `sphere(1)` is the shape, `x + 1` a name
    shape = make_grammar.KIND_SCOPES["shape3"]
    assert scope_of(tok, "union { sphere(1); }", alone("sphere")) == shape
    assert scope_of(tok, "render(march = sphere);", alone("sphere")) == make_grammar.ENUM_SCOPE
    assert scope_of(tok, "let y = x + 1;", alone("x")) is None


# --------------------------------------------------------------------------- lines of the examples
def test_lines_of_the_examples(tok):
    shape3, modifier = make_grammar.KIND_SCOPES["shape3"], make_grammar.KIND_SCOPES["modifier"]
    line = example_line(r"^\s*translate\(.*\bsphere\(")
    assert scope_of(tok, line, alone("sphere")) == shape3
    assert scope_of(tok, line, alone("translate")) == modifier
    line = example_line(r"^let \w+ = ")
    name = line.split()[1]
    assert scope_of(tok, line, alone("let")) == "storage.type.let.sdf"
    assert scope_of(tok, line, alone(name)) == "entity.name.variable.let.sdf"
    line = example_line(r"^param \w+ = .* in .*\.\.")
    assert scope_of(tok, line, alone(line.split()[1])) == "entity.name.variable.param.sdf"
    assert scope_of(tok, line, alone("in")) == "keyword.control.in.sdf"
    assert scope_of(tok, line, re.escape("..")) == "keyword.operator.range.sdf"
    line = example_line(r"^\s*//.*\bsphere\b")  # a comment: all of it, its words too
    start = line.index("//")
    assert all("comment.line.double-slash.sdf" in s for s in tok.scopes(line)[start:])
    assert scope_of(tok, line, alone("sphere")) == "comment.line.double-slash.sdf"
    line = example_line(r"epsilon = 1e-4")
    assert scope_of(tok, line, re.escape("1e-4")) == make_grammar.NUMBER
    line = example_line(r'^import "')
    assert scope_of(tok, line, alone("import")) == "keyword.control.import.sdf"
    assert scope_of(tok, line, r'"[^"]*"') == make_grammar.STRING
    line = example_line(r"shadows = soft")
    assert scope_of(tok, line, alone("shadows")) == make_grammar.ARGUMENT
    assert scope_of(tok, line, alone("soft")) == make_grammar.ENUM_SCOPE
    line = example_line(r"box\(.*round = ")
    # the argument, not the modifier
    assert scope_of(tok, line, r"\bround(?= = )") == make_grammar.ARGUMENT


def test_a_block_comment_spans_lines(tok):
    path = ROOT / "examples" / "materials.sdf"
    text = path.read_text(encoding="utf-8")
    a, b = text.index("/*"), text.index("*/") + 2
    assert "\n" in text[a:b], "the example's block comment is on one line"
    scopes = tok.scopes(text)
    assert all("comment.block.sdf" in s for s, c in zip(scopes[a:b], text[a:b]) if c != "\n")
    after = b + len(text[b:]) - len(text[b:].lstrip())
    assert "comment.block.sdf" not in scopes[after]
    line = "/* sphere /* box */ sphere(1);"  # not nesting: the first */ ends it
    assert scope_of(tok, line, alone("box")) == "comment.block.sdf"
    assert scope_of(tok, line, alone("sphere"), last=True) == make_grammar.KIND_SCOPES["shape3"]


@pytest.mark.parametrize("line, numbers, part, scope", [
    ("param a = 1 in 0..2;", ["1", "0", "2"], r"\.\.", "keyword.operator.range.sdf"),
    ("let a = 2. + .5 * 1e-3;", ["2.", ".5", "1e-3"], r"\+", "keyword.operator.arithmetic.sdf"),
    ("let p2 = v.x;", [], r"x", make_grammar.PROPERTY),
    ("let n = length(v).y;", [], r"length", make_grammar.KIND_SCOPES["function"]),
    ("def wobble(a, b = 2) = a != b ? -a : !b;", ["2"], r"wobble", "entity.name.function.sdf"),
    ("for (i in range(3)) sphere(i);", ["3"], r"\bi\b", make_grammar.LOOP_VARIABLE),
    ("for p in [(1, 0, 0)] { }", ["1", "0", "0"], r"\bp\b", make_grammar.LOOP_VARIABLE),
])
def test_lines(tok, line, numbers, part, scope):
    inner = "".join("n" if s[-1:] == (make_grammar.NUMBER,) else " " for s in tok.scopes(line))
    assert [line[m.start():m.end()] for m in re.finditer("n+", inner)] == numbers, line
    assert scope_of(tok, line, part) == scope, line


def test_the_grammar_agrees_with_the_lexer_on_every_example(tok):
    """Every token that lark's lexer makes of every example has the scope of its kind: a number,
    string, comment, keyword or operator; a name is one token (its scope, if any, a name's)."""
    name_scopes = {None, make_grammar.ARGUMENT, make_grammar.PROPERTY, make_grammar.LOOP_VARIABLE,
                   make_grammar.ENUM_SCOPE, *make_grammar.DEFINITIONS.values(),
                   *make_grammar.KIND_SCOPES.values()}
    whole = {"NUMBER": make_grammar.NUMBER, "STRING": make_grammar.STRING}
    outer = {"LINE_COMMENT": "comment.line.double-slash.sdf", "BLOCK_COMMENT": "comment.block.sdf"}
    counted = 0
    for path in SOURCES:
        text = path.read_text(encoding="utf-8")
        scopes = tok.scopes(text)
        for t in make_grammar.parser().lex(text, dont_ignore=True):
            if t.type == "WS":
                continue
            counted += 1
            span = [s for s, c in zip(scopes[t.start_pos:t.end_pos], t) if c != "\n"]
            where = f"{path.name}:{t.line}:{t.column} {t.type} {t!r}"
            if t.type in outer:
                assert all(outer[t.type] in s for s in span), where
                continue
            assert len(set(span)) == 1, f"{where} is split: {span}"
            inner = span[0][-1] if span[0] else None
            if t.type == "NAME":
                assert inner in name_scopes, f"{where}: {inner}"
            elif t.type in whole:
                assert inner == whole[t.type], f"{where}: {inner}"
            else:
                table = {**make_grammar.KEYWORD_SCOPES, **make_grammar.SYMBOL_SCOPES}
                assert inner == table[str(t)], f"{where}: {inner}"
    assert counted > 5000


# --------------------------------------------------------------------------- VS Code
def test_the_vscode_extension_contributes_the_language_and_the_grammar(grammar):
    package = json.loads((VSCODE / "package.json").read_text(encoding="utf-8"))
    assert package["name"] == "sdflang" and package["main"] == "./extension.js"
    assert (VSCODE / package["main"]).is_file()
    assert package["activationEvents"] == ["onLanguage:sdf"]
    assert package["engines"]["vscode"].startswith("^1.82")
    assert package["dependencies"]["vscode-languageclient"].startswith("^9")
    (language,) = package["contributes"]["languages"]
    assert language["id"] == "sdf" and language["extensions"] == [".sdf"]
    assert (VSCODE / language["configuration"]).is_file()
    (contributed,) = package["contributes"]["grammars"]
    assert contributed["language"] == "sdf" and contributed["scopeName"] == grammar["scopeName"]
    path = (VSCODE / contributed["path"]).resolve()
    assert path in {p.resolve() for p in make_grammar.COPIES}
    assert path.read_bytes() == make_grammar.GRAMMAR.read_bytes()
    setting = package["contributes"]["configuration"]["properties"]["sdflang.path"]
    assert setting["default"] == "sdflang"
    client = (VSCODE / "extension.js").read_text(encoding="utf-8")
    assert 'getConfiguration("sdflang").get("path", "sdflang")' in client
    assert 'args: ["lsp"]' in client and "TransportKind.stdio" in client


def test_the_language_configuration_matches_the_grammar():
    config = json.loads((VSCODE / "language-configuration.json").read_text(encoding="utf-8"))
    assert config["comments"] == {"lineComment": "//", "blockComment": ["/*", "*/"]}
    symbols = set(lark_strings())
    for a, b in config["brackets"]:
        assert a in symbols and b in symbols
    # its wordPattern (a JavaScript regex; these constructs read the same in Python) takes every
    # name and number of the examples whole
    word = re.compile(config["wordPattern"])
    for path in SOURCES:
        for t in make_grammar.parser().lex(path.read_text(encoding="utf-8")):
            if t.type in ("NAME", "NUMBER"):
                assert word.match(str(t)).group() == str(t), (path.name, str(t))
    assert word.match("0..2").group() == "0"


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
def test_the_client_is_valid_javascript():
    run = subprocess.run(["node", "--check", str(VSCODE / "extension.js")],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr


# --------------------------------------------------------------------------- the instructions
def test_the_helix_configuration_parses():
    text = (EDITORS / "README.md").read_text(encoding="utf-8")
    (block,) = re.findall(r"^```toml\n(.*?)^```", text, flags=re.M | re.S)
    config = tomllib.loads(block)
    (language,) = config["language"]
    assert language["name"] == "sdf" and language["file-types"] == ["sdf"]
    assert language["scope"] == "source.sdf" and language["comment-token"] == "//"
    assert language["language-servers"] == ["sdflang"]
    assert config["language-server"]["sdflang"] == {"command": "sdflang", "args": ["lsp"]}


def test_the_neovim_configuration_runs_sdflang_lsp():
    text = (EDITORS / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```lua\n(.*?)^```", text, flags=re.M | re.S)
    servers = [b for b in blocks if "cmd = " in b]
    assert len(servers) == 2  # Neovim 0.11's vim.lsp.config, and nvim-lspconfig's
    for block in servers:
        assert 'vim.filetype.add({ extension = { sdf = "sdf" } })' in block
        assert 'cmd = { "sdflang", "lsp" }' in block and 'filetypes = { "sdf" }' in block
    assert 'vim.lsp.enable("sdflang")' in servers[0]


@pytest.mark.parametrize("page", ["README.md", "vscode/README.md"])
def test_the_links_of_the_pages_are_files(page):
    path = EDITORS / page
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8"))
    for link in links:
        assert "://" not in link, f"{page} links outside the repository: {link}"
        assert (path.parent / link).exists(), f"{page}: {link}"
