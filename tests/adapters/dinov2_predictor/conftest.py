"""Fixtures for the predictor tests: a tiny config and a few fake trace / point samples."""

from __future__ import annotations

import io

import numpy as np
import pytest
import torch
from PIL import Image, ImageDraw
from vabench.adapters.dinov2_predictor import PredictorConfig

from vabench import ImageRef, Region, Sample

COLOURS = {"red": (220, 30, 30), "blue": (30, 60, 220), "green": (30, 180, 60)}


@pytest.fixture(autouse=True)
def _one_thread():
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.fixture
def tiny_config() -> PredictorConfig:
    return PredictorConfig(
        image_size=(32, 32), patch_size=8, dim=32, heads=2, vision_layers=1, text_layers=1,
        fusion_layers=1, vocab_buckets=64, max_text_len=8,
    )


def _png(width: int, height: int, colour: str, xy: tuple[float, float]) -> bytes:
    img = Image.new("RGB", (width, height), (200, 190, 170))
    x, y = xy
    ImageDraw.Draw(img).rectangle([x - 4, y - 4, x + 4, y + 4], fill=COLOURS[colour])
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


def make_samples(n: int, task: str = "trace", seed: int = 0, size: tuple[int, int] = (64, 48)) -> list[Sample]:
    """``n`` samples: a coloured square to move along a straight 5-point trace (or a target box)."""
    rng = np.random.default_rng(seed)
    w, h = size
    out = []
    for i in range(n):
        colour = list(COLOURS)[i % len(COLOURS)]
        start = rng.uniform([8, 8], [w - 8, h - 8])
        goal = rng.uniform([8, 8], [w - 8, h - 8])
        common = dict(
            id=f"{task}{i:03d}", suite="fake", task=task, images=(ImageRef(data=_png(w, h, colour, start)),),
            width=w, height=h, instruction=f"move the {colour} block to the goal",
        )
        if task == "trace":
            out.append(Sample(**common, trace=np.linspace(start, goal, 5)))
        else:
            box = [goal[0] - 6, goal[1] - 5, goal[0] + 6, goal[1] + 5]
            out.append(Sample(**common, region=Region(boxes=[box], size=(w, h))))
    return out


@pytest.fixture
def trace_samples() -> list[Sample]:
    return make_samples(12, "trace")


@pytest.fixture
def point_samples() -> list[Sample]:
    return make_samples(12, "point", seed=1)


@pytest.fixture
def sample_factory():
    return make_samples
