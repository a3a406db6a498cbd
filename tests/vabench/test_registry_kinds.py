"""Presets, answer syntaxes and coordinate conventions are registry kinds: one registered by a
third party (by name or through an entry point) is honoured by `Convention.named`,
`vabench.answers.parse`, the replay adapter and the `openai` adapter's preset lookup."""

from __future__ import annotations

import numpy as np
import pytest
from registry_sandbox import POINTER, Permille, fake_entry_points, find_xy, sandbox
from vabench.adapters.presets import PRESETS, get_preset, register_preset

from vabench import Convention, registry
from vabench.answers import parse


@pytest.fixture
def reg():
    with sandbox():
        yield registry


def _third_party(reg):
    reg.register("convention", "permille", Permille("permille"), description="x/W*10000, y/H*10000")
    reg.register("syntax", "xy", find_xy, description="x=.. y=.. pairs")


def test_parse_reads_a_registered_syntax_in_a_registered_convention(reg):
    _third_party(reg)
    a = parse("<think>x=1 y=1</think> x=5000 y=2500 and x=10000 y=0", syntax="xy", convention="permille",
              width=640, height=480, task="point")
    assert a.status == "ok"
    np.testing.assert_allclose(a.points, [[320, 120], [640, 0]])
    trace = parse("x=0 y=0 x=5000 y=5000", syntax="xy", convention="permille", width=100, height=50, task="trace")
    np.testing.assert_allclose(trace.trace, [[0, 0], [50, 25]])
    assert parse("no numbers", syntax="xy", convention="permille", width=10, height=10, task="point").status == "empty"


def test_a_registered_convention_is_a_convention_like_the_builtins(reg):
    _third_party(reg)
    conv = Convention.named("permille")
    assert conv.name == "permille" and conv.description == "x/W*10000, y/H*10000" and not conv.swaps_axes
    np.testing.assert_allclose(conv.encode(conv.decode([[1234, 5678]], 640, 480), 640, 480), [[1234, 5678]])
    with pytest.raises(ValueError, match="takes no parameters"):
        Convention.named("permille", input_size=(1, 2))
    from vabench.answers import SYNTAXES
    from vabench.conventions import CONVENTION_NAMES

    assert "permille" in CONVENTION_NAMES and "xy" in SYNTAXES


def test_unknown_syntax_and_convention_name_the_registered_ones_too(reg):
    _third_party(reg)
    with pytest.raises(ValueError, match=r"unknown answer syntax 'xyy'; did you mean 'xy'\? known syntaxes: .*xy"):
        parse("x", syntax="xyy", convention="pixel", width=1, height=1, task="point")
    with pytest.raises(ValueError, match=r"unknown coordinate convention 'permile'; did you mean 'permille'\?"):
        parse("x", syntax="xy", convention="permile", width=1, height=1, task="point")


def test_a_registered_object_that_is_no_convention_is_refused_with_what_to_register(reg):
    reg.register("convention", "plain", Convention("plain"))
    with pytest.raises(TypeError, match="defines no arithmetic; override Convention.affine"):
        Convention.named("plain")
    reg.register("convention", "number", 3)
    with pytest.raises(TypeError, match="is a int; register an instance of a vabench.Convention subclass"):
        Convention.named("number")


def test_a_registered_choice_syntax_is_called_with_the_options(reg):
    from vabench.answer import Answer

    reg.register("syntax", "last-letter", lambda text, choices, letters: Answer(choice=text.strip()[-1]),
                 reads="choice")
    a = parse("my pick is B", syntax="last-letter", convention="pixel", width=0, height=0, task="choice",
              choices=["x", "y"])
    assert a.choice == "B"


def test_entry_point_convention_and_syntax_are_read_by_parse(reg, monkeypatch):
    fake_entry_points(monkeypatch, {"vabench.conventions": {"permille": "registry_sandbox:Permille"},
                                    "vabench.syntaxes": {"xy": "registry_sandbox:find_xy"}})
    a = parse("x=10000 y=10000", syntax="xy", convention="permille", width=8, height=6, task="point")
    np.testing.assert_allclose(a.points, [[8, 6]])
    assert type(Convention.named("permille")) is Permille


def test_presets_are_a_registry_kind(reg, monkeypatch):
    assert set(PRESETS) == set(reg.names("preset")) >= {"gpt", "qwen3-vl", "molmo", "gemini", "robobrain2"}
    assert get_preset("gpt") is reg.get("preset", "gpt")
    with pytest.raises(registry.UnknownName, match=r"did you mean 'gemini'\? known presets: .*, or give module:ATTR"):
        get_preset("gemni")
    register_preset(POINTER)
    assert get_preset("pointer") is POINTER and PRESETS["pointer"] is POINTER
    assert reg.entry("preset", "pointer").description == POINTER.description
    reg.register("preset", "not-a-preset", object())
    with pytest.raises(ValueError, match="not an adapters.presets.Preset"):
        get_preset("not-a-preset")


def test_an_entry_point_preset_drives_the_openai_adapter(reg, monkeypatch):
    fake_entry_points(monkeypatch, {"vabench.presets": {"pointer": "registry_sandbox:POINTER"},
                                    "vabench.conventions": {"permille": "registry_sandbox:Permille"},
                                    "vabench.syntaxes": {"xy": "registry_sandbox:find_xy"}})
    adapter = reg.build("adapter", "openai", preset="pointer", model="m", base_url="http://127.0.0.1:9/v1")
    assert adapter.preset is POINTER and adapter.tasks == frozenset({"point", "choice"})
    from vabench import ImageRef, Sample

    sample = Sample(id="s", suite="t", task="point", images=(ImageRef(data=b""),), width=10, height=10,
                    instruction="go")
    fmt = adapter.output_format(sample)
    assert (fmt.syntax, type(fmt.convention)) == ("xy", Permille)


def test_the_documented_syntax_and_convention_work_as_written(reg):
    """docs/bring-your-own-model.md §3, run as written on that page."""
    import re
    from pathlib import Path

    doc = (Path(__file__).parents[2] / "docs" / "bring-your-own-model.md").read_text()
    section = doc.split("## 3.", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, flags=re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "bring-your-own-model.md", "exec"), namespace)  # noqa: S102 - the page's own example
    reg.register("syntax", "xy", namespace["find_xy"], description="x=.. y=.. pairs")
    reg.register("convention", "permille", namespace["Permille"]("permille"))
    a = parse("x=2500 y=5000", syntax="xy", convention="permille", width=400, height=300, task="point")
    np.testing.assert_allclose(a.points, [[100, 150]])
    toml = re.search(r"```toml\n(.*?)```", section, flags=re.S).group(1)
    assert all(f'"{reg.entry_point_group(k)}"' in toml for k in ("syntax", "convention", "preset"))
