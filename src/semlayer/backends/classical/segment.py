"""Classical segmentation of a line drawing into visible part instances.

1. Faces: the white regions between strokes. The region touching the image border is the
   background; tiny faces (junction specks) count as ink.
2. Thin parts: ink too thick to be a stroke (a disk of radius ``thin_radius * w`` fits in
   it) is a part whose shape is so thin that its fill is all ink; between two faces it must
   be thicker than two strokes side by side (``w + thin_margin``).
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


FRAME = 1
"""Pixels of paper added around the canvas before segmenting (and cut off again)."""


def find_faces(ink: np.ndarray, min_area: float) -> tuple[np.ndarray, np.ndarray]:
    """The white faces between strokes.

    Returns ``(faces, white)``: ``faces`` int64 ``(H, W)`` numbering the faces 1..F (0 for
    ink and background), ``white`` the faces plus the background (the white region that
    touches the image border). White specks smaller than ``min_area`` pixels are ink.
    """
    from scipy import ndimage

    labels, n = ndimage.label(~ink)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    is_face = sizes >= max(2.0, min_area)
    is_face[0] = False
    is_face[border] = False
    is_bg = np.zeros(n + 1, dtype=bool)
    is_bg[border] = True
    is_bg[0] = False
    face_id = np.zeros(n + 1, dtype=np.int64)
    face_labels = np.flatnonzero(is_face)
    face_id[face_labels] = np.arange(1, face_labels.size + 1)
    return face_id[labels], (is_face | is_bg)[labels]


def _large_components(mask: np.ndarray, min_area: float) -> np.ndarray:
    """8-connected components of ``mask`` with at least ``min_area`` pixels, numbered 1..K."""
    from scipy import ndimage

    labels, n = ndimage.label(mask, structure=np.ones((3, 3)))
    if not n:
        return labels
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    keep = sizes >= min_area
    keep[0] = False
    renumber = np.zeros(n + 1, dtype=np.int64)
    renumber[keep] = np.arange(1, int(keep.sum()) + 1)
    return renumber[labels]


def _drop_attached(labels: np.ndarray, ink: np.ndarray, min_area: float) -> np.ndarray:
    """Remove components smaller than ``min_area`` that touch ink outside themselves."""
    from scipy import ndimage

    n = int(labels.max())
    if not n:
        return labels
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    small = np.flatnonzero(sizes < min_area)
    small = small[small > 0]
    if small.size == 0:
        return labels
    out = labels.copy()
    for lab in small:
        box = bbox(labels == lab, 3)
        comp = labels[box] == lab
        ring = ndimage.binary_dilation(comp, iterations=2) & ~comp
        if (ring & ink[box]).any():
            out[box][comp] = 0
    renumber = np.zeros(n + 1, dtype=np.int64)
    kept = np.unique(out[out > 0])
    renumber[kept] = np.arange(1, kept.size + 1)
    return renumber[out]


def _drop_doubled_strokes(
    labels: np.ndarray, thick: np.ndarray, faces: np.ndarray, white: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Remove the thin-part components that are two strokes side by side: no pixel of
    ``thick`` ink (farther from white than a doubled stroke's half width) and at least two
    faces on their rim (the faces of the two parts whose outlines touch there). A thick bar
    or fold on one face's outline (a battery's base, a page's dog-ear) stays a part.
    Returns the renumbered labels and the removed components' pixels."""
    from scipy import ndimage

    n = int(labels.max())
    doubled = np.zeros(labels.shape, dtype=bool)
    if not n:
        return labels, doubled
    out = labels.copy()
    for lab, sl in enumerate(ndimage.find_objects(labels), start=1):
        if sl is None:
            continue
        win = tuple(slice(max(0, a.start - 3), a.stop + 3) for a in sl)
        comp = labels[win] == lab
        if (comp & thick[win]).any():
            continue
        rim = dilate(comp, 1.5) & ~comp & white[win]
        rim_faces = faces[win][rim]
        if len(np.unique(rim_faces[rim_faces > 0])) >= 2:
            out[win][comp] = 0
            doubled[win] |= comp
    if not doubled.any():
        return labels, doubled
    renumber = np.zeros(n + 1, dtype=np.int64)
    kept = np.unique(out[out > 0])
    renumber[kept] = np.arange(1, kept.size + 1)
    return renumber[out], doubled


@dataclass(frozen=True)
class ClassicalSegmenter:
    min_face_area: float = 0.2
    """Faces smaller than ``min_face_area * w**2`` pixels are junction specks (ink)."""
    thin_radius: float = 0.85
    """Ink where a disk of radius ``thin_radius * w`` fits is a thin part (strokes fit
    ``0.5 * w``; stroke junctions up to about ``0.71 * w``) ..."""
    thin_margin: float = 1.2
    """Thin parts between faces need a disk of radius ``w + thin_margin`` pixels: where the
    outlines of two neighbouring parts touch, the two strokes side by side fit ``w`` (and a
    pixel or so more, on the grid and where they meet at a grazing angle). Such a doubled
    stroke is no part; its ink goes to the faces on its two sides (see
    :func:`_drop_doubled_strokes`). Of the 112 thin parts that ``thin_radius`` alone found on
    ``cache/train6`` and ``cache/tune6``, 7 matched a true part and 59 were false positives.
    A plain ``1.2 * w`` for all thin parts did as well there but cost solid glyphs' bars and
    dog-ears (Font Awesome regular 98.4 -> 98.2 % fidelity). Visible PQ on train6 (SVG / PNG
    input) at 0 / 0.3 / 0.6 / 1.2 / 2 px: 88.7 / 88.3, 88.8 / 88.3, 88.9 / 88.6, 88.9 / 88.5,
    88.9 / 88.6 (88.3 / 87.9 without the rule); ``cache/tune6`` and the dev cases slightly
    preferred 1.2 to 0.6."""
    min_thin_area: float = 2.5
    """Thin parts smaller than ``min_thin_area * w**2`` pixels are dropped into their neighbours."""
    min_open_area: float = 2.0
    """Open strokes need at least ``min_open_area * w**2`` pixels (about two widths long)."""
    min_attached_area: float = 4.5
    """Thin parts and open strokes attached to other ink need ``min_attached_area * w**2``
    pixels: smaller ones are the ink wedges where strokes meet at a sharp tip or at a
    grazing junction, part of the outline they sit on (a free-standing dot stays a part)."""
    min_dot_area: float = 0.25
    max_speck_area: float = 9.0
    """A free-standing piece of ink (a dot) smaller than both ``min_dot_area * w**2`` and
    ``max_speck_area`` pixels of the input (canvas pixels for SVG input) is a speck (dust
    on a scan, a pixel of anti-aliasing beside a thick stroke): it belongs to no part, and
    the pipeline warns of it. A dot a stroke wide is ``0.79 * w**2``; the pipeline's
    undrawn-ink pieces (``pipeline.UNDRAWN_MIN_AREA``) use the same quarter of ``w**2``.
    The pixel bound keeps small details of solid glyphs, whose ``w`` is their bars' width,
    and the quarter of ``w**2`` a small bitmap's single pixels (a dot of a 24 px icon)."""

    def segment(self, drawing: Drawing, *, max_parts: int | None = None) -> list[VisiblePart]:
        """The visible parts; more than ``max_parts`` raise
        :class:`~semlayer.stages.segment.TooManyParts` before any mask is built."""
        from scipy import ndimage

        def check(count: int, *, at_least: bool) -> None:
            if max_parts is not None and count > max_parts:
                from semlayer.stages.segment import TooManyParts

                raise TooManyParts(count, max_parts, at_least=at_least)

        # Beyond the canvas lies paper: one pixel of it all round, so that ink drawn up to
        # the edge (an outline from edge to edge, Bootstrap's square) is a stroke between
        # a face and the background there, not a thick blob that sees one face only.
        ink = np.pad(drawing.ink, FRAME)
        w = float(drawing.stroke_width)

        # 1. Faces between strokes; the border-touching region is the background.
        faces, white = find_faces(ink, self.min_face_area * w * w)
        check(int(faces.max()), at_least=True)
        ink2 = ~white  # ink plus junction specks

        # Nearest white pixel of every ink pixel, the distance to it, and its face.
        dist, (iy, ix) = ndimage.distance_transform_edt(ink2, return_indices=True)
        nearest_face = faces[iy, ix]

        # 2. Thin parts: where a disk of radius r0 fits inside the ink.
        r0 = self.thin_radius * w
        seeds = ink2 & (dist > r0 + 0.5)
        thin = dilate(seeds, r0 + 0.5) & ink2 if seeds.any() else np.zeros_like(ink)
        thin_labels = _large_components(thin, self.min_thin_area * w * w)
        doubled = np.zeros_like(ink)
        if w + self.thin_margin > r0:
            thin_labels, doubled = _drop_doubled_strokes(thin_labels, dist > w + self.thin_margin + 0.5, faces, white)
        thin_labels = _drop_attached(thin_labels, ink2, self.min_attached_area * w * w)

        # 3. Open strokes: ink whose neighbourhood (about one stroke width) sees one face only.
        size = 2 * (int(np.ceil(w / 2.0)) + 1) + 1
        lo = ndimage.minimum_filter(nearest_face, size=size)
        hi = ndimage.maximum_filter(nearest_face, size=size)
        # (The side of a doubled stroke sees one face only, too.)
        open_ink = ink2 & (lo == hi) & (thin_labels == 0) & ~doubled
        open_labels = _large_components(open_ink, self.min_open_area * w * w)
        open_labels = _drop_attached(open_labels, ink2 & (thin_labels == 0), self.min_attached_area * w * w)

        # 4. Seeds of every part (faces, thin parts, open strokes); every other ink pixel
        # joins its nearest seed.
        n_faces = int(faces.max())
        n_thin = int(thin_labels.max())
        n_open = int(open_labels.max())
        seed_id = faces.copy()
        seed_id[thin_labels > 0] = thin_labels[thin_labels > 0] + n_faces
        seed_id[open_labels > 0] = open_labels[open_labels > 0] + n_faces + n_thin
        kinds = ["closed"] * n_faces + ["thin"] * n_thin + ["open"] * n_open
        check(len(kinds), at_least=True)
        # A separate piece of ink with one white region all round it and no seed (a dot or
        # a short dash, on the background or inside a face) is a part of its own: its
        # nearest seed lies across white and belongs to another shape.
        # A dot is its own ink only: it takes no pixel of the ink around it across the
        # white between them (a dot beside a thick stroke would take the stroke's near side).
        dots = np.zeros_like(ink)
        specks = np.zeros_like(ink)
        speck_below = min(self.min_dot_area * w * w, self.max_speck_area * drawing.source_pixel**2)
        if kinds:
            blobs, n_blobs = ndimage.label(ink2, structure=np.ones((3, 3), bool))
            seeded = set(np.unique(blobs[(seed_id > 0) & ink2]).tolist())
            sizes = np.bincount(blobs.ravel(), minlength=n_blobs + 1)
            for sl, lab in zip(ndimage.find_objects(blobs), range(1, n_blobs + 1)):
                if lab in seeded or sl is None:
                    continue
                win = tuple(slice(max(0, a.start - 2), a.stop + 2) for a in sl)
                blob = blobs[win] == lab
                ring = dilate(blob, 1.5) & ~blob & white[win]
                if len(np.unique(faces[win][ring])) <= 1:
                    if sizes[lab] < speck_below:
                        specks[win] |= blob
                        continue
                    seed_id[win][blob] = len(kinds) + 1
                    dots[win] |= blob
                    kinds.append("thin")
                    check(len(kinds), at_least=True)
        if not kinds:
            # Nothing but strokes around the background: each ink blob is one part.
            seed_id = _large_components(ink2, 1)
            kinds = ["thin"] * int(seed_id.max())
        check(len(kinds), at_least=False)
        box = bbox(ink2 | (seed_id > 0), 1)
        crop = np.where(dots[box], 0, seed_id[box])
        _, (jy, jx) = ndimage.distance_transform_edt(crop == 0, return_indices=True)
        part_map = np.zeros_like(seed_id)
        part_map[box] = np.where(ink2[box] | (crop > 0), crop[jy, jx], 0)
        part_map[dots] = seed_id[dots]
        part_map[specks] = 0

        inner = (slice(FRAME, -FRAME), slice(FRAME, -FRAME))
        part_map, white = part_map[inner], white[inner]
        parts: list[VisiblePart] = []
        for pid, kind in enumerate(kinds, start=1):
            mask = part_map == pid
            if not mask.any():
                continue
            face = (mask & white) if kind == "closed" else None
            parts.append(VisiblePart(id=len(parts), mask=mask, kind=kind, face=face))  # type: ignore[arg-type]
        return parts
