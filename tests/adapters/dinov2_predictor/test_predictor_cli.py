"""``vabench train dinov2-predictor``: arguments, checkpoint, manifest and test report."""

from __future__ import annotations

import pytest
from vabench.adapters.dinov2_predictor import load_checkpoint
from vabench.adapters.dinov2_predictor.checkpoint import read_manifest

from vabench.cli import main


@pytest.fixture
def fake_suites(monkeypatch, sample_factory):
    suites = {"fake-train": sample_factory(10, seed=3), "fake-more": sample_factory(4, seed=5),
              "fake-test": sample_factory(6, seed=4)}
    monkeypatch.setattr("vabench.adapters.dinov2_predictor.job.load_samples", lambda name: suites[name])
    return suites


def test_train_command_writes_a_documented_checkpoint(tmp_path, fake_suites, capsys):
    out = tmp_path / "ck"
    argv = ["train", "dinov2-predictor", "--suite", "fake-train", "--suite", "fake-more", "--out", str(out), "--epochs", "1",
            "--batch-size", "4", "--seed", "2", "--threads", "1", "--quiet", "--eval-suite", "fake-test"]
    assert main(argv) == 0
    m = read_manifest(out)
    assert m["command"].startswith("vabench train dinov2-predictor --suite fake-train --suite fake-more --task trace")
    assert m["suite"] == "fake-train+fake-more" and m["n_train"] + m["n_val"] == 14
    assert "--seed 2 --epochs 1 --batch-size 4" in m["command"]
    test = m["test"]
    assert test["suite"] == "fake-test" and test["n"] == 6
    for who in ("model", "center"):
        for metric in ("mae", "rmse"):
            block = test[who][metric]
            assert block["ci_low"] <= block["value"] <= block["ci_high"] and block["n"] == 6
    assert test["mae_reduction_vs_center"] == pytest.approx(
        1 - test["model"]["mae"]["value"] / test["center"]["mae"]["value"], abs=1e-4
    )
    assert load_checkpoint(out).config.task == "trace"
    captured = capsys.readouterr()
    printed = captured.out
    assert "than the center baseline's" in printed and f"wrote {out}" in printed
    # said up front: how many steps; then, after the first ones, how long the rest will take
    assert "on 13 items: 4 steps (1 epoch of 4 batches of 4)" in captured.err
    assert "s per step over the first 4: a few seconds for the remaining 0 steps" in captured.err


@pytest.mark.parametrize(("reduction", "words"), [
    (0.25, "MAE 25.0% lower than the center baseline's (better)"),
    (-0.001, "MAE 0.1% higher than the center baseline's: worse than always answering the image centre"),
    (0.0001, "MAE the same as the center baseline's"),
])
def test_the_final_line_compares_to_center_in_plain_words(reduction, words):
    from vabench.adapters.dinov2_predictor import compared_to_center

    assert compared_to_center(reduction).startswith(words)


def test_bad_arguments_exit_2_with_a_hint(tmp_path, fake_suites, capsys):
    (tmp_path / "stuff.txt").write_text("x")
    assert main(["train", "dinov2-predictor", "--suite", "fake-train", "--out", str(tmp_path), "--quiet"]) == 2
    assert "not a checkpoint folder" in capsys.readouterr().err
    assert main(["train", "dinov2-predictor", "--suite", "fake-train", "--out", str(tmp_path / "n"), "--lr", "0"]) == 2
    assert main(["train", "dinov2-predictor", "--suite", "fake-train", "--out", str(tmp_path / "h"), "--source", "hf"]) == 2
    assert "vision=/path" in capsys.readouterr().err
