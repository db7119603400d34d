"""The README's promises: exactly two quick-start commands, a first scene that is the file it
names, and a Python snippet that runs as written."""
from __future__ import annotations

import re

import numpy as np

from conftest import ROOT

README = (ROOT / "README.md").read_text(encoding="utf-8")


def blocks(lang: str = "") -> list[str]:
    return re.findall(r"^```" + lang + r"\n(.*?)^```", README, flags=re.M | re.S)


def test_it_starts_with_the_two_commands():
    first = blocks()[0].strip().splitlines()
    assert first == ["pip install . && sdflang render examples/showcase.sdf",
                     "pip install '.[test]' && pytest"]


def test_the_first_scene_is_the_example_it_names():
    scene = blocks()[1]
    assert scene == (ROOT / "examples" / "hello.sdf").read_text(encoding="utf-8")
    assert (ROOT / "docs" / "gallery" / "hello.png").is_file()


def test_the_python_snippet_runs_as_written(device, monkeypatch):
    (snippet,) = blocks("python")
    monkeypatch.chdir(ROOT)
    space: dict = {}
    exec(compile(snippet, "README.md", "exec"), space)  # noqa: S102 - the README's own code
    assert space["img"].shape == (180, 320, 4)
    n = len(space["points"])
    assert space["d"].shape == (n,) and space["d"].dtype == np.float64
    np.testing.assert_allclose(space["d32"], space["d"], atol=1e-4)
    assert space["c"].shape == (n, 3)
    assert "kernel void render" in space["cl_text"]
