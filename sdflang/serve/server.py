"""`sdflang serve`: the preview page's server (docs/serve.md).

An aiohttp application on 127.0.0.1 (unless --host says otherwise): GET / is the page, GET
/static/NAME its three files (sdflang/serve/page/), GET /files/PATH the text of a scene file
(.sdf) inside the scene's folder, and /ws the WebSocket of the protocol (protocol.py).

Every request passes `guard`: its Host header must be a local name (or the --host given) — a
page of another site that rebinds its DNS name to 127.0.0.1 sends its own name and is refused —
and an Origin header, when there is one, must be this server's own origin (a page of another
site cannot open the WebSocket).

Frames are rendered in one worker thread (the event loop stays free) by the loaded scene's
live.Engines (the tape at once, the compiled program built beside it). Each client has one
pending request: a request that arrives while that client's frame renders replaces the one
waiting, so a drag renders the newest position and never a queue of old ones. Reloads (a save
of the scene or an import, found by watchfiles) run in the same thread between frames.
"""
from __future__ import annotations

import asyncio
import dataclasses
import contextlib
import ipaddress
import io
import json
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from aiohttp import WSMsgType, web

from .. import diagnostics as dg
from . import protocol

PAGE = Path(__file__).resolve().parent / "page"
STATIC = {"index.html": "text/html", "app.js": "text/javascript", "style.css": "text/css"}
LOCAL_NAMES = ("127.0.0.1", "localhost", "::1")
WILDCARDS = ("0.0.0.0", "::", "")
INTERACTIVE = 640  # the full frame of the page fits in INTERACTIVE x INTERACTIVE pixels
PREVIEW = 4  # the preview frame is 1/PREVIEW of the full frame's width and height
WATCH_DEBOUNCE_MS = 60


def encode_png(rgba: np.ndarray, display: bool = False) -> bytes:
    """8-bit sRGB PNG bytes of a linear (H, W, 4) frame: the pixels `image.write` writes for a
    .png (a frame of the page equals `sdflang render` of it), compressed for speed."""
    from PIL import Image

    from ..image import linear_to_srgb

    rgb = np.clip(rgba[..., :3], 0.0, 1.0) if display else linear_to_srgb(rgba[..., :3])
    pixels = np.round(rgb * 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(pixels), "RGB").save(buf, "PNG", compress_level=1)
    return buf.getvalue()


def _host_name(host_header: str) -> str:
    """The name of a Host header without its port ('[::1]:80' -> '::1')."""
    h = host_header.strip().lower()
    if h.startswith("["):
        return h[1:h.find("]")] if "]" in h else h
    return h.rsplit(":", 1)[0] if h.count(":") == 1 else h


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


def _url_host(name: str) -> str:
    return f"[{name}]" if ":" in name else name


class Loaded:
    """What the server shows: the last good scene and its engines, and the file's present
    state (its text, its diagnostics, or that it is gone)."""

    def __init__(self, scene=None, engines=None, source: str = "", diagnostics=(),
                 gone: bool = False, warnings=()):
        self.scene = scene
        self.engines = engines
        self.source = source
        self.diagnostics = list(diagnostics)  # protocol.diagnostic dicts: the errors
        self.warnings = list(warnings)  # of a good scene
        self.gone = gone

    @property
    def ok(self) -> bool:
        return self.scene is not None and not self.diagnostics


class Client:
    def __init__(self, ws):
        self.ws = ws
        self.pending: protocol.Request | None = None
        self.wake = asyncio.Event()
        self.lock = asyncio.Lock()  # a frame's JSON and its PNG go out together

    async def send(self, text: str, data: bytes | None = None) -> None:
        async with self.lock:
            with contextlib.suppress(ConnectionError, RuntimeError):
                await self.ws.send_str(text)
                if data is not None:
                    await self.ws.send_bytes(data)


class Preview:
    """The server of one scene (see the module's text)."""

    def __init__(self, path, name: str | None = None, sets: dict | None = None,
                 engine: str | None = None, device: str | None = None, import_path=(),
                 host: str = "127.0.0.1", port: int = 8765):
        self.path = Path(path)
        self.name = name or str(path)
        self.sets = dict(sets or {})
        self.engine = engine
        self.device = device
        self.import_path = tuple(import_path)
        self.host = host
        self.port = port
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="sdflang-serve")
        self.clients: set[Client] = set()
        self.state = Loaded()
        self.signature = None  # the watched files' contents when last loaded
        self.reloads = 0
        self._runner: web.AppRunner | None = None
        self._watch_task: asyncio.Task | None = None
        self._watched_dirs: tuple = ()

    # ------------------------------------------------------------------ loading (worker)
    def _files(self) -> list[Path]:
        out = [self.path.resolve()]
        if self.state.scene is not None:
            out += [Path(f).resolve() for f in self.state.scene.files[1:]]
        return out

    def _signature(self, files) -> tuple:
        sig = []
        for f in files:
            try:
                sig.append((str(f), f.read_bytes()))
            except OSError:
                sig.append((str(f), None))
        return tuple(sig)

    def load(self) -> bool:
        """(Re)load the scene (in the worker thread): whether the page has news (the files
        changed since the last load)."""
        from ..frontend import load
        from ..live import Engines
        from ..opencl.program import EngineError
        from ..opencl.runtime import DeviceError

        old = self.state
        sig = self._signature(self._files())
        if sig == self.signature:
            return False
        self.signature = sig
        self.reloads += 1
        if not self.path.exists():
            text = (f"{self.name}: the file is gone (deleted or moved away): the last image "
                    f"stays, and the page follows the file again when it is back")
            self.state = Loaded(old.scene, old.engines, old.source,
                                [{"line": None, "col": None, "file": self.name, "text": text}],
                                gone=True)
            return True
        try:
            source = self.path.read_text(encoding="utf-8", errors="replace")
        except OSError:
            source = ""
        try:
            scene = load(self.path, name=self.name, import_path=self.import_path)
            if scene.root is None:
                raise dg.SdfError([dg.TypeErr(None, f"{self.name} has no shapes to render")])
            engines = Engines(scene, device=self.device, engine=self.engine)
        except dg.SdfError as e:
            diags = [protocol.diagnostic(d, self.name) for d in e.diagnostics]
            self.state = Loaded(old.scene, old.engines, source, diags)
            return True
        except (EngineError, DeviceError) as e:
            diags = [{"line": None, "col": None, "file": None, "text": f"sdflang: {e}"}]
            self.state = Loaded(old.scene, old.engines, source, diags)
            return True
        if old.engines is not None:
            old.engines.close()
        self.state = Loaded(scene, engines, scene.source.text, (),
                            warnings=[protocol.diagnostic(w, self.name) for w in scene.warnings])
        self.signature = self._signature(self._files())  # the imports are known now
        return True

    # ------------------------------------------------------------------ frames (worker)
    def _values(self, scene, asked: dict) -> dict:
        """The --set values that still fit the scene, then the request's."""
        out = {}
        for name, v in self.sets.items():
            p = scene.params.get(name)
            if p is None:
                continue
            v = tuple(np.atleast_1d(np.asarray(v, dtype=np.float64)).tolist())
            if len(v) == p.dim and (p.lo is None or all(lo <= x <= hi for x, lo, hi in
                                                       zip(v, p.lo, p.hi))):
                out[name] = v
        out.update(asked)
        return out

    def sizes(self, scene, quality: str) -> tuple[int, int, int]:
        """(width, height, aa) of a frame: save: the scene's render size and aa; full: that
        size fitted in INTERACTIVE x INTERACTIVE, one sample a pixel; preview: 1/PREVIEW of
        the full one's sides."""
        st = scene.settings.render
        w, h = int(st.width), int(st.height)
        if quality == "save":
            return w, h, int(st.aa)
        k = min(1.0, INTERACTIVE / w, INTERACTIVE / h)
        w, h = max(1, round(w * k)), max(1, round(h * k))
        if quality == "preview":
            w, h = max(1, round(w / PREVIEW)), max(1, round(h / PREVIEW))
        return w, h, 1

    def render(self, req: protocol.Request) -> tuple[dict, bytes]:
        """A frame for `req` (in the worker thread): its `frame` message and PNG bytes.
        SdfError and the OpenCL errors go up (the caller turns them into `error`)."""
        from ..shading import flat_view, vec
        from ..ir import eval_sym

        st = self.state
        scene, engines = st.scene, st.engines
        if scene is None:
            raise LookupError("the scene has no good version yet: nothing to render")
        values = scene.param_values(self._values(scene, req.params))
        flat = flat_view(scene) is not None
        seen = scene.with_camera(**req.camera) if req.camera and not flat else scene
        w, h, aa = self.sizes(scene, req.quality)
        t0 = time.perf_counter()
        r = engines.render(values, scene=seen, width=w, height=h, aa=aa)
        png = encode_png(r.rgba, r.display)
        ms = (time.perf_counter() - t0) * 1000
        cam = seen.settings.camera
        memo: dict = {}
        camera = None if flat else {
            **{k: vec(cam[k], values, memo).tolist() for k in ("eye", "target", "up")},
            "fov": float(eval_sym(cam["fov"], values, memo))}
        h, w = r.rgba.shape[:2]
        meta = {"type": "frame", "id": req.id, "quality": req.quality, "engine": r.engine,
                "width": w, "height": h, "ms": round(ms, 2), "camera": camera,
                "params": {k: v.tolist() for k, v in values.items()}}
        return meta, png

    # ------------------------------------------------------------------ messages
    def scene_message(self) -> str:
        from ..shading import flat_view, vec
        from ..ir import eval_sym

        st = self.state
        scene = st.scene
        msg = {"type": "scene", "file": Path(self.name).name, "path": self.name,
               "source": st.source, "diagnostics": st.diagnostics, "warnings": st.warnings, "ok": st.ok,
               "gone": st.gone, "reload": self.reloads, "params": [], "camera": None,
               "dim": None, "flat": False, "engine": None, "size": None}
        if scene is not None:
            try:
                values = scene.param_values(self._values(scene, {}))
            except dg.SdfError:
                values = scene.param_values()
            flat = flat_view(scene) is not None
            cam = scene.settings.camera
            memo: dict = {}
            msg.update(params=protocol.param_list(scene, values), dim=scene.dim, flat=flat,
                       engine=st.engines.engine if st.engines else None,
                       size=list(self.sizes(scene, "full")[:2]),
                       camera=None if flat else {
                           **{k: vec(cam[k], values, memo).tolist()
                              for k in ("eye", "target", "up")},
                           "fov": float(eval_sym(cam["fov"], values, memo))})
        return json.dumps(msg)

    async def broadcast_scene(self) -> None:
        text = self.scene_message()
        await asyncio.gather(*(c.send(text) for c in list(self.clients)))

    # ------------------------------------------------------------------ HTTP
    def host_ok(self, header: str | None) -> bool:
        if not header:
            return False
        name = _host_name(header)
        if name in LOCAL_NAMES or name == self.host.lower():
            return True
        return self.host in WILDCARDS and _is_ip(name)  # IP literals cannot be rebound

    def origin_ok(self, origin: str, host_header: str) -> bool:
        allowed = {f"http://{_url_host(n)}:{self.port}" for n in LOCAL_NAMES}
        if self.host not in WILDCARDS:
            allowed.add(f"http://{_url_host(self.host.lower())}:{self.port}")
        elif _is_ip(_host_name(host_header)):
            allowed.add(f"http://{host_header.strip().lower()}")
        return origin.strip().lower() in allowed

    @web.middleware
    async def guard(self, request, handler):
        host = request.headers.get("Host")
        if not self.host_ok(host):
            return web.Response(status=403, text="403: not a local Host (sdflang serve "
                                "answers 127.0.0.1 and localhost)\n")
        origin = request.headers.get("Origin")
        if origin is not None and not self.origin_ok(origin, host):
            return web.Response(status=403, text="403: a page of another origin\n")
        resp = await handler(request)
        resp.headers.setdefault("Cache-Control", "no-store")
        resp.headers.setdefault("X-Content-Type-Options", "nosniff")
        resp.headers.setdefault("Referrer-Policy", "no-referrer")
        return resp

    async def no_icon(self, request):
        return web.Response(status=204)

    async def page(self, request):
        return await self.static_file("index.html")

    async def static(self, request):
        name = request.match_info["name"]
        if name not in STATIC:
            raise web.HTTPNotFound(text="404: not a file of the page\n")
        return await self.static_file(name)

    async def static_file(self, name: str):
        body = (PAGE / name).read_bytes()
        resp = web.Response(body=body, content_type=STATIC[name], charset="utf-8")
        if name == "index.html":
            resp.headers["Content-Security-Policy"] = (
                "default-src 'self'; img-src 'self' blob: data:; connect-src 'self'; "
                "frame-ancestors 'none'; base-uri 'none'; form-action 'none'")
            resp.headers["X-Frame-Options"] = "DENY"
        return resp

    async def files(self, request):
        """The text of one .sdf file inside the scene's folder (symlinks resolved first):
        403 for a path that leads outside it, 404 for no such scene file."""
        rel = request.match_info["path"]
        folder = self.path.resolve().parent
        try:
            target = (folder / rel).resolve()
        except (OSError, RuntimeError, ValueError):
            raise web.HTTPNotFound() from None
        if not target.is_relative_to(folder):
            raise web.HTTPForbidden(text="403: outside the scene's folder\n")
        if target.suffix.lower() != ".sdf" or not target.is_file():
            raise web.HTTPNotFound(text="404: no such scene file in the scene's folder\n")
        try:
            body = target.read_bytes()
        except OSError:
            raise web.HTTPNotFound() from None
        return web.Response(body=body, content_type="text/plain", charset="utf-8")

    # ------------------------------------------------------------------ WebSocket
    async def websocket(self, request):
        ws = web.WebSocketResponse(max_msg_size=4 * protocol.MAX_MESSAGE, heartbeat=30)
        await ws.prepare(request)
        client = Client(ws)
        self.clients.add(client)
        worker = asyncio.create_task(self._frames(client))
        try:
            await client.send(self.scene_message())
            async for msg in ws:
                if msg.type == WSMsgType.TEXT:
                    await self._request(client, msg.data)
                elif msg.type == WSMsgType.BINARY:
                    await client.send(protocol.error("the server takes JSON text messages, "
                                                     "not binary ones"))
                elif msg.type == WSMsgType.ERROR:
                    break
        finally:
            worker.cancel()
            self.clients.discard(client)
        return ws

    async def _request(self, client: Client, text: str) -> None:
        scene = self.state.scene
        try:
            req = protocol.parse(text, scene.params if scene is not None else {})
        except protocol.ProtocolError as e:
            await client.send(protocol.error(e.text, e.id))
            return
        except Exception as e:  # noqa: BLE001 - a message never ends the connection
            await client.send(protocol.error(f"bad message: {type(e).__name__}: {e}"))
            return
        for note in req.notes:
            await client.send(protocol.error(note, req.id))
        client.pending = req  # the newest request only: one waiting is dropped
        client.wake.set()

    async def _frames(self, client: Client) -> None:
        loop = asyncio.get_running_loop()
        while True:
            await client.wake.wait()
            client.wake.clear()
            req, client.pending = client.pending, None
            if req is None:
                continue
            # progressive: the preview, then the full frame unless a newer request is waiting
            # (it renders instead: a drag shows previews, its end the full frame)
            steps = ["preview", "full"] if req.quality == "progressive" else [req.quality]
            for quality in steps:
                if quality == "full" and client.pending is not None:
                    break
                try:
                    meta, png = await loop.run_in_executor(
                        self.pool, self.render, dataclasses.replace(req, quality=quality))
                except asyncio.CancelledError:
                    raise
                except dg.SdfError as e:
                    text = "\n".join(d.render() for d in e.diagnostics)
                    await client.send(protocol.error(text, req.id))
                    break
                except Exception as e:  # noqa: BLE001 - OpenCL, a scene with no image: said
                    await client.send(protocol.error(f"cannot render: {e}", req.id))
                    break
                await client.send(json.dumps(meta), png)

    # ------------------------------------------------------------------ watching
    def _dirs(self) -> tuple:
        return tuple(sorted({str(f.parent) for f in self._files() if f.parent.is_dir()}))

    async def _watch(self) -> None:
        """Reload on every change of a watched file (the scene's and its imports'), watching
        their folders (not below them), so that a file replaced by a rename, deleted and
        written again is seen; the folders follow the imports."""
        import watchfiles

        loop = asyncio.get_running_loop()
        while True:
            dirs = self._dirs()
            self._watched_dirs = dirs
            if not dirs:  # the scene's folder itself is gone: look again later
                await asyncio.sleep(0.5)
                continue
            watched = {str(f) for f in self._files()}
            try:
                async for changes in watchfiles.awatch(
                        *dirs, debounce=WATCH_DEBOUNCE_MS, step=20, recursive=False,
                        watch_filter=None):
                    if not any(p in watched or str(Path(p).resolve()) in watched
                               for _, p in changes):
                        continue
                    if await loop.run_in_executor(self.pool, self.load):
                        await self.broadcast_scene()
                    if self._dirs() != dirs:
                        break  # the imports moved: watch their folders
                    watched = {str(f) for f in self._files()}
            except asyncio.CancelledError:
                raise
            except Exception:  # noqa: BLE001 - a folder went away under the watcher: again
                await asyncio.sleep(0.5)
                with contextlib.suppress(Exception):
                    if await loop.run_in_executor(self.pool, self.load):
                        await self.broadcast_scene()

    # ------------------------------------------------------------------ running
    def app(self) -> web.Application:
        app = web.Application(middlewares=[self.guard])
        app.router.add_get("/", self.page)
        app.router.add_get("/static/{name}", self.static)
        app.router.add_get("/files/{path:.*}", self.files)
        app.router.add_get("/ws", self.websocket)
        app.router.add_get("/favicon.ico", self.no_icon)
        return app

    async def start(self) -> int:
        """Load the scene, listen and watch: the port listened on."""
        loop = asyncio.get_running_loop()
        await loop.run_in_executor(self.pool, self.load)
        self._runner = web.AppRunner(self.app(), access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host or None, self.port)
        await site.start()
        sockets = getattr(site._server, "sockets", None) or []
        if sockets:
            self.port = sockets[0].getsockname()[1]
        self._watch_task = asyncio.create_task(self._watch())
        return self.port

    async def stop(self) -> None:
        if self._watch_task is not None:
            self._watch_task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await self._watch_task
        for c in list(self.clients):
            with contextlib.suppress(Exception):
                await c.ws.close()
        if self._runner is not None:
            await self._runner.cleanup()
        if self.state.engines is not None:
            self.state.engines.close()
        self.pool.shutdown(wait=False, cancel_futures=True)

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in WILDCARDS else _url_host(self.host)
        return f"http://{host}:{self.port}/"
