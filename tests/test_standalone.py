"""The standalone file of `sdflang compile`: its sdf_fill_uniforms(u, params) fills the uniform
buffer from the params as the runtime does, on the device (its kernel fill_uniforms) and as plain
C on the host."""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess

import numpy as np
import pytest

import sdflang
from sdflang.opencl.codegen import SCENE_BASE
from sdflang.opencl.layout import FIELDS
from sdflang.opencl.program import uniforms

SCENES = {
    "3d": ("param r = 1 in 0.5 .. 2;\nparam c = (0, 0, 0);\nparam h = 2 in 0 .. 5;\n"
           "param k = 0.3 in 0.01 .. 1;\n"
           "camera(eye = (0, h, 6), target = c, fov = 40 + 10 * r);\n"
           "light(direction = (-1, -h, -0.5), intensity = r / 2);\n"
           "light(position = c + (0, 3, 0), color = (1, k, 0.5));\n"
           "background(top = (k, 0.5, 1), bottom = (0.2, 0.2, k));\n"
           "render(fog = r / 10, epsilon = k * 1e-3, max_distance = 50 * r, shadow_softness = 4 + r,"
           " exposure = 1);\n"
           "plane((0, 1, 0), -1);\n"
           "smooth_union(k) {\n  translate(c) box((2 * r, r, (r + 0.5) / 2), round = r / 4);\n"
           "  translate(1.5, sin(r), 0) sphere(r > 1 ? r - 0.5 : 0.25 + r % 0.3);\n"
           "  rotate(y = 30 * r) torus(max(r, 0.8), min(k, 0.2));\n}\n"),
    "2d": "param w = 1 in 0.5 .. 3;\nrotate(z = w * 10) rect((2 * w, 1), round = w / 10);\ncircle(abs(w - 2) + 0.1);\n",
    "no-params": "sphere(1);\n",
}
OTHER = {"r": 1.6, "c": (0.3, -0.2, 0.5), "h": 3.5, "k": 0.7, "w": 2.5}


def _params(scene, values) -> np.ndarray:
    flat = [np.atleast_1d(values[n]) for n in scene.params]
    return np.concatenate(flat).astype(np.float32) if flat else np.zeros(1, np.float32)


def _runtime_u(scene, values):
    return uniforms(scene, values, scene.settings.render.resolved(values))


@pytest.mark.parametrize("name", list(SCENES))
def test_fill_uniforms_kernel_gives_the_runtimes_buffer_and_distances(device, name):
    import pyopencl as cl

    scene = sdflang.load(SCENES[name])
    values = scene.param_values({n: OTHER[n] for n in scene.params})
    prg = cl.Program(device.ctx, scene.opencl_source()).build()
    want = _runtime_u(scene, values)
    mf = cl.mem_flags
    u = np.zeros(len(want), np.float32)
    ub = cl.Buffer(device.ctx, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=u)
    pb = cl.Buffer(device.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=_params(scene, values))
    prg.fill_uniforms(device.queue, (1,), None, ub, pb)
    cl.enqueue_copy(device.queue, u, ub)
    np.testing.assert_allclose(u, want, rtol=2e-6, atol=1e-6)
    # the distances through the filled buffer are the runtime's for these params
    u[FIELDS["CONTRACT"].at] = 1.0
    ub = cl.Buffer(device.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=u)
    n = 256
    pts = np.random.default_rng(3).uniform(-3, 3, (n, scene.dim)).astype(np.float32)
    planes = np.zeros((3, n), np.float32)
    planes[:scene.dim] = pts.T
    bufs = [cl.Buffer(device.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=np.ascontiguousarray(c))
            for c in planes]
    tb = cl.Buffer(device.ctx, mf.READ_ONLY, 4)
    out = np.empty(n, np.float32)
    ob = cl.Buffer(device.ctx, mf.WRITE_ONLY, out.nbytes)
    prg.eval_dist(device.queue, (n // 16,), None, *bufs, ob, ub, tb, np.int32(n))
    cl.enqueue_copy(device.queue, out, ob)
    runtime = scene.eval(pts, params={k: OTHER[k] for k in scene.params}, backend="opencl",
                         engine="compiled")
    np.testing.assert_allclose(out, runtime, atol=1e-5)
    if scene.params:  # non-default params: the buffer and the distances did change
        default = _runtime_u(scene, scene.param_values())
        assert np.abs(default[SCENE_BASE:] - want[SCENE_BASE:]).max() > 0.1
        assert np.abs(scene.eval(pts, backend="opencl") - out).max() > 0.05


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_fill_uniforms_is_plain_c_for_a_host(tmp_path):
    scene = sdflang.load(SCENES["3d"])
    src = scene.opencl_source()
    m = re.search(r"// ---- sdf_fill_uniforms: BEGIN.*?// ---- sdf_fill_uniforms: END", src, re.S)
    assert m, "the file marks the host function"
    (tmp_path / "fill.c").write_text("#include <math.h>\n" + m.group(0) + "\n")
    lib = tmp_path / "fill.so"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-Wno-unused-function", "-shared",
                    "-fPIC", "-O1", "-o", str(lib), str(tmp_path / "fill.c"), "-lm"], check=True)
    fill = ctypes.CDLL(str(lib)).sdf_fill_uniforms
    values = scene.param_values({n: OTHER[n] for n in scene.params})
    want = _runtime_u(scene, values)
    size = int(re.search(r"#define SDF_UNIFORMS (\d+)", m.group(0)).group(1))
    assert size == len(want)
    u = np.zeros(size, np.float32)
    p = _params(scene, values)
    fill(u.ctypes.data_as(ctypes.c_void_p), p.ctypes.data_as(ctypes.c_void_p))
    np.testing.assert_allclose(u, want, rtol=2e-6, atol=1e-6)


def test_the_header_names_each_params_place():
    src = sdflang.load(SCENES["3d"]).opencl_source()
    assert "//   params: [0] r, [1:4] c, [4] h, [5] k (SDF_PARAMS floats)" in src
    assert "#define SDF_PARAMS 6" in src
    assert "sdf_fill_uniforms(u, params)" in src.split("// ---- kernels/prelude.cl")[0]


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_every_scalar_op_has_the_runtimes_value_in_c(tmp_path):
    from sdflang.ir import SCALAR_OPS, Sym, eval_sym
    from sdflang.opencl.hostfill import _C_OPS, C_HELPERS, _Writer

    assert set(_C_OPS) == set(SCALAR_OPS)
    a, b, c = (Sym("param", ("p", i)) for i in range(3))
    args = {1: (a,), 2: (a, b), 3: (c, a, b)}
    w = _Writer({"p": 0})
    cases = []
    for op, (_, vectorised) in SCALAR_OPS.items():  # a ufunc or a lambda: its arity
        n = getattr(vectorised, "nin", None) or vectorised.__code__.co_argcount
        cases.append(Sym(op, args[n]))
    outs = [w.value(s) for s in cases]
    body = "\n".join(w.lines) + "\n" + "\n".join(f"    u[{i}] = {o};" for i, o in enumerate(outs))
    (tmp_path / "ops.c").write_text("#include <math.h>\n" + C_HELPERS +  # the file's own
                                    "void ops(float *u, const float *params) {\n" + body + "\n}\n")
    lib = tmp_path / "ops.so"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-shared", "-fPIC", "-o", str(lib),
                    str(tmp_path / "ops.c"), "-lm"], check=True)
    fn = ctypes.CDLL(str(lib)).ops
    for p in ([0.3, 0.7, 1.0], [-0.4, 0.25, 0.0], [0.5, 0.5, 2.0]):
        params = np.array(p, np.float32)
        u = np.zeros(len(cases), np.float32)
        fn(u.ctypes.data_as(ctypes.c_void_p), params.ctypes.data_as(ctypes.c_void_p))
        want = np.array([eval_sym(s, {"p": params.astype(np.float64)}) for s in cases])
        for op, got, exp in zip(SCALAR_OPS, u, want):
            assert got == pytest.approx(exp, rel=1e-5, abs=1e-6, nan_ok=True), (op, p)
