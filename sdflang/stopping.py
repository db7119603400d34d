"""SIGTERM and SIGHUP while the command line runs are raised as `Terminated`, as Ctrl-C is
raised as KeyboardInterrupt: every `finally` runs, and a file being written is removed
(atomic.py), before the process ends with the status 128 + the signal's number.

`held()` marks a few instructions that must not be cut in two (a temporary file made and
handed to the code that removes it; the import of a compiled extension, which cannot be
interrupted cleanly): a stopping signal that arrives inside waits until the block ends."""
from __future__ import annotations

import signal
from contextlib import contextmanager

SIGNALS = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


class Terminated(BaseException):
    """A BaseException (as KeyboardInterrupt), so that no `except Exception` swallows it."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum

    @property
    def status(self) -> int:
        return 128 + self.signum

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name


# held() blocks open; the stop that waits for them; the last stop raised
_held = {"depth": 0, "pending": None, "last": None}


def last_stop() -> BaseException | None:
    """The stop (KeyboardInterrupt, Terminated) the handlers raised last: for code whose
    caller swallows it (watchfiles' watcher, which turns any error a signal handler raises into
    a KeyboardInterrupt of its own)."""
    return _held["last"]


@contextmanager
def held():
    """A stopping signal (SIGINT, SIGTERM, SIGHUP, while `terminable` runs) that arrives in the
    block is raised as the block ends, not inside it."""
    _held["depth"] += 1
    try:
        yield
    finally:
        _held["depth"] -= 1
        if _held["depth"] == 0 and _held["pending"] is not None:
            stop, _held["pending"] = _held["pending"], None
            raise stop


def _stop(stop: BaseException):
    _held["last"] = stop
    if _held["depth"]:
        _held["pending"] = stop
        return
    raise stop


@contextmanager
def terminable():
    """While the block runs, SIGTERM and SIGHUP raise Terminated (once: a second signal does not
    break the cleanup the first started). A signal that was ignored (`nohup`) stays ignored;
    outside the main thread nothing changes."""
    fired = []

    def handler(signum, frame):
        if not fired:
            fired.append(signum)
            _stop(Terminated(signum))

    def interrupt(signum, frame):  # Ctrl-C, as Python's own handler, but held by held()
        _stop(KeyboardInterrupt())

    previous = {}
    try:
        for s in SIGNALS:
            if signal.getsignal(s) is signal.SIG_DFL:
                previous[s] = signal.signal(s, handler)
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            previous[signal.SIGINT] = signal.signal(signal.SIGINT, interrupt)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
