"""Taking work off a queue in batches: what a worker thread does with a burst of items."""

from __future__ import annotations

import queue
from typing import Any

__all__ = ["take_all"]


def take_all(q: queue.SimpleQueue[Any] | queue.Queue[Any]) -> list[Any]:
    """Wait for one item of ``q``, then take every item queued meanwhile, in order."""
    batch = [q.get()]
    while True:
        try:
            batch.append(q.get_nowait())
        except queue.Empty:
            return batch
