"""What every syntax shares: think stripping, the ``<Answer>`` section, refusals, found aids,
choosing the final aid and decoding it to original-image pixels."""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from ..answer import Answer
from ..conventions import Convention
from ._scan import Group

__all__ = [
    "Aid",
    "answer_section",
    "bare_aid",
    "box_aid",
    "merge_single_points",
    "points_aid",
    "refusal",
    "resolve",
    "strip_think",
]

_THINK = re.compile(r"<(/?)think\s*>", re.IGNORECASE)
_ANSWER = re.compile(r"<(/?)answer\s*>", re.IGNORECASE)
_REFUSAL = re.compile(
    r"\b(?:I\s+(?:cannot|can\s*not|can['\u2019]?t|am\s+(?:unable|not\s+able)|won['\u2019]?t|will\s+not|do\s+not\s+see|don['\u2019]?t\s+see)"
    r"|I['\u2019]m\s+(?:unable|not\s+able|sorry)|I\s+am\s+sorry|I\s+apologi[sz]e"
    r"|unable\s+to\s+(?:determine|identify|locate|find|provide|see|answer|help)"
    r"|as\s+an\s+AI|not\s+possible\s+to\s+(?:determine|tell|identify))",
    re.IGNORECASE,
)


@dataclass(frozen=True)
class Aid:
    """One box or point list found in the text, with raw pairs as written (a box: two corners).

    ``problem`` says why it cannot be read; ``bound`` marks an aid tied to a ``<ref>`` or
    ``<pred>`` (an object or relation in FSD's reasoning rather than an answer).
    """

    kind: str  # "box" | "points"
    start: int
    end: int
    pairs: tuple[tuple[float, float], ...] = ()
    problem: str = ""
    bound: bool = False


def strip_think(text: str) -> str:
    """The text after the last ``</think>``, without any unfinished ``<think>`` block."""
    last_close = -1
    for m in _THINK.finditer(text):
        if m.group(1):
            last_close = m.end()
    if last_close >= 0:
        text = text[last_close:]
    m = _THINK.search(text)  # an opening tag left now has no closing tag after it
    return text[: m.start()] if m else text


def answer_section(text: str) -> str | None:
    """The contents of the last ``<Answer>`` section (to the end if unclosed), or None."""
    last_open: re.Match[str] | None = None
    close: re.Match[str] | None = None
    for m in _ANSWER.finditer(text):
        if not m.group(1):
            last_open, close = m, None
        elif last_open is not None and close is None:
            close = m
    if last_open is None:
        return None
    return text[last_open.end() : close.start() if close else len(text)]


def refusal(text: str) -> str | None:
    """A short quote of the refusal in ``text`` ("I cannot ..."), or None."""
    m = _REFUSAL.search(text)
    if not m:
        return None
    quote = " ".join(text[m.start() : m.start() + 60].split())
    return quote[:40]


def _pairs(flat: list[float]) -> tuple[tuple[float, float], ...]:
    return tuple((flat[i], flat[i + 1]) for i in range(0, len(flat) - 1, 2))


def points_aid(group: Group, start: int, end: int) -> Aid:
    """A point list from a group that is known to hold points (a tag or a JSON key says so)."""
    if group.problem:
        return Aid("points", start, end, problem=group.problem)
    sizes = set(map(len, group.leaves))
    if sizes == {2}:  # the common [[x, y], ...]: the leaves are the pairs
        return Aid("points", start, end, cast("tuple[tuple[float, float], ...]", group.leaves))
    flat = [v for leaf in group.leaves for v in leaf]
    if sizes <= {0, 2} or (len(group.leaves) == 1 and len(flat) % 2 == 0):
        return Aid("points", start, end, _pairs(flat))
    if len(group.leaves) == 1:
        return Aid("points", start, end, problem=f"odd number count ({len(flat)}) in a point list")
    shown = ", ".join(str(n) for n in sorted(sizes))
    return Aid("points", start, end, problem=f"expected [x, y] pairs, got lists of {shown} numbers")


def box_aid(group: Group, start: int, end: int) -> Aid:
    """A box from a group that is known to hold one (4 numbers: ``[x1, y1, x2, y2]``)."""
    if group.problem:
        return Aid("box", start, end, problem=group.problem)
    flat = [v for leaf in group.leaves for v in leaf]
    if len(flat) != 4:
        return Aid("box", start, end, problem=f"a box needs 4 numbers, got {len(flat)}")
    return Aid("box", start, end, _pairs(flat))


def bare_aid(group: Group) -> Aid | None:
    """Classify an untagged list: pairs are points, one 4-list is a box; None if not coordinates."""
    sizes = set(map(len, group.leaves))
    kind = "box" if sizes == {4} else "points"
    if group.problem:
        return Aid(kind, group.start, group.end, problem=group.problem)
    if group.count < 2:
        return None  # "[]", "(1)": not coordinates
    if sizes == {4}:
        if len(group.leaves) > 1:
            return Aid(
                "box",
                group.start,
                group.end,
                problem=f"{len(group.leaves)} boxes in one list; expected one",
            )
        return box_aid(group, group.start, group.end)
    return points_aid(group, group.start, group.end)


def merge_single_points(aids: list[Aid], joins: Callable[[Aid, Aid], bool]) -> list[Aid]:
    """Join runs of one-point aids (one JSON entry or Molmo tag per point) into one list each,
    where ``joins(previous, next)`` accepts two neighbours."""
    runs: list[list[Aid]] = []
    for aid in aids:
        single = aid.kind == "points" and len(aid.pairs) == 1 and not aid.problem
        last = runs[-1] if runs else None
        if (
            single
            and last is not None
            and len(last[-1].pairs) == 1
            and not last[-1].problem
            and (joins(last[-1], aid))
        ):
            last.append(aid)
        else:
            runs.append([aid])
    return [
        run[0]
        if len(run) == 1
        else Aid(
            "points", run[0].start, run[-1].end, tuple(a.pairs[0] for a in run), bound=run[0].bound
        )
        for run in runs
    ]


def _decode(
    convention: Convention, pairs: tuple[tuple[float, float], ...], width: float, height: float
) -> np.ndarray | None:
    with np.errstate(all="ignore"):
        xy = convention.decode(np.asarray(pairs, dtype=np.float64).reshape(-1, 2), width, height)
    return xy if np.isfinite(xy).all() else None


def resolve(
    aids: list[Aid],
    *,
    task: str,
    convention: Convention,
    width: float,
    height: float,
    in_section: bool,
    body: str,
) -> Answer:
    """Pick the final aid(s) among ``aids`` (in text order) and decode them to pixels."""
    where = "in the <Answer> section" if in_section else "in the answer"
    if not aids:
        quote = refusal(body)
        if quote:
            return Answer.failure("refused", f"refusal: {quote!r}")
        return Answer.failure("empty", f"no coordinates {where}")
    pool = aids if in_section else ([a for a in aids if not a.bound] or aids)
    if task == "trace":
        found = next((a for a in reversed(pool) if a.kind == "points"), None)
        if found is None:
            return Answer.failure(
                "malformed", f"a box but no point list {where} (a trace is a point list)"
            )
        chosen = [found]
    else:
        chosen = [pool[-1]]
        if len(pool) > 1 and pool[-2].kind != pool[-1].kind:
            chosen.insert(0, pool[-2])
    for aid in chosen:
        if aid.problem:
            return Answer.failure("malformed", f"{aid.kind}: {aid.problem}")
    box = points = None
    for aid in chosen:
        if not aid.pairs:
            continue
        xy = _decode(convention, aid.pairs, width, height)
        if xy is None:
            return Answer.failure("malformed", f"{aid.kind}: coordinates overflow when decoded")
        if aid.kind == "box":
            box = np.array([xy[:, 0].min(), xy[:, 1].min(), xy[:, 0].max(), xy[:, 1].max()])
        else:
            points = xy
    if task == "trace":
        if points is None:
            return Answer.failure("empty", f"empty point list {where}")
        return Answer(trace=points)
    if box is None and points is None:
        return Answer.failure("empty", f"empty point list {where}")
    return Answer(points=points, box=box)
