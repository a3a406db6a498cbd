"""Spline densification, clearance above the surface, JSON waypoints."""

from __future__ import annotations

import json

import numpy as np
import pytest
from executor_scenes import K, table_scene
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from vabench.adapters.executor import (
    TOP_DOWN,
    ExecutorError,
    clearance,
    densify,
    path_length,
    transform,
    waypoints,
)

point3 = st.tuples(*[st.floats(-1.0, 1.0, allow_nan=False)] * 3)
paths = st.lists(point3, min_size=2, max_size=8, unique=True)


def _spread(xyz: np.ndarray) -> bool:
    return bool(np.all(np.linalg.norm(np.diff(xyz, axis=0), axis=1) > 1e-3))


@settings(max_examples=50)
@given(xyz=paths, extra=st.integers(0, 60))
def test_densify_passes_through_every_waypoint(xyz, extra):
    xyz = np.array(xyz)
    assume(_spread(xyz))
    n = len(xyz) + extra
    out = densify(xyz, n=n)
    assert out.shape == (n, 3)
    np.testing.assert_array_equal(out[[0, -1]], xyz[[0, -1]])
    # each waypoint appears, in order: search for it from where the previous one was found (a
    # path may come back close to an earlier waypoint, so the nearest output point overall
    # need not be the one that passes through it)
    pos = 0
    for p in xyz:
        hits = np.flatnonzero(np.all(np.isclose(out[pos:], p), axis=1))
        assert hits.size, f"waypoint {p.tolist()} is not on the densified path after index {pos}"
        pos += int(hits[0])


@settings(max_examples=40)
@given(xyz=paths, spacing=st.floats(0.01, 0.5))
def test_densify_with_a_spacing(xyz, spacing):
    xyz = np.array(xyz)
    assume(_spread(xyz))
    out = densify(xyz, spacing_m=spacing)
    chords = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
    assert len(out) == int(np.ceil(chords / spacing).clip(min=1).sum()) + 1
    for p in xyz:
        assert np.min(np.linalg.norm(out - p, axis=1)) < 1e-12


def test_densify_of_collinear_points_is_straight_and_smooth_elsewhere():
    line = np.array([[0, 0, 1.0], [0.1, 0, 1.0], [0.3, 0, 1.0], [0.35, 0, 1.0]])
    out = densify(line, n=40)
    np.testing.assert_allclose(out[:, 1:], np.tile([0.0, 1.0], (40, 1)), atol=1e-12)
    assert np.all(np.diff(out[:, 0]) > 0)
    arc = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, np.pi / 2, 5)])
    dense = densify(arc, n=101)
    np.testing.assert_allclose(np.linalg.norm(dense[:, :2], axis=1), 1.0, atol=2e-3)  # a spline, not a polyline
    assert path_length(dense) == pytest.approx(np.pi / 2, rel=1e-3)


def test_densify_handles_repeats_and_rejects_bad_requests():
    rep = np.array([[0, 0, 1.0], [0, 0, 1.0], [0.2, 0, 1.0]])
    out = densify(rep, n=5)
    np.testing.assert_allclose(out[:, 0], [0, 0.05, 0.1, 0.15, 0.2])
    assert densify(np.array([[1.0, 2, 3], [1.0, 2, 3]])).shape == (1, 3)
    with pytest.raises(ExecutorError, match="not both"):
        densify(rep, n=5, spacing_m=0.1)
    with pytest.raises(ExecutorError, match="at least as many"):
        densify(np.eye(3), n=2)
    with pytest.raises(ExecutorError, match="NaN"):
        densify([[0, 0, np.nan], [1, 1, 1]])


def test_waypoints_json_with_default_and_given_orientation():
    xyz = np.array([[0.1, 0.2, 0.9], [0.15, 0.1, 0.8]])
    wps = waypoints(xyz)
    assert json.loads(json.dumps(wps)) == wps
    assert wps[0] == {"position": [0.1, 0.2, 0.9], "orientation": list(TOP_DOWN)}
    given_q = waypoints(xyz, orientation=[0, 0, 0, 2.0])
    assert all(w["orientation"] == [0.0, 0.0, 0.0, 1.0] for w in given_q)
    with pytest.raises(ExecutorError, match="quaternion"):
        waypoints(xyz, orientation=[1, 0, 0])
    with pytest.raises(ExecutorError, match="zero length"):
        waypoints(xyz, orientation=[0, 0, 0, 0])


def test_clearance_is_the_height_above_an_oblique_table():
    scene = table_scene()
    heights = np.array([0.0, 0.03, 0.1, -0.02])
    world = np.array([[0.05, 0.1, h] for h in heights])
    c = clearance(scene.to_camera(world), scene.depth, K)
    np.testing.assert_allclose(c, heights, atol=2e-3)
    # the line-of-sight gap would overstate it: the camera looks down at ~45 degrees
    gap = scene.depth[tuple(np.floor(scene.pixel(world[2:3])[0, ::-1]).astype(int))] - scene.to_camera(world[2:3])[0, 2]
    assert gap > 1.2 * heights[2]


def test_clearance_over_a_box_and_off_image():
    scene = table_scene(box=(-0.1, 0.05, 0.1, 0.2, 0.12))
    c = clearance(scene.to_camera([[0.0, 0.12, 0.15], [3.0, 0.1, 0.0]]), scene.depth, K)
    assert c[0] == pytest.approx(0.03, abs=3e-3)
    assert np.isnan(c[1])


def test_transform_applies_a_rigid_motion():
    T = np.eye(4)
    T[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    T[:3, 3] = [1, 2, 3]
    np.testing.assert_allclose(transform([[1.0, 0, 0]], T), [[1, 3, 3]])
    with pytest.raises(ExecutorError, match="4x4"):
        transform([[1.0, 0, 0]], np.eye(3))
