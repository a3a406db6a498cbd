"""The HTTP sidecar process: its wire format, its pipes, one process across event loops, a
process that dies, the key's way to the server, and when "auto" chooses it.

The reliability properties themselves (retries, Retry-After, breaker, routing, redaction) are
tested through both transports in test_http.py."""

from __future__ import annotations

import asyncio
import os
import signal
import threading
import time

import fake_openai_server
import pytest
from hypothesis import given
from hypothesis import strategies as st
from vabench.adapters.openai_chat import OpenAIAdapter

from vabench._sending import send_slots, slot_limit
from vabench.api import evaluate
from vabench.client import ChatClient, ClientOptions
from vabench.client._frames import HEADER, FrameReader, FrameWriter, pack, unpack_meta
from vabench.client._sidecar import Headers, Sidecar, SidecarTransport

MSG = [{"role": "user", "content": "hello"}]
FAST = ClientOptions.from_args(timeout=2, connect_timeout=1, max_attempts=3, backoff_base=0.01, backoff_cap=0.02,
                               transport="sidecar")

messages = st.lists(st.tuples(
    st.integers(0, 2**32 - 1),
    st.dictionaries(st.text(max_size=8), st.one_of(st.none(), st.integers(-5, 5), st.text(max_size=20)), max_size=4),
    st.one_of(st.none(), st.binary(max_size=300)),
), max_size=12)


@given(messages, st.lists(st.integers(1, 200), min_size=1, max_size=30))
def test_messages_come_out_whole_and_in_order_however_the_pipe_cuts_them(frames, cuts):
    stream = b"".join(pack(i, meta, body) for i, meta, body in frames)
    got, ends = [], []
    reader = FrameReader(lambda i, meta, body: got.append((i, unpack_meta(meta), body)), ends.append)
    pos, k = 0, 0
    while pos < len(stream):
        step = cuts[k % len(cuts)]
        reader.data_received(stream[pos : pos + step])
        pos, k = pos + step, k + 1
    reader.eof_received()
    assert got == [(i, meta, body or b"") for i, meta, body in frames]
    assert ends == [None]


def test_a_pipe_that_ends_inside_a_message_says_so_once():
    ends = []
    reader = FrameReader(lambda *a: None, ends.append)
    reader.data_received(pack(7, {"status": 200}, b"body")[:-2])
    reader.eof_received()
    reader.connection_lost(None)
    assert len(ends) == 1 and isinstance(ends[0], EOFError) and "inside a message" in str(ends[0])


def test_a_meta_that_is_not_an_object_is_refused():
    with pytest.raises(ValueError, match="not a JSON object"):
        unpack_meta(b"[1, 2]")
    assert HEADER.size == 12


def test_the_writer_keeps_order_through_a_full_pipe_and_stops_quietly_when_the_reader_goes():
    r, w = os.pipe()
    chunks = [bytes([k % 251]) * 70_000 for k in range(40)]  # 2.8 MB: many times what a pipe holds
    received = bytearray()

    def read_slowly() -> None:
        with os.fdopen(r, "rb", 0) as fh:
            while True:
                time.sleep(0.001)
                data = fh.read(50_000)
                if not data:
                    return
                received.extend(data)

    async def go() -> None:
        writer = FrameWriter(asyncio.get_running_loop(), w)
        for chunk in chunks:
            writer.write(chunk)
        while writer._queued:  # drained by the loop as the reader takes it
            await asyncio.sleep(0.005)
        writer.close()
        writer.write(b"after close")  # a no-op, not an error

    thread = threading.Thread(target=read_slowly)
    thread.start()
    asyncio.run(go())
    thread.join(10)
    assert bytes(received) == b"".join(chunks)

    r2, w2 = os.pipe()
    os.close(r2)

    async def reader_gone() -> bool:
        writer = FrameWriter(asyncio.get_running_loop(), w2)
        writer.write(b"x" * 10)  # EPIPE: the conversation is over, nothing raises
        return writer.closed

    previous = signal.signal(signal.SIGPIPE, signal.SIG_IGN)  # as in any Python process
    try:
        assert asyncio.run(reader_gone())
    finally:
        signal.signal(signal.SIGPIPE, previous)


def test_reply_headers_are_read_in_any_case():
    h = Headers([["Retry-After", "3"], ["x-a", "1"], ["X-A", "2"]])
    assert h["retry-after"] == "3" and h.get("RETRY-AFTER") == "3"
    assert h["x-a"] == "1" and len(h) == 2 and h.get("missing") is None


def _sidecar_pid(client: ChatClient) -> int:
    assert isinstance(client._transport, SidecarTransport)
    return client._sidecar.current.pid  # type: ignore[union-attr]


def test_one_sidecar_serves_the_probe_loop_and_then_the_run_loop_and_ends_with_the_client():
    with fake_openai_server.FakeOpenAIServer(reply="fine") as srv:
        client = ChatClient(srv.url, options=FAST, cache=False)
        pids = []

        async def probe():
            await client.probe("m")
            pids.append(_sidecar_pid(client))
            await client.release_transport()

        async def ask():
            texts = await asyncio.gather(*(client.complete(MSG, model="m") for _ in range(20)))
            pids.append(_sidecar_pid(client))
            proc = client._sidecar.current  # type: ignore[union-attr]
            await client.aclose()
            return texts, proc

        asyncio.run(probe())
        texts, proc = asyncio.run(ask())
    assert [t for t, _ in texts] == ["fine"] * 20
    assert pids[0] == pids[1]
    assert proc.poll() is not None  # the client's close ended it
    assert srv.probes == 1 and len(srv.requests) == 20


def test_a_sidecar_killed_mid_request_is_replaced_and_the_request_retried():
    with fake_openai_server.FakeOpenAIServer(reply="fine", script=["slow"], slow_s=1.0) as srv:
        client = ChatClient(srv.url, options=FAST, cache=False)

        async def go():
            task = asyncio.ensure_future(client.complete(MSG, model="m"))
            while not srv.requests:  # the first request is at the server, held there
                await asyncio.sleep(0.01)
            first = _sidecar_pid(client)
            os.kill(first, signal.SIGKILL)
            text, _ = await task
            second = _sidecar_pid(client)
            await client.aclose()
            return text, first, second

        text, first, second = asyncio.run(go())
    assert text == "fine"
    assert first != second
    assert client.usage.totals()["retries"] == 1


def _open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def test_loops_that_stop_without_letting_go_share_one_sidecar_when_nothing_was_owed():
    with fake_openai_server.FakeOpenAIServer(reply="fine") as srv:
        client = ChatClient(srv.url, options=FAST, cache=False)
        pids = []
        for _ in range(2):  # warm: the first loop opens the process's own pipes
            asyncio.run(client.complete(MSG, model="m"))  # a loop per step, never released
            pids.append(client._sidecar.current.pid)  # type: ignore[union-attr]
        fds = _open_fds()
        for _ in range(5):
            asyncio.run(client.complete(MSG, model="m"))
            pids.append(client._sidecar.current.pid)  # type: ignore[union-attr]
        leaked = _open_fds() - fds
        asyncio.run(client.aclose())
    assert len(set(pids)) == 1  # one process for all seven loops
    assert leaked <= 0  # each loop's pipe ends were closed by the next
    assert len(srv.requests) == 7


def test_a_loop_that_stopped_with_a_request_in_flight_gets_a_new_sidecar():
    with fake_openai_server.FakeOpenAIServer(reply="fine", script=["slow"], slow_s=1.0) as srv:
        client = ChatClient(srv.url, options=FAST, cache=False)
        loop = asyncio.new_event_loop()
        task = loop.create_task(client.complete(MSG, model="m"))
        while not srv.requests:
            loop.run_until_complete(asyncio.sleep(0.01))
        first = client._sidecar.current  # type: ignore[union-attr]
        task.cancel()
        loop.run_until_complete(asyncio.gather(task, return_exceptions=True))
        loop.close()  # its reply is still owed: nobody could tell where the next one starts

        async def again():
            text, _ = await client.complete(MSG, model="m")
            pid = _sidecar_pid(client)
            await client.aclose()
            return text, pid

        text, pid = asyncio.run(again())
    assert text == "fine" and pid != first.pid
    assert first.poll() is not None  # killed and reaped


def test_the_key_goes_to_the_server_through_the_pipe_never_on_a_command_line():
    secret = "sk-test-never-on-argv-0123456789"
    with fake_openai_server.FakeOpenAIServer(reply="fine") as srv:
        client = ChatClient(srv.url, api_key=secret, options=FAST, cache=False)

        async def go():
            await client.complete(MSG, model="m")
            args = list(client._sidecar.current.args)  # type: ignore[union-attr]
            with open(f"/proc/{client._sidecar.current.pid}/cmdline", "rb") as fh:  # type: ignore[union-attr]
                cmdline = fh.read()
            await client.aclose()
            return args, cmdline

        args, cmdline = asyncio.run(go())
    assert srv.requests[0].headers.get("authorization") == f"Bearer {secret}"
    assert not any(secret in str(a) for a in args)
    assert secret.encode() not in cmdline


@pytest.mark.parametrize("transport,max_in_flight,slots,platform,expected", [
    ("auto", 256, None, "linux", True),
    ("auto", 16, None, "linux", False),  # the endpoint's limit keeps it below SIDECAR_FROM
    ("auto", 256, 4, "linux", False),  # a run at --concurrency 4
    ("auto", 256, 64, "linux", False),
    ("auto", 256, 128, "linux", True),
    ("auto", 100, 512, "linux", False),  # the smaller of the two bounds counts
    ("auto", 256, None, "win32", False),
    ("inline", 256, None, "linux", False),
    ("sidecar", 1, 1, "linux", True),
])
def test_auto_chooses_the_sidecar_by_what_can_be_in_flight(monkeypatch, transport, max_in_flight, slots, platform,
                                                           expected):
    monkeypatch.setattr("vabench.client._http.sys.platform", platform)
    client = ChatClient("http://127.0.0.1:9/v1", cache=False,
                        options=ClientOptions.from_args(transport=transport, max_in_flight=max_in_flight))
    with send_slots(slots):
        assert slot_limit() == slots
        assert client._sends_from_sidecar(max_in_flight) is expected


def test_an_unknown_transport_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="auto, sidecar, inline"):
        ClientOptions.from_args(transport="threads")


@pytest.mark.parametrize("concurrency,sidecar", [(4, False), (128, True)])
def test_a_run_sends_from_the_sidecar_from_128_in_flight(monkeypatch, tmp_path, concurrency, sidecar):
    started = []
    real = Sidecar.process

    def counted(self):
        proc = real(self)
        started.append(proc.pid)
        return proc

    monkeypatch.setattr(Sidecar, "process", counted)
    with fake_openai_server.FakeOpenAIServer(reply='{"points": [[500, 500]]}') as srv:
        adapter = OpenAIAdapter(base_url=srv.url, model="m")
        run = evaluate(adapter, "mini-point", out=tmp_path / "run", concurrency=concurrency, progress=False)
    assert run.status == "complete" and len(run.records) == len(srv.requests) > 0
    # the probe's loop and the run's loop each link to the one process, or there is none
    assert (len(started), len(set(started))) == ((2, 1) if sidecar else (0, 0))
