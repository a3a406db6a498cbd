"""JSON answers: Qwen's ``bbox_2d`` / ``point_2d``, Gemini's ``box_2d`` / ``point``, ``{"points": ...}``
and plain ``[[x, y], ...]`` lists, fenced or not.

Read by key and bracket rather than with a JSON parser, so that the near-JSON models often
write (single quotes, trailing commas, a cut-off tail) still reads the same way.
"""

from __future__ import annotations

import re

from ._common import Aid, bare_aid, box_aid, merge_single_points, points_aid
from ._scan import scan

__all__ = ["find"]

_BOX_KEYS = ("bbox_2d", "box_2d", "bbox", "box")
_POINT_KEYS = (
    "point_2d",
    "points_2d",
    "points",
    "point",
    "free_points",
    "keypoints",
    "trajectory",
    "trace",
)
_KEY = re.compile(
    r"""["']?\b(""" + "|".join(_BOX_KEYS + _POINT_KEYS) + r""")\b["']?\s*:\s*""",
    re.IGNORECASE,
)
_NO_BRACKETS = re.compile(r"[^\[\]]*")


def find(text: str) -> list[Aid]:
    """Every keyed or plain box and point list in ``text``, in order."""
    # Every key is followed by a colon: a text without one (a plain ``[[x, y], ...]`` list) is
    # not searched for keys, which would cost more than reading its numbers.
    keyed = {m.end(): m.group(1).lower() for m in _KEY.finditer(text)} if ":" in text else {}
    aids: list[Aid] = []
    for group in scan(text):
        key = keyed.get(group.start)
        if key is None:
            aid = bare_aid(group)
            if aid is not None:
                aids.append(aid)
        elif key in _BOX_KEYS:
            aids.append(box_aid(group, group.start, group.end))
        else:
            aids.append(points_aid(group, group.start, group.end))

    def same_list(prev: Aid, aid: Aid) -> bool:
        """Keyed one-point entries of one JSON list: no bracket between them."""
        return (
            prev.start in keyed
            and aid.start in keyed
            and bool(_NO_BRACKETS.fullmatch(text, prev.end, aid.start))
        )

    return merge_single_points(aids, same_list)
