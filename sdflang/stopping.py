"""SIGTERM and SIGHUP while the command line runs are raised as `Terminated`, as Ctrl-C is
raised as KeyboardInterrupt: every `finally` runs, and a file being written is removed
(atomic.py), before the process ends with the status 128 + the signal's number."""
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


@contextmanager
def terminable():
    """While the block runs, SIGTERM and SIGHUP raise Terminated (once: a second signal does not
    break the cleanup the first started). A signal that was ignored (`nohup`) stays ignored;
    outside the main thread nothing changes."""
    fired = []

    def handler(signum, frame):
        if not fired:
            fired.append(signum)
            raise Terminated(signum)

    previous = {}
    try:
        for s in SIGNALS:
            if signal.getsignal(s) is signal.SIG_DFL:
                previous[s] = signal.signal(s, handler)
    except ValueError:  # not the main thread
        pass
    try:
        yield
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
