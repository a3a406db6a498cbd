"""The HTTP sidecar process: sends `ChatClient`'s requests with the aiohttp `Transport`.

Started by `vabench.client._sidecar.Sidecar` as ``python _sidecar_main.py CONFIG`` (CONFIG: the
transport's timeouts and connection limit as JSON; never a secret, since a command line is
visible to every user of the machine). Requests arrive on stdin and replies leave on stdout in
the frames of `_frames`; each request is sent as soon as it is read, and its reply (or the
`TransportFailure` that stands for none) is written when it is back, in whatever order they
come. Retries, routing and the cache stay in the client: this process only moves bytes.

It ends when stdin closes (the client is done, or its process is gone), at once: what is
still in flight is abandoned and the system closes the connections. Ctrl-C is the client's to handle, so SIGINT is ignored here. Anything printed
goes to stderr: stdout carries frames only.

The file runs as a script with its own folder first on ``sys.path``, so it imports `_frames`
and `_transport` as top-level modules and nothing else of vabench: the process is ready in
the time it takes to import aiohttp.
"""

from __future__ import annotations

import asyncio
import os
import signal
import sys
from typing import Any

from _frames import FrameReader, FrameWriter, TurnBatch, pack, unpack_meta
from _transport import Transport, TransportFailure

del sys.path[0]  # this file's folder: nothing else is to be imported from it


async def _serve(config: dict[str, Any], requests_fd: int, replies_fd: int) -> None:
    loop = asyncio.get_running_loop()
    transport = Transport(**config)
    replies = TurnBatch(loop, FrameWriter(loop, replies_fd))  # the replies of a turn go in one write
    tasks: set[asyncio.Task[None]] = set()
    ended: asyncio.Future[BaseException | None] = loop.create_future()

    async def answer(request_id: int, meta: dict[str, Any], body: bytes) -> None:
        try:
            reply = await transport.request(meta["method"], meta["url"], body=body if meta.get("body") else None,
                                            headers=meta.get("headers"), timeout=meta.get("timeout"))
            frame = pack(request_id, {"status": reply.status, "reason": reply.reason,
                                      "headers": list(reply.headers.items())}, reply.body)
        except TransportFailure as exc:
            frame = pack(request_id, {"failure": exc.kind, "what": exc.what}, None)
        except Exception as exc:  # noqa: BLE001 - every request gets a reply, never silence
            frame = pack(request_id, {"failure": "broken", "what": f"{type(exc).__name__}: {exc}"}, None)
        replies.add(frame)

    def on_request(request_id: int, meta: bytes, body: bytes) -> None:
        task = loop.create_task(answer(request_id, unpack_meta(meta), body))
        tasks.add(task)
        task.add_done_callback(tasks.discard)

    def on_end(exc: BaseException | None) -> None:
        if not ended.done():
            ended.set_result(exc)

    await loop.connect_read_pipe(lambda: FrameReader(on_request, on_end), os.fdopen(requests_fd, "rb", 0))
    await ended  # the client closed its end, or its process is gone
    # Nobody reads what is still in flight: end now, and let the system close the connections
    # (a graceful close of hundreds of them would keep the client's close waiting ~0.1 s).
    sys.stderr.flush()
    os._exit(0)


def main(argv: list[str]) -> int:
    import json

    config = json.loads(argv[1])
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    replies_fd = os.dup(1)  # the frames' own descriptor; whatever else writes to stdout lands on stderr
    os.dup2(2, 1)
    asyncio.run(_serve(config, 0, replies_fd))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
