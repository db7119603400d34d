"""The gallery: every scene renders without a NaN or an infinity at every view, and docs/ holds
the images and the page that docs/make_gallery.py writes."""
from __future__ import annotations

import importlib.util

import numpy as np
import pytest

import sdflang
from sdflang import image
from sdflang.render import VIEWS, render

from conftest import ROOT

_spec = importlib.util.spec_from_file_location("make_gallery", ROOT / "docs" / "make_gallery.py")
gallery = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(gallery)
NAMES = [name for name, _ in gallery.GALLERY]


def test_the_gallery_has_at_least_eight_example_scenes():
    assert len(NAMES) >= 8 and len(set(NAMES)) == len(NAMES)
    for name in NAMES:
        assert (ROOT / "examples" / f"{name}.sdf").is_file()
        assert gallery.leading_comment(ROOT / "examples" / f"{name}.sdf"), f"{name} has no description"


@pytest.mark.parametrize("name", NAMES)
def test_no_nan_or_inf_at_any_view(name, device):
    scene = sdflang.load(ROOT / "examples" / f"{name}.sdf")
    for view in VIEWS:
        # the scene's own aa (2 in most) at a small size, so supersampling is covered too
        r = render(scene, width=96, height=54, view=view, aov=True)
        assert np.all(np.isfinite(r.rgba)), f"{name} --view {view}"
        assert np.all(np.isfinite(r.aov[..., 1:])), f"{name} --view {view}: normals or steps"
        assert np.all(~np.isnan(r.aov[..., 0])), f"{name} --view {view}: depth"
        if view == "beauty":
            assert r.rgba[..., 3].mean() > 0.05, f"{name}: almost nothing hit"


def test_docs_hold_every_gallery_image_and_the_page_lists_them():
    page = (ROOT / "docs" / "gallery.md").read_text(encoding="utf-8")
    for name in NAMES:
        png = ROOT / "docs" / "gallery" / f"{name}.png"
        assert f"gallery/{name}.png" in page and f"examples/{name}.sdf" in page
        pixels, _ = image.read(png)
        assert pixels.shape[:2] == (gallery.HEIGHT // 2, gallery.WIDTH // 2), png
        assert pixels[..., :3].std() > 0.02, f"{png} is flat"
    for view in VIEWS[1:]:
        assert (ROOT / "docs" / "gallery" / f"{gallery.VIEW_SCENE}-{view}.png").is_file()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert sum(f"docs/gallery/{name}.png" in readme for name in NAMES) >= 6  # the strip
