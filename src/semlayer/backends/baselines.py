"""Baselines the benchmark compares the classical pipeline against.

- ``faces`` segmentation: every white face between strokes is a part, and every ink pixel
  joins its nearest face (no thin parts, no open strokes).
- ``none`` completion: the complete shape is the visible shape.
- ``convex`` completion: the convex hull of the visible shape, clipped to the area that
  some part covers (the classical completion without contours or order).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from semlayer.backends.classical.masks import bbox
from semlayer.backends.classical.segment import find_faces
from semlayer.types import AmodalPart, Drawing, VisiblePart


@dataclass(frozen=True)
class FacesSegmenter:
    min_face_area: float = 0.2

    def segment(self, drawing: Drawing) -> list[VisiblePart]:
        from scipy import ndimage

        w = drawing.stroke_width
        faces, white = find_faces(drawing.ink, self.min_face_area * w * w)
        if not faces.any():
            return [VisiblePart(id=0, mask=drawing.ink.copy(), kind="thin")]
        _, (iy, ix) = ndimage.distance_transform_edt(faces == 0, return_indices=True)
        nearest = np.where(~white | (faces > 0), faces[iy, ix], 0)
        return [
            VisiblePart(id=k - 1, mask=nearest == k, kind="closed", face=faces == k)
            for k in range(1, int(faces.max()) + 1)
        ]


@dataclass(frozen=True)
class NoCompletion:
    def complete(self, drawing: Drawing, parts: Sequence[VisiblePart]) -> list[AmodalPart]:
        return [
            AmodalPart(id=p.id, visible=p.mask, amodal=p.mask.copy(), kind=p.kind, fragments=(p.id,), method="none")
            for p in parts
        ]


@dataclass(frozen=True)
class ConvexHullCompletion:
    def complete(self, drawing: Drawing, parts: Sequence[VisiblePart]) -> list[AmodalPart]:
        from skimage.morphology import convex_hull_image

        covered = np.logical_or.reduce([p.mask for p in parts]) if parts else np.zeros(drawing.shape, bool)
        out = []
        for p in parts:
            box = bbox(p.mask, 1)
            hull = np.zeros_like(p.mask)
            if box is not None and p.kind == "closed":
                hull[box] = convex_hull_image(p.mask[box])
            amodal = (hull & covered) | p.mask
            out.append(AmodalPart(id=p.id, visible=p.mask, amodal=amodal, kind=p.kind, fragments=(p.id,), method="convex"))
        return out
