"""Step 6: vectorize each completed part into cubic Bezier outlines in user units."""

from __future__ import annotations

from typing import Protocol

from semlayer.types import AmodalPart, Drawing, VectorPath


class Vectorizer(Protocol):
    """A vectorization backend: the outline of one completed part, in the input's user units.

    The returned path is the part's *shape* outline (the stroke centre line): rendering it
    with the drawing's stroke width reproduces the part's amodal painted region. For an
    all-ink (``thin``) part a backend may instead return the region's own outline with
    ``filled=True``: painted by a black fill and no stroke.
    """

    def vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath: ...


def vectorize(drawing: Drawing, part: AmodalPart, *, backend: Vectorizer) -> VectorPath:
    return backend.vectorize(drawing, part)
