"""Reading what leaderboards are built from: run headers (``run.json`` only) and reported numbers."""

from __future__ import annotations

import importlib.resources
import json
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["RunHeader", "find_runs", "read_headers", "load_reference", "load_runs", "REFERENCE_DIR"]

#: The published numbers shipped with vabench (annotations/reference/*.json).
REFERENCE_DIR = Path(str(importlib.resources.files("vabench.annotations"))) / "reference"


@dataclass(frozen=True)
class RunHeader:
    """One run as a leaderboard sees it: folder, header and the label its rows carry."""

    path: Path
    header: dict[str, Any]
    label: str

    @property
    def summary(self) -> dict[str, dict[str, Any]]:
        return dict(self.header.get("summary") or {})

    @property
    def breakdown(self) -> dict[str, dict[str, Any]]:
        return dict(self.header.get("breakdown") or {})

    @property
    def protocol(self) -> str:
        return str((self.header.get("protocol") or {}).get("name") or "")


def find_runs(paths_or_dir: str | os.PathLike[str] | Iterable[str | os.PathLike[str]]) -> list[Path]:
    """Run folders: each given folder holding ``run.json``, or every such folder below it."""
    items = [paths_or_dir] if isinstance(paths_or_dir, (str, os.PathLike)) else list(paths_or_dir)
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if (p / "run.json").is_file():
            out.append(p)
        elif p.is_dir():
            out.extend(sorted(h.parent for h in p.rglob("run.json")))
        else:
            raise FileNotFoundError(f"{p} is neither a run folder (with run.json) nor a folder of runs")
    return list(dict.fromkeys(out))


def _folder_names(paths: list[Path]) -> list[str]:
    """Each run folder's name, with as many parent folders as it takes to tell them apart
    (``runs/demo/oracle`` and ``runs/oracle`` become ``demo/oracle`` and ``runs/oracle``)."""
    parts = [p.resolve().parts for p in paths]
    depth = [1] * len(paths)
    while True:
        names = ["/".join(pp[-d:]) for pp, d in zip(parts, depth, strict=True)]
        clashes = [i for i, n in enumerate(names) if names.count(n) > 1 and depth[i] < len(parts[i])]
        if not clashes:
            return names
        for i in clashes:
            depth[i] += 1


def _label(given: str | None, folder: str, model: str) -> str:
    """A row's label: the ``--label`` given at run time, else the folder name; the model is
    added when the label does not already say it, so every row names what was measured."""
    label = given or folder
    return label if model in label else f"{label} ({model})"


def read_headers(paths_or_dir: Any) -> list[RunHeader]:
    """Headers of the runs found (see `find_runs`), each labelled by its ``--label`` or its
    folder name; two runs never share a label (clashes get their folder added)."""
    from ..render import run_label
    from ..runner import read_header

    runs = [(p, read_header(p)) for p in find_runs(paths_or_dir)]
    if not runs:
        given = [paths_or_dir] if isinstance(paths_or_dir, (str, os.PathLike)) else list(paths_or_dir)
        raise FileNotFoundError(f"no run folders (with run.json) under {', '.join(str(p) for p in given)}; "
                                "give the folders `vabench run --out DIR` wrote")
    folders = _folder_names([p for p, _ in runs])
    labels = [_label(h.get("label"), f, run_label(h)) for (_, h), f in zip(runs, folders, strict=True)]
    out = []
    for (path, header), label, folder in zip(runs, labels, folders, strict=True):
        if labels.count(label) > 1:  # the same --label on two runs
            label = f"{label} [{folder}]"
        out.append(RunHeader(path, header, label))
    return out


def load_reference(folder: str | Path | None = None) -> list[dict[str, Any]]:
    """Every reported row of ``annotations/reference/*.json`` with the file's ``source``."""
    root = Path(folder) if folder is not None else REFERENCE_DIR
    rows: list[dict[str, Any]] = []
    for file in sorted(root.glob("*.json")):
        data = json.loads(file.read_text(encoding="utf-8"))
        for row in data.get("rows", []):
            if not isinstance(row, Mapping) or not {"model", "suite", "metric", "value"} <= set(row):
                raise ValueError(f"{file}: a row needs model, suite, metric and value; got {row!r}")
            rows.append({"source": data.get("source", file.stem), "subtask": None, **row, "file": file.name})
    return rows


def _block_rows(run: RunHeader, suite: str, subtask: str | None, blocks: Mapping[str, Any]) -> list[dict[str, Any]]:
    out = []
    for metric, b in blocks.items():
        if not isinstance(b, Mapping) or "value" not in b:
            continue
        out.append({
            "run_dir": str(run.path), "label": run.label, "kind": "measured",
            "model": (run.header.get("adapter") or {}).get("name"), "protocol": run.protocol,
            "status": run.header.get("status"), "suite": suite, "subtask": subtask, "metric": metric,
            "value": b.get("value"), "ci_low": b.get("ci_low"), "ci_high": b.get("ci_high"), "n": b.get("n"),
        })
    return out


def load_runs(paths_or_dir: Any, *, breakdown: bool = True, reported: bool = False, per_sample: bool = False,
              raw: bool = False) -> Any:
    """A pandas DataFrame with one row per run × suite × metric (and × subtask when ``breakdown``),
    read from run headers only; ``reported=True`` appends the published numbers (kind ``reported``).

    ``per_sample=True`` gives instead one row per run × sample, read from the sample logs: the
    run's ``run_dir``, ``label``, ``model`` and ``protocol``, then the columns of
    `vabench.api.samples_frame` (the model's ``raw`` answers too with ``raw=True``)."""
    import pandas as pd

    if per_sample:
        if reported:
            raise ValueError("published numbers have no per-sample rows: use reported=True without per_sample")
        return _sample_rows(paths_or_dir, raw=raw)
    rows: list[dict[str, Any]] = []
    for run in read_headers(paths_or_dir):
        for suite, blocks in run.summary.items():
            rows.extend(_block_rows(run, suite, None, blocks))
        if breakdown:
            for suite, subs in run.breakdown.items():
                for sub, blocks in subs.items():
                    rows.extend(_block_rows(run, suite, str(sub), blocks))
    if reported:
        for r in load_reference():
            rows.append({"run_dir": None, "label": f"{r['model']} (reported)", "kind": "reported", "model": r["model"],
                         "protocol": None, "status": None, "suite": r["suite"], "subtask": r.get("subtask"),
                         "metric": r["metric"], "value": r["value"], "ci_low": None, "ci_high": None, "n": None})
    cols = ["run_dir", "label", "kind", "model", "protocol", "status", "suite", "subtask", "metric",
            "value", "ci_low", "ci_high", "n"]
    frame = pd.DataFrame(rows, columns=cols)
    return frame.astype({"value": "float64", "ci_low": "float64", "ci_high": "float64", "n": "Int64"})


def _sample_rows(paths_or_dir: Any, *, raw: bool) -> Any:
    import pandas as pd

    from ..api import load_run, samples_frame

    frames = []
    for run in read_headers(paths_or_dir):
        ident = {"run_dir": str(run.path), "label": run.label, "model": (run.header.get("adapter") or {}).get("name"),
                 "protocol": run.protocol}
        frames.append(samples_frame(load_run(run.path), raw=raw, columns=ident))
    return pd.concat(frames, ignore_index=True)
