"""Step 2: segment the silhouette into visible part instances."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from semlayer.types import Drawing, VisiblePart


class Segmenter(Protocol):
    """A segmentation backend: visible part instances of a line drawing.

    Each returned part's ``mask`` is its visible painted region (fill plus stroke), one
    connected component; masks are disjoint and should together cover ``drawing.ink``.
    """

    def segment(self, drawing: Drawing) -> list[VisiblePart]: ...


def segment(drawing: Drawing, *, backend: Segmenter) -> list[VisiblePart]:
    """Run ``backend`` on ``drawing`` and check what it returned."""
    parts = list(backend.segment(drawing))
    check_parts(parts, drawing.shape)
    return parts


def check_parts(parts: list[VisiblePart], shape: tuple[int, int]) -> None:
    """Raise ``ValueError`` listing every contract violation of a backend's output."""
    problems = []
    seen: set[int] = set()
    union = np.zeros(shape, dtype=np.int32)
    for part in parts:
        if part.id in seen:
            problems.append(f"part id {part.id} repeated")
        seen.add(part.id)
        if part.mask.shape != shape or part.mask.dtype != bool:
            problems.append(
                f"part {part.id}: mask must be bool {shape}, got {part.mask.dtype} {part.mask.shape}"
            )
            continue
        if not part.mask.any():
            problems.append(f"part {part.id}: empty mask")
        union += part.mask
    if (union > 1).any():
        problems.append(f"{int((union > 1).sum())} pixels belong to more than one part")
    if problems:
        raise ValueError("segmentation backend returned invalid parts: " + "; ".join(problems))
