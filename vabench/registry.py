"""One registry for every extension kind: suites, adapters, protocols (STYLE §3–4).

Entries are keyed by ``(kind, name)``. A target is either the object itself or a lazy
``"module:attr"`` string imported on first use, so the core never imports heavy packages
at start-up. Third-party packages add entries through the ``vabench.adapters`` and
``vabench.suites`` entry-point groups. Built objects remember their :class:`Spec`.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any

from .errors import UnknownName

__all__ = [
    "KINDS",
    "Entry",
    "Spec",
    "UnknownName",
    "register",
    "entry",
    "get",
    "build",
    "names",
    "suggest",
    "entries",
]

KINDS = ("suite", "adapter", "protocol")
_ENTRY_POINT_GROUPS = {"adapter": "vabench.adapters", "suite": "vabench.suites"}


@dataclass(frozen=True)
class Spec:
    """How an object was built: its kind, registered name and arguments (JSON-ready)."""

    kind: str
    name: str
    args: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"kind": self.kind, "name": self.name, "args": dict(self.args)}


@dataclass
class Entry:
    kind: str
    name: str
    target: Any  # object or "module:attr"
    description: str = ""
    info: dict[str, Any] = field(default_factory=dict)

    def load(self) -> Any:
        if isinstance(self.target, str):
            module, _, attr = self.target.partition(":")
            obj: Any = importlib.import_module(module)
            for part in attr.split(".") if attr else []:
                obj = getattr(obj, part)
            self.target = obj
        return self.target


_REGISTRY: dict[str, dict[str, Entry]] = {k: {} for k in KINDS}
_plugins_loaded: set[str] = set()
_builtins_loaded = False


def _check_kind(kind: str) -> None:
    if kind not in KINDS:
        raise ValueError(f"unknown registry kind {kind!r}; known kinds: {', '.join(KINDS)}")


def register(kind: str, name: str, target: Any = None, *, description: str = "", **info: Any):
    """Register ``target`` under ``(kind, name)``; usable as a decorator when target is None."""
    _check_kind(kind)

    def _do(obj: Any) -> Any:
        _REGISTRY[kind][name] = Entry(kind, name, obj, description, dict(info))
        return obj

    if target is None:
        return _do
    _do(target)
    return target


def _load_builtins() -> None:
    global _builtins_loaded
    if not _builtins_loaded:
        _builtins_loaded = True
        importlib.import_module("vabench._builtins")


def _load_plugins(kind: str) -> None:
    group = _ENTRY_POINT_GROUPS.get(kind)
    if group is None or kind in _plugins_loaded:
        return
    _plugins_loaded.add(kind)
    for ep in metadata.entry_points(group=group):
        if ep.name not in _REGISTRY[kind]:
            _REGISTRY[kind][ep.name] = Entry(kind, ep.name, ep.value, f"plugin ({ep.value})")


def entries(kind: str) -> dict[str, Entry]:
    _check_kind(kind)
    _load_builtins()
    _load_plugins(kind)
    return dict(sorted(_REGISTRY[kind].items()))


def names(kind: str) -> list[str]:
    return list(entries(kind))


def suggest(name: str, known: list[str]) -> list[str]:
    """The known names ``name`` was probably meant as: a match ignoring case, else the closest
    spelling difflib finds (``mini-pint`` → ``mini-point``) and the names it begins (``fsd`` →
    ``fsd-paper``)."""
    folded = {k.lower(): k for k in known}
    if name.lower() in folded:
        return [folded[name.lower()]]
    close = difflib.get_close_matches(name.lower(), list(folded), n=1, cutoff=0.6)
    longer = [k for k in folded if k.startswith(name.lower()) and k not in close] if len(name) >= 3 else []
    return [folded[c] for c in [*close, *longer][:3]]


def entry(kind: str, name: str) -> Entry:
    known = entries(kind)
    if name not in known:
        hint = suggest(name, list(known))
        maybe = f"did you mean {' or '.join(repr(h) for h in hint)}? " if hint else ""
        raise UnknownName(f"unknown {kind} {name!r}; {maybe}known {kind}s: {', '.join(known) or '(none)'}")
    return known[name]


def get(kind: str, name: str) -> Any:
    """The registered object (class, factory or instance), imported if lazy."""
    return entry(kind, name).load()


def build(kind: str, name: str, **args: Any) -> Any:
    """Call the registered factory with ``args`` and attach ``.spec`` to the result."""
    factory: Callable[..., Any] = get(kind, name)
    obj = factory(**args) if callable(factory) else factory
    try:
        obj.spec = Spec(kind, name, dict(args))
    except AttributeError:  # frozen or slotted objects carry their own spec
        pass
    return obj
