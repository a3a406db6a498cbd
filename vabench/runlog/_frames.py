"""Per-sample tables: a run's records as a pandas DataFrame, one row per sample."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..scoring import TRACE_METRICS
from ._record import Record

__all__ = ["SAMPLE_COLUMNS", "samples_frame"]

#: The leading columns of `samples_frame`, before one column per metric.
SAMPLE_COLUMNS = ("suite", "id", "task", "status", "stage", "reason", "group", "subtask", "counted",
                  "latency_s", "cached")
_METRIC_ORDER = ("accuracy", "hits", "n_points", *TRACE_METRICS)


def _stage(rec: Record) -> str | None:
    """Where an errored sample failed: ``request`` (asked again on resume) or ``scoring``."""
    if rec.status != "error":
        return None
    return "scoring" if rec.scoring_failed else "request"


def _metric_names(records: tuple[Record, ...]) -> list[str]:
    found = {name for r in records for name in r.metrics}
    known = [m for m in _METRIC_ORDER if m in found]
    return known + sorted(found - set(known))


def samples_frame(run: Any, *, raw: bool = False, columns: Mapping[str, Any] | None = None) -> Any:
    """One row per sample of ``run`` (a pandas DataFrame): suite, id, task, status, ``stage``
    (``request`` or ``scoring`` for an error), reason, group, subtask, counted, latency_s,
    cached, then one float column per metric as the run log records it (``accuracy`` in percent,
    0–100; NaN where a sample has none), and the model's ``raw`` answer when ``raw``.
    ``columns`` are constant columns put first (`load_runs` adds the run's folder and label)."""
    import pandas as pd

    names = _metric_names(run.records)
    head = dict(columns or {})
    reserved = {*head, *SAMPLE_COLUMNS, "raw"}
    metric_cols = {m: f"metric:{m}" if m in reserved else m for m in names}  # a metric never hides a column
    rows = []
    for r in run.records:
        row: dict[str, Any] = {**head, "suite": r.suite, "id": r.id, "task": r.task, "status": r.status,
                               "stage": _stage(r), "reason": r.reason, "group": r.group, "subtask": r.subtask,
                               "counted": r.counted, "latency_s": r.latency_s, "cached": r.cached}
        row.update({col: r.metrics.get(m) for m, col in metric_cols.items()})
        if raw:
            row["raw"] = r.raw
        rows.append(row)
    cols = [*head, *SAMPLE_COLUMNS, *metric_cols.values(), *(["raw"] if raw else [])]
    frame = pd.DataFrame(rows, columns=cols)
    floats = {c: "float64" for c in (*metric_cols.values(), "latency_s")}
    return frame.astype({**floats, "counted": "bool", "cached": "bool"})
