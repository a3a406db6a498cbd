"""`Record`: one line of ``samples.jsonl``, checked for the types readers rely on."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from ..answer import Answer

__all__ = ["Record"]

_FIELDS = ("suite", "id", "task", "status", "reason", "raw", "format", "parsed", "metrics", "counted",
           "group", "subtask", "latency_s", "usage", "cached")


@dataclass(frozen=True)
class Record:
    """One line of ``samples.jsonl``: a sample's answer, how it parsed, and what it scored.

    ``status``: ``ok`` (scored), ``parse_failure`` (the answer could not be read; scored per
    protocol) or ``error``: the request failed (asked again on resume), or, with ``stage:
    "scoring"`` (`scoring_failed`), the answer came back but reading or scoring it crashed (its
    answer kept; scored again on resume and by ``vabench score``, never asked again). ``extra``
    keeps fields this version does not know, so rewriting a log never drops them.
    """

    suite: str
    id: str
    task: str
    status: str
    reason: str = ""
    raw: str | None = None
    format: dict[str, Any] | None = None
    parsed: dict[str, Any] | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    counted: bool = True
    group: str | None = None
    subtask: str | None = None
    latency_s: float | None = None
    usage: dict[str, Any] | None = None
    cached: bool = False
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> tuple[str, str]:
        return (self.suite, self.id)

    @property
    def scoring_failed(self) -> bool:
        """An error of reading or scoring the model's answer, not of asking for it."""
        return self.status == "error" and self.extra.get("stage") == "scoring"

    @property
    def answer(self) -> Answer | None:
        """The parsed answer, or None for an errored sample."""
        return Answer.from_json(self.parsed) if self.parsed is not None else None

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {k: getattr(self, k) for k in _FIELDS}
        out.update(self.extra)
        return out

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Record:
        known = {k: data[k] for k in _FIELDS if k in data}
        missing = [k for k in ("suite", "id", "task", "status") if k not in known]
        if missing:
            raise ValueError(f"record lacks {', '.join(missing)}")
        for key in ("suite", "task", "status"):
            if not isinstance(known[key], str):
                raise ValueError(f"{key} is {known[key]!r}, not a string")
        for key in ("metrics", "parsed", "format"):
            if known.get(key) is not None and not isinstance(known[key], dict):
                raise ValueError(f"{key} is {known[key]!r}, not an object")
        for name, value in (known.get("metrics") or {}).items():
            if value is not None and (not isinstance(value, (int, float)) or isinstance(value, bool)):
                raise ValueError(f"metric {name} is {value!r}, not a number")
        if not isinstance(known.get("counted", True), bool):
            raise ValueError(f"counted is {known['counted']!r}, not true or false")
        for key in ("group", "subtask", "reason"):
            if known.get(key) is not None and not isinstance(known[key], (str, int)):
                raise ValueError(f"{key} is {known[key]!r}, not a string")
        if isinstance(known["id"], (dict, list)):
            raise ValueError(f"id is {known['id']!r}, not a string")
        known["id"] = str(known["id"])
        known["metrics"] = dict(known.get("metrics") or {})
        extra = {k: v for k, v in data.items() if k not in _FIELDS}
        return cls(**known, extra=extra)

    def replace(self, **changes: Any) -> Record:
        data = {k: getattr(self, k) for k in (*_FIELDS, "extra")}
        data.update(changes)
        return Record(**data)
