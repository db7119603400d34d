"""Pausing the garbage collector from several threads at once leaves it as it was."""
from __future__ import annotations

import gc
import threading

from sdflang import gcpause


def test_overlapping_pauses_from_threads_leave_the_collector_on():
    # a pause that ends while another (begun during it) goes on: the collector stays off
    # until the last ends, then is on again; a pause that remembered gc.isenabled() for
    # itself would turn it on under the other, and leave it off at the end
    assert gc.isenabled()
    inside, release = threading.Event(), threading.Event()

    def first():
        with gcpause.paused():
            inside.set()
            release.wait(5)

    t = threading.Thread(target=first)
    t.start()
    inside.wait(5)
    with gcpause.paused():
        release.set()
        t.join()
        assert not gc.isenabled()
    assert gc.isenabled()


def test_a_pause_keeps_a_collector_that_was_off_off():
    gc.disable()
    try:
        with gcpause.paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()
