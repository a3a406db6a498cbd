"""Errors raised by suite loaders: a missing data folder, and a malformed annotation.

Both live in `vabench.errors` with every other user-facing error; this module keeps the names
the suite loaders import."""

from __future__ import annotations

from ..errors import AnnotationError, SuiteNotFound

__all__ = ["SuiteNotFound", "AnnotationError"]
