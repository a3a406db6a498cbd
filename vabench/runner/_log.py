"""The run log as ``vabench.runner`` has always exported it; it lives in `vabench.runlog` now.

`read_run` keeps returning the old shape (``run.suites`` is the list of suite names); new code
calls `vabench.runlog.load_run`, whose ``Run.suites(...)`` loads the suites themselves.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from ..errors import DamagedRun, NotARunFolder, RunLogError
from ..runlog import (
    EXTENSION_FILES,
    HEADER_NAME,
    JUDGE_NAME,
    SAMPLES_NAME,
    SCHEMA_VERSION,
    Record,
    SampleLog,
    damaged,
    dedupe,
    dumps_line,
    holds_run,
    load_run,
    read_header,
    read_records,
    repair_tail,
    update_header,
    write_json_atomic,
    write_text_atomic,
)
from ..runlog import Run as _Run

__all__ = [
    "DERIVED_FILES",
    "HEADER_NAME",
    "JUDGE_NAME",
    "SAMPLES_NAME",
    "SCHEMA_VERSION",
    "DamagedRun",
    "NotARunFolder",
    "Record",
    "Run",
    "RunLogError",
    "SampleLog",
    "damaged",
    "dedupe",
    "dumps_line",
    "holds_run",
    "read_header",
    "read_records",
    "read_run",
    "repair_tail",
    "update_header",
    "write_json_atomic",
    "write_text_atomic",
]

#: Files other commands add beside the log (`vabench.runlog.EXTENSION_FILES`).
DERIVED_FILES = EXTENSION_FILES


@dataclass(frozen=True)
class Run(_Run):
    """`vabench.runlog.Run` with ``suites`` as the list of suite names, as `read_run` always
    returned it; `vabench.runlog.load_run` gives the run whose ``suites()`` loads them."""

    @property  # type: ignore[override]
    def suites(self) -> list[str]:
        return self.suite_names


def read_run(run_dir: str | os.PathLike[str]) -> Run:
    """Read a run folder: header plus deduplicated records (the last line per sample wins)."""
    run = load_run(run_dir)
    return Run(run.path, run.header, run.records, run.torn_line)
