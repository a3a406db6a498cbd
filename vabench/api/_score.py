"""Post-run steps from Python: a registered scorer run on a run folder by name."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..runlog import Run

__all__ = ["score_run"]


def score_run(run: Run | str | os.PathLike[str], scorer: str, *, data_dir: str | os.PathLike[str] | None = None,
              **settings: Any) -> Any:
    """Run the registered scorer ``scorer`` (``doing``, ``gpt-score``, or one of yours; ``vabench
    list scorers``) built with ``settings`` on ``run`` (a `Run` or its folder) and return its
    result: what ``vabench run --then NAME`` and ``vabench execute`` / ``vabench judge`` do."""
    from .. import registry

    return registry.build("scorer", scorer, **settings).run(run, data_dir=data_dir)
