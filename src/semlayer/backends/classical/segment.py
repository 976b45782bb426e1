"""Classical segmentation of a line drawing into visible part instances.

1. Faces: the white regions between strokes. The region touching the image border is the
   background; tiny faces (junction specks) count as ink.
2. Thin parts: ink too thick to be a stroke (a disk of radius ``thin_radius * w`` fits in
   it) is a part whose shape is so thin that its fill is all ink.
3. Open strokes: ink with the same face on both sides (a mouth inside a face, a crease) is a
   part of its own. Found from the nearest-face field of the ink: a stroke that separates
   two faces has two nearest faces across its centre line, an open stroke only one.
4. Every other ink pixel joins its nearest part (the paper's refinement: unlabelled pixels
   take the label of the nearest labelled pixel).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from semlayer.backends.classical.masks import bbox, dilate
from semlayer.types import Drawing, VisiblePart


@dataclass(frozen=True)
class ClassicalSegmenter:
    min_face_area: float = 0.2
    """Faces smaller than ``min_face_area * w**2`` pixels are junction specks (ink)."""
    thin_radius: float = 0.85
    """Ink where a disk of radius ``thin_radius * w`` fits is a thin part (strokes fit
    ``0.5 * w``; stroke junctions up to about ``0.71 * w``)."""
    min_thin_area: float = 2.5
    """Thin parts smaller than ``min_thin_area * w**2`` pixels are dropped into their neighbours."""
    min_open_area: float = 2.0
    """Open strokes need at least ``min_open_area * w**2`` pixels (about two widths long)."""

    def segment(self, drawing: Drawing) -> list[VisiblePart]:
        from scipy import ndimage

        ink = drawing.ink
        w = float(drawing.stroke_width)
        h, wd = ink.shape

        # 1. Faces between strokes; the border-touching region is the background.
        labels, n = ndimage.label(~ink)
        border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
        sizes = np.bincount(labels.ravel(), minlength=n + 1)
        is_face = np.ones(n + 1, dtype=bool)
        is_face[0] = False
        is_face[border] = False
        is_face &= sizes >= max(2.0, self.min_face_area * w * w)
        is_bg = np.zeros(n + 1, dtype=bool)
        is_bg[border] = True
        is_bg[0] = False
        # Ink plus junction specks; ``face_id`` maps labels to face numbers (0 = background).
        face_id = np.zeros(n + 1, dtype=np.int64)
        face_labels = np.flatnonzero(is_face)
        face_id[face_labels] = np.arange(1, face_labels.size + 1)
        white = is_face[labels] | is_bg[labels]
        ink2 = ~white

        # Nearest white pixel of every ink pixel, and the distance to it.
        dist, (iy, ix) = ndimage.distance_transform_edt(ink2, return_indices=True)
        nearest_face = face_id[labels[iy, ix]]
        nearest_face[white] = face_id[labels[white]]

        # 2. Thin parts: where a disk of radius r0 fits inside the ink.
        r0 = self.thin_radius * w
        seeds = ink2 & (dist > r0 + 0.5)
        thin = dilate(seeds, r0 + 0.5) & ink2 if seeds.any() else np.zeros_like(ink)
        thin_labels, n_thin = ndimage.label(thin, structure=np.ones((3, 3)))
        if n_thin:
            thin_sizes = np.bincount(thin_labels.ravel(), minlength=n_thin + 1)
            keep = thin_sizes >= self.min_thin_area * w * w
            keep[0] = False
            thin_labels = np.where(keep[thin_labels], thin_labels, 0)

        # 3. Open strokes: ink whose neighbourhood (about one stroke width) sees one face only.
        half = int(np.ceil(w / 2.0)) + 1
        size = 2 * half + 1
        lo = ndimage.minimum_filter(nearest_face, size=size)
        hi = ndimage.maximum_filter(nearest_face, size=size)
        separating = ink2 & (lo != hi)
        open_ink = ink2 & ~separating & (thin_labels == 0)
        open_labels, n_open = ndimage.label(open_ink, structure=np.ones((3, 3)))
        if n_open:
            open_sizes = np.bincount(open_labels.ravel(), minlength=n_open + 1)
            keep = open_sizes >= self.min_open_area * w * w
            keep[0] = False
            open_labels = np.where(keep[open_labels], open_labels, 0)

        # 4. Seeds of every part; each remaining ink pixel joins its nearest seed.
        seed_id = np.zeros((h, wd), dtype=np.int64)  # 0 = none
        kinds: list[str] = []
        faces: list[np.ndarray | None] = []
        face_map = face_id[labels] * is_face[labels]
        next_id = 1
        face_seed: dict[int, int] = {}
        for f in range(1, face_labels.size + 1):
            face_seed[f] = next_id
            kinds.append("closed")
            next_id += 1
        seed_id[face_map > 0] = np.array([0] + [face_seed[f] for f in range(1, face_labels.size + 1)])[face_map[face_map > 0]]
        for lab_img, kind in ((thin_labels, "thin"), (open_labels, "open")):
            ids = np.unique(lab_img[lab_img > 0])
            for lab in ids:
                seed_id[lab_img == lab] = next_id
                kinds.append(kind)
                next_id += 1
        if next_id == 1:
            # Nothing but background and thin strokes: the whole ink is one part.
            ink_labels, n_ink = ndimage.label(ink2, structure=np.ones((3, 3)))
            for lab in range(1, n_ink + 1):
                seed_id[ink_labels == lab] = next_id
                kinds.append("thin")
                next_id += 1
        box = bbox(ink2 | (seed_id > 0), 1)
        crop = seed_id[box]
        _, (jy, jx) = ndimage.distance_transform_edt(crop == 0, return_indices=True)
        assigned = crop[jy, jx]
        part_map = np.zeros((h, wd), dtype=np.int64)
        region = ink2[box] | (crop > 0)
        part_map[box] = np.where(region, assigned, 0)

        parts: list[VisiblePart] = []
        for pid in range(1, next_id):
            mask = part_map == pid
            if not mask.any():
                continue
            kind = kinds[pid - 1]
            face = (mask & white) if kind == "closed" else None
            parts.append(VisiblePart(id=len(parts), mask=mask, kind=kind, face=face))  # type: ignore[arg-type]
        return parts
