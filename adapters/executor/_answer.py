"""One model answer executed without a run: parse it against its image, lift it with a depth
image and the intrinsics, and return camera-frame waypoints (``vabench execute --image …``)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from vabench.errors import ExecutorError, UsageError

from ._camera import as_intrinsics, read_depth
from ._lift import affordance_target, lift_trace
from ._path import densify, waypoints

__all__ = ["ExecutedAnswer", "execute_answer", "read_intrinsics"]


def read_intrinsics(path: str | Path) -> list[list[float]]:
    """K from a JSON file: a 3×3 list, ``{"K": [[...]]}`` / ``{"intrinsics": ...}``, or fx/fy/cx/cy."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise UsageError(f"cannot read intrinsics file {path}: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise UsageError(f"intrinsics file {path} is not JSON ({exc}); write [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]") from exc
    if isinstance(data, dict):
        if "K" in data or "intrinsics" in data:
            data = data.get("K", data.get("intrinsics"))
        elif {"fx", "fy", "cx", "cy"} <= set(data):
            data = [[data["fx"], data.get("skew", 0.0), data["cx"]], [0.0, data["fy"], data["cy"]], [0.0, 0.0, 1.0]]
        else:
            raise UsageError(f"intrinsics file {path} has keys {sorted(data)}; expected K, intrinsics, or fx, fy, cx, cy")
    try:
        return as_intrinsics(data).tolist()
    except ExecutorError as exc:
        raise UsageError(f"intrinsics file {path}: {exc}") from exc


@dataclass(frozen=True)
class ExecutedAnswer:
    """Waypoints for one answer: ``plan`` is the JSON the command prints (``frame``, ``task``,
    ``waypoints``); ``warning`` says when the lifted trace is only approximate."""

    plan: dict[str, Any]
    warning: str | None = None


def execute_answer(
    text: str,
    *,
    image: str | Path,
    depth: str | Path,
    intrinsics: str | Path,
    syntax: str = "fsd",
    convention: str = "padded999",
    task: str = "trace",
    depth_scale: float = 1000.0,
    min_range: float = 0.05,
    samples: int | None = None,
    spacing_m: float | None = None,
    orientation: Sequence[float] | None = None,
) -> ExecutedAnswer:
    """Parse ``text`` (in ``syntax`` and ``convention``, against the size of ``image``), lift it
    with the ``depth`` image (``depth_scale`` raw units per metre) and the ``intrinsics`` file:
    a trace becomes a densified path (``samples`` points, default 50, or at most ``spacing_m``
    apart), a point answer one target. Unreadable inputs raise `UsageError`; an answer that does
    not parse, or cannot be lifted, `ExecutorError`."""
    from vabench.answers import parse
    from vabench.sample import ImageError, ImageRef

    try:
        width, height = ImageRef(path=Path(image)).size()
    except ImageError as exc:
        raise UsageError(str(exc)) from exc
    K = read_intrinsics(intrinsics)
    try:
        scene = read_depth(Path(depth), depth_scale)
    except ExecutorError as exc:
        raise UsageError(str(exc)) from exc
    if scene.shape != (height, width):
        raise UsageError(
            f"depth image is {scene.shape[1]}x{scene.shape[0]} but the scene image is {width}x{height}; "
            "the depth must be registered to the colour image"
        )
    answer = parse(text, syntax=syntax, convention=convention, width=width, height=height, task=task)
    if not answer.ok:
        raise ExecutorError(f"the answer did not parse ({answer.status}: {answer.reason})")
    warning = None
    if task == "trace":
        if answer.trace is None:
            raise ExecutorError("the answer has no trace; use --task point for an affordance answer")
        lifted = lift_trace(answer.trace, scene, K, min_range)
        warning = None if lifted.converged else lifted.message
        if spacing_m is not None:
            path = densify(lifted.xyz, spacing_m=spacing_m)
        else:
            path = densify(lifted.xyz, n=max(samples or 50, len(lifted.xyz)))
    else:
        path = affordance_target(answer.box, answer.points, depth=scene, K=K).xyz[None, :]
    return ExecutedAnswer({"frame": "camera", "task": task, "waypoints": waypoints(path, orientation)}, warning)
