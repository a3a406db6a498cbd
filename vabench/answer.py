"""`Answer`: what a parser (or an in-process regressor) extracts from a model's output."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

__all__ = ["Answer", "STATUSES", "Status"]

Status = Literal["ok", "empty", "malformed", "refused", "error"]
STATUSES: tuple[str, ...] = ("ok", "empty", "malformed", "refused", "error")


def _points(value: Any) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=np.float64)
    return arr.reshape(-1, 2)


#: Below this magnitude ``round(x, 3)`` cannot overflow (it scales by 1e3 on the way).
_ROUNDS_SAFELY = 1e300


def _rounded(arr: np.ndarray) -> list[Any]:
    """``arr`` rounded to 3 decimals as nested lists; values too large to round (and NaN,
    infinities) are kept as they are."""
    # the Euclidean norm is at least every magnitude (NaN with a NaN, infinite with an infinity),
    # and one C call over the values: below the bound no value can overflow (the common case)
    if math.hypot(*arr.ravel().tolist()) < _ROUNDS_SAFELY:
        return arr.round(3).tolist()
    with np.errstate(over="ignore", invalid="ignore"):  # rounding 1e306 overflows
        rounded = arr.round(3)
    return np.where(np.isfinite(rounded), rounded, arr).tolist()


@dataclass(frozen=True, eq=False)
class Answer:
    """Visual aids or a choice, in pixels of the original image, with a parse status.

    ``status`` is ``ok`` when the aid the task needs was found; otherwise ``empty`` (no
    answer at all), ``malformed`` (an answer that could not be read), ``refused`` (the
    model declined) or ``error`` (the request failed), with a short ``reason``.
    """

    status: Status = "ok"
    reason: str = ""
    points: np.ndarray | None = None  # (N, 2)
    box: np.ndarray | None = None  # (4,) x1, y1, x2, y2
    trace: np.ndarray | None = None  # (T, 2), ordered
    choice: str | None = None  # option letter

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"unknown answer status {self.status!r}; known: {', '.join(STATUSES)}")
        object.__setattr__(self, "points", _points(self.points))
        object.__setattr__(self, "trace", _points(self.trace))
        if self.box is not None:
            object.__setattr__(self, "box", np.asarray(self.box, dtype=np.float64).reshape(4))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @classmethod
    def failure(cls, status: Status, reason: str) -> Answer:
        return cls(status=status, reason=reason)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (the ``parsed`` field of a run log line)."""
        out: dict[str, Any] = {"status": self.status}
        if self.reason:
            out["reason"] = self.reason
        if self.points is not None:
            out["points"] = _rounded(self.points)
        if self.box is not None:
            out["box"] = _rounded(self.box)
        if self.trace is not None:
            out["trace"] = _rounded(self.trace)
        if self.choice is not None:
            out["choice"] = self.choice
        return out

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Answer:
        return cls(
            status=data.get("status", "ok"),
            reason=data.get("reason", ""),
            points=data.get("points"),
            box=data.get("box"),
            trace=data.get("trace"),
            choice=data.get("choice"),
        )
