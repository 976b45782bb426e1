"""Vectorization backends (step 6): a part's shape outline as cubic Bezier subpaths.

- ``fit`` (:class:`FitVectorizer`, the default): sub-pixel contours of the part's shape,
  corner detection and sharpening, then corner-aware least-squares cubic fitting within
  ``tolerance`` pixels of what the pixel grid says about the boundary.
- ``potrace`` (:class:`PotraceVectorizer`): the same shape mask traced by potrace
  (``potracecffi`` when importable, else the pure-Python ``potracer``), its corner segments
  converted to straight cubics.

Both return the *shape* outline (the stroke centre line) in user units: stroking it with the
drawing's stroke width (round joins and caps) paints the part's amodal region. Closed parts
give closed subpaths (holes as extra subpaths, for an even-odd fill); open strokes give open
centre lines; parts too thin to have an inside give closed rings that run along their centre
line and back.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from semlayer.geometry import bezier as bz
from semlayer.geometry.contours import (
    MIN_CONTOUR_AREA,
    band_distance,
    Contour,
    dilate,
    mask_contours,
    polyline_frame,
    shape_from_painted,
)
from semlayer.geometry.polyline import (
    CORNER_ANGLE_DEG,
    cumulative_length,
    dedupe,
    detect_corners,
    sharpen_corners,
    turning_angles,
)
from semlayer.geometry.skeleton import (
    SkeletonGraph,
    _bilinear,
    extend_free_end,
    retract_free_end,
    trim_corner_end,
    pair_through_junctions,
    refine_centre_line,
    sharpen_junctions,
    skeleton_graph,
)
from semlayer.types import UPSAMPLED, AmodalPart, Drawing, VectorPath

# ---------------------------------------------------------------------------------------
# Tolerances and defaults (pixels unless stated)
# ---------------------------------------------------------------------------------------
DEFAULT_TOLERANCE = 0.35
DECIMATE_SPACING = 2.0
"""Polylines are thinned to about one vertex per this many pixels of arc (corners and ends
kept) before fitting: marching squares gives about 1.3 vertices per pixel of outline and
outlines often come at one per pixel, more than a fit needs; its cost grows with them."""
DECIMATE_MIN_VERTICES = 60
"""Smaller rings and lines keep all their vertices."""
CORNER_WINDOW = 2.5
"""Arc length on each side over which a contour's turning is measured for corners."""
OUTLINE_CORNER_WINDOW = 0.9
"""Completed outline rings: corner window in stroke widths (their corners are arcs of radius
``w / 2``, about 0.8 w long for a right angle)."""
OUTLINE_TURN_SPAN = 2.0
"""For a bitmap upsampled at least :data:`semlayer.types.UPSAMPLED` times, a corner's turn,
which sets how much of the arc the sharpening cuts, is measured over this many corner
windows on each side: over one, the chords to the window's ends still lie partly on the
arc, which the upsampling widens: a right angle of lucide's table as a 48 px PNG measured 64
degrees, and its cells' corners stayed rounded (fidelity 0.969; 0.986 with this and the
next). On crisp renderings the two measures hardly differ (``cache/train6`` as PNGs with
both for every drawing: fidelity 95.60 -> 95.59 %, 144 cases better, 163 worse)."""
OUTLINE_CORNER_BLUR = 0.75
"""The same bitmap rounds the sharp corners of its faces over about this many of its pixels
(lucide's table at 48 px: 7 canvas pixels of 10.7), so a corner's arc has that much more
radius than half the stroke width (:attr:`Drawing.source_pixel`)."""
MERGE_TOLERANCE = 0.5
"""Fitted neighbours are merged where one cubic stays within this of both: the fit's
tolerance holds per vertex, and its greedy splits leave more nodes than potrace needs. On
``cache/tune6`` (PNG input, the pipeline as it was then) 0 / 0.2 / 0.3 / 0.4 / 0.5 px left
85 / 87 / 88 / 91 / 96 % of the parts with at most potrace's nodes at 96.9 / 96.9 / 96.8 /
96.8 / 96.6 % fidelity. Measured again later: 0.4 / 0.5 / 0.55 / 0.7 px, 89.5 / 93.9 / 95.2
/ 97.5 % of the parts at 96.86 / 96.69 / 96.60 / 96.23 % fidelity (visible mIoU 94.48 /
94.46 / 94.43 / 94.37)."""
REFIT_TOLERANCE = 0.35
"""After merging, the smooth runs of a fitted chain are redrawn with fewer cubics within
this (and within ``merge_tolerance``; :func:`semlayer.geometry.curve_reuse.refit_chain`,
which moves knots). On ``cache/tune`` (100 cases, PNG input) no refit / 0.25 / 0.35 / 0.5
px left 91.6 / 94.5 / 95.1 / 96.4 % of the parts with at most potrace's nodes (7,118 /
6,766 / 6,597 / 6,291 nodes) at 96.97 / 96.96 / 96.88 / 96.73 % fidelity: the largest
that cost under 0.1 of fidelity."""
CORNER_CUT = 1.0
"""Vertices within ``CORNER_CUT / cos(turn / 2)`` of a corner (smoothed away by the grid)
are replaced by the intersection of the two sides' lines (at most 3 times this)."""
CORNER_REACH = 4.0
"""Arc length beyond the cut on each side used for those lines ..."""
CORNER_MAX_REACH = 64.0
"""... doubled up to this while the side stays straight."""
CORNER_SUPPORT_SLACK = 0.1
"""A sharpened corner of a completed outline is kept only where the part's area and the ink
hold the round join there: its apex at least half a stroke width deep in them, less this
share of that (at least 1.5 px). A shape rounded by half a stroke width at a corner (the face inside
a rounded outline corner is sharp, and the shape is that face grown by half a stroke)
looks like a corner within the corner window; sharpened, its stroke would stick out past
the input's rounded ink (lucide's layers as bitmaps: the tips of the layers' side corners)."""
STRAIGHT_RUN = 24.0
"""Straight stretches at least this long get cubics (lines) of their own."""
TANGENT_WINDOW = 2.5
"""Arc length used for one-sided tangents at corners."""
SLACK_SCALE = 1.0
"""Share of a vertex's grid uncertainty (up to 0.5 px along the normal) added to the
tolerance: the de-noised ring still carries the staircase where its runs are long (nearly
horizontal and vertical stretches); with less of it fits chase those (more nodes, no better
IoU on the benchmark masks)."""
TRUST_SLACK = 0.25
"""Raw vertices with slack below this are blended into the de-noised ring (fully at 0)."""
SKELETON_SLACK = 0.15
"""Extra tolerance of de-noised centre-line (skeleton pixel) vertices (a thinned staircase
strays up to half a pixel from the true centre line; its smoothed copy less)."""
SKELETON_CORNER_WINDOW = 6.0
"""Corner window on skeleton staircases, whose one-pixel steps turn too much over less."""
SKELETON_CORNER_CUT = 2.0
"""Skeleton vertices within this of a corner are replaced by the sides' intersection."""
SKELETON_WIDE_WINDOW = 0.9
"""Corner window, in stroke widths, for the corners that thinning rounds over a wide stroke's
width (:meth:`FitVectorizer._sharpen_wide`)."""
SKELETON_WIDE_CUT = 0.75
"""The vertices replaced at such a corner: within this many widths times ``tan(turn / 2)``."""
CROP_MARGIN = 3
THIN_COVER_SLACK = 0.75
"""Painted pixels farther than ``w / 2`` plus this from the fitted shape are not covered."""
THIN_SHAPE_SHARE = 0.05
"""A shape with less area than this share of the painted region counts as none (the part is
all stroke, as thin parts are)."""
THIN_MIN_AREA = 0.5
"""Uncovered painted pieces of at least this times ``w^2`` get a centre-line ring."""
SPUR_PRUNE = 1.0
"""Skeleton spurs shorter than this times the stroke width are dropped."""
DOT_RADIUS = 0.5
"""Radius of the ring standing for a part whose centre line is a single point."""

_OPTIONS = ("corner_window", "corner_angle", "sharpen_corners", "compare_potrace", "min_area", "merge_tolerance")


def _thin_out(pts: np.ndarray, corners: np.ndarray, *, closed: bool) -> np.ndarray:
    """Indices of the vertices kept for fitting: about one per :data:`DECIMATE_SPACING`
    of arc, plus every corner and (open polylines) both ends. Sorted ``(K,)`` int64."""
    n = len(pts)
    if n < DECIMATE_MIN_VERTICES:
        return np.arange(n)
    d = np.diff(pts, axis=0)
    s = np.concatenate([[0.0], np.cumsum(np.sqrt((d * d).sum(axis=1)))])
    bins = np.floor(s / DECIMATE_SPACING).astype(np.int64)
    keep = np.concatenate([[True], bins[1:] != bins[:-1]])
    keep[np.asarray(corners, dtype=np.int64)] = True
    if not closed:
        keep[-1] = True
    return np.flatnonzero(keep)


def _perimeter(ring: np.ndarray) -> float:
    d = np.diff(np.vstack([ring, ring[:1]]), axis=0)
    return float(np.sqrt((d * d).sum(axis=1)).sum())


def _check_part(drawing: Drawing, part: AmodalPart) -> None:
    problems = []
    shape = drawing.shape
    for name in ("amodal", "shape"):
        arr = getattr(part, name)
        if arr is None:
            continue
        arr = np.asarray(arr)
        if arr.dtype != bool or arr.shape != shape:
            problems.append(f"part.{name} must be bool {shape}, got {arr.dtype} {arr.shape}")
    if part.kind not in ("closed", "open", "thin"):
        problems.append(f"part.kind must be 'closed', 'open' or 'thin', got {part.kind!r}")
    if part.outline is not None:
        for k, poly in enumerate(part.outline):
            p = np.asarray(poly, dtype=np.float64)
            if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2 or not np.all(np.isfinite(p)):
                problems.append(f"part.outline[{k}] must be finite (N >= 2, 2) points, got shape {p.shape}")
    if not (math.isfinite(drawing.stroke_width) and drawing.stroke_width >= 0):
        problems.append(f"drawing.stroke_width must be >= 0, got {drawing.stroke_width}")
    if problems:
        raise ValueError("cannot vectorize part %d: %s" % (part.id, "; ".join(problems)))


def _crop_box(mask: np.ndarray, margin: int) -> tuple[slice, slice] | None:
    """Bounding box of ``mask`` grown by ``margin`` (clipped to the array), or ``None``."""
    rows = np.flatnonzero(mask.any(axis=1))
    if len(rows) == 0:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    r0, r1 = max(0, rows[0] - margin), min(h, rows[-1] + 1 + margin)
    c0, c1 = max(0, cols[0] - margin), min(w, cols[-1] + 1 + margin)
    return slice(int(r0), int(r1)), slice(int(c0), int(c1))


def _to_user(chain: np.ndarray, drawing: Drawing, origin: np.ndarray) -> np.ndarray:
    """Crop pixel coordinates ``(N, 4, 2)`` -> user units, keeping shared points shared."""
    pix = chain.reshape(-1, 2) + origin
    return drawing.canvas.to_user(pix).reshape(chain.shape)


def _dot(center: np.ndarray, radius: float, closed: bool) -> np.ndarray:
    """A tiny circle (closed, 4 cubics) or a short horizontal line (open) at ``center``."""
    cx, cy = float(center[0]), float(center[1])
    if not closed:
        return bz.line_cubic(np.array([cx - radius, cy]), np.array([cx + radius, cy]))[None]
    k = 4.0 / 3.0 * (math.sqrt(2.0) - 1.0) * radius
    r = radius
    pts = [
        [[cx + r, cy], [cx + r, cy + k], [cx + k, cy + r], [cx, cy + r]],
        [[cx, cy + r], [cx - k, cy + r], [cx - r, cy + k], [cx - r, cy]],
        [[cx - r, cy], [cx - r, cy - k], [cx - k, cy - r], [cx, cy - r]],
        [[cx, cy - r], [cx + k, cy - r], [cx + r, cy - k], [cx + r, cy]],
    ]
    out = np.array(pts, dtype=np.float64)
    out[-1, 3] = out[0, 0]
    return out


def _depth_in(mask: np.ndarray, pts: np.ndarray, reach: float) -> np.ndarray:
    """The distance to the outside of ``mask`` (bool, pixel centres) at points ``(N, 2)``
    (x, y; bilinear), up to ``reach`` (computed on the box ``reach`` around them)."""
    from scipy import ndimage as ndi

    h, w = mask.shape
    m = int(math.ceil(reach)) + 2
    lo = np.clip(np.floor(pts.min(axis=0)).astype(int) - m, 0, [w, h])
    hi = np.clip(np.ceil(pts.max(axis=0)).astype(int) + m, 0, [w, h])
    crop = mask[lo[1] : hi[1], lo[0] : hi[0]]
    if crop.size == 0:
        return np.zeros(len(pts))
    depth = ndi.distance_transform_edt(np.pad(crop, 1))[1:-1, 1:-1]
    return _bilinear(depth, pts - lo)


def _sharpen_held(pts, corners, cut, *, closed: bool, depth, half_width: float):
    """:func:`sharpen_corners` for the corners whose apex the painted region holds: with
    ``depth`` (points -> depth in that region), a corner whose sharpened apex lies shallower
    than ``half_width`` less :data:`CORNER_SUPPORT_SLACK` is no corner (the arc stays)."""
    sharp, sharp_corners, src = sharpen_corners(
        pts, corners, closed=closed, cut=cut, reach=CORNER_REACH, max_reach=CORNER_MAX_REACH
    )
    if depth is None or half_width <= 0 or not len(sharp_corners):
        return sharp, sharp_corners, src
    held = depth(sharp[sharp_corners]) >= half_width - max(1.5, CORNER_SUPPORT_SLACK * half_width)
    if held.all():
        return sharp, sharp_corners, src
    keep = np.isin(corners, src[sharp_corners][held])
    if not keep.any():
        return pts, corners[:0], np.arange(len(pts))
    cut = cut[keep] if np.ndim(cut) else cut
    return sharpen_corners(pts, corners[keep], closed=closed, cut=cut, reach=CORNER_REACH, max_reach=CORNER_MAX_REACH)


class FitVectorizer:
    """Sub-pixel contour tracing and corner-aware cubic fitting (the default backend).

    ``tolerance``: the largest distance in pixels between the fitted curves and the traced
    outline, beyond what the pixel grid leaves unknown (``SLACK_SCALE`` of each contour
    vertex's half-pixel uncertainty along the normal), before smooth neighbours are merged
    within ``merge_tolerance`` more. Options: ``corner_window`` (px), ``corner_angle``
    (degrees), ``sharpen_corners`` (bool), ``compare_potrace`` (bool: also trace with potrace
    and record its node count in ``stats["potrace_nodes"]``; slow with the pure-Python
    port), ``min_area`` (px^2: smaller rings are dropped), ``merge_tolerance`` (px, default
    :data:`MERGE_TOLERANCE`; 0 keeps the fit's segments).
    """

    OPTIONS = _OPTIONS
    """The keyword options it takes besides ``tolerance`` (:func:`semlayer.registry.check`)."""

    def __init__(self, tolerance: float = DEFAULT_TOLERANCE, **options: Any) -> None:
        unknown = sorted(set(options) - set(_OPTIONS))
        if unknown:
            raise ValueError(f"unknown FitVectorizer options {unknown}; expected some of {list(_OPTIONS)}")
        if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"tolerance must be a positive number of pixels, got {tolerance!r}")
        self.tolerance = float(tolerance)
        self.corner_window = float(options.get("corner_window", CORNER_WINDOW))
        self.corner_angle = float(options.get("corner_angle", CORNER_ANGLE_DEG))
        self.sharpen = bool(options.get("sharpen_corners", True))
        self.compare_potrace = bool(options.get("compare_potrace", False))
        self.min_area = float(options.get("min_area", MIN_CONTOUR_AREA))
        self.merge_tolerance = float(options.get("merge_tolerance", MERGE_TOLERANCE))
        if not (math.isfinite(self.merge_tolerance) and self.merge_tolerance >= 0):
            raise ValueError(f"merge_tolerance must be a number of pixels >= 0, got {self.merge_tolerance!r}")
        if not (self.corner_window > 0 and 0 < self.corner_angle < 180 and self.min_area >= 0):
            raise ValueError("corner_window must be > 0, corner_angle in (0, 180), min_area >= 0")

    # -- protocol ----------------------------------------------------------------------
    def vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath:
        """The part's shape outline in user units (see the module docstring)."""
        _check_part(drawing, part)
        w = float(drawing.stroke_width)
        stats: dict[str, Any] = {"backend": "fit", "potrace_nodes": None, "thin_rings": 0, "corners": 0}
        if part.outline is not None:
            closed = part.kind != "open"
            # What the outline's stroke may paint: the part's own area and the drawing's ink
            # (a stroke shared with a neighbour below is half that neighbour's).
            support = part.amodal | drawing.ink
            subpaths = [
                self._fit_polyline(np.asarray(p, np.float64), closed, stats, width=w, support=support, blur=drawing.source_pixel)
                for p in part.outline
            ]
            subpaths = [s for s in subpaths if s is not None]
            source = "outline"
            origin = np.zeros(2)
            shape_for_potrace = part.shape
        elif part.kind == "open":
            closed = False
            versions = self._open_part(part.amodal, w, stats)
            subpaths, origin, stats = versions[0]
            source = "centre line"
            shape_for_potrace = None
            if subpaths:
                fit = stroke_fit(subpaths, origin, part.amodal, w)
                # Its ends without the hooks into flat cuts' corners, where that draws it better.
                plain = [v for v in versions[1:] if "sharpened_junctions" not in v[2]]
                for chains, at, version_stats in plain:
                    if chains and (version_fit := stroke_fit(chains, at, part.amodal, w)) > fit:
                        subpaths, origin, stats, fit = chains, at, version_stats, version_fit
                # Its junctions moved out to the tips, where that draws it better; only for a
                # stroke drawn by its centre line anyway: one that the threshold below gives
                # its exact filled outline keeps it (a solid arrowhead would become a stroke
                # that paints it less well).
                if fit >= OPEN_MIN_IOU:
                    for chains, at, version_stats in versions[1:]:
                        if "sharpened_junctions" not in version_stats:
                            continue
                        if chains and (version_fit := stroke_fit(chains, at, part.amodal, w)) > fit:
                            subpaths, origin, stats, fit = chains, at, version_stats, version_fit
                # A very thick stroke's skeleton can miss its ink (spurs at joins, hooks at
                # round caps): then the ink's own outline, filled, draws it.
                stats["centre_line_iou"] = round(fit, 4)
                if fit < OPEN_MIN_IOU and (filled := self._ink_outline(part.amodal, stats)) is not None:
                    return self._filled_path(drawing, part, filled, stats)
        elif part.kind == "thin" and (filled := self._ink_outline(part.amodal, stats)) is not None:
            return self._filled_path(drawing, part, filled, stats)
        else:
            closed = True
            subpaths, origin, shape_for_potrace = self._closed_part(part, w, stats)
            source = "shape" if part.shape is not None else "amodal"
        user = tuple(_to_user(s, drawing, origin) for s in subpaths)
        stats["nodes"] = int(sum(len(s) for s in user))
        stats["subpaths"] = len(user)
        stats["source"] = source
        if self.compare_potrace and shape_for_potrace is not None:
            stats["potrace_nodes"] = potrace_node_count(shape_for_potrace)
        return VectorPath(subpaths=user, closed=closed, stats=stats)

    def ink_rings(self, drawing: Drawing, mask: np.ndarray) -> VectorPath:
        """Closed centre-line rings (walked forth and back: they enclose no area) that,
        stroked with the drawing's width, paint the all-ink region ``mask``; for drawing a
        piece of ink as part of another part's stroked path. The centre lines are read off
        the piece with the drawing's ink around it, so that a stub's line runs from its tip
        into the outline it sticks out of (the piece alone has a forked medial axis that
        fattens the stub's base); branches that stay outside the piece are left out."""
        piece = AmodalPart(id=-1, visible=mask, amodal=mask, kind="thin")
        _check_part(drawing, piece)
        w = float(drawing.stroke_width)
        fresh = {"backend": "fit", "potrace_nodes": None, "thin_rings": 0, "corners": 0}
        stats: dict[str, Any] = dict(fresh)
        # Candidates, the first best kept: the piece's own centre lines, then those read with
        # its surroundings, each also without the hooks into flat cuts' corners (tried first:
        # where nothing is trimmed, that version is the plain one).
        own, own_origin, _ = self._closed_part(piece, w, stats, ink=drawing.ink)
        subpaths, origin = own, own_origin
        box = _crop_box(mask, int(math.ceil(2 * w)) + CROP_MARGIN)
        if box is not None:
            rs, cs = box
            residual = mask[rs, cs]
            ink = drawing.ink[rs, cs]
            context = (ink & dilate(residual, w + 1.0)) | residual
            corner = np.array([cs.start, rs.start], dtype=np.float64)

            def score(chains, at):
                # Whichever draws the piece better, painting least outside the ink.
                drawn = stroked_mask(chains, at, box, w)
                union = int(np.count_nonzero(residual | (drawn & ~ink)))
                return int(np.count_nonzero(drawn & residual)) / union if union else 0.0

            candidates: list[tuple[list[np.ndarray], np.ndarray, dict[str, Any]]] = []
            if stats.get("trimmed_ends"):
                plain_stats: dict[str, Any] = dict(fresh)
                plain, plain_origin, _ = self._closed_part(piece, w, plain_stats)
                if plain:
                    candidates.append((plain, plain_origin, plain_stats))
            if own:
                candidates.append((own, own_origin, stats))
            read_with_context = []
            for trim in (True, False):
                context_stats: dict[str, Any] = dict(fresh)
                with_context = self._thin_rings(
                    context, residual, w, context_stats, prune=RING_CONTEXT_PRUNE * w, only_through=True,
                    ink=ink if trim else None,
                )
                if with_context:
                    read_with_context.append((with_context, corner, context_stats))
                if not context_stats.get("trimmed_ends"):
                    break
            candidates += read_with_context[::-1]
            if len(candidates) > 1:
                scores = [score(chains, at) for chains, at, _ in candidates]
                subpaths, origin, stats = candidates[int(np.argmax(scores))]
            elif candidates:
                subpaths, origin, stats = candidates[0]
        user = tuple(_to_user(s, drawing, origin) for s in subpaths)
        stats.update(nodes=int(sum(len(s) for s in user)), subpaths=len(user), source="amodal")
        return VectorPath(subpaths=user, closed=True, stats=stats)

    # -- all-ink parts -----------------------------------------------------------------
    def _filled_path(self, drawing: Drawing, part: AmodalPart, filled, stats: dict) -> VectorPath:
        subpaths, origin = filled
        user = tuple(_to_user(s, drawing, origin) for s in subpaths)
        stats.update(nodes=int(sum(len(s) for s in user)), subpaths=len(user), source="ink outline")
        if self.compare_potrace:
            stats["potrace_nodes"] = potrace_node_count(part.amodal)
        return VectorPath(subpaths=user, closed=True, stats=stats, filled=True)

    def _ink_outline(self, painted: np.ndarray, stats: dict) -> tuple[list[np.ndarray], np.ndarray] | None:
        """The fitted boundary rings (outer rings and holes) of an all-ink region, or
        ``None`` when it has no ring of :attr:`min_area` (a speck)."""
        box = _crop_box(painted, CROP_MARGIN)
        if box is None:
            return None
        rs, cs = box
        origin = np.array([cs.start, rs.start], dtype=np.float64)
        subpaths = []
        for contour in mask_contours(painted[rs, cs], min_area=self.min_area):
            chain = self._fit_contour(contour, stats)
            if chain is not None:
                subpaths.append(chain)
        return (subpaths, origin) if subpaths else None

    # -- closed parts ------------------------------------------------------------------
    def _closed_part(
        self, part: AmodalPart, w: float, stats: dict, *, ink: np.ndarray | None = None
    ) -> tuple[list[np.ndarray], np.ndarray, np.ndarray | None]:
        """The part's shape rings plus centre-line rings for its thin pieces. Given ``ink``
        (the drawing's, where the part is a piece of it, see :meth:`ink_rings`), those rings'
        free ends lose the hooks into flat cuts' corners (see :func:`_refine_graph`)."""
        painted = part.amodal
        given = part.shape is not None
        margin = int(math.ceil(w / 2.0)) + CROP_MARGIN
        box = _crop_box((part.shape | painted) if given else painted, margin)  # type: ignore[operator]
        if box is None:
            return [], np.zeros(2), None
        rs, cs = box
        origin = np.array([cs.start, rs.start], dtype=np.float64)
        painted_c = painted[rs, cs]
        shape_c = part.shape[rs, cs] if given else shape_from_painted(painted_c, w)  # type: ignore[index]
        if shape_c.sum() < THIN_SHAPE_SHARE * painted_c.sum():
            # Specks of inside in a part that is all stroke: one centre-line ring is the
            # part; rings around the specks would only cut it up.
            shape_c = np.zeros_like(shape_c)
        subpaths = []
        for contour in mask_contours(shape_c, min_area=self.min_area):
            chain = self._fit_contour(contour, stats)
            if chain is not None:
                subpaths.append(chain)
        # Pieces of the painted region that stroking the shape would miss (all of a thin
        # part, or thin necks of a thicker one) get rings along their centre lines.
        need_check = (not given) or part.kind == "thin" or not subpaths
        if need_check and painted_c.any():
            covered = dilate(shape_c, w / 2.0 + THIN_COVER_SLACK) if shape_c.any() else np.zeros_like(shape_c)
            residual = painted_c & ~covered
            if residual.sum() >= max(2.0, THIN_MIN_AREA * w * w):
                rings = self._thin_rings(painted_c, residual, w, stats, ink=None if ink is None else ink[rs, cs])
                subpaths.extend(rings)
        full_shape = None
        if shape_c.any():
            full_shape = np.zeros(painted.shape, dtype=bool)
            full_shape[rs, cs] = shape_c
        return subpaths, origin, full_shape

    def _fit_contour(self, contour: Contour, stats: dict) -> np.ndarray | None:
        """One closed chain for one ring: corners found and sharpened on the marching-squares
        vertices, then the de-noised ring (anchors), thinned to a vertex per
        ``DECIMATE_SPACING`` of arc plus the corners, fitted with each vertex's grid uncertainty as slack."""
        pts, slack = contour.points, contour.slack
        corners = detect_corners(pts, self.corner_window, closed=True, min_angle_deg=self.corner_angle)
        if len(corners) and self.sharpen:
            turn = turning_angles(pts, min(self.corner_window, _perimeter(pts) / 5.0), closed=True)[corners]
            cut = np.minimum(CORNER_CUT / np.maximum(np.cos(turn / 2.0), 1e-3), 3.0 * CORNER_CUT)
            pts, corners, src = sharpen_corners(
                pts, corners, closed=True, cut=cut, reach=CORNER_REACH, max_reach=CORNER_MAX_REACH
            )
            slack = slack[src].copy()
            slack[corners] = 0.0
        if len(corners):
            tangents, anchors = polyline_frame(pts, closed=True, corners=corners)
        else:
            tangents, anchors = contour.tangents, contour.anchors
        stats["corners"] += int(len(corners))
        idx = _thin_out(pts, corners, closed=True)
        # Best estimate of each vertex: a raw vertex known to within a small slack (a step of
        # a long staircase run) beats its smoothed neighbourhood, which the run still drags.
        trust = np.clip(1.0 - slack / TRUST_SLACK, 0.0, 1.0)[:, None]
        data = (anchors + trust * (pts - anchors))[idx]
        corners = np.searchsorted(idx, corners)
        if len(dedupe(data, closed=True)) < 3:
            return None
        return self._compact(bz.fit_polyline(
            data,
            self.tolerance,
            closed=True,
            corners=corners,
            slack=SLACK_SCALE * slack[idx],
            tangents=tangents[idx],
            tangent_window=TANGENT_WINDOW,
            straight_run=STRAIGHT_RUN,
        ), closed=True)

    def _compact(self, chain: np.ndarray, *, closed: bool) -> np.ndarray:
        """Neighbouring cubics of a fitted chain that meet smoothly become one wherever it
        stays within ``merge_tolerance`` of both (corners stay); then each smooth run is
        redrawn with fewer cubics where they stay within :data:`REFIT_TOLERANCE` (and
        ``merge_tolerance``) of it (:func:`semlayer.geometry.curve_reuse.refit_chain`)."""
        if chain is None or len(chain) < 2 or self.merge_tolerance <= 0:
            return chain
        from semlayer.geometry.curve_reuse import _is_line, merge_segments, refit_chain

        lines = np.array([_is_line(seg) for seg in chain], dtype=bool)
        merged, _, _, _ = merge_segments(chain, lines, np.zeros(len(chain), dtype=np.int64), tolerance=self.merge_tolerance)
        if len(merged) >= 2:
            # ``closed`` from the caller: an open centre line whose ends meet (a loop edge of
            # a skeleton) must keep them where they are, and a closed refit may rotate.
            merged, _ = refit_chain(merged, closed=closed, tolerance=min(self.merge_tolerance, REFIT_TOLERANCE))
        return merged

    # -- centre lines ------------------------------------------------------------------
    def _fit_polyline(
        self,
        poly: np.ndarray,
        closed: bool,
        stats: dict,
        *,
        noisy: bool = False,
        allow_dot: bool = True,
        width: float | None = None,
        support: np.ndarray | None = None,
        blur: float = 0.0,
    ) -> np.ndarray | None:
        """Fit a pixel polyline: a given outline (``noisy=False``: fitted as it is, within
        the tolerance) or a skeleton centre line (``noisy=True``: a staircase of pixel
        centres, de-noised and fitted with :data:`SKELETON_SLACK`). A polyline that is a
        single point gives a dot (``allow_dot``) or ``None``. ``support``: the region (bool,
        canvas pixels) that the outline's stroke of ``width`` should paint, which its
        sharpened corners must hold (:func:`_sharpen_held`); given both, a centre line's
        corners are also looked for over the stroke's width (:meth:`_sharpen_wide`). ``blur``:
        canvas pixels per pixel of an input bitmap, whose upsampling rounds the corners of
        an outline by a share of them (:data:`OUTLINE_CORNER_BLUR`, from
        :data:`semlayer.types.UPSAMPLED` on)."""
        if closed and len(poly) > 2 and np.all(poly[0] == poly[-1]):
            poly = poly[:-1]
        pts = dedupe(poly, closed=closed)
        if len(pts) < (3 if closed else 2):
            if allow_dot and len(pts) >= 1:
                return _dot(pts[0], DOT_RADIUS, closed)
            return None
        if noisy:
            window = max(self.corner_window, SKELETON_CORNER_WINDOW)
            corners = detect_corners(pts, window, closed=closed, min_angle_deg=self.corner_angle)
            if not closed and len(corners):
                # Thinning leaves hooks at free ends: no corners there.
                s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
                corners = corners[(s[corners] > window) & (s[-1] - s[corners] > window)]
            if len(corners) and self.sharpen:
                # Thinning cuts a stroke's corners short: rebuild them from the sides.
                pts, corners, _ = sharpen_corners(
                    pts, corners, closed=closed, cut=SKELETON_CORNER_CUT, reach=CORNER_REACH, max_reach=CORNER_MAX_REACH
                )
            if width is not None and support is not None and self.sharpen:
                pts, corners = self._sharpen_wide(pts, corners, closed, width, support)
            tangents, data = polyline_frame(pts, closed=closed, corners=corners)
            idx = _thin_out(pts, corners, closed=closed)
            data, tangents = data[idx], tangents[idx]
            corners = np.searchsorted(idx, corners)
            slack: np.ndarray | None = np.full(len(idx), SKELETON_SLACK)
            if len(dedupe(data, closed=closed)) < (3 if closed else 2):
                return _dot(pts[0], DOT_RADIUS, closed) if allow_dot else None
        else:
            # A completed outline is the face's boundary moved out by half the stroke width,
            # so a corner of the drawing's centre line comes as an arc of radius w / 2: look
            # for corners over that scale and rebuild them from the two sides.
            window = self.corner_window if width is None else max(self.corner_window, OUTLINE_CORNER_WINDOW * width)
            corners = detect_corners(pts, window, closed=closed, min_angle_deg=self.corner_angle)
            if len(corners) and self.sharpen and width is not None:
                span, radius = window, 0.5 * width
                if blur >= UPSAMPLED:
                    span = OUTLINE_TURN_SPAN * window
                    if closed:
                        span = min(span, cumulative_length(pts, closed=True)[-1] / 5.0)
                    radius += OUTLINE_CORNER_BLUR * blur
                turn = turning_angles(pts, span, closed=closed)[corners]
                cut = np.clip(radius * np.tan(turn / 2.0) + 1.0, 1.0, 2.0 * width)
                depth = None if support is None else (lambda q: np.minimum(_depth_in(support, q, width), width))
                pts, corners, _ = _sharpen_held(pts, corners, cut, closed=closed, depth=depth, half_width=width / 2.0)
            tangents, _ = polyline_frame(pts, closed=closed, corners=corners)
            idx = _thin_out(pts, corners, closed=closed)
            data, tangents, slack = pts[idx], tangents[idx], None
            corners = np.searchsorted(idx, corners)
        stats["corners"] += int(len(corners))
        return self._compact(bz.fit_polyline(
            data,
            self.tolerance,
            closed=closed,
            corners=corners,
            slack=slack,
            tangents=tangents,
            tangent_window=TANGENT_WINDOW,
            straight_run=STRAIGHT_RUN,
        ), closed=closed)

    def _sharpen_wide(self, pts, corners, closed: bool, width: float, support: np.ndarray):
        """A centre line's corners rounded over about the stroke's width (thinning rounds a
        wide stroke's corners so: a chevron 43 px wide lost 14 px of its tip), found with a
        corner window of :data:`SKELETON_WIDE_WINDOW` widths, away from the corners already
        found and from free ends, and rebuilt from the sides where the ink holds the round
        join at the apex (:func:`_sharpen_held` in ``support``)."""
        window = SKELETON_WIDE_WINDOW * width
        if window <= max(self.corner_window, SKELETON_CORNER_WINDOW):
            return pts, corners  # no wider scale than the corners already looked for
        given = pts, corners
        # The narrow corners' rebuilding can leave a vertex twice in a row (carbon's
        # visual-recognition as a 173 px PNG): without the repeats, corners kept in place.
        keep = np.r_[True, np.any(np.diff(pts, axis=0) != 0, axis=1)]
        if closed and len(pts) > 1 and np.all(pts[-1] == pts[0]):
            keep[-1] = False
        if not keep.all():
            index = np.cumsum(keep) - 1
            pts, corners = pts[keep], np.unique(index[corners])
        if len(pts) < 3:
            return given
        wide = detect_corners(pts, window, closed=closed, min_angle_deg=self.corner_angle)
        if not len(wide):
            return given
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
        far = np.ones(len(wide), dtype=bool)
        for c in corners:
            far &= np.abs(s[wide] - s[c]) > window
        if not closed:
            far &= (s[wide] > width) & (s[-1] - s[wide] > width)
        wide = wide[far]
        if not len(wide):
            return given
        turn = turning_angles(pts, window, closed=closed)[wide]
        cut = np.clip(SKELETON_WIDE_CUT * width * np.tan(np.minimum(turn, 2.6) / 2.0) + 1.0, 1.0, 2.0 * width)
        depth = lambda q: np.minimum(_depth_in(support, q, width), width)  # noqa: E731
        new_pts, new_corners, src = _sharpen_held(
            pts, wide, cut, closed=closed, depth=depth, half_width=width / 2.0
        )
        if not len(new_corners):
            return given
        kept = np.searchsorted(src, corners)
        ok = (kept < len(src)) & (src[np.minimum(kept, len(src) - 1)] == corners)
        return new_pts, np.unique(np.concatenate([kept[ok], new_corners]))

    def _edge_chains(self, graph: SkeletonGraph, stats: dict) -> list[np.ndarray | None]:
        chains: list[np.ndarray | None] = []
        for _, _, poly in graph.edges:
            chains.append(self._fit_polyline(poly, False, stats, noisy=True, allow_dot=False))
        return chains

    def _thin_rings(
        self, painted: np.ndarray, residual: np.ndarray, w: float, stats: dict, *, prune: float | None = None,
        only_through: bool = False, ink: np.ndarray | None = None,
    ) -> list[np.ndarray]:
        """Closed rings along the centre lines of the significant uncovered pieces.
        ``prune``: skeleton spurs shorter than this (pixels) are dropped (default
        ``SPUR_PRUNE * w``); ``only_through``: no rings at all when no centre-line edge runs
        mostly through the pieces (else all edges are kept then); ``ink``: all the drawing's ink
        on the same crop, where ``painted`` is only some of it (see :func:`_refine_graph`)."""
        from scipy import ndimage as ndi

        labels, n = ndi.label(residual, structure=np.ones((3, 3), bool))
        if n == 0:
            return []
        areas = np.bincount(labels.ravel(), minlength=n + 1)[1:]
        big = np.flatnonzero(areas >= max(2.0, THIN_MIN_AREA * w * w)) + 1
        if len(big) == 0:
            return []
        keep = np.isin(labels, big)
        # The thin piece with some of its surroundings, so that its centre line reaches
        # into what the shape already covers.
        region = painted & dilate(keep, w)
        spur = SPUR_PRUNE * w if prune is None else prune
        graph = _refine_graph(
            skeleton_graph(region, prune=spur), band_distance(painted, w / 2.0 + 2.0), w / 2.0, ink=ink,
            stats=stats,
        )
        graph = _edges_through(graph, dilate(keep, RING_EDGE_REACH * w), keep_all=not only_through)
        if not graph.edges and only_through:
            return []
        rings = _euler_rings(graph, self._edge_chains(graph, stats))
        if not graph.edges and len(graph.nodes):
            rings = [_dot(p, DOT_RADIUS, True) for p in graph.nodes]
        if not rings:
            # A speck whose skeleton vanished: a dot at its centre of mass.
            cy, cx = ndi.center_of_mass(keep)
            rings = [_dot(np.array([cx + 0.5, cy + 0.5]), DOT_RADIUS, True)]
        stats["thin_rings"] += len(rings)
        return rings

    def _open_part(self, painted: np.ndarray, w: float, stats: dict) -> list[tuple[list[np.ndarray], np.ndarray, dict]]:
        """The centre lines of an open stroke, ``[(chains, origin, stats)]``; a second version
        follows where one without the hooks into the corners of flat cuts differs (see
        :func:`_refine_graph`), and each again with its junctions moved out to where straight
        legs cross (:func:`semlayer.geometry.skeleton.sharpen_junctions`, stats key
        ``sharpened_junctions``) where any moves, each with its own copy of ``stats``."""
        margin = CROP_MARGIN
        box = _crop_box(painted, margin)
        if box is None:
            return [([], np.zeros(2), stats)]
        rs, cs = box
        origin = np.array([cs.start, rs.start], dtype=np.float64)
        painted_c = painted[rs, cs]
        skeleton = skeleton_graph(painted_c, prune=SPUR_PRUNE * w)
        distance = band_distance(painted_c, w / 2.0 + 2.0)
        plain = _refine_graph(skeleton, distance, w / 2.0)
        trimmed_stats = dict(stats)
        trimmed = _refine_graph(skeleton, distance, w / 2.0, ink=painted_c, stats=trimmed_stats)
        graphs = [(plain, stats)]
        if trimmed_stats.get("trimmed_ends"):
            graphs.append((trimmed, trimmed_stats))
        # Each also without its short spurs, where it has any: a leg from a junction to a
        # free end no longer than SPUR_DROP widths is often a scrap of the neighbour's stroke
        # at a junction (a page's dog-ear), whose round cap paints past the ink.
        for graph, graph_stats in list(graphs):
            bare, dropped = _without_spurs(graph, SPUR_DROP * w)
            if dropped:
                graphs.append((bare, dict(graph_stats, dropped_spurs=dropped)))
        # Each also with its junctions moved out to where straight legs' lines cross (an
        # arrow's tip), where any moves.
        for graph, graph_stats in list(graphs):
            sharp, moved = sharpen_junctions(graph, distance, w / 2.0)
            if moved:
                graphs.append((sharp, dict(graph_stats, sharpened_junctions=moved)))
        versions = []
        for graph, graph_stats in graphs:
            out = []
            for poly in pair_through_junctions(graph):
                chain = self._fit_polyline(poly, False, graph_stats, noisy=True, width=w, support=painted_c)
                if chain is not None:
                    out.append(chain)
            if not out and len(graph.nodes):
                out = [_dot(p, DOT_RADIUS, False) for p in graph.nodes]
            if not out:
                from scipy import ndimage as ndi

                cy, cx = ndi.center_of_mass(painted_c)
                out = [_dot(np.array([cx + 0.5, cy + 0.5]), DOT_RADIUS, False)]
            versions.append((out, origin, graph_stats))
        return versions


OPEN_MIN_IOU = 0.9
"""An open stroke whose stroked centre line paints less than this IoU of its ink is drawn
by its filled ink outline instead. Measured: lucide's stroked SVG open strokes (their own
input lines) all reach 0.84 and take another path; thick strokes of solid icon variants
fall to 0.4; on 512 px PNG renders of 80 lucide icons, a fifth of the skeleton centre lines
stay below 0.9 (hooks at round caps, spurs at joins of strokes 43 px wide), and on 60 of
them the threshold 0.8 / 0.9 / 0.95 gives a fidelity of 96.5 / 97.7 / 98.1 %: 0.9 keeps
four open strokes in five as editable centre lines."""


def stroked_mask(chains: Sequence[np.ndarray], origin: np.ndarray, box: tuple[slice, slice], w: float) -> np.ndarray:
    """The pixels of ``box`` that the ``chains`` (pixels, relative to ``origin``) paint,
    stroked with width ``w``, round caps and joins (coverage >= 0.5)."""
    from semlayer import raster

    rs, cs = box
    h, wd = rs.stop - rs.start, cs.stop - cs.start
    shift = origin - np.array([cs.start, rs.start], dtype=np.float64)
    skia = raster.skia_or_none()
    if skia is None:  # no system OpenGL (see semlayer.raster)
        return raster.stroked_mask_numpy(chains, shift, (h, wd), float(w))
    path = skia.Path()
    for sub in chains:
        if len(sub) == 0:
            continue
        pts = sub + shift
        path.moveTo(float(pts[0, 0, 0]), float(pts[0, 0, 1]))
        for seg in pts:
            path.cubicTo(*(float(v) for v in seg[1:].ravel()))
    surface = skia.Surface(wd, h)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    paint = skia.Paint(
        AntiAlias=True, Color=skia.ColorBLACK, Style=skia.Paint.kStroke_Style, StrokeWidth=float(w),
        StrokeCap=skia.Paint.kRound_Cap, StrokeJoin=skia.Paint.kRound_Join,
    )
    canvas.drawPath(path, paint)
    return np.asarray(surface.makeImageSnapshot())[..., 0] < 128


def stroke_fit(chains: Sequence[np.ndarray], origin: np.ndarray, painted: np.ndarray, w: float) -> float:
    """IoU of ``painted`` and the open ``chains`` (pixels, relative to ``origin``) stroked
    with width ``w``, round caps and joins, rendered on the crop they lie in."""
    box = _crop_box(painted, int(math.ceil(w)) + 2)
    if box is None:
        return 0.0
    drawn = stroked_mask(chains, origin, box, w)
    want = painted[box]
    union = int(np.count_nonzero(drawn | want))
    return int(np.count_nonzero(drawn & want)) / union if union else 1.0


RING_CONTEXT_PRUNE = 0.25
"""Spur pruning (in stroke widths) of the centre lines of an undrawn piece read with its
surroundings: a stub about a stroke width long is a short spur of the outline it sticks
out of, which the usual pruning would remove."""
RING_EDGE_REACH = 0.25
RING_EDGE_SHARE = 0.5
"""A centre-line edge of an uncovered piece's surroundings is kept when this share of its
points lies within ``RING_EDGE_REACH * w`` of the piece: the surroundings let the centre
line reach into what is already drawn, but their own branches (the outline a stub sticks
out of) are drawn already and would fatten the stub's base."""


def _edges_through(graph: SkeletonGraph, near: np.ndarray, *, keep_all: bool = True) -> SkeletonGraph:
    """The graph with only the edges that mostly run through ``near`` (all of them if none
    does and ``keep_all``); nodes are kept as they are (unused ones are harmless)."""
    h, w = near.shape
    kept = []
    for a, b, poly in graph.edges:
        cols = np.clip(np.floor(poly[:, 0]).astype(int), 0, w - 1)
        rows = np.clip(np.floor(poly[:, 1]).astype(int), 0, h - 1)
        if len(poly) and near[rows, cols].mean() >= RING_EDGE_SHARE:
            kept.append((a, b, poly))
    if len(kept) == len(graph.edges) or (not kept and keep_all):
        return graph
    return SkeletonGraph(nodes=graph.nodes, edges=tuple(kept))


def _refine_graph(
    graph: SkeletonGraph, distance: np.ndarray, half_width: float, *, ink: np.ndarray | None = None,
    stats: dict | None = None,
) -> SkeletonGraph:
    """The graph with its edges moved onto the sub-pixel centre line
    (:func:`semlayer.geometry.skeleton.refine_centre_line`); free ends move with their edge,
    junctions stay, and every edge still starts and ends exactly at its nodes. Given ``ink``
    (the ink on the same crop, of which the region may be a piece), free ends first lose the
    hook into a flat cut's corner where that paints this ink better
    (:func:`semlayer.geometry.skeleton.trim_corner_end`); callers keep whichever version
    draws the part better, as that local test cannot see the rest of the drawing; ``stats``
    counts the trimmed ends in ``"trimmed_ends"``."""
    if not graph.edges:
        return graph
    deg = graph.degree()
    nodes = graph.nodes.copy()
    refined = []
    for a, b, poly in graph.edges:
        if len(poly) < 3:
            refined.append(poly.copy())
            continue
        tangents, _ = polyline_frame(poly, closed=False, passes=0)
        new = refine_centre_line(poly, tangents, distance)
        # Free ends: a flat cut's corner hook is cut off, and its straight end marched out to.
        if ink is not None:
            n = len(new)
            if deg[b] == 1:
                new = trim_corner_end(new, distance, half_width, ink=ink)
            if deg[a] == 1:
                new = trim_corner_end(new[::-1], distance, half_width, ink=ink)[::-1].copy()
            if len(new) != n:
                tangents, _ = polyline_frame(new, closed=False, passes=0)
                if stats is not None:
                    stats["trimmed_ends"] = stats.get("trimmed_ends", 0) + 1
        # Free ends: a curl into the round cap is dropped (retract_free_end); thinning
        # stops short of a round cap's centre; march out to it.
        if deg[a] == 1 or deg[b] == 1:
            n = len(new)
            if deg[b] == 1:
                new = retract_free_end(new, distance, half_width)
            if deg[a] == 1:
                new = retract_free_end(new[::-1], distance, half_width)[::-1].copy()
            if len(new) != n:
                tangents, _ = polyline_frame(new, closed=False, passes=0)
        if deg[a] == 1:
            new[0] = extend_free_end(new[0], -tangents[0], distance, half_width)
            nodes[a] = new[0]
        if deg[b] == 1:
            new[-1] = extend_free_end(new[-1], tangents[-1], distance, half_width)
            nodes[b] = new[-1]
        refined.append(new)
    edges = []
    for (a, b, _), new in zip(graph.edges, refined):
        new = new.copy()
        new[0] = nodes[a]
        new[-1] = nodes[b]
        edges.append((a, b, new))
    return SkeletonGraph(nodes=nodes, edges=tuple(edges))


SPUR_DROP = 1.5
"""Legs from a junction to a free end up to this many stroke widths long are left out in
one version of an open stroke's centre lines (:func:`_without_spurs`)."""


def _without_spurs(graph: SkeletonGraph, max_length: float) -> tuple[SkeletonGraph, int]:
    """``graph`` without its spurs (edges from a node of degree 3 or more to a free end,
    at most ``max_length`` px of arc; the shortest first, while their junction keeps three
    legs), and how many were dropped. The nodes stay (a junction left with two legs is
    passed through like any other joint)."""
    deg = graph.degree()
    lengths = [float(np.sum(np.hypot(*np.diff(poly, axis=0).T))) if len(poly) > 1 else 0.0 for _, _, poly in graph.edges]
    dropped: set[int] = set()
    for k in np.argsort(lengths, kind="stable"):
        a, b, _ = graph.edges[k]
        free, joint = (b, a) if deg[b] == 1 else (a, b)
        if lengths[k] <= max_length and deg[free] == 1 and deg[joint] >= 3:
            dropped.add(int(k))
            deg[joint] -= 1
    if not dropped:
        return graph, 0
    edges = tuple(e for k, e in enumerate(graph.edges) if k not in dropped)
    return SkeletonGraph(nodes=graph.nodes, edges=edges), len(dropped)


def _euler_rings(graph: SkeletonGraph, chains: Sequence[np.ndarray | None]) -> list[np.ndarray]:
    """One closed chain per connected part of the graph: every edge's fitted chain walked
    forth and back (a depth-first tour), so the ring encloses no area of its own."""
    incident: dict[int, list[int]] = {}
    for k, (a, b, _) in enumerate(graph.edges):
        if chains[k] is None:
            continue
        incident.setdefault(a, []).append(k)
        if b != a:
            incident.setdefault(b, []).append(k)
    used = [False] * len(graph.edges)
    rings = []
    for root in sorted(incident):
        if all(used[k] for k in incident[root]):
            continue
        parts: list[np.ndarray] = []
        stack: list[tuple[int, int]] = [(root, 0)]  # (node, next incident position)
        back: list[np.ndarray] = []
        while stack:
            v, pos = stack[-1]
            lst = incident.get(v, [])
            while pos < len(lst) and used[lst[pos]]:
                pos += 1
            if pos >= len(lst):
                stack.pop()
                if back:
                    parts.append(back.pop())
                continue
            stack[-1] = (v, pos + 1)
            k = lst[pos]
            used[k] = True
            a, b, _ = graph.edges[k]
            chain = chains[k]
            if chain is None:  # pragma: no cover - such edges are not incident to anything
                raise RuntimeError("edge without a fitted chain in the tour")
            fwd = chain if a == v else bz.reverse_chain(chain)
            other = b if a == v else a
            parts.append(fwd)
            back.append(bz.reverse_chain(fwd))
            stack.append((other, 0))
        if parts:
            ring = np.concatenate(parts, axis=0)
            gaps = np.abs(ring[1:, 0] - ring[:-1, 3]).max(initial=0.0)
            gaps = max(gaps, float(np.abs(ring[-1, 3] - ring[0, 0]).max()))
            if gaps > 1e-9:  # pragma: no cover - edges start and end exactly at their nodes
                raise RuntimeError(f"centre-line tour does not close (gap {gaps:.3g} px)")
            rings.append(ring)
    return rings


# ---------------------------------------------------------------------------------------
# potrace
# ---------------------------------------------------------------------------------------
def _potrace_chains(mask: np.ndarray) -> list[np.ndarray]:
    """Trace a bool mask ``(H, W)`` with potrace's default settings: one closed cubic chain
    per potrace curve, in pixel coordinates (x right, y down, pixel edges at integers);
    corner segments become two straight cubics."""
    return _potrace_chains_many([mask])[0]


def _potrace_chains_many(masks: list[np.ndarray]) -> list[list[np.ndarray]]:
    """:func:`_potrace_chains` of each mask (with potracer, traced together:
    :func:`semlayer.backends.fastpotrace.trace_many`)."""
    ms = [np.ascontiguousarray(mask, dtype=bool) for mask in masks]
    try:
        import potracecffi  # type: ignore[import-not-found]
    except ImportError:
        potracecffi = None
    found: list[list[np.ndarray]] = []
    if potracecffi is not None:  # pragma: no cover - not installed on the dev machine
        for m in ms:
            chains: list[np.ndarray] = []
            state = potracecffi.trace(m.astype(np.uint8))
            for path in potracecffi.iter_paths(state):
                cur = np.array(potracecffi.curve_start_point(path.curve), dtype=np.float64)
                segs = []
                for c in potracecffi.iter_curve(path.curve):
                    end = np.array(c.c2, dtype=np.float64)
                    if c.tag == potracecffi.CORNER:
                        v = np.array(c.c1, dtype=np.float64)
                        segs += [bz.line_cubic(cur, v), bz.line_cubic(v, end)]
                    else:
                        segs.append(np.stack([cur, np.array(c.c0), np.array(c.c1), end]))
                    cur = end
                if segs:
                    chains.append(np.array(segs))
            found.append(chains)
    else:
        from semlayer.backends.fastpotrace import trace_many  # potracer's result, faster

        for traced in trace_many(ms):
            chains = []
            for curve in traced:
                sp = curve.start_point
                cur = np.array([sp.x, sp.y], dtype=np.float64)
                segs = []
                for s in curve.segments:
                    end = np.array([s.end_point.x, s.end_point.y], dtype=np.float64)
                    if s.is_corner:
                        v = np.array([s.c.x, s.c.y], dtype=np.float64)
                        segs += [bz.line_cubic(cur, v), bz.line_cubic(v, end)]
                    else:
                        segs.append(np.stack([cur, [s.c1.x, s.c1.y], [s.c2.x, s.c2.y], end]))
                    cur = end
                if segs:
                    chains.append(np.array(segs, dtype=np.float64))
            found.append(chains)
    out = []
    for chains in found:
        kept = []
        for ch in chains:
            ch = ch.copy()
            ch[1:, 0] = ch[:-1, 3]
            ch[-1, 3] = ch[0, 0]
            keep = np.abs(ch - ch[:, :1]).max(axis=(1, 2)) > 0
            if keep.any():
                kept.append(ch[keep])
        out.append(kept)
    return out


def potrace_node_count(mask: np.ndarray) -> int:
    """Cubic segments potrace (default settings) makes of a bool mask: each corner counts
    two (its two straight sides), as in potrace's own SVG output.

    >>> m = np.zeros((20, 20), bool); m[5:15, 5:15] = True
    >>> potrace_node_count(m)
    8
    """
    return int(sum(len(c) for c in _potrace_chains(mask)))


NODE_CAP_PERIMETER = math.inf
"""Parts whose shape mask has at most this many pixel edges on its boundary are traced by
potrace at run time and redrawn with no more nodes than potrace's when they had more (see
:func:`cap_nodes`); the default traces every part, 0 turns the cap off. On
``cache/train6`` (SVG input, 370 cases, ``benchmarks/curve_reuse.py --node-cap``; parts with
at most potrace's nodes / fidelity / median vectorize time per icon, 2 jobs on 2 cores):

==============================================  ==========  =========  =========
cap                                             parts       fidelity   vectorize
==============================================  ==========  =========  =========
off                                             86.9 %      97.47 %    88 ms
300, potrace's outline                          92.0 %      97.38 %    99 ms
500, potrace's outline                          94.7 %      97.30 %    125 ms
800, potrace's outline                          95.8 %      97.25 %    150 ms
500, refit first                                94.8 %      97.38 %    125 ms
500 or dense (0.02), refit first                96.0 %      97.35 %    140 ms
every part, refit 0.25 / 0.5, potracer          98.7 %      97.21 %    311 ms
every part, refit 0.25 / 0.5                    98.7 %      97.21 %    212 ms
every part, refit 0.25 / 0.5 / 1 (default)      98.8 %      97.23 %    186 ms
==============================================  ==========  =========  =========

All but the first six rows and the "potracer" row trace with
:mod:`semlayer.backends.fastpotrace` (potracer's result in less than half its time; the
last row also with its faster polygon search). Under the default, the 33 of 2,723 parts
still over potrace's count are over only by the rings that draw pieces of undrawn ink
(:func:`semlayer.pipeline._undrawn_ink_layers`, ``undrawn_nodes`` in the stats): ink
outside the part's shape mask, which potrace's outline of that mask leaves undrawn."""

NODE_CAP_DENSITY = 0.02
"""With a finite ``max_perimeter``, larger parts are traced too when their path has at
least this many nodes per boundary edge of the shape mask (potrace's outlines, on
``cache/train6``, have about 0.01: a part twice as dense is likely to need more than
potrace). On ``cache/train6`` (same columns as for :data:`NODE_CAP_PERIMETER`, limit 500,
refit first): off 94.8 % / 97.38 % / 125 ms, 0.02 95.9 % / 97.35 % / 140 ms, 0.015 96.9 % /
97.31 % / 162 ms."""

CAP_REFIT_TOLERANCES: tuple[float, ...] = (0.25, 0.5, 1.0)
"""Before it gives a part potrace's outline, :func:`cap_nodes` redraws the part's own rings
with the fewest cubics within each of these distances (pixels) in turn
(:func:`semlayer.geometry.curve_reuse.refit_chains`), and keeps the first that needs no more
nodes than potrace. With every part capped, adding 1 px left 138 parts of ``cache/train6``
drawn as potrace draws them instead of 163, for a slightly better fit (see
:data:`NODE_CAP_PERIMETER`)."""


def boundary_edges(mask: np.ndarray) -> int:
    """Pixel edges between a ``True`` and a ``False`` pixel of a bool mask (outside counts
    ``False``): the length of its outline in pixels, as potrace walks it.

    >>> m = np.zeros((6, 6), bool); m[1:4, 1:3] = True
    >>> boundary_edges(m)
    10
    """
    m = np.pad(np.asarray(mask, dtype=bool), 1)
    return int(np.count_nonzero(m[1:] != m[:-1]) + np.count_nonzero(m[:, 1:] != m[:, :-1]))


def cap_applies(part: AmodalPart, path: VectorPath, *, max_perimeter: float, min_density: float = NODE_CAP_DENSITY) -> bool:
    """Whether :func:`cap_nodes` traces this part: a closed, stroked path and a shape mask
    with ink, within ``max_perimeter`` boundary edges or dense in nodes."""
    shape = part.shape
    if path.filled or not path.closed or shape is None or not shape.any():
        return False
    if math.isfinite(max_perimeter):
        edges = boundary_edges(shape)
        if edges > max_perimeter and path.node_count < min_density * edges:
            return False
    return True


def cap_nodes(
    drawing: Drawing,
    part: AmodalPart,
    path: VectorPath,
    *,
    max_perimeter: float,
    min_density: float = NODE_CAP_DENSITY,
    chains: list[np.ndarray] | None = None,
) -> VectorPath:
    """``path`` redrawn with at most the nodes potrace takes for the part's shape mask.

    Applies to closed, stroked paths of parts whose ``shape`` boundary has at most
    ``max_perimeter`` pixel edges (:func:`boundary_edges`; ``math.inf``: every part), or more
    but with at least ``min_density`` nodes per edge (potrace's time grows with the outline).
    A path with no more nodes than potrace's comes back
    as it was (with ``potrace_nodes`` in its stats). Otherwise its own rings are refitted
    within each of :data:`CAP_REFIT_TOLERANCES` in turn (the first that needs no more nodes
    is kept, ``refit_px`` in the stats; the outline still follows the curves it came from);
    failing that, potrace's outline is returned (``source`` ``"potrace"``, ``reused_share``
    0). Either way ``capped_from`` holds the original's node count and source. ``chains``:
    potrace's chains of ``part.shape`` when already traced (:func:`_potrace_chains_many`).
    """
    if not cap_applies(part, path, max_perimeter=max_perimeter, min_density=min_density):
        return path
    if chains is None:
        chains = _potrace_chains(part.shape)
    nodes = int(sum(len(c) for c in chains))
    if not chains or path.node_count <= nodes:
        return path if path.stats.get("potrace_nodes") is not None else VectorPath(
            path.subpaths, path.closed, {**path.stats, "potrace_nodes": nodes}, path.filled, path.open_subpaths
        )
    if CAP_REFIT_TOLERANCES and not path.open_subpaths:
        from semlayer.geometry.curve_reuse import refit_chains

        rings = [drawing.canvas.to_pixels(r.reshape(-1, 2)).reshape(r.shape) for r in path.subpaths]
        for tol in CAP_REFIT_TOLERANCES:
            refits = refit_chains(rings, [True] * len(rings), tolerance=tol)
            if sum(len(c) for c, _ in refits) <= nodes:
                user = tuple(_to_user(c, drawing, np.zeros(2)) for c, _ in refits)
                stats = {
                    **path.stats,
                    "capped_from": {"nodes": path.node_count, "source": path.stats.get("source")},
                    "refit_px": tol,
                    "nodes": int(sum(len(c) for c in user)),
                    "potrace_nodes": nodes,
                }
                return VectorPath(subpaths=user, closed=True, stats=stats)
    user = tuple(_to_user(c, drawing, np.zeros(2)) for c in chains)
    stats = {
        **path.stats,
        "backend": f"{path.stats.get('backend', 'fit')} (potrace: fewer nodes)",
        "source": "potrace",
        "capped_from": {"nodes": path.node_count, "source": path.stats.get("source")},
        "reused_share": 0.0,
        "extended_share": 0.0,
        "bridges": 0,
        "corners": 0,
        "seam_angle_deg": 0.0,
        "nodes": nodes,
        "potrace_nodes": nodes,
        "subpaths": len(user),
    }
    return VectorPath(subpaths=user, closed=True, stats=stats)


class PotraceVectorizer:
    """potrace on the part's shape mask (``potracecffi`` if importable, else ``potracer``).

    ``tolerance`` is accepted for the common constructor but potrace keeps its defaults
    (``turdsize`` 2, ``alphamax`` 1, ``opttolerance`` 0.2). Open strokes and parts whose
    shape is empty (too thin to have an inside) fall back to :class:`FitVectorizer`'s
    centre lines.
    """

    OPTIONS: tuple[str, ...] = ()
    """It takes no keyword options besides ``tolerance``."""

    def __init__(self, tolerance: float = DEFAULT_TOLERANCE, **options: Any) -> None:
        if options:
            raise ValueError(f"PotraceVectorizer takes no options, got {sorted(options)}")
        if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
            raise ValueError(f"tolerance must be a positive number of pixels, got {tolerance!r}")
        self.tolerance = float(tolerance)
        self._fallback = FitVectorizer(tolerance)

    def vectorize(self, drawing: Drawing, part: AmodalPart) -> VectorPath:
        """potrace's outline of the part's shape (``part.shape``, else the amodal region
        eroded by half the stroke width), in user units; ``part.outline`` is not used."""
        _check_part(drawing, part)
        if part.kind == "open":
            path = self._fallback.vectorize(drawing, part)
            return VectorPath(path.subpaths, path.closed, {**path.stats, "backend": "potrace (fit fallback)"})
        w = float(drawing.stroke_width)
        filled = part.kind == "thin"  # all ink: potrace's outline of the ink itself, filled
        if filled:
            shape = part.amodal
        else:
            shape = part.shape if part.shape is not None else shape_from_painted(part.amodal, w)
        chains = _potrace_chains(shape) if shape.any() else []
        if not chains:
            path = self._fallback.vectorize(drawing, part)
            return VectorPath(
                path.subpaths, path.closed, {**path.stats, "backend": "potrace (fit fallback)"}, filled=path.filled
            )
        user = tuple(_to_user(c, drawing, np.zeros(2)) for c in chains)
        nodes = int(sum(len(c) for c in user))
        stats = {"backend": "potrace", "nodes": nodes, "potrace_nodes": nodes, "subpaths": len(user)}
        return VectorPath(subpaths=user, closed=True, stats=stats, filled=filled)
