"""The runner's per-sample branch: one invocation's state while answers arrive, and how each
answer (or failed request) becomes a run-log record.

For an I/O-bound adapter (a model behind HTTP) the answers are read, scored and logged by one
scorer thread, so the event loop only sends and receives: a slot that frees sends its next
request at once instead of after the answer is scored, and no answer costs the loop a
hand-off to a thread pool. Other adapters score on the loop, as their answers come from the
loop's own CPU time anyway: an answer that took `QUICK_S` or longer is scored and logged at
once; quicker ones (a replay, a baseline, a cached answer) are scored and logged together, up to
`BATCH` at a time and always before the event loop next waits on anything, so a fast model's
run pays one write and one pass through the bookkeeping per batch rather than per answer.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import queue
import threading
import time
from collections.abc import Sequence
from typing import Any

from .._queues import take_all
from ..adapter import Adapter, AdapterError, Prediction
from ..protocols import Protocol
from ..runlog import Record, SampleLog
from ..sample import Sample
from ._score import error_record, rescore_record, score_record, scoring_failure

__all__ = ["Session", "jsonable", "to_ask"]


_SCALARS = frozenset({str, int, float, bool, type(None)})


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types (anything else as its ``str``)."""
    if type(value) is dict and all(type(k) is str and type(v) in _SCALARS for k, v in value.items()):
        return dict(value)  # already plain (an adapter's request summary, per answer): no round trip
    return json.loads(json.dumps(value, default=str))


def to_ask(record: Record | None) -> bool:
    """Whether a resume asks the model for this sample: never answered, or its request failed
    (an answer whose scoring crashed is scored again instead, see `Session.rescore_failures`)."""
    return record is None or (record.status == "error" and not record.scoring_failed)



#: Queued to the scorer thread: fsync the log now / no more answers will come.
_SYNC, _STOP = object(), object()

#: An answer computed on the event loop that took at least this long (seconds) is logged at once.
QUICK_S = 0.002
#: Quicker answers wait for at most this many others before they are logged together.
BATCH = 32


class Session:
    """One invocation's state while samples are answered.

    `finish` hands an answer to the scorer thread (I/O-bound adapters) or scores it inline;
    either way each answer becomes one logged record, in the order answers arrive. `close`
    waits for every handed-over answer to be logged, then re-raises what stopped the scorer
    (e.g. a full disk), so nothing answered is silently dropped.
    """

    def __init__(self, adapter: Adapter, protocol: Protocol, log: SampleLog, records: dict, bar: Any) -> None:
        self.adapter, self.protocol, self.log, self.records, self.bar = adapter, protocol, log, records, bar
        self.box_sampling = getattr(adapter, "box_sampling", None)
        self.new = 0
        self.failures = 0
        self.error: BaseException | None = None  # what stopped the scorer thread
        self._queue: queue.SimpleQueue[Any] | None = queue.SimpleQueue() if adapter.io_bound else None
        self._thread: threading.Thread | None = None  # started with the first answer
        self._pending: list[tuple[Sample, Prediction | BaseException, float]] = []  # quick answers not yet logged

    def record(self, sample: Sample, pred: Prediction | BaseException, latency: float) -> Record:
        latency_s = round(latency, 6)
        if isinstance(pred, BaseException):
            extra = {"retryable": pred.retryable} if isinstance(pred, AdapterError) else {}
            msg = str(pred) if isinstance(pred, AdapterError) else f"{type(pred).__name__}: {pred}"
            return error_record(sample, msg, extra=extra, latency_s=latency_s)
        usage = dict(pred.usage) if pred.usage else None
        extra = {"request": jsonable(dict(pred.request))} if pred.request else None
        if pred.answer is None:
            if pred.text is None:
                return error_record(sample, "the adapter returned neither text nor an answer", latency_s=latency_s,
                                    usage=usage, cached=bool(pred.cached), extra=extra or {})
            try:
                fmt = self.adapter.output_format(sample)
            except Exception as exc:  # the answer is here: keep it, score it again on resume
                return scoring_failure(sample, f"scoring failed: the adapter's output_format raised "
                                               f"{type(exc).__name__}: {exc}", raw=pred.text, latency_s=latency_s,
                                       usage=usage, cached=bool(pred.cached), extra=extra)
        else:
            fmt = None
        return score_record(sample, pred, self.protocol, output_format=fmt, box_sampling=self.box_sampling,
                            latency_s=latency_s, usage=usage, cached=bool(pred.cached), extra=extra)

    def rescore_failures(self, samples: Sequence[Sample]) -> None:
        """Score again, from the stored answer, each of ``samples`` whose reading or scoring crashed
        last time (the cause may be fixed since); the model is not asked again."""
        for sample in samples:
            rec = self.records.get(sample.key)
            if rec is None or not rec.scoring_failed:
                continue
            fmt = None
            if rec.format is None and rec.parsed is None:
                with contextlib.suppress(Exception):  # still failing: the record stays a scoring failure
                    fmt = self.adapter.output_format(sample)
            new = rescore_record(rec, sample, self.protocol, self.box_sampling, fmt, strict=False)
            if new is rec or (new.scoring_failed and new.reason == rec.reason):
                continue  # failing as before: the log keeps the line it has
            self.log.append(new)
            self.records[new.key] = new
            self.new += 1

    def finish(self, sample: Sample, pred: Prediction | BaseException, latency: float) -> None:
        """Turn one answer into a logged record: queued to the scorer thread when there is one;
        otherwise scored and logged now if it took `QUICK_S` or longer, else with the quick
        answers around it (see the module's docstring). Raises what stopped the logging of an
        earlier answer (e.g. a full disk), so the run stops asking."""
        self._hand_over([(sample, pred, latency)], latency)

    def _hand_over(self, items: list[tuple[Sample, Prediction | BaseException, float]], latency: float) -> None:
        """`finish` for the answers of one request (several for a `predict_batch`), which took ``latency``."""
        if self.error is not None:
            raise self.error
        if self._queue is not None:
            if self._thread is None:
                self._thread = threading.Thread(target=self._score_queued, name="vabench-scorer", daemon=True)
                self._thread.start()
            for item in items:
                self._queue.put(item)
            return
        waiting = bool(self._pending)
        self._pending.extend(items)
        if latency < QUICK_S and len(self._pending) < BATCH:
            if waiting:
                return
            try:  # logged as soon as the loop is back in control, before it waits on anything
                asyncio.get_running_loop().call_soon(self._log_pending)
                return
            except RuntimeError:  # called outside a running event loop: log it now
                pass
        self._log_pending()
        if self.error is not None:
            raise self.error

    def sync(self) -> None:
        """fsync the log, from the thread that writes it."""
        if self._thread is not None:
            self._queue.put(_SYNC)  # type: ignore[union-attr]
        else:
            self._log_pending()
            self.log.sync()

    async def drain(self) -> None:
        """Wait, without blocking the event loop, until every answer handed over is logged;
        raises what stopped the logging."""
        if self._thread is not None and self._thread.is_alive():
            self._queue.put(_STOP)  # type: ignore[union-attr]
            await asyncio.to_thread(self._thread.join)
        self._log_pending()
        if self.error is not None:
            raise self.error

    def close(self) -> None:
        """Log every answer handed over and stop the scorer thread (a no-op once drained); raises
        what stopped the logging."""
        if self._thread is not None and self._thread.is_alive():
            self._queue.put(_STOP)  # type: ignore[union-attr]
            self._thread.join()
        self._log_pending()
        if self.error is not None:
            raise self.error

    def _log_pending(self) -> None:
        """Score and log, in one write, the quick answers that wait (on the event loop's thread)."""
        if self._pending:
            items, self._pending = self._pending, []
            self._log_answers(items)

    def _log_answers(self, items: Sequence[tuple[Sample, Prediction | BaseException, float]]) -> None:
        """Score ``items`` and log them in one write. The first failure is kept in `error`, to be
        re-raised on the loop: what was scored before it is still logged, the answers after it
        are dropped (a resume asks for them again), and so is every answer once `error` is set."""
        if self.error is not None:
            return
        done: list[Record] = []
        try:
            for item in items:
                try:
                    done.append(self.record(*item))
                except BaseException as exc:  # noqa: BLE001 - re-raised by finish/drain/close
                    self.error = exc
                    break
            self._keep_all(done)
        except BaseException as exc:  # noqa: BLE001 - the log failed: re-raised as above
            self.error = exc

    def _score_queued(self) -> None:
        """The scorer thread: takes every answer queued so far, scores them, and logs them in one
        write (one system call, and one wait for the interpreter lock after it, per batch instead
        of per answer; each batch is flushed before the next is taken)."""
        assert self._queue is not None
        while True:
            batch = take_all(self._queue)
            answers: list[Any] = []
            for item in batch:
                if item is _STOP:
                    break
                if item is _SYNC:
                    self._log_answers(answers)
                    answers = []
                    if self.error is None:
                        try:
                            self.log.sync()
                        except BaseException as exc:  # noqa: BLE001 - re-raised on the loop
                            self.error = exc
                else:
                    answers.append(item)
            self._log_answers(answers)
            if any(item is _STOP for item in batch):
                return

    def _keep_all(self, recs: list[Record]) -> None:
        """Log ``recs`` (one write), then count them as answered."""
        if not recs:
            return
        self.log.append_all(recs)
        records, failures = self.records, self.failures
        for rec in recs:
            records[rec.suite, rec.id] = rec.summary_only()
            if rec.status != "ok":
                failures += 1
        self.new += len(recs)
        if failures != self.failures:
            self.failures = failures
            self.bar.set_postfix_str(f"failures={failures}", refresh=False)
        self.bar.update(len(recs))

    async def answer(self, batch: list[Sample]) -> None:
        t0 = time.perf_counter()
        preds: list[Any]
        if len(batch) == 1:
            try:
                preds = [await self.adapter.predict(batch[0])]
            except Exception as exc:
                preds = [exc]
        else:
            try:
                preds = list(await self.adapter.predict_batch(batch))
            except Exception as exc:
                preds = [exc] * len(batch)
            if len(preds) != len(batch):
                preds = [AdapterError(f"predict_batch returned {len(preds)} answers for {len(batch)} samples")] * len(batch)
        latency = time.perf_counter() - t0
        if len(preds) == 1:
            self._hand_over([(batch[0], preds[0], latency)], latency)
        else:
            self._hand_over([(sample, pred, latency) for sample, pred in zip(batch, preds, strict=True)], latency)
