"""``vabench train dinov2-predictor``: train the DINOv2 Predictor baseline and write a checkpoint.

torch is imported only inside :func:`run`, so ``vabench --help`` works without the extra.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from . import EXIT_FAILED, EXIT_OK, UsageError

__all__ = ["HELP", "add_arguments", "run", "compared_to_center", "MODELS", "DEFAULT_EVAL_SUITES"]

HELP = "train a model that ships with vabench (the DINOv2 Predictor baseline) and write a checkpoint"
MODELS = ("dinov2-predictor",)
#: Suite scored after training when --eval-suite is not given (per task).
DEFAULT_EVAL_SUITES = {"trace": "mini-trace", "point": "mini-point"}
_INSTALL = 'pip install "vabench[torch]" (on a CPU-only machine first `pip install torch==2.13.0`)'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", choices=MODELS, help="what to train")
    parser.add_argument(
        "--suite", action="append", default=None, help="training suite, name or folder; repeat to train on several (default: mini-train)"
    )
    parser.add_argument("--out", required=True, type=Path, help="checkpoint folder to write")
    parser.add_argument("--task", choices=("trace", "point"), default="trace", help="what the model predicts")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--epochs", type=int, default=None, help="passes over the training split (default 40)")
    parser.add_argument("--batch-size", type=int, default=None, help="default 64")
    parser.add_argument("--lr", type=float, default=None, help="peak AdamW learning rate (default 3e-4)")
    parser.add_argument("--device", default="cpu", help="cpu or cuda")
    parser.add_argument("--threads", type=int, default=2, help="torch CPU threads (default 2)")
    parser.add_argument("--val-fraction", type=float, default=None, help="held-out share for validation (0.1)")
    parser.add_argument("--limit", type=int, default=None, help="train on the first N items only (quick checks)")
    parser.add_argument("--no-augment", action="store_true", help="turn off the label-preserving augmentation")
    parser.add_argument("--source", choices=("tiny", "hf"), default="tiny", help="encoders: tiny (from scratch) or hf")
    parser.add_argument("--vision", default=None, help="hf: local DINOv2 folder (e.g. dinov2-base)")
    parser.add_argument("--text", default=None, help="hf: local T5 folder (e.g. t5-base); kept frozen")
    parser.add_argument(
        "--eval-suite",
        default=None,
        help="suite scored after training against the center baseline (default: mini-trace / mini-point; 'none' skips)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def _samples(name: str) -> list[Any]:
    from ..suites import load_suite

    return list(load_suite(name).samples)


def _options(args: argparse.Namespace) -> dict[str, Any]:
    given = {
        "seed": args.seed,
        "epochs": args.epochs,
        "batch_size": args.batch_size,
        "lr": args.lr,
        "device": args.device,
        "threads": args.threads,
        "val_fraction": args.val_fraction,
        "augment": not args.no_augment,
        "progress": not args.quiet,
    }
    return {k: v for k, v in given.items() if v is not None}


def _suites(args: argparse.Namespace) -> list[str]:
    return args.suite or ["mini-train"]


def _command(args: argparse.Namespace) -> str:
    parts = ["vabench", "train", args.model]
    for suite in _suites(args):
        parts += ["--suite", suite]
    parts += ["--task", args.task, "--out", str(args.out)]
    for flag in ("seed", "epochs", "batch_size", "lr", "limit"):
        value = getattr(args, flag)
        if value is not None:
            parts += [f"--{flag.replace('_', '-')}", str(value)]
    if args.source != "tiny":
        parts += ["--source", args.source, "--vision", str(args.vision), "--text", str(args.text)]
    return shlex.join(parts)


def _test_report(model: Any, task: str, suite: str, seed: int) -> dict[str, Any]:
    from vabench.adapters.dinov2_predictor.evaluate import (
        center_pixels,
        predict_pixels,
        sample_scores,
        summarize,
    )

    samples = [s for s in _samples(suite) if s.task == task]
    if not samples:
        raise UsageError(f"--eval-suite {suite} has no {task} items; name another or pass --eval-suite none")
    ours = sample_scores(samples, predict_pixels(model, samples), task)
    center = sample_scores(samples, [center_pixels(s, model.config.num_queries) for s in samples], task)
    report: dict[str, Any] = {"suite": suite, "n": len(samples), "model": summarize(ours, seed), "center": summarize(center, seed)}
    if task == "trace":
        report["mae_reduction_vs_center"] = round(1.0 - float(ours["mae"].mean() / center["mae"].mean()), 4)
    return report


def _print_report(report: dict[str, Any]) -> None:
    print(f"\n{report['suite']} ({report['n']} items), mean [95% bootstrap CI]:")
    for who in ("model", "center"):
        cells = [f"{k} {v['value']:.2f} [{v['ci_low']:.2f}, {v['ci_high']:.2f}]" for k, v in report[who].items()]
        print(f"  {'dinov2-predictor' if who == 'model' else 'center':18s} " + "   ".join(cells))
    if "mae_reduction_vs_center" in report:
        print("  " + compared_to_center(report["mae_reduction_vs_center"]))


def compared_to_center(reduction: float) -> str:
    """The MAE against the centre baseline in plain words (``reduction`` = 1 − ours / centre)."""
    pct = abs(100 * reduction)
    if pct < 0.05:
        return "MAE the same as the center baseline's: the model has learned nothing the image centre does not give"
    if reduction > 0:
        return f"MAE {pct:.1f}% lower than the center baseline's (better)"
    return f"MAE {pct:.1f}% higher than the center baseline's: worse than always answering the image centre"


def run(args: argparse.Namespace) -> int:
    try:
        import torch  # noqa: F401

        from vabench.adapters.dinov2_predictor import PredictorConfig, TrainConfig, train
        from vabench.adapters.dinov2_predictor.checkpoint import write_manifest
    except ImportError as exc:
        print(f"vabench train: torch is not installed ({exc.name}); {_INSTALL}", file=sys.stderr)
        return EXIT_FAILED
    if args.out.exists() and any(args.out.iterdir()) and not (args.out / "manifest.json").is_file():
        raise UsageError(f"--out {args.out} exists and is not a checkpoint folder; name a new or empty folder")
    try:
        config = PredictorConfig(task=args.task, source=args.source, vision_path=args.vision, text_path=args.text)
        options = TrainConfig(**_options(args))
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise UsageError("--device cuda asked for, but torch sees no CUDA GPU; use --device cpu")
    samples = [s for name in _suites(args) for s in _samples(name)]
    samples = samples[: args.limit] if args.limit else samples
    from vabench.adapters.dinov2_predictor.training import planned_steps

    n_task = sum(1 for s in samples if s.task == args.task)
    if n_task >= 2:
        n_train, steps = planned_steps(n_task, options)
        print(f"training {args.model} ({args.task}, {args.source} encoders, {args.device}) on {n_train} items: "
              f"{steps} steps ({options.epochs} epoch{'s' if options.epochs != 1 else ''} of {steps // options.epochs} batches of {options.batch_size}); "
              "the time per step is measured on the first steps", file=sys.stderr, flush=True)
    try:
        result = train(samples, config, options, args.out, suite="+".join(_suites(args)))
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    manifest = dict(result.manifest, command=_command(args))
    eval_suite = args.eval_suite or DEFAULT_EVAL_SUITES[args.task]
    if eval_suite.lower() != "none":
        manifest["test"] = _test_report(result.model, args.task, eval_suite, args.seed)
        _print_report(manifest["test"])
    write_manifest(args.out, manifest)
    val = ", ".join(f"{k} {v:.2f}" for k, v in result.validation.items())
    print(f"wrote {args.out} ({val}; {result.seconds:.0f} s)")
    return EXIT_OK
