"""Images out through OpenImageIO, written whole or not at all.

8-bit formats (png, jpg) and tif get sRGB-encoded colour; EXR keeps linear float RGBA and can
carry the AOV channels `Z`, `N.X N.Y N.Z`, `steps` (docs/language.md, The command line).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import problem, write_atomic
from .stopping import held

FORMATS = {".png": "uint8", ".jpg": "uint8", ".jpeg": "uint8", ".tif": "uint16",
           ".tiff": "uint16", ".exr": "half"}
AOVS = {"depth": ("Z",), "normal": ("N.X", "N.Y", "N.Z"), "steps": ("steps",)}


class ImageError(Exception):
    """The output cannot be written (unknown format, unwritable place)."""


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """The sRGB transfer function on linear values clipped to [0, 1]."""
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def check_target(path: Path, aovs: tuple = ()) -> str:
    """The pixel type for `path`, or ImageError before any rendering is done."""
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise ImageError(f"cannot write `{path.name}`: the extension picks the format, one of "
                         + ", ".join(sorted({e.lstrip('.') for e in FORMATS})))
    if aovs and ext != ".exr":
        raise ImageError("--aov needs an EXR output (e.g. -o out.exr)")
    why = problem(path)
    if why:
        raise ImageError(why)
    return FORMATS[ext]


def write(path: Path, rgba: np.ndarray, aov: np.ndarray | None = None, aovs: tuple = (),
          metadata: dict | None = None, display: bool = False) -> None:
    """Write an image: rgba (H, W, 4) linear (or, with `display`, values meant for the screen
    as they are, such as the debug views); aov (H, W, 5) = t, normal, steps."""
    with held():  # an import cut by a signal leaves the extension half made
        import OpenImageIO as oiio

    path = Path(path)
    kind = check_target(path, aovs)
    h, w, _ = rgba.shape
    if kind == "half":
        chans = [rgba[..., 0], rgba[..., 1], rgba[..., 2], rgba[..., 3]]
        names = ["R", "G", "B", "A"]
        index = {"depth": [0], "normal": [1, 2, 3], "steps": [4]}
        for a in aovs:
            chans += [aov[..., i] for i in index[a]]
            names += list(AOVS[a])
        pixels = np.stack(chans, axis=-1).astype(np.float32)
        spec = oiio.ImageSpec(w, h, len(names), "half")
        spec.channelnames = tuple(names)
        spec.channelformats = tuple(oiio.TypeDesc("half") if n in "RGBA" else oiio.TypeDesc("float")
                                    for n in names)
    else:
        rgb = np.clip(rgba[..., :3], 0.0, 1.0) if display else linear_to_srgb(rgba[..., :3])
        top = 255 if kind == "uint8" else 65535
        pixels = np.round(rgb * top).astype(np.uint8 if kind == "uint8" else np.uint16)
        spec = oiio.ImageSpec(w, h, 3, kind)
        if path.suffix.lower() != ".png":
            # OpenImageIO's PNG writer tags 8-bit output sRGB (sRGB, gAMA and cHRM chunks) by
            # itself, byte for byte as with the attribute, which would cost a colour-management
            # start-up of 25 ms
            spec.attribute("oiio:ColorSpace", "sRGB")
    for k, v in (metadata or {}).items():
        spec.attribute(f"sdflang:{k}", str(v))
    def save(tmp: str) -> None:
        def failed(default: str) -> ImageError:  # OpenImageIO's words name the temporary file
            said = (oiio.geterror() or default).replace(tmp, str(path))
            return ImageError(f"cannot write {path}: {said}")

        out = oiio.ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec):
            raise failed("OpenImageIO refused")
        ok = out.write_image(np.ascontiguousarray(pixels))
        out.close()
        if not ok:
            raise failed("OpenImageIO failed")

    write_atomic(path, save)


def read(path: Path) -> tuple[np.ndarray, tuple]:
    """(pixels as float32 (H, W, C), channel names) — used by tests and tools."""
    with held():  # an import cut by a signal leaves the extension half made
        import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise ImageError(oiio.geterror())
    try:
        spec = inp.spec()
        return inp.read_image("float"), tuple(spec.channelnames)
    finally:
        inp.close()
