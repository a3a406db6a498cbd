"""The bundled suites under annotations/mini/: manifest, size, contents, reproducibility."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vabench.synth import (
    GENERATOR_VERSION,
    MINI_SEEDS,
    MINI_SUITES,
    TRAIN_SEED,
    folder_hash,
    write_suite,
)

MINI = Path(__file__).resolve().parents[3] / "annotations" / "mini"


@pytest.fixture(scope="module")
def manifest():
    return json.loads((MINI / "MANIFEST.json").read_text())


def test_manifest_matches_the_committed_folders(manifest):
    assert manifest["generator_version"] == GENERATOR_VERSION
    assert set(manifest["suites"]) == set(MINI_SUITES) == {"mini-point", "mini-trace", "mini-spatial"}
    total = 0
    for name, info in manifest["suites"].items():
        folder = MINI / name
        assert info["seed"] == MINI_SEEDS[name] and (info["kind"], info["n"]) == MINI_SUITES[name]
        assert folder_hash(folder) == info["sha256"], f"{name} changed; rerun python -m vabench.synth.bundle"
        total += sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    assert total <= 5_000_000


def test_train_seed_differs_from_bundled_seeds():
    assert TRAIN_SEED not in MINI_SEEDS.values()


@pytest.mark.parametrize("name", ["mini-point", "mini-trace", "mini-spatial"])
def test_bundled_suites_are_well_formed(name, suite_checker):
    recs = suite_checker(MINI / name)
    assert len(recs) == MINI_SUITES[name][1]
    assert json.loads((MINI / name / "suite.json").read_text())["name"] == name


@pytest.mark.slow
def test_generator_reproduces_the_committed_spatial_suite(tmp_path, manifest):
    out = write_suite(tmp_path / "mini-spatial", "choice", 200, MINI_SEEDS["mini-spatial"], name="mini-spatial")
    assert folder_hash(out) == manifest["suites"]["mini-spatial"]["sha256"]


def test_vabench_validate_accepts_the_bundled_suites(capsys):
    from vabench.cli import main

    for name in MINI_SUITES:
        assert main(["validate", str(MINI / name)]) == 0, capsys.readouterr()
