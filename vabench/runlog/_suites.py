"""The suites a run names: how the runner records where each came from, and the one way to
load them again and check they hold the data the run used.

A folder suite is recorded by its resolved absolute path, with the path as typed kept as a
hint: a run started with ``--suite ./mysuite`` is re-scored, drawn, judged and executed from
any folder, and a suite moved since is found again under the run folder, the working folder or
``--data-dir``. Whatever is found is checked against the recorded hashes before it is used.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..errors import SuiteLoadError
from ._header import RunHeader, SuiteEntry

__all__ = ["IN_MEMORY_VERSION", "folder_candidates", "recorded_source", "reload_suites"]

#: The ``version`` of a suite made of `Sample` objects in Python (`vabench.api.memory_suite`):
#: nothing on disk holds its ground truth, so only Python can score its runs again.
IN_MEMORY_VERSION = "in-memory"


def _registered(text: str) -> bool:
    from .. import registry

    return text in registry.names("suite")


def _looks_like_folder(text: str) -> bool:
    return "/" in text or "\\" in text or text.startswith((".", "~")) or Path(text).expanduser().is_dir()


def recorded_source(typed: str) -> tuple[str, str | None]:
    """``(source, source_as_typed)`` for a suite the user named ``typed``: a registered name
    is kept as it is; a folder becomes its absolute path, with ``typed`` kept when it differs."""
    if _registered(typed) or not _looks_like_folder(typed):
        return typed, None
    absolute = str(Path(typed).expanduser().resolve())
    return absolute, (typed if typed != absolute else None)


def folder_candidates(entry: SuiteEntry, *, run_dir: Path | None, data_dirs: Iterable[str | Path]) -> list[Path]:
    """Where a folder suite may be now, in the order tried: the recorded path, then the path as
    typed against the working folder, the run folder and its parent, then ``--data-dir`` (the
    typed path, then the folder's own name)."""
    source = entry.source or entry.name
    hints = [h for h in (entry.source_as_typed, source) if h]
    out: list[Path] = [Path(source).expanduser()] if Path(source).expanduser().is_absolute() else []
    for hint in hints:
        rel = Path(hint).expanduser()
        if rel.is_absolute():
            continue
        out.append(Path.cwd() / rel)
        if run_dir is not None:
            out += [Path(run_dir) / rel, Path(run_dir).resolve().parent / rel]
    for where in data_dirs:
        for hint in hints:
            rel = Path(hint).expanduser()
            if not rel.is_absolute():
                out.append(Path(where) / rel)
        out.append(Path(where) / Path(source).name)
    return list(dict.fromkeys(out))


def _load(entry: SuiteEntry, *, run_dir: Path | None, data_dir: str | Path | None, header: RunHeader) -> Any:
    from .. import suites

    where = data_dir if data_dir is not None else header.data_dir
    source = entry.source or entry.name
    if _registered(source) or not _looks_like_folder(source):
        return suites.load_suite(source, data_dir=where)
    dirs = [d for d in dict.fromkeys((data_dir, header.data_dir)) if d is not None]
    candidates = folder_candidates(entry, run_dir=run_dir, data_dirs=dirs)
    found = next((c for c in candidates if c.is_dir()), None)
    if found is None:
        tried = ", ".join(str(c) for c in candidates)
        raise suites.SuiteNotFound(f"the suite folder is gone (looked in {tried})", folder=source)
    return suites.load_suite(found)


def reload_suites(
    header: RunHeader,
    names: Iterable[str] | None = None,
    *,
    run_dir: str | Path | None = None,
    data_dir: str | Path | None = None,
) -> dict[str, Any]:
    """Load each suite of ``names`` (default: every suite the header names) as the run recorded
    it and return the `LoadedSuite` objects by name.

    Raises `SuiteLoadError` naming the suite when it cannot be found or loaded, when the run
    recorded no content hash to check it against, or when its annotations, masks or depth images
    differ from what the run used (scores and drawings would mix data versions).
    """
    from .. import suites

    run_path = Path(run_dir) if run_dir is not None else None
    wanted = list(dict.fromkeys(names)) if names is not None else header.suite_names
    out: dict[str, Any] = {}
    for name in wanted:
        entry = header.suite(name) or SuiteEntry(name, source=name)
        if entry.version == IN_MEMORY_VERSION:
            raise SuiteLoadError(
                f"suite {name!r} of this run was made of Sample objects in Python, so no file holds its ground truth "
                "to load again; re-score it in Python: vabench.score_sample(sample, record.raw, PROTOCOL, "
                "output_format=record.format) for each record of vabench.api.load_run(RUN_DIR)"
            )
        shown = entry.source_as_typed or entry.source or name
        try:
            loaded = _load(entry, run_dir=run_path, data_dir=data_dir, header=header)
        except Exception as exc:  # SuiteNotFound, AnnotationError, UnknownName, an unreadable folder…
            raise SuiteLoadError(
                f"cannot load suite {name!r} (recorded as {shown!r}): {exc}; pass --data-dir DIR where its data lives"
            ) from exc
        if not entry.content_hash:
            raise SuiteLoadError(
                f"the run recorded no content hash for suite {name!r}, so whether its data changed since cannot be "
                "checked; re-run the model on it"
            )
        change = suites.identity_change(entry.to_json(), loaded)
        if change:
            raise SuiteLoadError(
                f"suite {name!r} changed since the run: {change}; its ground truth may differ, so re-run the model "
                "or point --data-dir at the data the run used"
            )
        out[name] = loaded
    return out
