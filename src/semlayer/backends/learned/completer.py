"""The ``refined`` completion backend: the classical completer, then, once the layer order
is known, the learned refiner redraws each part's area under the parts above it.

Only area that the parts above paint changes (grows or shrinks), so the drawing stays the
same: what the refiner decides is the hidden geometry, which the classical completer can
only continue from what shows (bridges, hulls, ellipses). The network
(:mod:`~semlayer.backends.learned.net`) runs in numpy on the weights shipped in the package
(``refiner.npz``, trained by ``semlayer train refiner`` on the training split).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from semlayer.backends.classical.complete import ClassicalCompleter
from semlayer.backends.classical.masks import dilate, erode
from semlayer.backends.learned import features as ft
from semlayer.types import AmodalPart, Drawing

WEIGHTS = Path(__file__).with_name("refiner.npz")
BATCH = 16


@lru_cache(maxsize=4)
def _net(path: str):
    from semlayer.backends.learned.net import RefinerNet

    return RefinerNet.load(path, len(ft.CHANNELS))


@dataclass(frozen=True)
class RefinedCompleter(ClassicalCompleter):
    weights: str = ""
    """A weights file (``.npz``); empty: the shipped :data:`WEIGHTS`."""
    grow: float = 1.0
    """A cell the completion left out is added where its logit is above this ... (chosen on
    ``cache/tune``, SVG input, fully visible / partly hidden mIoU: the classical completer
    97.98 / 79.24; grow 0: 97.05 / 81.02, 0.5: 97.84 / 80.46, 1: 98.01 / 80.12, before
    :attr:`keep`; with it, grow 1: 97.99 / 80.18)"""
    shrink: float = 0.0
    """... and a cell it holds is dropped where its logit is below minus this."""
    min_change: float = 1.0
    """A part is redrawn only where its painted area changes by at least this many ``w**2``."""
    keep: tuple[str, ...] = ("ellipse",)
    """Completion methods left as they are: an ellipse fitted to what shows is the exact
    shape whenever the test for it passes, and its outline is the input's own curve (on
    ``cache/tune``, w = 0: the refiner lowered its parts' mean amodal IoU)."""
    sliver: float = 1.0
    """A change must be wider than this many times the larger of half the stroke width and
    a cell."""

    def settle(self, drawing: Drawing, stack: Sequence[AmodalPart]) -> list[AmodalPart]:
        stack = super().settle(drawing, stack)
        if len(stack) < 2:
            return list(stack)
        net = _net(self.weights or str(WEIGHTS))
        return refine_stack(drawing, stack, net, grow=self.grow, shrink=self.shrink, keep=self.keep, min_change=self.min_change, sliver=self.sliver)


def refine_stack(
    drawing: Drawing,
    stack: Sequence[AmodalPart],
    net,
    *,
    grow: float = 0.0,
    shrink: float = 0.0,
    keep: tuple[str, ...] = (),
    min_change: float = 1.0,
    sliver: float = 1.0,
) -> list[AmodalPart]:
    """``stack`` (bottom to top) with each closed part's area under the parts above it
    redrawn by ``net``."""
    from scipy import ndimage

    w = float(drawing.stroke_width)
    amodal = [p.amodal for p in stack]
    visible, above, below = ft.stack_context(amodal)
    todo, crops, inputs = [], [], []
    for k, p in enumerate(stack):
        if p.kind != "closed" or p.method in keep or not above[k].any() or not visible[k].any():
            continue
        crop = ft.crop_for(p.amodal, above[k])
        if crop is None:
            continue
        todo.append(k)
        crops.append(crop)
        inputs.append(ft.part_inputs(visible[k], p.amodal, above[k], below[k], drawing.ink, w, crop))
    if not todo:
        return list(stack)
    logits = np.concatenate([net(np.stack(inputs[i : i + BATCH])) for i in range(0, len(inputs), BATCH)])
    out = list(stack)
    for k, crop, logit in zip(todo, crops, logits):
        p = stack[k]
        values, (rows, cols) = ft.upsample(logit, crop, drawing.shape)
        under = above[k][rows, cols]
        diff = np.zeros(drawing.shape, dtype=bool)
        had = p.amodal[rows, cols]
        diff[rows, cols] = under & np.where(had, values < -shrink, values > grow)
        # Only changes wider than a cell and than the stroke: slivers along the outlines of
        # the parts above are the resampling's blur, not a decision.
        core = erode(diff, max(w / 2.0, crop.side / ft.RESOLUTION) * sliver)
        if not core.any():
            continue
        labels, _ = ndimage.label(diff)
        hit = np.unique(labels[core])
        diff = np.isin(labels, hit[hit > 0])
        painted = (p.amodal ^ diff) | visible[k]
        labels, _ = ndimage.label(painted)
        kept = np.unique(labels[visible[k]])
        painted = np.isin(labels, kept[kept > 0])
        shape = erode(painted, w / 2.0)
        new = (dilate(shape, w / 2.0) & above[k]) | visible[k]
        if np.count_nonzero(new ^ p.amodal) < min_change * w * w:
            continue
        ring = ClassicalCompleter._traced_outline(shape, p.outline[0]) if p.outline else None
        if ring is None:
            continue
        out[k] = replace(p, amodal=new, shape=shape, outline=(ring,), method=p.method + "+refined")
    return out
