"""``vabench execute``: the "doing" score of a run, or 3D waypoints for one answer (SPEC §8)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from vabench.metrics.catalog import EXEC_PREFIX as METRIC_PREFIX

from . import EXIT_FAILED, EXIT_OK, EXIT_PARTIAL, UsageError

__all__ = ["HELP", "add_arguments", "run", "execute_run", "print_execution", "read_intrinsics", "METRIC_PREFIX"]

HELP = "execute visual aids in 3D: a run's doing score (end error, success, clearance), or waypoints for one answer"



def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of both modes: ``RUN_DIR`` (score a run) or ``--image/--depth/--answer`` (one answer)."""
    parser.add_argument("run_dir", nargs="?", metavar="RUN_DIR", help="run folder (run.json + samples.jsonl) to score")
    parser.add_argument("--threshold", type=float, default=0.05, help="success when the end point is within this many metres (default 0.05)")
    parser.add_argument("--out", metavar="FILE", help="RUN_DIR mode: per-sample results as JSONL; single mode: waypoints JSON file")
    parser.add_argument("--data-dir", help="RUN_DIR mode: where the run's suites live (default: the run's own)")
    parser.add_argument("--min-range", type=float, default=0.05, help="no waypoint closer to the camera than this (m, default 0.05)")
    single = parser.add_argument_group("one answer (instead of RUN_DIR)")
    single.add_argument("--image", metavar="I", help="scene image (its size decodes the answer's coordinates)")
    single.add_argument("--depth", metavar="D", help="depth image (16-bit PNG, or .npy), aligned with the scene image")
    single.add_argument("--intrinsics", metavar="K.json", help='JSON 3x3 K, {"K": [[...]]} or {"fx", "fy", "cx", "cy"}')
    single.add_argument("--answer", metavar="TEXT", help="the model's answer text ('-' reads stdin)")
    single.add_argument("--syntax", default="fsd", help="answer syntax (default fsd)")
    single.add_argument("--convention", default="padded999", help="coordinate convention (default padded999)")
    single.add_argument("--task", choices=("trace", "point"), default="trace", help="trace → path; point → one target (default trace)")
    single.add_argument("--depth-scale", type=float, default=1000.0, help="raw depth units per metre (default 1000: mm)")
    dens = single.add_mutually_exclusive_group()
    dens.add_argument("--samples", type=int, default=None, help="densified path samples (default 50; at least the number of waypoints)")
    dens.add_argument("--spacing", type=float, default=None, help="densify with at most this spacing (m) instead")
    single.add_argument("--orientation", type=float, nargs=4, metavar=("QX", "QY", "QZ", "QW"), help="gripper quaternion (default top-down)")


def run(args: argparse.Namespace) -> int:
    """Dispatch on the mode the arguments name."""
    single = [a for a in ("image", "depth", "intrinsics", "answer") if getattr(args, a, None)]
    if args.run_dir and single:
        raise UsageError("give RUN_DIR or --image/--depth/--intrinsics/--answer, not both")
    if args.run_dir:
        return _run_dir_mode(args)
    if not single:
        raise UsageError("give a RUN_DIR to score, or --image I --depth D --intrinsics K.json --answer TEXT")
    missing = [f"--{a}" for a in ("image", "depth", "intrinsics", "answer") if not getattr(args, a, None)]
    if missing:
        raise UsageError(f"one-answer mode also needs {' '.join(missing)}")
    return _single_mode(args)


# -- one answer ---------------------------------------------------------------------------------
def read_intrinsics(path: str | Path) -> list[list[float]]:
    """K from a JSON file: a 3×3 list, ``{"K": [[...]]}`` / ``{"intrinsics": ...}``, or fx/fy/cx/cy."""
    from vabench.adapters.executor import ExecutorError, as_intrinsics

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


def _parse_answer(text: str, args: argparse.Namespace, width: int, height: int) -> Any:
    try:
        from vabench.answers import parse
    except ImportError as exc:
        raise UsageError(f"answer parsing is unavailable (vabench.answers: {exc}); reinstall vabench") from exc
    return parse(text, syntax=args.syntax, convention=args.convention, width=width, height=height, task=args.task)


def _single_mode(args: argparse.Namespace) -> int:
    from vabench.adapters.executor import (
        ExecutorError,
        affordance_target,
        densify,
        lift_trace,
        read_depth,
        waypoints,
    )
    from vabench.sample import ImageError, ImageRef

    try:
        width, height = ImageRef(path=Path(args.image)).size()
    except ImageError as exc:
        raise UsageError(str(exc)) from exc
    K = read_intrinsics(args.intrinsics)
    try:
        depth = read_depth(Path(args.depth), args.depth_scale)
    except ExecutorError as exc:
        raise UsageError(str(exc)) from exc
    if depth.shape != (height, width):
        raise UsageError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]} but the scene image is {width}x{height}; "
            "the depth must be registered to the colour image"
        )
    text = sys.stdin.read() if args.answer == "-" else args.answer
    answer = _parse_answer(text, args, width, height)
    if not answer.ok:
        print(f"vabench execute: the answer did not parse ({answer.status}: {answer.reason})", file=sys.stderr)
        return EXIT_FAILED
    try:
        if args.task == "trace":
            if answer.trace is None:
                raise ExecutorError("the answer has no trace; use --task point for an affordance answer")
            lifted = lift_trace(answer.trace, depth, K, args.min_range)
            if not lifted.converged:
                print(f"vabench execute: warning: {lifted.message}", file=sys.stderr)
            if args.spacing is not None:
                path = densify(lifted.xyz, spacing_m=args.spacing)
            else:
                path = densify(lifted.xyz, n=max(args.samples or 50, len(lifted.xyz)))
        else:
            path = affordance_target(answer.box, answer.points, depth=depth, K=K).xyz[None, :]
        result = {"frame": "camera", "task": args.task, "waypoints": waypoints(path, args.orientation)}
    except ExecutorError as exc:
        print(f"vabench execute: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    text_out = json.dumps(result, indent=2)
    if args.out:
        Path(args.out).write_text(text_out + "\n", encoding="utf-8")
    else:
        print(text_out)
    return EXIT_OK


# -- a run folder -------------------------------------------------------------------------------
def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def execute_run(run_dir: str | Path, threshold_m: float = 0.05, min_range: float = 0.05,
                data_dir: str | Path | None = None) -> dict[str, Any]:
    """Score every sample with depth and intrinsics, add ``exec_*`` metrics to ``run.json``.

    Returns ``summary`` ({suite: {metric: {...}}}), per-sample ``rows``, ``skipped``
    ({suite: reason} for suites or scenes that failed) and ``without_scene`` (suites with
    no depth and intrinsics, which have nothing to execute).
    For ``vabench run --execute`` and notebooks; the CLI prints what it returns.
    """
    from vabench.adapters.executor import (
        DoingOptions,
        ExecutorError,
        Scene,
        doing_score,
        has_scene,
        summarize,
    )
    from vabench.errors import RunLogError, SuiteLoadError
    from vabench.runlog import load_run

    try:
        run = load_run(run_dir)
    except RunLogError as exc:
        raise UsageError(str(exc)) from exc
    opts = DoingOptions(threshold_m=threshold_m, min_range=min_range)
    summary: dict[str, dict[str, Any]] = {}
    rows_out: list[dict[str, Any]] = []
    skipped: dict[str, str] = {}
    without_scene: list[str] = []
    for suite, records in sorted(run.by_suite().items()):
        try:
            samples = {sid: s for (_, sid), s in run.samples(data_dir, [suite]).items()}
        except SuiteLoadError as exc:  # a suite that cannot be loaded is reported, not fatal
            skipped[suite] = str(exc)
            continue
        rows = []
        for rec in sorted(records, key=lambda r: str(r.id)):  # intervals must not depend on completion order
            sample = samples.get(str(rec.id))
            if rec.status == "error" or sample is None or sample.task not in ("trace", "point") or not has_scene(sample):
                continue  # errors are retried on resume, not scored
            try:
                scene = Scene.from_sample(sample)
                row = doing_score(sample, rec.parsed or {"status": "empty"}, scene, opts)
            except ExecutorError as exc:  # the scene itself is broken: say so, do not score it
                skipped.setdefault(suite, f"sample {sample.id}: {exc}")
                continue
            rows.append(row)
            rows_out.append({"suite": suite, "id": sample.id, **{k: _clean(v) for k, v in row.items()}})
        if rows:
            summary[suite] = summarize(rows)
        elif suite not in skipped:
            without_scene.append(suite)
    if summary:
        _add_to_header(Path(run_dir), summary, opts)
    return {"summary": summary, "rows": rows_out, "skipped": skipped, "without_scene": without_scene}


def _add_to_header(run_dir: Path, summary: dict[str, Any], opts: Any) -> None:
    from vabench.adapters.executor import EXECUTION_INFO
    from vabench.runlog import update_header

    blocks = {suite: {METRIC_PREFIX + k: v for k, v in m.items()} for suite, m in summary.items()}
    execution = {
        "threshold_m": opts.threshold_m,
        "min_range_m": opts.min_range,
        "samples": opts.samples,
        "end_zone_m": opts.end_zone_m,
        "metrics": {m.name: m.to_json() for m in EXECUTION_INFO.values()},
    }
    update_header(run_dir, summary=blocks, execution=execution)


def _fmt(cell: dict[str, Any] | None, digits: int) -> str:
    if not cell or cell.get("value") is None:
        return "—"
    return f"{cell['value']:.{digits}f}"


def print_execution(result: dict[str, Any], threshold_m: float, run_dir: str | Path) -> None:
    """The executor's table per suite (what `execute_run` returns), for ``execute`` and ``run --execute``."""
    cols = [("executed", 1), ("success", 1), ("end_error_m", 3), ("min_clearance_m", 3), ("path_ratio", 2)]
    print(f"{'suite':<24}{'n':>6}" + "".join(f"{c:>17}" for c, _ in cols))
    for suite, metrics in result["summary"].items():
        n = metrics["executed"]["n"]
        print(f"{suite:<24}{n:>6}" + "".join(f"{_fmt(metrics.get(c), d):>17}" for c, d in cols))
    print(f"success = end point within {threshold_m:g} m of the goal; metrics added to {Path(run_dir) / 'run.json'}"
          if result["summary"] else "no sample could be scored")
    if result["without_scene"]:
        print(f"not executed (no depth and intrinsics): {', '.join(result['without_scene'])}")
    for suite, reason in result["skipped"].items():
        print(f"vabench execute: {suite}: {reason}", file=sys.stderr)


def _run_dir_mode(args: argparse.Namespace) -> int:
    if not args.threshold > 0:
        raise UsageError(f"--threshold must be a positive number of metres, got {args.threshold}")
    if args.out:
        from vabench.runlog import EXTENSION_FILES, HEADER_NAME, SAMPLES_NAME, holds_run

        target = Path(args.out)
        if target.is_dir() or (holds_run(target.parent) and target.name in (HEADER_NAME, SAMPLES_NAME, *EXTENSION_FILES)):
            raise UsageError(f"--out {args.out} would replace a run's file or a folder; name a new .jsonl file")
    result = execute_run(args.run_dir, threshold_m=args.threshold, min_range=args.min_range, data_dir=args.data_dir)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            for row in result["rows"]:
                fh.write(json.dumps(row) + "\n")
    print_execution(result, args.threshold, args.run_dir)
    if not result["summary"]:
        return EXIT_FAILED
    return EXIT_PARTIAL if result["skipped"] else EXIT_OK
