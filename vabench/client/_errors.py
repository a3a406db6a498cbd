"""Client errors and secret redaction: what failed, what to try, and never the API key.

The error types live in `vabench.errors` with every other user-facing error."""

from __future__ import annotations

from collections.abc import Iterable

from .._secrets import redact_text
from ..errors import ClientError, EndpointUnreachable

__all__ = ["ClientError", "EndpointUnreachable", "redact"]


def redact(text: str, secrets: Iterable[str | None] = (), *, patterns: bool = True) -> str:
    """``text`` with every known secret (in any case), bearer token, key-like string and URL
    credential replaced by ``***`` (see `vabench._secrets`)."""
    return redact_text(text, secrets, patterns=patterns)
