"""Presets of the `openai` adapter: per task, the prompt, the answer syntax and its convention.

A `Preset` is a small frozen object. Presets are looked up by name in `vabench.registry`
(kind ``preset``: ``--model-arg preset=qwen3-vl``); a preset of your own is given as
``module:ATTR`` (``--model-arg preset=my_presets:SPATIAL``), added with :func:`register_preset`
or declared in the ``vabench.presets`` entry-point group (see docs/bring-your-own-model.md).

Prompt templates are ``str.format`` strings with ``{instruction}``, ``{width}``,
``{height}`` and, for choice items, ``{options}`` (one ``(A) text`` line per option).

The ``gpt`` preset asks for JSON in a 0–1000 normalised frame (``norm1000``), not in
pixels: GPT-4o/4.1 see a resized image and do not know the original pixel grid, while a
normalised frame is independent of resizing (and is VABench's own metric space).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from vabench import registry

__all__ = ["Preset", "PRESETS", "register_preset", "get_preset", "CHOICE_PROMPT"]

CHOICE_PROMPT = "{instruction}\n{options}\nAnswer with the option's letter from the given choices directly."


def _ro(d: Mapping[str, str]) -> Mapping[str, str]:
    return MappingProxyType(dict(d))


@dataclass(frozen=True)
class Preset:
    """How to ask one model family and how to read its answers, per task."""

    name: str
    description: str
    prompts: Mapping[str, str]
    syntax: Mapping[str, str]
    convention: Mapping[str, str]
    system: str | None = None
    #: A default ``box_sampling`` for models that answer point tasks with a box only.
    box_sampling: str | None = None
    tasks: frozenset[str] = field(default=frozenset())

    def __post_init__(self) -> None:
        tasks = self.tasks or frozenset(self.prompts)
        object.__setattr__(self, "tasks", frozenset(tasks))
        for attr in ("prompts", "syntax", "convention"):
            object.__setattr__(self, attr, _ro(getattr(self, attr)))
        for task in tasks:
            for attr in ("prompts", "syntax"):
                if task not in getattr(self, attr):
                    raise ValueError(f"preset {self.name!r}: task {task!r} has no entry in {attr}")

    def convention_for(self, task: str) -> str:
        return self.convention.get(task, "pixel")


_JSON_RULES = "Reply with JSON only."

GPT = Preset(
    name="gpt",
    description="GPT-4o / GPT-4.1 style: JSON answers, coordinates normalised to 0-1000",
    prompts={
        "point": (
            "You are a robot. Task: {instruction}\nMark where the manipulated object should be placed. "
            "Use coordinates normalised to the image: x and y are integers from 0 (left/top) to 1000 (right/bottom). "
            'Return a JSON object {{"bbox_2d": [x1, y1, x2, y2], "points": [[x, y], ...]}} with the target region '
            "and about 8 free-space points inside it. " + _JSON_RULES
        ),
        "trace": (
            "You are a robot. Task: {instruction}\nDraw the path the manipulated object should follow, from where "
            "it is now to where it should end, as 8 ordered waypoints. Use coordinates normalised to the image: "
            "x and y are integers from 0 (left/top) to 1000 (right/bottom). "
            'Return a JSON object {{"points": [[x, y], ...]}}. ' + _JSON_RULES
        ),
        "choice": CHOICE_PROMPT,
    },
    syntax={"point": "json", "trace": "json", "choice": "choice"},
    convention={"point": "norm1000", "trace": "norm1000"},
)

QWEN3_VL = Preset(
    name="qwen3-vl",
    description="Qwen3-VL: JSON with bbox_2d / point_2d, relative 0-1000 coordinates",
    prompts={
        "point": (
            "Task: {instruction}\nLocate the free region where the manipulated object should be placed. "
            'Output its bounding box and 8 points inside it in JSON format: [{{"bbox_2d": [x1, y1, x2, y2], '
            '"label": "target"}}, {{"point_2d": [x, y], "label": "free space"}}, ...]'
        ),
        "trace": (
            "Task: {instruction}\nPredict the trajectory of the manipulated object as 8 ordered waypoints from its "
            'start to its goal. Output JSON: {{"points": [[x1, y1], [x2, y2], ...]}}'
        ),
        "choice": CHOICE_PROMPT,
    },
    syntax={"point": "json", "trace": "json", "choice": "choice"},
    convention={"point": "norm1000", "trace": "norm1000"},
)

MOLMO = Preset(
    name="molmo",
    description="Molmo: <point x=.. y=..> / <points ..> tags in percent of the image",
    prompts={
        "point": "Point to the free space where the object should be placed for this task: {instruction}",
        "trace": (
            "Point to 8 waypoints, in order, of the path the manipulated object should follow for this task: "
            "{instruction}"
        ),
        "choice": CHOICE_PROMPT,
    },
    syntax={"point": "molmo", "trace": "molmo", "choice": "choice"},
    convention={"point": "percent", "trace": "percent"},
)

GEMINI = Preset(
    name="gemini",
    description="Gemini: JSON box_2d [ymin, xmin, ymax, xmax] and point [y, x], 0-1000",
    prompts={
        "point": (
            "Task: {instruction}\nFind the free region where the manipulated object should be placed. "
            'Answer in JSON: [{{"box_2d": [ymin, xmin, ymax, xmax], "label": "target"}}, '
            '{{"point": [y, x], "label": "free space"}}, ...] with 8 points, normalised to 0-1000.'
        ),
        "trace": (
            "Task: {instruction}\nGive 8 ordered waypoints of the path of the manipulated object from start to "
            'goal. Answer in JSON: [{{"point": [y, x], "label": "1"}}, ...], normalised to 0-1000.'
        ),
        "choice": CHOICE_PROMPT,
    },
    syntax={"point": "gemini", "trace": "gemini", "choice": "choice"},
    convention={"point": "yx1000", "trace": "yx1000"},
)

ROBOBRAIN2 = Preset(
    name="robobrain2",
    description="RoboBrain 2.0: lists of (x, y) tuples in pixels of the image",
    prompts={
        "point": (
            "{instruction} Identify several free-space points in the target area. Your answer should be "
            "formatted as a list of tuples, i.e. [(x1, y1), (x2, y2), ...], where each tuple contains the x "
            "and y coordinates of a point in pixels of the {width}x{height} image."
        ),
        "trace": (
            "{instruction} Predict the trajectory of the manipulated object as 8 ordered points, formatted as "
            "a list of tuples [(x1, y1), (x2, y2), ...] in pixels of the {width}x{height} image."
        ),
        "choice": CHOICE_PROMPT,
    },
    syntax={"point": "tuples", "trace": "tuples", "choice": "choice"},
    convention={"point": "pixel", "trace": "pixel"},
)

#: Read-only, live view of the registered presets (built-in, registered and from entry points).
PRESETS: Mapping[str, Preset] = registry.view("preset")


def register_preset(preset: Preset) -> Preset:
    """Make ``preset`` available by its name (``--model-arg preset=NAME``) in this process."""
    if not isinstance(preset, Preset):
        raise TypeError(f"register_preset takes a Preset, got {type(preset).__name__}")
    registry.register("preset", preset.name, preset, description=preset.description)
    return preset


def get_preset(name: str | Preset) -> Preset:
    """A registered preset by name, or one imported from ``module:ATTR``."""
    if isinstance(name, Preset):
        return name
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ValueError(f"cannot load preset {name!r}: {exc}; is the module importable (on PYTHONPATH)?") from None
        if not isinstance(obj, Preset):
            raise ValueError(f"{name!r} is a {type(obj).__name__}, not an adapters.presets.Preset")
        return obj
    try:
        obj = registry.get("preset", name)
    except registry.UnknownName as exc:
        raise registry.UnknownName(f"{exc}, or give module:ATTR") from None
    if not isinstance(obj, Preset):
        raise ValueError(f"the preset registered as {name!r} is a {type(obj).__name__}, not an adapters.presets.Preset")
    return obj
