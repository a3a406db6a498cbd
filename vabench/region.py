"""`Region`: the ground-truth target of a point item, a union of boxes and/or a mask, in pixels."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["Region"]

#: Up to this many point-box pairs, a boxes-only region answers `Region.contains` in plain
#: floats (a model's answer has a handful of points; the array path has a fixed cost of ~20 µs).
_FEW = 64


def _as_boxes(boxes: Any) -> np.ndarray:
    if boxes is None:
        return np.zeros((0, 4), dtype=np.float64)
    arr = np.asarray(boxes, dtype=np.float64)
    if arr.size == 0:
        return np.zeros((0, 4), dtype=np.float64)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise ValueError(f"boxes must have shape (4,) or (N, 4), got {np.shape(boxes)}")
    # Corners given swapped are normalised: x1 <= x2, y1 <= y2.
    x = np.sort(arr[:, [0, 2]], axis=1)
    y = np.sort(arr[:, [1, 3]], axis=1)
    return np.stack([x[:, 0], y[:, 0], x[:, 1], y[:, 1]], axis=1)


class Region:
    """A union of axis-aligned boxes and/or a binary mask, in original-image pixels.

    A point ``(x, y)`` is inside a box when ``x1 <= x <= x2 and y1 <= y <= y2``; inside
    the mask when it lies in the image and ``mask[floor(y), floor(x)]`` is true. Points
    outside the image (when the image size is known) and NaN/inf points are never inside.

    ``mask`` may be a boolean array, a grey-level ``uint8`` array (thresholded ``> 127``,
    as JPEG masks must be) or a zero-argument callable returning either, so that suites
    can defer decoding mask files until a sample is scored.
    """

    __slots__ = ("boxes", "_mask", "_mask_source", "_grey", "_size", "_rasters", "_tables")

    def __init__(
        self,
        boxes: Any = None,
        mask: np.ndarray | Callable[[], np.ndarray] | None = None,
        size: tuple[int, int] | None = None,
    ) -> None:
        self.boxes = _as_boxes(boxes)
        self._mask: np.ndarray | None = None
        self._grey: np.ndarray | None = None
        self._mask_source = mask
        if size is not None:
            size = (int(size[0]), int(size[1]))
        self._size = size
        self._rasters: dict[tuple[int, int], np.ndarray] = {}
        self._tables: dict[tuple[int, int], Any] = {}
        if mask is not None and not callable(mask):
            self._set_mask(np.asarray(mask))
        if self.boxes.shape[0] == 0 and mask is None:
            raise ValueError("a Region needs at least one box or a mask")

    # -- mask handling ---------------------------------------------------------------
    def _set_mask(self, arr: np.ndarray) -> None:
        if arr.ndim == 3:
            arr = arr[..., 0]
        if arr.ndim != 2:
            raise ValueError(f"mask must be a 2-D array, got shape {arr.shape}")
        if arr.dtype == bool:
            self._mask = arr  # grey levels (0.0 / 1.0) are made on first use
        else:
            grey = arr.astype(np.float64)
            if np.issubdtype(arr.dtype, np.floating) and grey.size and np.nanmax(grey) <= 1.0:
                self._mask = grey > 0.5
                self._grey = grey
            else:
                self._mask = grey > 127
                self._grey = grey / 255.0
        h, w = self._mask.shape
        if self._size is not None and self._size != (w, h):
            raise ValueError(f"mask is {w}x{h} but the image is {self._size[0]}x{self._size[1]}")
        self._size = (w, h)

    def _load(self) -> None:
        if self._mask is None and self._mask_source is not None:
            self._set_mask(np.asarray(self._mask_source()))  # type: ignore[operator]

    @property
    def has_mask(self) -> bool:
        return self._mask_source is not None

    @property
    def mask_source(self) -> Any:
        """What the mask was given as (an array, or the callable that loads it), without loading it."""
        return self._mask_source

    @property
    def mask(self) -> np.ndarray | None:
        """The boolean mask (H, W), or None for a boxes-only region."""
        self._load()
        return self._mask

    @property
    def grey(self) -> np.ndarray | None:
        """The mask as grey levels in [0, 1] (what soft-scoring peers read), or None."""
        self._load()
        if self._grey is None and self._mask is not None:
            self._grey = self._mask.astype(np.float64)
        return self._grey

    @property
    def size(self) -> tuple[int, int] | None:
        """Image size ``(width, height)`` when known."""
        self._load()
        return self._size

    # -- membership ------------------------------------------------------------------
    def contains(self, points: Any) -> np.ndarray:
        """Boolean array: which of ``points`` (shape (N, 2) or (2,)) lie inside the region."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.size == 0:
            return np.zeros(0, dtype=bool)
        pts = pts.reshape(-1, 2)
        if self._mask_source is None and len(pts) * self.boxes.shape[0] <= _FEW:
            return self._contains_few(pts)
        x, y = pts[:, 0], pts[:, 1]
        finite = np.isfinite(x) & np.isfinite(y)
        inside = np.zeros(len(pts), dtype=bool)
        if self.boxes.shape[0]:
            b = self.boxes
            with np.errstate(invalid="ignore"):
                hit = (
                    (x[:, None] >= b[None, :, 0])
                    & (x[:, None] <= b[None, :, 2])
                    & (y[:, None] >= b[None, :, 1])
                    & (y[:, None] <= b[None, :, 3])
                )
            inside |= hit.any(axis=1)
        mask = self.mask
        size = self._size
        if size is not None:
            w, h = size
            with np.errstate(invalid="ignore"):
                in_image = finite & (x >= 0) & (y >= 0) & (x < w) & (y < h)
        else:
            in_image = finite
        if mask is not None:
            idx = np.flatnonzero(in_image)
            if idx.size:
                xi = np.floor(x[idx]).astype(np.intp)
                yi = np.floor(y[idx]).astype(np.intp)
                inside[idx] |= mask[yi, xi]
        return inside & in_image

    def _contains_few(self, pts: np.ndarray) -> np.ndarray:
        """`contains` for a boxes-only region and a few points (a model's answer to one
        sample): the same comparisons in plain floats, without a dozen array operations."""
        boxes = self.boxes.tolist()
        size = self._size
        w, h = size if size is not None else (math.inf, math.inf)
        out = []
        for x, y in pts.tolist():
            if not (math.isfinite(x) and math.isfinite(y)):
                out.append(False)
            elif size is not None and not (0 <= x < w and 0 <= y < h):
                out.append(False)
            else:
                out.append(any(x1 <= x <= x2 and y1 <= y <= y2 for x1, y1, x2, y2 in boxes))
        return np.array(out, dtype=bool)

    def _image_size(self, width: int | None, height: int | None) -> tuple[int, int]:
        if width is None or height is None:
            if self.size is None:
                raise ValueError("raster() needs width and height for a boxes-only region without a size")
            return self.size
        return int(width), int(height)

    def raster(self, width: int | None = None, height: int | None = None) -> np.ndarray:
        """Boolean (H, W) image: pixel ``[y, x]`` is True when integer point (x, y) is inside.

        Computed once per size and kept (read-only): a region is immutable once built."""
        key = self._image_size(width, height)
        out = self._rasters.get(key)
        if out is None:
            out = self._rasterize(*key)
            out.flags.writeable = False
            self._rasters[key] = out
        return out

    def summed_area(self, width: int | None = None, height: int | None = None) -> Any:
        """The summed-area table of `raster` (`vabench.metrics.SummedArea`), built once per size, so
        dense box scoring costs O(1) per box however many calls score boxes on this region."""
        key = self._image_size(width, height)
        table = self._tables.get(key)
        if table is None:
            from vabench.metrics import SummedArea

            table = self._tables[key] = SummedArea(self.raster(*key))
        return table

    def cached_summed_area(self, width: int | None = None, height: int | None = None) -> Any:
        """The table when it has already been built for this size, else None (never builds it)."""
        if not self._tables:
            return None
        return self._tables.get(self._image_size(width, height))

    def _rasterize(self, width: int, height: int) -> np.ndarray:
        out = np.zeros((height, width), dtype=bool)
        for x1, y1, x2, y2 in self.boxes:
            if not np.all(np.isfinite([x1, y1, x2, y2])):
                continue
            xa, xb = max(int(np.ceil(x1)), 0), min(int(np.floor(x2)), width - 1)
            ya, yb = max(int(np.ceil(y1)), 0), min(int(np.floor(y2)), height - 1)
            if xa <= xb and ya <= yb:
                out[ya : yb + 1, xa : xb + 1] = True
        mask = self.mask
        if mask is not None:
            if mask.shape != (height, width):
                raise ValueError(f"mask is {mask.shape[1]}x{mask.shape[0]}, raster asked {width}x{height}")
            out |= mask
        if self._size is not None and (width, height) != self._size:
            # Pixels beyond the known image are never inside.
            w, h = self._size
            out[h:, :] = False
            out[:, w:] = False
        return out

    def __repr__(self) -> str:
        parts = []
        if self.boxes.shape[0]:
            parts.append(f"boxes={self.boxes.tolist()}")
        if self.has_mask:
            parts.append("mask=<loaded>" if self._mask is not None else "mask=<lazy>")
        if self._size is not None:
            parts.append(f"size={self._size}")
        return f"Region({', '.join(parts)})"
