"""The fixed palette of the colourised segmentation targets (SemLayer-Segmentation).

Part k of an icon (in paint order) is painted ``PALETTE[k % len(PALETTE)]``; the background
is white. Colours are far apart in RGB so that a generated image maps back to instances by
nearest palette colour.
"""

from __future__ import annotations

import numpy as np

PALETTE: tuple[tuple[int, int, int], ...] = (
    (230, 25, 75),    # red
    (60, 180, 75),    # green
    (0, 130, 200),    # blue
    (255, 225, 25),   # yellow
    (145, 30, 180),   # purple
    (70, 240, 240),   # cyan
    (245, 130, 48),   # orange
    (240, 50, 230),   # magenta
    (128, 128, 0),    # olive
    (0, 0, 128),      # navy
    (170, 110, 40),   # brown
    (250, 190, 212),  # pink
)
BACKGROUND: tuple[int, int, int] = (255, 255, 255)


def palette_array() -> np.ndarray:
    """``(len(PALETTE), 3)`` uint8."""
    return np.array(PALETTE, dtype=np.uint8)


def nearest_palette_index(rgb: np.ndarray, *, max_distance: float = 90.0) -> np.ndarray:
    """Index of the nearest palette colour per pixel, -1 for background or far-off pixels.

    ``rgb``: ``(H, W, 3)`` uint8 or float in 0..255. A pixel nearer to white or black than
    to every palette colour, or farther than ``max_distance`` from all, gets -1.
    """
    x = np.asarray(rgb, dtype=np.float32)[..., :3]
    colours = np.concatenate([palette_array().astype(np.float32), [[255, 255, 255], [0, 0, 0]]])
    d = np.linalg.norm(x[..., None, :] - colours[None, None], axis=-1)
    idx = d.argmin(axis=-1)
    best = d.min(axis=-1)
    idx = np.where((idx >= len(PALETTE)) | (best > max_distance), -1, idx)
    return idx.astype(np.int64)
