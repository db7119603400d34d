"""Meshes (sdflang/geometry/mesh.py, docs/geometry.md "Meshes"): closed, manifold, outward,
on the surface, the ambiguous marching-cubes cases without holes, closed by the box, thin
features and empty meshes, the command line."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang.field import GRADIENT_POINTS, Field, PythonField, field_of
from sdflang.geometry import mctables as mt, mesh as mesh_mod
from sdflang.geometry.job import job_lattice
from sdflang.geometry.lattice import lattice_for
from sdflang.geometry.mesh import mesh
from sdflang.geometry.meshfiles import write_mesh

from cli_helpers import cli


# --------------------------------------------------------------------------- helpers
def closed_manifold(faces: np.ndarray) -> None:
    """Every edge in exactly two triangles, once in each direction (consistent orientation),
    no triangle with a repeated vertex."""
    f = np.asarray(faces, dtype=np.int64)
    assert len(f)
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 2] != f[:, 0]))
    directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed), "an edge twice in one direction"
    _, count = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert count.min() == 2 and count.max() == 2, "an edge not in exactly two triangles"


def euler(vertices, faces) -> int:
    return len(vertices) - len(faces) * 3 // 2 + len(faces)


def volume_area(vertices, faces):
    tri = np.asarray(vertices, dtype=np.float64)[faces]
    volume = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() / 2
    return volume, area


def read_stl(path):
    """A binary STL's triangles, welded by their exact float32 corners (what the round trip
    keeps)."""
    data = path.read_bytes()
    n = int(np.frombuffer(data, "<u4", 1, 80)[0])
    rec = np.frombuffer(data, np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                        n, 84)
    assert len(data) == 84 + 50 * n
    corners = rec["v"].reshape(-1, 3)
    vertices, index = np.unique(corners, axis=0, return_inverse=True)
    return vertices, index.reshape(-1, 3), rec["n"]


def oracle_mesh(src, resolution=32, bounds=None):
    return sdflang.load(src).mesh(resolution=resolution, bounds=bounds, backend="python")


# --------------------------------------------------------------------------- topology
@pytest.mark.parametrize("src, chi", [("sphere(1);", 2), ("torus(1, 0.3);", 0),
                                      ("box(1.5);", 2),
                                      ("union { torus(1, 0.25); translate(0.9, 0, 0) "
                                       "sphere(0.35); }", 0)])
def test_closed_manifold_after_stl_round_trip(tmp_path, src, chi):
    m = oracle_mesh(src)
    closed_manifold(m.faces)
    assert euler(m.vertices, m.faces) == chi
    write_mesh(tmp_path / "m.stl", m)
    v, f, n = read_stl(tmp_path / "m.stl")
    assert len(v) == len(m.vertices) and len(f) == len(m.faces)  # shared by edge, no duplicates
    closed_manifold(f)
    assert euler(v, f) == chi
    vol, _ = volume_area(v, f)
    assert vol > 0  # counter-clockwise from outside


def test_orientation_and_normals_point_outward():
    m = oracle_mesh("sphere(1);")
    v, f = m.vertices.astype(np.float64), m.faces
    tri = v[f]
    face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.all(np.einsum("ij,ij->i", face_n, tri.mean(axis=1)) > 0)
    assert np.allclose(np.linalg.norm(m.normals, axis=1), 1, atol=1e-5)
    radial = v / np.linalg.norm(v, axis=1, keepdims=True)
    assert np.einsum("ij,ij->i", m.normals, radial).min() > 0.999


@pytest.mark.parametrize("src, volume, area, resolution", [
    ("sphere(1);", 4 / 3 * math.pi, 4 * math.pi, 48),
    ("rotate(20, 30, 0) box((1, 1.4, 1.8));", 1 * 1.4 * 1.8, 2 * (1.4 + 1.8 + 2.52), 192),
])
def test_volume_and_area(src, volume, area, resolution):
    m = oracle_mesh(src, resolution)
    vol, ar = volume_area(m.vertices, m.faces)
    assert abs(vol / volume - 1) < 0.005
    assert abs(ar / area - 1) < 0.005


@pytest.mark.parametrize("src", ["sphere(1);", "torus(1, 0.3);",
                                 "capsule((-1.2, -0.6, 0.2), (1.4, 0.4, 0.4), 0.4);",
                                 "smooth_union(0.3) { sphere(0.8); translate(1, 0, 0) box(1); }"])
def test_vertices_on_the_surface(src):
    s = sdflang.load(src)
    lat = job_lattice(s, resolution=40)
    field = PythonField(s, s.param_values())
    m = mesh(field, lat)
    assert m.stats["evaluations"] == field.evaluations
    d = np.abs(field.distance(m.vertices.astype(np.float64)))
    assert np.percentile(d, 99) <= 0.01 * lat.h
    assert m.stats["vertices"] == len(m.vertices) and m.stats["triangles"] == len(m.faces)
    assert m.colors is not None and m.colors.shape == m.vertices.shape


def test_progress_by_phase():
    done = []
    sdflang.load("sphere(1);").mesh(resolution=24, backend="python",
                                    progress=lambda d, t: done.append((d, t)))
    assert all(t == 100 for _, t in done) and done[-1][0] == 100
    assert [d for d, _ in done] == sorted(d for d, _ in done)


def test_colours_from_the_materials():
    m = oracle_mesh("color(1, 0, 0) sphere(1); translate(3, 0, 0) color(0, 0, 1) sphere(1);", 40)
    left = m.vertices[:, 0] < 1.5
    assert np.allclose(m.colors[left], (1, 0, 0)) and np.allclose(m.colors[~left], (0, 0, 1))


@pytest.mark.parametrize("src, constant", [
    ("sphere(1);", True),
    ("color(1, 0, 0) { sphere(1); translate(2, 0, 0) box(0.5); }", True),
    ("let c = material(color = (0.2, 0.3, 0.4)); c sphere(1); translate(2, 0, 0) c box(0.5);",
     True),
    ("color(1, 0, 0) sphere(1); translate(2, 0, 0) box(0.5);", False),
    ("color(1, 0, 0) sphere(1); translate(2, 0, 0) color(0, 0, 1) box(0.5);", False),
    ("color(1, 0, 0) { sphere(1); translate(2, 0, 0) color(0, 0, 1) box(0.5); }", False),
    ("material(color = checker(0.5, (1, 0, 0), (0, 0, 1))) sphere(1);", False),
])
def test_one_colour_is_evaluated_once(src, constant):
    """A scene of one plain colour has it at every vertex, from one evaluation; else each
    vertex's own (the oracle's colour at the vertices either way)."""
    scene = sdflang.load(src)
    assert mesh_mod.constant_color(scene.root) is constant
    m = oracle_mesh(src, 24)
    field = field_of(scene, backend="python")
    assert np.allclose(m.colors, field.color(m.vertices.astype(np.float64)), atol=1e-6)
    colours = m.stats["evaluations"] - m.stats["evaluations_lattice"] - \
        m.stats["evaluations_refine"] - GRADIENT_POINTS * len(m.vertices)
    assert (colours == 1) if constant else (colours >= len(m.vertices))


# --------------------------------------------------------------------------- ambiguous cases
class GridField(Field):
    """A purpose-built field: the trilinear interpolation of `table`, given at the lattice
    samples of the box [0, n]^3 with unit cells (sample i at i - 0.5)."""

    backend = "python"
    dtype = np.float64

    def __init__(self, table):
        self.table = np.asarray(table, dtype=np.float64)
        self.dim, self.evaluations, self.lipschitz = 3, 0, 1e9
        n = self.table.shape[0] - 2
        self.box = ((0.0,) * 3, (float(n),) * 3)

    def _distance(self, p):
        q = p + 0.5
        i = np.clip(np.floor(q).astype(int), 0, np.array(self.table.shape) - 2)
        t = q - i
        out = 0
        for c in itertools.product((0, 1), repeat=3):
            w = np.prod(np.where(c, t, 1 - t), axis=1)
            out = out + w * self.table[i[:, 0] + c[0], i[:, 1] + c[1], i[:, 2] + c[2]]
        return out

    def _color(self, p):
        return np.zeros((len(p), 3))


def grid_mesh(table, method="mc"):
    field = GridField(table)
    lat = lattice_for(field.box, 3, voxel=1.0)
    assert lat.samples == field.table.shape
    return mesh(field, lat, method=method), field


# the corners inside (as (x, y, z) of the cell) of the classic cases with ambiguous faces
CASES = {
    3: [(0, 0, 0), (1, 1, 0)],
    4: [(0, 0, 0), (1, 1, 1)],
    6: [(0, 0, 0), (1, 0, 0), (1, 1, 1)],
    7: [(1, 0, 0), (0, 1, 0), (0, 0, 1)],
    10: [(0, 0, 0), (0, 0, 1), (1, 1, 0), (1, 1, 1)],
    12: [(0, 0, 0), (1, 0, 0), (0, 1, 1), (1, 1, 0)],
    13: [(0, 0, 0), (1, 1, 0), (1, 0, 1), (0, 1, 1)],
}


def ambiguous_faces(corners) -> int:
    code = sum(1 << (4 * x + 2 * y + z) for x, y, z in corners)
    return sum(fc in mt.AMBIGUOUS for fc in mt.face_codes(code))


def test_the_cases_ambiguous_faces():
    """Case 4's ambiguity is inside the cell (its faces are plain): two separate triangles."""
    assert {c: ambiguous_faces(v) for c, v in CASES.items()} == {
        3: 1, 4: 0, 6: 1, 7: 3, 10: 2, 12: 2, 13: 6}
    table = np.ones((4, 4, 4))
    table[1, 1, 1] = table[2, 2, 2] = -1
    m, _ = grid_mesh(table)
    assert len(m.faces) == 2 * 4 * 2  # two separate octahedra-like closed pieces
    assert euler(m.vertices, m.faces) == 4


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("inverted", [False, True])
@pytest.mark.parametrize("method", ["mc", "dual"])
def test_ambiguous_cases_are_closed(case, inverted, method):
    """The case's cell among neighbours (3x3x3 cells of random values around it, outside at
    the box's faces), with magnitudes that send the asymptotic decider both ways: closed and
    manifold every time, and both decisions met on the case's faces."""
    rng = np.random.default_rng(case * 2 + inverted)
    decisions = set()
    for trial in range(40):
        table = rng.uniform(0.05, 1, (5, 5, 5)) * rng.choice([-1, 1], (5, 5, 5))
        sign = np.full((2, 2, 2), 1.0)
        for c in CASES[case]:
            sign[c] = -1.0
        if inverted:
            sign = -sign
        table[1:3, 1:3, 1:3] = np.abs(table[1:3, 1:3, 1:3]) * sign
        table[[0, -1], :, :] = table[:, [0, -1], :] = table[:, :, [0, -1]] = 1.0
        m, field = grid_mesh(table, method)
        closed_manifold(m.faces)
        assert volume_area(m.vertices, m.faces)[0] > 0
        v = table[1:3, 1:3, 1:3].reshape(-1)
        for f in range(6):
            fv = v[mt.FACE_CORNERS[f]]
            if (fv[0] < 0) == (fv[2] < 0) != (fv[1] < 0) == (fv[3] < 0):
                decisions.add(fv[0] * fv[2] > fv[1] * fv[3])
    assert decisions == ({True, False} if ambiguous_faces(CASES[case]) else set())


@pytest.mark.parametrize("method", ["mc", "dual"])
def test_random_sign_grids_are_closed(method):
    """Every configuration sooner or later: random values on a 6^3 grid of cells (for dual
    contouring, with many loops that hold both segments of a face)."""
    rng = np.random.default_rng(7)
    seen = set()
    for trial in range(30):
        table = rng.uniform(-1, 1, (8, 8, 8))
        table[[0, -1], :, :] = table[:, [0, -1], :] = table[:, :, [0, -1]] = 1.0
        m, _ = grid_mesh(table, method)
        closed_manifold(m.faces)
        inside = table < 0
        code = sum(inside[x:x + 7, y:y + 7, z:z + 7].astype(int) << (4 * x + 2 * y + z)
                   for x, y, z in itertools.product((0, 1), repeat=3))
        seen.update(code.reshape(-1).tolist())
    assert len(seen) > 200


@pytest.mark.parametrize("method", ["mc", "dual"])
def test_slices_of_bricks_make_the_same_mesh(monkeypatch, method):
    """The cells are found, and their triangles made, a slice of bricks at a time (the grids'
    memory bounded): slices of two bricks (edges owned by a brick in the next slice, loops'
    centres in many slices) give the very mesh one slice does."""
    rng = np.random.default_rng(3)
    table = rng.uniform(-1, 1, (22, 22, 22))  # 20^3 cells: 27 bricks
    table[[0, -1], :, :] = table[:, [0, -1], :] = table[:, :, [0, -1]] = 1.0
    whole, _ = grid_mesh(table, method)
    monkeypatch.setattr(mesh_mod, "BRICKS_AT_ONCE", 2)
    sliced, _ = grid_mesh(table, method)
    closed_manifold(sliced.faces)
    assert whole.stats["bricks"] > 8 and len(sliced.faces) > 1000
    assert np.array_equal(whole.vertices, sliced.vertices)
    assert np.array_equal(whole.faces, sliced.faces)
    assert np.array_equal(whole.normals, sliced.normals)


# --------------------------------------------------------------------------- degenerate, cut
def test_samples_exactly_zero_make_no_degenerate_triangle():
    """A box and a sphere whose surfaces pass exactly through samples (the lattice's samples
    sit on multiples of 0.5 here)."""
    s = sdflang.load("box(2); translate(0, 0, 2.5) sphere(1);")
    lat = job_lattice(s, ((-2.25, -2.25, -2.25), (2.25, 2.25, 4.25)), resolution=13)
    assert lat.origin[0] == -2.5 and lat.h == 0.5
    field = PythonField(s, s.param_values())
    values = field.lattice([lat.origin], lat.h, max(lat.samples))
    assert (values == 0).sum() > 20
    m = mesh(field, lat)
    closed_manifold(m.faces)
    _, area = volume_area(m.vertices, m.faces)
    tri = m.vertices.astype(np.float64)[m.faces]
    each = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert each.min() > 0
    assert euler(m.vertices, m.faces) == 4  # two spheres' worth


def test_a_shape_cut_by_the_box_is_closed_on_it():
    m = oracle_mesh("sphere(1);", 40, bounds=((-0.5, -2, -2), (2, 2, 2)))
    closed_manifold(m.faces)
    assert euler(m.vertices, m.faces) == 2
    vol, _ = volume_area(m.vertices, m.faces)
    cap = math.pi * 0.5 ** 2 * (3 - 0.5) / 3
    assert abs(vol / (4 / 3 * math.pi - cap) - 1) < 0.01
    on_face = np.abs(m.vertices[:, 0] + 0.5) < 1e-6
    assert on_face.sum() > 50 and np.allclose(m.normals[on_face], (-1, 0, 0))


def test_a_box_inside_a_shape_is_a_closed_cube():
    m = oracle_mesh("sphere(5);", 16, bounds=((-1, -1, -1), (1, 1, 1)))
    closed_manifold(m.faces)
    vol, area = volume_area(m.vertices, m.faces)
    h = 2 / 16  # the cube's edges are chamfered by at most half a cell
    assert 8 - 12 * 2 * h * h / 8 <= vol < 8 and 24 - 12 * 2 * h <= area < 24
    assert np.abs(np.abs(m.vertices).max(axis=1) - 1).max() < 1e-6


# --------------------------------------------------------------------------- dual contouring
@pytest.mark.parametrize("src, chi", [("sphere(1);", 2), ("torus(1, 0.3);", 0),
                                      ("difference { box(1.5); sphere(0.9); }", -8)])
def test_dual_contouring_is_closed_and_manifold(tmp_path, src, chi):
    s = sdflang.load(src)
    lat = job_lattice(s, resolution=32)
    m = mesh(PythonField(s, s.param_values()), lat, method="dual")
    closed_manifold(m.faces)
    assert euler(m.vertices, m.faces) == chi
    write_mesh(tmp_path / "m.stl", m)
    v, f, _ = read_stl(tmp_path / "m.stl")
    closed_manifold(f)
    assert volume_area(v, f)[0] > 0
    # each loop's vertex stays in its cell: within a cell's diagonal of the surface
    d = np.abs(PythonField(s, s.param_values()).distance(m.vertices.astype(np.float64)))
    assert d.max() <= math.sqrt(3) * lat.h and np.median(d) < 0.05 * lat.h


def test_dual_contouring_keeps_sharp_edges():
    """A box's volume and area within 0.1 % at 24 cells (marching cubes chamfers its edges by
    up to half a cell: 2 % of the area there), its corners within 1 % of a cell."""
    s = sdflang.load("box((1, 1.4, 1.8));")
    dual = s.mesh(resolution=24, backend="python", method="dual")
    mc = s.mesh(resolution=24, backend="python")
    vol, area = volume_area(dual.vertices, dual.faces)
    assert abs(vol / 2.52 - 1) < 0.001 and abs(area / 11.44 - 1) < 0.001
    assert abs(volume_area(mc.vertices, mc.faces)[1] / 11.44 - 1) > 0.01
    corners = np.array(list(itertools.product((-0.5, 0.5), (-0.7, 0.7), (-0.9, 0.9))))
    gap = np.linalg.norm(dual.vertices[None] - corners[:, None], axis=2).min(axis=1)
    h = 1.8 / 20
    assert gap.max() < 0.01 * h
    turned = sdflang.load("rotate(20, 30, 0) box((1, 1.4, 1.8));").mesh(
        resolution=32, backend="python", method="dual")
    vol, area = volume_area(turned.vertices, turned.faces)
    assert abs(vol / 2.52 - 1) < 1e-4 and abs(area / 11.44 - 1) < 1e-4


def test_an_unknown_method_is_an_error():
    with pytest.raises(sdflang.SdfError, match="unknown mesh method `qef`"):
        sdflang.load("sphere(1);").mesh(backend="python", method="qef")


# --------------------------------------------------------------------------- independent readers
def test_trimesh_and_manifold3d_accept_it(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    m = oracle_mesh("union { torus(1, 0.3); translate(0, 0.3, 0) sphere(0.5); }", 40)
    write_mesh(tmp_path / "m.stl", m)
    t = trimesh.load(tmp_path / "m.stl", force="mesh")
    assert t.is_watertight and t.is_winding_consistent and t.is_volume
    assert t.volume > 0 and t.euler_number == euler(m.vertices, m.faces)
    manifold3d = pytest.importorskip("manifold3d")
    solid = manifold3d.Manifold(manifold3d.Mesh(m.vertices.astype(np.float32),
                                                m.faces.astype(np.uint32)))
    assert solid.status() == manifold3d.Error.NoError
    assert solid.genus() == 1 - euler(m.vertices, m.faces) // 2
    assert abs(solid.volume() / volume_area(m.vertices, m.faces)[0] - 1) < 1e-5


@pytest.mark.parametrize("method, tolerance", [("mc", 1e-5), ("dual", 1e-3)])
def test_opencl_agrees_with_the_oracle(device, method, tolerance):
    s = sdflang.load("union { torus(1, 0.3); translate(0.6, 0.2, 0.1) sphere(0.5); }")
    a = s.mesh(resolution=24, backend="python", method=method)
    b = s.mesh(resolution=24, backend="opencl", method=method)
    closed_manifold(b.faces)
    assert np.array_equal(a.faces, b.faces)
    assert np.abs(a.vertices - b.vertices).max() < tolerance
    # a normal on a crease (dual contouring's vertices sit on the union's) may take either side
    assert np.percentile(np.abs(a.normals - b.normals), 99) < 1e-3


# --------------------------------------------------------------------------- warnings, errors
def test_a_thin_feature_is_named_with_a_voxel_to_try():
    m = oracle_mesh("sphere(1);\ntranslate(2, 0, 0) scale(0.5) onion(0.05) sphere(0.6);", 24)
    (w,) = m.warnings
    assert isinstance(w, dg.ThinFeature) and w.code == "W002"
    assert (w.span.line, w.span.col) == (2, 31)  # the onion, scaled: 0.025
    assert "0.025" in w.message and w.help == "try --voxel 0.0125 or smaller"
    assert oracle_mesh("sphere(1);", 24).warnings == ()
    param = sdflang.load("param r = 0.01; sphere(1); translate(2, 0, 0) sphere(r);")
    m = param.mesh(resolution=24, bounds=((-2, -2, -2), (3, 2, 2)), backend="python")
    assert m.warnings == ()  # a size that depends on a param: skipped


def test_an_empty_mesh_is_an_error():
    with pytest.raises(sdflang.SdfError, match="no surface crosses the box"):
        oracle_mesh("sphere(1);", 8, bounds=((2, 2, 2), (3, 3, 3)))
    with pytest.raises(sdflang.SdfError, match="thinner than the voxel") as e:
        oracle_mesh("sphere(0.01);", 4, bounds=((-1, -1, -1), (1, 1, 1)))
    assert e.value.diagnostics[0].help == "try --voxel 0.005 or smaller"
    with pytest.raises(sdflang.SdfError, match="2D scene"):
        sdflang.load("circle(1);").mesh(backend="python")
    with pytest.raises(sdflang.SdfError, match="no finite box"):
        sdflang.load("plane();").mesh(backend="python")


# --------------------------------------------------------------------------- command line
def test_cli_writes_an_stl(tmp_path, capsys):
    scene = tmp_path / "s.sdf"
    scene.write_text("torus(1, 0.3);\ntranslate(2, 0, 0) sphere(0.01);\n")
    out = tmp_path / "s.stl"
    rc, _, err = cli(capsys, "mesh", scene, "-o", out, "--resolution", "24", "--backend",
                     "python")
    assert rc == 0, err
    v, f, _ = read_stl(out)
    closed_manifold(f)
    assert "warning[W002]" in err and "s.sdf:2:20" in err
    assert f"{out}: {len(f)} triangles, {len(v)} vertices," in err
    assert "s on python (numpy float64 oracle)" in err


@pytest.mark.parametrize("args, message", [
    (["-o", "{d}/m.xyz"], "a mesh is written as .stl"),
    (["-o", "{d}/none/m.stl"], "its directory does not exist"),
    (["-o", "{d}/m.stl", "--resolution", "0"], "the resolution must be"),
    (["-o", "{d}/m.stl", "--bounds", "3,3,3,4,4,4"], "no surface crosses the box"),
])
def test_cli_bad_input(tmp_path, capsys, args, message):
    scene = tmp_path / "s.sdf"
    scene.write_text("sphere(1);\n")
    rc, _, err = cli(capsys, "mesh", scene, "--backend", "python",
                     *[a.format(d=tmp_path) for a in args])
    assert rc == 2 and "error[E030]" in err and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.sdf"]  # no partial file


def test_cli_without_o_writes_the_scenes_stem_here(tmp_path, capsys, monkeypatch):
    scene = tmp_path / "in" / "s.sdf"
    scene.parent.mkdir()
    scene.write_text("sphere(1);\n")
    monkeypatch.chdir(tmp_path)
    rc, _, err = cli(capsys, "mesh", scene, "--backend", "python", "--resolution", "16")
    assert rc == 0 and "s.stl:" in err, err
    closed_manifold(read_stl(tmp_path / "s.stl")[1])
    for bake in ("b.npz", "b.nvdb"):  # a bake given for a scene: said so, not parsed as text
        (tmp_path / bake).write_bytes(b"PK\x03\x04")
        rc, _, err = cli(capsys, "mesh", tmp_path / bake, "-o", tmp_path / "x.stl")
        assert rc == 2 and "is a bake: mesh takes a scene" in err, err


def test_cli_dual_contouring(tmp_path, capsys):
    scene = tmp_path / "s.sdf"
    scene.write_text("box(1);\n")
    out = tmp_path / "s.stl"
    rc, _, err = cli(capsys, "mesh", scene, "-o", out, "--resolution", "16", "--backend",
                     "python", "--method", "dual")
    assert rc == 0, err
    v, f, _ = read_stl(out)
    closed_manifold(f)
    assert abs(volume_area(v, f)[0] - 1) < 1e-3
    rc, _, err = cli(capsys, "mesh", scene, "-o", out, "--method", "qef")
    assert rc == 2 and "--method" in err


@pytest.mark.parametrize("target", ["scene", "lib"])
def test_cli_never_writes_over_an_input(tmp_path, capsys, target):
    (tmp_path / "lib.sdf").write_text("let r = 0.8;\n")
    scene = tmp_path / "scene.sdf"
    scene.write_text('import "lib.sdf";\nsphere(r);\n')
    out = tmp_path / "out.stl"
    out.symlink_to(tmp_path / f"{target}.sdf")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    rc, _, err = cli(capsys, "mesh", scene, "-o", out, "--backend", "python")
    assert rc == 2 and "an input" in err, err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_cli_a_2d_scene(tmp_path, capsys):
    scene = tmp_path / "s.sdf"
    scene.write_text("circle(1);\n")
    rc, _, err = cli(capsys, "mesh", scene, "-o", tmp_path / "m.stl", "--backend", "python")
    assert rc == 2 and "2D scene" in err
    assert not (tmp_path / "m.stl").exists()


def test_the_api_takes_bounds_as_six_numbers_and_saves(tmp_path):
    """As fogleman/sdf's `f.save('out.stl')`: Mesh.save writes by the extension; the bounds may
    be --bounds' six numbers; a size of the wrong type is an SdfError, not a TypeError."""
    scene = sdflang.load("sphere(1);\n")
    m = scene.mesh(bounds=(-1.5, -1.5, -1.5, 1.5, 1.5, 1.5), resolution=16, backend="python")
    same = scene.mesh(bounds=((-1.5,) * 3, (1.5,) * 3), resolution=16, backend="python")
    assert np.array_equal(m.faces, same.faces)
    m.save(tmp_path / "s.stl")
    closed_manifold(read_stl(tmp_path / "s.stl")[1])
    for bad in (dict(voxel="0.1"), dict(resolution=16.5), dict(bounds=(1, 2, 3)),
                dict(bounds="box")):
        with pytest.raises(sdflang.SdfError):
            scene.mesh(backend="python", **bad)
