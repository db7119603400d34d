"""docs/lsp-transcript.md: a recorded session of `sdflang lsp` — what an editor sends and what
the server answers, for diagnostics while typing, a quick fix, hover and completion.

    python docs/make_lsp_transcript.py           rewrite docs/lsp-transcript.md
    python docs/make_lsp_transcript.py --check   exit 1 if it is not what the server says now

The messages are the real ones, from the server started over stdio by a client
(tests/lsp_client.py), with the scratch folder's path shown as /home/you/scenes and long
answers cut (marked `…`).
"""
from __future__ import annotations

import argparse
import asyncio
import json
import sys
import tempfile
from pathlib import Path

from lsprotocol import types
from pygls import uris
from pygls.protocol import default_converter

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from lsp_client import Session  # noqa: E402

OUT = HERE / "lsp-transcript.md"
SHOWN_AS = "/home/you/scenes"
SCENE = """\
param twist_angle = 90 in 0 .. 360;
let r = 0.8;
twist(twist_angle) smooth_union(0.2) {
  sphre(r);
  box(1.2);
}
"""
CONVERTER = default_converter()


def shown(obj, folder: str, items: int | None = None) -> str:
    data = CONVERTER.unstructure(obj)
    if items is not None and isinstance(data, dict) and "items" in data:
        total = len(data["items"])
        data["items"] = data["items"][:items] + ([f"… {total - items} more"] if total > items
                                                 else [])
    text = compact(data)
    return text.replace(uris.from_fs_path(folder), "file://" + SHOWN_AS).replace(folder, SHOWN_AS)


def compact(data, indent: int = 0, width: int = 96) -> str:
    """JSON with each object or array on one line where it fits in `width` columns."""
    flat = json.dumps(data, ensure_ascii=False)
    if len(flat) + indent <= width or not isinstance(data, (dict, list)) or not data:
        return flat
    pad = " " * (indent + 2)
    if isinstance(data, dict):
        inner = [f"{pad}{json.dumps(k)}: {compact(v, indent + 2, width)}" for k, v in data.items()]
        return "{\n" + ",\n".join(inner) + "\n" + " " * indent + "}"
    inner = [pad + compact(v, indent + 2, width) for v in data]
    return "[\n" + ",\n".join(inner) + "\n" + " " * indent + "]"


async def record() -> str:
    folder = tempfile.mkdtemp(prefix="sdflang-transcript-")
    path = Path(folder) / "twist.sdf"
    path.write_text(SCENE)
    lsp = await Session.start(Path(folder))
    out = ["# A session of `sdflang lsp`", "",
           "What an editor and `sdflang lsp` say to each other while a scene is edited: the real "
           "messages of one run (`python docs/make_lsp_transcript.py` records them again; a test "
           "fails when they change). Positions are 0-based lines and UTF-16 columns.", ""]

    def block(title: str, who: str, obj, items=None):
        out.extend([f"**{who}** — {title}", "", "```json", shown(obj, folder, items), "```", ""])

    try:
        uri = lsp.open(path)
        out.extend(["## Diagnostics while typing", "", "The editor opens the scene:", "",
                    "```sdf", SCENE.rstrip(), "```", ""])
        [d] = await lsp.diagnostics(uri)
        block("`textDocument/publishDiagnostics`, the command line's error with its help",
              "server", types.PublishDiagnosticsParams(uri=uri, diagnostics=[d], version=1))
        actions = await lsp.code_actions(uri, [d])
        block("`textDocument/codeAction`: the quick fix the help proposes", "server", actions)
        start = SCENE.index("sphre")
        v = lsp.edit(uri, start, start + 5, "sphere")
        block("`textDocument/publishDiagnostics` after the fix is applied", "server",
              types.PublishDiagnosticsParams(uri=uri, diagnostics=list(await lsp.diagnostics(uri, v)),
                                             version=v))
        out.extend(["## Hover", ""])
        for word, delta in (("smooth_union", 3), ("twist_angle", 2), ("r)", 0)):
            pos = lsp.at(uri, word, nth=1 if word == "twist_angle" else 0, delta=delta)
            hover = await lsp.hover(uri, pos)
            block(f"`textDocument/hover` at line {pos.line}, character {pos.character} "
                  f"(`{word.rstrip(')')}`)", "server", hover)
            out.extend(["which the editor shows as:", "",
                        *("> " + line if line else ">" for line in
                          hover.contents.value.splitlines()), ""])
        out.extend(["## Completion", ""])
        at = lsp.docs[uri][1].index("box(1.2)") + 4
        v = lsp.edit(uri, at, at, "1.2, ")
        pos = lsp.position(uri, at + 5)
        end = lsp.docs[uri][1].index("1.2)", at + 5)
        lsp.edit(uri, at + 5, end + 3, "")
        out.append(f"After typing `box(1.2, ` the editor asks at line {pos.line}, character "
                   f"{pos.character}; the arguments not given yet come first, as snippets "
                   "with their defaults:")
        out.append("")
        block("`textDocument/completion`", "server", await lsp.completion(uri, pos), items=3)
        errors = lsp.errors_logged()
    finally:
        await lsp.stop()
    if errors:
        raise SystemExit("the server logged an error:\n" + errors[0])
    return "\n".join(out).rstrip() + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args(argv)
    text = asyncio.run(record())
    if args.check:
        if not OUT.exists() or OUT.read_text(encoding="utf-8") != text:
            print(f"{OUT.name} is not current: run python docs/make_lsp_transcript.py")
            return 1
        return 0
    OUT.write_text(text, encoding="utf-8")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
