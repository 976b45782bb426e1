"""The segmentation stage: the contract check and the part limit, for any backend."""

import numpy as np
import pytest

from semlayer.errors import InputError
from semlayer.stages.segment import TooManyParts, segment
from semlayer.types import VisiblePart
from tests.conftest import drawing_of


def _stripes(drawing, n):
    """n disjoint visible parts: rows of the canvas."""
    parts = []
    for k in range(n):
        mask = np.zeros(drawing.shape, bool)
        mask[2 * k, :] = True
        parts.append(VisiblePart(id=k, mask=mask, kind="thin"))
    return parts


class Plain:
    """A backend that knows nothing of a part limit."""

    def segment(self, drawing):
        return _stripes(drawing, 5)


class Limited:
    """A backend that is told the limit."""

    def __init__(self):
        self.told = []

    def segment(self, drawing, *, max_parts=None):
        self.told.append(max_parts)
        return _stripes(drawing, 5)


def test_a_backend_without_the_keyword_is_checked_after():
    drawing = drawing_of('<circle cx="256" cy="256" r="100"/>')
    assert len(segment(drawing, backend=Plain(), max_parts=5)) == 5
    with pytest.raises(TooManyParts, match=r"^5 visible parts found; at most 4 are decomposed") as info:
        segment(drawing, backend=Plain(), max_parts=4)
    assert isinstance(info.value, InputError) and info.value.found == 5


def test_a_backend_with_the_keyword_is_told_the_limit():
    drawing = drawing_of('<circle cx="256" cy="256" r="100"/>')
    backend = Limited()
    segment(drawing, backend=backend, max_parts=7)
    segment(drawing, backend=backend)
    assert backend.told == [7, None]
    with pytest.raises(TooManyParts):
        segment(drawing, backend=backend, max_parts=3)


def test_overlapping_masks_break_the_contract():
    drawing = drawing_of('<circle cx="256" cy="256" r="100"/>')

    class Overlapping:
        def segment(self, drawing):
            parts = _stripes(drawing, 2)
            parts[1].mask[0, :3] = True
            return parts

    with pytest.raises(ValueError, match="3 pixels belong to more than one part"):
        segment(drawing, backend=Overlapping())
