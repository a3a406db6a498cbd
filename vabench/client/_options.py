"""`ClientOptions`: the transport settings of a `ChatClient`, built from flat model arguments."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ._endpoints import BreakerPolicy
from ._retry import RetryPolicy

__all__ = ["ClientOptions", "SIDECAR_FROM", "TRANSPORTS"]

#: How requests are sent: "sidecar" from a second process (`vabench.client._sidecar`), "inline"
#: on the caller's event loop, "auto" the sidecar from `SIDECAR_FROM` requests in flight on.
TRANSPORTS = ("auto", "sidecar", "inline")
#: Requests in flight from which "auto" sends them from the sidecar. Measured on two cores
#: against the loopback server (docs/http-client.md): at 256 the sidecar's runs were 10 % faster
#: (9 of 10 pairs), at 128 3.5 % (5 of 6), at 64 no faster (1 % slower, 2 of 6) for 0.2 ms more
#: CPU per request; below it the loop has time to spare and a second process only costs more.
SIDECAR_FROM = 128


@dataclass(frozen=True)
class ClientOptions:
    """Transport settings: none of them changes an answer, so none is part of the cache key."""

    connect_timeout: float = 10.0
    read_timeout: float = 120.0
    probe_timeout: float = 5.0
    max_in_flight: int = 256  # per endpoint; the runner's --concurrency is the usual bound
    retry: RetryPolicy = field(default_factory=RetryPolicy)
    breaker: BreakerPolicy = field(default_factory=BreakerPolicy)
    transport: str = "auto"  # one of TRANSPORTS

    def __post_init__(self) -> None:
        if self.transport not in TRANSPORTS:
            raise ValueError(f"transport={self.transport!r}: choose one of {', '.join(TRANSPORTS)}")

    @classmethod
    def from_args(cls, **args: Any) -> ClientOptions:
        """Build from flat model-args (``timeout``, ``max_retries``, ``backoff_base`` …)."""
        retry_keys = {"max_attempts": "max_attempts", "backoff_base": "backoff_base", "backoff_cap": "backoff_cap",
                      "max_retry_after": "max_retry_after", "retry_budget": "budget"}
        breaker_keys = {"breaker_threshold": "threshold", "breaker_cooldown": "cooldown",
                        "breaker_cooldown_cap": "cooldown_cap", "give_up_after": "give_up_after"}
        known = set(retry_keys) | set(breaker_keys) | {"timeout", "connect_timeout", "read_timeout", "probe_timeout",
                                                        "max_retries", "max_in_flight", "transport"}
        unknown = set(args) - known
        if unknown:
            raise ValueError(f"unknown client options {sorted(unknown)}; known: {', '.join(sorted(known))}")
        retry = {v: float(args[k]) for k, v in retry_keys.items() if k in args and k != "max_attempts"}
        if "max_attempts" in args:
            retry["max_attempts"] = int(args["max_attempts"])
        if "max_retries" in args:
            retry["max_attempts"] = int(args["max_retries"]) + 1
        breaker = {v: (int if v == "threshold" else float)(args[k]) for k, v in breaker_keys.items() if k in args}
        read = args.get("read_timeout", args.get("timeout", cls.read_timeout))
        return cls(
            connect_timeout=float(args.get("connect_timeout", cls.connect_timeout)),
            read_timeout=float(read),
            probe_timeout=float(args.get("probe_timeout", cls.probe_timeout)),
            max_in_flight=int(args.get("max_in_flight", cls.max_in_flight)),
            retry=RetryPolicy(**retry),
            breaker=BreakerPolicy(**breaker),
            transport=str(args.get("transport", cls.transport)),
        )
