"""Pausing the cyclic garbage collector around loops that build many long-lived, acyclic objects."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["gc_frozen", "gc_paused"]


@contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector while a loop builds objects that form no cycles and
    are all kept (a suite's samples, a re-scored run's records): its full collections rescan
    every object kept so far, which made such loops super-linear (loading a 100,000-record
    suite) or a fifth slower (re-scoring 10,000 records). Nested pauses leave it off until the
    outermost one ends."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@contextmanager
def gc_frozen() -> Iterator[None]:
    """Leave every object that exists now out of the cyclic collector's scans until the block
    ends (`gc.freeze`): a run's loaded suites and the rest of the heap are long-lived, and the
    collections that a run's answers trigger would otherwise rescan them all. New objects are
    collected as usual. Does nothing when the collector is off or something else froze objects
    (their freeze is theirs to undo)."""
    if not gc.isenabled() or gc.get_freeze_count():
        yield
        return
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
