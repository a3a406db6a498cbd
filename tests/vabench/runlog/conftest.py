"""Real run folders for the run-log tests, made by the runner on small suite folders."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "leaderboard"))

from _report_runs import make_run, suite_folder  # noqa: E402


@pytest.fixture
def suites(tmp_path) -> dict[str, Path]:
    """A point, a trace and a choice suite folder under ``tmp_path/data``."""
    return {t: suite_folder(tmp_path / "data" / t, t, n=4) for t in ("point", "trace", "choice")}


@pytest.fixture
def run_dir(tmp_path, suites) -> Path:
    """A complete run of the ``center`` model on the three suites."""
    make_run(tmp_path / "run", "center", list(suites.values()))
    return tmp_path / "run"
