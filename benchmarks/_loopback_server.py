"""A lean OpenAI-compatible loopback server for the throughput benchmarks (127.0.0.1 only).

It answers ``POST .../chat/completions`` with one fixed completion after ``--delay`` seconds,
and ``GET .../models`` for the client's probe. Built on ``aiohttp.web`` (one event loop, no
thread per connection, request bodies read but not decoded, nothing recorded), so that a
burst of hundreds of requests costs the server little CPU on the cores it shares with the
client being measured: a server that queues behind its own work measures itself, not the
client. The test fixture ``tests/fixtures/fake_openai_server.py`` stays the server for
behaviour (faults, recorded requests); this one only answers.

    python benchmarks/_loopback_server.py --delay 0.2 --reply '{"points": [[500, 500]]}'

prints its API root (``http://127.0.0.1:PORT/v1``) on the first line, then serves until
``--lifetime`` seconds have passed or it is killed.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import time

from aiohttp import web

#: The kernel caps a listen backlog at net.core.somaxconn (4096 on current Linux).
BACKLOG = 4096


def completion(text: str) -> bytes:
    """The JSON body of a chat completion whose message is ``text``."""
    return json.dumps({
        "id": "chatcmpl-bench", "object": "chat.completion", "created": int(time.time()), "model": "bench",
        "choices": [{"index": 0, "message": {"role": "assistant", "content": text}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 100, "completion_tokens": 10, "total_tokens": 110},
    }).encode()


def make_app(reply: str, delay: float) -> web.Application:
    answer = completion(reply)
    models = json.dumps({"object": "list", "data": [{"id": "bench", "object": "model", "owned_by": "bench",
                                                     "root": "/weights/bench"}]}).encode()

    async def chat(request: web.Request) -> web.Response:
        await request.read()  # the whole body, as a model server would take it in
        if delay:
            await asyncio.sleep(delay)
        return web.Response(body=answer, content_type="application/json")

    async def list_models(request: web.Request) -> web.Response:
        return web.Response(body=models, content_type="application/json")

    app = web.Application(client_max_size=64 * 1024 * 1024)
    app.router.add_post("/v1/chat/completions", chat)
    app.router.add_get("/v1/models", list_models)
    return app


async def serve(reply: str, delay: float, lifetime: float) -> None:
    runner = web.AppRunner(make_app(reply, delay), access_log=None)
    await runner.setup()
    sock = socket.create_server(("127.0.0.1", 0), backlog=BACKLOG)
    site = web.SockSite(runner, sock, backlog=BACKLOG)
    await site.start()
    print(f"http://127.0.0.1:{sock.getsockname()[1]}/v1", flush=True)
    try:
        await asyncio.sleep(lifetime)
    finally:
        await runner.cleanup()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delay", type=float, default=0.0, help="seconds before each chat answer")
    ap.add_argument("--reply", default='{"points": [[500, 500]]}', help="the message every completion carries")
    ap.add_argument("--lifetime", type=float, default=600.0, help="seconds until the server stops by itself")
    a = ap.parse_args()
    asyncio.run(serve(a.reply, a.delay, a.lifetime))


if __name__ == "__main__":
    main()
