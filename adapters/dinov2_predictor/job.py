"""A training job end to end: load the training suites, train, score the model against the
centre baseline on a test suite, and write the checkpoint with its manifest.

What ``vabench train dinov2-predictor`` runs, callable from Python as ``run_job(TrainJob(...))``.
This module imports no torch itself; `run_job` does, and fails with the ``pip install``
command when it is missing.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from vabench.errors import UsageError

from .config import INSTALL_HINT, PredictorConfig, TrainConfig

__all__ = [
    "DEFAULT_EVAL_SUITES",
    "DEFAULT_TRAIN_SUITES",
    "JobResult",
    "TrainJob",
    "compared_to_center",
    "load_samples",
    "run_job",
    "test_report",
]

#: Suites trained on when a job names none.
DEFAULT_TRAIN_SUITES: tuple[str, ...] = ("mini-train",)
#: Suite scored after training when the job names none (per task).
DEFAULT_EVAL_SUITES = {"trace": "mini-trace", "point": "mini-point"}


@dataclass(frozen=True)
class TrainJob:
    """What to train and where: the model's ``config`` (its task and encoders), the training
    ``options``, the ``suites`` trained on (only their first ``limit`` items when given) and the
    checkpoint folder ``out``. ``eval_suite`` is scored afterwards against the centre baseline
    (None: the task's default in `DEFAULT_EVAL_SUITES`; ``"none"`` skips it). ``command`` is
    recorded in the manifest, so a checkpoint says how to make it again."""

    out: Path
    config: PredictorConfig = field(default_factory=PredictorConfig)
    options: TrainConfig = field(default_factory=TrainConfig)
    suites: tuple[str, ...] = DEFAULT_TRAIN_SUITES
    limit: int | None = None
    eval_suite: str | None = None
    command: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "out", Path(self.out))
        object.__setattr__(self, "suites", tuple(self.suites) or DEFAULT_TRAIN_SUITES)

    @property
    def scored_on(self) -> str | None:
        """The suite scored after training, or None when the job skips that step."""
        name = self.eval_suite or DEFAULT_EVAL_SUITES[self.config.task]
        return None if name.lower() == "none" else name


@dataclass(frozen=True)
class JobResult:
    """What a job wrote: the checkpoint folder, its ``manifest`` (with the ``test`` report when a
    suite was scored), the validation metrics and the training time in seconds."""

    out: Path
    manifest: dict[str, Any]
    validation: dict[str, float]
    seconds: float

    @property
    def test(self) -> dict[str, Any] | None:
        return self.manifest.get("test")


def load_samples(name: str) -> list[Any]:
    """The samples of the suite ``name`` (a registered name or a folder)."""
    from vabench.suites import load_suite

    return list(load_suite(name).samples)


def _check_out(out: Path) -> None:
    if out.exists() and any(out.iterdir()) and not (out / "manifest.json").is_file():
        raise UsageError(f"--out {out} exists and is not a checkpoint folder; name a new or empty folder")


def _torch() -> Any:
    try:
        import torch
    except ImportError as exc:
        raise ImportError(f"torch is not installed ({exc.name}); {INSTALL_HINT}") from exc
    return torch


def run_job(job: TrainJob) -> JobResult:
    """Train as ``job`` says and write the checkpoint; the plan (items, steps) is said on stderr
    first. Bad settings raise `UsageError`; a missing torch raises ImportError with the install
    command."""
    torch = _torch()
    from .checkpoint import write_manifest
    from .training import planned_steps, train

    _check_out(job.out)
    if job.options.device.startswith("cuda") and not torch.cuda.is_available():
        raise UsageError("--device cuda asked for, but torch sees no CUDA GPU; use --device cpu")
    samples = [s for name in job.suites for s in load_samples(name)]
    samples = samples[: job.limit] if job.limit else samples
    task, options = job.config.task, job.options
    n_task = sum(1 for s in samples if s.task == task)
    if n_task >= 2:
        n_train, steps = planned_steps(n_task, options)
        print(f"training dinov2-predictor ({task}, {job.config.source} encoders, {options.device}) on {n_train} "
              f"items: {steps} steps ({options.epochs} epoch{'s' if options.epochs != 1 else ''} of "
              f"{steps // options.epochs} batches of {options.batch_size}); the time per step is measured on the "
              "first steps", file=sys.stderr, flush=True)
    try:
        result = train(samples, job.config, options, job.out, suite="+".join(job.suites))
    except ValueError as exc:
        raise UsageError(str(exc)) from exc
    manifest = dict(result.manifest, command=job.command) if job.command else dict(result.manifest)
    if job.scored_on is not None:
        manifest["test"] = test_report(result.model, task, job.scored_on, options.seed)
    write_manifest(job.out, manifest)
    return JobResult(job.out, manifest, dict(result.validation), result.seconds)


def test_report(model: Any, task: str, suite: str, seed: int) -> dict[str, Any]:
    """The trained ``model`` and the centre baseline scored on the ``task`` items of ``suite``:
    per metric mean with a seeded bootstrap interval, and for traces the MAE reduction."""
    from .evaluate import center_pixels, predict_pixels, sample_scores, summarize

    samples = [s for s in load_samples(suite) if s.task == task]
    if not samples:
        raise UsageError(f"--eval-suite {suite} has no {task} items; name another or pass --eval-suite none")
    ours = sample_scores(samples, predict_pixels(model, samples), task)
    center = sample_scores(samples, [center_pixels(s, model.config.num_queries) for s in samples], task)
    report: dict[str, Any] = {"suite": suite, "n": len(samples), "model": summarize(ours, seed),
                              "center": summarize(center, seed)}
    if task == "trace":
        report["mae_reduction_vs_center"] = round(1.0 - float(ours["mae"].mean() / center["mae"].mean()), 4)
    return report


def compared_to_center(reduction: float) -> str:
    """The MAE against the centre baseline in plain words (``reduction`` = 1 − ours / centre)."""
    pct = abs(100 * reduction)
    if pct < 0.05:
        return "MAE the same as the center baseline's: the model has learned nothing the image centre does not give"
    if reduction > 0:
        return f"MAE {pct:.1f}% lower than the center baseline's (better)"
    return f"MAE {pct:.1f}% higher than the center baseline's: worse than always answering the image centre"
