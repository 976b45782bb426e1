"""One frozen config dataclass per stage, nested in :class:`PipelineConfig`.

The defaults here are the single source of truth; the CLI only overrides what the user set.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Literal


@dataclass(frozen=True)
class RasterConfig:
    size: int = 512
    """Pixels on the long side of the silhouette."""
    max_input_pixels: int = 40_000_000
    """Bitmaps with more pixels than this are refused (a decompression-bomb guard)."""
    max_input_bytes: int = 64 * 1024 * 1024
    stroke_width: float | None = None
    """Stroke width in pixels of the silhouette drawn with ``size`` pixels on the view box's
    long side (also where a small drawing is read round its ink); ``None`` measures it on
    the input."""
    crop_below: float = 0.6
    """A drawing whose ink spans at most this share of the view box's long side gets its
    ``size`` pixels on the long side of the box around its ink instead
    (:func:`semlayer.stages.rasterize.content_box`); 0 keeps the whole view box."""
    background: Literal["auto", "light", "dark"] = "auto"
    """A bitmap's paper: ``"auto"`` (light, unless the image is opaque and dark along its
    border, see :func:`semlayer.io.read.bitmap_coverage`), ``"light"`` (dark ink: never
    inverted; a negative tile, a white pictogram cut out of a black square, is then one solid
    glyph) or ``"dark"`` (light ink on a dark background: always inverted)."""


@dataclass(frozen=True)
class SegmentConfig:
    backend: str = "classical"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CompleteConfig:
    backend: str = "classical"
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class MergeConfig:
    iou_threshold: float = 0.7
    """The paper's tau: completed fragments whose IoU exceeds it become one part."""


@dataclass(frozen=True)
class OrderConfig:
    objective: Literal["weighted", "paper"] = "weighted"
    """``paper``: the paper's ILP with 0/1 coverage indicators; ``weighted``: the same ILP
    form with the indicators weighted by covered area (see :mod:`semlayer.stages.order`)."""
    lam: float = 1.0
    solver: Literal["auto", "milp", "dp"] = "auto"
    """``milp``: scipy's HiGHS; ``dp``: exact dynamic programme over subsets (same optimum,
    no scipy.optimize import); ``auto``: dp up to ``dp_max_parts`` parts, else milp."""
    dp_max_parts: int = 14
    evidence_weight: float = 90.0
    """Reward, in pixels of the raster, per unit of the completion backend's depth evidence
    (:attr:`semlayer.types.AmodalPart.above`), in the weighted objective only; 0 ignores
    it."""
    inside_weight: float = 144.0
    """Reward, in pixels of the raster, for putting a part whose complete shape's bounding
    box lies inside another's above that one (weighted objective only; see
    :func:`semlayer.stages.order.pair_cues`)."""
    completed_weight: float = 9.0
    """Reward, in pixels of the raster, per unit of difference in the share of a part's
    complete shape that completion added, for putting the more completed part above
    (weighted objective only; a tie-break for pairs nothing else decides)."""
    hull_weight: float = 72.0
    """Reward, in pixels of the raster, per unit of difference in the share of a part's
    visible region that lies inside the other part's convex hull, for putting the part
    that lies in the other's hull above (weighted objective only)."""
    min_overlap: int = 8
    """Overlaps of at most this many pixels count as none in the ``paper`` objective's 0/1
    indicators (anti-aliasing makes touching parts overlap by a few pixels)."""
    above: tuple[tuple[int, int], ...] = ()
    """A user's corrections: pairs of part ids ``(upper, lower)`` (the ``data-part`` ids of
    an earlier output of the same input and settings) held in that order. The completion
    then hides the lower part's outline under the upper one, and the order keeps them."""


@dataclass(frozen=True)
class VectorizeConfig:
    backend: str = "reuse"
    """``reuse``: SVG input keeps its own curves (:mod:`semlayer.backends.reuse`), bitmaps
    and parts without outline rings get ``fit``; ``fit``; ``potrace``."""
    tolerance: float = 0.35
    """Maximum distance in pixels between a fitted curve and the traced outline."""
    decimals: int | None = None
    """Decimals of output coordinates; ``None`` picks them from the view box size."""
    solid_reading: bool = True
    """Draw an icon the layers reproduce badly as its solid shapes instead
    (:func:`semlayer.pipeline._solid_reading`), or else each piece of ink they reproduce
    badly (:func:`semlayer.pipeline._solid_pieces`). Off for the benchmark's baselines, whose
    layers are meant to be scored as they are."""
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class PipelineConfig:
    raster: RasterConfig = field(default_factory=RasterConfig)
    segment: SegmentConfig = field(default_factory=SegmentConfig)
    complete: CompleteConfig = field(default_factory=CompleteConfig)
    merge: MergeConfig = field(default_factory=MergeConfig)
    order: OrderConfig = field(default_factory=OrderConfig)
    vectorize: VectorizeConfig = field(default_factory=VectorizeConfig)

    def with_backends(
        self,
        *,
        segment: str | None = None,
        complete: str | None = None,
        vectorize: str | None = None,
    ) -> "PipelineConfig":
        """A copy with the named stage backends replaced (``None`` keeps the current one)."""
        cfg = self
        if segment is not None:
            cfg = replace(cfg, segment=replace(cfg.segment, backend=segment))
        if complete is not None:
            cfg = replace(cfg, complete=replace(cfg.complete, backend=complete))
        if vectorize is not None:
            cfg = replace(cfg, vectorize=replace(cfg.vectorize, backend=vectorize))
        return cfg


STAGES = ("segment", "complete", "vectorize")
"""Stages whose backend can be chosen by name."""


def _parse_value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text


def with_overrides(
    config: PipelineConfig,
    *,
    backends: Sequence[str] = (),
    options: Sequence[str] = (),
    order: str | None = None,
    above: Sequence[str] = (),
) -> PipelineConfig:
    """Apply command-line style overrides: ``backends`` as ``STAGE=NAME``, ``options`` as
    ``STAGE.KEY=VALUE`` (VALUE parsed as JSON when it parses), ``order`` an ILP objective,
    ``above`` as ``UPPER:LOWER`` part ids (:attr:`OrderConfig.above`).
    Raises ``ValueError`` naming the first malformed item."""
    cfg = config
    for item in backends:
        stage, sep, name = item.partition("=")
        if not sep or stage not in STAGES or not name:
            raise ValueError(f"--backend expects STAGE=NAME with STAGE one of {', '.join(STAGES)}, got {item!r}")
        cfg = replace(cfg, **{stage: replace(getattr(cfg, stage), backend=name)})
    for item in options:
        key, sep, value = item.partition("=")
        stage, dot, opt = key.partition(".")
        if not sep or not dot or stage not in STAGES or not opt:
            raise ValueError(f"--option expects STAGE.KEY=VALUE, got {item!r}")
        stage_cfg = getattr(cfg, stage)
        cfg = replace(cfg, **{stage: replace(stage_cfg, options={**stage_cfg.options, opt: _parse_value(value)})})
    if order is not None:
        if order not in ("weighted", "paper"):
            raise ValueError(f"order objective must be 'weighted' or 'paper', got {order!r}")
        cfg = replace(cfg, order=replace(cfg.order, objective=order))
    pins = []
    for item in above:
        upper, sep, lower = (side.strip() for side in item.partition(":"))
        # A layer's name in a design tool is its element id, part-<id>: take that too.
        upper, lower = (side[5:] if side.startswith("part-") else side for side in (upper, lower))
        if not sep or not upper.isdigit() or not lower.isdigit():
            raise ValueError(f"--above expects UPPER:LOWER part ids (as in data-part, or part-3:part-5), got {item!r}")
        pair = (int(upper), int(lower))
        if pair[0] == pair[1]:
            raise ValueError(f"--above {item}: a part cannot lie above itself")
        pins.append(pair)
    if pins:
        cfg = replace(cfg, order=replace(cfg.order, above=cfg.order.above + tuple(pins)))
    return cfg
