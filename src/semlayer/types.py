"""Typed data passed between the pipeline stages.

Conventions (all stages):
- Raster arrays are indexed ``[row, col]`` = ``[y, x]``, y pointing down, shape ``(H, W)``.
- Pixel ``(col, row)`` covers the square ``[col, col + 1) x [row, row + 1)``; its centre is
  ``(col + 0.5, row + 0.5)``. Point arrays are ``(N, 2)`` float64 in ``(x, y)`` order.
- Masks are ``bool`` arrays of shape ``(H, W)``. A part's *painted* region is what its SVG
  element paints (fill plus stroke); a part's *shape* is the region its path encloses (the
  stroke centre line is its boundary), so ``painted = shape dilated by stroke_width / 2``.
- Every dataclass here is frozen; stages return new objects and never modify their inputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

PartKind = Literal["closed", "open", "thin"]
"""``closed``: a region with a white face; ``open``: an open stroke (fill none);
``thin``: a closed part so thin that it is all ink."""


@dataclass(frozen=True)
class Canvas:
    """The pixel grid and its mapping to the input's user units.

    ``user = offset + scale * pixel`` for both axes (uniform scale, y down in both).
    """

    width: int
    height: int
    view_box: tuple[float, float, float, float]
    scale: float
    offset: tuple[float, float]

    @property
    def shape(self) -> tuple[int, int]:
        return (self.height, self.width)

    def to_user(self, points: np.ndarray) -> np.ndarray:
        """Map ``(N, 2)`` pixel coordinates to user units."""
        return np.asarray(points, dtype=np.float64) * self.scale + np.asarray(self.offset)

    def to_pixels(self, points: np.ndarray) -> np.ndarray:
        """Map ``(N, 2)`` user-unit coordinates to pixel coordinates."""
        return (np.asarray(points, dtype=np.float64) - np.asarray(self.offset)) / self.scale


@dataclass(frozen=True)
class SourceIcon:
    """What was read from the input file, before rasterization."""

    kind: Literal["svg", "raster"]
    view_box: tuple[float, float, float, float]
    svg_bytes: bytes | None = None
    """The sanitized SVG document (no DTD, no external references); ``None`` for bitmaps."""
    image: np.ndarray | None = None
    """Grey-level ink coverage in [0, 1] for bitmap inputs, shape ``(h, w)`` float32."""
    stroke_width_user: float | None = None
    """Stroke width read from the SVG when every stroked element agrees on one; else ``None``."""
    warnings: tuple[str, ...] = ()


UPSAMPLED = 2.0
"""A bitmap upsampled at least this many times to the canvas (:attr:`Drawing.source_pixel`)
has its edges and corners blurred over several canvas pixels: from here on the completer
takes the stroke's midline as the centre line round a face
(:func:`semlayer.backends.classical.complete._midline_offsets`) and the vectorizer gives an
outline's corners the upsampling's rounding
(:data:`semlayer.backends.vectorize.OUTLINE_CORNER_BLUR`)."""


@dataclass(frozen=True)
class Drawing:
    """Step 1 output: the binary silhouette of the ink and what is known about it."""

    coverage: np.ndarray
    """Ink coverage in [0, 1], float32 ``(H, W)`` (anti-aliased)."""
    ink: np.ndarray
    """``coverage >= 0.5``, bool ``(H, W)``."""
    canvas: Canvas
    stroke_width: float
    """Stroke width in pixels (measured on the ink, or read from the SVG)."""
    source: SourceIcon
    warnings: tuple[str, ...] = ()
    stroke_uniformity: float | None = None
    """Share of the ink's cross-sections as wide as :attr:`stroke_width` when it was measured
    (:func:`semlayer.stages.rasterize.stroke_statistics`); ``None`` when it was read or set."""

    @property
    def shape(self) -> tuple[int, int]:
        return self.ink.shape  # type: ignore[return-value]

    @property
    def source_pixel(self) -> float:
        """Canvas pixels per pixel of the input bitmap (1 for SVG input, and for a bitmap
        at least as large as the canvas)."""
        image = self.source.image
        if self.source.kind != "raster" or image is None or image.ndim < 2 or min(image.shape[:2]) == 0:
            return 1.0
        return max(1.0, 1.0 / self.canvas.scale)  # a bitmap's user units are its pixels


@dataclass(frozen=True)
class VisiblePart:
    """Step 2 output: one visible part instance, a single connected component."""

    id: int
    mask: np.ndarray
    """Visible painted region, bool ``(H, W)``; the parts' masks are disjoint."""
    kind: PartKind = "closed"
    face: np.ndarray | None = None
    """For ``closed`` parts: the white interior pixels (the face between strokes)."""
    score: float = 1.0


@dataclass(frozen=True)
class AmodalPart:
    """Step 3/4 output: a part's complete shape, including what other parts hide."""

    id: int
    visible: np.ndarray
    """Visible painted region, bool ``(H, W)``."""
    amodal: np.ndarray
    """Complete painted region, bool ``(H, W)``, a superset of ``visible``."""
    kind: PartKind = "closed"
    fragments: tuple[int, ...] = ()
    """Ids of the visible parts this part was completed from (more than one after a merge)."""
    shape: np.ndarray | None = None
    """The region the part's path encloses (its stroke centre line is the boundary), bool
    ``(H, W)``; ``None`` lets the vectorizer derive it by eroding ``amodal``."""
    outline: tuple[np.ndarray, ...] | None = None
    """Optional centre-line polylines ``(N, 2)`` in pixels: closed rings for closed/thin
    parts, open polylines for open strokes."""
    method: str = ""
    """How the completion was made (e.g. ``"visible"``, ``"enclosed"``, ``"ellipse"``)."""
    above: dict[int, float] = field(default_factory=dict)
    """Depth evidence a completion backend saw (T-junctions, say): part id -> weight of
    the evidence that this part lies above that one. The order stage adds it to the ILP."""

    @property
    def visible_area(self) -> int:
        return int(self.visible.sum())

    @property
    def amodal_area(self) -> int:
        return int(self.amodal.sum())


@dataclass(frozen=True)
class VectorPath:
    """Step 6 output for one part: its outline as cubic Bezier subpaths in user units."""

    subpaths: tuple[np.ndarray, ...]
    """Each ``(N, 4, 2)`` float64: consecutive cubic segments, ``seg[i, 3] == seg[i + 1, 0]``."""
    closed: bool = True
    stats: dict = field(default_factory=dict)
    """Per-part vectorization facts (node counts, reused-curve share, bridges ...)."""
    filled: bool = False
    """The subpaths are the exact outline of an all-ink part, painted by a black fill and
    no stroke (a solid blob or bar, a dot: a stroke of the drawing's width would round
    off or overshoot it)."""
    open_subpaths: tuple[int, ...] = ()
    """Indices of subpaths of a closed path written open (no closing segment): short
    strokes drawn with the part (a stub on its outline) that lie so close to their chord
    that the stroke covers what the fill between them and the chord would paint."""

    @property
    def node_count(self) -> int:
        return int(sum(len(s) for s in self.subpaths))


@dataclass(frozen=True)
class Layer:
    """One output layer: a completed part, its place in the stack and its vector path."""

    part: AmodalPart
    order: int
    """0 = bottom."""
    path: VectorPath


@dataclass(frozen=True)
class LayeredIcon:
    """The pipeline result: layers listed bottom to top."""

    canvas: Canvas
    stroke_width_user: float
    layers: tuple[Layer, ...]
    drawing: Drawing
    timings: dict[str, float] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    visible_parts: tuple[VisiblePart, ...] = ()
    held: tuple[tuple[int, int], ...] = ()
    """The user's pins (``OrderConfig.above``) that the order kept: ``(upper, lower)``
    part ids."""

    @property
    def view_box(self) -> tuple[float, float, float, float]:
        """The input's view box, which the output keeps (:attr:`canvas` is the silhouette's
        grid: the view box, or the box round a small drawing's ink)."""
        return self.drawing.source.view_box

    def to_svg(self) -> str:
        from semlayer.io.svg_write import layered_svg

        return layered_svg(self)

    def to_report(self) -> dict:
        from semlayer.io.report import report

        return report(self)
