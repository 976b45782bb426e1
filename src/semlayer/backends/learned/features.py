"""What the learned refiner sees of one part of an ordered stack, and how its answer is
put back on the canvas.

Each part is seen in a square crop around its completed shape, resampled to
:data:`RESOLUTION` pixels a side by area averaging (so every input is a coverage in
[0, 1]). The channels (:data:`CHANNELS`):

- ``visible``: what shows of the part in the stack;
- ``amodal``: its completion so far (the classical completer's);
- ``above``: the area the parts above it paint, where it may grow or shrink;
- ``below``: the area the parts below it paint;
- ``ink``: the drawing's strokes;
- ``canvas``: 1 inside the canvas, 0 in the padding of a crop that runs off it;
- ``width``: the stroke width in cells over :data:`WIDTH_SCALE` (at most 1), a constant
  channel: the scale.

The same code builds the training examples (:mod:`semlayer.training.refine`) and the
inference inputs, so the two cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RESOLUTION = 64
CHANNELS = ("visible", "amodal", "above", "below", "ink", "canvas", "width")
WIDTH_SCALE = 16.0
CROP_MARGIN = 0.5
"""The crop reaches this share of the completion's larger side beyond its box on every
side, where the parts above paint (the hidden rest of a part lies under them)."""


@dataclass(frozen=True)
class Crop:
    """A square window ``[y0, y0 + side) x [x0, x0 + side)`` of the canvas (it may run off
    the canvas)."""

    y0: int
    x0: int
    side: int

    def edges(self, res: int = RESOLUTION) -> np.ndarray:
        """Edges of the ``res`` cells along one axis, in crop pixels (each cell at least one
        pixel: ``side >= res``)."""
        return np.round(np.arange(res + 1) * (self.side / res)).astype(np.int64)


def _box(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1


def crop_for(amodal: np.ndarray, above: np.ndarray, res: int = RESOLUTION) -> Crop | None:
    """The crop for a part whose completion is ``amodal`` under the area ``above``; None
    for an empty part."""
    box = _box(amodal)
    if box is None:
        return None
    r0, r1, c0, c1 = box
    reach = CROP_MARGIN * max(r1 - r0, c1 - c0)
    h, w = amodal.shape
    e0, e1 = max(int(r0 - reach), 0), min(int(np.ceil(r1 + reach)), h)
    f0, f1 = max(int(c0 - reach), 0), min(int(np.ceil(c1 + reach)), w)
    near = _box(above[e0:e1, f0:f1])
    if near is not None:
        r0, r1 = min(r0, e0 + near[0]), max(r1, e0 + near[1])
        c0, c1 = min(c0, f0 + near[2]), max(c1, f0 + near[3])
    side = max(r1 - r0, c1 - c0, res)
    cy, cx = (r0 + r1) / 2.0, (c0 + c1) / 2.0
    return Crop(y0=int(round(cy - side / 2.0)), x0=int(round(cx - side / 2.0)), side=int(side))


def window(image: np.ndarray, crop: Crop) -> np.ndarray:
    """``image``'s pixels in ``crop``, zero where the crop runs off the canvas (float32)."""
    out = np.zeros((crop.side, crop.side), dtype=np.float32)
    h, w = image.shape
    y0, x0 = max(crop.y0, 0), max(crop.x0, 0)
    y1, x1 = min(crop.y0 + crop.side, h), min(crop.x0 + crop.side, w)
    if y1 > y0 and x1 > x0:
        out[y0 - crop.y0 : y1 - crop.y0, x0 - crop.x0 : x1 - crop.x0] = image[y0:y1, x0:x1]
    return out


def area_resample(image: np.ndarray, crop: Crop, res: int = RESOLUTION) -> np.ndarray:
    """Mean of ``image`` over each of the ``res x res`` cells of ``crop`` (float32)."""
    win = window(image, crop).astype(np.float64)
    integral = np.zeros((crop.side + 1, crop.side + 1))
    integral[1:, 1:] = win.cumsum(axis=0).cumsum(axis=1)
    e = crop.edges(res)
    total = integral[e[1:, None], e[None, 1:]] - integral[e[:-1, None], e[None, 1:]]
    total -= integral[e[1:, None], e[None, :-1]] - integral[e[:-1, None], e[None, :-1]]
    size = np.diff(e).astype(np.float64)
    return (total / (size[:, None] * size[None, :])).astype(np.float32)


def upsample(values: np.ndarray, crop: Crop, shape: tuple[int, int]) -> tuple[np.ndarray, tuple[slice, slice]]:
    """``values`` (``res x res`` cells of ``crop``) bilinearly interpolated at the centres of
    the canvas pixels the crop covers: the array and the canvas slices it belongs at."""
    from scipy import ndimage

    res = values.shape[0]
    h, w = shape
    y0, x0 = max(crop.y0, 0), max(crop.x0, 0)
    y1, x1 = min(crop.y0 + crop.side, h), min(crop.x0 + crop.side, w)
    scale = res / crop.side
    ys = (np.arange(y0, y1) - crop.y0 + 0.5) * scale - 0.5
    xs = (np.arange(x0, x1) - crop.x0 + 0.5) * scale - 0.5
    grid = np.meshgrid(ys, xs, indexing="ij")
    out = ndimage.map_coordinates(values.astype(np.float64), grid, order=1, mode="nearest")
    return out, (slice(y0, y1), slice(x0, x1))


def part_inputs(
    visible: np.ndarray,
    amodal: np.ndarray,
    above: np.ndarray,
    below: np.ndarray,
    ink: np.ndarray,
    stroke_width: float,
    crop: Crop,
    res: int = RESOLUTION,
) -> np.ndarray:
    """The ``(len(CHANNELS), res, res)`` float32 input for one part (see the module text)."""
    canvas = np.ones(visible.shape, dtype=np.float32)
    planes = [area_resample(m.astype(np.float32), crop, res) for m in (visible, amodal, above, below, ink, canvas)]
    planes.append(np.full((res, res), min(stroke_width * res / crop.side / WIDTH_SCALE, 1.0), dtype=np.float32))
    return np.stack(planes)


def stack_context(amodal: list[np.ndarray]) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """For a stack of completions (bottom to top): each part's visible mask, the area the
    parts above it paint and the area the parts below it paint."""
    n = len(amodal)
    shape = amodal[0].shape
    visible, above, below = [None] * n, [None] * n, [None] * n
    covered = np.zeros(shape, dtype=bool)
    for k in range(n - 1, -1, -1):
        above[k] = covered.copy()
        visible[k] = amodal[k] & ~covered
        covered |= amodal[k]
    covered = np.zeros(shape, dtype=bool)
    for k in range(n):
        below[k] = covered.copy()
        covered |= amodal[k]
    return visible, above, below  # type: ignore[return-value]
