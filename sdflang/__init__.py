"""sdflang: a compiler for a declarative language of signed-distance-field scenes.

    scene = sdflang.load("scene.sdf")         # or the source text itself
    d = scene.eval(points)                     # (N,) signed distances (numpy oracle)
    c = scene.color(points)                    # (N, 3) linear RGB material colours
"""
from __future__ import annotations

from .diagnostics import Diagnostic, SdfError
from .frontend import check, load
from .scene import BackendUnavailable, Scene

__version__ = "0.1.0"
__all__ = ["BackendUnavailable", "Diagnostic", "Scene", "SdfError", "check", "load", "__version__"]
