"""Re-scoring a run under another protocol from its stored answers, without calling the model."""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from ..protocols import Protocol, get_protocol
from ._header import now_iso
from ._log import (
    DERIVED_FILES,
    HEADER_NAME,
    SAMPLES_NAME,
    Record,
    dumps_line,
    holds_run,
    read_run,
    write_json_atomic,
    write_text_atomic,
)
from ._resolve import IN_MEMORY_VERSION, SetupError
from ._score import carry_derived, rescore_record, results

__all__ = ["rescore", "write_records"]


def write_records(path: Path, records: list[Record]) -> None:
    """Replace ``samples.jsonl`` with ``records``, atomically (temp file + os.replace)."""
    write_text_atomic(path, lambda fh: fh.writelines(dumps_line(r.to_json()) + "\n" for r in records))


def _load_suites(header: dict[str, Any], data_dir: str | Path | None) -> dict[str, dict[str, Any]]:
    from .. import suites

    where = data_dir if data_dir is not None else header.get("data_dir")
    out: dict[str, dict[str, Any]] = {}
    for entry in header.get("suites", []):
        source = entry.get("source") or entry["name"]
        if entry.get("version") == IN_MEMORY_VERSION:
            raise SetupError(
                f"suite {entry['name']!r} of this run was made of Sample objects in Python, so no file holds its "
                "ground truth to re-score against; re-score it in Python: vabench.score_sample(sample, record.raw, "
                "PROTOCOL, output_format=record.format) for each record of vabench.api.load_run(RUN_DIR)"
            )
        try:
            loaded = suites.load_suite(source, data_dir=where)
        except suites.SuiteNotFound as exc:
            raise SetupError(f"{exc}; re-scoring needs the suite's ground truth (pass --data-dir)") from exc
        change = suites.identity_change(entry, loaded) if entry.get("content_hash") else "it has no content hash"
        if change:
            raise SetupError(
                f"suite {entry['name']!r} changed since the run: {change}; re-scoring would mix data versions — "
                "re-run the model instead"
            )
        out[entry["name"]] = {s.id: s for s in loaded.samples}
    return out


def rescore(
    run_dir: str | Path,
    protocol: str | Protocol,
    out_dir: str | Path | None = None,
    *,
    data_dir: str | Path | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Re-score every stored answer of ``run_dir`` under ``protocol``; write the result to
    ``out_dir`` (a new run folder; one that holds another run only with ``overwrite``) or in
    place, and return the new header. Judge and execution results are kept."""
    proto = get_protocol(protocol)
    run = read_run(run_dir)
    target = Path(out_dir) if out_dir is not None else Path(run_dir)
    same = target.resolve() == Path(run_dir).resolve()
    if not same and holds_run(target) and not overwrite:
        raise SetupError(f"{target} already holds a run; give --out NEW_DIR, or add --overwrite to replace it")
    samples = _load_suites(run.header, data_dir)
    box_sampling = (run.header.get("adapter") or {}).get("box_sampling")
    new: list[Record] = []
    for rec in run.records:
        sample = samples.get(rec.suite, {}).get(rec.id)
        if sample is None:
            raise SetupError(f"sample {rec.suite}/{rec.id} of {run_dir} is not in the suite any more; re-run instead")
        new.append(rescore_record(rec, sample, proto, box_sampling))
    target.mkdir(parents=True, exist_ok=True)
    header = dict(run.header)
    header.pop("breakdown", None)
    header.update(results(new, proto))
    carry_derived(run.header, header)  # the judge's and the executor's results do not depend on it
    header["protocol"] = proto.to_json()
    header["rescored_at"] = now_iso()
    if not same:
        header["rescored_from"] = str(Path(run_dir))
        for name in DERIVED_FILES:  # the per-sample rows behind the carried judge results
            src = Path(run_dir) / name
            if src.is_file():
                shutil.copyfile(src, target / name)
            else:
                (target / name).unlink(missing_ok=True)
    write_records(target / SAMPLES_NAME, new)
    write_json_atomic(target / HEADER_NAME, header)
    return header
