"""Per-sample tables: ``Run.samples_df()`` and ``load_runs(..., per_sample=True)``."""

from __future__ import annotations

import pytest

import vabench
from vabench.api import SAMPLE_COLUMNS, evaluate, samples_frame
from vabench.runlog import Record, Run
from vabench.scoring import _sample


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    center = evaluate("center", ["mini-point", "mini-trace", "mini-spatial"], out=root / "center", limit=3,
                      progress=False)
    oracle = evaluate("oracle", ["mini-point"], out=root / "oracle", limit=2, protocol="robopoint", progress=False)
    return root, center, oracle


def test_one_row_per_sample_with_its_metrics_as_logged(runs):
    _, center, _ = runs
    df = center.samples_df()
    assert list(df.columns[: len(SAMPLE_COLUMNS)]) == list(SAMPLE_COLUMNS) and "raw" not in df.columns
    assert len(df) == 9 and set(df.suite) == {"mini-point", "mini-trace", "mini-spatial"}
    assert {"accuracy", "hits", "n_points", "mae", "rmse", "dfd"} <= set(df.columns)
    assert str(df["accuracy"].dtype) == "float64" and str(df["counted"].dtype) == "bool"
    for rec in center.records:
        row = df[(df.suite == rec.suite) & (df.id == rec.id)].iloc[0]
        assert row.status == rec.status and row.task == rec.task
        for name, value in rec.metrics.items():
            assert row[name] == value
    point_acc = df[df.task == "point"]["accuracy"]
    assert point_acc.mean() == pytest.approx(center.summary["mini-point"]["accuracy"]["value"])  # both in percent
    assert df[df.task == "trace"]["accuracy"].isna().all() and df[df.task == "point"]["mae"].isna().all()
    assert df.stage.isna().all()


def test_raw_answers_on_request(runs):
    _, center, _ = runs
    df = center.samples_df(raw=True)
    assert df.columns[-1] == "raw"
    assert list(df.raw) == [r.raw for r in center.records]


def test_errors_say_where_they_failed_and_metric_names_never_hide_a_column(tmp_path, monkeypatch):
    monkeypatch.setattr(_sample, "_score_choice", lambda *a: 1 / 0)
    run = evaluate("center", "mini-spatial", out=tmp_path / "r", limit=2, progress=False)
    df = run.samples_df()
    assert list(df.stage) == ["scoring", "scoring"] and (df.status == "error").all()
    assert df.reason.str.startswith("scoring failed: ZeroDivisionError").all()
    odd = Run(tmp_path, {}, (Record("s", "1", "point", "ok", metrics={"status": 1.0, "accuracy": 50.0}),
                             Record("s", "2", "point", "error", reason="timeout")))
    frame = samples_frame(odd)
    assert list(frame.status) == ["ok", "error"] and frame.stage.isna().iloc[0] and frame.stage.iloc[1] == "request"
    assert frame["metric:status"].iloc[0] == 1.0 and frame["accuracy"].iloc[0] == 50.0


def test_load_runs_per_sample_across_runs(runs):
    root, center, oracle = runs
    df = vabench.load_runs(root, per_sample=True)
    assert list(df.columns[:4]) == ["run_dir", "label", "model", "protocol"]
    assert len(df) == len(center.records) + len(oracle.records)
    mine = df[df.model == "oracle"]
    assert set(mine.protocol) == {"robopoint"} and list(mine.id) == [r.id for r in oracle.records]
    assert list(mine.status) == [r.status for r in oracle.records]
    assert set(df[df.model == "center"].protocol) == {"fsd-paper"}
    assert "raw" in vabench.load_runs(root, per_sample=True, raw=True).columns
    summary = vabench.load_runs(root)  # the header rows, as before
    assert {"metric", "value"} <= set(summary.columns) and "id" not in summary.columns
    with pytest.raises(ValueError, match="published numbers have no per-sample rows"):
        vabench.load_runs(root, per_sample=True, reported=True)
