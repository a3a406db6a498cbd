"""The samples behind a run, by ``(suite, id)``: `vabench.runlog.reload_suites` for callers
that hold a header rather than a `vabench.runlog.Run`."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..errors import SuiteLoadError
from ..runlog import SCHEMA_VERSION, RunHeader, reload_suites
from ..sample import Sample

__all__ = ["SuiteLoadError", "run_samples"]


def run_samples(
    header: Mapping[str, Any],
    suites: Iterable[str],
    *,
    run_dir: str | Path | None = None,
    data_dir: str | Path | None = None,
) -> dict[tuple[str, str], Sample]:
    """Load each of ``suites`` as the run recorded it and return its samples by ``(suite, id)``;
    a suite that cannot be found, or whose data differs from the run's, raises `SuiteLoadError`
    naming it. ``header`` is a `RunHeader` or the JSON of one."""
    typed = header if isinstance(header, RunHeader) else RunHeader.from_json({"schema_version": SCHEMA_VERSION,
                                                                               **header})
    loaded = reload_suites(typed, suites, run_dir=run_dir, data_dir=data_dir)
    return {(name, str(s.id)): s for name, suite in loaded.items() for s in suite.samples}
