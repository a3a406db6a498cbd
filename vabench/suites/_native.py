"""The vabench suite-folder format: ``suite.json`` + ``annotations.jsonl`` (docs/annotation-format.md)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from vabench._json import NOT_READ, orjson_read
from vabench.region import Region
from vabench.sample import TASKS, Meta, Sample

from ._common import (
    Ctx,
    LoadedSuite,
    MaskLoader,
    gc_paused,
    hash_files,
    image_ref,
    is_file,
    listing_scope,
    safe_path,
)
from ._errors import AnnotationError, SuiteNotFound
from ._schema import schema_errors

__all__ = ["SUITE_FILE", "RECORDS_FILE", "is_suite_folder", "loads", "read_header", "read_records", "to_sample",
           "load_folder"]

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


def to_sample(rec: dict[str, Any], root: Path, suite: str, suite_task: str, lineno: int,
              memo: dict[Any, Any] | None = None) -> Sample:
    """One schema-valid record → `Sample`, checking paths stay inside ``root`` and files exist
    (``memo``: the paths `record_problems` already resolved for this load, and what its
    samples' compact `Meta` share)."""
    known = memo if memo is not None else {}
    sid = str(rec["id"])
    ctx = Ctx(RECORDS_FILE, lineno, sid)
    task = effective_task(rec, suite_task)
    if task is None:
        raise ctx.error("task", "required when suite.json says task 'mixed'")
    if suite_task in TASKS and task != suite_task:
        raise ctx.error("task", f"record task {task!r} differs from the suite's task {suite_task!r}")

    def file(rel: str, fieldname: str) -> Path:
        resolved = known.get(("path", rel))
        if isinstance(resolved, Path):
            return resolved
        path = safe_path(root, rel, ctx, fieldname)
        if not is_file(path):
            raise ctx.error(fieldname, f"file {rel} does not exist")
        return path

    w, h = int(rec["width"]), int(rec["height"])
    images = [image_ref(path=file(rec["image"], "image"), ctx=ctx)]
    images += [image_ref(path=file(p, f"images[{i}]"), ctx=ctx, what=f"images[{i}]") for i, p in enumerate(rec.get("images", []))]
    meta: dict[str, Any] = dict(rec.get("meta") or {})
    if "depth" in rec:
        meta["depth"] = image_ref(path=file(rec["depth"], "depth"), ctx=ctx, what="depth")
    for key in ("depth_scale", "intrinsics"):
        if key in rec:
            meta[key] = rec[key]
    region = None
    if task == "point":
        reg = rec["region"]
        mask = None
        if "mask" in reg:
            mask = MaskLoader(image_ref(path=file(reg["mask"], "region.mask"), ctx=ctx, what="mask"), (w, h), sid)
        region = Region(boxes=reg.get("boxes"), mask=mask, size=(w, h))
    trace = rec.get("trace") if task == "trace" else None
    choices = tuple(rec.get("choices", ())) if task == "choice" else ()
    letters = tuple(rec.get("letters", ()))
    answer = rec.get("answer") if task == "choice" else None
    if task == "choice":
        labels = letters or tuple(chr(ord("A") + i) for i in range(len(choices)))
        if len(labels) != len(choices):
            raise ctx.error("letters", f"{len(labels)} letters for {len(choices)} choices")
        if answer not in labels:
            raise ctx.error("answer", f"answer {answer!r} is not among the letters {', '.join(labels)}")
    return Sample(
        id=sid, suite=suite, task=task, images=tuple(images), width=w, height=h,
        instruction=rec["instruction"], region=region, trace=trace, choices=choices,
        letters=letters, answer=answer, group=rec.get("group"), meta=Meta.compact(meta, known),
    )


def load_folder(root: str | Path, name: str | None = None, *, source: str = "") -> LoadedSuite:
    """Load a suite folder in the vabench format; ``name`` overrides suite.json's name. An
    `AnnotationError` names the file with its folder (``path/annotations.jsonl:3: …``)."""
    root = Path(root)
    if not is_suite_folder(root):
        missing = [f for f in (SUITE_FILE, RECORDS_FILE) if not (root / f).is_file()]
        raise SuiteNotFound(
            f"{root} is not a vabench suite folder: missing {', '.join(missing)}. "
            "See docs/annotation-format.md for the layout" + (f"; {source}" if source else ""),
            folder=str(root), expected=(SUITE_FILE, RECORDS_FILE), source=source,
        )
    try:
        with listing_scope(), gc_paused():
            return _load_folder(root, name)
    except AnnotationError as exc:
        if exc.folder is None:
            exc.folder = str(root)
        raise


def _load_folder(root: Path, name: str | None) -> LoadedSuite:
    from ._validate import record_problems

    memo: dict[Any, Any] = {}  # paths and image sizes, shared by the records of this load
    header = read_header(root)
    suite_name = name or header["name"]
    task = header["task"]
    samples: list[Sample] = []
    seen: dict[str, int] = {}
    for lineno, rec in read_records(root):
        if isinstance(rec, AnnotationError):
            raise rec
        check = dict(rec) if isinstance(rec, dict) else rec
        if isinstance(check, dict) and "task" not in check and task in TASKS:
            check["task"] = task
        for fieldname, message in schema_errors("record", check):
            rid = str(rec.get("id")) if isinstance(rec, dict) and "id" in rec else None
            raise AnnotationError(RECORDS_FILE, fieldname, message, line=lineno, record=rid)
        sid = str(rec["id"])
        if sid in seen:
            raise AnnotationError(RECORDS_FILE, "id", f"duplicate id {sid!r} (first on line {seen[sid]})", line=lineno)
        seen[sid] = lineno
        for problem in record_problems(root, rec, lineno, task, memo):  # the documented rules, as validate has them
            raise AnnotationError(RECORDS_FILE, problem.field, problem.message, line=lineno, record=sid)
        samples.append(to_sample(rec, root, suite_name, task, lineno, memo))
    content_hash, files = hash_files(root, [root / SUITE_FILE, root / RECORDS_FILE])
    return LoadedSuite(
        name=suite_name, version=str(header["version"]), task=task, samples=samples,
        content_hash=content_hash, root=root, files=files, description=header.get("description", ""),
    )
