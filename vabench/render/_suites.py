"""The samples behind a run: re-load the suites its header names and index them by (suite, id)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import SuiteLoadError
from ..sample import Sample

__all__ = ["SuiteLoadError", "run_samples"]


def _entries(header: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    return {str(e["name"]): dict(e) for e in header.get("suites", []) if isinstance(e, Mapping) and "name" in e}


def run_samples(
    header: Mapping[str, Any],
    suites: Iterable[str],
    *,
    run_dir: str | Path | None = None,
    data_dir: str | Path | None = None,
    check_hash: bool = True,
) -> dict[tuple[str, str], Sample]:
    """Load each of ``suites`` as the run recorded it (registered name, or folder path for folder
    suites) and return its samples by ``(suite, id)``; a suite that cannot be found, or whose
    content hash differs from the run's, raises `SuiteLoadError` naming it."""
    from .. import suites as suite_mod

    entries = _entries(header)
    where = data_dir if data_dir is not None else header.get("data_dir")
    out: dict[tuple[str, str], Sample] = {}
    for name in dict.fromkeys(suites):
        entry = entries.get(name, {"name": name})
        source = str(entry.get("source") or name)
        if run_dir is not None and not Path(source).is_absolute() and ("/" in source or source.startswith(".")):
            # a folder suite recorded relative to where the run was started: try the cwd, then the run
            if not Path(source).exists() and (Path(run_dir) / source).exists():
                source = str(Path(run_dir) / source)
        try:
            loaded = suite_mod.load_suite(source, data_dir=where)
        except Exception as exc:  # SuiteNotFound, AnnotationError, a bad folder…
            raise SuiteLoadError(
                f"cannot load suite {name!r} (recorded as {source!r}) to draw this run: {exc}; "
                "pass --data-dir DIR where its data lives"
            ) from exc
        change = suite_mod.identity_change(entry, loaded) if check_hash else None
        if change:
            raise SuiteLoadError(
                f"suite {name!r} changed since the run: {change}; its ground truth may differ; re-run the model "
                "or point --data-dir at the data the run used"
            )
        for s in loaded.samples:
            out[(name, str(s.id))] = s
    return out
