"""Scene settings (camera, lights, background, render): validated values with their defaults.

Numbers and vectors are stored as tuples of components, each a float or an `ir.Sym` when it
depends on a param (the camera and lights can be animated without rebuilding a kernel).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from . import spec
from .builtins import Bound, default_value
from .values import BoolV, EnumV, Num

DEFAULT_LIGHT_DIRECTION = (-0.5, -1.0, -0.4)


@dataclass(frozen=True)
class Light:
    kind: str  # "directional" or "point"
    vector: tuple  # direction (where the light travels) or position
    color: tuple
    intensity: object


def _defaults(name: str) -> dict:
    return {p.name: default_value(p) for p in spec.BY_NAME[name].params}


def _plain(v):
    if isinstance(v, Num):
        return v.c[0] if v.dim == 1 else tuple(v.c)
    if isinstance(v, BoolV):
        return v.v
    if isinstance(v, EnumV):
        return v.word
    return v


@dataclass
class Settings:
    camera: dict = field(default_factory=lambda: {k: _plain(v) for k, v in _defaults("camera").items()})
    lights: list = field(default_factory=list)
    background: tuple = ((0.6, 0.75, 0.95), (0.6, 0.75, 0.95))  # (top, bottom)
    render: dict = field(default_factory=lambda: {k: _plain(v) for k, v in _defaults("render").items()})
    given: set = field(default_factory=set)

    def all_lights(self) -> list[Light]:
        """The lights of the scene, or the default light when it names none."""
        if self.lights:
            return list(self.lights)
        return [Light("directional", DEFAULT_LIGHT_DIRECTION, (1.0, 1.0, 1.0), 1.0)]

    def apply(self, b: Bound) -> None:
        name, v = b.entry.name, {k: _plain(x) for k, x in b.values.items()}
        if name == "camera":
            self.camera = v
        elif name == "light":
            kind = "directional" if b.form == 0 else "point"
            vec = v["direction"] if b.form == 0 else v["position"]
            self.lights.append(Light(kind, vec, v["color"], v["intensity"]))
        elif name == "background":
            self.background = (v["color"], v["color"]) if b.form == 0 else (v["top"], v["bottom"])
        elif name == "render":
            for k, x in v.items():
                if k in ("width", "height", "aa", "max_steps"):
                    x = int(x)
                self.render[k] = x
        self.given.add(name)
