"""Fixtures of the client's tests."""

from __future__ import annotations

import pytest

from vabench.client import ChatClient


@pytest.fixture(params=["sidecar", "inline"])
def each_transport(request, monkeypatch):
    """Run the test once with requests sent from the sidecar process and once from the
    event loop (whatever "auto" would choose): every reliability property holds for both."""
    sidecar = request.param == "sidecar"
    monkeypatch.setattr(ChatClient, "_sends_from_sidecar", lambda self, total: sidecar)
    return request.param
