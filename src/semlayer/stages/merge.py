"""Step 4: merge completed fragments of one object (the paper's IoU merge, tau = 0.7)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from semlayer.types import AmodalPart


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two bool masks (0 when both are empty)."""
    union = int(np.count_nonzero(a | b))
    return int(np.count_nonzero(a & b)) / union if union else 0.0


def merge_fragments(
    parts: Sequence[AmodalPart],
    *,
    iou_threshold: float = 0.7,
    min_contact: int = 8,
    min_stack_evidence: int = 64,
) -> list[AmodalPart]:
    """Merge every pair of parts whose amodal IoU exceeds ``iou_threshold``, transitively.

    A merged part keeps the smallest id, unions the visible and amodal masks (and shapes),
    and lists all fragment ids. Parts of different kinds are never merged, and neither are
    parts whose visible masks touch along more than ``min_contact`` pixels: the fragments
    of one object are seen apart, with an occluder between them, while two visible regions
    that share a boundary are two parts (nested shapes and stacked stripes have a high
    amodal IoU too, and merging them loses a layer). Nor are two parts that lie on both
    sides of a third: one completed under it (more than ``min_stack_evidence`` of its added
    area lies under the third part's visible area) while the third is completed under the
    other.

    >>> import numpy as np
    >>> a = np.zeros((4, 4), bool); a[:, :3] = True
    >>> b = np.zeros((4, 4), bool); b[:, 1:] = True
    >>> p = [AmodalPart(0, a & ~b, a, fragments=(0,)), AmodalPart(1, b & ~a, b, fragments=(1,))]
    >>> [m.fragments for m in merge_fragments(p, iou_threshold=0.4)]
    [(0, 1)]
    """
    n = len(parts)
    group = list(range(n))

    def find(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    boxes = [_bbox(p.amodal) for p in parts]
    hidden = [p.amodal & ~p.visible for p in parts]
    under_cache: dict[tuple[int, int], bool] = {}

    def under(a: int, b: int) -> bool:
        """Part a's completed (hidden) area lies under part b's visible area: b is above a."""
        key = (a, b)
        if key not in under_cache:
            under_cache[key] = _boxes_overlap(boxes[a], boxes[b]) and int(
                np.count_nonzero(hidden[a] & parts[b].visible)
            ) > min_stack_evidence
        return under_cache[key]

    for i in range(n):
        for j in range(i + 1, n):
            if parts[i].kind != parts[j].kind or not _boxes_overlap(boxes[i], boxes[j]):
                continue
            if iou(parts[i].amodal, parts[j].amodal) <= iou_threshold or _touch(
                parts[i].visible, parts[j].visible, min_contact
            ):
                continue
            # One fragment completed under a third part that is itself completed under the
            # other fragment: the two lie on both sides of it, so they are not one object
            # (merged, the part would hide the third part's visible outline).
            if any(
                (under(i, k) and under(k, j)) or (under(j, k) and under(k, i))
                for k in range(n)
                if k != i and k != j
            ):
                continue
            group[find(j)] = find(i)
    members: dict[int, list[int]] = {}
    for i in range(n):
        members.setdefault(find(i), []).append(i)
    merged = []
    for root in sorted(members, key=lambda r: min(parts[m].id for m in members[r])):
        idx = members[root]
        if len(idx) == 1:
            merged.append(parts[idx[0]])
            continue
        group_parts = [parts[m] for m in idx]
        visible = np.logical_or.reduce([p.visible for p in group_parts])
        amodal = np.logical_or.reduce([p.amodal for p in group_parts])
        shapes = [p.shape for p in group_parts]
        shape = np.logical_or.reduce(shapes) if all(s is not None for s in shapes) else None
        fragments = tuple(sorted(f for p in group_parts for f in (p.fragments or (p.id,))))
        above: dict[int, float] = {}
        for p in group_parts:
            for other, weight in p.above.items():
                above[other] = above.get(other, 0.0) + weight
        merged.append(
            replace(
                group_parts[0],
                id=min(p.id for p in group_parts),
                visible=visible,
                amodal=amodal,
                shape=shape,
                outline=None,
                fragments=fragments,
                above=above,
                method="merged:" + "+".join(sorted({p.method for p in group_parts})),
            )
        )
    return merged


def _touch(a: np.ndarray, b: np.ndarray, min_contact: int) -> bool:
    """Whether more than ``min_contact`` pixels of ``b`` are 4-neighbours of ``a``."""
    grown = a.copy()
    grown[1:] |= a[:-1]
    grown[:-1] |= a[1:]
    grown[:, 1:] |= a[:, :-1]
    grown[:, :-1] |= a[:, 1:]
    return int(np.count_nonzero(grown & b)) > min_contact


def _bbox(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])


def _boxes_overlap(a, b) -> bool:
    if a is None or b is None:
        return False
    return not (a[1] < b[0] or b[1] < a[0] or a[3] < b[2] or b[3] < a[2])
