"""The one "reload the suites a run names and check them" (`Run.suites`), as score, render,
judge and execute use it: changed data, moved and missing folders, old relative sources."""

from __future__ import annotations

import json
import os
import shutil

import pytest
from _report_runs import make_run

from vabench.errors import SuiteLoadError
from vabench.runlog import load_run


def _edit_header(run_dir, edit):
    data = json.loads((run_dir / "run.json").read_text())
    edit(data)
    (run_dir / "run.json").write_text(json.dumps(data))


def test_suites_load_as_recorded(run_dir, suites):
    loaded = load_run(run_dir).suites()
    assert list(loaded) == ["t-point", "t-trace", "t-choice"]
    assert loaded["t-point"].root.resolve() == suites["point"].resolve()


def test_changed_annotations_are_refused(run_dir, suites):
    ann = suites["trace"] / "annotations.jsonl"
    ann.write_text(ann.read_text().replace("move the cup 1", "move the mug 1"))
    with pytest.raises(SuiteLoadError, match="'t-trace' changed since the run: its annotations changed"):
        load_run(run_dir).suites()
    assert list(load_run(run_dir).suites(names=["t-point"])) == ["t-point"]  # the others still load


def test_changed_masks_are_refused(run_dir, suites):
    mask = suites["point"] / "masks" / "001.png"
    from PIL import Image

    Image.new("L", Image.open(mask).size, 255).save(mask)
    with pytest.raises(SuiteLoadError, match="masks or depth images changed"):
        load_run(run_dir).suites(names=["t-point"])


def test_a_moved_folder_is_found_under_data_dir(tmp_path, run_dir, suites):
    shutil.move(tmp_path / "data", tmp_path / "elsewhere")
    with pytest.raises(SuiteLoadError, match=r"cannot load suite 't-point'.*--data-dir"):
        load_run(run_dir).suites()
    loaded = load_run(run_dir).suites(data_dir=tmp_path / "elsewhere")
    assert loaded["t-point"].root.resolve() == (tmp_path / "elsewhere" / "point").resolve()


def test_a_missing_suite_names_it_and_where_it_looked(tmp_path, run_dir, suites):
    shutil.rmtree(suites["choice"])
    with pytest.raises(SuiteLoadError) as info:
        load_run(run_dir).suites(names=["t-choice"])
    assert "'t-choice'" in str(info.value) and str(suites["choice"].resolve()) in str(info.value)
    assert info.value.exit_code == 2  # bad input: the user points vabench at the data


def test_a_run_without_content_hash_cannot_be_checked(run_dir):
    _edit_header(run_dir, lambda h: h["suites"][1].pop("content_hash"))
    with pytest.raises(SuiteLoadError, match="no content hash for suite 't-trace'"):
        load_run(run_dir).suites(names=["t-trace"])


def test_an_old_relative_source_is_tried_against_the_run_and_data_dir(tmp_path, monkeypatch, suites):
    monkeypatch.chdir(tmp_path / "data")
    make_run(tmp_path / "data" / "run", "center", ["./trace"])  # recorded absolute, typed path kept
    run_dir = tmp_path / "data" / "run"
    assert load_run(run_dir).header.suite("t-trace").source_as_typed == "./trace"
    _edit_header(run_dir, lambda h: h["suites"][0].update(source="./trace", source_as_typed=None))  # as old runs
    monkeypatch.chdir(tmp_path)
    assert "t-trace" in load_run(run_dir).suites()  # ./trace beside the run folder
    shutil.move(tmp_path / "data" / "trace", tmp_path / "moved-trace")
    os.makedirs(tmp_path / "dd")
    shutil.move(tmp_path / "moved-trace", tmp_path / "dd" / "trace")
    assert load_run(run_dir).suites(data_dir=tmp_path / "dd")["t-trace"].root.resolve() == (tmp_path / "dd" / "trace").resolve()
