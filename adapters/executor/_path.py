"""From 3D waypoints to an end-effector path: spline densification, clearance, JSON waypoints."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._camera import ExecutorError, as_intrinsics, local_planes, project

__all__ = ["TOP_DOWN", "densify", "waypoints", "clearance", "transform"]

#: Quaternion ``[x, y, z, w]``: 180° about x, so the tool's z axis points along −z of the
#: frame — the usual top-down grasp when the frame's z axis points up (a robot base frame).
TOP_DOWN: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

_DEFAULT_SAMPLES = 50


def _distinct(xyz: np.ndarray) -> np.ndarray:
    """Drop points that repeat their predecessor (a spline needs increasing chord parameters)."""
    keep = np.ones(len(xyz), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(xyz, axis=0), axis=1) > 1e-12
    return xyz[keep]


def _split(counts_total: int, chords: np.ndarray) -> np.ndarray:
    """Share ``counts_total`` intervals among segments by chord length, at least one each."""
    m = len(chords)
    extra = counts_total - m
    share = chords / chords.sum() * extra
    base = np.floor(share).astype(int)
    rest = extra - int(base.sum())
    if rest > 0:
        base[np.argsort(-(share - base), kind="stable")[:rest]] += 1
    return base + 1


def densify(xyz: Any, n: int | None = None, spacing_m: float | None = None) -> np.ndarray:
    """A smooth path through the waypoints (N, 3): a chord-length parameterised cubic spline.

    The samples include every waypoint exactly; the rest are spread over the segments in
    proportion to their chord length — ``n`` samples in all (default 50), or at most
    ``spacing_m`` of chord parameter apart. Repeated consecutive waypoints count once.
    """
    if n is not None and spacing_m is not None:
        raise ExecutorError("give densify a sample count n or a spacing in metres, not both")
    pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if not np.isfinite(pts).all():
        raise ExecutorError("waypoints contain NaN or inf")
    pts = _distinct(pts)
    if len(pts) < 2:
        return pts.copy()
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    t = np.concatenate([[0.0], np.cumsum(chords)])
    if spacing_m is not None:
        if not spacing_m > 0:
            raise ExecutorError(f"spacing must be a positive number of metres, got {spacing_m!r}")
        per = np.maximum(np.ceil(chords / spacing_m).astype(int), 1)
    else:
        total = _DEFAULT_SAMPLES if n is None else int(n)
        if total < len(pts):
            raise ExecutorError(f"densify needs at least as many samples as waypoints ({len(pts)}), got {total}")
        per = _split(total - 1, chords)
    bc = "natural" if len(pts) < 4 else "not-a-knot"
    # imported when a path is densified, not with the package (scipy costs ~0.3 s at start-up)
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(t, pts, bc_type=bc, axis=0)
    ts = [np.linspace(t[i], t[i + 1], k, endpoint=False) for i, k in enumerate(per)]
    ts.append(t[-1:])
    grid = np.concatenate(ts)
    out = spline(grid)
    # Exact waypoints at the knots (the spline interpolates them up to rounding).
    knots = np.concatenate([[0], np.cumsum(per)])
    out[knots] = pts
    return out


def clearance(path_xyz: Any, depth: np.ndarray, K: Any, *, radius: int = 2) -> np.ndarray:
    """Signed height (N,) of each path point above the observed surface, in metres.

    A point ``p`` seen at pixel ``q`` is measured against the surface the camera sees
    through ``q``: a plane fitted to the depth around ``q`` (normal ``n`` facing the
    camera, through ``S``), and the clearance is ``(p − S)·n`` — the perpendicular
    height above that local plane. For a flat table seen at any angle it is the height
    above the table; the line-of-sight gap (observed depth minus the point's depth) would
    overstate it by 1/cos(incidence) for an oblique camera. Negative means the point lies
    behind the visible surface (inside an obstacle). NaN where the point is off the
    image, behind the camera or over a hole.
    """
    Kv = as_intrinsics(K)
    p = np.asarray(path_xyz, dtype=np.float64).reshape(-1, 3)
    normals, centres = local_planes(depth, project(p, Kv), Kv, radius=radius)
    return np.einsum("ij,ij->i", p - centres, normals)


def transform(xyz: Any, T: Any) -> np.ndarray:
    """Points (N, 3) mapped by a 4×4 rigid transform (e.g. camera → robot base extrinsics)."""
    M = np.asarray(T, dtype=np.float64)
    if M.shape != (4, 4):
        raise ExecutorError(f"a transform must be a 4x4 matrix, got shape {M.shape}")
    pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    return pts @ M[:3, :3].T + M[:3, 3]


def _quaternion(orientation: Any) -> list[float]:
    q = np.asarray(TOP_DOWN if orientation is None else orientation, dtype=np.float64).reshape(-1)
    if q.shape != (4,) or not np.isfinite(q).all():
        raise ExecutorError(f"orientation must be a quaternion [x, y, z, w], got {orientation!r}")
    norm = float(np.linalg.norm(q))
    if norm < 1e-9:
        raise ExecutorError("orientation quaternion has zero length")
    return [float(v) for v in q / norm]


def waypoints(xyz: Any, orientation: Any = None) -> list[dict[str, list[float]]]:
    """JSON-ready end-effector waypoints: ``{"position": [x, y, z], "orientation": [x, y, z, w]}``.

    Positions are in the frame of ``xyz`` (the camera frame unless ``transform`` moved
    them); the orientation is ``TOP_DOWN`` or the unit quaternion supplied.
    """
    q = _quaternion(orientation)
    pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    if not np.isfinite(pts).all():
        raise ExecutorError("waypoints contain NaN or inf")
    return [{"position": [float(round(v, 6)) for v in p], "orientation": list(q)} for p in pts]

