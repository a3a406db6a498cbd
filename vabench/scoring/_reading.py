"""Reading a model's answer for scoring: output formats as the run log records them, and text
parsed in a format for one sample. One home for both the runner (as answers arrive) and
re-scoring (from stored raw text), so the same text always parses to the same answer."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .. import answers
from ..adapter import OutputFormat
from ..answer import Answer
from ..conventions import Convention
from ..sample import Sample

__all__ = ["as_format", "format_from_json", "format_json", "parse_text"]


def format_json(fmt: OutputFormat) -> dict[str, Any]:
    """``{"syntax", "convention", …params}`` of an output format, as a record keeps it."""
    return {"syntax": fmt.syntax, "convention": fmt.convention.name, **dict(fmt.convention.params)}


def format_from_json(data: Mapping[str, Any]) -> OutputFormat:
    """The `OutputFormat` of a record's ``format`` object (inverse of `format_json`)."""
    params = {k: v for k, v in data.items() if k not in ("syntax", "convention")}
    return OutputFormat(str(data["syntax"]), Convention.named(str(data["convention"]), **params))


def as_format(
    output_format: OutputFormat | Mapping[str, Any] | None = None,
    syntax: str | None = None,
    convention: str | Convention | None = None,
) -> OutputFormat:
    """One `OutputFormat` from what a caller has: an adapter's format, a record's ``format``
    object, or ``syntax`` plus ``convention`` (default ``pixel``)."""
    if output_format is not None:
        if syntax is not None or convention is not None:
            raise ValueError("give output_format= or syntax=/convention=, not both")
        if isinstance(output_format, OutputFormat):
            return output_format
        if isinstance(output_format, Mapping) and "syntax" in output_format and "convention" in output_format:
            return format_from_json(output_format)
        raise TypeError(f"output_format is {output_format!r}; give adapter.output_format(sample), a record's "
                        "format object ({'syntax': ..., 'convention': ...}), or syntax= and convention=")
    if syntax is None:
        raise ValueError("raw text needs its format to be read: pass output_format=adapter.output_format(sample), "
                         "or syntax= (fsd, tuples, json, molmo, gemini, choice) and convention= (default pixel)")
    return OutputFormat.of(syntax, convention if convention is not None else "pixel")


def parse_text(sample: Sample, text: str | None, fmt: OutputFormat) -> Answer:
    """Parse ``text`` as ``fmt`` for ``sample`` (raises only for a format or sample it cannot read)."""
    return answers.parse(
        text,
        syntax=fmt.syntax,
        convention=fmt.convention,
        width=sample.width,
        height=sample.height,
        task=sample.task,
        choices=sample.choices,
        letters=sample.letters or None,
    )
