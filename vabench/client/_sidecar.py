"""`ChatClient`'s requests sent from a second process, so the event loop that reads, scores and
logs the answers is not also the one that speaks HTTP.

With hundreds of requests in flight the run's event loop is busy through every wave of
answers: a third to a half of its time went to aiohttp (connections, request writing,
response parsing), the rest to the run's own work. `Sidecar` starts ``_sidecar_main.py``, a process
holding the aiohttp `Transport`; `SidecarTransport` has the same interface as `Transport`
and hands each request over a pipe, in the frames of `_frames`. The loop's cost per request
falls from that of aiohttp to that of one frame each way, and aiohttp's work runs on the
machine's other core. The client keeps the retries, routing, breaker and cache, so every
reliability property holds as before; a sidecar that dies fails what it had in flight as
broken connections (retried like any), and the next request starts a new one.

The process is started once per client, on its first request, and serves every event loop
the client is used from in turn (the probe's, then the run's): a loop attaches to its pipes
on first use and detaches when the client releases its transport. The pipes carry the
requests' headers, the key among them, and nothing of them touches disk.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import subprocess
import sys
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None  # type: ignore[assignment]

from ._frames import FrameReader, FrameWriter, TurnBatch, pack, unpack_meta
from ._transport import Reply, TransportFailure

__all__ = ["Headers", "Sidecar", "SidecarTransport"]

_MAIN = Path(__file__).with_name("_sidecar_main.py")


class Headers(Mapping[str, str]):
    """A reply's headers: looked up in any case (the first value of a repeated name)."""

    __slots__ = ("_pairs", "_lower")

    def __init__(self, pairs: list[list[str]]) -> None:
        self._pairs = pairs
        self._lower: dict[str, str] = {}
        for name, value in pairs:
            self._lower.setdefault(name.lower(), value)

    def __getitem__(self, name: str) -> str:
        return self._lower[name.lower()]

    def __iter__(self) -> Iterator[str]:
        return iter(self._lower)

    def __len__(self) -> int:
        return len(self._lower)

    def __repr__(self) -> str:
        return f"Headers({self._pairs!r})"


#: Bytes a pipe holds (Linux; 64 KiB by default): a wave of requests, each with its images, is
#: written in a few system calls instead of one per 64 KiB and a wait for the reader between.
PIPE_BYTES = 1 << 20


def _widen(pipe: Any) -> None:
    """Give ``pipe`` `PIPE_BYTES` where the system allows it (Linux), else leave it."""
    setter = getattr(fcntl, "F_SETPIPE_SZ", None) if fcntl is not None else None
    if pipe is None or setter is None:
        return
    for size in (PIPE_BYTES, PIPE_BYTES // 4):  # the unprivileged maximum is usually 1 MiB
        try:
            fcntl.fcntl(pipe.fileno(), setter, size)
            return
        except OSError:
            continue


def _close_pipes(proc: subprocess.Popen[bytes]) -> None:
    for pipe in (proc.stdin, proc.stdout):
        if pipe is not None:
            pipe.close()


class Sidecar:
    """The sidecar process of one client: started on first use, started again if it died or
    was left mid-conversation by an event loop that stopped without detaching."""

    def __init__(self, *, connect_timeout: float, read_timeout: float, max_connections: int, tls: bool) -> None:
        self._config = json.dumps({"connect_timeout": connect_timeout, "read_timeout": read_timeout,
                                   "max_connections": max_connections, "tls": tls})
        self._proc: subprocess.Popen[bytes] | None = None
        self._ids = itertools.count(1)  # unique over the client's life: a late reply never meets a new request
        self.link: _Link | None = None  # the event loop's link to the process, while one is open
        self._retired: list[subprocess.Popen[bytes]] = []

    @property
    def current(self) -> subprocess.Popen[bytes] | None:
        """The process requests go to now (None before the first, or after it was retired)."""
        return self._proc

    def next_id(self) -> int:
        return next(self._ids) & 0xFFFFFFFF

    def process(self) -> subprocess.Popen[bytes]:
        """The running sidecar for a new link, started (again) when there is none or it died.

        A link still open belongs to an event loop that stopped without letting go (a loop per
        step, say, each closed by ``asyncio.run``). Its pipe ends are closed here, without that
        loop; the process is kept if nothing was owed or half-read on them, and replaced if
        something was, since no one could tell where its next reply begins."""
        old, self.link = self.link, None
        if old is not None:
            quiet = old.quiet
            old.abandon()
            if not quiet:
                self.retire()
        proc = self._proc
        if proc is not None and proc.poll() is not None:
            self.retire()
            proc = None
        if proc is None:
            env = {**os.environ, "PYTHONUNBUFFERED": "1"}
            proc = self._proc = subprocess.Popen([sys.executable, str(_MAIN), self._config], stdin=subprocess.PIPE,
                                                 stdout=subprocess.PIPE, env=env)
            for pipe in (proc.stdin, proc.stdout):
                _widen(pipe)
        return proc

    def retire(self) -> None:
        """Stop using the current process: it is killed, and reaped when the client closes."""
        proc, self._proc = self._proc, None
        if proc is not None:
            if proc.poll() is None:
                proc.kill()
            _close_pipes(proc)
            self._retired.append(proc)

    def close(self, timeout: float = 5.0) -> None:
        """Let the process finish and end (blocks; call it off the event loop, after detaching)."""
        proc, self._proc = self._proc, None
        if proc is not None:
            _close_pipes(proc)  # its end of file: the process ends at once
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for old in self._retired:
            old.wait()
        self._retired.clear()


class _Link:
    """One event loop's connection to one sidecar process: its pipes, and the requests it waits
    on. A link whose process ended fails its own requests and no others."""

    def __init__(self, sidecar: Sidecar, proc: subprocess.Popen[bytes]) -> None:
        self.sidecar, self.proc = sidecar, proc
        self.pending: dict[int, asyncio.Future[Reply]] = {}
        self.out: FrameWriter | None = None
        self.inbound: asyncio.ReadTransport | None = None
        self.reader: FrameReader | None = None
        self.replies: Any = None  # the file object of the reply pipe's duplicate
        self.outstanding = 0  # requests written whose reply has not been read
        self.batch: TurnBatch | None = None  # the requests of this turn of the loop, written at its end
        self.ended = False

    @property
    def usable(self) -> bool:
        return not self.ended and self.out is not None and not self.out.closed

    @property
    def quiet(self) -> bool:
        """Nothing owed and nothing half-read: the process can serve another link."""
        return self.outstanding == 0 and not (self.reader is not None and self.reader.partial)

    def on_reply(self, request_id: int, meta: bytes, body: bytes) -> None:
        self.outstanding -= 1
        future = self.pending.get(request_id)
        if future is None or future.done():
            return  # its request was given up meanwhile
        try:
            reply = unpack_meta(meta)
            if "failure" in reply:
                future.set_exception(TransportFailure(reply["failure"], reply["what"]))
            else:
                future.set_result(Reply(reply["status"], reply["reason"], Headers(reply["headers"]), body))
        except (ValueError, KeyError, TypeError) as exc:  # a sidecar of another version, or damage
            future.set_exception(TransportFailure("broken", f"connection failed (an unreadable reply: {exc})"))

    def on_end(self, exc: BaseException | None) -> None:
        """The reply pipe closed: the process ended (or this link was closed). Fail what waits."""
        if self.ended:
            return
        self.ended = True
        code = self.proc.poll()
        why = f"exit code {code}" if code is not None else (f"{type(exc).__name__}: {exc}" if exc else "its output closed")
        self.fail_all(f"connection failed (the HTTP sidecar process stopped: {why})")
        self.close_pipes()
        if self.sidecar.link is self:
            self.sidecar.link = None
        if self.sidecar.current is self.proc:
            self.sidecar.retire()

    def fail_all(self, what: str) -> None:
        for future in self.pending.values():
            if not future.done():
                future.set_exception(TransportFailure("broken", what))

    def close_pipes(self) -> None:
        """Close this link's pipe ends on its (running) loop."""
        if self.out is not None:
            self.out.close()
        if self.inbound is not None:
            self.inbound.close()

    def abandon(self) -> None:
        """Close this link's pipe ends without its loop, which has stopped."""
        self.ended = True
        if self.out is not None:
            self.out.abandon()
        if self.replies is not None:
            self.replies.close()


class SidecarTransport:
    """`vabench.client._transport.Transport`'s interface, served by a `Sidecar`, on one event loop."""

    def __init__(self, sidecar: Sidecar) -> None:
        self._sidecar = sidecar
        self._link: _Link | None = None
        self._attaching: asyncio.Future[_Link] | None = None

    async def request(self, method: str, url: str, *, body: bytes | None = None,
                      headers: dict[str, str] | None = None, timeout: float | None = None) -> Reply:
        """Send and read one request; raises `TransportFailure` when no HTTP answer came."""
        link = self._link
        if link is None or not link.usable:
            link = await self._attach()
        request_id = self._sidecar.next_id()
        future: asyncio.Future[Reply] = asyncio.get_running_loop().create_future()
        link.pending[request_id] = future
        meta = {"method": method, "url": url, "headers": headers, "timeout": timeout, "body": body is not None}
        link.batch.add(pack(request_id, meta, body))  # type: ignore[union-attr]
        link.outstanding += 1
        try:
            return await future
        finally:
            del link.pending[request_id]

    async def _attach(self) -> _Link:
        """Connect this loop to the sidecar's pipes (once, however many requests wait for it)."""
        if self._attaching is not None:
            return await asyncio.shield(self._attaching)
        loop = asyncio.get_running_loop()
        attaching = self._attaching = loop.create_future()
        old, self._link = self._link, None
        if old is not None:  # its process ended or its pipe broke
            old.on_end(None)
        try:
            proc = self._sidecar.process()
            assert proc.stdin is not None and proc.stdout is not None
            link = _Link(self._sidecar, proc)
            # duplicates: closing this loop's ends leaves the process's own pipes open
            link.out = FrameWriter(loop, os.dup(proc.stdin.fileno()))
            link.batch = TurnBatch(loop, link.out)
            link.replies = os.fdopen(os.dup(proc.stdout.fileno()), "rb", 0)
            link.reader = FrameReader(link.on_reply, link.on_end)
            link.inbound, _ = await loop.connect_read_pipe(lambda: link.reader, link.replies)
            self._sidecar.link = link
        except Exception as exc:  # noqa: BLE001 - no process, no pipes: the request fails like a refused connect
            failure = TransportFailure("connect", f"cannot start the HTTP sidecar process ({type(exc).__name__}: {exc})")
            attaching.set_exception(failure)
            attaching.exception()  # retrieved: the waiters get it through the shield
            raise failure from None
        else:
            self._link = link
            attaching.set_result(link)
            return link
        finally:
            self._attaching = None

    async def close(self) -> None:
        """Detach from the sidecar. It keeps running for the next loop unless replies are still
        owed, which no loop would read: then it is stopped."""
        link, self._link = self._link, None
        if link is None:
            return
        link.ended = True  # what follows is this link's close, not the process's end
        link.fail_all("connection failed (the client closed its connections)")
        link.close_pipes()
        sidecar = self._sidecar
        if sidecar.link is link:
            sidecar.link = None
        if sidecar.current is link.proc and link.outstanding:
            sidecar.retire()
