"""Step 6: vectorize each completed part into cubic Bezier outlines in user units."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from semlayer.types import AmodalPart, Drawing, VectorPath


class Vectorizer(Protocol):
    """A vectorization backend: the outline of one completed part, in the input's user units.

    The returned path is the part's *shape* outline (the stroke centre line): rendering it
    with the drawing's stroke width reproduces the part's amodal painted region. For an
    all-ink (``thin``) part a backend may instead return the region's own outline with
    ``filled=True``: painted by a black fill and no stroke.

    A backend may also have ``vectorize_many(drawing, parts) -> list[VectorPath]`` (one path
    per part, in order) when some of its work is faster for all of an icon's parts together
    (the ``reuse`` backend traces their shape masks with potrace at once); the pipeline then
    calls that (:func:`vectorize_parts`).
    """

    def vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath: ...


def vectorize(drawing: Drawing, part: AmodalPart, *, backend: Vectorizer) -> VectorPath:
    return backend.vectorize(drawing, part)


def vectorize_parts(drawing: Drawing, parts: Sequence[AmodalPart], *, backend: Vectorizer) -> list[VectorPath]:
    """Each part's path: the backend's ``vectorize_many`` when it has one (a backend that
    does some work faster for all parts together), else ``vectorize`` part by part."""
    many = getattr(backend, "vectorize_many", None)
    if many is not None:
        paths = list(many(drawing, list(parts)))
        if len(paths) != len(parts):
            raise ValueError(f"{type(backend).__name__}.vectorize_many gave {len(paths)} paths for {len(parts)} parts")
        return paths
    return [backend.vectorize(drawing, part) for part in parts]
