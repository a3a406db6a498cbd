"""The wire format between `ChatClient` and its HTTP sidecar process (`_sidecar`).

Each message is a fixed header (``<III``: request id, meta length, body length), then the
meta as JSON, then the body as raw bytes. A request's meta holds method, URL, headers and
timeout; a reply's holds status, reason and headers, or ``failure`` and ``what`` when no
HTTP answer came (a `TransportFailure`). Bodies travel as bytes: a chat request carries its
images as base64 text, which nothing on either side reads again.

This module imports nothing of vabench: the sidecar loads it as a top-level module.
"""

from __future__ import annotations

import asyncio
import os
import struct
from collections import deque
from collections.abc import Callable
from typing import Any

import orjson

__all__ = ["HEADER", "FrameReader", "FrameWriter", "TurnBatch", "pack", "unpack_meta"]

#: request id, meta length, body length (little-endian, unsigned 32-bit each)
HEADER = struct.Struct("<III")


def pack(request_id: int, meta: dict[str, Any], body: bytes | None) -> bytes:
    """One framed message (``body`` None travels as empty; the meta says whether it was None)."""
    encoded = orjson.dumps(meta)
    payload = body or b""
    return b"".join((HEADER.pack(request_id, len(encoded), len(payload)), encoded, payload))


def unpack_meta(raw: bytes) -> dict[str, Any]:
    """The meta of a message, as packed."""
    meta = orjson.loads(raw)
    if type(meta) is not dict:
        raise ValueError(f"a frame's meta is not a JSON object: {raw[:80]!r}")
    return meta


class FrameReader(asyncio.Protocol):
    """Cuts the bytes of a pipe into messages: ``on_frame(request_id, meta_bytes, body)`` for
    each whole one, in order; ``on_end(exc)`` once when the pipe closes (None at a clean end of
    file). Whole messages are sliced out of the buffer as they complete; only the unfinished
    tail is kept between reads."""

    def __init__(self, on_frame: Callable[[int, bytes, bytes], object],
                 on_end: Callable[[BaseException | None], object]) -> None:
        self._on_frame, self._on_end = on_frame, on_end
        self._buffer = bytearray()
        self._ended = False

    @property
    def partial(self) -> bool:
        """Whether part of a message has been read and the rest not yet."""
        return bool(self._buffer)

    def data_received(self, data: bytes) -> None:
        buffer = self._buffer
        buffer += data
        size, start, head = len(buffer), 0, HEADER.size
        while size - start >= head:
            request_id, meta_size, body_size = HEADER.unpack_from(buffer, start)
            meta_end = start + head + meta_size
            end = meta_end + body_size
            if end > size:
                break
            self._on_frame(request_id, bytes(buffer[start + head : meta_end]), bytes(buffer[meta_end:end]))
            start = end
        if start:
            del buffer[:start]

    def eof_received(self) -> bool:
        self._end(None if not self._buffer else EOFError(f"the pipe ended inside a message ({len(self._buffer)} bytes)"))
        return False

    def connection_lost(self, exc: Exception | None) -> None:
        self._end(exc)

    def _end(self, exc: BaseException | None) -> None:
        if not self._ended:
            self._ended = True
            self._on_end(exc)


class FrameWriter:
    """Writes messages to a pipe without blocking the loop. What the pipe cannot take now waits
    as a queue of views and goes out as it drains: asyncio's pipe transport keeps one bytearray
    and moves all of it forward after every partial write, which with a wave of requests and
    their images waiting (megabytes) cost more than the writing."""

    def __init__(self, loop: asyncio.AbstractEventLoop, fd: int) -> None:
        os.set_blocking(fd, False)
        self._loop, self._fd = loop, fd
        self._queued: deque[memoryview] = deque()
        self.closed = False

    def write(self, data: bytes) -> None:
        if self.closed:
            return
        if not self._queued:
            try:
                written = os.write(self._fd, data)
            except BlockingIOError:
                written = 0
            except OSError:
                self.close()  # the reader is gone: its end of the conversation says so
                return
            if written == len(data):
                return
            self._queued.append(memoryview(data)[written:])
            self._loop.add_writer(self._fd, self._drain)
        else:
            self._queued.append(memoryview(data))

    def _drain(self) -> None:
        queued = self._queued
        while queued:
            chunk = queued[0]
            try:
                written = os.write(self._fd, chunk)
            except BlockingIOError:
                return
            except OSError:
                self.close()
                return
            if written < len(chunk):
                queued[0] = chunk[written:]
                return
            queued.popleft()
        self._loop.remove_writer(self._fd)

    def close(self) -> None:
        """Stop writing (what is queued is dropped) and close the descriptor."""
        if self.closed:
            return
        if self._queued:
            self._loop.remove_writer(self._fd)
        self.abandon()

    def abandon(self) -> None:
        """`close`, without the loop (it may have stopped)."""
        if not self.closed:
            self.closed = True
            self._queued.clear()
            os.close(self._fd)


class TurnBatch:
    """Messages queued during one turn of the event loop, handed to a `FrameWriter` together at
    its end: one write and one wake-up of the other side for a burst, not one per message."""

    __slots__ = ("_loop", "_writer", "_queued")

    def __init__(self, loop: asyncio.AbstractEventLoop, writer: FrameWriter) -> None:
        self._loop, self._writer = loop, writer
        self._queued: list[bytes] = []

    def add(self, message: bytes) -> None:
        if not self._queued:
            self._loop.call_soon(self._flush)
        self._queued.append(message)

    def _flush(self) -> None:
        queued, self._queued = self._queued, []
        self._writer.write(b"".join(queued))  # a closed writer drops it: its reader's end says why
