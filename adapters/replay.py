"""``replay``: score answers produced elsewhere (another harness, a paper's answer file).

The file is JSONL; each line carries an id (``id`` or ``question_id``) and the answer text
(``text``, ``answer``, ``prediction`` or ``response``), and optionally ``suite`` when several
suites share ids. The syntax and the coordinate convention of the answers must be given —
nothing is guessed. A RoboPoint answer file for Where2Place replays as it is::

    vabench run --model replay --suite where2place --model-arg path=robopoint.jsonl \\
        --model-arg syntax=tuples --model-arg convention=unit
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

from vabench import registry
from vabench.adapter import Adapter, AdapterError, OutputFormat, Prediction
from vabench.sample import Sample

__all__ = ["ReplayAdapter", "ID_KEYS", "TEXT_KEYS"]

ID_KEYS = ("id", "question_id")
TEXT_KEYS = ("text", "answer", "prediction", "response")


def _first(line: dict[str, Any], keys: tuple[str, ...]) -> Any:
    for k in keys:
        if line.get(k) is not None:
            return line[k]
    return None


class ReplayAdapter(Adapter):
    """Answers read from a JSONL file, matched to samples by id."""

    tasks: ClassVar[frozenset[str]] = frozenset({"point", "trace", "choice"})
    requires: ClassVar[str] = "path=FILE.jsonl, syntax=NAME and convention=NAME (model args)"

    def __init__(self, path: str | None = None, syntax: str | None = None, convention: str | None = None) -> None:
        missing = [f"--model-arg {k}=…" for k, v in (("path", path), ("syntax", syntax), ("convention", convention))
                   if not v]
        if missing:
            raise ValueError(
                f"replay needs {', '.join(missing)} (path: the JSONL answer file; syntax: one of "
                f"{', '.join(registry.names('syntax'))}; convention: one of {', '.join(registry.names('convention'))})"
            )
        try:
            registry.entry("syntax", str(syntax))
        except registry.UnknownName as exc:
            raise ValueError(f"{exc}; use --model-arg syntax=NAME (`vabench list syntax` describes each)") from None
        self.path = Path(str(path))
        self.format = OutputFormat.of(str(syntax), str(convention))  # unknown conventions list the known ones
        self._answers = self._read(self.path)
        if not self._answers:
            raise ValueError(f"replay file {self.path} is empty (no answer lines); give the JSONL file your other "
                             "harness wrote, one {\"id\": …, \"text\": …} object per line")

    @staticmethod
    def _read(path: Path) -> dict[tuple[str | None, str], str]:
        if not path.is_file():
            raise ValueError(f"replay file {path} does not exist; pass --model-arg path=FILE.jsonl")
        out: dict[tuple[str | None, str], str] = {}
        where: dict[tuple[str | None, str], int] = {}
        with open(path, encoding="utf-8") as fh:
            for lineno, text in enumerate(fh, 1):
                if not text.strip():
                    continue
                try:
                    line = json.loads(text)
                except ValueError as exc:
                    raise ValueError(f"{path}:{lineno}: not a JSON line ({exc})") from exc
                if not isinstance(line, dict):
                    raise ValueError(f"{path}:{lineno}: expected a JSON object per line")
                sid, answer = _first(line, ID_KEYS), _first(line, TEXT_KEYS)
                if sid is None or answer is None:
                    lacks = f"id ({' or '.join(ID_KEYS)})" if sid is None else f"answer text ({', '.join(TEXT_KEYS)})"
                    raise ValueError(f"{path}:{lineno}: the line has no {lacks}")
                suite = line.get("suite")
                key = (None if suite is None else str(suite), str(sid))
                if key in out:
                    raise ValueError(f"{path}:{lineno}: id {sid!r} already answered on line {where[key]}; "
                                     "keep one answer per id (add a 'suite' field when suites share ids)")
                out[key] = answer if isinstance(answer, str) else json.dumps(answer)
                where[key] = lineno
        return out

    def __len__(self) -> int:
        return len(self._answers)

    def output_format(self, sample: Sample) -> OutputFormat:
        return self.format

    def _key(self, sample: Sample) -> tuple[str | None, str] | None:
        """The file's key answering ``sample``: by (suite, id), then by id, then by its question_id."""
        ids = [sample.id]
        qid = sample.meta.get("question_id")
        if qid is not None and str(qid) != sample.id:
            ids.append(str(qid))
        for sid in ids:
            for key in ((sample.suite, sid), (None, sid)):
                if key in self._answers:
                    return key
        return None

    def lookup(self, sample: Sample) -> str | None:
        """The stored answer for ``sample``, or None when the file has none."""
        key = self._key(sample)
        return None if key is None else self._answers[key]

    def preflight(self, samples: Sequence[Sample]) -> list[str]:
        """Before the run (``samples``: every sample of the suites): stop when no line of the file
        answers any of them (a wrong file or suite); else count the lines that answer none, and
        list the first few of their ids."""
        used = {k for s in samples if (k := self._key(s)) is not None}
        unknown = [k for k in self._answers if k not in used]
        suites = ", ".join(sorted({s.suite for s in samples})) or "the suites chosen"
        shown = ", ".join(sid if suite is None else f"{suite}/{sid}" for suite, sid in unknown[:5])
        more = f" and {len(unknown) - 5} more" if len(unknown) > 5 else ""
        if not used:
            ids = ", ".join(s.id for s in samples[:3])
            raise ValueError(f"none of the {len(self._answers)} answers in {self.path} has the id of a sample of "
                             f"{suites} (the file has {shown}{more}; the suite has {ids}, …); check the file and --suite")
        if not unknown:
            return []
        return [f"replay: {len(unknown)} of {len(self._answers)} answers in {self.path} match no sample of {suites} "
                f"and are ignored: {shown}{more}"]

    async def predict(self, sample: Sample) -> Prediction:
        text = self.lookup(sample)
        if text is None:  # a rerun reads the same file: nothing a retry could change
            raise AdapterError(f"no answer in {self.path}", retryable=False)
        return Prediction(text=text)
