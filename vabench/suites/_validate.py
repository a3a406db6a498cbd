"""``vabench validate``'s checks: the JSON Schemas plus what a schema cannot say (files exist,
image sizes match, coordinates inside the image, ids unique, answers among the letters)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vabench.sample import TASKS, ImageError, ImageRef

from ._common import Ctx, is_file
from ._errors import AnnotationError
from ._folder import RECORDS_FILE, SUITE_FILE, effective_task, loads, read_records
from ._schema import schema_errors

__all__ = ["Problem", "Report", "record_problems", "validate_folder"]


@dataclass(frozen=True)
class Problem:
    """One problem in a suite folder, printed as ``file:line: field: message``."""

    file: str
    line: int
    field: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}: {self.field}: {self.message}"


@dataclass(frozen=True)
class Report:
    """The outcome of validating one folder: its name, task, record count and problems."""

    folder: str
    name: str
    task: str
    records: int
    problems: tuple[Problem, ...]
    notes: tuple[str, ...] = ()  # adjustments a loader made (clipped boxes), not problems

    @property
    def ok(self) -> bool:
        return not self.problems


def _key_line(text: str, key: str) -> int:
    needle = f'"{key}"'
    for i, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return i
    return 1


class _Checker:
    """Collects the problems of one folder; ``decode`` decodes every image (validate) instead of
    reading its header only (loading a suite for a run)."""

    def __init__(self, root: Path, shown: str, *, decode: bool = True, memo: dict[Any, Any] | None = None) -> None:
        self.root, self.shown, self.decode = root, shown, decode
        # across the records of one load: relative path → resolved path (or the problem), and
        # resolved path → image size (or what was wrong with the image); images are often shared
        self.memo = memo if memo is not None else {}
        self.problems: list[Problem] = []

    def _path(self, rel: Any, line: int, fieldname: str) -> Path | str:
        from ._common import safe_path

        key = ("path", rel if isinstance(rel, str) else repr(rel))
        if key not in self.memo:
            try:
                path = safe_path(self.root, rel, Ctx(RECORDS_FILE, line), fieldname)
                self.memo[key] = path if is_file(path) else f"file {rel} does not exist"
            except AnnotationError as exc:
                self.memo[key] = exc.message
        return self.memo[key]

    def _size(self, path: Path) -> tuple[int, int] | str:
        key = ("size", path)
        if key not in self.memo:
            ref = ImageRef(path=path)
            try:
                self.memo[key] = ref.verify() if self.decode else ref.size()
            except ImageError as exc:
                self.memo[key] = str(exc).replace(f"image {path} ", "", 1)  # the path, as the record gives it
        return self.memo[key]

    def add(self, file: str, line: int, fieldname: str, message: str) -> None:
        self.problems.append(Problem(f"{self.shown}/{file}" if self.shown else file, line, fieldname, message))

    def header(self) -> dict[str, Any] | None:
        path = self.root / SUITE_FILE
        if not path.is_file():
            self.add(SUITE_FILE, 1, "(file)", "missing; write name, version, task, description, license, source")
            return None
        raw = path.read_bytes()
        try:
            header = loads(raw)
        except ValueError as exc:
            line = exc.lineno if isinstance(exc, json.JSONDecodeError) else 1
            self.add(SUITE_FILE, line, "(file)", f"invalid JSON: {exc.msg}" if isinstance(exc, json.JSONDecodeError)
                     else str(exc))
            return None
        text = raw.decode("utf-8")
        bad = list(schema_errors("suite", header))
        for fieldname, message in bad:
            self.add(SUITE_FILE, _key_line(text, fieldname.split(".")[0].split("[")[0]), fieldname, message)
        return None if bad else header

    def file(self, rel: str, line: int, fieldname: str, size: tuple[int, int] | None) -> None:
        """The file exists inside the folder, is an image within the pixel limit (decoding, with
        ``decode``), and has ``size`` if given."""
        path = self._path(rel, line, fieldname)
        if isinstance(path, str):
            self.add(RECORDS_FILE, line, fieldname, path)
            return
        got = self._size(path)
        if isinstance(got, str):
            self.add(RECORDS_FILE, line, fieldname, f"image {rel} {got}")
            return
        w, h = got
        if size is not None and (w, h) != size:
            self.add(RECORDS_FILE, line, fieldname, f"image {rel} is {w}x{h} but the record says width={size[0]} height={size[1]}")

    def record(self, rec: dict[str, Any], line: int, suite_task: str) -> None:
        """Checks a schema cannot express, on a schema-valid record."""
        add = lambda f, m: self.add(RECORDS_FILE, line, f, m)  # noqa: E731
        task = effective_task(rec, suite_task)
        if task is None:
            add("task", "required when suite.json says task 'mixed'")
            return
        if suite_task in TASKS and task != suite_task:
            add("task", f"record task {task!r} differs from the suite's task {suite_task!r}")
        w, h = rec["width"], rec["height"]
        self.file(rec["image"], line, "image", (w, h))
        for i, p in enumerate(rec.get("images", [])):
            self.file(p, line, f"images[{i}]", None)
        if "depth" in rec:
            self.file(rec["depth"], line, "depth", (w, h))
        region = rec.get("region") or {}
        for i, box in enumerate(region.get("boxes", [])):
            x1, y1, x2, y2 = box
            if not all(math.isfinite(v) for v in box):
                add(f"region.boxes[{i}]", f"box {box} has a coordinate that is not a finite number")
                continue
            if x1 > x2 or y1 > y2:
                add(f"region.boxes[{i}]", f"corners [{x1}, {y1}, {x2}, {y2}] are not x1 <= x2, y1 <= y2")
            if min(x1, x2) < 0 or min(y1, y2) < 0 or max(x1, x2) > w or max(y1, y2) > h:
                add(f"region.boxes[{i}]", f"box [{x1}, {y1}, {x2}, {y2}] leaves the {w}x{h} image")
        if "mask" in region:
            self.file(region["mask"], line, "region.mask", (w, h))
        for i, (x, y) in enumerate(rec.get("trace", [])):
            if not (0 <= x <= w and 0 <= y <= h):  # also false for NaN
                add(f"trace[{i}]", f"point [{x}, {y}] is outside the {w}x{h} image")
        if task == "choice":
            choices = rec["choices"]
            letters = rec.get("letters") or [chr(ord("A") + i) for i in range(len(choices))]
            if len(letters) != len(choices):
                add("letters", f"{len(letters)} letters for {len(choices)} choices")
            if rec["answer"] not in letters:
                add("answer", f"answer {rec['answer']!r} is not among the letters {', '.join(letters)}")


def record_problems(root: Path, rec: dict[str, Any], line: int, suite_task: str,
                    memo: dict[Any, Any] | None = None) -> list[Problem]:
    """The documented rules a schema cannot express (files, image sizes from their headers,
    coordinates inside the image, answers among the letters) for one schema-valid record; what
    loading a suite checks before a run, so a run never scores data `vabench validate` rejects.
    ``memo`` (one dict per load) keeps resolved paths and image sizes across its records."""
    chk = _Checker(root if isinstance(root, Path) else Path(root), "", decode=False, memo=memo)  # Path() per record: ~10% of a load
    chk.record(rec, line, suite_task)
    return chk.problems


def validate_folder(folder: str | Path) -> Report:
    """Check a suite folder in the vabench format; every problem is collected, none raised."""
    root = Path(folder)
    shown = str(folder).rstrip("/") if str(folder) not in ("", ".") else ""
    chk = _Checker(root, shown)
    header = chk.header()
    suite_task = header["task"] if header else "mixed"
    count = 0
    if not (root / RECORDS_FILE).is_file():
        chk.add(RECORDS_FILE, 1, "(file)", "missing; write one JSON record per line (docs/annotation-format.md)")
    else:
        seen: dict[str, int] = {}
        for line, rec in read_records(root):
            count += 1
            if isinstance(rec, AnnotationError):
                chk.add(RECORDS_FILE, line, rec.field, rec.message)
                continue
            check = dict(rec) if isinstance(rec, dict) else rec
            if isinstance(check, dict) and "task" not in check and suite_task in TASKS:
                check["task"] = suite_task
            bad = list(schema_errors("record", check))
            for fieldname, message in bad:
                chk.add(RECORDS_FILE, line, fieldname, message)
            if isinstance(rec, dict) and isinstance(rec.get("id"), (str, int)):
                sid = str(rec["id"])
                if sid in seen:
                    chk.add(RECORDS_FILE, line, "id", f"duplicate id {sid!r} (first on line {seen[sid]})")
                else:
                    seen[sid] = line
            if not bad:
                chk.record(rec, line, suite_task)
    name = header["name"] if header else root.name
    return Report(str(folder), name, suite_task if header else "?", count, tuple(chk.problems))
