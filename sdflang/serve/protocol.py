"""The preview page's WebSocket messages (docs/serve.md, "Protocol"): the client's requests
parsed and checked, the server's messages built. Nothing here raises on what a client sends:
`parse` returns a Request or a ProtocolError with the text of the `error` message to answer.

Param values out of a param's range are clamped into it (the frame is rendered at the clamped
value) and the page is told so by an `error` message naming the value used; any other bad
value (not a number, a wrong length, not finite, an unknown param, a camera that makes no
picture) is refused: an `error` message and no frame.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

from .. import diagnostics as dg, float32

# what a `render` asks for (progressive: a preview, then the full frame unless a newer request
# came meanwhile); `save` is always the scene's full size
QUALITIES = ("preview", "full", "progressive")
MAX_MESSAGE = 64 * 1024  # bytes of one client message (the largest sane one is some 2 KB)


class ProtocolError(Exception):
    """A message the server refuses: `text` goes back in an `error` message (with `id`)."""

    def __init__(self, text: str, id=None):
        super().__init__(text)
        self.text = text
        self.id = id


@dataclass
class Request:
    """A checked `render` or `save` request."""

    type: str  # render | save
    id: int
    quality: str  # preview | full | progressive | save
    params: dict = field(default_factory=dict)  # name -> tuple of floats (clamped)
    camera: dict | None = None  # eye/target/up (3 floats), fov: what is given
    notes: list = field(default_factory=list)  # clamped values, told in `error` messages


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _fmt(v) -> str:
    text = ", ".join(f"{x:g}" for x in v)
    return text if len(v) == 1 else f"({text})"


def parse(text, params: dict) -> Request:
    """The request of one client message `text` (str; bytes are refused) for a scene whose
    params are `params` (name -> scene.ParamInfo); ProtocolError for anything wrong."""
    if not isinstance(text, str):
        raise ProtocolError("the server takes JSON text messages, not binary ones")
    if len(text) > MAX_MESSAGE:
        raise ProtocolError(f"a message is at most {MAX_MESSAGE} bytes")
    try:
        msg = json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError) as e:
        raise ProtocolError(f"not a JSON message: {e}") from None
    if not isinstance(msg, dict):
        raise ProtocolError("a message is a JSON object with a `type`")
    mid = msg.get("id")
    if mid is not None and not (isinstance(mid, int) and not isinstance(mid, bool)
                                and abs(mid) < 2 ** 53):
        raise ProtocolError("`id` is an integer")
    kind = msg.get("type")
    if kind not in ("render", "save"):
        shown = dg.printable(json.dumps(kind)[:60])
        raise ProtocolError(f"unknown message type {shown} (render or save)", mid)
    if mid is None:
        raise ProtocolError(f"a `{kind}` message needs an integer `id`")
    if kind == "render":
        quality = msg.get("quality", "full")
        if quality not in QUALITIES:
            raise ProtocolError("`quality` is \"preview\", \"full\" or \"progressive\"", mid)
    else:
        quality = "save"
    req = Request(kind, mid, quality)
    req.params = _params(msg.get("params"), params, mid, req.notes)
    req.camera = _camera(msg.get("camera"), mid)
    return req


def _no_constant(name):
    raise ValueError(f"{name} is not a JSON number")


def _params(given, params: dict, mid, notes: list) -> dict:
    if given is None:
        return {}
    if not isinstance(given, dict):
        raise ProtocolError("`params` is an object of param names to values", mid)
    out = {}
    for name, raw in given.items():
        info = params.get(name)
        if info is None:
            hint = dg.similar(name, params)
            known = ", ".join(f"`{n}`" for n in params) or "none"
            more = f" (did you mean `{hint}`?)" if hint else f" (its params are: {known})"
            raise ProtocolError(f"the scene has no param `{dg.printable(name[:80])}`{more}", mid)
        vals = raw if isinstance(raw, list) else [raw]
        kind = "a number" if info.dim == 1 else f"a list of {info.dim} numbers"
        if len(vals) != info.dim or not all(_number(x) for x in vals):
            raise ProtocolError(f"the param `{name}` is {kind}", mid)
        vals = [float(x) for x in vals]
        if not all(math.isfinite(x) for x in vals) or float32.problem(vals):
            raise ProtocolError(f"the value of `{name}` is not a finite number within "
                                f"float32's range", mid)
        if info.lo is not None:
            inside = [min(max(x, lo), hi) for x, lo, hi in zip(vals, info.lo, info.hi)]
            if inside != vals:
                notes.append(f"the param `{name}` = {_fmt(vals)} is outside its range "
                             f"{_fmt(info.lo)} .. {_fmt(info.hi)}: clamped to {_fmt(inside)}")
                vals = inside
        out[name] = tuple(vals)
    return out


def _camera(cam, mid) -> dict | None:
    if cam is None:
        return None
    if not isinstance(cam, dict):
        raise ProtocolError("`camera` is null or an object of eye, target, up, fov", mid)
    out = {}
    for key, value in cam.items():
        if key in ("eye", "target", "up"):
            if not (isinstance(value, list) and len(value) == 3 and all(map(_number, value))):
                raise ProtocolError(f"the camera's {key} is a list of 3 numbers", mid)
            out[key] = tuple(float(x) for x in value)
        elif key == "fov":
            if not _number(value):
                raise ProtocolError("the camera's fov is a number (degrees)", mid)
            out[key] = float(value)
        else:
            raise ProtocolError(f"the camera has eye, target, up and fov, not "
                                f"`{dg.printable(str(key)[:40])}`", mid)
    return out


# ---------------------------------------------------------------------- server -> client
def error(text: str, id=None) -> str:
    msg = {"type": "error", "text": text}
    if id is not None:
        msg["id"] = id
    return json.dumps(msg)


def diagnostic(d, main_file: str | None) -> dict:
    """One diagnostic for the page: line and col (None when it has no place, or its place is
    in another file than the scene's own: an import), the file and the full text."""
    span = d.span
    text = d.render()
    if span is None:
        return {"line": None, "col": None, "file": None, "text": text}
    here = main_file is None or span.source.name == main_file
    return {"line": span.line if here else None, "col": span.col if here else None,
            "file": span.source.name, "text": text}


def param_list(scene, values: dict) -> list:
    out = []
    for name, p in scene.params.items():
        v = values.get(name, p.default)
        out.append({"name": name, "default": list(p.default),
                    "lo": None if p.lo is None else list(p.lo),
                    "hi": None if p.hi is None else list(p.hi),
                    "dim": p.dim, "value": [float(x) for x in v]})
    return out
