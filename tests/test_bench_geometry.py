"""bench/geometry.py (the geometry benchmark) still parses its arguments, formats its table and
notes, and reads a peer's output: checked on fake figures, nothing timed."""
from __future__ import annotations

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def geometry():
    spec = importlib.util.spec_from_file_location("bench_geometry", ROOT / "bench" / "geometry.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


FAKE = {
    "sdflang": {
        "mesh_256": {"seconds": 0.12, "triangles": 170000},
        "mesh_512": {"seconds": 0.55, "triangles": 690000},
        "cold_256": {"skipped": "the `sdflang mesh` command is not available in this checkout"},
        "process_256": {"seconds": 0.8, "triangles": 170000},
        "evaluations_512": 5_200_000,
        "bake_512": {"bytes": 12 * 2 ** 20},
        "contour_4096": {"seconds": 0.004},
        "write_stl_512": {"seconds": 0.05, "cmd": "write_mesh(a.stl)"},
    },
    "fidget": {"mesh_256": {"seconds": 0.49, "triangles": 137000},
               "mesh_512": {"skipped": "fidget: no --fidget-cli / $FIDGET_CLI given"}},
    "fogleman/sdf": {"mesh_256": {"seconds": 0.99, "triangles": 174464}},
}


def test_arguments(geometry):
    a = geometry.parse_args([])
    assert a.parts == list(geometry.PARTS) and a.reps == 5
    a = geometry.parse_args(["--parts", "mesh,fidget", "--reps", "2", "--json", "",
                             "--fidget-cli", "/x/fidget-cli", "--sdfcad-python", "/y/python"])
    assert a.parts == ["mesh", "fidget"] and a.reps == 2 and a.json == ""
    assert a.fidget_cli == "/x/fidget-cli" and a.sdfcad_python == "/y/python"
    for bad in (["--parts", "mesh,nope"], ["--reps", "0"]):
        with pytest.raises(SystemExit):
            geometry.parse_args(bad)


def test_table(geometry):
    text = geometry.table(FAKE)
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    assert rows[0] == "| job | sdflang | target | fidget | fogleman/sdf |"
    assert len(rows) == 1 + len(geometry.TARGETS)
    assert all(row.count("|") == 6 for row in rows)
    by_job = {row.split(" | ")[0][2:]: row.split(" | ") for row in rows[1:]}
    assert by_job["mesh 256³, warm"][1:] == ["0.120 s (170k triangles) ✓", "≤ 0.15 s",
                                            "0.490 s (137k triangles)",
                                            "0.990 s (174k triangles) |"]
    assert by_job["mesh 512³, warm"][1].endswith("✗") and by_job["mesh 512³, warm"][3] == "—"
    assert by_job["field evaluations, 512³"][1] == "5.20 M ✓"
    assert by_job["bake 512³, band ±3 cells, memory"][1] == "12.0 MiB ✓"
    assert by_job["contour 4096², flat2d.sdf, warm"][1] == "4.00 ms ✓"
    assert by_job["mesh 256³, cold (whole process, PoCL build)"][1] == "—"
    assert by_job["write 3MF, 512³ mesh"][1] == "—"
    assert by_job["mesh 256³, whole process, caches warm"][1:3] == ["0.800 s (170k triangles)", "—"]
    met = geometry.met(FAKE)
    assert met["mesh_256"] is True and met["mesh_512"] is False and met["cold_256"] is None
    assert "process_256" not in met  # no target
    notes = geometry.notes(FAKE)
    assert "sdflang cold_256: the `sdflang mesh` command is not available in this checkout" in notes
    assert "fidget mesh_512: fidget: no --fidget-cli / $FIDGET_CLI given" in notes
    assert "sdflang write_stl_512: `write_mesh(a.stl)`" in notes


def test_figures_as_json(geometry):
    doc = geometry.jsonable({"n": np.int64(3), "a": np.arange(2), "t": (1.23456789, None),
                             "p": Path("x")})
    assert json.loads(json.dumps(doc)) == {"n": 3, "a": [0, 1], "t": [1.234568, None], "p": "x"}
    assert geometry.evaluations_of({"evaluations": 7}) == 7
    assert geometry.evaluations_of({"field_evaluations_total": 9.0}) == 9
    assert geometry.evaluations_of({"bricks": 3}) is None
    stats = {"evaluations": 8, "evaluations_lattice": 5, "evaluations_refine": 3, "bricks": 1}
    entry = {"count": 8_000_000, "parts": {"lattice": 5_000_000, "refine": 3_000_000}}
    assert geometry.evaluation_parts(stats) == {"lattice": 5, "refine": 3}
    assert geometry.cell(entry, "count") == "8.00 M (5.00 M lattice, 3.00 M refine)"
    assert geometry.value_of(entry, "count") == 8_000_000
    assert geometry.guarded(lambda: 1 / 0)["skipped"].startswith("failed: ZeroDivisionError")


def test_peers_skipped_when_absent(geometry, tmp_path):
    args = geometry.parse_args(["--parts", "fidget,sdf", "--shared", str(tmp_path)])
    args.fidget_cli = args.sdfcad_python = None
    figures = geometry.run(args)
    assert set(figures["fidget"]) == set(figures["fogleman/sdf"]) == {"mesh_256", "mesh_512"}
    assert all("skipped" in e for e in figures["fidget"].values())
    assert all("skipped" in e for e in figures["fogleman/sdf"].values())


def test_fidget_output_read(geometry, tmp_path):
    """run_fidget.py's JSON line read back, through a stand-in for fidget's CLI that prints its
    per-iteration figure and writes an STL of 10 triangles."""
    script = geometry.DEFAULT_SHARED / "peers" / "fidget" / "run_fidget.py"
    if not script.exists():
        pytest.skip("the shared bench directory is not beside the checkout")
    fake = tmp_path / "fidget-cli"
    fake.write_text(f"#!{sys.executable}\n"
                    "import sys\n"
                    "out = sys.argv[sys.argv.index('-o') + 1]\n"
                    "open(out, 'wb').write(bytes(84 + 50 * 10))\n"
                    "print('Rendered 3x at 12.5 ms/iter')\n")
    fake.chmod(0o755)
    try:
        got = geometry.fidget_mesh(str(fake), script, 256)
    finally:
        for d in geometry._SCRATCH:
            shutil.rmtree(d, ignore_errors=True)
    assert got["seconds"] == pytest.approx(0.0125) and got["triangles"] == 10
    assert "mesh8" in got["cmd"]
    assert "skipped" in geometry.fidget_mesh(str(tmp_path / "none"), script, 256)
