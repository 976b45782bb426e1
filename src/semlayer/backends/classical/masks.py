"""Mask helpers shared by the classical backends (bool arrays, (H, W), y down)."""

from __future__ import annotations

import math

import numpy as np

from semlayer.geometry.contours import LATTICE_SLACK


def bbox(mask: np.ndarray, margin: int = 0) -> tuple[slice, slice] | None:
    """Row and column slices of ``mask``'s bounding box grown by ``margin`` (clipped)."""
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    return (
        slice(max(0, rows[0] - margin), min(h, rows[-1] + margin + 1)),
        slice(max(0, cols[0] - margin), min(w, cols[-1] + margin + 1)),
    )


DISK_MAX_RADIUS = 12
"""Radii (pixels) up to which :func:`dilate` and :func:`erode` sweep a disk row by row; a
distance transform beyond (its cost does not grow with the radius). Both give the same
pixels."""


def _row_spread(mask: np.ndarray, k: int) -> np.ndarray:
    """Pixels with a ``mask`` pixel at most ``k`` columns away in their row."""
    if k <= 0:
        return mask.copy()
    h, w = mask.shape
    cs = np.zeros((h, w + 2 * k + 1), dtype=np.int32)
    np.cumsum(mask, axis=1, out=cs[:, k + 1 : w + k + 1])
    cs[:, w + k + 1 :] = cs[:, w + k : w + k + 1]
    return (cs[:, 2 * k + 1 : 2 * k + 1 + w] - cs[:, :w]) > 0


def _disk_dilate(mask: np.ndarray, radius: float) -> np.ndarray:
    """Pixels whose centre lies within ``radius`` of a ``mask`` pixel centre, within the
    array: for every row offset, the rows spread by the disk's half-width there."""
    h, _ = mask.shape
    r = int(math.floor(radius))
    out = np.zeros_like(mask)
    spread: dict[int, np.ndarray] = {}
    for dy in range(-min(r, h - 1), min(r, h - 1) + 1):
        k = int(math.floor(math.sqrt(max(radius * radius - dy * dy, 0.0))))
        if k not in spread:
            spread[k] = _row_spread(mask, k)
        rows = spread[k]
        if dy >= 0:
            out[dy:] |= rows[: h - dy]
        else:
            out[: h + dy] |= rows[-dy:]
    return out


def dilate(mask: np.ndarray, radius: float) -> np.ndarray:
    """Euclidean dilation: pixels whose centre lies within ``radius`` of a ``mask`` pixel centre."""
    from scipy import ndimage

    if radius <= 0 or not mask.any():
        return mask.copy()
    radius += LATTICE_SLACK
    m = int(np.ceil(radius)) + 1
    box = bbox(mask, m)
    out = np.zeros_like(mask)
    crop = mask[box]
    if radius <= DISK_MAX_RADIUS:
        out[box] = _disk_dilate(crop, radius)
    else:
        out[box] = ndimage.distance_transform_edt(~crop) <= radius
    return out


def erode(mask: np.ndarray, radius: float) -> np.ndarray:
    """Euclidean erosion: pixels farther than ``radius`` from every pixel outside ``mask``."""
    from scipy import ndimage

    if radius <= 0 or not mask.any():
        return mask.copy()
    radius += LATTICE_SLACK
    box = bbox(mask, 2)
    out = np.zeros_like(mask)
    crop = np.pad(mask[box], 1)
    if radius <= DISK_MAX_RADIUS:
        out[box] = ~_disk_dilate(~crop, radius)[1:-1, 1:-1]
    else:
        out[box] = ndimage.distance_transform_edt(crop)[1:-1, 1:-1] > radius
    return out


def largest_component(mask: np.ndarray) -> np.ndarray:
    from scipy import ndimage

    labels, n = ndimage.label(mask)
    if n <= 1:
        return mask.copy()
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return labels == int(sizes.argmax())


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``mask`` with its holes filled (computed on the bounding box only)."""
    from scipy import ndimage

    box = bbox(mask, 1)
    out = np.zeros_like(mask)
    if box is None:
        return out
    out[box] = ndimage.binary_fill_holes(mask[box])
    return out


def disk(radius: float) -> np.ndarray:
    r = int(np.ceil(radius))
    reach = radius + LATTICE_SLACK
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return xx * xx + yy * yy <= reach * reach
