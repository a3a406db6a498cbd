"""Pinhole camera arithmetic and depth-image reading: pixels <-> camera-frame metres."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from vabench.errors import ExecutorError

__all__ = [
    "ExecutorError",
    "as_intrinsics",
    "back_project",
    "project",
    "rays",
    "read_depth",
    "depth_at",
    "surface_normals",
    "local_planes",
]

#: Depth images above this many pixels are rejected before decoding.
_MAX_DEPTH_PIXELS = 64_000_000


def as_intrinsics(K: Any) -> np.ndarray:
    """``K`` as a validated float (3, 3) pinhole matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``."""
    try:
        arr = np.asarray(K, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ExecutorError(f"intrinsics must be a 3x3 matrix of numbers, got {K!r}") from exc
    if arr.shape != (3, 3):
        raise ExecutorError(
            f"intrinsics must be a 3x3 matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ExecutorError("intrinsics contain NaN or inf")
    if arr[0, 0] <= 0 or arr[1, 1] <= 0:
        raise ExecutorError(f"intrinsics need positive focal lengths fx, fy; got {arr[0, 0]}, {arr[1, 1]}")
    if not np.allclose(arr[2], [0.0, 0.0, 1.0]) or abs(arr[1, 0]) > 1e-12:
        raise ExecutorError(f"intrinsics must have the form [[fx, s, cx], [0, fy, cy], [0, 0, 1]], got {arr.tolist()}")
    return arr


def rays(uv: Any, K: Any) -> np.ndarray:
    """Camera rays ``K⁻¹·[u, v, 1]`` (N, 3) with unit z, so a ray times a z-depth is a 3D point."""
    Kv = as_intrinsics(K)
    pts = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    hom = np.column_stack([pts, np.ones(len(pts))])
    return np.linalg.solve(Kv, hom.T).T


def back_project(uv: Any, depth_m: Any, K: Any) -> np.ndarray:
    """Pixels (N, 2) at z-depths ``depth_m`` (N,) in metres → camera-frame points (N, 3)."""
    r = rays(uv, K)
    d = np.broadcast_to(np.asarray(depth_m, dtype=np.float64).reshape(-1), (len(r),))
    return r * d[:, None]


def project(xyz: Any, K: Any) -> np.ndarray:
    """Camera-frame points (N, 3) → pixels (N, 2); points at or behind the camera give NaN."""
    Kv = as_intrinsics(K)
    pts = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
    hom = pts @ Kv.T
    z = hom[:, 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = hom[:, :2] / z
    uv[(pts[:, 2] <= 0) | ~np.isfinite(z[:, 0])] = np.nan
    return uv


def read_depth(source: Any, depth_scale: float = 1000.0) -> np.ndarray:
    """A depth image (16-bit PNG/TIFF, or ``.npy``) as float metres (H, W); 0 marks a hole.

    ``source`` is a path, raw bytes, an ``ImageRef``, or an array (already in raw units).
    Metres = raw value / ``depth_scale`` (1000 for millimetre PNGs).
    """
    if not depth_scale or not np.isfinite(depth_scale) or depth_scale <= 0:
        raise ExecutorError(f"depth_scale must be a positive number (1000 for millimetres), got {depth_scale!r}")
    if isinstance(source, np.ndarray):
        raw = source
    else:
        raw = _decode_depth(source)
    if raw.ndim == 3:
        if raw.shape[2] != 1 and not np.all(raw == raw[..., :1]):
            raise ExecutorError(f"depth image has {raw.shape[2]} channels; save depth as one 16-bit channel")
        raw = raw[..., 0]
    if raw.ndim != 2:
        raise ExecutorError(f"depth must be a 2-D image, got shape {raw.shape}")
    out = raw.astype(np.float64) / float(depth_scale)
    out[~np.isfinite(out) | (out < 0)] = 0.0
    return out


def _decode_depth(source: Any) -> np.ndarray:
    """Raw depth values from a path, bytes or ``ImageRef`` (anything with ``read_bytes``)."""
    if hasattr(source, "read_bytes") and not isinstance(source, Path):
        data, where = source.read_bytes(), repr(source)
    else:
        path = Path(source)
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise ExecutorError(f"cannot read depth image {path}: {exc.strerror or exc}") from exc
        where = str(path)
    if data[:6] == b"\x93NUMPY":
        return np.load(io.BytesIO(data), allow_pickle=False)
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(data)) as im:
            w, h = im.size
            if w * h > _MAX_DEPTH_PIXELS:
                raise ExecutorError(f"depth image {where} is {w}x{h}, over {_MAX_DEPTH_PIXELS} pixels")
            if im.mode in ("RGB", "RGBA", "P"):
                raise ExecutorError(
                    f"depth image {where} is {im.mode} colour; save depth as a 16-bit grey PNG (mode I;16)"
                )
            return np.array(im)
    except (UnidentifiedImageError, OSError, SyntaxError) as exc:
        raise ExecutorError(f"depth image {where} is corrupt or not an image: {exc}") from exc


def _pixel_index(uv: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integer pixel (col, row) holding each continuous point, and which lie inside the image."""
    h, w = shape
    with np.errstate(invalid="ignore"):
        inside = np.isfinite(uv).all(axis=1) & (uv[:, 0] >= 0) & (uv[:, 1] >= 0) & (uv[:, 0] < w) & (uv[:, 1] < h)
    col = np.zeros(len(uv), dtype=np.intp)
    row = np.zeros(len(uv), dtype=np.intp)
    col[inside] = np.floor(uv[inside, 0]).astype(np.intp)
    row[inside] = np.floor(uv[inside, 1]).astype(np.intp)
    return col, row, inside


def depth_at(depth: np.ndarray, uv: Any, radius: int = 2) -> np.ndarray:
    """Depth (N,) at each pixel: median of the valid (non-zero) values within ``radius`` pixels.

    NaN where the point lies outside the image or its whole neighbourhood is a hole, so a
    single missing pixel never makes a target unreachable and a real gap is never invented.
    """
    depth = np.asarray(depth, dtype=np.float64)
    pts = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    col, row, inside = _pixel_index(pts, depth.shape)
    out = np.full(len(pts), np.nan)
    h, w = depth.shape
    r = max(int(radius), 0)
    for i in np.flatnonzero(inside):
        win = depth[max(row[i] - r, 0) : min(row[i] + r + 1, h), max(col[i] - r, 0) : min(col[i] + r + 1, w)]
        vals = win[(win > 0) & np.isfinite(win)]
        if vals.size:
            out[i] = float(np.median(vals))
    return out


def local_planes(depth: np.ndarray, uv: Any, K: Any, radius: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Planes fitted to the surface around each pixel: unit normals facing the camera, and a point on each.

    A least-squares plane (SVD) through the back-projected pixels of the ``(2·radius+1)²``
    window whose depth is within ``max(1 cm, 4 %)`` of the pixel's own, so a window that
    straddles an occluding edge fits the surface the pixel belongs to. NaN where fewer than
    three non-collinear pixels remain (off the image, holes).
    """
    depth = np.asarray(depth, dtype=np.float64)
    Kv = as_intrinsics(K)
    pts = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    col, row, inside = _pixel_index(pts, depth.shape)
    ref = depth_at(depth, pts, radius=0)
    normals = np.full((len(pts), 3), np.nan)
    centres = np.full((len(pts), 3), np.nan)
    h, w = depth.shape
    r = max(int(radius), 1)
    for i in np.flatnonzero(inside & np.isfinite(ref)):
        r0, r1 = max(row[i] - r, 0), min(row[i] + r + 1, h)
        c0, c1 = max(col[i] - r, 0), min(col[i] + r + 1, w)
        win = depth[r0:r1, c0:c1]
        tol = max(0.01, 0.04 * ref[i])
        ys, xs = np.nonzero((win > 0) & np.isfinite(win) & (np.abs(win - ref[i]) <= tol))
        if ys.size < 3:
            continue
        # Pixel centres (+0.5): the depth of pixel (i, j) is the surface seen through its centre.
        cloud = back_project(np.column_stack([xs + c0 + 0.5, ys + r0 + 0.5]), win[ys, xs], Kv)
        mean = cloud.mean(axis=0)
        _, sv, vt = np.linalg.svd(cloud - mean, full_matrices=False)
        if sv.size < 2 or sv[1] <= 1e-9:
            continue  # collinear pixels: no plane
        n = vt[-1]
        if np.dot(n, mean) > 0:
            n = -n  # face the camera (the camera sits at the origin)
        normals[i], centres[i] = n / np.linalg.norm(n), mean
    return normals, centres


def surface_normals(depth: np.ndarray, uv: Any, K: Any, radius: int = 2) -> np.ndarray:
    """Unit surface normals (N, 3) at each pixel, facing the camera; NaN where too few depths."""
    return local_planes(depth, uv, K, radius)[0]
