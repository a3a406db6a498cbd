"""Reads bracketed number lists (``[[x, y], ...]``, ``[(x, y)]``, ``[x1, y1, x2, y2]``) from
text in one linear pass, so that no input can make parsing slow."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

from vabench._json import NOT_READ, orjson_read

__all__ = ["NUMBER", "Group", "scan", "to_number"]

#: A decimal number as models write it (ASCII digits only: ``12``, ``-0.5``, ``.5``, ``1e3``).
NUMBER = r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
_NUMBER = re.compile(NUMBER)
_TOKEN = re.compile(rf"[\[\]()]|{NUMBER}|[-+]?\b(?:nan|inf(?:inity)?)\b", re.IGNORECASE)
_SEP = re.compile(r"[\s,;\uff0c\u3001]*")
_MAX_DEPTH = 32


def to_number(text: str) -> float | None:
    """The value of ``text`` when it is exactly one number (surrounding blanks allowed), else None."""
    text = text.strip()
    if not _NUMBER.fullmatch(text):
        return None
    return float(text)


@dataclass(frozen=True)
class Group:
    """One outermost bracketed list: its innermost number lists (``leaves``) in order.

    ``problem`` is non-empty when the list cannot be read as written (a non-finite number,
    numbers mixed with nested lists, an unclosed bracket, text inside the list).
    """

    start: int
    end: int
    leaves: tuple[tuple[float, ...], ...]
    problem: str = ""

    @property
    def count(self) -> int:
        return sum(len(leaf) for leaf in self.leaves)


@dataclass
class _Frame:
    start: int
    nums: list[float] = field(default_factory=list)
    leaves: list[tuple[float, ...]] = field(default_factory=list)
    problem: str = ""


def _collect(stack: list[_Frame]) -> tuple[list[tuple[float, ...]], str]:
    leaves: list[tuple[float, ...]] = []
    problem = ""
    for frame in stack:
        leaves.extend(frame.leaves)
        if frame.nums:
            leaves.append(tuple(frame.nums))
        problem = problem or frame.problem
    return leaves, problem


_NUMBER_TYPES = frozenset((int, float))  # by exact type: True and False are not numbers here


def _leaves(value: Any, depth: int = 1) -> list[tuple[float, ...]] | None:
    """The innermost number lists of a parsed JSON list, flattened as `scan` flattens them;
    None for anything `scan` would read differently or flag (mixed levels, non-numbers, a
    non-finite number)."""
    if depth > _MAX_DEPTH or type(value) is not list:
        return None
    if not value:
        return []
    kinds = set(map(type, value))
    if kinds <= _NUMBER_TYPES:
        leaf = tuple(map(float, value))
        # A finite sum means every number is finite (an inf or nan makes the sum one); a sum that
        # overflows only sends the list to the scan, which reads it the same way.
        return [leaf] if math.isfinite(sum(leaf)) else None
    if kinds != {list}:
        return None
    pairs = _number_lists(value)
    if pairs is not None:
        return pairs
    out: list[tuple[float, ...]] = []
    for v in value:
        inner = _leaves(v, depth + 1)
        if inner is None:
            return None
        out.extend(inner)
    return out


def _number_lists(value: list[Any]) -> list[tuple[float, ...]] | None:
    """`_leaves` of the commonest answer, a list of non-empty number lists (``[[x, y], ...]``),
    in one pass; None for any other shape, which `_leaves` then walks level by level."""
    for v in value:
        if type(v) is not list or not v:
            return None
        for x in v:
            if type(x) is not float and type(x) is not int:
                return None
    leaves = [tuple(map(float, v)) for v in value]
    return leaves if math.isfinite(sum(map(sum, leaves))) else None


def _whole_json_list(text: str, start: int, end: int) -> list[Group] | None:
    """Fast path for the common answer that is nothing but a JSON list of numbers or of number
    lists (``[[x, y], ...]``): parsed by orjson, giving exactly the groups the scan would."""
    sub = text[start:end]
    body = sub.strip()
    if len(body) < 2 or body[0] != "[" or body[-1] != "]":
        return None
    value = orjson_read(body.encode("utf-8", "surrogatepass"))
    if value is NOT_READ:
        return None
    leaves = _leaves(value)
    if leaves is None:
        return None
    first = start + (len(sub) - len(sub.lstrip()))
    return [Group(first, first + len(body), tuple(leaves))]


def scan(text: str, start: int = 0, end: int | None = None) -> list[Group]:
    """Every outermost bracketed list of numbers in ``text[start:end]``, in order.

    Nested levels are flattened to their innermost lists. A list interrupted by other text
    is dropped, unless it already held two or more numbers (then it is kept as a problem).
    """
    end = len(text) if end is None else end
    fast = _whole_json_list(text, start, end)
    if fast is not None:
        return fast
    return _scan(text, start, end)


def _scan(text: str, start: int, end: int) -> list[Group]:
    """`scan`'s one linear pass over the tokens."""
    groups: list[Group] = []
    stack: list[_Frame] = []
    overflow = 0
    prev = start

    def abort(at: int, why: str) -> None:
        leaves, problem = _collect(stack)
        if sum(len(leaf) for leaf in leaves) >= 2:
            groups.append(Group(stack[0].start, at, tuple(leaves), problem or why))
        stack.clear()

    sep = _SEP.fullmatch
    for m in _TOKEN.finditer(text, start, end):
        s = m.start()
        if stack and prev != s and not sep(text, prev, s):
            abort(s, "text inside a coordinate list")
            overflow = 0
        prev = m.end()
        c = text[s]
        if c in "[(":
            if len(stack) >= _MAX_DEPTH:
                overflow += 1
                stack[0].problem = stack[0].problem or "lists nested too deeply"
            else:
                stack.append(_Frame(s))
        elif c in "])":
            if overflow:
                overflow -= 1
                continue
            if not stack:
                continue
            frame = stack.pop()
            leaves = frame.leaves
            if frame.nums:
                if leaves:
                    frame.problem = frame.problem or "numbers mixed with nested lists"
                leaves = [*leaves, tuple(frame.nums)]
            if stack:
                parent = stack[-1]
                parent.leaves.extend(leaves)
                parent.problem = parent.problem or frame.problem
            else:
                groups.append(Group(frame.start, m.end(), tuple(leaves), frame.problem))
        elif stack:
            value = float(m.group())
            if not math.isfinite(value):
                stack[-1].problem = stack[-1].problem or "non-finite number"
            stack[-1].nums.append(value)
    if stack:
        abort(end, "unclosed bracket")
    return groups
