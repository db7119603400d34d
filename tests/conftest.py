"""Shared test configuration: `--bless` regenerates golden files instead of comparing."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# no background builds of compiled programs after the command line's renders (opencl/prebuild.py;
# tests/test_prebuild.py turns them on where it tests them)
os.environ["SDFLANG_BACKGROUND_BUILD"] = "0"
EXAMPLES = sorted((ROOT / "examples").glob("*.sdf"))


def pytest_addoption(parser):
    parser.addoption("--bless", action="store_true", default=False,
                     help="rewrite golden files with the current output (review the diff!)")


@pytest.fixture
def bless(request) -> bool:
    return request.config.getoption("--bless")


def check_golden(path: Path, actual: str, bless: bool) -> None:
    """Compare `actual` with the golden file `path` (or rewrite it under --bless)."""
    if bless or not path.exists():
        if not bless:
            pytest.fail(f"missing golden file {path.relative_to(ROOT)}; run pytest --bless and review it")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(actual, encoding="utf-8")
        return
    expected = path.read_text(encoding="utf-8")
    assert actual == expected, f"{path.relative_to(ROOT)} differs (pytest --bless to accept)"


@pytest.fixture(scope="session")
def device():
    """The OpenCL runtime the tests use (skipped where no device exists)."""
    from sdflang.opencl import runtime

    try:
        return runtime.get_runtime()
    except runtime.DeviceError as e:  # pragma: no cover - CI has PoCL
        pytest.skip(str(e))
