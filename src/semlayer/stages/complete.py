"""Step 3: amodal completion, the geometry of every part that upper parts hide."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from semlayer.types import AmodalPart, Drawing, VisiblePart


class Completer(Protocol):
    """A completion backend.

    Returns one :class:`AmodalPart` per visible part (same ids, ``fragments == (id,)``),
    with ``amodal`` a superset of ``visible``. Fragment merging is the next stage's job, but
    a backend that already knows two fragments are one part may return them merged (then
    ``fragments`` lists both ids).
    """

    def complete(self, drawing: Drawing, parts: Sequence[VisiblePart]) -> list[AmodalPart]: ...


def complete(
    drawing: Drawing, parts: Sequence[VisiblePart], *, backend: Completer
) -> list[AmodalPart]:
    """Run ``backend`` and check that every visible part is accounted for exactly once."""
    completed = list(backend.complete(drawing, parts))
    problems = []
    covered: list[int] = []
    for part in completed:
        covered.extend(part.fragments)
        if part.amodal.shape != drawing.shape or part.amodal.dtype != bool:
            problems.append(f"part {part.id}: amodal mask must be bool {drawing.shape}")
        elif (part.visible & ~part.amodal).any():
            problems.append(f"part {part.id}: amodal mask does not contain the visible mask")
    if sorted(covered) != sorted(p.id for p in parts):
        problems.append(f"fragments {sorted(covered)} do not match parts {sorted(p.id for p in parts)}")
    if problems:
        raise ValueError("completion backend returned invalid parts: " + "; ".join(problems))
    return completed
