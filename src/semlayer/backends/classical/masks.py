"""Mask helpers shared by the classical backends (bool arrays, (H, W), y down)."""

from __future__ import annotations

import numpy as np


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


def dilate(mask: np.ndarray, radius: float) -> np.ndarray:
    """Euclidean dilation: pixels whose centre lies within ``radius`` of a ``mask`` pixel centre."""
    from scipy import ndimage

    if radius <= 0 or not mask.any():
        return mask.copy()
    m = int(np.ceil(radius)) + 1
    box = bbox(mask, m)
    out = np.zeros_like(mask)
    crop = mask[box]
    out[box] = ndimage.distance_transform_edt(~crop) <= radius
    return out


def erode(mask: np.ndarray, radius: float) -> np.ndarray:
    """Euclidean erosion: pixels farther than ``radius`` from every pixel outside ``mask``."""
    from scipy import ndimage

    if radius <= 0 or not mask.any():
        return mask.copy()
    box = bbox(mask, 2)
    out = np.zeros_like(mask)
    crop = np.pad(mask[box], 1)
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
    yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
    return xx * xx + yy * yy <= radius * radius
