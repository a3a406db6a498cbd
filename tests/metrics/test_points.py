"""Point metrics: accuracy, box sampling, exact dense box scoring and the soft variant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from vabench.metrics import (
    box_grey_mean,
    box_hit_fraction,
    box_points,
    point_accuracy,
    point_hits,
    summed_area,
)

from vabench import Region

coords = st.floats(-50, 700, allow_nan=False)
point_lists = st.lists(st.tuples(coords, coords), max_size=30)


def _brute_fraction(box, mask) -> float:
    """Independent reference: loop over every pixel the rule x1 <= x < x2 selects."""
    x1, x2 = sorted((box[0], box[2]))
    y1, y2 = sorted((box[1], box[3]))
    h, w = mask.shape
    hits = total = 0
    for y in range(math.floor(y1) - 1, math.ceil(y2) + 1):
        if not y1 <= y < y2:
            continue
        for x in range(math.floor(x1) - 1, math.ceil(x2) + 1):
            if x1 <= x < x2:
                total += 1
                hits += 0 <= x < w and 0 <= y < h and bool(mask[y, x])
    return hits / total if total else 0.0


# -- point_accuracy -------------------------------------------------------------------------
def test_accuracy_counts_fraction_inside_box_region():
    region = Region(boxes=[10, 10, 20, 20], size=(640, 480))
    pts = [[15, 15], [10, 10], [20, 20], [21, 15], [-1, -1]]
    assert point_accuracy(pts, region) == pytest.approx(3 / 5)


@pytest.mark.parametrize("empty", [None, [], np.zeros((0, 2))])
def test_no_points_scores_zero(empty):
    assert point_accuracy(empty, Region(boxes=[0, 0, 5, 5])) == 0.0


def test_accuracy_on_bare_mask_uses_floor_rule_and_outside_misses():
    mask = np.zeros((4, 6), bool)
    mask[1, 2] = True
    pts = [[2.0, 1.0], [2.99, 1.99], [3.0, 1.0], [2.5, -0.1], [np.nan, 1.0], [7, 1]]
    assert point_accuracy(pts, mask) == pytest.approx(2 / 6)


def test_accuracy_rejects_unusable_regions():
    with pytest.raises(TypeError, match="contains"):
        point_accuracy([[1, 1]], object())
    with pytest.raises(ValueError, match="shape"):
        point_accuracy([[1, 2, 3]], Region(boxes=[0, 0, 1, 1]))


@given(point_lists, st.randoms(use_true_random=False))
def test_accuracy_bounded_and_order_invariant(pts, rnd):
    region = Region(boxes=[[100, 100, 300, 250], [400, 50, 420, 470]], size=(640, 480))
    acc = point_accuracy(pts, region)
    shuffled = list(pts)
    rnd.shuffle(shuffled)
    assert 0.0 <= acc <= 1.0
    assert acc == point_accuracy(shuffled, region)
    assert acc == pytest.approx(sum(bool(region.contains([p])[0]) for p in pts) / len(pts) if pts else 0.0)


def _brute_hits(pts, boxes, size) -> int:
    """Independent reference: each point against each box by hand (closed boxes, inside the image)."""
    w, h = size
    hits = 0
    for x, y in pts:
        in_image = 0 <= x < w and 0 <= y < h
        hits += in_image and any(x1 <= x <= x2 and y1 <= y <= y2 for x1, y1, x2, y2 in boxes)
    return hits


@given(point_lists)
def test_hits_are_the_counts_behind_accuracy(pts):
    boxes = [[100, 100, 300, 250], [400, 50, 420, 470]]
    region = Region(boxes=boxes, size=(640, 480))
    hits, total = point_hits(pts, region)
    assert total == len(pts)
    assert hits == _brute_hits(pts, boxes, (640, 480))
    assert point_accuracy(pts, region) == (hits / total if total else 0.0)


def test_hits_on_a_bare_mask_and_on_no_points():
    mask = np.zeros((4, 6), bool)
    mask[1, 2] = True
    assert point_hits([[2.0, 1.0], [2.99, 1.99], [3.0, 1.0], [np.nan, 1.0]], mask) == (2, 4)
    assert point_hits([], mask) == (0, 0)


# -- box_points -----------------------------------------------------------------------------
def test_grid9_is_centres_of_a_3x3_partition():
    pts = box_points([30, 60, 0, 0])  # swapped corners are normalised
    xs, ys = sorted(set(pts[:, 0])), sorted(set(pts[:, 1]))
    assert pts.shape == (9, 2)
    assert xs == pytest.approx([5, 15, 25]) and ys == pytest.approx([10, 30, 50])


def test_center_and_unknown_strategies():
    assert box_points([0, 0, 10, 4], "center").tolist() == [[5.0, 2.0]]
    with pytest.raises(ValueError, match="box_hit_fraction"):
        box_points([0, 0, 1, 1], "dense")
    with pytest.raises(ValueError, match="known"):
        box_points([0, 0, 1, 1], "random")
    with pytest.raises(ValueError, match="one box"):
        box_points([[0, 0, 1, 1]] * 2)


# -- box_hit_fraction -----------------------------------------------------------------------
def test_dense_fraction_counts_half_open_pixel_ranges():
    mask = np.zeros((4, 5), bool)
    mask[1:3, 1:4] = True
    assert box_hit_fraction([1, 1, 4, 3], mask) == 1.0
    assert box_hit_fraction([0, 0, 5, 4], mask) == pytest.approx(6 / 20)
    assert box_hit_fraction([1.5, 1, 4, 3], mask) == pytest.approx(1.0)  # columns 2, 3
    assert box_hit_fraction([0.2, 0.2, 1.2, 1.2], mask) == 1.0  # only pixel (1, 1)


def test_dense_pixels_outside_image_are_misses_and_degenerate_boxes_score_zero():
    mask = np.ones((4, 4), bool)
    assert box_hit_fraction([-4, 0, 4, 4], mask) == pytest.approx(0.5)
    assert box_hit_fraction([2, 2, 2, 3], mask) == 0.0
    assert box_hit_fraction([np.nan, 0, 2, 2], mask) == 0.0
    assert box_hit_fraction([0, 0, np.inf, 2], mask) == 0.0


def test_dense_accepts_many_boxes_and_a_region_with_raster():
    region = Region(boxes=[0, 0, 9, 9], size=(20, 10))  # integer points 0..9 -> 10x10 pixels
    out = box_hit_fraction(np.array([[0, 0, 10, 10], [0, 0, 20, 10], [10, 0, 20, 10]]), region)
    assert isinstance(out, np.ndarray)
    assert out.tolist() == pytest.approx([1.0, 0.5, 0.0])
    with pytest.raises(ValueError, match="width= and height="):
        box_hit_fraction([0, 0, 1, 1], Region(boxes=[0, 0, 9, 9]))
    assert box_hit_fraction([0, 0, 2, 2], Region(boxes=[0, 0, 9, 9]), width=4, height=4) == 1.0


def test_summed_area_can_be_reused():
    mask = np.eye(8, dtype=bool)
    sat = summed_area(mask)
    assert box_hit_fraction([0, 0, 8, 8], sat) == pytest.approx(1 / 8)
    with pytest.raises(TypeError, match="raster"):
        summed_area("mask.png")


box_coord = st.floats(-20, 60, allow_nan=False)


@settings(max_examples=80)
@given(
    st.integers(1, 30), st.integers(1, 30), st.integers(0, 2**32 - 1),
    st.lists(st.tuples(box_coord, box_coord, box_coord, box_coord), min_size=1, max_size=8),
)
def test_dense_equals_brute_force_enumeration(w, h, seed, boxes):
    mask = np.random.default_rng(seed).random((h, w)) < 0.4
    got = box_hit_fraction(np.array(boxes), mask)
    want = [_brute_fraction(b, mask) for b in boxes]
    assert got.tolist() == pytest.approx(want, abs=1e-12)
    assert box_hit_fraction(boxes[0], mask) == pytest.approx(want[0], abs=1e-12)


@settings(max_examples=80)
@given(
    st.integers(1, 30), st.integers(1, 30), st.integers(0, 2**32 - 1),
    st.lists(st.tuples(box_coord, box_coord, box_coord, box_coord), min_size=1, max_size=40),
    st.sampled_from(["array", "fresh-region", "cached-region", "box-region"]),
)
def test_direct_slices_and_the_table_agree_exactly(w, h, seed, boxes, kind):
    """Whichever path scores the boxes (slices for few or small boxes, the region's kept table
    for many), the result is the brute-force count, bit for bit."""
    rng = np.random.default_rng(seed)
    mask = rng.random((h, w)) < 0.4
    if kind == "box-region":
        region = Region(boxes=[[1, 1, w / 2, h / 2], [w / 3, 0, w - 1, h / 3]], size=(w, h))
        mask = region.raster()
    else:
        region = mask if kind == "array" else Region(mask=mask)
    if kind == "cached-region":
        region.summed_area()
    want = [_brute_fraction(b, mask) for b in boxes]
    assert box_hit_fraction(np.array(boxes), region).tolist() == want
    assert [box_hit_fraction(list(b), region) for b in boxes] == want
    assert [box_hit_fraction(np.array(b), region) for b in boxes] == want


def test_region_builds_its_table_once_and_reuses_it():
    mask = np.random.default_rng(1).random((48, 64)) < 0.5
    region = Region(mask=mask)
    few = np.array([[0, 0, 4, 4], [10, 10, 12, 14]], dtype=float)
    box_hit_fraction(few, region)
    assert region.cached_summed_area() is None  # small boxes are summed from the mask directly
    many = np.tile([[-5.0, -5.0, 70.0, 50.0]], (10, 1))
    box_hit_fraction(many, region)
    table = region.cached_summed_area()
    assert table is not None and summed_area(region) is table
    box_hit_fraction([0, 0, 3, 3], region)
    assert region.cached_summed_area() is table
    assert not region.raster().flags.writeable  # kept, so it must not be changed in place


@settings(max_examples=40)
@given(st.integers(-5, 30), st.integers(-5, 30), st.integers(-5, 30), st.integers(-5, 30))
def test_dense_matches_region_contains_on_integer_pixels(x1, y1, x2, y2):
    region = Region(boxes=[[3, 4, 12.5, 9], [15, 0, 18, 20]], size=(25, 20))
    xs, ys = np.meshgrid(np.arange(min(x1, x2), max(x1, x2)), np.arange(min(y1, y2), max(y1, y2)))
    pix = np.stack([xs.ravel(), ys.ravel()], axis=1)
    want = region.contains(pix).mean() if len(pix) else 0.0
    assert box_hit_fraction([x1, y1, x2, y2], region) == pytest.approx(want)


# -- soft variant ---------------------------------------------------------------------------
def test_grey_mean_averages_levels_and_handles_outside_pixels():
    grey = np.zeros((4, 4))
    grey[0, 0], grey[0, 1] = 1.0, 0.5
    assert box_grey_mean([0, 0, 2, 1], grey) == pytest.approx(0.75)
    assert box_grey_mean([-2, 0, 2, 1], grey) == pytest.approx(1.5 / 4)
    assert box_grey_mean([-2, 0, 2, 1], grey, outside="drop") == pytest.approx(0.75)
    assert box_grey_mean([10, 10, 12, 12], grey, outside="drop") == 0.0
    with pytest.raises(ValueError, match="outside"):
        box_grey_mean([0, 0, 1, 1], grey, outside="clip")


def test_grey_mean_reads_region_grey_levels():
    mask = np.zeros((3, 3), np.uint8)
    mask[0, 0] = 255
    mask[0, 1] = 51
    assert box_grey_mean([0, 0, 2, 1], Region(mask=mask)) == pytest.approx((1.0 + 0.2) / 2)
    with pytest.raises(ValueError, match="no mask"):
        box_grey_mean([0, 0, 1, 1], Region(boxes=[0, 0, 1, 1]))
