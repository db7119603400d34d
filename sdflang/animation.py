"""Animations: params that change from frame to frame (docs/animation.md).

Three parts, each usable alone (the cluster runs the middle one elsewhere):

- the **plan**: `parse_animate("angle=0..360")`, then `plan(scene, frames, animate, ease,
  params)` -> one plain dict of param values per frame (floats and tuples of floats: JSON and
  the wire carry it as it is). Frame k of N takes t = k/(N-1) (t = 0 when N = 1), so the first
  frame is FROM and the last TO; `ease` replaces t by the smoothstep 3t² - 2t³.
- the **frames**: `render_frames(scene, frames, animate, ...)` yields a `Frame` per frame,
  through live.Engines: the tape at once and the scene's compiled program built beside it,
  switching to it as soon as it is ready (backend "python": the oracle, no switching). Nothing
  is rebuilt between frames: a param, the camera's too, is a uniform of the program.
- the **writer**: `Output.of(...)` names what a job writes (frame files by a pattern, or one
  video / animated image) and `Output.write(frames)` takes an iterator of (index, rgba) — or of
  Frames — from anywhere and writes them: frame files staged in a directory beside the target
  and moved into place only when every frame is done, a video written to a temporary file
  renamed into place (atomic.py). A job that fails or is interrupted leaves none of its files.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import atomic, diagnostics as dg
from .stopping import held

VIDEOS = (".mp4", ".gif", ".webp")  # written whole, one file for the job
DEFAULT_FPS = 24.0
MAX_FRAMES = 100_000
MIN_DIGITS = 4  # out_0000.png


def _usage(message: str, help: str | None = None) -> dg.SdfError:
    return dg.SdfError([dg.UsageErr(None, message, help=help)])


# ---------------------------------------------------------------------- the plan
# a number as the language writes one (NUMBER in grammar/sdf.lark), with an optional sign:
# the numbers of --set (cli.SET_NUMBER)
NUMBER = re.compile(r"[+-]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?", re.ASCII)


def _side(text: str) -> tuple | None:
    """`1.5`, `1,2,3` or `(1,2,3)` as a tuple of floats, or None."""
    text = text.strip()
    if text.startswith("(") and text.endswith(")"):
        text = text[1:-1]
    parts = [p.strip() for p in text.split(",")]
    if not all(NUMBER.fullmatch(p) for p in parts):
        return None
    return tuple(float(p) for p in parts)


def parse_animate(item: str) -> tuple[str, tuple, tuple]:
    """`NAME=FROM..TO` -> (name, from, to), each end a tuple of floats (one for a number).
    FROM and TO are numbers as the language writes them, with an optional sign, or vectors
    `1,2,3..4,5,6` / `(1,2,3)..(4,5,6)`. SdfError (usage) naming --animate otherwise, and
    for a split that could be read two ways (`1...5`: write `1.0..5` or `1...5` as `1..0.5`)."""
    name, eq, raw = item.partition("=")
    name = name.strip()
    if not eq or not name:
        raise _usage(f"--animate takes NAME=FROM..TO, not `{dg.printable(item)}`",
                     help="e.g. --animate angle=0..360")
    shown = dg.printable(raw.strip())
    if ".." not in raw:
        raise _usage(f"--animate {name}: `{shown}` is not FROM..TO",
                     help=f"e.g. --animate {name}=0..1")
    reads = set()
    for m in re.finditer(r"(?=\.\.)", raw):
        a, b = _side(raw[:m.start()]), _side(raw[m.start() + 2:])
        if a is not None and b is not None:
            reads.add((a, b))
    if not reads:
        bad = [x for x in (raw.lower().replace("(", "").replace(")", "").replace(",", " ")
                           .replace("..", " ").split()) if x.lstrip("+-") in
               ("inf", "infinity", "nan")]
        what = "finite numbers" if bad else "numbers or vectors like 1,2,3..4,5,6"
        raise _usage(f"--animate {name}: `{shown}` is not FROM..TO of {what}",
                     help=f"e.g. --animate {name}=0..360 or {name}=(0,0,0)..(1,2,3)")
    if len(reads) > 1:
        raise _usage(f"--animate {name}: `{shown}` can be read more than one way",
                     help="write the numbers around `..` in full, e.g. 1.0..5 or 1..0.5")
    a, b = reads.pop()
    if len(a) != len(b):
        raise _usage(f"--animate {name}: FROM has {len(a)} numbers and TO {len(b)}")
    return name, a, b


def _ends(animate) -> dict:
    """`animate` (a dict name -> (FROM, TO), or NAME=FROM..TO strings) as name -> (a, b),
    tuples of floats."""
    if isinstance(animate, str):
        animate = [animate]
    out = {}
    if isinstance(animate, dict):
        items = []
        for name, ends in animate.items():
            try:
                a, b = ends
                a = tuple(float(x) for x in np.atleast_1d(np.asarray(a, dtype=np.float64)))
                b = tuple(float(x) for x in np.atleast_1d(np.asarray(b, dtype=np.float64)))
            except (TypeError, ValueError):
                raise _usage(f"animate `{name}`: give (FROM, TO), numbers or vectors, not "
                             f"{ends!r}") from None
            if len(a) != len(b):
                raise _usage(f"--animate {name}: FROM has {len(a)} numbers and TO {len(b)}")
            items.append((name, a, b))
    else:
        items = [parse_animate(x) for x in animate]
    for name, a, b in items:
        if name in out:
            raise _usage(f"--animate {name} is given twice")
        out[name] = (a, b)
    return out


def _fmt(v) -> str:
    return ",".join(f"{x:g}" for x in v)


def check_animate(scene, ends: dict, params: dict | None = None) -> None:
    """SdfError (usage, naming --animate) unless each animated param is one of the scene's, of
    its size, with both ends in its range, and not also set by `params` (--set)."""
    for name, (a, b) in ends.items():
        info = scene.params.get(name)
        if info is None:
            hint = dg.similar(name, scene.params)
            known = ", ".join(f"`{n}`" for n in scene.params) or "none"
            raise _usage(f"--animate {name}: the scene has no param `{name}`",
                         help=f"did you mean `{hint}`?" if hint else f"its params are: {known}")
        if len(a) != info.dim:
            kind = "a number" if info.dim == 1 else f"a vector of {info.dim} numbers"
            raise _usage(f"--animate {name}: the param `{name}` is {kind}, FROM and TO too")
        for end, v in (("FROM", a), ("TO", b)):
            if not all(math.isfinite(x) for x in v):
                raise _usage(f"--animate {name}: {end} is not finite")
            if info.lo is not None and any(x < lo or x > hi
                                           for x, lo, hi in zip(v, info.lo, info.hi)):
                raise _usage(f"--animate {name}: {end} = {_fmt(v)} is outside the param's "
                             f"range {_fmt(info.lo)} .. {_fmt(info.hi)}")
        if params and name in params:
            raise _usage(f"--animate {name}: `{name}` is also given a value by --set",
                         help="a param is either set or animated")


def times(frames: int, ease: bool = False) -> list[float]:
    """The t of each frame: k/(N-1) (0 for one frame), or its smoothstep 3t² - 2t³."""
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) \
            or not 1 <= frames <= MAX_FRAMES:
        raise _usage(f"--frames takes a whole number from 1 to {MAX_FRAMES}, not {frames!r}")
    n = int(frames)
    ts = [k / (n - 1) if n > 1 else 0.0 for k in range(n)]
    return [t * t * (3.0 - 2.0 * t) for t in ts] if ease else ts


def _mix(a: tuple, b: tuple, s: float):
    """(1-s)·a + s·b per component (exactly a at 0 and b at 1), kept between a and b."""
    out = tuple(min(max((1.0 - s) * x + s * y, min(x, y)), max(x, y)) for x, y in zip(a, b))
    return out[0] if len(out) == 1 else out


def plan(scene, frames: int, animate, ease: bool = False, params: dict | None = None) -> list:
    """The param values of each frame: a list of `frames` dicts {name: float | tuple}, the
    animated params at their values for the frame and the fixed `params` (--set) as given. Each
    frame's values are checked against the scene (SdfError: usage errors naming --animate; a
    scene check that fails at some frame names that frame)."""
    ends = _ends(animate)
    if not ends:
        raise _usage("an animation needs at least one --animate NAME=FROM..TO")
    check_animate(scene, ends, params)
    fixed = {k: (tuple(float(x) for x in v) if np.ndim(v) else float(v))
             for k, v in (params or {}).items()}
    out = []
    for k, s in enumerate(times(frames, ease)):
        values = {**fixed, **{name: _mix(a, b, s) for name, (a, b) in ends.items()}}
        try:
            scene.param_values(values)
        except dg.SdfError as e:
            shown = ", ".join(f"{n}={value_text(values[n])}" for n in ends)
            raise dg.SdfError([_at_frame(d, k, shown) for d in e.diagnostics]) from None
        out.append(values)
    return out


def _at_frame(d, k: int, shown: str):
    """The diagnostic `d` (of a scene check) said of frame k."""
    import copy

    d = copy.copy(d)
    d.message = f"at frame {k} ({shown}): {d.message}"
    return d


def value_text(v) -> str:
    """A param value as `--set` writes it, exactly (repr: the shortest text that reads back
    as the same float): `12.5`, `1.0,2.0,3.0`."""
    return ",".join(repr(float(x)) for x in np.atleast_1d(v))


# ---------------------------------------------------------------------- the frames
@dataclass
class Frame:
    """One rendered frame of an animation."""
    index: int
    params: dict  # the param values it was rendered with (the plan's dict)
    rgba: np.ndarray  # (H, W, 4) linear RGB and coverage; display values for a debug view
    engine: str  # "compiled" or "tape" (OpenCL), "" for the oracle
    seconds: float = 0.0
    device: str = ""
    settings: object = None  # the resolved RenderSettings
    display: bool = False  # a debug view: written as it is, without the sRGB encoding
    aov: np.ndarray | None = None


def render_frames(scene, frames: int, animate, ease: bool = False, params: dict | None = None,
                  width=None, height=None, aa=None, engine=None, device=None,
                  backend: str = "opencl", view: str = "beauty", aov: bool = False,
                  engines=None, plan_values: list | None = None, progress=None, **settings):
    """Yield the Frames of an animation of `scene` (see the module's text): `frames` of them,
    `animate` a dict name -> (FROM, TO) or `NAME=FROM..TO` strings, `ease` the smoothstep,
    `params` the fixed values of other params; width, height, aa and **settings override the
    scene's render settings; `engine` (auto, compiled, tape) and `device` choose how OpenCL
    runs (auto: the tape first, the compiled program built beside it and used from the frame
    after it is ready). `engines` may be a live.Engines to reuse (left open); `plan_values`
    a plan already made (plan()); `progress` is each frame's render progress (its
    `building(text)` hears of a build). The plan and settings are checked before the first
    frame renders: SdfError from this call, before the iterator it returns is used."""
    from .render import merged_settings

    values = plan_values if plan_values is not None else plan(scene, frames, animate, ease,
                                                              params)
    merged_settings(scene, scene.param_values(values[0]), width=width, height=height,
                    aa=aa if view == "beauty" else 1, **settings)  # bad settings: before work
    if backend not in ("python", "opencl"):
        from .scene import _unavailable
        _unavailable(backend)
    return _frames(scene, values, width, height, aa, engine, device, backend, view, aov,
                   engines, progress, settings)


def _frames(scene, values, width, height, aa, engine, device, backend, view, aov, engines,
            progress, settings):
    from .render import render

    if backend == "python":
        for k, v in enumerate(values):
            r = render(scene, width=width, height=height, aa=aa, params=v, backend="python",
                       aov=aov, view=view, progress=progress, **settings)
            yield Frame(k, v, r.rgba, r.engine, r.seconds, r.device, r.settings, r.display,
                        r.aov)
        return
    own = engines is None
    if own:
        from .live import Engines
        engines = Engines(scene, device=device, engine=engine)
    try:
        for k, v in enumerate(values):
            # (a debug view is traced at aa 1: Engines.render takes no aa with one)
            more = {"aa": aa} if view == "beauty" else {}
            r = engines.render(v, aov=aov, view=view, width=width, height=height,
                               progress=progress, **more, **settings)
            yield Frame(k, v, r.rgba, r.engine, r.seconds, r.device, r.settings, r.display,
                        r.aov)
    finally:
        if own:
            engines.close()


def engines_summary(engines_used: list) -> str:
    """`3 on the tape then compiled`, `on the compiled engine`, ... from each frame's engine."""
    runs = []
    for e in engines_used:
        if runs and runs[-1][0] == e:
            runs[-1][1] += 1
        else:
            runs.append([e, 1])
    if not runs or runs == [["", len(engines_used)]]:
        return "on the oracle"
    if len(runs) == 1:
        return f"on the {runs[0][0]} engine"
    head = ", ".join(f"{n} on the {e}" if e == "tape" else f"{n} {e}" for e, n in runs[:-1])
    return f"{head} then {runs[-1][0]}"


# ---------------------------------------------------------------------- the writer
def to_8bit(rgba: np.ndarray, display: bool = False) -> np.ndarray:
    """(H, W, 3) uint8: the sRGB encoding of a linear image (or display values clipped), the
    very bytes image.write puts in an 8-bit PNG."""
    from .image import linear_to_srgb

    rgb = np.clip(rgba[..., :3], 0.0, 1.0) if display else linear_to_srgb(rgba[..., :3])
    return np.round(rgb * 255).astype(np.uint8)


_RUN = re.compile(r"#+")


@dataclass
class Output:
    """Where a job's frames go: `pattern` (frame files: `prefix + zero-padded index + suffix`)
    or `video` (one .mp4, .gif or .webp)."""
    target: Path  # as given (or the default name)
    frames: int
    video: bool = False
    prefix: str = ""
    digits: int = MIN_DIGITS
    suffix: str = ".png"
    fps: float = DEFAULT_FPS
    aovs: tuple = ()
    meta: object = None  # fn(Frame) -> metadata dict of a frame file (None: no metadata)
    written: list = field(default_factory=list)  # the paths, once written

    @classmethod
    def of(cls, output, frames: int, scene_path=None, fps: float = DEFAULT_FPS,
           aovs: tuple = (), meta=None) -> "Output":
        """The output of a job of `frames` frames: `output` `out_####.png` (the run of #s is
        the frame number, zero padded to its length), `out.png` (out_0000.png…, at least 4
        digits, more for 10 000 frames or more), `out.mp4|gif|webp` (a video), or None
        (SCENE's stem + _0000.png…). SdfError (usage) for a pattern that cannot hold the
        frames' numbers, two runs of #s, a video with AOVs or an unwritable place."""
        from .image import ImageError, check_target

        times(frames)  # a bad count: the usage error
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 0 < fps <= 1000):
            raise _usage(f"--fps takes a number above 0 and at most 1000, not {fps!r}")
        if output is None:
            stem = Path(scene_path).stem if scene_path else "frame"
            output = f"{stem}.png"
        path = Path(output)
        need = max(MIN_DIGITS, len(str(frames - 1)))
        if path.suffix.lower() in VIDEOS:
            if aovs:
                raise _usage("--aov needs EXR frames (e.g. -o out_####.exr), not a video")
            if "#" in path.name:
                raise _usage(f"cannot write {output}: a video is one file; #s name frame files")
            why = atomic.problem(path)
            if why:
                raise _usage(why)
            return cls(path, frames, True, fps=float(fps), aovs=(), meta=meta)
        runs = _RUN.findall(path.name)
        if len(runs) > 1:
            raise _usage(f"cannot write {output}: one run of #s marks the frame number, "
                         f"not {len(runs)}")
        if runs:
            prefix, _, suffix = path.name.partition(runs[0])
            digits = len(runs[0])
            if digits < len(str(frames - 1)):
                raise _usage(f"cannot write {output}: {digits} #s hold frame numbers up to "
                             f"{10 ** digits - 1}, and {frames} frames need "
                             f"{len(str(frames - 1))}", help="put more #s")
        else:
            prefix, digits, suffix = path.stem + "_", need, path.suffix
        out = cls(path, frames, False, str(path.parent / prefix), digits, suffix,
                  float(fps), tuple(aovs), meta)
        try:
            check_target(Path(out.name(0)), tuple(aovs))
        except ImageError as e:
            raise _usage(str(e)) from None
        return out

    def name(self, k: int) -> str:
        """The file name of frame k (frame files)."""
        return f"{self.prefix}{k:0{self.digits}d}{self.suffix}"

    def names(self) -> list[Path]:
        """Every file the job writes."""
        if self.video:
            return [self.target]
        return [Path(self.name(k)) for k in range(self.frames)]

    @property
    def shown(self) -> str:
        """The output as said on the console: `out.mp4`, `out_0000.png … out_0119.png`."""
        if self.video:
            return str(self.target)
        first, last = self.name(0), self.name(self.frames - 1)
        return first if self.frames == 1 else f"{first} … {Path(last).name}"

    def write(self, frames, on_frame=None) -> list[Path]:
        """Write `frames` — an iterator of Frames, or of (index, rgba) pairs in any order —
        into this output; `on_frame(k, frame)` is called after each is stored. Every index
        0..N-1 must come once. Nothing is in place until all are written: frame files are
        staged in a directory beside the target (`.NAME.PID.XXXXXXXX.frames`) then moved in;
        a video goes to a temporary file renamed into place. On any failure or interrupt,
        none of the job's files are left (an existing frame file being replaced when a move
        fails midway is the one exception: the moved ones are removed). Returns the paths."""
        frames = (_as_frame(f) for f in frames)
        if self.video:
            atomic.write_atomic(self.target, lambda tmp: self._video(tmp, frames, on_frame))
            self.written = [self.target]
            return self.written
        staged = _Staging(Path(self.name(0)))
        try:
            seen = set()
            for fr in frames:
                k = self._index(fr, seen)
                self._frame_file(staged.path(self.name(k)), fr)
                if on_frame is not None:
                    on_frame(k, fr)
            self._all(seen)
            self.written = staged.commit([Path(self.name(k)) for k in range(self.frames)])
            return self.written
        finally:
            staged.remove()

    def _index(self, fr: "Frame", seen: set) -> int:
        k = int(fr.index)
        if not 0 <= k < self.frames or k in seen:
            raise ValueError(f"frame {k} is not one of 0..{self.frames - 1} not yet written")
        seen.add(k)
        return k

    def _all(self, seen: set) -> None:
        if len(seen) != self.frames:
            missing = sorted(set(range(self.frames)) - seen)
            raise ValueError(f"frames {missing[:5]} were never given")

    def _frame_file(self, path: Path, fr: "Frame") -> None:
        from . import image

        meta = self.meta(fr) if self.meta is not None else None
        image.write(path, fr.rgba, fr.aov, self.aovs, meta, display=fr.display)

    def _video(self, tmp: str, frames, on_frame) -> None:
        """Frames in index order (a frame that comes early waits for those before it)."""
        ext = self.target.suffix.lower()
        seen: set = set()
        pending: dict = {}
        nxt = [0]

        def ordered():
            for fr in frames:
                k = self._index(fr, seen)
                if on_frame is not None:
                    on_frame(k, fr)
                pending[k] = to_8bit(fr.rgba, fr.display)
                while nxt[0] in pending:
                    yield pending.pop(nxt[0])
                    nxt[0] += 1
            self._all(seen)

        if ext == ".mp4":
            _mp4(tmp, ordered(), self.fps)
        else:
            _animated(tmp, ordered(), self.fps, ext)


def _as_frame(f) -> Frame:
    if isinstance(f, Frame):
        return f
    k, rgba = f
    return Frame(int(k), {}, np.asarray(rgba), "")


def _mp4(tmp: str, pixels, fps: float) -> None:
    """H.264 in yuv420p (what every player reads): both sides must be even (Output.check_size
    refuses others before any work)."""
    import imageio.v2 as iio

    writer = None
    try:
        for px in pixels:
            if writer is None:
                check_even(px.shape[1], px.shape[0])
                writer = iio.get_writer(tmp, format="FFMPEG", mode="I", fps=fps,
                                        codec="libx264", pixelformat="yuv420p",
                                        macro_block_size=1, quality=8,
                                        ffmpeg_log_level="error")
            writer.append_data(px)
    finally:
        if writer is not None:
            writer.close()


def check_even(width: int, height: int) -> None:
    """SdfError (usage) unless both sides are even: H.264 in yuv420p halves the colour
    resolution, and libx264 refuses odd sides (an .mp4 is not padded or cut)."""
    if width % 2 or height % 2:
        raise _usage(f"an .mp4 needs an even width and height, not {width}x{height}",
                     help=f"e.g. --width {width + width % 2} --height {height + height % 2}, "
                          f"or -o a .gif, .webp or frame files")


def _animated(tmp: str, pixels, fps: float, ext: str) -> None:
    """An animated GIF (a palette per frame, durations in hundredths of a second) or a lossless
    animated WebP, looping forever."""
    from PIL import Image

    images = [Image.fromarray(px, "RGB") for px in pixels]
    ms = 1000.0 / fps
    if ext == ".gif":
        duration = max(20, int(round(ms / 10.0)) * 10)  # GIF: centiseconds; < 2 cs plays slow
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], loop=0,
                       duration=duration, disposal=1, optimize=False)
    else:
        images[0].save(tmp, format="WEBP", save_all=True, append_images=images[1:], loop=0,
                       duration=max(1, int(round(ms))), lossless=True, method=4)


class _Staging:
    """A directory beside the frame files (`.NAME.PID.XXXXXXXX.frames`, NAME the first frame's
    file name) that holds them until every one is done. A directory left by a killed job
    (its process gone, or older than a day) is removed by the next job writing there."""

    def __init__(self, first: Path):
        self.parent = first.parent
        self.first = first
        _sweep(first)
        with held():
            self.dir = Path(tempfile.mkdtemp(prefix=f".{first.name}.{os.getpid()}.",
                                             suffix=".frames", dir=self.parent))

    def path(self, name: str) -> Path:
        return self.dir / Path(name).name

    def commit(self, targets: list[Path]) -> list[Path]:
        """Move every staged file to its target (signals wait until all are moved)."""
        moved = []
        with held():
            try:
                for t in targets:
                    os.replace(self.path(t.name), t)
                    moved.append(t)
            except OSError as e:
                for t in moved:
                    try:
                        os.unlink(t)
                    except OSError:
                        pass
                raise atomic.WriteError(t, e) from None
        return moved

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)


def _sweep(first: Path) -> None:
    """Remove stale staging directories of the frame files starting with `first`."""
    names = re.compile(rf"\.{re.escape(first.name)}\.(\d+)\.[a-z0-9_]{{8}}\.frames", re.ASCII)
    try:
        entries = list(os.scandir(first.parent))
    except OSError:
        return
    now = time.time()
    for entry in entries:
        m = names.fullmatch(entry.name)
        if m is None or not entry.is_dir(follow_symlinks=False):
            continue
        try:
            gone = os.name == "posix" and not atomic._running(int(m.group(1)))
            if gone or now - entry.stat(follow_symlinks=False).st_mtime > atomic.STALE_SECONDS:
                shutil.rmtree(entry.path, ignore_errors=True)
        except (OSError, ValueError, OverflowError):
            continue


def write_frames(frames, output, count: int, **kw) -> list[Path]:
    """Write an iterator of (index, rgba) pairs (or Frames) from anywhere — this process's
    render_frames, a cluster's results — as `Output.of(output, count, **kw)` names them;
    returns the paths written. See Output.write."""
    return Output.of(output, count, **kw).write(frames)
