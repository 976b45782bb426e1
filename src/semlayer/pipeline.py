"""The orchestrator: one function whose numbered steps mirror the paper's pipeline."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from semlayer import registry
from semlayer.config import PipelineConfig
from semlayer.io.read import read_icon
from semlayer.stages.complete import complete
from semlayer.stages.merge import merge_fragments
from semlayer.stages.order import order_layers
from semlayer.stages.rasterize import rasterize
from semlayer.stages.segment import segment
from semlayer.stages.vectorize import vectorize
from semlayer.types import Layer, LayeredIcon


@contextmanager
def _timed(timings: dict[str, float], stage: str) -> Iterator[None]:
    start = time.perf_counter()
    try:
        yield
    finally:
        timings[stage] = timings.get(stage, 0.0) + time.perf_counter() - start


def decompose(source: str | Path | bytes, *, config: PipelineConfig | None = None) -> LayeredIcon:
    """Turn a flattened monochrome line-art icon into ordered, completed, vectorized layers.

    ``source``: a path to an SVG, PNG or JPEG file, ``"-"`` for standard input, or the
    file's bytes. Raises :class:`semlayer.errors.InputError` for unusable input.

    >>> from semlayer import decompose
    >>> icon = decompose("examples/cup.svg")          # doctest: +SKIP
    >>> svg_text = icon.to_svg()                       # doctest: +SKIP
    """
    config = config or PipelineConfig()
    timings: dict[str, float] = {}
    segmenter = registry.create("segment", config.segment.backend, **config.segment.options)
    completer = registry.create("complete", config.complete.backend, **config.complete.options)
    vectorizer = registry.create(
        "vectorize",
        config.vectorize.backend,
        tolerance=config.vectorize.tolerance,
        **config.vectorize.options,
    )

    # 1. Read and rasterize to a binary silhouette (512 px on the long side).
    with _timed(timings, "rasterize"):
        source_icon = read_icon(source, config=config.raster)
        drawing = rasterize(source_icon, config=config.raster)

    # 2. Segment into visible part instances, each one connected component.
    with _timed(timings, "segment"):
        visible = segment(drawing, backend=segmenter)

    # 3. Amodal completion of every instance.
    with _timed(timings, "complete"):
        completed = complete(drawing, visible, backend=completer)

    # 4. Merge completed fragments of one object (IoU > tau).
    with _timed(timings, "merge"):
        merged = merge_fragments(completed, iou_threshold=config.merge.iou_threshold)

    # 5. Order the layers with the ILP.
    with _timed(timings, "order"):
        result = order_layers(
            merged, config=config.order, stroke_width=drawing.stroke_width, ink=drawing.ink
        )
        stack = [merged[i] for i in result.order]

    # 6. Vectorize each completed part in the input's coordinates.
    with _timed(timings, "vectorize"):
        layers = tuple(
            Layer(part=part, order=k, path=vectorize(drawing, part, backend=vectorizer))
            for k, part in enumerate(stack)
        )

    warnings = list(drawing.warnings)
    warnings.extend(_domain_warnings(drawing, visible))
    timings["total"] = sum(timings.values())
    return LayeredIcon(
        canvas=drawing.canvas,
        stroke_width_user=drawing.stroke_width * drawing.canvas.scale,
        layers=layers,
        drawing=drawing,
        timings=timings,
        warnings=tuple(warnings),
        visible_parts=tuple(visible),
    )


def _domain_warnings(drawing, visible) -> list[str]:
    """Warn when the input does not look like line art (a solid glyph, say)."""
    warnings = []
    ink_share = float(drawing.ink.mean())
    closed = sum(1 for p in visible if p.kind == "closed")
    if ink_share > 0.45 or closed == 0:
        warnings.append(
            "input does not look like line art (dark strokes around light faces); "
            "the layers are a best effort"
        )
    return warnings


def with_layers(icon: LayeredIcon, layers: tuple[Layer, ...]) -> LayeredIcon:
    """A copy of ``icon`` with other layers (for tools that edit the stack)."""
    return replace(icon, layers=layers)
