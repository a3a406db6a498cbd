"""The runner's per-sample branch: one invocation's state while answers arrive, and how each
answer (or failed request) becomes a run-log record."""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
from collections.abc import Sequence
from typing import Any

from ..adapter import Adapter, AdapterError, Prediction
from ..protocols import Protocol
from ..runlog import Record, SampleLog
from ..sample import Sample
from ._score import error_record, rescore_record, score_record, scoring_failure

__all__ = ["Session", "jsonable", "to_ask"]


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON types (anything else as its ``str``)."""
    return json.loads(json.dumps(value, default=str))


def to_ask(record: Record | None) -> bool:
    """Whether a resume asks the model for this sample: never answered, or its request failed
    (an answer whose scoring crashed is scored again instead, see `Session.rescore_failures`)."""
    return record is None or (record.status == "error" and not record.scoring_failed)



class Session:
    """One invocation's state while samples are answered."""

    def __init__(self, adapter: Adapter, protocol: Protocol, log: SampleLog, records: dict, bar: Any) -> None:
        self.adapter, self.protocol, self.log, self.records, self.bar = adapter, protocol, log, records, bar
        self.box_sampling = getattr(adapter, "box_sampling", None)
        self.new = 0
        self.failures = 0

    def record(self, sample: Sample, pred: Prediction | BaseException, latency: float) -> Record:
        timing: dict[str, Any] = {"latency_s": round(latency, 6)}
        if isinstance(pred, BaseException):
            extra = {"retryable": pred.retryable} if isinstance(pred, AdapterError) else {}
            msg = str(pred) if isinstance(pred, AdapterError) else f"{type(pred).__name__}: {pred}"
            return error_record(sample, msg, extra=extra, **timing)
        fields = {**timing, "usage": dict(pred.usage) if pred.usage else None, "cached": bool(pred.cached)}
        if pred.request:
            fields["extra"] = {"request": jsonable(dict(pred.request))}
        if pred.answer is None and pred.text is None:
            return error_record(sample, "the adapter returned neither text nor an answer", **fields)
        fmt = None
        if pred.answer is None:
            try:
                fmt = self.adapter.output_format(sample)
            except Exception as exc:  # the answer is here: keep it, score it again on resume
                return scoring_failure(sample, f"scoring failed: the adapter's output_format raised "
                                               f"{type(exc).__name__}: {exc}", raw=pred.text, **fields)
        return score_record(sample, pred, self.protocol, output_format=fmt, box_sampling=self.box_sampling, **fields)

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

    async def finish(self, sample: Sample, pred: Prediction | BaseException, latency: float) -> None:
        if self.adapter.io_bound:  # score off the event loop so other requests go out meanwhile
            rec = await asyncio.to_thread(self.record, sample, pred, latency)
        else:
            rec = self.record(sample, pred, latency)
        self.log.append(rec)
        self.records[rec.key] = rec
        self.new += 1
        if rec.status != "ok":
            self.failures += 1
            self.bar.set_postfix_str(f"failures={self.failures}", refresh=False)
        self.bar.update(1)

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
        for sample, pred in zip(batch, preds, strict=True):
            await self.finish(sample, pred, latency)
