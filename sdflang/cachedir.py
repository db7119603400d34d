"""sdflang's own cache directory: PoCL's compiled kernels, the parser's tables and the parsed
scene files (syntax/reader.py)."""
from __future__ import annotations

import os
from pathlib import Path

ENV_CACHE = "SDFLANG_CACHE_DIR"


def cache_dir() -> Path:
    """$SDFLANG_CACHE_DIR, else $XDG_CACHE_HOME/sdflang, else ~/.cache/sdflang."""
    base = os.environ.get(ENV_CACHE) or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "sdflang")
    return Path(base)
