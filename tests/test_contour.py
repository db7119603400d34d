"""Contours of 2D scenes (docs/geometry.md, "Contours"): marching squares on the sparse tiles,
the SVG writer, Scene.contours and `sdflang contour`."""
from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import sdflang
from sdflang import diagnostics as dg
from sdflang.field import Field, field_of
from sdflang.geometry import svg
from sdflang.geometry.contour import _chain, _share, contains, contours, signed_area
from sdflang.geometry.job import job_lattice
from sdflang.geometry.lattice import BRICK, lattice_for

from cli_helpers import cli

SVG = "{http://www.w3.org/2000/svg}"


class Formula(Field):
    """A 2D field given by a formula over a box (for purpose-built cases)."""

    backend = "python"
    dtype = np.float64

    def __init__(self, fn, box=((-1.0, -1.0), (1.0, 1.0)), lipschitz=4.0, rgb=(1.0, 0.0, 0.0)):
        self.fn, self.dim, self.box, self.lipschitz = fn, 2, box, lipschitz
        self.scene, self.values, self.evaluations, self.rgb = None, {}, 0, rgb

    def _distance(self, p):
        return self.fn(p[:, 0], p[:, 1])

    def _color(self, p):
        return np.tile(self.rgb, (len(p), 1))


def _oracle(src, resolution=128, bounds=None):
    scene = sdflang.load(src)
    field = field_of(scene, backend="python")
    lat = job_lattice(scene, bounds, resolution=resolution)
    return scene, field, lat, contours(field, lat)


def _check_closed_and_on(c, field, lat):
    """Every path closed (consecutive points, the last to the first, within a cell's
    diagonal) and every point on the outline of the field cut by the box."""
    for p in c.paths:
        assert len(p) >= 3
        step = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1)
        assert step.max() <= lat.h * math.sqrt(2) * (1 + 1e-9)
        cut = np.maximum(field.distance(p), lat.box_distance(p))
        assert np.abs(cut).max() <= 0.01 * lat.h


def test_a_circles_contour_is_closed_on_the_circle_and_encloses_its_area():
    scene, field, lat, c = _oracle("circle(1);", resolution=96)
    st = c.stats
    assert st["paths"] == 1 and st["points"] == len(c.paths[0]) and st["tiles"] > 0
    assert st["evaluations"] == field.evaluations and st["voxel"] == lat.h
    assert len(c.paths) == 1
    _check_closed_and_on(c, field, lat)
    assert signed_area(c.paths[0]) == pytest.approx(math.pi, rel=5e-3)
    assert signed_area(c.paths[0]) > 0  # counter-clockwise around the inside
    # sparse: at a finer lattice, far fewer evaluations than the dense lattice's samples
    scene, field, lat, c = _oracle("circle(1);", resolution=512)
    assert c.stats["evaluations"] < 0.2 * np.prod(lat.samples)
    assert signed_area(c.paths[0]) == pytest.approx(math.pi, rel=1e-4)


def test_an_onion_ring_has_an_outer_outline_and_a_hole():
    scene, field, lat, c = _oracle("color(0.2, 0.4, 0.9) onion(0.1) circle(1);")
    _check_closed_and_on(c, field, lat)
    areas = sorted(signed_area(p) for p in c.paths)
    assert len(areas) == 2
    assert areas[0] == pytest.approx(-math.pi * 0.9 ** 2, rel=5e-3)  # the hole: clockwise
    assert areas[1] == pytest.approx(math.pi * 1.1 ** 2, rel=5e-3)
    np.testing.assert_allclose(c.colors, [[0.2, 0.4, 0.9]] * 2, atol=1e-6)


def test_a_shape_cut_by_the_box_is_closed_on_it():
    scene, field, lat, c = _oracle("circle(1);", resolution=64, bounds=((0, -2), (2, 2)))
    assert len(c.paths) == 1
    _check_closed_and_on(c, field, lat)
    p = c.paths[0]
    assert p[:, 0].min() == pytest.approx(0, abs=0.01 * lat.h)  # along the box's left side
    assert signed_area(p) == pytest.approx(math.pi / 2, rel=5e-3)
    # a lattice line just inside the box's side (0.03 cells): the cut field is flat along its
    # inside part, where regula falsi alone stops short of the tolerance
    scene, field, lat, c = _oracle("translate((0, -1.5)) circle(0.6);", resolution=100,
                                   bounds=((-0.3, -2), (3, 1.4)))
    assert (lat.origin[0] + lat.h - (-0.3)) / lat.h == pytest.approx(0.0294, abs=1e-3)
    _check_closed_and_on(c, field, lat)


def _saddle_lattice():
    # 8 cells over [-1, 1]: the samples at -0.125 and 0.125 make a cell centred on the origin
    lat = lattice_for(((-1.0, -1.0), (1.0, 1.0)), 2, resolution=8)
    assert lat.origin[0] + 4 * lat.h == pytest.approx(-0.125)
    return lat


@pytest.mark.parametrize("c, paths", [(0.004, 2), (-0.004, 1)])
def test_a_saddle_is_resolved_by_the_centres_value(c, paths):
    # f = xy + c: the cell around the origin has + + at (+,+), (-,-) and - - at the others; its
    # centre's value c decides whether the two inside corners are joined (c < 0) or not
    field = Formula(lambda x, y: x * y + c)
    lat = _saddle_lattice()
    out = contours(field, lat)
    assert out.stats["saddles"] == 1
    assert len(out.paths) == paths
    _check_closed_and_on(out, field, lat)
    assert all(signed_area(p) > 0 for p in out.paths)


def test_a_saddle_is_decided_by_the_exact_field_not_the_corners_mean():
    # corners: a saddle whose mean is > 0 (0.00425), but the field at the centre is < 0: the
    # inside is one region through the centre (along x = -y), and the contour says so
    field = Formula(lambda x, y: x * y - 0.002 + 0.2 * (x * x + y * y))
    lat = _saddle_lattice()
    corners = field.distance(np.array([(-0.125, -0.125), (0.125, -0.125), (0.125, 0.125),
                                       (-0.125, 0.125)]))
    assert list(corners < 0) == [False, True, False, True] and corners.mean() > 0
    out = contours(field, lat)
    assert out.stats["saddles"] == 1 and len(out.paths) == 1
    _check_closed_and_on(out, field, lat)


def test_samples_on_the_outline_put_no_point_twice():
    # f = x + y - 0.25 is exactly 0 at samples such as (0.125, 0.125): the two edges from its
    # inside neighbours both end there; the path keeps the point once
    field = Formula(lambda x, y: x + y - 0.25)
    lat = _saddle_lattice()
    assert field.distance(np.array([(0.125, 0.125)]))[0] == 0
    out = contours(field, lat)
    assert len(out.paths) == 1
    p = out.paths[0]
    assert np.all(np.any(p != np.roll(p, 1, axis=0), axis=1))
    assert np.any(np.all(p == (0.125, 0.125), axis=1))
    _check_closed_and_on(out, field, lat)
    assert signed_area(p) > 0


def test_chaining_orders_every_cycle_from_its_smallest_point():
    rng = np.random.default_rng(1)
    cycles = [[0, 5, 2, 7], [1, 3, 6], [4, 9, 8]]
    start = np.array([a for cy in cycles for a in cy])
    end = np.array([cy[(k + 1) % len(cy)] for cy in cycles for k in range(len(cy))])
    shuffle = rng.permutation(len(start))
    points = np.stack([np.arange(10.0), np.arange(10.0) ** 2], axis=1)
    paths, order, label = _chain(start[shuffle], end[shuffle], points)
    assert [list(p[:, 0].astype(int)) for p in paths] == [[0, 5, 2, 7], [1, 3, 6], [4, 9, 8]]
    assert list(order) == [0, 5, 2, 7, 1, 3, 6, 4, 9, 8]
    assert list(label) == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2]
    with pytest.raises(RuntimeError):
        _chain(np.array([0, 1]), np.array([1, 1]), points[:2])


def test_tiles_that_share_samples_agree_on_them():
    # tiles of a 3x3 block with gaps, each with its own (different) values: afterwards every
    # global sample has one value in all the tiles that hold it
    coords = np.array([(x, y) for x in range(3) for y in range(3) if (x, y) not in
                       ((1, 1), (2, 0))], dtype=np.int32)
    rng = np.random.default_rng(2)
    v = rng.normal(size=(len(coords), BRICK + 1, BRICK + 1))
    _share(coords, v, (3, 3))
    seen = {}
    for (bx, by), vals in zip(coords, v):
        for i in range(BRICK + 1):
            for j in range(BRICK + 1):
                seen.setdefault((BRICK * bx + i, BRICK * by + j), set()).add(vals[i, j])
    assert all(len(s) == 1 for s in seen.values())


def test_a_hole_takes_the_colour_of_the_region_around_it():
    src = """difference {
      union { color(1, 0, 0) translate((-0.5, 0)) rect((1.2, 1));
              color(0, 0, 1) translate((0.5, 0)) rect((1.2, 1)); }
      translate((0.05, 0)) circle(0.2);
    }"""
    scene, field, lat, c = _oracle(src, bounds=((-1.5, -1), (1.5, 1)))
    assert len(c.paths) == 2
    outer, hole = sorted(range(2), key=lambda k: -signed_area(c.paths[k]))
    assert signed_area(c.paths[hole]) < 0
    assert contains(c.paths[outer], c.paths[hole][0])
    np.testing.assert_array_equal(c.colors[hole], c.colors[outer])
    text = svg.svg_text(c)
    assert len(ET.fromstring(text).findall(f"{SVG}path")) == 1  # one region, one colour


def _subpaths(d):
    """The SVG path data's subpaths as absolute (K, 2) arrays (M x y l dx dy ... Z)."""
    out = []
    for sub in re.findall(r"M[^Z]*Z", d):
        nums = [float(x) for x in re.findall(r"-?(?:\d+\.?\d*|\.\d+)", sub)]
        xy = np.array(nums).reshape(-1, 2)
        out.append(np.cumsum(xy, axis=0))
    return out


def test_the_svg_file(tmp_path, capsys):
    src = tmp_path / "badge.sdf"
    src.write_text("color(0.12, 0.2, 0.4) onion(0.06) circle(1.5);\n"
                   "color(0.85, 0.15, 0.15) translate((0.2, 0.1)) rect((1, 0.6));\n")
    out = tmp_path / "badge.svg"
    rc, _, err = cli(capsys, "contour", src, "-o", out, "--backend", "python",
                     "--bounds", "-2,-1.75,2,1.75", "--resolution", "128")
    assert rc == 0, err
    assert f"{out}: 3 paths" in err and "python (numpy float64 oracle)" in err
    root = ET.parse(out).getroot()
    assert root.tag == f"{SVG}svg"
    assert [float(x) for x in root.get("viewBox").split()] == [-2, -1.75, 4, 3.5]
    assert (root.get("width"), root.get("height")) == ("1000", "875")
    paths = root.findall(f"{SVG}path")
    assert {p.get("fill-rule") for p in paths} == {"evenodd"}
    assert sorted(p.get("fill") for p in paths) == sorted(
        [svg.hex_color((0.12, 0.2, 0.4)), svg.hex_color((0.85, 0.15, 0.15))])
    assert svg.hex_color((0.12, 0.2, 0.4)) == "#617caa"  # sRGB of the linear colour
    # the path data is the contours (y negated), rounded to the decimals of the cell size
    scene = sdflang.load(src)
    c = scene.contours(resolution=128, bounds=((-2, -1.75), (2, 1.75)), backend="python")
    by_color = {p.get("fill"): _subpaths(p.get("d")) for p in paths}
    navy = by_color[svg.hex_color((0.12, 0.2, 0.4))]
    assert len(navy) == 2 and len(by_color[svg.hex_color((0.85, 0.15, 0.15))]) == 1
    h = c.stats["voxel"]
    ours = [p for p, col in zip(c.paths, c.colors) if svg.hex_color(col) == "#617caa"]
    for mine, theirs in zip(ours, navy):
        # the file drops no point but repeats after rounding
        flipped = mine * (1, -1)
        assert np.abs(theirs[0] - flipped[0]).max() <= h / 200 + 1e-12
        assert np.abs(theirs[-1] - flipped[-1]).max() <= h / 200 + 1e-12
    assert svg.decimals(h) == 4  # h = 4 / 128 = 0.03125: rounding at most h / 200


def test_svg_numbers_are_short():
    assert [svg._num(n, 3) for n in (0, 5, -5, 1250, -1250, 12000, -1)] == \
        ["0", ".005", "-.005", "1.25", "-1.25", "12", "-.001"]
    assert svg._num(7, 0) == "7"
    assert svg.decimals(0.01) == 4 and svg.decimals(1.0) == 2 and svg.decimals(500) == 0


def test_scene_contours_api():
    scene = sdflang.load("param r = 1 in 0.5 .. 2; circle(r);")
    c = scene.contours(resolution=64, bounds=((-2, -2), (2, 2)), params={"r": 1.5},
                       backend="python")
    assert len(c.paths) == 1 and c.box == ((-2.0, -2.0), (2.0, 2.0))
    assert signed_area(c.paths[0]) == pytest.approx(math.pi * 1.5 ** 2, rel=5e-3)
    seen = []
    scene.contours(resolution=32, bounds=((-2, -2), (2, 2)), backend="python",
                   progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (5, 5)
    with pytest.raises(dg.SdfError, match="2D scenes"):
        sdflang.load("sphere(1);").contours(backend="python")
    with pytest.raises(dg.SdfError, match="no finite box"):
        sdflang.load("repeat((2, 2)) circle(0.5);").contours(backend="python")
    # nothing in the box: no paths (the command line makes it an error)
    assert sdflang.load("circle(1);").contours(bounds=((5, 5), (6, 6)), resolution=16,
                                               backend="python").paths == []


def test_opencl_and_the_oracle_draw_the_same_outlines(device):  # device: skip without one
    scene = sdflang.load("color(0.2, 0.4, 0.9) onion(0.1) circle(1);\n"
                         "color(0.9, 0.8, 0.1) round(0.05) regular_polygon(5, 0.5);\n"
                         "translate((1.4, 1.1)) rect((0.5, 0.3));")
    box = ((-1.6, -1.5), (1.8, 1.5))
    a = scene.contours(resolution=128, bounds=box, backend="python")
    b = scene.contours(resolution=128, bounds=box, backend="opencl")
    assert len(a.paths) == len(b.paths) == 4
    h = a.stats["voxel"]
    for p, q in zip(a.paths, b.paths):
        assert p.shape == q.shape
        assert np.abs(p - q).max() <= 0.01 * h
    np.testing.assert_allclose(a.colors, b.colors, atol=1e-5)
    field = field_of(scene, backend="opencl")
    for q in b.paths:  # every OpenCL point on the outline too
        assert np.abs(field.distance(q)).max() <= 0.01 * h


def _files(d):
    return sorted(os.listdir(d))


@pytest.mark.parametrize("args, message", [
    (("--resolution", "0"), "resolution must be a whole number"),
    (("--resolution", str(10 ** 6)), "resolution must be a whole number"),
    (("--voxel", "5", "--bounds", "-1,-1,1,1"), "larger than the box"),
    (("--bounds", "-1,-1,1"), "--bounds takes 4 numbers"),
])
def test_bad_sizes_are_usage_errors(tmp_path, capsys, args, message):
    src = tmp_path / "c.sdf"
    src.write_text("circle(1);\n")
    rc, _, err = cli(capsys, "contour", src, "-o", tmp_path / "c.svg", "--backend", "python",
                     *args)
    assert rc == 2 and "error[E030]" in err and message in err, err
    assert _files(tmp_path) == ["c.sdf"]


def test_without_o_the_scenes_stem_is_written_here(tmp_path, capsys, monkeypatch):
    flat = tmp_path / "c.sdf"
    flat.write_text("circle(1);\n")
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    rc, _, err = cli(capsys, "contour", flat, "--backend", "python", "--resolution", "16")
    assert rc == 0 and "c.svg:" in err, err
    assert _files(work) == ["c.svg"]


def test_bad_scenes_and_outputs(tmp_path, capsys):
    flat = tmp_path / "c.sdf"
    flat.write_text("circle(1);\n")
    solid = tmp_path / "s.sdf"
    solid.write_text("sphere(1);\n")
    endless = tmp_path / "r.sdf"
    endless.write_text("repeat((2, 2)) circle(0.5);\n")
    run = lambda *a: cli(capsys, "contour", *a, "--backend", "python")  # noqa: E731
    rc, _, err = run(solid, "-o", tmp_path / "s.svg")
    assert rc == 2 and "3D scene" in err and "sdflang mesh" in err
    rc, _, err = run(endless, "-o", tmp_path / "r.svg")
    assert rc == 2 and "no finite box" in err and "--bounds X0,Y0,X1,Y1" in err
    rc, _, err = run(flat, "-o", tmp_path / "c.png")
    assert rc == 2 and "contour writes SVG" in err
    rc, _, err = run(flat, "-o", tmp_path / "no" / "c.svg")
    assert rc == 2 and "directory does not exist" in err
    rc, _, err = run(flat, "-o", tmp_path / "c.svg", "--bounds", "5,5,6,6", "--resolution", "16")
    assert rc == 2 and "no outline in the box" in err
    assert _files(tmp_path) == ["c.sdf", "r.sdf", "s.sdf"]
    # the endless one with a box is fine
    rc, _, err = run(endless, "-o", tmp_path / "r.svg", "--bounds", "-1,-1,1,1",
                     "--resolution", "32")
    assert rc == 0, err
    assert len(ET.parse(tmp_path / "r.svg").getroot().findall(f"{SVG}path")) == 1


def test_a_failed_write_leaves_no_file(tmp_path, capsys, monkeypatch):
    src = tmp_path / "c.sdf"
    src.write_text("circle(1);\n")
    out = tmp_path / "c.svg"
    out.write_text("old")

    def fail(tmp, *a, **k):
        with open(tmp, "w") as f:
            f.write("<svg")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("pathlib.Path.write_text", fail)
    rc, _, err = cli(capsys, "contour", src, "-o", out, "--backend", "python",
                     "--resolution", "32")
    monkeypatch.undo()
    assert rc == 2 and "No space left" in err
    assert _files(tmp_path) == ["c.sdf", "c.svg"] and out.read_text() == "old"


def test_params_quiet_and_the_default_back_end(tmp_path, capsys, device):
    src = tmp_path / "p.sdf"
    src.write_text("param r = 1 in 0.5 .. 2;\ncircle(r);\n")
    out = tmp_path / "p.svg"
    rc, _, err = cli(capsys, "contour", src, "-o", out, "--set", "r=1.5", "--bounds",
                     "-2,-2,2,2", "--resolution", "64", "-q")
    assert rc == 0 and err == ""
    (d,) = [p.get("d") for p in ET.parse(out).getroot().findall(f"{SVG}path")]
    (ring,) = _subpaths(d)
    # y negated: the area's sign flips; the circle of radius 1.5
    assert -signed_area(ring) == pytest.approx(math.pi * 1.5 ** 2, rel=5e-3)
    rc, _, err = cli(capsys, "contour", src, "-o", out, "--resolution", "64", "--bounds",
                     "-2,-2,2,2")
    assert rc == 0 and "engine" in err and f"{out}: 1 path, " in err


def test_contours_save_writes_svg(tmp_path):
    scene = sdflang.load("circle(1);\n")
    c = scene.contours(bounds=(-1.5, -1.5, 1.5, 1.5), resolution=32, backend="python")
    c.save(tmp_path / "c.svg")
    assert len(ET.parse(tmp_path / "c.svg").getroot().findall(f"{SVG}path")) == 1


def test_contours_save_refuses_another_extension(tmp_path):
    c = sdflang.load("circle(1);").contours(resolution=16, backend="python")
    with pytest.raises(ValueError, match="a .svg file"):
        c.save(tmp_path / "c.png")
    assert list(tmp_path.iterdir()) == []
