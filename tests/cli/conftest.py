"""Fixtures of the end-to-end CLI tests."""

from __future__ import annotations

import pytest


@pytest.fixture
def mini_suites() -> list[str]:
    """The names of the bundled mini suites: every run test reads the real package data, so a
    wheel or a checkout that lost annotations/mini/ fails here instead of testing stand-ins."""
    return ["mini-point", "mini-trace", "mini-spatial"]
