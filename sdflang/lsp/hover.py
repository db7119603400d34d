"""The hover text at a point: a built-in's reference (builtins_doc), a named argument's
parameter, or for a user's name its definition — a `let` with its value when it is known at
compile time, a `param` with its default and range, a `def` with its signature, a loop
variable or a def's parameter."""
from __future__ import annotations

import re

from .. import values as v
from ..docgen import fmt_number, param_type
from ..scene import ParamInfo
from . import builtins_doc
from .complete import blanked

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_CALL_ARG = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\s*\($")
KIND_WORDS = {"let": "let", "param": "param", "def": "def", "loop": "loop variable",
              "argument": "parameter of a def", "import": "imported name"}
LIST_SHOWN = 8


def hover(view, offset: int, checked) -> tuple[str, tuple[int, int]] | None:
    """(Markdown, (start, end) of the word) for the word at `offset`, or None."""
    word = view.word_at(offset)
    if word is None:
        return None
    start, end, name = word
    found = view.index.at(offset)
    defn = getattr(found, "definition", found)
    if defn is not None:
        return _definition(view, defn.origin, checked), (start, end)
    if blanked(view.text[:end])[0][start] != view.text[start]:
        return None  # a word of a comment or a string
    arg = _argument_of(view.text, start, end)
    if arg is not None:
        callee, p = arg
        if p is not None:
            return _param(callee, p), (start, end)
    if builtins_doc.is_builtin(name):
        return builtins_doc.markdown(name), (start, end)
    return None


def _argument_of(text: str, start: int, end: int):
    """(callee, its spec parameter or None) when the word at [start, end) is the name of a
    named argument `NAME =` of a call of a built-in."""
    after = text[end:end + 40].lstrip()
    if not after.startswith("=") or after.startswith("=="):
        return None
    depth, i = 0, start - 1
    while i >= 0 and start - i < 4000:
        ch = text[i]
        if ch in ")]}":
            depth += 1
        elif ch in "([{":
            if depth == 0:
                if ch != "(":
                    return None
                m = _CALL_ARG.search(text[max(0, i - 60):i + 1])
                if m is None:
                    return None
                return m.group(1), builtins_doc.param(m.group(1), text[start:end])
            depth -= 1
        elif ch == ";" and depth == 0:
            return None
        i -= 1
    return None


def _param(callee: str, p) -> str:
    dflt = builtins_doc.default_text(p)
    head = f"```sdf\n{callee}({p.name}{f' = {dflt}' if dflt is not None else ''})\n```"
    return f"{head}\nparameter of `{callee}`: {param_type(p)}"


def _definition(view, defn, checked) -> str:
    out = [f"```sdf\n{defn.detail}\n```", KIND_WORDS.get(defn.kind, defn.kind)
           + (f" in `{defn.container}`" if getattr(defn, "container", None) else "")]
    if checked is not None and defn.span is not None:
        value = checked.values.get((defn.span.source.name, defn.span.start))
        if isinstance(value, ParamInfo):
            out.append(_param_info(value))
        elif value is not None:
            out.append(f"value: {value_text(value)}")
    if defn.span is not None and defn.span.source.name != view.source.name:
        out.append(f"defined in `{defn.span.source.name}`, line {defn.span.line}")
    return "\n\n".join(out)


def _param_info(p: ParamInfo) -> str:
    text = f"default: `{_tuple(p.default)}`"
    if p.lo is not None:
        text += f", range `{_tuple(p.lo)} .. {_tuple(p.hi)}`"
    return text + " (a param: set with `--set`, a slider in `sdflang serve`)"


def _tuple(c) -> str:
    return fmt_number(c[0]) if len(c) == 1 else "(" + ", ".join(fmt_number(x) for x in c) + ")"


def value_text(value) -> str:
    """A value as hover shows it: a known number or vector, or its kind."""
    if isinstance(value, v.Num):
        if value.const:
            return f"`{_tuple([float(x) for x in value.c])}`"
        names = sorted(value.params())
        return f"{v.describe(value)} that depends on the param{'s' * (len(names) > 1)} " + \
            ", ".join(f"`{n}`" for n in names)
    if isinstance(value, v.BoolV):
        return f"`{str(value.v).lower()}`" if isinstance(value.v, bool) else "a bool that " \
            "depends on a param"
    if isinstance(value, v.ListV):
        items = value.items
        if all(isinstance(x, v.Num) and x.const for x in items):
            shown = ", ".join(_tuple([float(c) for c in x.c]) for x in items[:LIST_SHOWN])
            more = f", … ({len(items)} items)" if len(items) > LIST_SHOWN else ""
            return f"`[{shown}{more}]`"
        return f"a list of {len(items)} items"
    return v.describe(value)
