"""Step 2: segment the silhouette into visible part instances."""

from __future__ import annotations

import inspect
from typing import Protocol

import numpy as np

from semlayer.errors import InputError
from semlayer.types import Drawing, VisiblePart


class Segmenter(Protocol):
    """A segmentation backend: visible part instances of a line drawing.

    Each returned part's ``mask`` is its visible painted region (fill plus stroke), one
    connected component; masks are disjoint and should together cover ``drawing.ink``.

    A backend whose ``segment`` also takes a keyword ``max_parts`` is told the most parts
    the caller will take: it may raise :class:`TooManyParts` as soon as it knows there are
    more, before it builds their masks (a dithered bitmap has thousands, and a full-size
    mask each takes gigabytes). Backends without the keyword are checked afterwards.
    """

    def segment(self, drawing: Drawing) -> list[VisiblePart]: ...


class TooManyParts(InputError):
    """The drawing has more visible parts than are decomposed (it is not line art)."""

    def __init__(self, found: int, limit: int, *, at_least: bool = False) -> None:
        count = f"at least {found}" if at_least else f"{found}"
        super().__init__(f"{count} visible parts found; at most {limit} are decomposed (this is not a line-art icon)")
        self.found, self.limit = found, limit


def segment(drawing: Drawing, *, backend: Segmenter, max_parts: int | None = None) -> list[VisiblePart]:
    """Run ``backend`` on ``drawing`` and check what it returned; more than ``max_parts``
    parts raise :class:`TooManyParts`."""
    if max_parts is not None and _takes_max_parts(backend):
        parts = list(backend.segment(drawing, max_parts=max_parts))  # type: ignore[call-arg]
    else:
        parts = list(backend.segment(drawing))
    if max_parts is not None and len(parts) > max_parts:
        raise TooManyParts(len(parts), max_parts)
    check_parts(parts, drawing.shape)
    return parts


def _takes_max_parts(backend: Segmenter) -> bool:
    try:
        params = inspect.signature(backend.segment).parameters
    except (TypeError, ValueError):
        return False
    return "max_parts" in params or any(p.kind is p.VAR_KEYWORD for p in params.values())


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
