"""The run's bound on requests at a server, for adapters that prepare their next requests
while others are in flight ("prepare now, send later").

An adapter whose ``prepares_ahead`` is True is given up to twice ``--concurrency`` samples at
once; it builds each request (images read and encoded, cache looked up) as soon as it gets
the sample, and holds `send_slot` only from the moment the request leaves until its answer is
read. The requests at the server never exceed ``--concurrency``, and a slot that frees sends
a request that is already built instead of starting to build one.

The runner hands out the second ``--concurrency`` samples once every slot is first held (its
``on_full`` of `send_slots`), or once a worker of the first half is back: before that, building
them would only slow down the building and sending of the first requests, which take the slots.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from typing import Any

__all__ = ["send_slot", "send_slots", "slot_limit"]

_SLOTS: ContextVar[_Slots | None] = ContextVar("vabench_send_slots", default=None)


class _Slots:
    """The run's send slots: a semaphore, and what to call (once) when every slot is first held."""

    __slots__ = ("_free", "_on_full", "limit")

    def __init__(self, limit: int, on_full: Callable[[], object] | None) -> None:
        import asyncio

        self.limit = limit
        self._free = asyncio.Semaphore(limit)
        self._on_full = on_full

    async def acquire(self) -> None:
        await self._free.acquire()
        if self._on_full is not None and self._free.locked():
            on_full, self._on_full = self._on_full, None
            on_full()

    def release(self) -> None:
        self._free.release()


class _SendSlot:
    """`send_slot`'s context manager: a plain class, as it is entered once per request (a
    generator-based one costs a generator, its frames and a wrapper object each time)."""

    __slots__ = ("_slots",)

    def __init__(self) -> None:
        self._slots = _SLOTS.get()

    async def __aenter__(self) -> None:
        if self._slots is not None:
            await self._slots.acquire()

    async def __aexit__(self, *exc: Any) -> None:
        if self._slots is not None:
            self._slots.release()


def send_slot() -> _SendSlot:
    """Hold one of the run's send slots while a request is at the server (``async with``; no
    bound outside a run, or in a run that gives its adapter no more samples than
    ``--concurrency``)."""
    return _SendSlot()


def slot_limit() -> int | None:
    """How many requests the run lets its adapter have at a server at once, here (None: no bound,
    or outside a run). The client reads it to choose how it sends (see `ClientOptions.transport`)."""
    slots = _SLOTS.get()
    return slots.limit if slots is not None else None


@contextlib.contextmanager
def send_slots(limit: int | None, on_full: Callable[[], object] | None = None) -> Iterator[None]:
    """Within the block, tasks created here (and the code they run) share ``limit`` send slots;
    None: no bound. ``on_full`` is called once, the first time every slot is held. Used by the
    runner around the tasks that answer samples."""
    token = _SLOTS.set(_Slots(limit, on_full) if limit is not None else None)
    try:
        yield
    finally:
        _SLOTS.reset(token)
