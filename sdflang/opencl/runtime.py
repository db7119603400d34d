"""pyopencl runtime: device choice, sdflang's own PoCL cache and one built program per scene
source (the launches are opencl/scene_program.SceneProgram's: tiles for the tracer, padded
batches and bricks for the field).

PoCL compiles a kernel's real code at its first launch, once per local size and per global
offset being zero or not (docs/rendering.md, Engines): the local size is fixed and tile offsets
are kernel arguments, so a scene compiles once per process and PoCL's disk cache (keyed on the
source) makes the next process fast.
"""
from __future__ import annotations

import hashlib
import os
import platform
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import shading
from .. import cachedir
from ..cachedir import cache_dir
from ..stopping import held
from . import poclcache
from .program import PACKET_SHAPES, is_built, mark_built, source_of

ENV_DEVICE = "SDFLANG_DEVICE"
ENV_LANES = "SDFLANG_LANES"  # 8 or 16: the packet width instead of the device's own
# the local size, fixed (the eval kernels take its first axis): left to PoCL, the eval kernels'
# work-groups grow with the batch, and a big scene's (its private values times the group's
# work-items) overflows the stack of PoCL's worker thread — a segfault from some 20000 points
LOCAL_SIZE = (1, 1)
# a launch covers whole rows, about this many pixels: few enough launches that the cores do not
# wait at each one's end, enough that progress shows and Ctrl-C stops soon
TILE_PIXELS = 500_000
# the first launch is a thin band of rows, so that the first pixels are there soon
FIRST_TILE_PIXELS = 40_000
IN_FLIGHT = 2  # launches queued ahead of the one being waited for


class DeviceError(Exception):
    """No usable OpenCL device, or the one asked for does not exist."""




def clear_cache() -> tuple[Path, bool, list[str]]:
    """Delete the cache directory: (it, whether there was one, what could not be removed, each
    with why)."""
    d = cache_dir()
    if not os.path.lexists(d):
        return d, False, []
    if d.is_symlink() or not d.is_dir():
        return d, True, ["it is not a directory (left alone)"]
    failed: list[str] = []

    def onerror(func, path, exc_info):
        why = getattr(exc_info[1], "strerror", None) or exc_info[1]
        failed.append(f"could not remove {path} ({why})")

    shutil.rmtree(d, onerror=onerror)
    return d, True, failed


_CL = None


def _cl():
    """pyopencl, imported after PoCL has been pointed at sdflang's cache directory."""
    global _CL
    if _CL is None:
        poclcache.configure()
        os.environ.setdefault("PYOPENCL_NO_CACHE", "1")
        os.environ.setdefault("PYOPENCL_COMPILER_OUTPUT", "0")
        with held():  # an import cut by a signal leaves the extension half made
            import pyopencl
        _CL = pyopencl
    return _CL


def all_devices() -> list:
    cl = _cl()
    out = []
    try:
        platforms = cl.get_platforms()
    except cl.Error:
        return []
    for pi, p in enumerate(platforms):
        try:
            devs = p.get_devices()
        except cl.Error:
            continue
        for di, d in enumerate(devs):
            out.append((f"{pi}:{di}", p, d))
    return out


def choose(spec: str | None = None):
    """(id, platform, device): `spec` (or $SDFLANG_DEVICE) is "P:D" or part of the device or
    platform name; by default the first CPU device, else the first device."""
    spec = spec or os.environ.get(ENV_DEVICE)
    devs = all_devices()
    if not devs:
        raise DeviceError("no OpenCL device found (pip install pocl-binary-distribution)")
    if spec:
        for ident, p, d in devs:
            if spec == ident or spec.lower() in d.name.lower() or spec.lower() in p.name.lower():
                return ident, p, d
        raise DeviceError(f"no OpenCL device matches `{spec}`; `sdflang devices` lists them")
    cl = _cl()
    cpus = [x for x in devs if x[2].type & cl.device_type.CPU]
    if len(cpus) > 1:
        # several CPU platforms (pip's PoCL and the system's, say): the first that compiles.
        # A PoCL whose LLVM does not know the CPU (pip's on an AMD Zen 5) asks its compiler
        # for the CPU `generic` and builds nothing
        for x in cpus:
            if _compiles(x[1], x[2]):
                return x
    return cpus[0] if cpus else devs[0]


_COMPILES: dict = {}  # (platform, device name) -> whether it compiles, once per process


def _compiles(p, d) -> bool:
    """Whether the device builds a one-line kernel. PoCL's cache makes a repeat cheap; like
    every program's, the probe's entries there are checked before PoCL reads them and
    recorded after (poclcache)."""
    key = (p.name, p.version, d.name)
    if key not in _COMPILES:
        cl = _cl()
        source = "kernel void probe(global float *a) { a[0] = sqrt(a[0]); }"
        ident = hashlib.sha256(f"probe\0{p.version}\0{d.name}".encode()).hexdigest()[:40]
        poclcache.verify(ident, "PoCL's build of a program")
        before = poclcache.snapshot()
        try:
            cl.Program(cl.Context([d]), source).build()
            _COMPILES[key] = True
        except cl.Error:
            _COMPILES[key] = False
        poclcache.record(ident, before)
    return _COMPILES[key]


@dataclass
class Runtime:
    ident: str
    platform: object
    device: object
    ctx: object
    queue: object
    programs: dict = field(default_factory=dict)
    builds: int = 0
    _native_lanes: int | None = None  # the device's own packet width (lanes), asked once
    # programs built in this process, whose PoCL files are recorded after each launch
    # (poclcache): cache key -> the snapshot of PoCL's directories before (the build, then
    # the last record)
    watched: dict = field(default_factory=dict)
    # the kernels launched in this process (each makes its machine code, and PoCL's files for
    # it, at its first launch only) and whether one has been since the last record
    launched: set = field(default_factory=set)
    unrecorded: bool = False

    @property
    def is_pocl_x86(self) -> bool:
        return "portable computing language" in self.platform.name.lower() and \
            platform.machine().lower() in ("x86_64", "amd64")

    def describe(self) -> str:
        return f"{self.device.name.strip()} ({self.platform.name.strip()}, {self.ident})"

    @property
    def lanes(self) -> int:
        """The lanes of a packet: the device's native float vector width, 16 (AVX-512) or 8
        (AVX2 and narrower: a float16 there lives in memory whenever it is passed to a builtin,
        which makes PoCL's code six times slower to generate and twice as slow to run);
        $SDFLANG_LANES overrides it."""
        forced = os.environ.get(ENV_LANES, "")
        if forced in ("8", "16"):
            return int(forced)
        if self._native_lanes is None:
            try:
                width = int(self.device.native_vector_width_float)
            except Exception:  # noqa: BLE001 - a device that does not say: the widest
                width = 16
            self._native_lanes = 16 if width >= 16 else 8
        return self._native_lanes

    def build_options(self, lanes: int) -> list[str]:
        tx, ty, packets = PACKET_SHAPES.get(lanes, PACKET_SHAPES[16])
        opts = [f"-DLANES={lanes}", f"-DTX={tx}", f"-DTY={ty}", f"-DPACKETS={packets}",
                f"-DSHADOW_STEPS={shading.SHADOW_STEPS}",
                f"-DSHADOW_OFFSET_REL={shading.SHADOW_OFFSET_REL!r}f",
                f"-DAO_TAPS={shading.AO_TAPS}", f"-DOMEGA={shading.OMEGA!r}f",
                f"-DBISECT_STEPS={shading.BISECT_STEPS}", "-cl-mad-enable",
                "-cl-unsafe-math-optimizations",
                "-w"]  # the compiler's warnings are ours to read, never a user's
        if self.is_pocl_x86:
            opts.append("-DSDF_TARGET_FIX")
        return opts

    def program(self, scene, lanes: int | None = None, engine: str = "compiled",
                keep: bool = False, announce=None, frames: bool = True):
        """The built program of a scene (one per distinct source and lane count): its own
        straight-line code, or the tape interpreter shared by every scene of its dimension;
        without `frames`, the compiled engine's field program (no tracer: program.source_of).
        With `keep`, a program built from its source is also kept as a binary (see _build).
        `lanes`: 1, or by default the device's packet width (Runtime.lanes). `announce(text)`
        is told before a build this machine has not made before (BUILD_NOTES)."""
        lanes = lanes or self.lanes
        source, digest = source_of(scene, engine, frames)
        key = (digest, lanes)
        prog = self.programs.get(key)
        if prog is None:
            if announce is not None and not is_built(digest):
                announce(BUILD_NOTES[engine])
            prog = self._build(source, digest, self.build_options(lanes), keep)
            self.builds += 1
            kernels = {k.function_name: k for k in prog.all_kernels()}
            self.programs[key] = prog = (prog, kernels)
            mark_built(digest)
        return prog

    def _build(self, source: str, digest: str, options: list[str], keep: bool = False):
        """The built program: from the binary this device made of the same source and options
        before (kept in the cache directory: loading it takes a few ms, where PoCL's own cache
        needs some 40 ms to find and read the same program), else from the source — and then,
        with `keep`, kept as that binary. Asking PoCL for a program's binary makes it generate
        every kernel's machine code, a second and more: only the background build
        (prebuild.py) keeps binaries, so that no render waits for it."""
        cl = _cl()
        ident = "\0".join((digest, *options, self.device.name, self.device.driver_version,
                           self.platform.version, cl.VERSION_TEXT))
        key = hashlib.sha256(ident.encode()).hexdigest()[:40]
        path = cachedir.root() / "binaries" / (key + ".bin")
        binary = cachedir.read_sealed(path)
        if binary is None and os.path.lexists(path):
            cachedir.remove(path)
            cachedir.damaged("a program binary")
        # PoCL reads its own entries unchecked: they are checked here, before it can
        poclcache.verify(key, "PoCL's build of a program")
        self.watched.setdefault(key, poclcache.snapshot())
        self.unrecorded = True
        if binary:
            try:
                return cl.Program(self.ctx, [self.device], [binary]).build(options=options)
            except cl.Error:
                pass  # not a program this device takes any more: build it again
        with warnings.catch_warnings():  # pyopencl's note that the build log is not empty
            warnings.simplefilter("ignore", cl.CompilerWarning)
            prog = cl.Program(self.ctx, source).build(options=options)
        if keep:
            try:
                (built,) = prog.get_info(cl.program_info.BINARIES)
                cachedir.write_sealed(path, built)
            except (ValueError, cl.Error):
                pass  # the cache is an optimisation
        return prog

    def first_launch(self, kernel, dims: int) -> None:
        """Note a launch of `kernel` over `dims` axes: its first makes PoCL write its machine
        code, which the next `record` records (later ones write nothing: the local size is
        fixed and the global offset zero)."""
        shape = (id(kernel), dims)
        if shape not in self.launched:
            self.launched.add(shape)
            self.unrecorded = True

    def record(self) -> None:
        """After launches: record the files PoCL wrote for the programs built in this process
        (poclcache.record: a kernel's first launch adds some), so that the next process checks
        them before PoCL reads them. Nothing to do after launches of kernels launched before
        (first_launch): the walk of PoCL's directories would cost a few ms each time."""
        if not self.unrecorded:
            return
        self.unrecorded = False
        for key, before in list(self.watched.items()):
            try:
                self.watched[key] = poclcache.record(key, before)
            except OSError:
                pass  # the cache is an optimisation


_RUNTIMES: dict = {}
# what a build this machine has not made before is, said before it starts (it and the first
# launch take seconds)
BUILD_NOTES = {
    "tape": "building the OpenCL interpreter for this machine (once per machine, a few seconds)",
    "compiled": "compiling the scene for this machine (once per scene, a few seconds)",
    "grid": "building the OpenCL grid sampler for this machine (once per machine, a few "
            "seconds)",
}


def get_runtime(spec: str | None = None) -> Runtime:
    ident, p, d = choose(spec)
    rt = _RUNTIMES.get(ident)
    if rt is None:
        cl = _cl()
        ctx = cl.Context([d])
        rt = Runtime(ident, p, d, ctx, cl.CommandQueue(ctx))
        _RUNTIMES[ident] = rt
    return rt


# ------------------------------------------------------------------ one call each
# (the program, its buffers and its launches are opencl/scene_program.SceneProgram's)
def evaluate(scene, points: np.ndarray, params: dict, color: bool = False,
             device: str | None = None, lanes: int | None = None,
             engine: str | None = None) -> np.ndarray:
    """Distances (N,) or colours (N, 3), float32, at points (N, dim)."""
    from .scene_program import SceneProgram

    prog = SceneProgram(scene, params, device, engine, work=len(points), lanes=lanes,
                        frames=False)
    return prog.at_points("color" if color else "distance", points)


def render(scene, width: int, height: int, params: dict, render_settings,
           device: str | None = None, progress=None, aov: bool = True,
           engine: str | None = None):
    """A W x H frame (scene_program.Frame) of `scene` with `params` (SceneProgram.render), on
    `engine` (auto: chosen for the frame's work, render_work)."""
    from .scene_program import SceneProgram, render_work

    work = render_work(scene, width, height, params, render_settings)
    prog = SceneProgram(scene, params, device, engine, work=work)
    return prog.render(width, height, render_settings, progress, aov)


def __getattr__(name: str):
    if name in ("Frame", "render_work"):  # where they were before SceneProgram
        from . import scene_program

        return getattr(scene_program, name)
    raise AttributeError(name)
