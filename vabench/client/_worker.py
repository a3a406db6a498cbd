"""`Worker`: one thread that runs the client's blocking calls for the event loop, in batches.

Building a request (reading and base64-encoding images), hashing it for the cache key and the
SQLite lookup must stay off the event loop. ``run_in_executor`` does that one call at a time:
each call wakes the loop once to deliver its result, and the default pool's threads contend
with the loop (and each other) for the GIL. At hundreds of requests in flight the answers of a
whole wave free their slots at once; this worker takes every call queued meanwhile, runs them
one after another and hands the results back a batch at a time (one wake-up of the loop per
batch). Cache writes go through a second worker (`Writer`), so a write never delays a request.
"""

from __future__ import annotations

import asyncio
import logging
import queue
import threading
from collections.abc import Callable, Sequence
from typing import Any

from .._queues import take_all

__all__ = ["Worker", "Writer"]

log = logging.getLogger("vabench.client")

#: Results handed back per wake-up of the loop, at most: the first requests of a wave go out
#: while the rest of it is still being prepared.
BATCH = 16


class _QueueThread:
    """One daemon thread serving a queue: started on first use (and again after `close`);
    `close` queues the stop marker ``None``, lets the thread finish what is queued, and joins it.
    Subclasses define ``_serve``."""

    def __init__(self, name: str) -> None:
        self.name = name
        self._queue: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    def _start(self) -> None:
        thread = self._thread
        if thread is not None and thread.is_alive():  # running: no lock needed to see it
            return
        with self._lock:
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._serve, name=self.name, daemon=True)
                self._thread.start()

    def _serve(self) -> None:
        raise NotImplementedError

    def close(self) -> None:
        """Finish what is queued and stop the thread (it starts again on the next use)."""
        with self._lock:
            thread, self._thread = self._thread, None
        if thread is not None and thread.is_alive():
            self._queue.put(None)
            thread.join()


class Worker(_QueueThread):
    """Runs ``fn(*args)`` calls on one daemon thread in arrival order; `submit` returns an
    asyncio future of the result (or of the exception the call raised)."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> asyncio.Future[Any]:
        """Queue one call from inside a running event loop; await the returned future."""
        loop = asyncio.get_running_loop()
        future = loop.create_future()
        self._start()
        self._queue.put((loop, future, fn, args))
        return future

    def _serve(self) -> None:
        while True:
            item = self._queue.get()
            done: list[tuple[Any, asyncio.Future[Any], Any, BaseException | None]] = []
            while item is not None:
                loop, future, fn, args = item
                try:
                    done.append((loop, future, fn(*args), None))
                except BaseException as exc:  # noqa: BLE001 - handed to the awaiting coroutine
                    done.append((loop, future, None, exc))
                if len(done) >= BATCH:
                    _deliver(done)
                    done = []
                try:
                    item = self._queue.get_nowait()
                except queue.Empty:
                    break
            _deliver(done)
            if item is None:
                return


def _deliver(done: Sequence[tuple[Any, asyncio.Future[Any], Any, BaseException | None]]) -> None:
    """Settle the futures of ``done``: one ``call_soon_threadsafe`` per event loop."""
    by_loop: dict[Any, list[tuple[asyncio.Future[Any], Any, BaseException | None]]] = {}
    for loop, future, result, exc in done:
        by_loop.setdefault(loop, []).append((future, result, exc))
    for loop, batch in by_loop.items():
        try:
            loop.call_soon_threadsafe(_settle, batch)
        except RuntimeError:  # the loop was closed meanwhile: nobody is waiting any more
            pass


def _settle(batch: Sequence[tuple[asyncio.Future[Any], Any, BaseException | None]]) -> None:
    for future, result, exc in batch:
        if future.cancelled():
            continue
        if exc is not None:
            future.set_exception(exc)
        else:
            future.set_result(result)


class Writer(_QueueThread):
    """Hands items to ``write_many(items)`` on one daemon thread, in order, without waking the
    event loop: everything queued while the last batch was written goes in the next one."""

    def __init__(self, write_many: Callable[[list[Any]], object], name: str) -> None:
        super().__init__(name)
        self._write_many = write_many

    def put(self, item: Any) -> None:
        self._start()
        self._queue.put(item)

    def _serve(self) -> None:
        while True:
            batch = take_all(self._queue)
            stop = any(item is None for item in batch)
            items = [item for item in batch if item is not None]
            if items:
                try:
                    self._write_many(items)
                except Exception as exc:  # noqa: BLE001 - a write that fails loses cache entries, never the run
                    log.warning("%s: %d entries not written (%s: %s)", self.name, len(items), type(exc).__name__, exc)
            if stop:
                return
