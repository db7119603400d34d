#!/usr/bin/env python3
"""Draw docs/gallery/mesh.png and mesh-sharp.png: meshes made by `Scene.mesh`, read back from
the STL files that `sdflang mesh` writes, drawn flat-shaded with their triangles' edges, by a
small numpy z-buffer (no renderer of sdflang's own is involved: this is the files' content as
it is).

    python docs/make_mesh_picture.py

mesh.png is the benchmark's four shapes (a sphere, a box, a torus and a capsule) at 56 cells
along its box's longest side; mesh-sharp.png a box with a ball taken out of it at 28 cells,
by marching cubes (left) and by dual contouring (right).
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

DOCS = Path(__file__).resolve().parent
sys.path.insert(0, str(DOCS.parent))

import sdflang  # noqa: E402
from sdflang import image  # noqa: E402
from sdflang.geometry.meshfiles import write_mesh  # noqa: E402

SCENE = """
let clay = material(color = (0.8, 0.7, 0.6), specular = 0);
clay {
  translate(-2.2, 0, 0.3) sphere(1);
  translate(0, -0.25, 0) box(1.5);
  translate(2.2, -0.7, 0) torus(0.8, 0.3);
  capsule((-1.2, -0.6, 2.2), (1.4, 0.4, 2.4), 0.4);
}
"""
SHARP = "difference { box(1.5); sphere(0.95); }"
WIDTH, HEIGHT, SUPER = 960, 480, 3


def read_stl(path: Path):
    data = path.read_bytes()
    n = int(np.frombuffer(data, "<u4", 1, 80)[0])
    rec = np.frombuffer(data, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                        n, 84)
    return rec["v"].astype(np.float64)  # (F, 3, 3)


def look_at(eye, target):
    f = np.asarray(target, float) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, (0.0, 1.0, 0.0))
    r /= np.linalg.norm(r)
    return r, np.cross(r, f), f


def draw(tri: np.ndarray, eye=(1.0, 4.6, 6.4), target=(0.0, -0.35, 0.7), zoom=3.5,
         width=WIDTH) -> np.ndarray:
    w, h = width * SUPER, HEIGHT * SUPER
    eye = np.asarray(eye, dtype=np.float64)
    r, u, f = look_at(eye, target)
    focal = zoom * h / 2
    cam = np.stack([(tri - eye) @ r, (tri - eye) @ u, (tri - eye) @ f], axis=-1)
    sx = w / 2 + focal * cam[..., 0] / cam[..., 2]
    sy = h / 2 - focal * cam[..., 1] / cam[..., 2]
    depth = cam[..., 2]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    facing = np.einsum("ij,ij->i", normal, tri.mean(axis=1) - eye) < 0
    light = np.array([-0.6, 0.7, 0.4])
    light /= np.linalg.norm(light)
    shade = 0.18 + 0.82 * np.clip(normal @ light, 0, 1)
    zbuf = np.full((h, w), np.inf)
    rgb = np.zeros((h, w, 3))
    clay = np.array([0.8, 0.7, 0.6])
    edge = 0.5 * SUPER  # the width of the drawn edges, in (supersampled) pixels
    for i in np.nonzero(facing)[0]:
        x, y, z = sx[i], sy[i], depth[i]
        x0, x1 = int(max(0, np.floor(x.min()))), int(min(w - 1, np.ceil(x.max())))
        y0, y1 = int(max(0, np.floor(y.min()))), int(min(h - 1, np.ceil(y.max())))
        if x0 > x1 or y0 > y1:
            continue
        px, py = np.meshgrid(np.arange(x0, x1 + 1) + 0.5, np.arange(y0, y1 + 1) + 0.5)
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        if area == 0:
            continue
        b = np.stack([((x[(k + 1) % 3] - px) * (y[(k + 2) % 3] - py)
                       - (x[(k + 2) % 3] - px) * (y[(k + 1) % 3] - py)) / area
                      for k in range(3)])
        inside = (b >= 0).all(axis=0)
        if not inside.any():
            continue
        zz = (b * z[:, None, None]).sum(axis=0)
        window = zbuf[y0:y1 + 1, x0:x1 + 1]
        win = inside & (zz < window)
        # the distance in pixels to the nearest edge: barycentric over its height's gradient
        lengths = np.array([np.hypot(x[(k + 2) % 3] - x[(k + 1) % 3],
                                     y[(k + 2) % 3] - y[(k + 1) % 3]) for k in range(3)])
        to_edge = (b * (abs(area) / np.maximum(lengths, 1e-9))[:, None, None]).min(axis=0)
        colour = np.where((to_edge < edge)[..., None], clay * shade[i] * 0.55, clay * shade[i])
        window[win] = zz[win]
        rgb[y0:y1 + 1, x0:x1 + 1][win] = colour[win]
    background = np.array([0.82, 0.85, 0.9])
    rgb[np.isinf(zbuf)] = background
    return rgb.reshape(HEIGHT, SUPER, width, SUPER, 3).mean(axis=(1, 3))


def through_stl(m):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "mesh.stl"
        write_mesh(path, m)
        return read_stl(path)


def save(rgb, name: str, what: str) -> None:
    rgba = np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,))], axis=-1).astype(np.float32)
    out = DOCS / "gallery" / name
    image.write(out, rgba)
    print(f"{out}: {what}")


def main() -> None:
    m = sdflang.load(SCENE).mesh(resolution=56)
    save(draw(through_stl(m)), "mesh.png", f"{len(m.faces)} triangles, {len(m.vertices)} vertices")
    sharp = sdflang.load(SHARP)
    panels = []
    for method in ("mc", "dual"):
        m = sharp.mesh(resolution=28, method=method)
        panels.append(draw(through_stl(m), eye=(2.2, 2.6, 3.4), target=(0, -0.05, 0), zoom=2.6,
                           width=WIDTH // 2))
    save(np.concatenate(panels, axis=1), "mesh-sharp.png", "marching cubes | dual contouring")


if __name__ == "__main__":
    main()
