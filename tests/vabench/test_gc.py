"""`vabench._gc.gc_paused`: the collector is off inside, back on after (an error included), and
a pause inside another leaves it off until the outer one ends."""

from __future__ import annotations

import gc

import pytest

from vabench._gc import gc_paused
from vabench.suites._common import gc_paused as reexported


def test_paused_inside_and_restored_after_an_error():
    assert gc.isenabled()
    with pytest.raises(RuntimeError), gc_paused():
        assert not gc.isenabled()
        raise RuntimeError("boom")
    assert gc.isenabled()


def test_nested_pauses_end_with_the_outer_one():
    with gc_paused():
        with gc_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    assert gc.isenabled()


def test_a_collector_the_caller_turned_off_stays_off():
    gc.disable()
    try:
        with gc_paused():
            pass
        assert not gc.isenabled()
    finally:
        gc.enable()


def test_the_suites_keep_their_import_path():
    assert reexported is gc_paused
