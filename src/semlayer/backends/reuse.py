"""The ``reuse`` vectorizer: part outlines made of the input's own Bezier segments.

For SVG input each closed part's outline rings (``part.outline``, the completer's centre-line
polylines) are rebuilt by :func:`semlayer.geometry.curve_reuse.reuse_ring`: where a ring
follows the input's curves (the stroke's centre line: the input path of a stroked SVG, or
the sides of a flattened stroke offset by half the stroke width), the output keeps those
curves, cut exactly where the contact starts and ends; hidden spans get G1 bridges. Bitmap
input, parts without outline rings, open strokes and rings that touch no input curve fall
back to :class:`semlayer.backends.vectorize.FitVectorizer`.

``VectorPath.stats`` (also in the ``--json`` report) gets ``reused_share`` (share of the
outline's length that is input curves, 0..1), ``bridges`` (new cubics made for hidden spans
and corners), ``nodes``, ``potrace_nodes`` (with ``compare_potrace``), ``source`` and the
``backend`` name.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from semlayer.backends.vectorize import DEFAULT_TOLERANCE, FitVectorizer, _check_part, potrace_node_count
from semlayer.geometry import bezier as bz
from semlayer.geometry.curve_reuse import Candidates, reuse_candidates, reuse_ring
from semlayer.geometry.svg_curves import chains_to_pixels, read_curves
from semlayer.types import AmodalPart, Drawing, VectorPath

_OPTIONS = ("compare_potrace", "fit_options")


class ReuseVectorizer:
    """Curve reuse for SVG input, the fit vectorizer otherwise (see the module docstring).

    ``tolerance`` is the fit fallback's (pixels). Options: ``compare_potrace`` (bool: also
    trace each part's shape mask with potrace and record its node count), ``fit_options``
    (dict passed to the :class:`FitVectorizer` fallback).
    """

    def __init__(self, tolerance: float = DEFAULT_TOLERANCE, **options: Any) -> None:
        unknown = sorted(set(options) - set(_OPTIONS))
        if unknown:
            raise ValueError(f"unknown ReuseVectorizer options {unknown}; expected some of {list(_OPTIONS)}")
        fit_options = dict(options.get("fit_options") or {})
        if not isinstance(fit_options, dict):
            raise ValueError(f"fit_options must be a dict, got {type(fit_options).__name__}")
        self.compare_potrace = bool(options.get("compare_potrace", False))
        self._fit = FitVectorizer(tolerance, **fit_options)
        self._cache: tuple[Drawing, Candidates] | None = None

    # -- protocol ----------------------------------------------------------------------
    def vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath:
        """The part's shape outline (the stroke centre line) in user units."""
        _check_part(drawing, part)
        cand = self._candidates(drawing)
        if cand is None or part.outline is None or part.kind == "open" or len(cand) == 0:
            return self._fallback(drawing, part, "no input curves" if cand is None or len(cand) == 0 else "no outline")
        w = float(drawing.stroke_width)
        rings = []
        reused_len = extended_len = total_len = 0.0
        bridges = corners = fitted = 0
        for poly in part.outline:
            ring = np.asarray(poly, dtype=np.float64)
            if len(ring) > 3 and np.allclose(ring[0], ring[-1]):
                ring = ring[:-1]
            res = reuse_ring(ring, cand, stroke_width=w, coverage=drawing.coverage) if len(ring) >= 3 else None
            if res is None:
                chain = self._fit_ring(drawing, part, ring)
                if chain is None:
                    continue
                fitted += 1
                length = float(np.sum(bz.arc_length(chain)))
                rings.append(chain)
                total_len += length
                continue
            rings.append(res.curves)
            reused_len += res.reused_length
            extended_len += res.extended_length
            total_len += res.total_length
            bridges += res.bridges
            corners += res.corners
        if not rings:
            return self._fallback(drawing, part, "no ring reused")
        user = tuple(drawing.canvas.to_user(r.reshape(-1, 2)).reshape(r.shape) for r in rings)
        for r in user:
            r[1:, 0] = r[:-1, 3]
            r[-1, 3] = r[0, 0]
        stats: dict[str, Any] = {
            "backend": "reuse",
            "source": "input curves" if not fitted else f"input curves ({fitted} ring(s) fitted)",
            "reused_share": round(reused_len / total_len, 4) if total_len > 0 else 0.0,
            "extended_share": round(extended_len / total_len, 4) if total_len > 0 else 0.0,
            "length_px": round(total_len, 2),
            "bridges": int(bridges),
            "corners": int(corners),
            "nodes": int(sum(len(r) for r in user)),
            "subpaths": len(user),
            "potrace_nodes": potrace_node_count(part.shape) if self.compare_potrace and part.shape is not None else None,
        }
        return VectorPath(subpaths=user, closed=True, stats=stats)

    # -- helpers -----------------------------------------------------------------------
    def _candidates(self, drawing: Drawing) -> Candidates | None:
        """The drawing's reuse candidates in pixels (cached for the last drawing)."""
        if drawing.source.kind != "svg" or not drawing.source.svg_bytes:
            return None
        if self._cache is not None and self._cache[0] is drawing:
            return self._cache[1]
        canvas = drawing.canvas
        try:
            chains = read_curves(drawing.source.svg_bytes, canvas.view_box)
        except ValueError:
            return None
        px = chains_to_pixels(chains, canvas.scale, canvas.offset)
        cand = reuse_candidates(px, stroke_width=float(drawing.stroke_width), coverage=drawing.coverage)
        self._cache = (drawing, cand)
        return cand

    def _fit_ring(self, drawing: Drawing, part: AmodalPart, ring: np.ndarray) -> np.ndarray | None:
        single = AmodalPart(
            id=part.id, visible=part.visible, amodal=part.amodal, kind=part.kind,
            shape=part.shape, outline=(ring,), method=part.method,
        )
        path = self._fit.vectorize(drawing, single)
        if not path.subpaths:
            return None
        chain = path.subpaths[0]
        pix = drawing.canvas.to_pixels(chain.reshape(-1, 2)).reshape(chain.shape)
        return pix

    def _fallback(self, drawing: Drawing, part: AmodalPart, why: str) -> VectorPath:
        path = self._fit.vectorize(drawing, part)
        stats = dict(path.stats)
        stats.update(
            backend="reuse (fit fallback)",
            source=f"{stats.get('source', 'fit')} ({why})",
            reused_share=0.0,
            bridges=0,
        )
        if self.compare_potrace and stats.get("potrace_nodes") is None:
            shape = part.shape
            stats["potrace_nodes"] = potrace_node_count(shape) if shape is not None and shape.any() else None
        return VectorPath(subpaths=path.subpaths, closed=path.closed, stats=stats)
