"""What may be typed at a point of a half-typed scene: the context read from the text before
the cursor (comments and strings blanked), and the completion items for it.

Contexts: a member after `.` (swizzles); the path of an `import`; inside a call — the callee's
argument names (`r = ` with its default as a snippet) and, after `name =` or at an enum
parameter's place, the enum's words (`x|y|z`, `soft|hard`); a place where a statement starts —
keywords, shapes, operators, modifiers, materials, settings at the top level, names in scope;
after a modifier (an application chain) — what it may be applied to; elsewhere an expression —
names in scope, functions, constants, textures and shapes.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from lsprotocol import types

from .. import spec
from . import builtins_doc

KEYWORDS_STATEMENT = ("let", "param", "def", "for", "if", "import")
KEYWORDS_EXPRESSION = ("true", "false")
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_NAME_BEFORE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*\Z")
_ARG_NAME = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=(?!=)\s*")

ITEM_KINDS = {
    "shape3": types.CompletionItemKind.Class, "shape2": types.CompletionItemKind.Class,
    "operator": types.CompletionItemKind.Operator, "modifier": types.CompletionItemKind.Function,
    "texture": types.CompletionItemKind.Color, "material": types.CompletionItemKind.Value,
    "setting": types.CompletionItemKind.Property, "function": types.CompletionItemKind.Function,
    "constant": types.CompletionItemKind.Constant,
    "let": types.CompletionItemKind.Variable, "param": types.CompletionItemKind.Field,
    "def": types.CompletionItemKind.Function, "loop": types.CompletionItemKind.Variable,
    "argument": types.CompletionItemKind.Variable, "import": types.CompletionItemKind.Reference,
}
_APPLIED = ("shape3", "shape2", "operator", "modifier", "material")


@dataclass(frozen=True)
class Context:
    kind: str  # member, import, argument, value, statement, applied, expression
    word_start: int  # where the word being typed starts (the range an item replaces)
    callee: str | None = None  # argument/value: the function called
    given: frozenset = frozenset()  # argument: the names already given
    position: int = 0  # argument/value: the index of the argument being typed
    arg: str | None = None  # value: the named argument being given
    top: bool = True  # statement: at the top level (settings may stand there)
    path_prefix: str = ""  # import: what is typed of the path


def blanked(text: str, strings: bool = True) -> tuple[str, str | None]:
    """`text` with comments and (unless not `strings`) strings replaced by spaces, newlines
    kept, and what it ends inside: "string" (an import's path being typed), "comment" or
    None."""
    out, i, n = [], 0, len(text)
    inside = None
    while i < n:
        ch = text[i]
        if ch == "/" and text.startswith("//", i):
            j = text.find("\n", i)
            inside = "comment" if j < 0 else None
            j = n if j < 0 else j
        elif ch == "/" and text.startswith("/*", i):
            j = text.find("*/", i + 2)
            inside = "comment" if j < 0 else None
            j = n if j < 0 else j + 2
        elif ch == '"':
            j = text.find('"', i + 1)
            nl = text.find("\n", i + 1)
            if j < 0 or (0 <= nl < j):
                j = n if nl < 0 else nl
                inside = "string" if j == n else None
            else:
                j += 1
            if not strings:
                out.append(text[i:j])
                i = j
                continue
        else:
            out.append(ch)
            i += 1
            continue
        out.append("".join(c if c == "\n" else " " for c in text[i:j]))
        i = j
    return "".join(out), inside


def context(text: str, offset: int) -> Context:
    prefix = text[:offset]
    clean, inside = blanked(prefix)
    if inside == "comment":
        return Context("none", offset)  # (`sp` in a comment is no shape being typed)
    if inside == "string":
        q = prefix.rfind('"')
        if re.search(r"\bimport\s*\Z", clean[:q]):
            return Context("import", q + 1, path_prefix=prefix[q + 1:])
        return Context("none", offset)
    m = _WORD.search(clean)
    start = m.start() if m else offset
    before = clean[:start]
    if before.endswith("."):
        return Context("member", start)
    stack = []  # (bracket, offset) of the unclosed brackets
    for i, ch in enumerate(before):
        if ch in "([{":
            stack.append((ch, i))
        elif ch in ")]}" and stack:
            stack.pop()
    open_ = stack[-1] if stack else None
    if open_ is not None and open_[0] == "(":
        callee = _NAME_BEFORE.search(before[: open_[1]])
        if callee is not None and callee.group(1) not in ("for", "if"):
            inside = before[open_[1] + 1:]
            parts = _top_level_split(inside)
            given = frozenset(a.group(1) for a in map(_ARG_NAME.match, parts[:-1]) if a)
            current = _ARG_NAME.match(parts[-1])
            if current is not None:
                return Context("value", start, callee.group(1), given, len(parts) - 1,
                               current.group(1))
            if parts[-1].strip():
                return Context("expression", start)
            return Context("argument", start, callee.group(1), given, len(parts) - 1)
        return Context("expression", start)
    if open_ is not None and open_[0] == "[":
        return Context("expression", start)
    top = not any(b == "{" for b, _ in stack)
    tail = before.rstrip()
    if not tail or tail[-1] in ";{}":
        return Context("statement", start, top=top)
    if tail[-1] == ")" or _NAME_BEFORE.search(tail):
        word = _NAME_BEFORE.search(tail)
        if word is None or word.group(1) not in ("in", "let", "param", "def", "for", "import"):
            return Context("applied", start, top=top)
        if word.group(1) in ("let", "param", "def", "for"):
            return Context("none", start)
    return Context("expression", start)


def _top_level_split(inside: str) -> list[str]:
    """The arguments typed so far inside a call's parentheses, split at top-level commas."""
    parts, depth, cur = [], 0, []
    for ch in inside:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur))
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur))
    return parts


# ------------------------------------------------------------------------------------ items
def items(ctx: Context, visible, defs: dict, folder: Path | None) -> list[types.CompletionItem]:
    """The completion items for a context. `visible` is the definitions in scope there (with
    `name`, `kind`, `detail`), `defs` maps a def's name to its parameters ((name, default
    text or None) pairs), `folder` is the document's directory (import paths)."""
    if ctx.kind == "member":
        return [_item(s, types.CompletionItemKind.Field, "component")
                for s in ("x", "y", "z", "xy", "xz", "yz", "xyz")]
    if ctx.kind == "import":
        return _import_items(ctx, folder)
    if ctx.kind == "argument":
        out = _argument_items(ctx, defs)
        out += _enum_items(ctx.callee, _positional(ctx.callee, ctx.position))
        return out + _expression_items(visible)
    if ctx.kind == "value":
        return _enum_items(ctx.callee, ctx.arg) + _expression_items(visible)
    if ctx.kind == "statement":
        kinds = _APPLIED + ("setting",) if ctx.top else _APPLIED
        out = [_keyword(k) for k in KEYWORDS_STATEMENT]
        return out + _builtin_items(kinds) + _name_items(visible)
    if ctx.kind == "applied":
        return _builtin_items(_APPLIED) + _name_items(visible)
    if ctx.kind == "expression":
        return _expression_items(visible)
    return []


def _expression_items(visible) -> list:
    return ([_keyword(k) for k in KEYWORDS_EXPRESSION] + _name_items(visible)
            + _builtin_items(("function", "constant", "texture", "shape3", "shape2", "material")))


def _item(label, kind, detail=None, doc=None, **kw) -> types.CompletionItem:
    documentation = types.MarkupContent(kind=types.MarkupKind.Markdown, value=doc) if doc else None
    return types.CompletionItem(label=label, kind=kind, detail=detail,
                                documentation=documentation, **kw)


def _keyword(word: str) -> types.CompletionItem:
    return _item(word, types.CompletionItemKind.Keyword, "keyword")


def _builtin_items(kinds) -> list:
    names = [e.name for e in spec.ENTRIES if e.kind in kinds]
    if "function" in kinds:
        names += [n for n in spec.FUNCTIONS if n not in spec.BY_NAME]
    if "constant" in kinds:
        names += list(spec.CONSTANTS)
    out = []
    for n in dict.fromkeys(names):
        k = builtins_doc.kind(n)
        sig = builtins_doc.signatures(n)
        out.append(_item(n, ITEM_KINDS.get(k, types.CompletionItemKind.Text),
                         sig[0] if sig else builtins_doc.KIND_WORDS.get(k),
                         builtins_doc.markdown(n), sort_text=f"2{n}"))
    return out


def _name_items(visible) -> list:
    out, seen = [], set()
    for d in visible:
        if d.name in seen:
            continue
        seen.add(d.name)
        out.append(_item(d.name, ITEM_KINDS.get(d.kind, types.CompletionItemKind.Variable),
                         d.detail, sort_text=f"1{d.name}"))
    return out


def _params_of(callee: str, defs: dict) -> list:
    """(name, default text or None, doc) of each parameter a call of `callee` may name."""
    if callee in defs:
        return [(n, dflt, "") for n, dflt in defs[callee]]
    e = spec.BY_NAME.get(callee)
    if e is None:
        return []
    out, seen = [], set()
    for form in e.forms:
        for p in form:
            if p.name not in seen:
                seen.add(p.name)
                out.append((p.name, builtins_doc.default_text(p), builtins_doc.markdown(callee)))
    return out


def _argument_items(ctx: Context, defs: dict) -> list:
    """The parameters not given yet: not by name, nor by position (the first `position`
    parameters of the first form, or of the def, are the positional arguments before)."""
    out = []
    for i, (name, dflt, doc) in enumerate(_params_of(ctx.callee, defs)):
        if name in ctx.given or i < ctx.position:
            continue
        value = dflt if dflt is not None else name.upper()
        out.append(_item(f"{name} =", types.CompletionItemKind.Property,
                         f"{name} = {dflt}" if dflt is not None else f"{name} (required)", doc,
                         insert_text=f"{name} = ${{1:{_snippet_escape(value)}}}",
                         insert_text_format=types.InsertTextFormat.Snippet,
                         filter_text=name, sort_text=f"0{i:03d}"))
    return out


def _snippet_escape(text: str) -> str:
    return text.replace("\\", "\\\\").replace("$", "\\$").replace("}", "\\}")


def _positional(callee: str, position: int) -> str | None:
    e = spec.BY_NAME.get(callee)
    if e is None:
        return None
    form = e.forms[0]
    return form[position].name if position < len(form) else None


def _enum_items(callee: str | None, arg: str | None) -> list:
    if callee is None or arg is None:
        return []
    p = builtins_doc.param(callee, arg)
    if p is None:
        return []
    return [_item(w, types.CompletionItemKind.EnumMember, f"{arg} = {w}", sort_text=f"0{w}")
            for w in spec.enum_words(p.type)]


def _import_items(ctx: Context, folder: Path | None) -> list:
    """The .sdf files under the document's folder (two levels deep), relative to it."""
    if folder is None:
        return []
    head = os.path.dirname(ctx.path_prefix)
    base = folder / head
    out = []
    try:
        entries = sorted(os.scandir(base), key=lambda e: e.name)
    except OSError:
        return []
    for entry in entries[:500]:
        if entry.name.startswith("."):
            continue
        rel = f"{head}/{entry.name}" if head else entry.name
        if entry.is_dir():
            out.append(_item(rel + "/", types.CompletionItemKind.Folder, "folder"))
        elif entry.name.endswith(".sdf"):
            out.append(_item(rel, types.CompletionItemKind.File, "scene"))
    return out
