"""Files shipped with the package (grammar/, kernels/), found in the wheel or in the checkout."""
from __future__ import annotations

import importlib.resources
from pathlib import Path

_CHECKOUT = Path(__file__).resolve().parent.parent


def read_text(folder: str, name: str) -> str:
    """The text of `folder/name`: inside the installed package (the wheel force-includes
    grammar/ and kernels/ as sdflang/grammar, sdflang/kernels), else the checkout's top level."""
    packaged = importlib.resources.files("sdflang").joinpath(folder).joinpath(name)
    if packaged.is_file():
        return packaged.read_text(encoding="utf-8")
    return (_CHECKOUT / folder / name).read_text(encoding="utf-8")
