"""Suite registry, data-folder precedence, missing-data messages, mini suites and `vabench suites`."""

from __future__ import annotations

import json
import shutil
import sys
import types
from pathlib import Path

import pytest

import vabench
from vabench import registry
from vabench.cli import main
from vabench.registry import UnknownName
from vabench.suites import (
    SuiteNotFound,
    data_dir,
    is_available,
    load_suite,
    suite_info,
    suite_names,
    validate_folder,
)

NAMES = {"vabench-point", "vabench-visualtrace", "where2place", "roborefit-testA", "roborefit-testB", "cv-bench",
         "blink-counting", "blink-multiview", "blink-reldepth", "blink-sprel", "crpe-exist", "crpe-relation",
         "sat-val", "sat-real", "embspatial", "mini-point", "mini-trace", "mini-spatial", "mini-train"}
MINI = Path(vabench.__file__).parents[1] / "annotations" / "mini"


def test_every_suite_is_registered_with_its_task():
    assert NAMES <= set(suite_names())
    for name in NAMES:
        entry = registry.entry("suite", name)
        assert entry.info["task"] == suite_info(name).task in ("point", "trace", "choice")
        assert entry.description


def test_data_dir_precedence(tmp_path, monkeypatch):
    monkeypatch.setenv("VABENCH_DATA", str(tmp_path / "env"))
    assert data_dir(tmp_path / "flag") == tmp_path / "flag"
    assert data_dir() == tmp_path / "env"
    monkeypatch.delenv("VABENCH_DATA")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert data_dir() == tmp_path / "home" / ".cache" / "vabench" / "data"


def test_data_dir_flag_beats_env_when_loading(tmp_path, build, monkeypatch):
    img = build.image_bytes()
    for where, n in (("env", 1), ("flag", 2)):
        build.write_parquet(tmp_path / where / "cv-bench" / "test.parquet", {
            "idx": list(range(n)), "image": [img] * n, "question": ["q"] * n,
            "choices": [["a", "b"]] * n, "answer": ["(A)"] * n})
    monkeypatch.setenv("VABENCH_DATA", str(tmp_path / "env"))
    assert len(load_suite("cv-bench")) == 1
    assert len(load_suite("cv-bench", data_dir=tmp_path / "flag")) == 2
    assert is_available("cv-bench") and not is_available("cv-bench", tmp_path / "nowhere")


def test_missing_suite_names_folder_files_and_source(tmp_path):
    with pytest.raises(SuiteNotFound) as info:
        load_suite("where2place", data_dir=tmp_path)
    msg = str(info.value)
    assert isinstance(info.value, FileNotFoundError)
    assert str(tmp_path / "where2place") in msg and "point_questions.jsonl" in msg and "masks/NN.jpg" in msg
    assert "https://huggingface.co/datasets/wentao-yuan/where2place" in msg
    assert info.value.folder == str(tmp_path / "where2place")


def test_unknown_name_lists_known_suites():
    with pytest.raises(UnknownName, match="known suites: .*cv-bench"):
        load_suite("no-such-suite")


def test_registry_build_returns_loaded_suite(tmp_path, build):
    build.native_suite(tmp_path / "x", "trace")
    assert len(load_suite(tmp_path / "x")) == 3
    with pytest.raises(SuiteNotFound):
        registry.build("suite", "embspatial", data_dir=tmp_path)


def _fake_synth(monkeypatch, build, calls):
    def write_train(out_dir):
        calls.append(("trace", out_dir))
        return build.native_suite(Path(out_dir), "trace", n=4, name="mini-train")

    monkeypatch.setitem(sys.modules, "vabench.synth", types.SimpleNamespace(write_train=write_train, TRAIN_SIZE=3000,
                                                                            SECONDS_PER_ITEM=0.045))
    monkeypatch.setattr(vabench, "synth", sys.modules["vabench.synth"], raising=False)


def test_mini_train_generated_once_into_the_cache(tmp_path, build, monkeypatch, capsys):
    calls: list = []
    _fake_synth(monkeypatch, build, calls)
    cache = tmp_path / "cache"
    monkeypatch.setenv("VABENCH_CACHE_DIR", str(cache))
    assert not is_available("mini-train")
    suite = load_suite("mini-train")
    # the first use says what takes a while, and roughly how long
    assert ("mini-train is generated on first use: rendering 3000 synthetic trace items into "
            f"{cache / 'mini-train'} (about 2 min, once") in capsys.readouterr().err
    assert suite.name == "mini-train" and suite.samples[0].suite == "mini-train" and suite.task == "trace"
    assert (cache / "mini-train" / "suite.json").is_file()
    assert [c[0] for c in calls] == ["trace"]
    load_suite("mini-train")
    assert len(calls) == 1 and is_available("mini-train") and capsys.readouterr().err == ""
    assert not list(cache.glob("mini-train.tmp-*"))


def test_suites_cli_lists_everything(tmp_path, build, capsys):
    build.write_parquet(tmp_path / "cv-bench" / "test.parquet", {
        "idx": [0], "image": [build.image_bytes()], "question": ["q"], "choices": [["a", "b"]], "answer": ["(A)"]})
    assert main(["suites", "--json", "--data-dir", str(tmp_path)]) == 0
    rows = {r["name"]: r for r in map(json.loads, capsys.readouterr().out.splitlines())}
    assert NAMES <= set(rows)
    assert rows["cv-bench"]["items"] == 1 and rows["cv-bench"]["status"] == "available"
    assert rows["where2place"]["status"] == "missing" and rows["where2place"]["folder"] == str(tmp_path / "where2place")
    assert rows["mini-train"]["status"] == "generated on demand"
    assert main(["suites", "--data-dir", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "cv-bench" in text and "published at https://huggingface.co/datasets/wentao-yuan/where2place" in text


@pytest.mark.parametrize("name, task, size", [("mini-point", "point", 100), ("mini-trace", "trace", 100),
                                              ("mini-spatial", "choice", 200)])
def test_bundled_mini_suites(name, task, size, tmp_path):
    suite = load_suite(name)
    assert (suite.name, suite.task, len(suite)) == (name, task, size)
    assert all(s.suite == name for s in suite.samples)
    report = validate_folder(MINI / name)
    assert report.ok, "\n".join(map(str, report.problems[:20]))
    copy = tmp_path / name
    shutil.copytree(MINI / name, copy)
    lines = (copy / "annotations.jsonl").read_text().splitlines()
    rec = json.loads(lines[0])
    rec["width"] += 1
    lines[0] = json.dumps(rec)
    (copy / "annotations.jsonl").write_text("\n".join(lines) + "\n")
    problems = [str(p) for p in validate_folder(copy).problems]
    assert any(p.startswith(f"{copy}/annotations.jsonl:1: image: ") and "but the record says" in p for p in problems)
