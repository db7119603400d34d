"""Pausing Python's cyclic garbage collector around work that makes many objects and no cycles
(a parse, an elaboration, an index), safely when threads do it at once (the language server's
checks and requests): the collector is turned off by the first pause to start and on again by
the last to end, and only if it was on before — a pause that looked at `gc.isenabled()` on its
own could see another's pause and leave the collector off for good."""
from __future__ import annotations

import contextlib
import gc
import threading

_lock = threading.Lock()
_depth = 0
_restore = False


@contextlib.contextmanager
def paused():
    global _depth, _restore
    with _lock:
        if _depth == 0:
            _restore = gc.isenabled()
            gc.disable()
        _depth += 1
    try:
        yield
    finally:
        with _lock:
            _depth -= 1
            if _depth == 0 and _restore:
                gc.enable()
