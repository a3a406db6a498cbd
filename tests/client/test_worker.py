"""The client's background threads: the worker that prepares requests off the event loop and
hands results back in batches, and the cache writer that stores entries in one transaction."""

from __future__ import annotations

import asyncio
import threading

import fake_openai_server
import pytest

from vabench.client import ChatClient, ResponseCache
from vabench.client._worker import BATCH, Worker, Writer


def test_calls_run_off_the_loop_in_order_and_raise_what_they_raise():
    worker = Worker("test-worker")
    ran: list[int] = []

    def call(i: int) -> tuple[int, int]:
        if i == 3:
            raise ValueError("bad image")
        ran.append(i)
        return i * 10, threading.get_ident()

    async def go():
        futures = [worker.submit(call, i) for i in range(6)]
        return await asyncio.gather(*futures, return_exceptions=True), threading.get_ident()

    try:
        results, loop_thread = asyncio.run(go())
    finally:
        worker.close()
    assert ran == [0, 1, 2, 4, 5]
    assert isinstance(results[3], ValueError) and str(results[3]) == "bad image"
    values = [r for i, r in enumerate(results) if i != 3]
    assert [v for v, _ in values] == [0, 10, 20, 40, 50]
    assert all(t != loop_thread for _, t in values)


def test_calls_queued_meanwhile_come_back_in_batches(monkeypatch):
    """A wave of calls costs the loop one wake-up per `BATCH` results, not one per call."""
    worker = Worker("test-worker")
    gate = threading.Event()
    wakeups = 0

    async def go():
        nonlocal wakeups
        loop = asyncio.get_running_loop()
        real = loop.call_soon_threadsafe

        def counting(*args):
            nonlocal wakeups
            wakeups += 1
            return real(*args)

        monkeypatch.setattr(loop, "call_soon_threadsafe", counting)
        first = worker.submit(gate.wait, 10)  # holds the thread while the rest are queued
        rest = [worker.submit(int, i) for i in range(2 * BATCH)]
        gate.set()
        return await first, await asyncio.gather(*rest)

    try:
        first, rest = asyncio.run(go())
    finally:
        worker.close()
    assert first is True and rest == list(range(2 * BATCH))
    assert wakeups <= 4  # 1 + 2 * BATCH results; one per call would be 33


def test_a_cancelled_wait_leaves_the_other_results_alone():
    worker = Worker("test-worker")
    gate = threading.Event()

    async def go():
        blocked = worker.submit(gate.wait, 10)
        later = worker.submit(int, 7)
        blocked.cancel()
        gate.set()
        return await later

    try:
        assert asyncio.run(go()) == 7
    finally:
        worker.close()


def test_the_writer_stores_what_was_queued_meanwhile_in_one_call(tmp_path):
    calls: list[list[int]] = []
    gate = threading.Event()

    def write_many(items):
        gate.wait(10)
        calls.append(list(items))

    writer = Writer(write_many, "test-writer")
    for i in range(5):
        writer.put(i)
    gate.set()
    writer.close()
    assert [i for batch in calls for i in batch] == [0, 1, 2, 3, 4]
    assert len(calls) <= 2  # the first item alone at most, then the rest together


def test_a_failing_write_is_logged_not_raised(caplog):
    def broken(items):
        raise OSError("disk full")

    writer = Writer(broken, "test-writer")
    writer.put(1)
    writer.close()
    assert "test-writer: 1 entries not written (OSError: disk full)" in caplog.text


def test_put_many_writes_the_answers_and_skips_empty_ones(tmp_path):
    cache = ResponseCache(tmp_path / "r.sqlite")
    written = cache.put_many([("a", {"text": "one"}), ("b", {"text": "  "}), ("c", {"text": "three"})])
    assert written == 2 and len(cache) == 2
    assert cache.get("a") == {"text": "one"} and cache.get("b") is None and cache.get("c") == {"text": "three"}
    assert cache.put("d", {"text": ""}) is False and cache.put("d", {"text": "four"}) is True
    cache.close()


def test_an_answer_still_queued_for_the_writer_is_a_hit(tmp_path, monkeypatch):
    """Asking again at once gets the cached answer even before the writer thread stored it."""
    cache = ResponseCache(tmp_path / "r.sqlite")
    gate = threading.Event()
    real = cache.put_many

    def slow(entries):
        gate.wait(10)
        return real(entries)

    monkeypatch.setattr(cache, "put_many", slow)
    msg = [{"role": "user", "content": "hi"}]
    with fake_openai_server.FakeOpenAIServer(reply=lambda b: "answer") as srv:
        client = ChatClient(srv.url, cache=cache, namespace="t")

        async def go():
            first = await client.complete(msg, model="m")
            second = await client.complete(msg, model="m")
            gate.set()
            await client.aclose()
            return first, second

        first, second = asyncio.run(go())
    assert not first[1].cached and second[1].cached and second[0] == "answer"
    assert len(srv.requests) == 1
    assert len(ResponseCache(tmp_path / "r.sqlite")) == 1  # and it reached the file on close


@pytest.mark.parametrize("cache_on", [True, False])
def test_building_the_messages_runs_off_the_loop(tmp_path, cache_on):
    threads: list[int] = []

    def build():
        threads.append(threading.get_ident())
        return [{"role": "user", "content": "hi"}]

    with fake_openai_server.FakeOpenAIServer(reply=lambda b: "ok") as srv:
        client = ChatClient(srv.url, cache=ResponseCache(tmp_path / "r.sqlite") if cache_on else False)

        async def go():
            text, _ = await client.complete(build, model="m")
            loop_thread = threading.get_ident()
            await client.aclose()
            return text, loop_thread

        text, loop_thread = asyncio.run(go())
    assert text == "ok" and threads and loop_thread not in threads


def test_the_entries_of_one_turn_of_the_loop_go_to_the_writer_as_one_item(tmp_path, monkeypatch):
    """A burst of answers wakes the writer thread once, not once per answer; what is still held
    when the client closes is written too."""
    items: list[list[str]] = []
    real = Writer.put
    monkeypatch.setattr(Writer, "put", lambda self, item: (items.append([k for k, _ in item]), real(self, item)))
    client = ChatClient("http://127.0.0.1:9/v1", cache=ResponseCache(tmp_path / "r.sqlite"))

    async def go():
        for key in ("a", "b", "c"):
            client._store(key, {"text": key})
        assert items == [] and client._unwritten.keys() == {"a", "b", "c"}  # held, and still hits
        await asyncio.sleep(0)  # the end of the turn
        client._store("d", {"text": "d"})
        await client.aclose()  # before the turn ends: handed over by the close

    asyncio.run(go())
    assert items == [["a", "b", "c"], ["d"]]
    cache = ResponseCache(tmp_path / "r.sqlite")
    assert [cache.get(k) for k in "abcd"] == [{"text": k} for k in "abcd"]
    cache.close()


def test_entries_held_when_their_loop_stopped_go_to_the_writer_from_the_next_loop(tmp_path, monkeypatch):
    """A loop stopped in the middle of its turn (Ctrl-C) never runs the hand-off it was given:
    the next entry stored on another loop takes the held ones with it."""
    items: list[list[str]] = []
    real = Writer.put
    monkeypatch.setattr(Writer, "put", lambda self, item: (items.append([k for k, _ in item]), real(self, item)))
    client = ChatClient("http://127.0.0.1:9/v1", cache=ResponseCache(tmp_path / "r.sqlite"))

    async def store(key, interrupt=False):
        client._store(key, {"text": key})
        if interrupt:
            raise KeyboardInterrupt

    first = asyncio.new_event_loop()
    with pytest.raises(KeyboardInterrupt):
        first.run_until_complete(store("a", interrupt=True))
    first.close()
    assert items == [], "the first loop's hand-off never ran"

    async def then():
        await store("b")
        await asyncio.sleep(0)
        assert items == [["a", "b"]]
        await client.aclose()

    asyncio.run(then())
    cache = ResponseCache(tmp_path / "r.sqlite")
    assert cache.get("a") == {"text": "a"} and cache.get("b") == {"text": "b"}
    cache.close()
