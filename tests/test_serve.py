"""`sdflang serve` without a browser (the page in Chromium: tests/test_serve_browser.py): the
page's files, frames over the WebSocket, bad messages, the Host/Origin guard, files outside
the scene's folder, and the scene edited, broken and deleted while served."""
from __future__ import annotations

import asyncio
import http.client
import io
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import aiohttp
import numpy as np
import pytest
from PIL import Image

from sdflang.serve.server import Preview

ROOT = Path(__file__).resolve().parent.parent

SCENE = """\
param r = 1 in 0.5 .. 1.5;
param tint = (0.9, 0.4, 0.2);
param cx = 0 in -2 .. 2;
camera(eye = (cx, 1.5, 5), target = (0, 0, 0));
render(width = 64, height = 36);
color(tint) sphere(r);
translate(1.6, 0, 0) box(0.5);
"""


class Running:
    """A Preview served by an event loop in a thread of the test process (port 0)."""

    def __init__(self, path: Path, **kw):
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, daemon=True)
        self.thread.start()
        self.preview = Preview(path, name=path.name, port=0, engine="tape", **kw)
        self.port = asyncio.run_coroutine_threadsafe(self.preview.start(), self.loop).result(120)

    def close(self):
        asyncio.run_coroutine_threadsafe(self.preview.stop(), self.loop).result(30)
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(10)

    def get(self, path: str, host: str | None = None, origin: str | None = None):
        conn = http.client.HTTPConnection("127.0.0.1", self.port, timeout=10)
        conn.putrequest("GET", path, skip_host=True, skip_accept_encoding=True)
        conn.putheader("Host", f"127.0.0.1:{self.port}" if host is None else host)
        if origin:
            conn.putheader("Origin", origin)
        conn.endheaders()
        r = conn.getresponse()
        body = r.read()
        conn.close()
        return r.status, r.getheader("Content-Type"), body


@pytest.fixture(scope="module")
def served(tmp_path_factory, device):
    folder = tmp_path_factory.mktemp("served")
    (folder / "scene.sdf").write_text(SCENE)
    (folder / "notes.txt").write_text("not a scene\n")
    outside = tmp_path_factory.mktemp("outside") / "secret.sdf"
    outside.write_text("sphere(1);\n")
    (folder / "link.sdf").symlink_to(outside)
    run = Running(folder / "scene.sdf")
    yield run
    run.close()


class Socket:
    """A WebSocket client of the protocol: JSON messages, and each frame with its PNG."""

    def __init__(self, ws):
        self.ws = ws

    async def send(self, obj):
        await self.ws.send_str(obj if isinstance(obj, str) else json.dumps(obj))

    async def next(self, timeout: float = 60):
        msg = await self.ws.receive(timeout)
        assert msg.type == aiohttp.WSMsgType.TEXT, msg
        out = json.loads(msg.data)
        if out["type"] == "frame":
            png = await self.ws.receive(timeout)
            assert png.type == aiohttp.WSMsgType.BINARY
            out["image"] = np.asarray(Image.open(io.BytesIO(png.data)).convert("RGB"))
        return out

    async def frame(self, id=1, params=None, camera=None, quality="full"):
        await self.send({"type": "render", "id": id, "params": params or {}, "camera": camera,
                         "quality": quality})
        msg = await self.next()
        assert msg["type"] == "frame", msg
        return msg


def talk(run: Running, body, origin=None):
    """Run `body(socket, scene_message)` against the server; its result."""
    async def go():
        headers = {"Origin": origin} if origin else {}
        async with aiohttp.ClientSession() as session:
            async with session.ws_connect(f"http://127.0.0.1:{run.port}/ws",
                                          headers=headers) as ws:
                s = Socket(ws)
                first = await s.next()
                assert first["type"] == "scene"
                return await body(s, first)
    return asyncio.run(go())


def test_the_page_and_its_files_load(served):
    status, kind, body = served.get("/")
    assert status == 200 and kind.startswith("text/html")
    for marker in (b'id="view"', b'id="diagnostics"', b'id="source"', b'id="save-png"',
                   b'id="copy-scene"', b'id="scene-text"', b"/static/app.js"):
        assert marker in body
    for name, what in (("app.js", "text/javascript"), ("style.css", "text/css")):
        status, kind, body = served.get(f"/static/{name}")
        assert status == 200 and kind.startswith(what) and len(body) > 500
    assert served.get("/static/server.py")[0] == 404
    assert served.get("/static/..%2fserver.py")[0] == 404


def test_frames_over_the_websocket(served):
    from sdflang import load
    from sdflang.image import linear_to_srgb
    from sdflang.render import render

    async def body(s, scene):
        assert scene["ok"] and scene["dim"] == 3 and scene["diagnostics"] == []
        assert scene["file"] == "scene.sdf" and "sphere(r)" in scene["source"]
        assert [(p["name"], p["lo"], p["hi"], p["dim"]) for p in scene["params"]] == \
            [("r", [0.5], [1.5], 1), ("tint", None, None, 3), ("cx", [-2], [2], 1)]
        assert scene["camera"]["eye"] == [0, 1.5, 5] and scene["camera"]["fov"] == 45
        quick = await s.frame(1, {"r": 1.0}, quality="preview")
        full = await s.frame(2, {"r": 1.0})
        bigger = await s.frame(3, {"r": 1.4})
        turned = await s.frame(4, {"r": 1.0}, camera={"eye": [4, 1, 3]})
        moved = await s.frame(5, {"r": 1.0, "cx": 1.5})  # a param of the scene's camera
        return quick, full, bigger, turned, moved

    quick, full, bigger, turned, moved = talk(served, body)
    assert (quick["width"], quick["height"]) == (16, 9) and quick["image"].shape == (9, 16, 3)
    assert (full["width"], full["height"], full["quality"]) == (64, 36, "full")
    assert full["image"].shape == (36, 64, 3) and full["engine"] == "tape" and full["id"] == 2
    # the frame is `render`'s picture, pixel for pixel (the 8-bit sRGB of image.write)
    rgba = render(load(SCENE), width=64, height=36, params={"r": 1.0}, engine="tape").rgba
    assert np.array_equal(full["image"], np.round(linear_to_srgb(rgba[..., :3]) * 255))
    assert np.abs(bigger["image"].astype(int) - full["image"]).max() > 50  # a param: new pixels
    assert not np.array_equal(turned["image"], full["image"])  # another camera
    assert turned["camera"]["eye"] == [4, 1, 3] and turned["camera"]["target"] == [0, 0, 0]
    assert moved["camera"]["eye"] == [1.5, 1.5, 5] and full["camera"]["eye"] == [0, 1.5, 5]
    assert not np.array_equal(moved["image"], full["image"])


def test_bad_messages_are_answered_and_the_connection_lives_on(served):
    bad = [
        "{not json",
        "[1, 2]",
        json.dumps({"type": "paint", "id": 1}),
        json.dumps({"type": "render"}),
        json.dumps({"type": "render", "id": "one"}),
        json.dumps({"type": "render", "id": 1, "quality": "best"}),
        json.dumps({"type": "render", "id": 1, "params": {"radius": 1}}),
        json.dumps({"type": "render", "id": 1, "params": {"r": "big"}}),
        json.dumps({"type": "render", "id": 1, "params": {"r": [1, 2]}}),
        json.dumps({"type": "render", "id": 1, "params": {"tint": [1, 2]}}),
        '{"type": "render", "id": 1, "params": {"r": NaN}}',
        json.dumps({"type": "render", "id": 1, "params": {"r": 1e300}}),
        json.dumps({"type": "render", "id": 1, "params": [1]}),
        json.dumps({"type": "render", "id": 1, "camera": {"eye": [0, 0]}}),
        json.dumps({"type": "render", "id": 1, "camera": {"zoom": 2}}),
        json.dumps({"type": "render", "id": 1, "camera": {"fov": "wide"}}),
        "x" * 70000,
    ]

    async def body(s, scene):
        said = []
        for text in bad:
            await s.send(text)
            said.append(await s.next())
        await s.ws.send_bytes(b"\x89PNG")
        said.append(await s.next())
        # a camera the protocol takes but that makes no picture: refused when it renders
        await s.send({"type": "render", "id": 7, "camera": {"eye": [0, 0, 0],
                                                            "target": [0, 0, 0]}})
        said.append(await s.next())
        await s.send({"type": "render", "id": 8, "camera": {"fov": 200}})
        said.append(await s.next())
        return said, await s.frame(9)

    said, frame = talk(served, body)
    assert all(m["type"] == "error" and m["text"] for m in said), said
    texts = [m["text"] for m in said]
    assert "not a JSON message" in texts[0] and "unknown message type" in texts[2]
    assert "its params are: `r`, `tint`, `cx`" in texts[6] and "`r` is a number" in texts[7]
    assert "a list of 3 numbers" in texts[9] and "NaN" in texts[10] and "finite" in texts[11]
    assert said[-2]["id"] == 7 and "no picture" in texts[-2] and said[-1]["id"] == 8
    assert frame["id"] == 9 and frame["image"].shape == (36, 64, 3)


def test_a_value_out_of_range_is_clamped_and_said(served):
    async def body(s, scene):
        await s.send({"type": "render", "id": 5, "params": {"r": 9}, "quality": "full"})
        note = await s.next()
        frame = await s.next()
        top = await s.frame(6, {"r": 1.5})
        return note, frame, top

    note, frame, top = talk(served, body)
    assert note["type"] == "error" and note["id"] == 5
    assert "outside its range 0.5 .. 1.5: clamped to 1.5" in note["text"]
    assert frame["type"] == "frame" and frame["params"]["r"] == [1.5]
    assert np.array_equal(frame["image"], top["image"])


def test_the_newest_request_is_always_answered(served):
    async def body(s, scene):
        for i in range(1, 7):
            await s.send({"type": "render", "id": i, "params": {"r": 0.5 + i / 10},
                          "quality": "full"})
        got = []
        while not got or got[-1]["id"] != 6:
            got.append(await s.next())
        return got

    got = talk(served, body)
    ids = [m["id"] for m in got]
    assert ids == sorted(ids) and ids[-1] == 6 and all(m["type"] == "frame" for m in got)


def test_a_progressive_request_gets_its_preview_then_its_full_frame(served, monkeypatch):
    # request 3 must be waiting when request 2's preview is done: 2's preview is held back
    # a moment (a tiny preview renders in a millisecond, before the next message is read)
    render = served.preview.render

    def slow(req):
        if req.id == 2 and req.quality == "preview":
            time.sleep(0.5)
        return render(req)

    monkeypatch.setattr(served.preview, "render", slow)

    async def body(s, scene):
        await s.send({"type": "render", "id": 1, "params": {"r": 0.9}, "quality": "progressive"})
        one = [await s.next(), await s.next()]
        # a newer request waiting when the preview is done: its full frame is skipped
        await s.send({"type": "render", "id": 2, "params": {"r": 1.0}, "quality": "progressive"})
        await s.send({"type": "render", "id": 3, "params": {"r": 1.1}, "quality": "progressive"})
        got = []
        while not got or (got[-1]["id"], got[-1]["quality"]) != (3, "full"):
            got.append(await s.next())
        return one, got

    one, got = talk(served, body)
    assert [(m["id"], m["quality"], m["width"]) for m in one] == [(1, "preview", 16),
                                                                 (1, "full", 64)]
    assert (2, "full") not in [(m["id"], m["quality"]) for m in got]
    assert [m["quality"] for m in got if m["id"] == 3] == ["preview", "full"]


def test_save_sends_the_scene_size_frame(served):
    async def body(s, scene):
        await s.send({"type": "save", "id": 3, "params": {"r": 1.2}, "camera": None})
        return await s.next()

    saved = talk(served, body)
    assert saved["type"] == "frame" and saved["quality"] == "save" and saved["id"] == 3
    assert saved["image"].shape == (36, 64, 3)


def test_hosts_and_origins_that_are_not_local_are_refused(served):
    p = served.port
    assert served.get("/", host="evil.example:%d" % p)[0] == 403  # DNS rebinding
    assert served.get("/", host="192.168.1.7")[0] == 403
    assert served.get("/", host="")[0] in (400, 403)
    assert served.get("/", host=f"localhost:{p}")[0] == 200
    assert served.get("/", host=f"[::1]:{p}")[0] == 200
    assert served.get("/", origin="http://evil.example")[0] == 403
    assert served.get("/", origin=f"http://127.0.0.1:{p + 1}")[0] == 403
    assert served.get("/", origin="null")[0] == 403
    assert served.get("/", origin=f"http://localhost:{p}")[0] == 200

    async def refused():
        async with aiohttp.ClientSession() as session:
            with pytest.raises(aiohttp.WSServerHandshakeError) as e:
                await session.ws_connect(f"http://127.0.0.1:{p}/ws",
                                         headers={"Origin": "http://evil.example"})
            return e.value.status
    assert asyncio.run(refused()) == 403

    async def scene(s, first):
        return first
    assert talk(served, scene, origin=f"http://127.0.0.1:{p}")["ok"]


def test_no_file_outside_the_scenes_folder(served):
    status, kind, body = served.get("/files/scene.sdf")
    assert status == 200 and body.decode() == SCENE
    for path in ("/files/../../../../etc/passwd", "/files/%2e%2e/%2e%2e/etc/passwd",
                 "/files/..%2f..%2f..%2fetc%2fpasswd", "/files/%2E%2E%5C..%5Cetc%5Cpasswd",
                 "/files//etc/passwd", "/files/link.sdf", "/../../etc/passwd",
                 "/static/../../../etc/passwd", "/files/notes.txt", "/files/missing.sdf"):
        status, _, body = served.get(path)
        assert status in (403, 404), (path, status)
        assert b"root:" not in body and b"sphere(1)" not in body


def test_edits_on_disk_reach_the_page(tmp_path, device):
    scene = tmp_path / "live.sdf"
    scene.write_text(SCENE)
    run = Running(scene)

    async def body(s, first):
        assert first["ok"]
        before = await s.frame(1)
        scene.write_text(SCENE.replace("sphere(r)", "sphere(r * 0.6)"))
        edited = await s.next(20)
        after = await s.frame(2)
        broken = SCENE.replace("box(0.5);", "box(0.5 +);")
        scene.write_text(broken)
        bad = await s.next(20)
        kept = await s.frame(3)  # the last good scene still renders
        scene.unlink()
        gone = await s.next(20)
        still = await s.frame(4)
        scene.write_text(SCENE)
        back = await s.next(20)
        return before, edited, after, bad, kept, gone, still, back

    try:
        before, edited, after, bad, kept, gone, still, back = talk(run, body)
    finally:
        run.close()
    assert edited["type"] == "scene" and edited["ok"] and "r * 0.6" in edited["source"]
    assert not np.array_equal(before["image"], after["image"])
    assert bad["type"] == "scene" and not bad["ok"] and bad["diagnostics"]
    d = bad["diagnostics"][0]
    assert d["line"] == 7 and d["col"] >= 1 and d["text"].startswith("live.sdf:7:")
    assert "box(0.5 +);" in bad["source"] and bad["params"]  # the last good params
    assert np.array_equal(kept["image"], after["image"])
    assert gone["type"] == "scene" and gone["gone"] and not gone["ok"]
    assert "gone" in gone["diagnostics"][0]["text"]
    assert np.array_equal(still["image"], after["image"])
    assert back["ok"] and not back["gone"] and back["diagnostics"] == []


def test_the_command_line(tmp_path, device):
    from sdflang.cli import main

    assert main(["serve", str(tmp_path / "missing.sdf")]) == 2
    scene = tmp_path / "cli.sdf"
    scene.write_text(SCENE)
    assert main(["serve", str(scene), "--set", "r=7", "--port", "0", "--engine", "tape"]) == 2
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "sdflang", "serve", str(scene), "--port", "0",
                             "--engine", "tape", "--set", "r=0.7"],
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 60
        line = ""
        while "serving" not in line and time.monotonic() < deadline:
            line = proc.stderr.readline()
        assert line.startswith(f"serving {scene} at http://127.0.0.1:"), line
        port = int(line.rsplit(":", 1)[1].strip().rstrip("/"))
        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
        conn.request("GET", "/")
        assert conn.getresponse().status == 200
        # a port in use is a usage error
        assert main(["serve", str(scene), "--port", str(port)]) == 2
    finally:
        proc.terminate()
        proc.wait(20)


def test_an_edit_of_an_import_reaches_the_page(tmp_path, device):
    (tmp_path / "lib").mkdir()
    part = tmp_path / "lib" / "part.sdf"
    part.write_text("def knob(s) = sphere(s);\n")
    scene = tmp_path / "main.sdf"
    scene.write_text('import "lib/part.sdf";\nrender(width = 32, height = 18);\nknob(1);\n')
    run = Running(scene)

    async def body(s, first):
        assert first["ok"]
        before = await s.frame(1)
        part.write_text("def knob(s) = box(s);\n")
        edited = await s.next(20)
        after = await s.frame(2)
        part.write_text("def knob(s) = box(s;\n")
        bad = await s.next(20)
        return before, edited, after, bad

    try:
        before, edited, after, bad = talk(run, body)
    finally:
        run.close()
    assert edited["type"] == "scene" and edited["ok"]
    assert not np.array_equal(before["image"], after["image"])
    assert not bad["ok"] and bad["diagnostics"][0]["line"] is None  # not in main.sdf's text
    assert "part.sdf:1:" in bad["diagnostics"][0]["text"]
