"""The whole OpenCL program of a scene: the hand-written library, field kernels and tracer
around the generated scene functions (or the tape interpreter), and the uniform buffer that
feeds it: its field's part (`field_values`: what every kernel reads) and its frame's part
(`frame_values`: the camera, lights and the rest that only the tracer reads), packed by the
layout table (layout.py). One program serves every consumer: render, eval, mesh, contour and
bake (the object that owns it on a device: opencl/scene_program.py)."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from .. import cachedir
from ..ir import eval_sym, reachable
from ..resources import read_text
from .. import shading
from ..shading import (AMBIENT, MARCH_MODES, SHADOW_MODES, camera_basis, flat_background,
                       flat_view, lights, shadow_escape, vec)
from .codegen import SCENE_BASE, Emitted, emit_scene
from .hostfill import fill_source
from .layout import LIGHT_STRIDE, describe, defines as layout_defines, pack
from ..library import family_ops, kernel_files
from . import tape
from .tape import DEPTH, Tape, TooDeep, TooLong, cases, defines, encode, library_ops

LIBRARY = ("prelude.cl", "sdf.cl", "ops.cl")
FIELD = "field.cl"  # the kernels at points and on lattices
TRACER = "trace.cl"  # camera, tracer, shading
INTERPRETER = "tape.cl"  # the tape engine's scene functions, around ...
INTERPRETER_RUN = "tape_run.cl"  # ... the interpreter, written out once per width (tape.cl)
# lanes -> (TX, TY, PACKETS): a work-item traces PACKETS packets of TX x TY pixels, one pixel a
# lane: 8 x 2 with 16 lanes (AVX-512), 8 x 1 with 8 (AVX2); three packets interleaved step by step
# keep the core busy (docs/rendering.md, "Packets")
PACKET_SHAPES = {16: (8, 2, 3), 8: (8, 1, 3)}

ENGINES = ("auto", "compiled", "tape")
# `auto` (docs/rendering.md, "Engines"): the tape when the straight-line code would be this big
# (IR nodes reached, a shared sub-scene counted once, a polygon's vertices too), since PoCL's
# compile time grows with the code and the tape's build is paid once per machine ...
TAPE_FROM_NODES = 400
# ... else the compiled engine if its program for this scene was built on this machine before
# (PoCL's cache has it), or if the job is big enough to pay for its compile: work = rays (or
# points) x IR size x (1 + shadow-casting lights). On the examples (bench/README.md) the tape
# takes 1.3-2x the compiled time, 1-4e-9 s per unit of work, and a compile about a second:
# from 2e9 the compile is about paid for
COMPILE_FROM_WORK = 2e9


class EngineError(Exception):
    """The asked-for engine cannot run this scene."""


def ir_size(scene) -> int:
    """The size of the scene's straight-line code, roughly: IR nodes reached (a shared one
    once), a polygon counting its vertices too (its loop is unrolled)."""
    cached = getattr(scene, "_ir_size", None)
    if cached is None:
        cached = scene._ir_size = sum(
            1 + (len(n.args[0]) if n.op == "polygon" else
                 int(n.args[0]) if n.op == "regular_polygon" else 0)
            for n in reachable(scene.root))
    return cached


def small_enough(scene) -> bool:
    """Whether `auto` may take the compiled engine for the scene at all (TAPE_FROM_NODES)."""
    return ir_size(scene) < TAPE_FROM_NODES


def engine_for(scene, requested: str | None = None, work: float | None = None,
               frames: bool = True) -> str:
    """`compiled` or `tape`: the request, else (auto) by the scene's size, whether its compiled
    program is built already and the `work` of the job at hand (see COMPILE_FROM_WORK). A job
    without `frames` (eval, mesh, contour, bake: the field's kernels only) also takes the
    compiled engine for a small scene while the interpreter is not built: the scene's field
    program (field_source) builds in less time than the interpreter and its kernels' first
    launches cost a fraction of the interpreter's (docs/rendering.md, "Engines")."""
    requested = requested or "auto"
    if requested not in ENGINES:
        raise EngineError(f"unknown engine `{requested}` (one of: {', '.join(ENGINES)})")
    if requested == "auto":
        built = compiled_is_built(scene) or (not frames and field_is_built(scene))
        if small_enough(scene) and (built or (
                work is not None and work * ir_size(scene) >= COMPILE_FROM_WORK) or (
                not frames and not tape_is_built(scene.dim, tape_ops(scene)))):
            return "compiled"
        try:
            scene_tape(scene)
        except TooDeep:
            return "compiled"
        return "tape"
    if requested == "tape":
        try:
            scene_tape(scene)
        except TooLong as e:
            raise EngineError(f"{e}: use --engine compiled") from None
        except TooDeep as e:
            raise EngineError(f"the scene nests deeper than the tape interpreter's stacks "
                              f"({DEPTH}, {e}): use --engine compiled") from None
    return requested


def first_of_machine(scene) -> bool:
    """Whether `scene` is what a machine that has not built the interpreter yet should compile
    rather than wait for the interpreter: its own program costs about what the interpreter's
    build and first launch do and renders about twice as fast. The command line's render takes
    it so when it will build the interpreter in the background next (opencl/prebuild.py), so
    that later new scenes start at once; elsewhere auto builds the interpreter."""
    if not small_enough(scene) or tape_is_built(scene.dim, tape_ops(scene)):
        return False
    try:
        scene_tape(scene)
    except TooDeep:
        return False
    return True


def compiled_source(scene) -> tuple[str, str]:
    """The compiled engine's program text of a scene and its sha256 (made once per scene)."""
    cached = getattr(scene, "_cl_source", None)
    if cached is None:
        text = full_source(scene)
        cached = scene._cl_source = (text, hashlib.sha256(text.encode()).hexdigest())
    return cached


def field_source(scene) -> tuple[str, str]:
    """The compiled engine's field program of a scene (library, scene and field kernels, no
    tracer: what a job without frames builds when the whole program is not built already,
    SceneProgram.build) and its sha256."""
    cached = getattr(scene, "_cl_field_source", None)
    if cached is None:
        text = field_only_source(scene)
        cached = scene._cl_field_source = (text, hashlib.sha256(text.encode()).hexdigest())
    return cached


_TAPE_SOURCES: dict = {}  # (dim, library ops) -> (text, sha256)


def tape_program(dim: int, extra: frozenset = frozenset()) -> tuple[str, str]:
    """The tape interpreter's program text for scenes of dimension `dim` and its sha256: the
    core's instructions and those of the library ops in `extra` (a scene's: tape_ops, every op
    of the families it uses). Every scene of the same families shares one program; one of core
    ops only, the common one."""
    key = (dim, frozenset(extra))
    cached = _TAPE_SOURCES.get(key)
    if cached is None:
        text = tape_source(dim, key[1])
        cached = _TAPE_SOURCES[key] = (text, hashlib.sha256(text.encode()).hexdigest())
    return cached


def scene_ops(scene) -> frozenset:
    """The library ops (beyond the core) the scene's IR uses (made once per scene)."""
    cached = getattr(scene, "_library_ops", None)
    if cached is None:
        cached = scene._library_ops = library_ops(scene.root) if scene.root is not None \
            else frozenset()
    return cached


def tape_ops(scene) -> frozenset:
    """The library ops of the tape interpreter that runs `scene`: every op of the families it
    uses (library.family_ops)."""
    return family_ops(scene_ops(scene))


def source_of(scene, engine: str, frames: bool = True) -> tuple[str, str]:
    """The program text (and its sha256) that runs `scene` on `engine`: without `frames`, the
    compiled engine's field program (field_source; the tape has one program for all); `grid`:
    a bake's (opencl/grid.py)."""
    if engine == "grid":
        from .grid import grid_program

        return grid_program(scene.dim)
    if engine == "tape":
        return tape_program(scene.dim, tape_ops(scene))
    return compiled_source(scene) if frames else field_source(scene)


def _marker(digest: str) -> Path:
    return cachedir.root() / "compiled" / digest[:40]


def is_built(digest: str) -> bool:
    """Whether this machine built the program of this source before (so PoCL has it): its
    marker holds the source's whole sha256, sealed (cachedir.seal); anything else there is no
    marker."""
    marker = _marker(digest)
    if cachedir.read_sealed(marker) == digest.encode():
        return True
    if os.path.lexists(marker):
        cachedir.remove(marker)
        cachedir.damaged("a build marker")
    return False


def mark_built(digest: str) -> None:
    if not is_built(digest):
        cachedir.write_sealed(_marker(digest), digest.encode())


def compiled_is_built(scene) -> bool:
    """Whether this machine built the scene's compiled program before."""
    return is_built(compiled_source(scene)[1])


def field_is_built(scene) -> bool:
    """Whether this machine built the scene's compiled field program before."""
    return is_built(field_source(scene)[1])


def tape_is_built(dim: int, extra: frozenset = frozenset()) -> bool:
    """Whether this machine built the tape interpreter for `dim` (with the library ops
    `extra`) before."""
    return is_built(tape_program(dim, extra)[1])


def scene_code(scene) -> Emitted:
    cached = getattr(scene, "_emitted", None)
    if cached is None:
        cached = emit_scene(scene.root, scene.dim)
        scene._emitted = cached
    return cached


def scene_tape(scene) -> Tape:
    cached = getattr(scene, "_tape", None)
    if cached is None:
        cached = scene._tape = encode(scene.root, scene.dim)
    return cached


def _library(header: str, ops=()) -> list[str]:
    """The library's text: the core's files and those of the families of the IR ops `ops`."""
    parts = [header] if header else []
    parts.append("// ---- the uniform buffer's offsets (sdflang/opencl/layout.py)\n"
                 + layout_defines())
    for name in LIBRARY + kernel_files(ops):
        parts.append(f"// ---- kernels/{name}\n" + read_text("kernels", name))
    return parts


def full_source(scene, header: str = "") -> str:
    """One self-contained OpenCL C text: library, scene, field kernels and tracer."""
    parts = _library(header, scene_ops(scene))
    parts.append("// ---- the scene\n" + scene_code(scene).source)
    return "\n".join(parts + _kernels())


def field_only_source(scene) -> str:
    """full_source without the tracer: library, scene and field kernels."""
    parts = _library("", scene_ops(scene))
    parts.append("// ---- the scene\n" + scene_code(scene).source)
    return "\n".join(parts + _kernels(frames=False))


def _kernels(frames: bool = True) -> list[str]:
    return [f"// ---- kernels/{name}\n" + read_text("kernels", name)
            for name in ((FIELD, TRACER) if frames else (FIELD,))]


def tape_source(dim: int, extra: frozenset = frozenset()) -> str:
    """The tape engine's program for every scene of dimension `dim` using the library ops
    `extra`: library, interpreter (with the registry's generated cases, tape.cases), field
    kernels and tracer."""
    parts = _library("", extra)
    parts.append(f"// ---- the tape interpreter's opcodes (sdflang/opencl/tape.py)\n"
                 f"#define SCENE_{dim}D 1\n#define TAPE_DEPTH {DEPTH}\n{defines()}")
    run = read_text("kernels", INTERPRETER_RUN).replace("// @GENERATED_CASES@", cases(extra))
    interpreter = read_text("kernels", INTERPRETER).replace(
        "// @TAPE_RUN@", f"// ---- kernels/{INTERPRETER_RUN}\n" + run)
    parts.append(f"// ---- kernels/{INTERPRETER}\n" + interpreter)
    return "\n".join(parts + _kernels())


def tape_values(scene, params: dict) -> np.ndarray:
    return scene_tape(scene).values(params)


def field_values(scene, params: dict, engine: str = "compiled") -> tuple[dict, list]:
    """The field's part of U (layout.py) for `params`: its fields by name (U_CONTRACT 1: the
    contract's distances) and, for the compiled engine, the scene's slots (the tape carries
    its own)."""
    slots = scene_code(scene).slots if engine == "compiled" else ()
    memo: dict = {}
    return {"CONTRACT": (1.0,)}, [float(eval_sym(x, params, memo)) for x in slots]


def field_uniforms(scene, params: dict, engine: str = "compiled") -> np.ndarray:
    """U for the field's kernels: its field's part, the frame's left 0."""
    values, slots = field_values(scene, params, engine)
    return pack(values, slots, parts=("field",))


def frame_values(scene, params: dict, render) -> dict:
    """The frame's part of U (layout.py) by field name: camera, render settings, background,
    lights, the escape block, the flat view. `render`: the scene's RenderSettings, resolved
    for `params`."""
    out: dict = {}
    st = scene.settings
    eye, fwd, right, up, tan_half = camera_basis(st, params)
    out.update(EYE=eye, FWD=fwd, RIGHT=right, UP=up, TAN=(tan_half,), EPS=(render.epsilon,),
               TMAX=(render.max_distance,), SHADOWS=(SHADOW_MODES[render.shadows],),
               SOFT=(render.shadow_softness,), AMBIENT=(AMBIENT,), AO=(float(render.ao),),
               FOG=(render.fog,), MARCH=(MARCH_MODES[render.march],), STEP=(render.step,))
    memo: dict = {}
    flat = flat_view(scene)  # a 2D scene without a camera: shown flat (kernels/trace.cl)
    top, bottom = st.background if flat is None else flat_background(scene)
    if flat is not None:
        out["FLAT"] = flat
    out["BG_TOP"] = vec(top, params, memo)
    out["BG_BOTTOM"] = vec(bottom, params, memo)
    ls = lights(st, params) if scene.dim == 3 else []
    out["NLIGHTS"] = (len(ls),)
    rows = [(kind, *v, *rgb) for kind, v, rgb in ls]
    out["LIGHTS"] = [x for row in rows for x in (*row, *(0.0,) * (LIGHT_STRIDE - len(row)))]
    out.update(escape_values(scene))
    return out


def uniforms(scene, params: dict, render, engine: str = "compiled", row0: int = 0) -> np.ndarray:
    """The whole uniform buffer U (float32) of a render: both parts (layout.py), U_CONTRACT 0
    (the tracer's tighter bounds outside groups' boxes). `render`: the scene's RenderSettings,
    resolved for `params`; `row0`: the image row the pixel buffers start at (a band)."""
    values, slots = field_values(scene, params, engine)
    wide = {"WIDE": (float(tape.WIDE),)} if engine == "tape" else {}  # (the tape's alone)
    return pack({**values, "CONTRACT": (0.0,), **frame_values(scene, params, render),
                 "ROW0": (float(row0),), **wide}, slots)


def escape_values(scene) -> dict[str, tuple]:
    """The escape block's fields (shading.shadow_escape: where shadow rays may stop), by name;
    none when the scene has no escape (the block stays 0)."""
    escape = shadow_escape(scene) if scene.dim == 3 else None
    if escape is None:
        return {}
    lo, hi, planes, above = escape
    out = {"ESC": (1.0,), "ABOVE": (float(above and shading.SOFT_EXIT),),
           "SPANS": (float(above and shading.RAY_SPANS),),
           "FLOOR": (float(shading.floor_steps_apply(escape)),),
           "ESC_PLANES": (float(len(planes)),),
           "ESC_PLANE": tuple(x for n, o in planes for x in (*n, o))}
    if lo is not None:
        out.update(ESC_BOX=(1.0,), ESC_LO=tuple(lo), ESC_HI=tuple(hi))
    return out


def standalone_source(scene) -> str:
    """full_source with a header saying how a plain OpenCL host builds and runs it."""
    code = scene_code(scene)
    values = scene.param_values()
    u = uniforms(scene, values, scene.settings.render.resolved(values))
    slots = ", ".join(f"{x:.9g}" for x in u[SCENE_BASE:]) or "none"
    fill = fill_source(scene, scene.settings.render, code.slots, escape_values(scene))
    name = "".join(ch if ch.isprintable() else "?" for ch in scene.source.name)
    header = f"""// Generated by sdflang from {name}: a self-contained OpenCL C 1.2 program.
//
// Kernels (global sizes: render (ceil(tile_w/TX), ceil(tile_h/(TY*PACKETS))), eval_* (n/LANES),
// eval_lattice (m)):
//   render(float *rgba, float *aov, constant float *U, float *T, int W, int H, int ox, int oy,
//          int tw, int th, int max_steps, int want_aov)
//          -> RGBA (4 floats/pixel) and t, normal xyz, steps (5/pixel)
//   eval_dist(float *x, float *y, float *z, float *out, constant float *U, float *T, int n)
//          (n a multiple of LANES; points as planes, z unused in 2D)
//   eval_color(float *x, float *y, float *z, float *rgb_planes, constant float *U, float *T, int n)
//   eval_gradient(float *x, float *y, float *z, float *xyz_planes, constant float *U, float *T,
//          int n): the tetrahedral stencil (2D: central differences), step
//          max(5e-4, 2e-5*|p|)
//   eval_lattice(float *ox, float *oy, float *oz, float *out, constant float *U, float *T,
//          float h, int n, int m): distances at origin[b] + h*(i, j, k) for m bricks of n^3
//          (n^2 in 2D) points, out[b][i][j][k], the last axis fastest
// The eval_* kernels read only the field's part of U (set U_CONTRACT to 1 for them).
// T is not read by this (straight-line) program: pass any buffer of one float.
// Build options (all optional): -DLANES=16|8|1 -DTX=8 -DTY=2|1 -DPACKETS=3 (TX*TY = LANES:
// 16 lanes for AVX-512 CPUs, 8 for AVX2), and -DSDF_TARGET_FIX
// on x86-64 PoCL (restores inlining of builtins there).
// The uniform buffer U (floats), at the offsets the program's U_* #defines name:
{describe(slots=slots)}
// ({scene.dim}D scene, {len(code.slots)} scene uniforms)
// To set params, fill U with sdf_fill_uniforms(u, params) (at the end of this file: plain C
// too, to copy into a host program) or run its kernel fill_uniforms on the device.
"""
    return full_source(scene, header) + "\n" + fill
