"""Run deeply recursive work (elaborating or evaluating a deeply nested scene) on a thread with a
large stack, so that nesting the contract allows never ends in a RecursionError or a crash."""
from __future__ import annotations

import sys
import threading

STACK_BYTES = 512 * 1024 * 1024
RECURSION_LIMIT = 100_000  # frames on a STACK_BYTES stack (fewer on a smaller one)
STACKS = (STACK_BYTES, 64 * 1024 * 1024, 8 * 1024 * 1024)


def _started(target, stack: int) -> threading.Thread:
    old_size = threading.stack_size(stack)
    try:
        t = threading.Thread(target=target, name="sdflang-deep", daemon=True)
        t.start()
    finally:
        threading.stack_size(old_size)
    return t


class TooDeep(Exception):
    """The input is nested beyond what even the large stack holds."""


def run_deep(fn, *args, **kwargs):
    """fn(*args, **kwargs) on a big-stack thread; exceptions are re-raised here."""
    if getattr(_local, "inside", False):
        return fn(*args, **kwargs)
    box: dict = {}

    def target():
        _local.inside = True
        try:
            box["value"] = fn(*args, **kwargs)
        except RecursionError:
            box["error"] = TooDeep()
        except BaseException as e:  # noqa: BLE001 - carried to the calling thread
            box["error"] = e

    old_limit = sys.getrecursionlimit()
    try:
        for stack in STACKS:  # a smaller stack where the address space is capped (ulimit -v)
            sys.setrecursionlimit(max(old_limit, RECURSION_LIMIT * stack // STACK_BYTES))
            try:
                t = _started(target, stack)
            except (RuntimeError, MemoryError):  # "can't start new thread"
                continue
            t.join()
            break
        else:  # no thread at all: here, as deep as this thread's stack allows
            sys.setrecursionlimit(old_limit)
            try:
                target()
            finally:
                _local.inside = False
    finally:
        sys.setrecursionlimit(old_limit)
    if "error" in box:
        raise box["error"]
    return box["value"]


_local = threading.local()
