"""A run drawn: one JPEG per sample, prediction and ground truth over the image, with a caption."""

from __future__ import annotations

import hashlib
import re
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

from ..runlog import JUDGE_NAME, judge_scores, load_run, run_label
from ._sample import render_sample

__all__ = ["JUDGE_NAME", "file_stem", "iter_render", "render_run", "run_label", "safe_name", "judge_scores"]

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def safe_name(text: str, limit: int = 80) -> str:
    """A file-name-safe form of ``text`` (ids and labels may hold any character)."""
    out = _UNSAFE.sub("_", str(text)).strip("._") or "_"
    return out[:limit]


def file_stem(text: str, limit: int = 80, *, hashed: bool = False) -> str:
    """A file name for ``text`` that no other text gets: ``text`` itself when it is already
    safe, else (or with ``hashed``) its `safe_name` plus a short hash of the original — ids
    ``a/b``, ``a_b`` and ``a b`` would otherwise all be ``a_b``."""
    text = str(text)
    safe = safe_name(text, limit)
    if safe == text and not hashed:
        return text
    digest = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:10]
    return f"{safe[: max(1, limit - 11)]}-{digest}"


def _unique_stems(texts: Iterable[str]) -> dict[str, str]:
    """`file_stem` of each text, hashed also where two stems differ only in case (``A``, ``a``)
    and would be one file on a case-insensitive file system."""
    stems = {t: file_stem(t) for t in texts}
    folded: dict[str, int] = {}
    for stem in stems.values():
        folded[stem.casefold()] = folded.get(stem.casefold(), 0) + 1
    return {t: file_stem(t, hashed=True) if folded[s.casefold()] > 1 else s for t, s in stems.items()}


def iter_render(
    run_dir: str | Path,
    out_dir: str | Path,
    limit: int | None = None,
    *,
    suites: Iterable[str] | None = None,
    data_dir: str | Path | None = None,
    quality: int = 82,
    max_side: int = 640,
) -> Iterator[tuple[Path, Any]]:
    """Draw a run's samples as `render_run` does, yielding ``(path, record)`` as each is written."""
    run = load_run(run_dir)
    by_suite = run.by_suite()
    wanted = list(suites) if suites is not None else list(by_suite)
    unknown = [s for s in wanted if s not in by_suite]
    if unknown:
        raise ValueError(f"run {run_dir} has no records of suite(s) {', '.join(unknown)}; it has {', '.join(by_suite) or 'none'}")
    chosen = {s: sorted(by_suite[s], key=lambda r: r.id)[: limit or None] for s in wanted}
    samples = run.samples(data_dir, [s for s, recs in chosen.items() if recs])
    judged = run.judge_rows()
    label = run_label(run.header)
    out = Path(out_dir)
    folders = _unique_stems(chosen)
    for suite, records in chosen.items():
        folder = out / folders[suite]
        folder.mkdir(parents=True, exist_ok=True)
        stems = _unique_stems(r.id for r in records)
        for rec in records:
            sample = samples.get((suite, rec.id))
            if sample is None:
                raise ValueError(f"suite {suite!r} no longer has sample {rec.id!r} that the run recorded; re-run the model")
            metrics = {k: v for k, v in rec.metrics.items() if k not in ("hits", "n_points")}
            j = judged.get((suite, rec.id))
            if j is not None and j.get("score") is not None:
                metrics["gpt_score"] = float(j["score"])
            image = render_sample(sample, rec.parsed, metrics, status=rec.status, reason=rec.reason, raw=rec.raw,
                                  model=label, max_side=max_side)
            path = folder / f"{stems[rec.id]}.jpg"
            image.save(path, format="JPEG", quality=quality)
            yield path, rec


def render_run(
    run_dir: str | Path,
    out_dir: str | Path,
    limit: int | None = None,
    *,
    suites: Iterable[str] | None = None,
    data_dir: str | Path | None = None,
) -> list[Path]:
    """Draw every sample of a run (the first ``limit`` by id per suite) into
    ``out_dir/<suite>/<id>.jpg`` (names made safe and distinct by `file_stem`); samples come from re-loading the suites the run names,
    matched to records by ``(suite, id)``. Returns the written paths."""
    return [p for p, _ in iter_render(run_dir, out_dir, limit, suites=suites, data_dir=data_dir)]
