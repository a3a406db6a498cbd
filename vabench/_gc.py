"""Pausing the cyclic garbage collector around loops that build many long-lived, acyclic objects,
and for a whole command line command that works through stored data."""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["gc_frozen", "gc_off_for_command", "gc_paused"]

#: True while `gc_off_for_command` holds the collector off: `gc_frozen` then collects again.
_command_pause = False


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
    collected as usual, also inside `gc_off_for_command` (requests to a server make reference
    cycles: about nine per request, from asyncio and the HTTP client, which would pile up over a
    long run), which it turns back on for the block. Does nothing when someone else turned the
    collector off or froze objects (their choice, or their freeze, is theirs to undo)."""
    if gc.get_freeze_count() or (not gc.isenabled() and not _command_pause):
        yield
        return
    resume = not gc.isenabled()
    if resume:
        gc.enable()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
        if resume:
            gc.disable()


@contextmanager
def gc_off_for_command() -> Iterator[None]:
    """Keep the cyclic collector off for one command of a short-lived ``vabench`` process that
    works through stored data (re-scoring, resuming, reports): what such a command builds is
    kept until it ends and forms almost no cycles (about a thousand objects, from start-up,
    whatever the run's size), so the collector's passes over it are pure cost — a fifth of a
    no-op resume or a re-score of 10,000 samples. The phases that send requests collect again
    (`gc_frozen`). Nothing changes when the collector is already off."""
    global _command_pause
    if not gc.isenabled():
        yield
        return
    gc.disable()
    _command_pause = True
    try:
        yield
    finally:
        _command_pause = False
        gc.enable()
