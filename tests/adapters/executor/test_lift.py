"""Affordance targets and shortest-path trace lifting."""

from __future__ import annotations

import numpy as np
import pytest
from executor_scenes import H, K, W, table_scene
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from vabench.adapters.executor import (
    ExecutorError,
    affordance_target,
    back_project,
    depth_at,
    lift_trace,
    path_length,
    project,
)

TABLE = table_scene()
BOX = table_scene(box=(-0.12, 0.05, 0.12, 0.22, 0.12))

pixel = st.tuples(st.floats(1.0, W - 1.0), st.floats(1.0, H - 1.0))
traces = st.lists(pixel, min_size=2, max_size=9)


@settings(max_examples=40)
@given(uv=traces, min_range=st.sampled_from([0.05, 0.9]), scene=st.sampled_from([TABLE, BOX]))
def test_lifted_trace_properties(uv, min_range, scene):
    uv = np.array(uv)
    res = lift_trace(uv, scene.depth, K, min_range)
    obs = depth_at(scene.depth, uv)
    # never longer than the raw-depth path
    assert path_length(res.xyz) <= path_length(res.raw_xyz) + 1e-9
    # endpoints keep their observed depths
    np.testing.assert_allclose(res.xyz[[0, -1]], res.raw_xyz[[0, -1]])
    np.testing.assert_allclose(res.xyz[[0, -1], 2], obs[[0, -1]])
    # every point on its camera ray, never behind the surface, never closer than min_range
    np.testing.assert_allclose(project(res.xyz, K), uv, atol=1e-6)
    assert np.all(res.xyz[:, 2] <= obs + 1e-9)
    assert np.all(res.xyz[1:-1, 2] >= np.minimum(min_range, obs[1:-1]) - 1e-9)
    np.testing.assert_allclose(res.raw_xyz, back_project(uv, obs, K))


@settings(max_examples=40)
@given(x0=st.integers(2, W - 3), y0=st.integers(2, H - 3), step=st.tuples(st.integers(-20, 20), st.integers(-15, 15)),
       t=st.integers(3, 10))
def test_straight_trace_over_flat_table_lifts_to_a_straight_segment(x0, y0, step, t):
    # Pixel centres, so the depth read is the plane's exact depth (1/z is linear in u, v).
    uv = np.array([x0 + 0.5, y0 + 0.5]) + np.arange(t)[:, None] * np.array(step, dtype=float)
    uv = uv[(uv[:, 0] > 2) & (uv[:, 0] < W - 2) & (uv[:, 1] > 2) & (uv[:, 1] < H - 2)]
    assume(len(uv) >= 3 and step != (0, 0))
    res = lift_trace(uv, TABLE.depth, K)
    p0, p1 = res.xyz[0], res.xyz[-1]
    seg = (p1 - p0) / np.linalg.norm(p1 - p0)
    off = res.xyz - p0
    dist_to_line = np.linalg.norm(off - (off @ seg)[:, None] * seg, axis=1)
    assert dist_to_line.max() < 1e-6
    assert path_length(res.xyz) == pytest.approx(np.linalg.norm(p1 - p0), abs=1e-6)
    assert np.abs(TABLE.to_world(res.xyz)[:, 2]).max() < 1e-6  # on the table


def test_straight_trace_at_any_subpixel_position_stays_near_the_table():
    uv = np.array([10.3, 100.7]) + np.linspace(0, 1, 8)[:, None] * np.array([135.1, -60.2])
    res = lift_trace(uv, TABLE.depth, K)
    assert np.abs(TABLE.to_world(res.xyz)[:, 2]).max() < 3e-3  # half-pixel depth sampling slack


def test_trace_over_a_box_is_shortened_and_clears_it():
    start, end = np.array([0.0, -0.05, 0.0]), np.array([0.0, 0.35, 0.0])
    world = start + np.linspace(0, 1, 8)[:, None] * (end - start)
    uv = BOX.pixel(world)
    res = lift_trace(uv, BOX.depth, K)
    assert res.converged, res.message
    assert path_length(res.xyz) < 0.97 * path_length(res.raw_xyz)
    assert np.all(res.xyz[:, 2] <= depth_at(BOX.depth, uv) + 1e-9)


def test_matches_a_brute_force_search_for_one_interior_point():
    uv = BOX.pixel(np.array([[0.0, -0.05, 0.0], [0.0, 0.15, 0.12], [0.05, 0.35, 0.0]]))
    res = lift_trace(uv, BOX.depth, K, 0.05)
    obs = depth_at(BOX.depth, uv)
    grid = np.linspace(0.05, obs[1], 20001)
    lengths = [path_length(back_project(uv, [obs[0], s, obs[2]], K)) for s in grid]
    assert path_length(res.xyz) == pytest.approx(min(lengths), abs=1e-6)
    slsqp = lift_trace(uv, BOX.depth, K, 0.05, method="SLSQP")
    assert path_length(slsqp.xyz) == pytest.approx(min(lengths), abs=1e-5)


def test_interior_holes_are_filled_and_endpoint_holes_are_errors():
    depth = TABLE.depth.copy()
    depth[:, 70:90] = 0.0  # a vertical strip with no depth returns
    uv = np.array([[20.0, 60.0], [60.0, 60.0], [80.0, 60.0], [100.0, 60.0], [140.0, 60.0]])
    res = lift_trace(uv, depth, K)
    assert np.isfinite(res.xyz).all()
    assert np.isfinite(res.observed_m).all()
    with pytest.raises(ExecutorError, match="no depth at the trace end"):
        lift_trace(np.array([[20.0, 60.0], [80.0, 60.0]]), depth, K)
    with pytest.raises(ExecutorError, match="trace start"):
        lift_trace(np.array([[-30.0, 60.0], [20.0, 60.0]]), depth, K)


def test_non_convergence_is_reported():
    uv = BOX.pixel(np.array([[0.0, -0.05, 0.0], [0.02, 0.1, 0.12], [0.0, 0.15, 0.12], [0.03, 0.2, 0.12],
                             [0.0, 0.25, 0.0], [0.05, 0.35, 0.0]]))
    res = lift_trace(uv, BOX.depth, K, maxiter=1)
    assert not res.converged
    assert res.message
    assert path_length(res.xyz) <= path_length(res.raw_xyz)


def test_bad_traces_are_rejected():
    with pytest.raises(ExecutorError, match="at least 2"):
        lift_trace([[10.0, 10.0]], TABLE.depth, K)
    with pytest.raises(ExecutorError, match="method"):
        lift_trace([[10.0, 10.0], [20.0, 20.0]], TABLE.depth, K, method="nelder-mead")
    two = lift_trace([[10.0, 10.0], [20.0, 20.0]], TABLE.depth, K)
    assert two.converged and np.allclose(two.xyz, two.raw_xyz)


def test_affordance_target_box_centre_and_point_choice():
    t = affordance_target(box=[40, 30, 60, 50], depth=TABLE.depth, K=K)
    np.testing.assert_allclose(t.uv, [50, 40])
    np.testing.assert_allclose(t.xyz, back_project([[50, 40]], depth_at(TABLE.depth, [[50, 40]]), K)[0])
    pts = [[10.0, 10.0], [50.0, 50.0], [52.0, 49.0], [51.0, 50.5], [150.0, 100.0]]
    assert affordance_target(box=[0, 0, 5, 5], points=pts, depth=TABLE.depth, K=K).uv.tolist() == [51.0, 50.5]
    assert affordance_target(points=pts, depth=TABLE.depth, K=K, choose="first").uv.tolist() == [10.0, 10.0]


def test_affordance_target_robust_to_holes_and_clear_when_impossible():
    depth = TABLE.depth.copy()
    depth[40, 50] = 0.0
    t = affordance_target(points=[[50.5, 40.5]], depth=depth, K=K)
    assert t.depth_m == pytest.approx(TABLE.depth[40, 50], abs=5e-3)
    with pytest.raises(ExecutorError, match="no depth at target"):
        affordance_target(points=[[500.0, 40.0]], depth=depth, K=K)
    with pytest.raises(ExecutorError, match="box or at least one"):
        affordance_target(depth=depth, K=K)
    with pytest.raises(ExecutorError, match="choose"):
        affordance_target(points=[[5.0, 5.0]], depth=depth, K=K, choose="mean")  # type: ignore[arg-type]
