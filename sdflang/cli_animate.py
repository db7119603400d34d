"""`sdflang render SCENE --frames N --animate NAME=FROM..TO [--ease] [--fps F]`: an animation
(docs/animation.md). cli.render hands a job here when it has any of these options or writes a
video; the plan, the frames and the writer are sdflang/animation.py.

Rules of the options: --frames and --animate go together (an animation without a param that
changes would be N copies of one picture: a usage error, as is --animate without --frames);
--ease belongs to an animation; --fps sets a video's or animated image's rate (frame files
carry none: it is accepted and has no effect on them); a video needs --frames.
"""
from __future__ import annotations

import time
from pathlib import Path

import click

from . import animation, cli_cluster, diagnostics as dg
from .console import Console


class _Notes:
    """The `progress` of a frame's render: only its build notes (`compiling the scene…`);
    the progress line counts frames."""

    def __init__(self, console):
        self.console = console

    def building(self, text: str) -> None:
        self.console.note(f"sdflang: {text}…")

    def __call__(self, done, total) -> None:
        pass


def options(f):
    """The animation options of `sdflang render` (they reach cli.render as **animation, and
    pass through it to `render` below: an option added here needs no edit of cli.py)."""
    for opt in reversed(OPTIONS):
        f = opt(f)
    return f


OPTIONS = [
    click.option("--frames", type=click.IntRange(1, animation.MAX_FRAMES), metavar="N",
                 help="an animation of N frames (with --animate): -o out_####.png (the #s are "
                 "the frame number), out.png (out_0000.png…), out.mp4, out.gif or out.webp  "
                 "[default: SCENE's stem + _0000.png…]"),
    click.option("--animate", "animates", multiple=True, metavar="NAME=FROM..TO",
                 help="a param that goes from FROM (frame 0) to TO (the last frame); a vector "
                 "as 1,2,3..4,5,6; repeatable"),
    click.option("--ease", is_flag=True, help="animate by a smoothstep (slow in, slow out), "
                 "not linearly"),
    click.option("--fps", type=click.FloatRange(0, 1000, min_open=True), metavar="F",
                 help="frames per second of a video or animated image  [default: 24]"),
]


def wanted(output, frames=None, animates=(), ease=False, fps=None, **more) -> bool:
    """Whether a render is an animation: any animation option given, or a video's -o. (Options
    added to OPTIONS for other jobs, `more`, do not make one: a single frame's render gets them
    in cli.render's **animation too.)"""
    return (frames is not None or bool(animates) or ease or fps is not None
            or Path(output or "").suffix.lower() in animation.VIDEOS)


def check_options(output, frames, animates, ease, fps) -> None:
    """Usage errors of the animation options that need no scene."""
    video = output is not None and Path(output).suffix.lower() in animation.VIDEOS
    if frames is None:
        if animates:
            raise click.UsageError("--animate needs --frames N (how many frames)")
        if video:
            raise click.UsageError(f"cannot write {output}: a video needs --frames N and "
                                   f"--animate NAME=FROM..TO")
        given = "--ease" if ease else "--fps"
        raise click.UsageError(f"{given} belongs to an animation: --frames N --animate "
                               f"NAME=FROM..TO")
    if not animates:
        raise click.UsageError("--frames needs --animate NAME=FROM..TO (a param that changes "
                               "from frame to frame)")


def render(scene_path: str, output, params, aovs, *, width, height, aa, backend, device,
           view, engine, quiet, scene_meta, frames=None, animates=(), ease=False, fps=None,
           **more) -> int:
    """The animation half of `sdflang render` (see the module's text); returns the status.
    `scene_meta(path, scene, frame, params)` is render's metadata of an image (the frame's
    file carries it as `render --set` would, its own render_seconds aside)."""
    from . import cli_bake
    from .cli import _SceneFailed, _imports, _load, _not_an_input
    from .opencl.program import EngineError
    from .opencl.runtime import DeviceError

    check_options(output, frames, animates, ease, fps)
    if cli_bake.is_bake(scene_path):
        raise click.UsageError(f"{scene_path} is a bake: it has no params to animate")
    fps = animation.DEFAULT_FPS if fps is None else fps
    try:
        ends = animation._ends(list(animates))  # the syntax first: before the scene is read
    except dg.SdfError as e:
        raise _SceneFailed(e.diagnostics) from None
    s = _load(scene_path)
    if s.root is None:
        raise _SceneFailed([dg.TypeErr(None, f"{scene_path} has no shapes to render")])
    console = Console(quiet)
    engines = None
    used: list = []
    try:
        values = animation.plan(s, frames, ends, ease, params)
        out = animation.Output.of(
            output, frames, scene_path, fps=fps, aovs=aovs,
            meta=lambda f: {**scene_meta(scene_path, s, f, f.params), "view": view})
        for path in out.names():
            _not_an_input(path, [(scene_path, "the scene")] + _imports(s))
        if out.video and out.target.suffix.lower() == ".mp4":
            from .render import merged_settings

            st = merged_settings(s, s.param_values(values[0]), width=width, height=height,
                                 aa=aa if view == "beauty" else 1)
            animation.check_even(st.width, st.height)
        if backend == "opencl" and cli_cluster.requested() is None:
            from .live import Engines

            engines = Engines(s, device=device, engine=engine)
        start = time.perf_counter()
        size = []

        def on_frame(k, fr):
            used.append(fr.engine)
            size[:] = fr.rgba.shape[:2]
            done, secs = len(used), time.perf_counter() - start
            console.status(f"frame {done}/{frames} ({fr.engine or 'oracle'}), "
                           f"{done / secs:.1f} frames/s, {secs / done * (frames - done):.0f} s "
                           f"left")

        # the frames' source: this process (a cluster's results would come in here, as
        # Frames in any order: animation.Output.write)
        if cli_cluster.requested() is not None:  # --scheduler / --workers: cluster.py
            source = cli_cluster.frames(s, values, width=width, height=height, aa=aa,
                                        backend=backend, device=device, view=view,
                                        aov=bool(aovs), engine=engine)
        else:
            source = animation.render_frames(s, frames, ends, params=params, width=width,
                                             height=height, aa=aa, backend=backend,
                                             device=device, view=view, aov=bool(aovs),
                                             engines=engines, plan_values=values,
                                             progress=_Notes(console))
        try:
            out.write(source, on_frame)
        finally:
            console.clear_line()
    except dg.SdfError as e:
        raise _SceneFailed(e.diagnostics) from None
    except (DeviceError, EngineError) as e:
        raise click.UsageError(str(e)) from None
    finally:
        if engines is not None:
            engines.close()
    secs = time.perf_counter() - start
    h, w = size
    console.note(f"{out.shown}: {frames} frame{'s' if frames != 1 else ''} {w}x{h}, "
                 f"{animation.engines_summary(used)}, {secs:.2f} s "
                 f"({frames / secs:.1f} frames/s)")
    return 0
