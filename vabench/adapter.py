"""The adapter interface: how a model is asked, and how its answer is to be read.

An adapter is thin (STYLE §5). It declares the tasks it supports and, per sample, the
output format of its answers (syntax + coordinate convention); it turns a `Sample` into a
`Prediction` (raw text, or structured aids for in-process regressors). Concurrency,
retries, caching, timeouts, progress and recording belong to the runner and the HTTP
client.
"""

from __future__ import annotations

import asyncio
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from .answer import Answer
from .conventions import Convention
from .errors import AdapterError
from .registry import Spec
from .sample import Sample

__all__ = ["Adapter", "AdapterError", "OutputFormat", "Prediction"]


@dataclass(frozen=True)
class OutputFormat:
    """How to read an answer: the syntax (``fsd``, ``tuples``, ``json``, ``molmo``, ``gemini``,
    ``choice``) and the coordinate convention of the numbers in it."""

    syntax: str
    convention: Convention

    @classmethod
    def of(cls, syntax: str, convention: str | Convention = "pixel") -> OutputFormat:
        return cls(syntax, Convention.named(convention))


@dataclass(frozen=True)
class Prediction:
    """What an adapter returns for one sample: raw ``text`` to parse, or an ``answer`` with
    aids already in original-image pixels; ``usage`` (token counts) and ``cached`` when known.
    ``request`` optionally records what was sent (prompt text, never secrets)."""

    text: str | None = None
    answer: Answer | None = None
    usage: Mapping[str, int] | None = None
    cached: bool = False
    request: Mapping[str, Any] | None = None
    extra: dict[str, Any] = field(default_factory=dict)


class Adapter(ABC):
    """Base class of every model adapter.

    Subclasses set ``tasks`` and implement :meth:`output_format` and :meth:`predict`.
    In-process models that batch set ``batch_size`` and override :meth:`predict_batch`.
    """

    #: Tasks this adapter can answer ("point", "trace", "choice").
    tasks: ClassVar[frozenset[str]] = frozenset()
    #: Samples the runner hands to :meth:`predict_batch` at once.
    batch_size: int = 1
    #: True when answers mostly wait on a server: the runner then parses and scores in a worker
    #: thread so that waiting requests keep being dispatched meanwhile.
    io_bound: ClassVar[bool] = False
    #: One line on what the adapter needs to run (shown by ``vabench models``).
    requires: ClassVar[str] = "nothing"
    #: Set by the registry: the name and arguments this adapter was built with.
    spec: Spec | None = None

    def supports(self, sample: Sample) -> bool:
        return sample.task in self.tasks

    @abstractmethod
    def output_format(self, sample: Sample) -> OutputFormat:
        """Syntax and convention of this adapter's answer for ``sample``."""

    @abstractmethod
    async def predict(self, sample: Sample) -> Prediction:
        """Answer one sample. Raise :class:`AdapterError` when the request failed."""

    async def predict_batch(self, samples: Sequence[Sample]) -> list[Prediction | BaseException]:
        """Answer several samples; a failed sample's slot holds its exception."""
        return list(await asyncio.gather(*(self.predict(s) for s in samples), return_exceptions=True))

    def preflight(self, samples: Sequence[Sample]) -> list[str]:
        """Look at the samples about to be asked, before the run: return notes for the user, or
        raise ``ValueError`` when the run cannot succeed (then it stops at once, nothing asked)."""
        return []

    def describe(self) -> dict[str, Any]:
        """JSON-ready identity for the run log (spec args with secrets already excluded)."""
        spec = self.spec.to_json() if self.spec else {"name": type(self).__name__, "args": {}}
        return spec

    async def aclose(self) -> None:  # noqa: B027 - optional hook, a no-op by default
        """Release connections or models."""
