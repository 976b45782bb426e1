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


def settle(drawing: Drawing, stack: Sequence[AmodalPart], *, backend: object) -> list[AmodalPart]:
    """Let a backend that has a ``settle(drawing, stack)`` method refine its completions
    once the order is known (``stack`` bottom to top); others keep the stack as it is. A
    refined part may only change (grow or shrink) where the parts above it paint (the
    drawing stays the same), and keeps its place."""
    refine = getattr(backend, "settle", None)
    if refine is None:
        return list(stack)
    out = list(refine(drawing, stack))
    if len(out) != len(stack):
        raise ValueError("completion backend's settle changed the number of parts")
    covered = None
    for k in range(len(stack) - 1, -1, -1):
        changed = out[k].amodal ^ stack[k].amodal
        if out[k].id != stack[k].id or (changed.any() and (covered is None or (changed & ~covered).any())):
            raise ValueError(f"completion backend's settle changed part {stack[k].id} outside the parts above it")
        covered = stack[k].amodal.copy() if covered is None else covered | stack[k].amodal
    return out


def accepts_above(backend: object) -> bool:
    """Whether ``backend.complete`` takes ``above``: pairs of part ids held in order."""
    import inspect

    try:
        return "above" in inspect.signature(backend.complete).parameters  # type: ignore[attr-defined]
    except (TypeError, ValueError, AttributeError):
        return False


def complete(
    drawing: Drawing, parts: Sequence[VisiblePart], *, backend: Completer, above: Sequence[tuple[int, int]] = ()
) -> list[AmodalPart]:
    """Run ``backend`` and check that every visible part is accounted for exactly once.
    ``above``: pairs of part ids ``(upper, lower)`` a user holds in order, passed on to a
    backend whose ``complete`` takes them (:func:`accepts_above`); the order stage keeps
    them in any case."""
    if above and accepts_above(backend):
        completed = list(backend.complete(drawing, parts, above=tuple(above)))  # type: ignore[call-arg]
    else:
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
