"""The registry's mechanics: one table of kinds, built-ins read per kind and never over a name
registered first, entry points of every kind, unknown names with a did-you-mean, and the
listing (`describe`, `catalog`, `view`)."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest
from registry_sandbox import fake_entry_points, sandbox

from vabench import Convention, registry


@pytest.fixture
def reg():
    with sandbox():
        yield registry


def test_every_kind_has_its_plural_entry_point_group():
    assert set(registry.KINDS) >= {"suite", "adapter", "protocol", "preset", "syntax", "convention"}
    groups = {kind: registry.entry_point_group(kind) for kind in registry.KINDS}
    assert groups["adapter"] == "vabench.adapters" and groups["suite"] == "vabench.suites"
    assert groups["preset"] == "vabench.presets" and groups["syntax"] == "vabench.syntaxes"
    assert groups["convention"] == "vabench.conventions" and groups["protocol"] == "vabench.protocols"
    with pytest.raises(ValueError, match="known kinds: suite, adapter"):
        registry.entry_point_group("scorers")


def test_unknown_name_is_a_key_and_a_value_error_with_a_did_you_mean():
    with pytest.raises(registry.UnknownName) as err:
        registry.entry("convention", "norm100")
    assert isinstance(err.value, KeyError) and isinstance(err.value, ValueError)
    msg = str(err.value)
    assert msg.startswith("unknown coordinate convention 'norm100'; did you mean 'norm1000'? known conventions: ")
    assert "padded999" in msg and "yx1000" in msg
    assert "did you mean 'json'? known syntaxes: choice, fsd, gemini, json" in str(
        pytest.raises(registry.UnknownName, registry.entry, "syntax", "jsn").value)
    assert "unknown model preset 'qwen3'; did you mean 'qwen3-vl'?" in str(
        pytest.raises(registry.UnknownName, registry.entry, "preset", "qwen3").value)


def test_a_name_registered_before_its_kind_is_read_is_not_replaced_by_the_builtin(reg):
    reg._REGISTRY["convention"].clear()
    reg._builtins_loaded.discard("convention")

    class Doubled(Convention):
        def affine(self, width, height):
            return 2.0, 2.0, 0.0, 0.0

    reg.register("convention", "pixel", Doubled("pixel"), description="twice the pixels")
    assert Convention.named("pixel").decode([[3, 4]], 10, 10).tolist() == [[6.0, 8.0]]
    assert "unit" in reg.names("convention")  # the other built-ins were read all the same


def test_entry_points_of_the_new_kinds_are_read_and_never_replace_a_builtin(reg, monkeypatch):
    fake_entry_points(monkeypatch, {
        "vabench.conventions": {"permille": "registry_sandbox:Permille", "pixel": "registry_sandbox:Permille"},
        "vabench.syntaxes": {"xy": "registry_sandbox:find_xy"},
        "vabench.presets": {"pointer": "registry_sandbox:POINTER"},
        "vabench.protocols": {"strict": "vabench.protocols:FSD_PAPER"},
    })
    assert {"permille", "pixel"} <= set(reg.names("convention"))
    assert reg.entry("convention", "permille").description == "plugin (registry_sandbox:Permille)"
    assert type(Convention.named("pixel")).__name__ != "Permille"  # the built-in wins
    assert reg.entry("syntax", "xy").load().__name__ == "find_xy"
    assert reg.get("preset", "pointer").name == "pointer"
    assert "strict" in reg.names("protocol")


def test_a_plugin_that_cannot_be_imported_fails_on_use_and_is_described_not_raised(reg, monkeypatch):
    fake_entry_points(monkeypatch, {"vabench.conventions": {"broken": "no_such_module_xyz:Conv"}})
    assert "broken" in reg.names("convention")  # listing does not import it
    with pytest.raises(ImportError, match="no_such_module_xyz"):
        Convention.named("broken")
    found = reg.entry("convention", "broken")
    found.description = ""
    assert reg.describe(found).startswith("cannot import (ModuleNotFoundError: ")


def test_describe_falls_back_to_the_object_description_then_its_docstring(reg):
    reg.register("syntax", "xy", "registry_sandbox:find_xy")
    assert reg.describe(reg.entry("syntax", "xy")) == "A syntax vabench does not ship: ``x=.. y=..`` pairs, all of them one point list."
    assert reg.describe(reg.entry("preset", "gpt")).startswith("GPT-4o / GPT-4.1 style")


def test_catalog_lists_every_kind_with_name_description_and_source(reg):
    reg.register("syntax", "xy", "registry_sandbox:find_xy", description="x= y= pairs")
    table = reg.catalog()
    assert list(table) == list(reg.KINDS)
    assert {"name": "xy", "description": "x= y= pairs", "source": "registry_sandbox:find_xy"} in table["syntax"]
    names = [row["name"] for row in table["convention"]]
    assert names == sorted(names) and "padded999" in names
    assert all(row["description"] for rows in table.values() for row in rows if row["name"] != "xy")


def test_kind_named_takes_singular_or_plural_and_suggests():
    assert registry.kind_named("syntaxes") == "syntax" and registry.kind_named("Convention") == "convention"
    with pytest.raises(ValueError, match="did you mean 'preset'"):
        registry.kind_named("prest")


def test_view_is_live_and_read_only(reg):
    presets = reg.view("preset")
    assert "gpt" in presets and "pointer" not in presets
    reg.register("preset", "pointer", "registry_sandbox:POINTER")
    assert presets["pointer"].name == "pointer" and len(presets) == len(reg.names("preset"))
    with pytest.raises(KeyError):
        presets["nope"]
    with pytest.raises(TypeError):
        presets["x"] = None  # type: ignore[index]


def test_concurrent_first_lookups_wait_for_the_builtins(reg, monkeypatch):
    """Runs parse answers in worker threads: a lookup racing the first one must not see an
    empty kind while its built-ins are still being registered."""
    import vabench._builtins as builtins

    real = builtins.load

    def slow_load(kind):
        time.sleep(0.3)
        real(kind)

    reg._REGISTRY["syntax"].clear()
    reg._builtins_loaded.discard("syntax")
    monkeypatch.setattr(builtins, "load", slow_load)
    errors: list[BaseException] = []

    def look():
        try:
            reg.entry("syntax", "json")
        except BaseException as exc:  # noqa: BLE001 - collected for the assertion
            errors.append(exc)

    threads = [threading.Thread(target=look) for _ in range(4)]
    for t in threads:
        t.start()
        time.sleep(0.02)
    for t in threads:
        t.join()
    assert errors == []


def test_naming_a_convention_or_parsing_imports_neither_suites_nor_adapters_nor_entry_points():
    code = (
        "import sys, vabench\n"
        "light = {'vabench.registry', 'vabench._builtins', 'vabench.answers', 'vabench.suites', 'vabench.adapters'}\n"
        "assert not light & set(sys.modules), sorted(light & set(sys.modules))\n"
        "from vabench.answers import parse\n"
        "a = parse('[[5, 5]]', syntax='json', convention=vabench.Convention.named('unit'), width=4, height=2,"
        " task='point')\n"
        "assert a.points.tolist() == [[20.0, 10.0]], a\n"
        "heavy = {'vabench.suites', 'vabench.protocols', 'vabench.adapters', 'vabench.runner',"
        " 'importlib.metadata'}  # built-in names need no scan of the installed entry points\n"
        "assert not heavy & set(sys.modules), sorted(heavy & set(sys.modules))\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
