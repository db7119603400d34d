"""The mesh writers (sdflang/geometry/meshfiles.py), each file read back by libraries that are
not sdflang's: trimesh for every format, meshio (PLY properties, OBJ), pygltflib (the GLB's
structure) and lib3mf (the 3MF consortium's own reader, strict mode); the 3MF model's XML also
checked against the core specification's structure with xml.etree."""
from __future__ import annotations

import json
import os
import re
import struct
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from sdflang.atomic import WriteError
from sdflang.geometry import meshfiles, text
from sdflang.geometry.meshfiles import FORMATS, WRITERS, check_mesh, format_of, write_mesh
from sdflang.geometry.types import Mesh
from sdflang.image import linear_to_srgb

trimesh = pytest.importorskip("trimesh")

CORE = "{http://schemas.microsoft.com/3dmanufacturing/core/2015/02}"
MAT = "{http://schemas.microsoft.com/3dmanufacturing/material/2015/02}"
XML_LANG = "{http://www.w3.org/XML/1998/namespace}lang"
ST_NUMBER = re.compile(r"[+-]?(\d+(\.\d+)?|\.\d+)([eE][+-]?\d+)?")  # the core's number


def icosphere(subdivisions: int = 2, radius: float = 2.5) -> Mesh:
    """An icosahedron subdivided `subdivisions` times and pushed onto the sphere; faces
    counter-clockwise seen from outside, normals the unit positions, no colours."""
    t = (1 + 5 ** 0.5) / 2
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
                 float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mid = len(v) + inverse.reshape(3, -1)  # midpoints of edges 01, 12, 20 of each face
        v = np.concatenate([v, (v[unique[:, 0]] + v[unique[:, 1]]) / 2])
        a, b, c = f.T
        f = np.concatenate([np.stack([a, mid[0], mid[2]], 1), np.stack([b, mid[1], mid[0]], 1),
                            np.stack([c, mid[2], mid[1]], 1), mid.T])
    unit = v / np.linalg.norm(v, axis=1, keepdims=True)
    return Mesh(vertices=(radius * unit).astype(np.float32), faces=f.astype(np.int32),
                normals=unit.astype(np.float32))


def colored_cube() -> Mesh:
    """The cube [-1, 2]³ (8 shared corners, 12 triangles counter-clockwise from outside) with a
    distinct linear colour per corner (0, 0.02, 0.2, 1 in the channels: the sRGB curve's low,
    middle and top) and the corners' diagonal directions as normals."""
    corners = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    faces = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))], np.int32)
    levels = np.array([0.0, 0.02, 0.2, 1.0])
    colors = np.stack([levels[np.arange(8) % 4], levels[(np.arange(8) // 2) % 4],
                       levels[(3 * np.arange(8)) % 4]], 1)
    normals = (corners - 0.5) / np.linalg.norm(corners - 0.5, axis=1, keepdims=True)
    return Mesh(vertices=(3 * corners - 1).astype(np.float32), faces=faces,
                normals=normals.astype(np.float32), colors=colors.astype(np.float32))


def empty_mesh() -> Mesh:
    z = np.zeros((0, 3), np.float32)
    return Mesh(vertices=z, faces=np.zeros((0, 3), np.int32), normals=z)


def srgb255(colors) -> np.ndarray:
    return linear_to_srgb(np.asarray(colors, float)) * 255


def facet_normals(mesh: Mesh) -> np.ndarray:
    tri = mesh.vertices[mesh.faces].astype(float)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def load(path, **kw):
    return trimesh.load(str(path), process=False, **kw)


# ---- the meshes the tests make are what they claim


@pytest.mark.parametrize("mesh", [icosphere(2), colored_cube()], ids=["sphere", "cube"])
def test_test_meshes_are_closed_and_outward(mesh):
    t = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    assert t.is_watertight and t.is_winding_consistent and t.volume > 0
    # outward: every facet normal points away from the centre
    centre = mesh.vertices.mean(axis=0)
    assert (np.einsum("ij,ij->i", facet_normals(mesh),
                      mesh.vertices[mesh.faces].mean(axis=1) - centre) > 0).all()


# ---- each format, read back


def test_stl_round_trip(tmp_path):
    mesh = icosphere(2)
    path = tmp_path / "s.stl"
    write_mesh(path, mesh)
    data = path.read_bytes()
    assert not data.startswith(b"solid")  # readers take a header starting so for ASCII STL
    (count,) = struct.unpack_from("<I", data, 80)
    assert count == len(mesh.faces) and len(data) == 84 + 50 * count
    rec = np.frombuffer(data, offset=84, dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                ("a", "<u2")])
    np.testing.assert_array_equal(rec["v"], mesh.vertices[mesh.faces])
    np.testing.assert_allclose(rec["n"], facet_normals(mesh), atol=1e-6)
    assert (rec["a"] == 0).all()
    t = load(path)
    np.testing.assert_array_equal(t.vertices[t.faces], mesh.vertices[mesh.faces])
    np.testing.assert_allclose(t.face_normals, facet_normals(mesh), atol=1e-6)
    merged = trimesh.load(str(path))  # welded by position: the closed sphere again
    assert merged.is_watertight and merged.is_winding_consistent
    assert abs(merged.volume - trimesh.Trimesh(mesh.vertices, mesh.faces).volume) < 1e-9


def test_stl_degenerate_triangle_gets_a_zero_normal(tmp_path):
    mesh = colored_cube()
    mesh.faces = np.concatenate([mesh.faces, [[0, 0, 1]]]).astype(np.int32)
    write_mesh(tmp_path / "d.stl", mesh)
    rec = np.frombuffer(tmp_path.joinpath("d.stl").read_bytes(), offset=84,
                        dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    assert np.isfinite(rec["n"]).all() and (rec["n"][-1] == 0).all()


@pytest.mark.parametrize("mesh", [icosphere(1), colored_cube()], ids=["plain", "colours"])
def test_ply_round_trip(tmp_path, mesh):
    meshio = pytest.importorskip("meshio")
    path = tmp_path / "m.ply"
    write_mesh(path, mesh)
    header = path.read_bytes().split(b"end_header\n")[0].decode("ascii").splitlines()
    assert header[:2] == ["ply", "format binary_little_endian 1.0"]
    props = [line for line in header if line.startswith("property")]
    want = [f"property float {p}" for p in ("x", "y", "z", "nx", "ny", "nz")]
    if mesh.colors is not None:
        want += [f"property uchar {p}" for p in ("red", "green", "blue")]
    assert props == want + ["property list uchar int vertex_indices"]

    t = load(path)
    np.testing.assert_array_equal(t.vertices, mesh.vertices)
    np.testing.assert_array_equal(t.faces, mesh.faces)
    np.testing.assert_allclose(t.vertex_normals, mesh.normals, atol=1e-6)
    m = meshio.read(path)
    np.testing.assert_array_equal(m.points, mesh.vertices)
    np.testing.assert_array_equal(m.cells_dict["triangle"], mesh.faces)
    np.testing.assert_array_equal(np.stack([m.point_data[k] for k in ("nx", "ny", "nz")], 1),
                                  mesh.normals)
    if mesh.colors is None:
        assert "red" not in m.point_data
        return
    rgb = np.stack([m.point_data[k] for k in ("red", "green", "blue")], 1)
    rgb = rgb.view(np.uint8)  # meshio's binary reader takes uchar for int8
    assert np.abs(rgb - srgb255(mesh.colors)).max() <= 0.5 + 1e-9  # rounded to the nearest
    np.testing.assert_array_equal(t.visual.vertex_colors[:, :3], rgb)


@pytest.mark.parametrize("mesh", [icosphere(2), colored_cube()], ids=["plain", "colours"])
def test_obj_round_trip(tmp_path, mesh):
    meshio = pytest.importorskip("meshio")
    path = tmp_path / "m.obj"
    write_mesh(path, mesh)
    lines = path.read_text("ascii").splitlines()
    v = np.array([line.split()[1:] for line in lines if line.startswith("v ")], float)
    vn = np.array([line.split()[1:] for line in lines if line.startswith("vn ")], float)
    f = [line.split()[1:] for line in lines if line.startswith("f ")]
    assert all(a.split("//")[0] == a.split("//")[1] for face in f for a in face)
    faces = np.array([[int(a.split("//")[0]) for a in face] for face in f]) - 1
    np.testing.assert_array_equal(faces, mesh.faces)
    # fixed point, as fine as float32 at the largest coordinate
    spacing = np.spacing(np.abs(mesh.vertices).max())
    assert np.abs(v[:, :3] - mesh.vertices).max() <= spacing / 2
    assert np.abs(vn - mesh.normals).max() <= np.spacing(np.float32(1)) / 2
    if mesh.colors is None:
        assert v.shape[1] == 3
    else:
        assert v.shape[1] == 6 and v[:, 3:].min() >= 0 and v[:, 3:].max() <= 1
        assert np.abs(v[:, 3:] * 255 - srgb255(mesh.colors)).max() < 0.05

    t = load(path, maintain_order=True)
    np.testing.assert_allclose(t.vertices, mesh.vertices, atol=spacing)
    np.testing.assert_array_equal(t.faces, mesh.faces)
    np.testing.assert_allclose(t.vertex_normals, mesh.normals, atol=1e-6)
    if mesh.colors is not None:
        assert np.abs(t.visual.vertex_colors[:, :3] - srgb255(mesh.colors)).max() <= 1
    m = meshio.read(path)
    np.testing.assert_array_equal(m.cells_dict["triangle"], mesh.faces)


def _glb_chunks(data: bytes):
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    chunks, at = [], 12
    while at < len(data):
        size, kind = struct.unpack_from("<I4s", data, at)
        assert size % 4 == 0
        chunks.append((kind, data[at + 8:at + 8 + size]))
        at += 8 + size
    assert at == len(data)
    return chunks


@pytest.mark.parametrize("mesh", [icosphere(2), colored_cube()], ids=["plain", "colours"])
def test_glb_structure_and_round_trip(tmp_path, mesh):
    pygltflib = pytest.importorskip("pygltflib")
    path = tmp_path / "m.glb"
    write_mesh(path, mesh)
    data = path.read_bytes()
    (jk, js), (bk, blob) = _glb_chunks(data)
    assert (jk, bk) == (b"JSON", b"BIN\0")
    doc = json.loads(js)
    assert doc["asset"] == {"version": "2.0", "generator": "sdflang"}

    g = pygltflib.GLTF2.load_binary(str(path))
    assert g.nodes[g.scenes[g.scene].nodes[0]].scale == [0.001] * 3  # millimetres in metres
    (prim,) = g.meshes[0].primitives
    assert prim.mode == pygltflib.TRIANGLES
    blob = g.binary_blob()

    def array(index, dtype, width):
        acc = g.accessors[index]
        view = g.bufferViews[acc.bufferView]
        assert view.byteOffset % 4 == 0 and (view.byteStride in (None, 0))
        a = np.frombuffer(blob, dtype=dtype, count=acc.count * width,
                          offset=view.byteOffset + (acc.byteOffset or 0))
        return acc, a.reshape(acc.count, width) if width > 1 else a

    acc, pos = array(prim.attributes.POSITION, "<f4", 3)
    assert (acc.componentType, acc.type) == (pygltflib.FLOAT, "VEC3")
    np.testing.assert_array_equal(pos, mesh.vertices)
    assert acc.min == pos.min(axis=0).tolist() and acc.max == pos.max(axis=0).tolist()
    _, nrm = array(prim.attributes.NORMAL, "<f4", 3)
    np.testing.assert_array_equal(nrm, mesh.normals)
    acc, idx = array(prim.indices, "<u4", 1)
    assert (acc.componentType, acc.type) == (pygltflib.UNSIGNED_INT, "SCALAR")
    np.testing.assert_array_equal(idx.reshape(-1, 3), mesh.faces)
    if mesh.colors is None:
        assert prim.attributes.COLOR_0 is None
    else:
        acc, col = array(prim.attributes.COLOR_0, "<f4", 3)
        assert (acc.componentType, acc.type) == (pygltflib.FLOAT, "VEC3")
        np.testing.assert_array_equal(col, mesh.colors)  # linear, as glTF has it

    scene = load(path)
    (geom,) = scene.geometry.values()
    np.testing.assert_array_equal(geom.vertices, mesh.vertices)
    np.testing.assert_array_equal(geom.faces, mesh.faces)
    np.testing.assert_allclose(scene.to_geometry().vertices, mesh.vertices * 0.001,
                               rtol=1e-6)
    if mesh.colors is not None:
        np.testing.assert_array_equal(geom.visual.vertex_attributes["color"], mesh.colors)


def _3mf_model(path):
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        assert names == {"[Content_Types].xml", "_rels/.rels", "3D/3dmodel.model"}
        types = ET.fromstring(z.read("[Content_Types].xml"))
        rels = ET.fromstring(z.read("_rels/.rels"))
        model = ET.fromstring(z.read("3D/3dmodel.model"))
    ct = "{http://schemas.openxmlformats.org/package/2006/content-types}"
    defaults = {d.get("Extension"): d.get("ContentType") for d in types.iter(ct + "Default")}
    assert defaults["model"] == "application/vnd.ms-package.3dmanufacturing-3dmodel+xml"
    assert defaults["rels"] == "application/vnd.openxmlformats-package.relationships+xml"
    (rel,) = rels
    assert rel.get("Target") == "/3D/3dmodel.model"
    assert rel.get("Type") == "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
    return model


@pytest.mark.parametrize("mesh", [icosphere(2), colored_cube()], ids=["plain", "colours"])
def test_3mf_model_follows_the_core_structure(tmp_path, mesh):
    path = tmp_path / "m.3mf"
    write_mesh(path, mesh)
    model = _3mf_model(path)
    assert model.tag == CORE + "model" and model.get("unit") == "millimeter"
    # <model>: <metadata>*, <resources>, <build>, in that order
    assert [c.tag for c in model] == [CORE + "metadata", CORE + "resources", CORE + "build"]
    resources = model.find(CORE + "resources")
    objects = resources.findall(CORE + "object")
    (obj,) = objects
    assert obj.get("type") == "model"
    ids = [r.get("id") for r in resources]
    assert len(set(ids)) == len(ids) and all(int(i) >= 1 for i in ids)
    (mesh_el,) = obj
    assert [c.tag for c in mesh_el] == [CORE + "vertices", CORE + "triangles"]
    verts = np.array([[float(v.get(a)) for a in "xyz"]
                      for v in mesh_el.find(CORE + "vertices")])
    assert np.abs(verts - mesh.vertices).max() <= np.spacing(np.abs(mesh.vertices).max()) / 2
    tris = mesh_el.find(CORE + "triangles")
    faces = np.array([[int(t.get(a)) for a in ("v1", "v2", "v3")] for t in tris])
    np.testing.assert_array_equal(faces, mesh.faces)
    (item,) = model.find(CORE + "build")
    assert item.get("objectid") == obj.get("id")
    m = np.array(item.get("transform").split(), float).reshape(4, 3)
    np.testing.assert_array_equal(m[:3], [[1, 0, 0], [0, 0, 1], [0, -1, 0]])  # y up -> z up
    if mesh.colors is None:
        assert obj.get("pid") is None and all(t.get("pid") is None for t in tris)
        assert resources.find(MAT + "colorgroup") is None
    else:
        (group,) = resources.findall(MAT + "colorgroup")
        assert ids.index(group.get("id")) < ids.index(obj.get("id"))  # defined before use
        assert obj.get("pid") == group.get("id") and obj.get("pindex") == "0"
        assert all(t.get("pid") == group.get("id") for t in tris)
        palette = np.array([[int(c.get("color")[i:i + 2], 16) for i in (1, 3, 5)]
                            for c in group.findall(MAT + "color")])
        assert all(len(c.get("color")) == 7 for c in group)  # #RRGGBB
        assert len(np.unique(palette, axis=0)) == len(palette)
        p = np.array([[int(t.get(a)) for a in ("p1", "p2", "p3")] for t in tris])
        seen = np.zeros((len(mesh.vertices), 3))
        seen[faces.ravel()] = palette[p.ravel()]
        assert np.abs(seen - srgb255(mesh.colors)).max() <= 0.5 + 1e-9

    # only the attributes the core schema (and the materials extension) define, numbers in
    # the core's ST_Number form
    allowed = {CORE + "model": {"unit", XML_LANG}, CORE + "metadata": {"name"},
               CORE + "object": {"id", "type", "pid", "pindex"},
               CORE + "vertex": {"x", "y", "z"}, CORE + "item": {"objectid", "transform"},
               CORE + "triangle": {"v1", "v2", "v3", "pid", "p1", "p2", "p3"},
               MAT + "colorgroup": {"id"}, MAT + "color": {"color"}}
    for el in model.iter():
        assert set(el.attrib) <= allowed.get(el.tag, set()), el.tag
    for v in mesh_el.find(CORE + "vertices"):
        assert all(ST_NUMBER.fullmatch(v.get(a)) for a in "xyz")
    assert all(ST_NUMBER.fullmatch(x) for x in item.get("transform").split())
    assert model.find(CORE + "metadata").text == "sdflang"

    scene = load(path)
    np.testing.assert_allclose(scene.to_geometry().vertices,
                               mesh.vertices[:, [0, 2, 1]] * [1, -1, 1], atol=1e-6)


@pytest.mark.parametrize("mesh", [icosphere(2), colored_cube()], ids=["plain", "colours"])
def test_3mf_read_by_lib3mf_strictly(tmp_path, mesh):
    lib3mf = pytest.importorskip("lib3mf")
    path = tmp_path / "m.3mf"
    write_mesh(path, mesh)
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    reader.SetStrictModeActive(True)
    reader.ReadFromFile(str(path))
    assert reader.GetWarningCount() == 0
    assert model.GetUnit() == lib3mf.ModelUnit.MilliMeter
    objects = model.GetMeshObjects()
    assert objects.MoveNext()
    obj = objects.GetCurrentMeshObject()
    assert not objects.MoveNext()
    assert obj.GetVertexCount() == len(mesh.vertices)
    assert obj.GetTriangleCount() == len(mesh.faces)
    assert obj.IsManifoldAndOriented()
    got = np.array([list(v.Coordinates) for v in obj.GetVertices()])
    np.testing.assert_allclose(got, mesh.vertices, atol=1e-6)
    np.testing.assert_array_equal([list(t.Indices) for t in obj.GetTriangleIndices()],
                                  mesh.faces)
    if mesh.colors is not None:
        groups = model.GetColorGroups()
        assert groups.MoveNext()
        group = groups.GetCurrentColorGroup()
        rgb = np.zeros((len(mesh.vertices), 3))
        for i, face in enumerate(mesh.faces):
            props = obj.GetTriangleProperties(i)
            assert props.ResourceID == group.GetResourceID()
            for v, pid in zip(face, props.PropertyIDs):
                c = group.GetColor(pid)
                rgb[v] = c.Red, c.Green, c.Blue
        assert np.abs(rgb - srgb255(mesh.colors)).max() <= 0.5 + 1e-9


def test_3mf_is_deflated_and_the_same_bytes_every_time(tmp_path):
    mesh = colored_cube()
    write_mesh(tmp_path / "a.3mf", mesh)
    write_mesh(tmp_path / "b.3mf", mesh)
    assert (tmp_path / "a.3mf").read_bytes() == (tmp_path / "b.3mf").read_bytes()
    with zipfile.ZipFile(tmp_path / "a.3mf") as z:
        assert z.testzip() is None
        assert z.getinfo("3D/3dmodel.model").compress_type == zipfile.ZIP_DEFLATED


@pytest.mark.parametrize("fmt", ["obj", "3mf"])
def test_text_made_in_chunks_is_the_text_made_at_once(tmp_path, monkeypatch, fmt):
    mesh = colored_cube()
    mesh.faces = np.concatenate([mesh.faces] * 3)  # 36 triangles: 6 chunks of 7
    write_mesh(tmp_path / f"whole.{fmt}", mesh)
    monkeypatch.setattr(meshfiles, "CHUNK", 7)
    write_mesh(tmp_path / f"parts.{fmt}", mesh)
    assert (tmp_path / f"whole.{fmt}").read_bytes() == (tmp_path / f"parts.{fmt}").read_bytes()


# ---- empty meshes, bad meshes, bad names, failed writes


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_mesh_without_faces_is_a_valid_empty_file(tmp_path, fmt):
    path = tmp_path / f"e.{fmt}"
    write_mesh(path, empty_mesh())
    data = path.read_bytes()
    if fmt == "stl":
        assert len(data) == 84 and struct.unpack_from("<I", data, 80) == (0,)
    elif fmt == "ply":
        assert b"element vertex 0\n" in data and b"element face 0\n" in data
        assert data.endswith(b"end_header\n")
    elif fmt == "obj":
        assert all(line.startswith("#") for line in data.decode().splitlines())
    elif fmt == "glb":
        ((kind, js),) = _glb_chunks(data)
        doc = json.loads(js)
        assert kind == b"JSON" and "meshes" not in doc and "accessors" not in doc
        pygltflib = pytest.importorskip("pygltflib")
        assert pygltflib.GLTF2.load_binary(str(path)).asset.generator == "sdflang"
    else:
        model = _3mf_model(path)
        assert model.find(CORE + "resources").findall(CORE + "object") == []
        assert list(model.find(CORE + "build")) == []


def test_every_format_has_a_writer_and_a_name():
    assert FORMATS == ("stl", "ply", "obj", "glb", "3mf")
    assert all(format_of(f"x.{f.upper()}") == "." + f for f in FORMATS)
    assert format_of("x.step") is None and format_of("x") is None


def test_unknown_extension_is_a_value_error_naming_the_formats(tmp_path):
    with pytest.raises(ValueError) as e:
        write_mesh(tmp_path / "m.step", colored_cube())
    assert all("." + f in str(e.value) for f in FORMATS)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("change, what", [
    (lambda m: setattr(m, "faces", m.faces + 1), "outside"),
    (lambda m: setattr(m, "faces", m.faces.astype(float)), "integers"),
    (lambda m: m.vertices.__setitem__((0, 0), np.nan), "finite"),
    (lambda m: setattr(m, "normals", m.normals[:3]), "normals"),
    (lambda m: setattr(m, "colors", np.ones((2, 3), np.float32)), "colors"),
])
def test_a_malformed_mesh_is_refused_before_anything_is_written(tmp_path, change, what):
    mesh = colored_cube()
    change(mesh)
    with pytest.raises(ValueError, match=what):
        check_mesh(mesh)
    with pytest.raises(ValueError):
        write_mesh(tmp_path / "m.ply", mesh)
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_directory_leaves_the_file_as_it_was(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only directories")
    target = tmp_path / "m.stl"
    target.write_bytes(b"before")
    tmp_path.chmod(0o555)
    try:
        with pytest.raises(WriteError, match="m.stl"):
            write_mesh(target, colored_cube())
    finally:
        tmp_path.chmod(0o755)
    assert target.read_bytes() == b"before" and [p.name for p in tmp_path.iterdir()] == ["m.stl"]


def test_a_directory_in_the_way_is_a_write_error_and_leaves_no_temporary_file(tmp_path):
    (tmp_path / "m.obj").mkdir()
    (tmp_path / "m.obj" / "inside").write_bytes(b"kept")
    with pytest.raises(WriteError, match="m.obj"):
        write_mesh(tmp_path / "m.obj", colored_cube())
    assert [p.name for p in tmp_path.iterdir()] == ["m.obj"]
    assert (tmp_path / "m.obj" / "inside").read_bytes() == b"kept"


def test_a_failure_to_put_the_file_in_place_leaves_the_old_one(tmp_path, monkeypatch):
    target = tmp_path / "m.3mf"
    target.write_bytes(b"before")

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "replace", refuse)
    with pytest.raises(WriteError, match="m.3mf: Permission denied"):
        write_mesh(target, colored_cube())
    assert target.read_bytes() == b"before"
    assert [p.name for p in tmp_path.iterdir()] == ["m.3mf"]


def test_a_missing_directory_is_a_write_error(tmp_path):
    with pytest.raises(WriteError, match="m.glb"):
        write_mesh(tmp_path / "nowhere" / "m.glb", colored_cube())
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_writer_that_fails_midway_leaves_the_file_as_it_was(tmp_path, monkeypatch, fmt):
    target = tmp_path / f"m.{fmt}"
    target.write_bytes(b"before")
    real = WRITERS["." + fmt]

    def failing(f, mesh):  # the real writer's output, cut after 100 bytes by an error
        class Cut:
            def __init__(self):
                self.n = 0

            def write(self, data):
                self.n += len(memoryview(data).cast("B"))
                f.write(data)
                if self.n > 100:
                    raise RuntimeError("disk gone")
                return len(data)

            def __getattr__(self, name):
                return getattr(f, name)

        real(Cut(), mesh)

    monkeypatch.setitem(WRITERS, "." + fmt, failing)
    with pytest.raises(RuntimeError, match="disk gone"):
        write_mesh(target, icosphere(1))
    assert target.read_bytes() == b"before"
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


def test_a_3mf_whose_text_fails_midway_stops_its_deflate_thread(tmp_path, monkeypatch):
    import threading

    target = tmp_path / "m.3mf"
    target.write_bytes(b"before")
    real = meshfiles._3mf_model

    def failing(mesh):
        pieces = real(mesh)
        yield next(pieces)
        raise KeyboardInterrupt

    monkeypatch.setattr(meshfiles, "_3mf_model", failing)
    with pytest.raises(KeyboardInterrupt):
        write_mesh(target, colored_cube())
    assert target.read_bytes() == b"before"
    assert [p.name for p in tmp_path.iterdir()] == ["m.3mf"]
    assert not any(t.name == "3mf-deflate" for t in threading.enumerate())


# ---- numbers as text


def test_colours_are_encoded_by_the_srgb_curve():
    # the curve's known values: linear 0.0031308 is its knee, 0.02 -> 39, 0.2 -> 124, 0.5 -> 188
    got = meshfiles.srgb8(np.array([[0, 0.0031308, 0.02], [0.2, 0.5, 1], [-1, 2, 1]]))
    np.testing.assert_array_equal(got, [[0, 10, 39], [124, 188, 255], [0, 255, 255]])


def test_fixed_point_text_reads_back_within_half_a_float32_spacing():
    rng = np.random.default_rng(7)
    for scale in (1e-30, 1e-3, 1.0, 3.3, 250.0, 1e5, 1e30):
        x = (rng.standard_normal(2000) * scale).astype(np.float32)
        x[:4] = [0, -0.0, scale, -scale]
        d = text.decimals_for(x)
        out = text.rows([text.fixed(x, d), b"\n"], len(x)).decode().split()
        back = np.array(out, float)
        assert np.abs(back - x).max() <= np.spacing(np.abs(x).max()) / 2 * (1 + 1e-9)
        assert not any(s.startswith("-0") and float(s) == 0 for s in out)
        assert not any("." in s and s.endswith(("0", ".")) for s in out)


def test_integers_and_hex_text():
    q = np.array([0, 7, 10, 9999, 10000, 123456789, 2**31 - 1])
    assert text.rows([text.integers(q), b","], len(q)) == b"".join(b"%d," % i for i in q)
    c = np.array([0, 0xABCDEF, 0xFFFFFF, 0x010203])
    assert text.rows([text.hex6(c), b","], len(c)) == b"000000,ABCDEF,FFFFFF,010203,"
    assert text.rows([text.integers(np.zeros(0, int))], 0) == b""
    table = text.counting(12, start=1)
    idx = np.array([0, 11, 9, 10])
    assert text.rows([b"<", table[idx], b">"], len(idx)) == b"<1><12><10><11>"
    with pytest.raises(ValueError):
        text.literal(b"a\0b")
