"""The run log on disk: ``run.json`` (header) and ``samples.jsonl`` (one record per line).

Contract: docs/run-log.md. Lines are appended and flushed one at a time; a torn last line
(from a kill) is discarded by readers and cut off before a resumed run appends. A sample
may appear on several lines (an error, then its retry): readers take the LAST line per
``(suite, id)``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from vabench._json import loads_line

from ..errors import DamagedRun, NotARunFolder, RunLogError
from ._record import Record

__all__ = [
    "DERIVED_FILES",
    "HEADER_NAME",
    "JUDGE_NAME",
    "SAMPLES_NAME",
    "SCHEMA_VERSION",
    "DamagedRun",
    "Record",
    "Run",
    "NotARunFolder",
    "RunLogError",
    "SampleLog",
    "read_header",
    "read_records",
    "read_run",
    "repair_tail",
    "damaged",
    "dedupe",
    "dumps_line",
    "holds_run",
    "update_header",
    "write_json_atomic",
    "write_text_atomic",
]

SCHEMA_VERSION = 1
HEADER_NAME = "run.json"
SAMPLES_NAME = "samples.jsonl"
#: Per-sample judge replies, written by ``vabench judge`` beside the sample log.
JUDGE_NAME = "judge.jsonl"
#: Files other commands add beside the log; they belong to the run and go with it.
DERIVED_FILES = (JUDGE_NAME,)


def holds_run(folder: str | os.PathLike[str]) -> bool:
    """True when ``folder`` holds (part of) a run: a header or a sample log."""
    path = Path(folder)
    return (path / HEADER_NAME).exists() or (path / SAMPLES_NAME).exists()


def not_a_run_message(path: Path) -> str:
    """What ``path`` is instead of a run folder, and what to type: a folder of runs lists its runs."""
    if not path.exists():
        return f"{path} does not exist; give a run folder (the folder `vabench run --out DIR` wrote)"
    if not path.is_dir():
        return f"{path} is a file, not a run folder; give the folder holding {HEADER_NAME} and {SAMPLES_NAME}"
    if (path / "suite.json").is_file():
        return (f"{path} is a suite folder, not a run; `vabench run --model NAME --suite {path} --out DIR` runs a "
                "model on it, and DIR is the run folder")
    runs = sorted(h.parent for h in path.rglob(HEADER_NAME))
    if runs:
        shown = ", ".join(str(r) for r in runs[:5]) + (f" and {len(runs) - 5} more" if len(runs) > 5 else "")
        return f"{path} is a folder of {len(runs)} run(s), not one run: {shown}; name one of them"
    return (f"{path} is not a run folder (it holds no {HEADER_NAME}); give the folder `vabench run --out DIR` wrote "
            "(`vabench run` prints it on its last line)")


def damaged(path: Path, detail: str) -> DamagedRun:
    """The one wording of a damaged run file: which file, what is wrong, what to do."""
    return DamagedRun(f"{path}: {detail}; the file is damaged: restore it from a copy, or start a new run with "
                      "`vabench run --out NEW_DIR …` (or --overwrite to replace this one)")


def write_text_atomic(path: Path, write: Callable[[TextIO], None]) -> None:
    """Write ``path`` through a temp file, fsync and ``os.replace``: readers never see half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON to ``path`` atomically (see `write_text_atomic`)."""

    def _write(fh: TextIO) -> None:
        json.dump(data, fh, indent=2, ensure_ascii=False, allow_nan=False)
        fh.write("\n")

    write_text_atomic(path, _write)


def _lines(path: Path) -> Iterator[tuple[int, bytes, bool]]:
    """``(line number, bytes, is_last)`` of a JSONL file (decoded by the reader, line by line)."""
    with open(path, "rb") as fh:
        lines = fh.read().split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
        complete_tail = True
    else:
        complete_tail = False
    for i, text in enumerate(lines):
        last = i == len(lines) - 1
        yield i + 1, text, last and not complete_tail


def read_records(path: Path) -> tuple[list[Record], bool]:
    """Every record of ``samples.jsonl`` in file order (duplicates kept), and whether a torn
    last line was discarded. A bad line elsewhere is an error naming file and line."""
    path = Path(path)
    if not path.exists():
        return [], False
    out: list[Record] = []
    torn = False
    for lineno, text, unterminated in _lines(path):
        if not text.strip():
            continue
        try:
            data = loads_line(text)
            if not isinstance(data, dict):
                raise ValueError(f"a JSON {type(data).__name__}, not an object")
            out.append(Record.from_json(data))
        except (ValueError, TypeError, RecursionError) as exc:
            if unterminated:
                torn = True  # a kill mid-write: the sample will be run again
                continue
            detail = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
            raise DamagedRun(
                f"{path}:{lineno}: not a valid run-log record ({detail}); delete that line and resume to re-run the sample"
            ) from None
    return out, torn


def repair_tail(path: Path) -> bool:
    """Cut a torn last line off ``samples.jsonl`` (or terminate a complete one) before appending;
    True when a torn line was cut."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return False
    data = path.read_bytes()
    if data.endswith(b"\n"):
        return False
    keep = data.rfind(b"\n") + 1
    try:
        Record.from_json(json.loads(data[keep:].decode("utf-8")))
    except (ValueError, TypeError, UnicodeDecodeError):
        with open(path, "rb+") as fh:
            fh.truncate(keep)
        return True
    with open(path, "ab") as fh:
        fh.write(b"\n")
    return False


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def dumps_line(data: Any) -> str:
    """One JSON line; NaN and infinities (e.g. in a parsed answer) become null, as JSON has none."""
    try:
        return json.dumps(data, ensure_ascii=False, allow_nan=False)
    except ValueError:
        return json.dumps(_finite(data), ensure_ascii=False, allow_nan=False)


def dedupe(records: list[Record]) -> list[Record]:
    """The last record per ``(suite, id)``, in the order those last lines appear."""
    last: dict[tuple[str, str], int] = {}
    for i, r in enumerate(records):
        last[r.key] = i
    return [records[i] for i in sorted(last.values())]


class SampleLog:
    """Append-only writer of ``samples.jsonl``: one flush per line, an fsync at least every
    ``fsync_every_s`` seconds (call :meth:`sync` from a timer) and on close."""

    def __init__(self, path: Path, *, fsync_every_s: float = 2.0) -> None:
        self.path = Path(path)
        self._fh = open(self.path, "a", encoding="utf-8")
        self._every = fsync_every_s
        self._last_sync = time.monotonic()
        self._dirty = False

    def append(self, record: Record) -> None:
        self._fh.write(dumps_line(record.to_json()) + "\n")
        self._fh.flush()
        self._dirty = True
        if time.monotonic() - self._last_sync >= self._every:
            self.sync()

    def sync(self) -> None:
        if self._dirty and not self._fh.closed:
            os.fsync(self._fh.fileno())
            self._dirty = False
        self._last_sync = time.monotonic()

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.flush()
            self.sync()
            self._fh.close()

    def __enter__(self) -> SampleLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


#: Types of the header fields readers rely on, when present (null only where `_NULLABLE` says).
_NULLABLE = frozenset({"command", "limit", "data_dir", "seed"})
_HEADER_TYPES: dict[str, tuple[type, ...]] = {
    "suites": (list,), "adapter": (dict,), "protocol": (dict,), "summary": (dict,), "counts": (dict,),
    "suite_counts": (dict,), "breakdown": (dict,), "judge": (dict,), "execution": (dict,),
    "duration_s": (int, float), "invocations": (int,), "seed": (int,), "limit": (int,), "status": (str,),
    "data_dir": (str,), "command": (str,),
}
_TYPE_NAMES = {list: "a list", dict: "an object", int: "an integer", float: "a number", str: "a string"}


def _describe(value: Any) -> str:
    text = json.dumps(value, ensure_ascii=True, default=str)
    return text if len(text) <= 40 else text[:37] + "..."


def _check_header(header: Any, path: Path) -> dict[str, Any]:
    if not isinstance(header, dict):
        raise damaged(path, f"holds {_describe(header)}, not a JSON object")
    version = header.get("schema_version")
    if not isinstance(version, int) or isinstance(version, bool):
        raise damaged(path, f"schema_version is {_describe(version)}, not an integer")
    if version > SCHEMA_VERSION:
        raise RunLogError(
            f"{path}: run-log schema version {version}; this vabench reads up to {SCHEMA_VERSION} — upgrade vabench"
        )
    for key, types in _HEADER_TYPES.items():
        if key not in header or (header[key] is None and key in _NULLABLE):
            continue
        value = header[key]
        if not isinstance(value, types) or isinstance(value, bool):
            raise damaged(path, f"{key} is {_describe(value)}, expected {_TYPE_NAMES[types[-1]]}")
    for i, entry in enumerate(header.get("suites") or []):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise damaged(path, f"suites[{i}] is {_describe(entry)}, expected an object with a name")
        for key in ("source", "content_hash", "data_hash"):
            if entry.get(key) is not None and not isinstance(entry[key], str):
                raise damaged(path, f"suites[{i}].{key} is {_describe(entry[key])}, expected a string")
    for block, key, types in (("adapter", "name", (str,)), ("adapter", "args", (dict,)), ("protocol", "name", (str,))):
        value = (header.get(block) or {}).get(key)
        if value is not None and not isinstance(value, types):
            raise damaged(path, f"{block}.{key} is {_describe(value)}, expected {_TYPE_NAMES[types[0]]}")
    for suite, blocks in (header.get("summary") or {}).items():
        if not isinstance(blocks, dict):
            raise damaged(path, f"summary of suite {suite!r} is {_describe(blocks)}, expected an object")
    return header


def read_header(run_dir: Path) -> dict[str, Any]:
    """``run.json`` of a run folder, checked for the types readers rely on; a clear error when
    the folder is not a run or the file is damaged."""
    path = Path(run_dir) / HEADER_NAME
    if not path.exists():
        raise NotARunFolder(not_a_run_message(Path(run_dir)))
    try:
        header = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise damaged(path, f"not UTF-8 text (byte {exc.start})") from None
    except RecursionError:
        raise damaged(path, "nested too deeply to be a run header") from None
    except ValueError as exc:
        raise damaged(path, f"not valid JSON ({exc})") from None
    except OSError as exc:
        raise RunLogError(f"cannot read {path}: {exc.strerror or exc}") from None
    return _check_header(header, path)


@dataclass(frozen=True)
class Run:
    """A run folder read back: its header and its records, one per ``(suite, id)``."""

    path: Path
    header: dict[str, Any]
    records: tuple[Record, ...]
    torn_line: bool = False

    @property
    def status(self) -> str:
        return str(self.header.get("status", "unknown"))

    @property
    def summary(self) -> dict[str, dict[str, Any]]:
        return dict(self.header.get("summary") or {})

    @property
    def suites(self) -> list[str]:
        return [s["name"] for s in self.header.get("suites", [])]

    def by_suite(self) -> dict[str, list[Record]]:
        out: dict[str, list[Record]] = {}
        for r in self.records:
            out.setdefault(r.suite, []).append(r)
        return out

    def get(self, suite: str, id: str) -> Record | None:
        for r in self.records:
            if r.suite == suite and r.id == id:
                return r
        return None

    def samples_df(self, *, raw: bool = False) -> Any:
        """One row per sample as a pandas DataFrame (metrics as logged: accuracy in percent);
        the model's ``raw`` answers too when asked. See `vabench.api.samples_frame`."""
        from ..api import samples_frame

        return samples_frame(self, raw=raw)


def read_run(run_dir: str | os.PathLike[str]) -> Run:
    """Read a run folder: header plus deduplicated records (the last line per sample wins)."""
    path = Path(run_dir)
    header = read_header(path)
    records, torn = read_records(path / SAMPLES_NAME)
    return Run(path, header, tuple(dedupe(records)), torn)


@contextlib.contextmanager
def _locked(run_dir: Path) -> Iterator[None]:
    lock = Path(run_dir) / ".run.json.lock"
    with open(lock, "a") as fh:
        try:
            import fcntl

            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        except ImportError:  # pragma: no cover - not POSIX
            pass
        yield


def update_header(run_dir: str | os.PathLike[str], *, summary: Mapping[str, Mapping[str, Any]] | None = None,
                  **fields: Any) -> dict[str, Any]:
    """Merge ``fields`` into run.json and metric blocks into ``summary[suite]``, atomically.

    The one way to add results to a finished run (e.g. ``summary={"mini-trace": {"gpt_score":
    block}}, judge={...}``); concurrent callers are serialised with a lock file.
    """
    path = Path(run_dir)
    with _locked(path):
        header = read_header(path)
        header.update(fields)
        if summary:
            merged = dict(header.get("summary") or {})
            for suite, blocks in summary.items():
                merged[suite] = {**merged.get(suite, {}), **blocks}
            header["summary"] = merged
        write_json_atomic(path / HEADER_NAME, header)
    return header
