"""The ``reuse`` vectorizer: part outlines made of the input's own Bezier segments.

For SVG input each closed part's outline rings (``part.outline``, the completer's centre-line
polylines) are rebuilt by :func:`semlayer.geometry.curve_reuse.reuse_ring`: where a ring
follows the input's curves (the stroke's centre line: the input path of a stroked SVG, or
the sides of a flattened stroke offset by half the stroke width), the output keeps those
curves, cut exactly where the contact starts and ends; hidden spans get G1 bridges. Bitmap
input, parts without outline rings, open strokes and rings that touch no input curve fall
back to :class:`semlayer.backends.vectorize.FitVectorizer`.

Node cap: every closed part's shape mask is traced by potrace at run time
(:mod:`semlayer.backends.fastpotrace`: potracer's result, in less than half its time), and
if the part's outline took more nodes than potrace's it is redrawn with no more
(:func:`semlayer.backends.vectorize.cap_nodes`: its own rings refitted within at most a
pixel, else potrace's outline). ``node_cap_perimeter`` limits the cap to parts whose shape
has at most that many pixel edges on its boundary (or whose path is dense in nodes,
:data:`semlayer.backends.vectorize.NODE_CAP_DENSITY`), for speed; 0 turns it off. Parts
made of the input's own stroked centre lines (``exact_input``) keep them: they are the
designer's curves.

``VectorPath.stats`` (also in the ``--json`` report, per part): ``reused_share`` (share of
the outline's length made of pieces of input curves, 0..1), ``extended_share`` (share made
of straight input segments extended along themselves to a corner), ``bridges`` (new cubics
made for hidden spans and corners), ``corners``, ``seam_angle_deg`` (largest tangent turn
where a bridge meets a reused piece: 0 for G1 bridges), ``nodes``, ``length_px`` (outline
length in pixels), ``potrace_nodes`` (with ``compare_potrace``, else ``None``), ``source`` and
``backend`` (``"reuse"``, or ``"reuse (fit fallback)"`` with ``reused_share`` 0),
``exact_input`` (the outline holds pieces of stroked input curves, kept exactly), and for
parts the node cap redrew ``capped_from`` (the nodes and source before) with ``refit_px``
(the refit's tolerance) or ``source`` ``"potrace"`` (then ``reused_share`` 0).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from semlayer.backends.vectorize import (
    DEFAULT_TOLERANCE,
    NODE_CAP_PERIMETER,
    FitVectorizer,
    _check_part,
    _potrace_chains_many,
    cap_applies,
    cap_nodes,
    potrace_node_count,
)
from semlayer.geometry import bezier as bz
from semlayer.geometry.curve_reuse import MERGE_TOLERANCE, Candidates, _Grid, _span, reuse_candidates, reuse_ring
from semlayer.geometry.svg_curves import chains_to_pixels, read_curves
from semlayer.types import AmodalPart, Drawing, VectorPath

_OPTIONS = ("compare_potrace", "fit_options", "merge_tolerance", "node_cap_perimeter")
OPEN_SLACK = 1.5
"""Pixels beyond half the stroke width within which an open part's ink counts as drawn ..."""
OPEN_SAMPLE_SPACING = 0.5
"""Least arc length in pixels between the points of the reused centre lines that the part's
ink is checked against (else a quarter of the reach: a point within the reach of the curve
is then within it of a sample, to a 128th of the reach)."""
OPEN_MISS_SHARE = 0.15
"""... by the reused centre lines; more of its visible ink farther away: fit fallback."""
OPEN_MIN_LENGTH = 2.0
"""Reused open stretches shorter than this (pixels, or the stroke width) are dropped."""


def _open_span(chain: np.ndarray, u0: float, u1: float) -> np.ndarray | None:
    """The exact piece of a chain between positions ``u0 < u1`` (segment index plus
    parameter), ``(K, 4, 2)``."""
    return _span(chain, False, u0, u1, True)


class ReuseVectorizer:
    """Curve reuse for SVG input, the fit vectorizer otherwise (see the module docstring).

    ``tolerance`` is the fit fallback's (pixels). Options: ``compare_potrace`` (bool: also
    trace each part's shape mask with potrace and record its node count), ``fit_options``
    (dict passed to the :class:`FitVectorizer` fallback), ``merge_tolerance`` (pixels, for
    flattened input: how far merged stroke-side cubics may stray from the input's segments,
    default :data:`semlayer.geometry.curve_reuse.MERGE_TOLERANCE`; 0 keeps every input
    segment), ``node_cap_perimeter`` (pixel edges; default every part; 0 turns the node cap off).
    """

    OPTIONS = _OPTIONS
    """The keyword options it takes besides ``tolerance`` (:func:`semlayer.registry.check`)."""

    def __init__(self, tolerance: float = DEFAULT_TOLERANCE, **options: Any) -> None:
        unknown = sorted(set(options) - set(_OPTIONS))
        if unknown:
            raise ValueError(f"unknown ReuseVectorizer options {unknown}; expected some of {list(_OPTIONS)}")
        fit_options = dict(options.get("fit_options") or {})
        if not isinstance(fit_options, dict):
            raise ValueError(f"fit_options must be a dict, got {type(fit_options).__name__}")
        self.compare_potrace = bool(options.get("compare_potrace", False))
        merge = options.get("merge_tolerance", MERGE_TOLERANCE)
        if not (isinstance(merge, (int, float)) and math.isfinite(merge) and merge >= 0):
            raise ValueError(f"merge_tolerance must be a number of pixels >= 0, got {merge!r}")
        self.merge_tolerance = float(merge)
        cap = options.get("node_cap_perimeter", NODE_CAP_PERIMETER)
        if not (isinstance(cap, (int, float)) and not math.isnan(cap) and cap >= 0):
            raise ValueError(f"node_cap_perimeter must be a number of pixels >= 0 (inf: every part), got {cap!r}")
        self.node_cap_perimeter = float(cap)
        self._fit = FitVectorizer(tolerance, **fit_options)
        self._cache: tuple[Drawing, Candidates] | None = None

    # -- protocol ----------------------------------------------------------------------
    def vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath:
        """The part's shape outline (the stroke centre line) in user units."""
        return self.vectorize_many(drawing, [part])[0]

    def vectorize_many(self, drawing: Drawing, parts: Sequence[AmodalPart]) -> list[VectorPath]:
        """:meth:`vectorize` of each part, the node cap's potrace run on all their shape
        masks together (:func:`semlayer.backends.fastpotrace.trace_many`: faster than one
        by one)."""
        for part in parts:
            _check_part(drawing, part)
        paths = [self._vectorize(drawing, part) for part in parts]
        if self.node_cap_perimeter > 0:
            todo = [
                k
                for k, (part, path) in enumerate(zip(parts, paths))
                if not path.stats.get("exact_input") and cap_applies(part, path, max_perimeter=self.node_cap_perimeter)
            ]
            traced = _potrace_chains_many([parts[k].shape for k in todo])
            for k, chains in zip(todo, traced):
                paths[k] = cap_nodes(drawing, parts[k], paths[k], max_perimeter=self.node_cap_perimeter, chains=chains)
        return paths

    def _vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath:
        cand = self._candidates(drawing)
        if cand is None or len(cand) == 0:
            return self._fallback(drawing, part, "no input curves")
        if part.kind == "open":
            path = self._open_part(drawing, part, cand)
            return path if path is not None else self._fallback(drawing, part, "no stroked input curve")
        if part.outline is None:
            return self._fallback(drawing, part, "no outline")
        w = float(drawing.stroke_width)
        rings = []
        reused_len = extended_len = total_len = 0.0
        bridges = corners = fitted = 0
        seam = 0.0
        exact = False
        for poly in part.outline:
            ring = np.asarray(poly, dtype=np.float64)
            if len(ring) > 3 and np.allclose(ring[0], ring[-1]):
                ring = ring[:-1]
            res = None
            if len(ring) >= 3:
                try:
                    res = reuse_ring(ring, cand, stroke_width=w, coverage=drawing.coverage)
                except ValueError:  # a degenerate gap (coincident ends, zero tangent): fit it
                    res = None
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
            exact |= any(cand.offsets[p[0]] == 0.0 for p in res.pieces)
            reused_len += res.reused_length
            extended_len += res.extended_length
            total_len += res.total_length
            bridges += res.bridges
            corners += res.corners
            seam = max(seam, res.seam_angle)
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
            "seam_angle_deg": round(seam, 4),
            "nodes": int(sum(len(r) for r in user)),
            "subpaths": len(user),
            "potrace_nodes": potrace_node_count(part.shape) if self.compare_potrace and part.shape is not None else None,
            "exact_input": exact,
        }
        return VectorPath(subpaths=user, closed=True, stats=stats)

    def ink_rings(self, drawing: Drawing, mask: np.ndarray) -> VectorPath | None:
        """Rings that draw the all-ink piece ``mask`` (ink no layer draws: a stub on an
        outline) from the input's own stroked centre lines: each stretch that runs through
        the piece (with half a stroke width of its surroundings, so that it reaches the
        outline it sticks out of), walked forth and back so that it encloses no area.
        ``None`` when the input has no stroked curve that accounts for the piece."""
        cand = self._candidates(drawing)
        if cand is None or len(cand) == 0:
            return None
        w = float(drawing.stroke_width)
        from semlayer.backends.classical.masks import dilate

        region = dilate(mask, w / 2.0 + 1.0) & drawing.ink
        stub = AmodalPart(id=-1, visible=mask, amodal=region, kind="open")
        path = self._open_part(drawing, stub, cand, min_length=0.25 * w)
        if path is None:
            return None
        rings = tuple(np.concatenate([sub, bz.reverse_chain(sub)]) for sub in path.subpaths)
        stats = dict(path.stats, subpaths=len(rings), nodes=int(sum(len(r) for r in rings)))
        return VectorPath(subpaths=rings, closed=True, stats=stats)

    # -- open strokes ------------------------------------------------------------------
    def _open_part(
        self, drawing: Drawing, part: AmodalPart, cand: Candidates, *, min_length: float | None = None
    ) -> VectorPath | None:
        """An open stroke of stroked input: the stretches of the input's centre lines that run
        inside the part's painted region, exact (cut at the first and last sample inside).
        ``None`` when there are none, or when they leave more than
        :data:`OPEN_MISS_SHARE` of the part's visible ink farther than ``w / 2`` (plus
        :data:`OPEN_SLACK`) from them. Stretches shorter than ``min_length`` (default: the
        stroke width) are left out."""
        w = float(drawing.stroke_width)
        shortest = max(w, OPEN_MIN_LENGTH) if min_length is None else max(min_length, OPEN_MIN_LENGTH)
        own = np.array([off == 0.0 for off in cand.offsets], dtype=bool)
        if not own.any():
            return None
        h, wd = part.amodal.shape
        sel = own[cand.sample_chain]
        xy, cid, uu = cand.sample_xy[sel], cand.sample_chain[sel], cand.sample_u[sel]
        col = np.clip(np.floor(xy[:, 0]).astype(np.int64), 0, wd - 1)
        row = np.clip(np.floor(xy[:, 1]).astype(np.int64), 0, h - 1)
        inside = part.amodal[row, col]
        # Runs of consecutive inside samples of one chain.
        brk = np.concatenate([[True], (cid[1:] != cid[:-1]) | (inside[1:] != inside[:-1])])
        starts = np.flatnonzero(brk)
        ends = np.concatenate([starts[1:], [len(cid)]])
        pieces: list[np.ndarray] = []
        for a, b in zip(starts.tolist(), ends.tolist()):
            if not inside[a] or b - a < 2:
                continue
            c = int(cid[a])
            chain = cand.chains[c]
            u0, u1 = float(uu[a]), float(uu[b - 1])
            whole = a == 0 or cid[a - 1] != c
            whole &= b == len(cid) or cid[b] != c
            if whole:
                piece = chain.copy()
            else:
                piece = _open_span(chain, u0, u1)
            if piece is not None and float(np.sum(bz.arc_length(piece))) >= shortest:
                pieces.append(piece)
        if not pieces:
            return None
        # The pieces must account for the part's visible ink.
        # (Spaced by arc length: 33 per cubic made 3.3 million points, and a quarter of a
        # minute of neighbour pairs, for a spiral of 100,000 tiny segments.)
        reach = w / 2.0 + OPEN_SLACK
        spacing = max(OPEN_SAMPLE_SPACING, reach / 4.0)
        dense = np.concatenate([bz.sample_by_length(pc, spacing) for pc in pieces])
        ys, xs = np.nonzero(part.visible)
        if len(xs):
            q, _ = _Grid(dense, reach).pairs(np.stack([xs + 0.5, ys + 0.5], axis=1), reach)
            if 1.0 - len(np.unique(q)) / len(xs) > OPEN_MISS_SHARE:
                return None
        user = tuple(drawing.canvas.to_user(pc.reshape(-1, 2)).reshape(pc.shape) for pc in pieces)
        stats: dict[str, Any] = {
            "backend": "reuse",
            "source": "input curves",
            "reused_share": 1.0,
            "extended_share": 0.0,
            "length_px": round(float(sum(np.sum(bz.arc_length(pc)) for pc in pieces)), 2),
            "bridges": 0,
            "corners": 0,
            "nodes": int(sum(len(pc) for pc in user)),
            "subpaths": len(user),
            "potrace_nodes": None,
            "exact_input": True,
        }
        return VectorPath(subpaths=user, closed=False, stats=stats)

    # -- helpers -----------------------------------------------------------------------
    def _candidates(self, drawing: Drawing) -> Candidates | None:
        """The drawing's reuse candidates in pixels (cached for the last drawing)."""
        if drawing.source.kind != "svg" or not drawing.source.svg_bytes:
            return None
        if self._cache is not None and self._cache[0] is drawing:
            return self._cache[1]
        canvas = drawing.canvas
        try:
            chains = read_curves(drawing.source.svg_bytes, drawing.source.view_box)
        except ValueError:
            return None
        px = chains_to_pixels(chains, canvas.scale, canvas.offset)
        cand = reuse_candidates(
            px, stroke_width=float(drawing.stroke_width), coverage=drawing.coverage, merge_tolerance=self.merge_tolerance
        )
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
        return VectorPath(subpaths=path.subpaths, closed=path.closed, stats=stats, filled=path.filled)
