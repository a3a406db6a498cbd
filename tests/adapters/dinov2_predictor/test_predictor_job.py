"""The training job behind ``vabench train``, called from Python: no command line involved."""

from __future__ import annotations

import pytest
from vabench.adapters.dinov2_predictor import (
    PredictorConfig,
    TrainConfig,
    TrainJob,
    load_checkpoint,
    run_job,
)
from vabench.adapters.dinov2_predictor.checkpoint import FORMAT_VERSION, read_manifest

from vabench.errors import UsageError


@pytest.fixture
def fake_suites(monkeypatch, sample_factory):
    suites = {"fake-train": sample_factory(8, seed=3), "fake-test": sample_factory(5, seed=4)}
    monkeypatch.setattr("vabench.adapters.dinov2_predictor.job.load_samples", lambda name: suites[name])
    return suites


def _options() -> TrainConfig:
    return TrainConfig(epochs=1, batch_size=4, threads=1, progress=False)


def test_a_job_trains_scores_and_writes_its_manifest(tmp_path, fake_suites):
    job = TrainJob(out=tmp_path / "ck", options=_options(), suites=("fake-train",), eval_suite="fake-test",
                   command="make it again")
    result = run_job(job)
    assert result.out == tmp_path / "ck"
    assert read_manifest(result.out) == {**result.manifest, "format_version": FORMAT_VERSION}
    assert result.test["suite"] == "fake-test" and result.test["n"] == 5
    assert read_manifest(result.out)["command"] == "make it again"
    assert set(result.validation) and load_checkpoint(result.out).config.task == "trace"


def test_eval_suite_none_skips_the_test_report_and_the_default_follows_the_task(tmp_path, fake_suites):
    assert TrainJob(out=tmp_path).scored_on == "mini-trace"
    assert TrainJob(out=tmp_path, config=PredictorConfig(task="point")).scored_on == "mini-point"
    result = run_job(TrainJob(out=tmp_path / "ck", options=_options(), suites=("fake-train",), eval_suite="NONE"))
    assert result.test is None and "test" not in read_manifest(result.out) and "command" not in read_manifest(result.out)


def test_a_folder_that_is_no_checkpoint_is_refused_before_training(tmp_path, fake_suites):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(UsageError, match="not a checkpoint folder"):
        run_job(TrainJob(out=tmp_path, options=_options(), suites=("fake-train",)))
    assert (tmp_path / "notes.txt").read_text() == "mine" and not (tmp_path / "manifest.json").exists()
