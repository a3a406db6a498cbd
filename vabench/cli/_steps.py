"""Post-run steps on the command line: build registered scorers by name, run them, print them."""

from __future__ import annotations

import sys
from typing import Any

from .. import registry

__all__ = ["build_step", "run_step", "print_step"]


def build_step(name: str, **settings: Any) -> Any:
    """The scorer ``name`` built with ``settings`` (an unknown name lists the known ones)."""
    return registry.build("scorer", name, **settings)


def run_step(scorer: Any, run_dir: Any, *, data_dir: Any = None) -> Any:
    """``scorer.run(run_dir, data_dir=…)``; a run folder or suite it cannot use, or a setting it
    refuses, is bad input (exit 2)."""
    from ..errors import RunLogError, SetupError, SuiteLoadError, UsageError

    try:
        return scorer.run(run_dir, data_dir=data_dir)
    except (RunLogError, SuiteLoadError, SetupError, ValueError) as exc:
        raise UsageError(str(exc)) from exc


def print_step(scorer: Any, result: Any, command: str) -> None:
    """The scorer's own lines on stdout; its notes (what it could not score) on stderr."""
    print(scorer.describe(result))
    for note in scorer.notes(result):
        print(f"vabench {command}: {note}", file=sys.stderr)
