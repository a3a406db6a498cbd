"""The ``--judge …`` command-line options, shared by ``vabench judge`` and ``vabench run --judge``."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import UsageError
from ._prompt import load_prompt

if TYPE_CHECKING:  # the judge itself (runner, render, client) loads only when a judge runs
    from ._judge import JudgeResult, JudgeSpec

__all__ = ["add_judge_arguments", "spec_from_args", "judge_from_args", "describe"]


def add_judge_arguments(parser: argparse.ArgumentParser, *, required: bool = False) -> None:
    """Add ``--judge MODEL``, ``--judge-arg k=v``, ``--judge-prompt FILE``, ``--judge-samples K``,
    ``--judge-adapter NAME`` and ``--judge-concurrency N`` to ``parser``."""
    g = parser.add_argument_group("GPT-score judge (trace suites)")
    g.add_argument("--judge", required=required, metavar="MODEL",
                   help="judge model on an OpenAI-compatible endpoint (the paper used gpt-4.1)")
    g.add_argument("--judge-arg", action="append", default=[], metavar="K=V",
                   help="judge adapter argument, e.g. base_url=http://host:8000/v1 api_key_env=MY_KEY (repeatable)")
    g.add_argument("--judge-prompt", metavar="FILE", help="your own judge prompt; must contain {instruction}")
    g.add_argument("--judge-samples", type=int, default=1, metavar="K",
                   help="replies per trace, averaged; their spread is reported (default 1)")
    g.add_argument("--judge-adapter", default="openai", metavar="NAME", help="adapter that reaches the judge (default openai)")
    g.add_argument("--judge-concurrency", type=int, default=4, metavar="N", help="judge requests in flight (default 4)")


def spec_from_args(args: argparse.Namespace, *, cache: bool = True) -> JudgeSpec | None:
    """The `JudgeSpec` the options describe, or None without ``--judge``; bad options → UsageError."""
    if not getattr(args, "judge", None):
        return None
    from ..runner import SetupError, parse_model_args
    from ._judge import JudgeSpec

    try:
        judge_args = parse_model_args(args.judge_arg or [])
        prompt = load_prompt(args.judge_prompt)
        return JudgeSpec(model=args.judge, args=judge_args, adapter=args.judge_adapter, prompt=prompt,
                         samples=args.judge_samples, concurrency=args.judge_concurrency, cache=cache)
    except (SetupError, ValueError) as exc:
        raise UsageError(str(exc).replace("--model-arg", "--judge-arg")) from exc


def judge_from_args(args: argparse.Namespace, run_dir: str | Path, *, cache: bool = True,
                    data_dir: str | Path | None = None, suites: Any = None) -> JudgeResult | None:
    """Judge ``run_dir`` as the options say (None without ``--judge``); for ``vabench run --judge``."""
    spec = spec_from_args(args, cache=cache)
    if spec is None:
        return None
    from ..errors import RunLogError, SetupError, SuiteLoadError
    from ._judge import judge_run

    try:
        return judge_run(run_dir, spec, suites=suites, data_dir=data_dir)
    except (RunLogError, SuiteLoadError, SetupError, ValueError) as exc:
        raise UsageError(str(exc)) from exc


def describe(result: JudgeResult) -> str:
    """A few lines for the terminal: per suite the GPT score with its interval and the counts."""
    k = result.header["samples"]
    lines = [f"judge {result.header['model']} (prompt sha256 {result.header['prompt_sha256'][:12]}…, "
             f"{k} {'reply' if k == 1 else 'replies'} per trace)"]
    for suite, blocks in result.summary.items():
        b, c = blocks["gpt_score"], result.counts[suite]
        score = "—" if b["value"] is None else f"{b['value']:.2f} [{b['ci_low']:.2f}, {b['ci_high']:.2f}]"
        spread = result.header["mean_spread"].get(suite)
        extra = f", mean spread {spread:.2f}" if spread is not None and result.header["samples"] > 1 else ""
        lines.append(f"  {suite}: gpt_score {score} n={b['n']}; unscored {c['unscored']}, errors {c['errors']}, "
                     f"no trace {c['no_trace']}, cached replies {c['cached_replies']}/{c['replies']}{extra}")
    from ..runner import format_reasons, top_reasons

    reasons = top_reasons(r["error"] for row in result.rows for r in row["replies"] if r.get("error"))
    if reasons:
        lines.append(f"top failure reasons:\n{format_reasons(reasons)}")
    return "\n".join(lines)
