"""Frames, bands of one frame and a field's evaluations on Dask workers (docs/cluster.md).

`Cluster(scheduler=ADDRESS)` connects to a running Dask distributed scheduler;
`Cluster(workers=N)` starts N local worker processes on the loopback interface for the job and
stops them at the end. What travels to the workers is plain data: the scene's text and the texts
of the files it imports (a *bundle*: their paths relative to the folder that holds them all),
param values, render-setting overrides and, for a field, points or brick origins. The tasks are
the module-level functions of this module (`render_task`, `field_task`), which Dask names by
module and name: no code object made on the client is ever sent. A worker writes the bundle in
a private temporary folder with the same layout, loads it (sdflang.load, its imports allowed
from that folder only), removes the folder and keeps the loaded scene per bundle digest for the
rest of its life: it loads and builds once (its OpenCL runtime keeps the programs).

Jobs, each identical to the serial run on the same engine (byte for byte for PNG):
- `render_frames`: an animation's frames, one task each (render.render on the worker);
- `render_bands`: one frame cut in row bands (render(rows=...): each band the frame's own
  pixels), put together on the client;
- `ClusterField`: a `field.Field` whose distance, colour, gradient and lattice calls are cut in
  chunks evaluated on the workers (an OpenCLField of the same scene and params there); a
  small call is evaluated on the client's own OpenCLField. A mesh or contour made with it is
  the serial one.

The engine: `cluster_engine` turns `auto` into the engine every worker uses, decided on the
client from the scene alone (compiled, unless the scene is too big to compile well or the
tape cannot hold it): a serial run with that `--engine` is the identical reference (a serial
`auto` run may begin on the tape and agrees within the differential bars). Results are
identical when the workers run the same sdflang and the same OpenCL device (PoCL version, CPU
vector width) as the reference.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import math
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from . import __version__, diagnostics as dg
from .field import GRADIENT_POINTS, Field

INSTALL = "pip install 'sdflang[cluster]'"
CONNECT_TIMEOUT_S = 10.0  # how long a scheduler may take to answer (--scheduler)
IN_FLIGHT = 4  # tasks submitted per worker at a time (Cluster.each)


class ClusterError(Exception):
    """The cluster cannot be used: Dask is not installed, the scheduler does not answer, a
    scene cannot travel. The message is for the user (a usage error)."""


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ClusterError(f"--scheduler and --workers need Dask's distributed scheduler: "
                           f"{INSTALL}") from None
    return distributed


# ---------------------------------------------------------------------------- the bundle
_IMPORT = re.compile(r'\bimport\s*"([^"\n]*)"')


def bundle_of(scene) -> dict:
    """The scene as plain data for the workers: {"main": its path relative to `root`, "name":
    the name diagnostics show, "files": {relative path: text} (the scene's, then its
    imports'), "digest": sha256 of it all and of sdflang's version}. Paths are relative to the
    innermost folder that holds every file, so that each import (written relative to the file
    that imports it) finds the same file on the worker. A scene given as text (no file) is put
    in the working directory, where its imports are found. ClusterError for an import written
    as an absolute path (it could not be moved)."""
    paths = [Path(p) for p in scene.files]
    main_text = scene.source.text
    if not paths or not _is_scene_file(scene):
        main = Path(os.path.realpath(Path.cwd())) / ".sdflang-scene.sdf"
        paths = [main, *paths]
    texts = [main_text] + [Path(p).read_bytes().decode("utf-8") for p in paths[1:]]
    for p, text in zip(paths, texts):
        for written in _IMPORT.findall(_code_only(text)):
            if os.path.isabs(written):
                raise ClusterError(f"{p.name} imports `{written}`, an absolute path, which "
                                   f"cannot travel to the workers: write it relative to "
                                   f"{p.name}")
    root = Path(os.path.commonpath([str(p.parent) for p in paths]))
    files = {p.relative_to(root).as_posix(): t for p, t in zip(paths, texts)}
    main_rel = paths[0].relative_to(root).as_posix()
    blob = json.dumps([__version__, main_rel, scene.source.name, sorted(files.items())])
    return {"main": main_rel, "name": scene.source.name, "files": files,
            "digest": hashlib.sha256(blob.encode()).hexdigest()}


def _is_scene_file(scene) -> bool:
    """Whether the scene was read from its file (scene.files[0]), not given as text."""
    try:
        text = Path(scene.files[0]).read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError):
        return False
    return text.removeprefix("\ufeff") == scene.source.text


def _code_only(text: str) -> str:
    """`text` without its comments (an import in a comment is no import)."""
    return re.sub(r"//[^\n]*|/\*.*?\*/", "", text, flags=re.S)


_SCENES: dict = {}  # on a worker: bundle digest -> the loaded Scene
_FIELDS: dict = {}  # on a worker: (digest, values, engine, device) -> OpenCLField
KEEP_FIELDS = 8  # the fields (one per param values) a worker keeps


def scene_of(bundle: dict):
    """The bundle's scene, loaded once per process (a worker's cache)."""
    scene = _SCENES.get(bundle["digest"])
    if scene is not None:
        return scene
    from . import cachedir
    from .frontend import load

    cachedir.quiet_notes(True)  # a worker's notes would go to its log only
    tmp = Path(tempfile.mkdtemp(prefix="sdflang-bundle-")).resolve()
    try:
        for rel, text in bundle["files"].items():
            path = tmp / rel
            if tmp not in path.resolve().parents:
                raise ValueError(f"a bundle's path `{rel}` leaves its folder")
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding="utf-8", newline="")
        scene = load(tmp / bundle["main"], name=bundle["name"], import_path=[tmp])
        outside = [p for p in scene.files if tmp not in Path(p).parents]
        if outside:
            raise dg.SdfError([dg.UsageErr(None, f"the scene read {outside[0]}, which is not "
                                           f"in the bundle sent to the worker")])
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    _SCENES[bundle["digest"]] = scene
    return scene


def cluster_engine(scene, requested: str | None) -> str:
    """The engine every worker uses for `requested` (auto, compiled or tape): auto is the
    compiled engine unless the scene is too big to compile well (program.small_enough) or
    the tape cannot hold it either way: decided from the scene alone, so that every frame and
    every band of a job runs on the same engine: auto's own rule (program.engine_for) for
    a job of unbounded work, which a cluster's is meant to be. EngineError for an engine
    that cannot run the scene."""
    from .opencl.program import engine_for

    return engine_for(scene, requested, work=math.inf)


# ---------------------------------------------------------------------------- worker tasks
def render_task(bundle: dict, params: dict, overrides: dict, engine: str, device,
                rows, aov: bool, view: str) -> dict:
    """On a worker: a frame (or the band `rows` of one) of the bundle's scene with the param
    values `params` and render-setting `overrides`, as plain data: {"rgba", "aov" (or None),
    "seconds", "device", "engine", "display"}."""
    from .render import render

    scene = scene_of(bundle)
    r = render(scene, params=params, backend="opencl", aov=aov, device=device, view=view,
               engine=engine, rows=None if rows is None else tuple(rows), **overrides)
    return {"rgba": r.rgba, "aov": r.aov, "seconds": r.seconds, "device": r.device,
            "engine": r.engine, "display": r.display}


def _field(bundle: dict, values: dict, engine: str, device):
    """The worker's OpenCLField of the bundle's scene with `values` on `engine` (kept)."""
    from .opencl.field import OpenCLField

    key = (bundle["digest"], json.dumps(sorted(values.items())), engine, device)
    field = _FIELDS.get(key)
    if field is None:
        scene = scene_of(bundle)
        field = OpenCLField(scene, scene.param_values(values), device=device, engine=engine)
        while len(_FIELDS) >= KEEP_FIELDS:
            _FIELDS.pop(next(iter(_FIELDS)))
        _FIELDS[key] = field
    return field


FIELD_CALLS = ("distance", "color", "gradient", "lattice")


def field_task(bundle: dict, values: dict, engine: str, device, what: str, data,
               h: float = 0.0, n: int = 0):
    """On a worker: the field's `what` (distance, color, gradient at the points `data`; or
    lattice: the bricks of n^dim points at origins `data`, step h) as a float32 array."""
    if what not in FIELD_CALLS:
        raise ValueError(f"a field task computes one of {', '.join(FIELD_CALLS)}, not {what!r}")
    field = _field(bundle, values, engine, device)
    if what == "lattice":
        return field.lattice(data, h, n)
    return getattr(field, what)(data)


# ---------------------------------------------------------------------------- the cluster
class Cluster:
    """A Dask client for one job: connected to the scheduler at `scheduler`, or to a local
    cluster of `workers` processes (one thread each, on 127.0.0.1, no dashboard) started here
    and stopped by close(). ClusterError when Dask is missing or the scheduler does not answer
    within `timeout` seconds."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 timeout: float = CONNECT_TIMEOUT_S):
        if (scheduler is None) == (workers is None):
            raise ClusterError("give either a scheduler's address or a number of workers")
        distributed = _distributed()
        import logging

        import dask

        self._local = None
        # the job's own errors come back as exceptions: Dask's log lines (a heartbeat that
        # meets a scheduler closing, a worker restarted) would only be noise on the terminal
        self._logger = logging.getLogger("distributed")
        self._level = self._logger.level
        self._logger.setLevel(logging.CRITICAL)
        # no warnings about a busy event loop: a worker's OpenCL call holds it on purpose
        self._quiet = dask.config.set({"distributed.admin.tick.limit": "1h"})
        try:
            if scheduler is not None:
                try:
                    _probe(scheduler, timeout)
                    self.client = distributed.Client(scheduler, timeout=f"{timeout}s",
                                                     set_as_default=False)
                except Exception as e:  # noqa: BLE001 - whatever answered, it is no scheduler
                    raise ClusterError(f"cannot reach the Dask scheduler at {scheduler}: "
                                       f"{_reason(e)}") from None
                try:  # a scheduler without workers would hold the job's tasks for ever
                    self.client.wait_for_workers(1, timeout=timeout)
                except Exception:  # noqa: BLE001 - TimeoutError, or the scheduler gone
                    self.client.close()
                    raise ClusterError(f"the Dask scheduler at {scheduler} has no workers "
                                       f"(none came within {timeout:g} s): start some with "
                                       f"`dask worker {scheduler}`") from None
            else:
                if workers < 1:
                    raise ClusterError(f"--workers takes 1 or more, not {workers}")
                try:
                    with _quiet_children():
                        self._local = distributed.LocalCluster(
                            n_workers=workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address=None,
                            silence_logs=logging.CRITICAL, worker_dashboard_address=None,
                            preload=[__name__],
                            # its HTTP server (health, metrics) too: loopback, any free port
                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
                except (OSError, RuntimeError, TimeoutError) as e:
                    raise ClusterError(f"cannot start {workers} local Dask workers: "
                                       f"{_reason(e)}") from None
                self.client = distributed.Client(self._local, set_as_default=False)
        except BaseException:
            self._close_local()
            self._restore()
            raise

    @property
    def workers(self) -> int:
        """The workers the scheduler knows now (at least 1: the tasks wait for one)."""
        return max(1, len(self.client.scheduler_info(n_workers=-1).get("workers", {})))

    def each(self, fn, calls: list, weights=None, progress=None):
        """Yield (i, fn(*calls[i])) as the workers finish them, in any order; `progress(done,
        total)` after each (`weights`: each call's share, default 1). At most IN_FLIGHT tasks
        a worker are submitted at a time (a job of many frames holds a few frames' memory on
        the workers and the scheduler, not all of them), each released once it is back. A
        task's error is raised here; then, as on Ctrl-C or when the caller stops early, the
        rest are cancelled."""
        distributed = _distributed()
        weights = weights or [1] * len(calls)
        total, done = sum(weights), 0
        window = IN_FLIGHT * self.workers
        pending: dict = {}  # key -> (i, future): submitted, not yet back
        queue = distributed.as_completed([], loop=self.client.loop)
        nxt = 0

        def submit():
            nonlocal nxt
            while nxt < len(calls) and len(pending) < window:
                f = self.client.submit(fn, *calls[nxt], pure=False)
                pending[f.key] = (nxt, f)
                queue.add(f)
                nxt += 1

        try:
            submit()
            while pending:
                f = next(queue)
                i, _ = pending.pop(f.key)
                try:
                    result = f.result()
                except (distributed.KilledWorker, distributed.comm.CommClosedError,
                        OSError) as e:  # not the scene's: the cluster's
                    raise ClusterError(f"the cluster failed: {_reason(e)}") from None
                f.release()
                del f
                submit()
                done += weights[i]
                if progress is not None:
                    progress(done, total)
                yield i, result
        finally:
            if pending:
                self.client.cancel([f for _, f in pending.values()])

    def map(self, fn, calls: list, weights=None, progress=None) -> list:
        """fn(*args) for each args of `calls`, on the workers: their results in order (each)."""
        results: list = [None] * len(calls)
        for i, r in self.each(fn, calls, weights, progress):
            results[i] = r
        return results

    def close(self) -> None:
        try:
            self.client.close()
        except Exception:  # noqa: BLE001 - a scheduler gone already
            pass
        self._close_local()
        self._restore()

    def _restore(self) -> None:
        self._quiet.__exit__(None, None, None)
        self._logger.setLevel(self._level)

    def _close_local(self) -> None:
        if self._local is not None:
            try:
                self._local.close()
            except Exception:  # noqa: BLE001 - workers gone already
                pass
            self._local = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class _quiet_children:
    """While local workers are started: stderr (fd 2) is /dev/null, which the processes started
    meanwhile keep. A Ctrl-C on the terminal reaches the whole process group: a worker still
    starting would print its traceback (a started one ignores it: dask_setup), and Dask's
    own lines are noise on a user's terminal; the job's errors come back to the client."""

    def __enter__(self):
        sys.stderr.flush()
        self._saved = os.dup(2)
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 2)
        os.close(null)

    def __exit__(self, *exc):
        os.dup2(self._saved, 2)
        os.close(self._saved)
        return False


def dask_setup(worker) -> None:
    """A local worker's preload (Cluster(workers=N)): the terminal's Ctrl-C is for the
    client, which stops the workers; sdflang's modules loaded before the first task."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    importlib.import_module(__package__ + ".render")  # now rather than in the first task


def _probe(address: str, timeout: float) -> None:
    """One plain TCP connection to a tcp:// scheduler's address (ConnectionRefusedError at
    once when nothing listens there: Dask's client would retry until its timeout)."""
    import socket

    from distributed.comm.addressing import parse_address, parse_host_port

    scheme, where = parse_address(address)
    if scheme != "tcp":
        return
    host, port = parse_host_port(where)
    socket.create_connection((host, port), timeout=timeout).close()


def _reason(e: BaseException) -> str:
    text = str(e).strip() or type(e).__name__
    return text.splitlines()[0]


# ---------------------------------------------------------------------------- jobs
def _plain(values: dict) -> dict:
    """Param values as plain data: name -> float or tuple of floats."""
    out = {}
    for k, v in (values or {}).items():
        a = np.atleast_1d(np.asarray(v, dtype=np.float64)).tolist()
        out[k] = a[0] if len(a) == 1 else tuple(a)
    return out


def _rendered(scene, values: dict, overrides: dict, view: str, parts: list, rows_of=None):
    """A render.Rendered of the worker results `parts` (one frame, or its bands in order)."""
    from .render import Rendered, merged_settings

    aa = overrides.get("aa") if view == "beauty" else 1
    st = merged_settings(scene, values, **{**overrides, "aa": aa})
    rgba = parts[0]["rgba"] if len(parts) == 1 else np.concatenate([p["rgba"] for p in parts])
    aovs = [p["aov"] for p in parts]
    aov = None if aovs[0] is None else (aovs[0] if len(parts) == 1 else np.concatenate(aovs))
    first = parts[0]
    return Rendered(rgba, aov, sum(p["seconds"] for p in parts), first["device"], st,
                    first["display"], first["engine"])


def checked(scene, params, overrides, view):
    """The checked param values (SdfError) and the resolved settings, on the client, before
    any task is sent."""
    from .render import merged_settings

    values = scene.param_values(params)
    st = merged_settings(scene, values, **{**overrides,
                                           "aa": overrides.get("aa") if view == "beauty" else 1})
    return values, st


def iter_frames(cluster: Cluster, scene, frames: list, engine: str | None = None,
                device: str | None = None, progress=None, aov: bool = False,
                view: str = "beauty", **overrides):
    """The frames of an animation (`frames`: one dict of param values each) rendered on the
    cluster, a task per frame: (k, render.Rendered) as each comes back, in any order.
    `overrides`: render settings (width, height, aa, ...); `progress(done, total)` in
    samples. SdfError for a bad value and EngineError for an engine that cannot run the
    scene, both found here before any task is sent."""
    scene._need_root()
    engine = cluster_engine(scene, engine)
    bundle = bundle_of(scene)
    calls, weights, known = [], [], []
    for params in frames:
        values, st = checked(scene, params, overrides, view)
        known.append(values)
        calls.append((bundle, _plain(params), dict(overrides), engine, device, None, aov, view))
        weights.append(st.width * st.height * st.aa ** 2)
    for k, part in cluster.each(render_task, calls, weights, progress):
        yield k, _rendered(scene, known[k], overrides, view, [part])


def render_frames(cluster: Cluster, scene, frames: list, engine: str | None = None,
                  device: str | None = None, progress=None, aov: bool = False,
                  view: str = "beauty", **overrides) -> list:
    """iter_frames' frames as a list of render.Rendered in the frames' order."""
    out: list = [None] * len(frames)
    for k, r in iter_frames(cluster, scene, frames, engine, device, progress, aov, view,
                            **overrides):
        out[k] = r
    return out


BAND_PIXELS = 1 << 19  # about the samples of one band's task
BAND_ROWS = 16  # a band's height is a multiple of it (the tracer's packets' rows divide it)


def bands(height: int, width: int, aa: int, workers: int) -> list:
    """The row bands (y0, y1) a frame is cut in: at least two a worker (a dead worker's share
    is small, and the last tasks balance), about BAND_PIXELS samples each."""
    want = max(2 * workers, math.ceil(height * width * aa * aa / BAND_PIXELS))
    step = max(BAND_ROWS, height // want // BAND_ROWS * BAND_ROWS)
    return [(y, min(height, y + step)) for y in range(0, height, step)]


def render_bands(cluster: Cluster, scene, params: dict | None = None,
                 engine: str | None = None, device: str | None = None, progress=None,
                 aov: bool = False, view: str = "beauty", **overrides):
    """One frame rendered in row bands on the cluster and put together: a render.Rendered,
    the frame a serial render on the same engine makes."""
    scene._need_root()
    if view == "depth":  # scaled by the frame's farthest hit: a band cannot know it
        return render_frames(cluster, scene, [params or {}], engine, device, progress, aov,
                             view, **overrides)[0]
    engine = cluster_engine(scene, engine)
    values, st = checked(scene, params, overrides, view)
    bundle = bundle_of(scene)
    cut = bands(st.height, st.width, st.aa, cluster.workers)
    calls = [(bundle, _plain(params), dict(overrides), engine, device, rows, aov, view)
             for rows in cut]
    weights = [(y1 - y0) * st.width * st.aa ** 2 for y0, y1 in cut]
    parts = cluster.map(render_task, calls, weights, progress)
    return _rendered(scene, values, overrides, view, parts)


# ---------------------------------------------------------------------------- the field
LOCAL_POINTS = 1 << 15  # a call of fewer points is evaluated on the client
CHUNK_POINTS = 1 << 18  # about the points of one task (the tracer's packets divide it)
LOCAL_BRICKS = 16  # a lattice call of fewer bricks is evaluated on the client


class ClusterField(Field):
    """A scene's OpenCL field whose evaluations are cut in chunks done by the cluster's
    workers (each holds an OpenCLField of the same scene, params and engine): the same values
    as a serial OpenCLField on that engine, whichever worker evaluated which chunk (chunks are
    whole packets of the serial call: a multiple of every device's lanes). Calls smaller than
    LOCAL_POINTS points (LOCAL_BRICKS bricks) are evaluated here, on the client's own
    OpenCLField, which saves a round trip."""

    backend = "opencl"
    dtype = np.float32

    def __init__(self, cluster: Cluster, scene, values: dict, device: str | None = None,
                 engine: str | None = None):
        super().__init__(scene, values)
        self.cluster = cluster
        self.device = device
        self.engine = cluster_engine(scene, engine)
        self._bundle = bundle_of(scene)
        self._values = _plain(values)
        self._local = None
        self.remote_calls = 0  # the calls sent to the workers (the rest were local)

    @property
    def local(self):
        """The client's own OpenCLField (made when first needed)."""
        if self._local is None:
            from .opencl.field import OpenCLField

            self._local = OpenCLField(self.scene, self.values, device=self.device,
                                      engine=self.engine)
        return self._local

    def describe(self) -> str:
        return f"a Dask cluster of {self.cluster.workers} workers"

    def _spread(self, what: str, p: np.ndarray, width: int | None):
        n = len(p)
        if n < LOCAL_POINTS:
            return getattr(self.local, what if what == "gradient" else "_" + what)(p)
        step = _chunk(n, CHUNK_POINTS, self.cluster.workers)
        calls = [(self._bundle, self._values, self.engine, self.device, what,
                  np.ascontiguousarray(p[s:s + step])) for s in range(0, n, step)]
        self.remote_calls += 1
        return np.concatenate(self.cluster.map(field_task, calls))

    def _distance(self, p):
        return self._spread("distance", p, None)

    def _color(self, p):
        return self._spread("color", p, 3)

    def gradient(self, points) -> np.ndarray:
        p = np.asarray(points, dtype=np.float64).reshape(-1, self.dim)
        self.evaluations += GRADIENT_POINTS * len(p)
        if not len(p):
            return np.zeros((0, self.dim), dtype=self.dtype)
        return self._spread("gradient", p, self.dim)

    def lattice(self, origins, h: float, n: int) -> np.ndarray:
        o = np.asarray(origins, dtype=np.float64).reshape(-1, self.dim)
        self.evaluations += len(o) * n ** self.dim
        m = len(o)
        if m < LOCAL_BRICKS or m * n ** self.dim < LOCAL_POINTS:
            return self.local.program.lattice(o, h, n)
        per = max(1, CHUNK_POINTS // max(1, n ** self.dim))
        step = max(1, min(per, -(-m // (2 * self.cluster.workers))))
        calls = [(self._bundle, self._values, self.engine, self.device, "lattice",
                  np.ascontiguousarray(o[s:s + step]), float(h), int(n))
                 for s in range(0, m, step)]
        self.remote_calls += 1
        return np.concatenate(self.cluster.map(field_task, calls))

    def trace(self, width, height, settings, progress=None, aov=True, rows=None):
        return self.local.trace(width, height, settings, progress, aov, rows)


PACKET = 64  # a chunk's points are a multiple of it: of every device's lanes (8 or 16)


def _chunk(n: int, most: int, workers: int) -> int:
    """The points of each task for a call of n: at most `most`, at least two tasks a worker
    when that leaves each a packet or more, a multiple of PACKET."""
    step = min(most, -(-n // (2 * workers)))
    return max(PACKET, -(-step // PACKET) * PACKET)
