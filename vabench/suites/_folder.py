"""The native suite folder on disk: its two file names, strict JSON reading of both files, and
each record's task. Shared by the loader (`_native`) and the validator (`_validate`), which
therefore do not import each other."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vabench._json import NOT_READ, orjson_read
from vabench.sample import TASKS

from ._errors import AnnotationError
from ._schema import schema_errors

__all__ = ["SUITE_FILE", "RECORDS_FILE", "is_suite_folder", "loads", "read_header", "read_records", "effective_task"]

SUITE_FILE = "suite.json"
RECORDS_FILE = "annotations.jsonl"


def is_suite_folder(path: Path) -> bool:
    """True when ``path`` holds ``suite.json`` and ``annotations.jsonl``."""
    return (path / SUITE_FILE).is_file() and (path / RECORDS_FILE).is_file()


def _reject_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number JSON allows; give a finite number")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{text} is too large for a coordinate; give a finite number")
    return value


def loads(text: str | bytes) -> Any:
    """Strict JSON of an annotation file: UTF-8, no NaN or Infinity, no number that overflows,
    no nesting past what a parser can hold. orjson reads a line when it reads it as json does
    (several times faster; it refuses all of the above); json, with hooks that refuse them
    too, stays the reference for anything else, so its values and error messages are the ones
    reported. Raises ValueError with a short reason (``json.JSONDecodeError`` for bad syntax)."""
    raw = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    value = orjson_read(raw)
    if value is not NOT_READ:
        return value
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ValueError(f"not UTF-8 text (byte {exc.start}); save the file as UTF-8") from None
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=_finite_float)
    except RecursionError:
        raise ValueError("nested too deeply; flatten the structure") from None


def _problem(exc: ValueError) -> tuple[int | None, str]:
    if isinstance(exc, json.JSONDecodeError):
        return exc.lineno, f"invalid JSON: {exc.msg} (column {exc.colno})"
    return None, str(exc)


def read_header(root: Path) -> dict[str, Any]:
    """Parse and schema-check ``suite.json``; raise `AnnotationError` on the first problem."""
    path = root / SUITE_FILE
    try:
        header = loads(path.read_bytes())
    except ValueError as exc:
        line, message = _problem(exc)
        raise AnnotationError(SUITE_FILE, "(file)", message, line=line or 1) from None
    for fieldname, message in schema_errors("suite", header):
        raise AnnotationError(SUITE_FILE, fieldname, message, line=1)
    return header


def read_records(root: Path) -> Iterator[tuple[int, Any]]:
    """``(line, parsed JSON)`` for each non-blank line; a line that is not strict JSON (see
    `loads`) is yielded as `AnnotationError`, so one bad line never hides the others."""
    with open(root / RECORDS_FILE, "rb") as fh:
        for lineno, text in enumerate(fh, start=1):
            if not text.strip():
                continue
            try:
                yield lineno, loads(text)
            except ValueError as exc:
                yield lineno, AnnotationError(RECORDS_FILE, "(record)", _problem(exc)[1], line=lineno)


def effective_task(rec: dict[str, Any], suite_task: str) -> str | None:
    """The record's task: its own ``task``, else the suite's (None when the suite is mixed)."""
    task = rec.get("task")
    if task is None and suite_task in TASKS:
        return suite_task
    return task
