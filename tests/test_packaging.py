"""The wheel ships grammar/ and kernels/ and works outside the checkout (not editable); the sdist
also has the editors' files (editors/), which the wheel leaves out."""
from __future__ import annotations

import os
import re
import shutil
import site
import subprocess
import sys
import tarfile
import venv
import zipfile
from pathlib import Path

import lark
import pytest

import sdflang
from sdflang.syntax.parser import grammar_text

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "--no-build-isolation", "-w", str(out), str(ROOT)], check=True)
    (found,) = out.glob("sdflang-*.whl")
    return found


def test_wheel_contains_grammar_and_kernels(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert "sdflang/grammar/sdf.lark" in names
    assert any(n.startswith("sdflang/kernels/") for n in names)
    assert "sdflang/cli.py" in names


def test_wheel_contains_the_preview_page(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    for name in ("index.html", "app.js", "style.css"):  # sdflang serve's page (docs/serve.md)
        assert f"sdflang/serve/page/{name}" in names


def test_the_editors_are_in_the_sdist_not_the_wheel(wheel, tmp_path):
    assert not any(n.split("/")[0] == "editors" for n in zipfile.ZipFile(wheel).namelist())
    subprocess.run([sys.executable, "-m", "hatchling", "build", "-t", "sdist", "-d", str(tmp_path)],
                   cwd=ROOT, check=True, capture_output=True)
    (sdist,) = tmp_path.glob("sdflang-*.tar.gz")
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    for name in ("editors/README.md", "editors/make_grammar.py", "editors/sdf.tmLanguage.json",
                 "editors/vscode/package.json", "editors/vscode/extension.js",
                 "editors/vscode/language-configuration.json",
                 "editors/vscode/syntaxes/sdf.tmLanguage.json", "editors/vscode/README.md"):
        assert name in names, name


def test_installed_wheel_checks_an_example_from_elsewhere(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    # the test environment's site-packages provide the dependencies (after the new venv's own,
    # so sdflang itself comes from the wheel)
    own = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                         capture_output=True, text=True, check=True).stdout.strip()
    Path(own, "_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--force-reinstall",
                    str(wheel)], check=True)
    scene = tmp_path / "scene.sdf"
    shutil.copy(ROOT / "examples" / "primitives.sdf", scene)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run([str(py), "-c", "import sdflang, importlib.resources as r; "
                            "print(sdflang.__file__); "
                            "print(r.files('sdflang').joinpath('grammar').joinpath('sdf.lark').is_file())"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, check=True)
    file_line, packaged = where.stdout.split()
    assert str(env_dir) in file_line and packaged == "True"
    run = subprocess.run([str(env_dir / "bin" / "sdflang"), "check", "scene.sdf"], cwd=tmp_path,
                         env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "scene.sdf: ok" in run.stdout


def test_grammar_is_lalr_without_conflicts():
    # strict mode turns every shift/reduce conflict and terminal collision into an error
    lark.Lark(grammar_text(), parser="lalr", lexer="basic", strict=True)


def test_readme_starts_with_the_two_commands():
    text = (ROOT / "README.md").read_text()
    first = re.search(r"```\n(.*?)```", text, re.S).group(1).strip().splitlines()
    assert first == ["pip install . && sdflang render examples/showcase.sdf",
                     "pip install '.[test]' && pytest"]


def test_readme_example_scene_loads():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```\n(.*?)```", text, re.S)
    scene = sdflang.load(blocks[1])
    assert set(scene.params) == {"blend"}
    assert scene.eval([[0.0, 0.0, 0.0]])[0] == pytest.approx(-0.8)
