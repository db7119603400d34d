"""lark's parser tables as JSON, for sdflang's cache directory (parser.py): lark's own cache
file is a pickle, which runs whatever a file planted in its place says when read; this form
reads back into plain data only (None, booleans, numbers, strings, lists, tuples and dicts),
from which lark rebuilds its parser through its own deserialisers (the ones its standalone
parsers use), making nothing but its own classes."""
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
    d = json.loads(blob, object_hook=_hook)
    if not isinstance(d, dict) or set(d) != {"data", "memo"}:
        raise ValueError("not parser tables")
    return lark.Lark._load_from_dict(d["data"], d["memo"], **options)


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
