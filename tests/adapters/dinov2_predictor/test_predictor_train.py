"""The training loop: split, validation history, checkpoint and manifest, reproducibility."""

from __future__ import annotations

import numpy as np
import pytest
from vabench.adapters.dinov2_predictor import TrainConfig, load_checkpoint, train
from vabench.adapters.dinov2_predictor.checkpoint import read_manifest
from vabench.adapters.dinov2_predictor.evaluate import predict_unit

from vabench import __version__


def _options(**kw) -> TrainConfig:
    base = dict(seed=5, epochs=2, batch_size=4, lr=3e-3, val_fraction=0.25, threads=1, progress=False, warmup_steps=2)
    return TrainConfig(**{**base, **kw})


def test_train_writes_a_checkpoint_with_its_manifest(tmp_path, tiny_config, trace_samples, point_samples):
    result = train(trace_samples + point_samples, tiny_config, _options(), tmp_path / "ck", suite="fake")
    m = read_manifest(tmp_path / "ck")
    assert m["task"] == "trace" and m["n_train"] == 9 and m["n_val"] == 3  # point items left out
    assert m["seed"] == 5 and m["vabench_version"] == __version__ and m["suite"] == "fake"
    assert len(m["data_hash"]) == 64 and m["training_seconds"] >= 0
    assert [h["epoch"] for h in m["history"]] == [1, 2]
    assert set(m["validation"]) == {"val_mae", "val_rmse"} and m["validation"] == result.validation
    assert m["validation"]["val_mae"] <= m["validation"]["val_rmse"]
    assert "val_mae" in m["validation_center"]
    loaded = load_checkpoint(tmp_path / "ck")
    assert (predict_unit(loaded, trace_samples) == predict_unit(result.model, trace_samples)).all()


def test_training_is_reproducible_and_seed_dependent(tiny_config, trace_samples):
    a = train(trace_samples, tiny_config, _options())
    b = train(trace_samples, tiny_config, _options())
    c = train(trace_samples, tiny_config, _options(seed=6))
    pa, pb, pc = (predict_unit(r.model, trace_samples) for r in (a, b, c))
    assert np.array_equal(pa, pb) and a.manifest["data_hash"] == b.manifest["data_hash"]
    assert not np.allclose(pa, pc)


def test_point_task_learns_points_inside_boxes(tiny_config, point_samples):
    result = train(point_samples, tiny_config.replace(task="point"), _options(epochs=1))
    assert set(result.validation) == {"val_accuracy"}
    assert 0.0 <= result.validation["val_accuracy"] <= 100.0  # percent, as a run logs accuracy


def test_training_fails_clearly_without_items_of_the_task(tiny_config, point_samples):
    with pytest.raises(ValueError, match="need at least 2 trace samples"):
        train(point_samples, tiny_config, _options())


def test_data_hash_changes_with_labels(tiny_config, sample_factory):
    s1 = sample_factory(6, seed=0)
    s2 = sample_factory(6, seed=0)
    s3 = sample_factory(6, seed=9)
    from vabench.adapters.dinov2_predictor._data import data_hash

    assert data_hash(s1, "trace") == data_hash(s2, "trace") != data_hash(s3, "trace")
