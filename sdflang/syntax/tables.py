"""lark's parser tables as JSON, for sdflang's cache directory (parser.py): lark's own cache
file is a pickle, which runs whatever a file planted in its place says when read; this form
reads back into plain data only (None, booleans, numbers, strings, lists, tuples and dicts),
from which lark rebuilds its parser through its own deserialisers (the ones its standalone
parsers use), making nothing but its own classes. The same form, with the key it was made
for, is shipped with the package (SHIPPED), so that a machine's first parse builds nothing."""
from __future__ import annotations

import json

import lark
from lark.lark import Rule, TerminalDef

FORMAT = "1"  # part of the cache file's name: a change of this form leaves older files unread
_TUPLE, _ITEMS = "\0tuple", "\0items"  # a tuple; a dict whose keys are not all strings


def dumps(parser: lark.Lark) -> bytes:
    data, memo = parser.memo_serialize([TerminalDef, Rule])
    # the options given again at load (loads' keywords: the postlex hook) are not data
    data["options"] = {k: v for k, v in data["options"].items() if k not in ("cache", "postlex")}
    return json.dumps(_plain({"data": data, "memo": memo}), separators=(",", ":")).encode()


def loads(blob: bytes, **options) -> lark.Lark:
    """The parser `dumps` wrote, with lark's load-time `options` (a `postlex` hook); ValueError
    (or lark's own errors) for anything else."""
    return _parser(json.loads(blob, object_hook=_hook), **options)


def _parser(d, **options) -> lark.Lark:
    if not isinstance(d, dict) or set(d) != {"data", "memo"}:
        raise ValueError("not parser tables")
    return lark.Lark._load_from_dict(d["data"], d["memo"], **options)


# The tables shipped with the package (grammar/SHIPPED), made by `python -m
# sdflang.syntax.tables` from grammar/sdf.lark: a machine's first parse reads them rather than
# build them (parser._lark). They name the key they were made for (the grammar, lark's
# version, this form): tables for another key are not read.
SHIPPED = "sdf-tables.json"


def dumps_shipped(parser: lark.Lark, key: str) -> bytes:
    return (b'{"key":' + json.dumps(key).encode() + b',"tables":' + dumps(parser) + b"}\n")


def loads_shipped(text: str, key: str) -> lark.Lark | None:
    """The shipped tables' parser if they were made for `key`, else None; ValueError (or
    lark's own errors) for a file that is not such tables."""
    d = json.loads(text, object_hook=_hook)
    if not isinstance(d, dict) or set(d) != {"key", "tables"}:
        raise ValueError("not shipped parser tables")
    return _parser(d["tables"]) if d["key"] == key else None


def _plain(v):
    if isinstance(v, dict):
        if all(type(k) is str for k in v):
            return {k: _plain(x) for k, x in v.items()}
        return {_ITEMS: [[_plain(k), _plain(x)] for k, x in v.items()]}
    if isinstance(v, tuple):
        return {_TUPLE: [_plain(x) for x in v]}
    if isinstance(v, list):
        return [_plain(x) for x in v]
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    raise TypeError(f"not plain data: {type(v).__name__}")


def _hook(d: dict):
    if len(d) == 1:
        if _TUPLE in d:
            return tuple(d[_TUPLE])
        if _ITEMS in d:
            return {_key(k): x for k, x in d[_ITEMS]}
    return d


def _key(k):
    if isinstance(k, list):  # (a dict key is never a list: a tuple's form was read back)
        raise ValueError("not a key")
    return k


if __name__ == "__main__":  # write grammar/SHIPPED for the grammar and lark installed
    from pathlib import Path

    from . import parser

    target = Path(__file__).resolve().parents[2] / "grammar" / SHIPPED
    text = parser.grammar_text()
    target.write_bytes(dumps_shipped(parser._build(text, "start"), parser.tables_key(text)))
    print(f"wrote {target}")
