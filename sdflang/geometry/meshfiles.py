"""sdflang's own mesh writers, numpy-vectorised, each file written whole or not at all
(docs/geometry.md, "Mesh files"). `write_mesh(path, mesh)` picks the format by the extension.

Scene units are millimetres: 3MF says so (unit="millimeter"), GLB scales its node by 0.001
(glTF's unit is the metre), STL, PLY and OBJ have no unit and hold scene units as they are.
Vertex indices fit every format: Mesh.faces is int32, so there are fewer than 2**31 vertices
(PLY's int, glTF's UNSIGNED_INT and STL's uint32 triangle count all hold that)."""
from __future__ import annotations

import json
import threading
import zipfile
from pathlib import Path
from queue import Queue

import numpy as np

from ..image import linear_to_srgb
from . import text
from .types import Mesh


CHUNK = 1 << 16  # rows of text made at a time (OBJ, 3MF): the text in memory stays small


def _facet_normals(tri: np.ndarray) -> np.ndarray:
    """Unit normals (F, 3) of the triangles (F, 3, 3) by the right-hand rule; 0 for a
    degenerate one. Column by column: np.cross on (F, 3) rows is twice as slow."""
    a = tri.reshape(len(tri), 9).T
    e1, e2 = a[3:6] - a[0:3], a[6:9] - a[0:3]
    n = np.stack([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                  e1[0] * e2[1] - e1[1] * e2[0]])
    length = np.sqrt((n * n).sum(axis=0))
    length[length == 0] = np.inf
    return (n / length).T


def _stl(f, mesh: Mesh) -> None:
    """Binary STL: an 80-byte header, the triangle count, then per triangle its facet normal
    (from the vertices, by the right-hand rule), its three corners and a zero attribute."""
    tri = np.take(np.asarray(mesh.vertices, dtype=np.float32), mesh.faces, axis=0)  # (F, 3, 3)
    rec = np.empty(len(tri), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                              ("attr", "<u2")]))
    rec["n"], rec["v"], rec["attr"] = _facet_normals(tri), tri, 0
    f.write(b"binary STL written by sdflang".ljust(80, b" "))
    f.write(np.uint32(len(tri)).astype("<u4").tobytes())
    f.write(memoryview(rec).cast("B"))


def srgb8(colors: np.ndarray) -> np.ndarray:
    """Linear RGB (V, 3) as 8-bit sRGB display values (V, 3) uint8 (clipped to [0, 1])."""
    return np.rint(linear_to_srgb(colors.astype(np.float64)) * 255).astype(np.uint8)


def _ply(f, mesh: Mesh) -> None:
    """Binary little-endian PLY: vertices with x y z, nx ny nz (float) and, with colours,
    red green blue (uchar, sRGB); faces as a list (uchar count 3, int indices)."""
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4"),
              ("nx", "<f4"), ("ny", "<f4"), ("nz", "<f4")]
    if mesh.colors is not None:
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
    kinds = {"<f4": "float", "u1": "uchar"}
    header = ["ply", "format binary_little_endian 1.0", "comment written by sdflang",
              f"element vertex {len(mesh.vertices)}"]
    header += [f"property {kinds[t]} {name}" for name, t in fields]
    header += [f"element face {len(mesh.faces)}", "property list uchar int vertex_indices",
               "end_header"]
    f.write(("\n".join(header) + "\n").encode("ascii"))
    vert = np.empty(len(mesh.vertices), dtype=np.dtype(fields))
    for axis, name in enumerate("xyz"):
        vert[name] = mesh.vertices[:, axis]
        vert["n" + name] = mesh.normals[:, axis]
    if mesh.colors is not None:
        rgb = srgb8(mesh.colors)
        for axis, name in enumerate(("red", "green", "blue")):
            vert[name] = rgb[:, axis]
    f.write(memoryview(vert).cast("B"))
    face = np.empty(len(mesh.faces), dtype=np.dtype([("n", "u1"), ("v", "<i4", 3)]))
    face["n"], face["v"] = 3, mesh.faces
    f.write(memoryview(face).cast("B"))


def _obj(f, mesh: Mesh) -> None:
    """Wavefront OBJ: `v x y z` (with colours `v x y z r g b`, sRGB display values in [0, 1],
    the extension MeshLab, trimesh and Blender read), `vn` per vertex, faces `f a//a b//b c//c`
    (1-based, vertex and normal alike). Coordinates in fixed point, as many decimals as
    float32 holds at the largest |coordinate| (text.decimals_for); CHUNK rows at a time."""
    f.write(b"# written by sdflang\n")
    dv, dn = text.decimals_for(mesh.vertices), text.decimals_for(mesh.normals)
    rgb = None if mesh.colors is None else linear_to_srgb(mesh.colors.astype(np.float64))
    for kind, values, d in ((b"v ", mesh.vertices, dv), (b"vn ", mesh.normals, dn)):
        for at in range(0, len(values), CHUNK):
            x, y, z = (text.fixed(values[at:at + CHUNK, k], d) for k in range(3))
            line = [kind, x, b" ", y, b" ", z]
            if rgb is not None and kind == b"v ":
                r, g, b = (text.fixed(rgb[at:at + CHUNK, k], 4) for k in range(3))
                line += [b" ", r, b" ", g, b" ", b]
            f.write(text.rows(line + [b"\n"], len(x)))
    number = text.counting(len(mesh.vertices), start=1)
    for at in range(0, len(mesh.faces), CHUNK):
        faces = mesh.faces[at:at + CHUNK]
        a, b, c = (number[faces[:, k]] for k in range(3))
        f.write(text.rows([b"f ", a, b"//", a, b" ", b, b"//", b, b" ", c, b"//", c, b"\n"],
                          len(faces)))


def _pad(data: bytes, fill: bytes) -> bytes:
    return data + fill * (-len(data) % 4)


def _glb(f, mesh: Mesh) -> None:
    """glTF 2.0 binary: a JSON chunk and a BIN chunk, both 4-byte aligned; one node (scale
    0.001: scene millimetres to glTF's metres; y up in both) with one mesh of one triangle
    primitive: POSITION (with min and max), NORMAL, COLOR_0 (float VEC3, linear as glTF
    specifies) and UNSIGNED_INT indices, with a plain non-metallic material. A mesh without
    faces is a file with an empty scene (glTF allows no empty accessors)."""
    doc = {"asset": {"version": "2.0", "generator": "sdflang"}, "scene": 0}
    blobs = []
    if len(mesh.faces):
        arrays = [mesh.vertices.astype("<f4"), mesh.normals.astype("<f4")]
        if mesh.colors is not None:
            arrays.append(np.clip(mesh.colors, 0, 1).astype("<f4"))
        arrays.append(mesh.faces.astype("<u4").ravel())
        views, accessors, offset = [], [], 0
        for i, a in enumerate(arrays):
            blobs.append(a.tobytes())  # each a multiple of 4 bytes long
            last = i == len(arrays) - 1
            views.append({"buffer": 0, "byteOffset": offset, "byteLength": a.nbytes,
                          "target": 34963 if last else 34962})
            accessors.append({"bufferView": i, "componentType": 5125 if last else 5126,
                              "count": len(a), "type": "SCALAR" if last else "VEC3"})
            offset += a.nbytes
        accessors[0]["min"] = [float(x) for x in arrays[0].min(axis=0)]
        accessors[0]["max"] = [float(x) for x in arrays[0].max(axis=0)]
        attributes = {"POSITION": 0, "NORMAL": 1}
        if mesh.colors is not None:
            attributes["COLOR_0"] = 2
        doc.update(
            scenes=[{"nodes": [0]}],
            nodes=[{"mesh": 0, "scale": [0.001, 0.001, 0.001]}],
            meshes=[{"primitives": [{"attributes": attributes, "indices": len(arrays) - 1,
                                     "material": 0, "mode": 4}]}],
            materials=[{"pbrMetallicRoughness": {"metallicFactor": 0.0,
                                                 "roughnessFactor": 0.8}}],
            buffers=[{"byteLength": offset}], bufferViews=views, accessors=accessors)
    else:
        doc["scenes"] = [{}]
    chunks = [(b"JSON", _pad(json.dumps(doc, separators=(",", ":")).encode(), b" "))]
    if blobs:
        chunks.append((b"BIN\0", _pad(b"".join(blobs), b"\0")))
    total = 12 + sum(8 + len(data) for _, data in chunks)
    f.write(b"glTF" + np.array([2, total], dtype="<u4").tobytes())
    for kind, data in chunks:
        f.write(np.uint32(len(data)).astype("<u4").tobytes() + kind)
        f.write(data)


CORE_3MF = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
MATERIAL_3MF = "http://schemas.microsoft.com/3dmanufacturing/material/2015/02"
# the build item turns the scene's y-up frame into 3MF's z-up one: (x, y, z) -> (x, -z, y)
# (3MF's matrix is 4 rows of 3, applied to row vectors: the rows are the images of x, y, z)
Y_UP_TO_Z_UP = "1 0 0 0 0 1 0 -1 0 0 0 0"
_3MF_PARTS = {
    "[Content_Types].xml":
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
        '<Default Extension="rels" '
        'ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
        '<Default Extension="model" '
        'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>\n',
    "_rels/.rels":
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
        '<Relationship Target="/3D/3dmodel.model" Id="rel0" '
        'Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/>'
        '</Relationships>\n',
}
COMPRESSION_3MF = zipfile.ZIP_DEFLATED, 1  # the model part: deflate, fastest level


def _3mf_model(mesh: Mesh):
    """The 3D/3dmodel.model part, in pieces: one object of type model, its colours (one per
    distinct 8-bit sRGB colour) a colour group of the materials extension, referred to by
    every triangle's pid and p1 p2 p3 (the object's pid would do by the specification, but
    lib3mf, the 3MF consortium's own library, reads p1 p2 p3 only beside a pid)."""
    yield (f'<?xml version="1.0" encoding="UTF-8"?>\n<model unit="millimeter" '
           f'xml:lang="en-US" xmlns="{CORE_3MF}" xmlns:m="{MATERIAL_3MF}">\n'
           '<metadata name="Application">sdflang</metadata>\n<resources>\n').encode()
    if not len(mesh.faces):
        yield b"</resources>\n<build/>\n</model>\n"
        return
    colored = mesh.colors is not None
    if colored:
        rgb = srgb8(mesh.colors).astype(np.uint32)
        key = rgb[:, 0] << 16 | rgb[:, 1] << 8 | rgb[:, 2]
        palette, index = np.unique(key, return_inverse=True)
        index = index.ravel()
        yield (b'<m:colorgroup id="1">\n'
               + text.rows([b'<m:color color="#', text.hex6(palette), b'"/>\n'], len(palette))
               + b"</m:colorgroup>\n")
        yield b'<object id="2" type="model" pid="1" pindex="0">\n<mesh>\n<vertices>\n'
    else:
        yield b'<object id="2" type="model">\n<mesh>\n<vertices>\n'
    d = text.decimals_for(mesh.vertices)
    for at in range(0, len(mesh.vertices), CHUNK):
        x, y, z = (text.fixed(mesh.vertices[at:at + CHUNK, k], d) for k in range(3))
        yield text.rows([b'<vertex x="', x, b'" y="', y, b'" z="', z, b'"/>\n'], len(x))
    yield b"</vertices>\n<triangles>\n"
    number = text.counting(max(len(mesh.vertices), len(palette) if colored else 0))
    for at in range(0, len(mesh.faces), CHUNK):
        faces = mesh.faces[at:at + CHUNK]
        v = [number[faces[:, k]] for k in range(3)]
        row = [b'<triangle v1="', v[0], b'" v2="', v[1], b'" v3="', v[2]]
        if colored:
            p = [number[index[faces[:, k]]] for k in range(3)]
            row += [b'" pid="1" p1="', p[0], b'" p2="', p[1], b'" p3="', p[2]]
        yield text.rows(row + [b'"/>\n'], len(faces))
    yield (b"</triangles>\n</mesh>\n</object>\n</resources>\n<build>\n"
           b'<item objectid="2" transform="' + Y_UP_TO_Z_UP.encode() + b'"/>\n'
           b"</build>\n</model>\n")


def _in_turn(pieces, write) -> None:
    """write(piece) for each of `pieces` in a second thread while the next piece is made (the
    deflate of one chunk and the text of the next run at once: zlib and numpy let go of the
    GIL). An error on either side stops both and is raised here."""
    queue: Queue = Queue(maxsize=2)
    failed = []

    def drain():
        while (piece := queue.get()) is not None:
            if not failed:
                try:
                    write(piece)
                except BaseException as e:  # raised again in the caller's thread
                    failed.append(e)

    writer = threading.Thread(target=drain, name="3mf-deflate", daemon=True)
    writer.start()
    try:
        for piece in pieces:
            if failed:
                break
            queue.put(piece)
    finally:
        queue.put(None)
        writer.join()
    if failed:
        raise failed[0]


def _zip_info(name: str, size: int) -> zipfile.ZipInfo:
    method, level = COMPRESSION_3MF
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))  # same mesh, same bytes
    info.compress_type = method
    # the level of a streamed member is the ZipInfo's: public from Python 3.13, before that
    # the attribute ZipFile.writestr sets
    setattr(info, "compress_level" if hasattr(info, "compress_level") else "_compresslevel",
            level)
    info.file_size = size  # an upper bound: it decides whether the member needs zip64
    return info


def _3mf(f, mesh: Mesh) -> None:
    """3MF: an OPC zip of [Content_Types].xml, _rels/.rels and 3D/3dmodel.model (core
    namespace, millimetres, the materials extension for colours), the model deflated as its
    text is made."""
    bound = 4096 + 160 * len(mesh.vertices) + 160 * len(mesh.faces)
    with zipfile.ZipFile(f, "w") as z:
        for name, body in _3MF_PARTS.items():
            with z.open(_zip_info(name, len(body)), "w") as part:
                part.write(body.encode())
        with z.open(_zip_info("3D/3dmodel.model", bound), "w") as part:
            _in_turn(_3mf_model(mesh), part.write)


WRITERS = {".stl": _stl, ".ply": _ply, ".obj": _obj, ".glb": _glb, ".3mf": _3mf}
FORMATS = tuple(ext[1:] for ext in WRITERS)  # the extensions -o takes


def format_of(path) -> str | None:
    """The writer's key for `path`'s extension (".stl", …), None for an unknown one."""
    ext = Path(path).suffix.lower()
    return ext if ext in WRITERS else None


def check_mesh(mesh: Mesh) -> None:
    """ValueError unless `mesh` is what the writers take: vertices and normals (V, 3) finite,
    faces (F, 3) integer indices of vertices, colors None or (V, 3) finite."""
    v = np.asarray(mesh.vertices)
    if v.ndim != 2 or v.shape[1] != 3:
        raise ValueError(f"mesh vertices must be (V, 3), not {v.shape}")
    for name in ("normals", "colors"):
        a = getattr(mesh, name)
        if a is None and name == "colors":
            continue
        if np.shape(a) != v.shape:
            raise ValueError(f"mesh {name} must be {v.shape}, not {np.shape(a)}")
    faces = np.asarray(mesh.faces)
    if faces.ndim != 2 or faces.shape[1] != 3 or not np.issubdtype(faces.dtype, np.integer):
        raise ValueError(f"mesh faces must be (F, 3) integers, not {faces.shape} {faces.dtype}")
    if faces.size and (faces.min() < 0 or faces.max() >= len(v)):
        raise ValueError(f"mesh faces index vertices outside 0..{len(v) - 1}")
    for name in ("vertices", "normals", "colors"):
        a = getattr(mesh, name)
        if a is not None and not np.isfinite(a).all():
            raise ValueError(f"mesh {name} are not all finite")


def write_mesh(path, mesh: Mesh) -> None:
    """Write `mesh` to `path` in the format its extension names (ValueError for an unknown
    one, or a mesh check_mesh refuses), whole or not at all (atomic.write_atomic; WriteError
    when it cannot be written)."""
    from ..atomic import write_atomic

    ext = format_of(path)
    if ext is None:
        raise ValueError(f"cannot write {path}: a mesh is written as "
                         f"{', '.join('.' + e for e in FORMATS)}")
    check_mesh(mesh)

    def write(tmp):
        with open(tmp, "wb") as f:
            WRITERS[ext](f, mesh)

    write_atomic(Path(path), write)
