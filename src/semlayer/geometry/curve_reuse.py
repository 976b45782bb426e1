"""Curve reuse: a part's outline rebuilt from the input's own Bezier segments.

The paper's local curve surgery (supplement, "Curve Reuse"): where a completed outline runs
along the input's curves, those curves are kept, cut exactly at the parameters where the
contact starts and ends; only the stretches where it does not (hidden spans, bridged by the
completer) get new cubic bridges, G1 continuous at both ends.

Two steps, both in pixel coordinates (x right, y down, as :class:`semlayer.types.Canvas`):

1. :func:`reuse_candidates`: the curves an outline may reuse. A part's outline is a stroke's
   centre line. For stroked input (``paint="stroke"`` chains) that is the input path itself,
   reused as it is. For flattened line art (``paint="fill"`` chains: the two sides of every
   stroke as one compound fill) each side is offset by half the stroke width towards the
   ink. Flattening tools write a stroke's sides as many short quadratics (8 to 16 for a
   circle, each straying about 0.1 px from it), so consecutive segments that meet smoothly
   are first merged pairwise into single cubics wherever one stays within
   :data:`MERGE_TOLERANCE` of the segments it replaces (:func:`merge_segments`; 0 turns
   this off). Each segment is then offset (:func:`offset_toward`: the cubic with the exact
   offset's end points and end tangents, handle lengths fitted to it, halved exactly until
   within :data:`OFFSET_TOLERANCE`; exact for lines). Round joins and caps (arcs of radius
   ``w / 2`` around a centre-line vertex) collapse to a point and are dropped. The smooth
   runs of each offset chain are then redrawn with the fewest cubics that stay within
   :data:`REFIT_TOLERANCE` of it (:func:`refit_chain`, which may move knots where the
   pairwise merge cannot).
2. :func:`reuse_ring`: one closed outline ring (the completer's centre-line polyline) is
   matched against the candidates: vertices within :data:`MATCH_TOLERANCE` of a candidate,
   running the same way (up to :data:`MATCH_ANGLE_DEG`), form contact stretches; a greedy
   cover takes, at each step, the candidate that stays in contact longest. Each stretch
   becomes an exact sub-chain of its candidate (:func:`semlayer.geometry.bezier.subcurve`,
   reversed where the ring runs against it). Between stretches, in this order: ends that
   meet are joined; a candidate that runs on to the next stretch lends its own curves (a
   corner of the input, which the ring rounds); two ends whose tangent lines meet at a
   corner on the ink are extended to it (straight ends along themselves); anything else gets
   a G1 bridge that follows the ring's own points (one cubic, or a G1 chain fitted with
   both end tangents fixed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from semlayer.geometry import bezier as bz
from semlayer.geometry.svg_curves import CurveChain

# ---------------------------------------------------------------------------------------
# Tolerances (pixels unless stated)
# ---------------------------------------------------------------------------------------
OFFSET_TOLERANCE = 0.2
"""Largest deviation of an offset candidate cubic from the exact offset (checked at
:data:`OFFSET_SAMPLES` parameters). A tenth of the flattening tools' own error would halve
most arcs; on 40 tuning cases (``cache/tune6``) 0.02 / 0.1 / 0.2 px left 80 / 88 / 91 % of
the parts with at most potrace's nodes, at 98.9 % fidelity each time."""
OFFSET_MAX_DEPTH = 5
"""A segment is halved at most this many times to meet :data:`OFFSET_TOLERANCE`."""
OFFSET_SAMPLES = 9
COLLAPSE_FACTOR = 0.2
"""Offset segments whose speed factor ``1 - d * curvature`` falls below this anywhere are
dropped (a round join or cap around a centre-line vertex, or an offset past a cusp)."""
KNOT_SNAP = 0.1
"""Consecutive offset segments whose ends are at most this far apart are joined at the
midpoint; farther apart (a corner of the stroke's side), the candidate is cut there."""
MERGE_TOLERANCE = 0.15
"""Flattened input only: consecutive segments of a stroke's side are merged into one cubic
where it stays within this of all the input segments it replaces. Flattening tools write
circles as 8 to 16 quadratics that stray by about 0.1 px from the circle, so one cubic per
quarter circle is some 0.13 px from them. On the tuning set, 0 / 0.1 / 0.15 / 0.2 px gave
133 / 101 / 98 / 98 % of potrace's nodes at 98.3 / 98.2 / 98.2 / 98.1 % fidelity."""
REFIT_TOLERANCE = 0.1
"""Flattened input only: each offset candidate's smooth runs are redrawn with fewer cubics
(:func:`refit_chain`) where they stay within this of the offset (about the flattening
tools' own error). On ``cache/train6`` (SVG input) 0 / 0.05 / 0.1 px left 83.0 / 85.3 /
86.9 % of the parts with at most potrace's nodes (25,456 / 24,961 / 24,541 nodes in all),
at 97.51 / 97.49 / 97.47 % fidelity."""
MERGE_ANGLE_DEG = 3.0
"""Only segments meeting at a knot whose tangents agree to this angle are merged."""
MERGE_SAMPLES = 4
MERGE_ROUNDS = 3
"""Least-squares / Newton rounds of a merge fit at most (until the parameters move by
less than :data:`MERGE_PARAM_EPS`) ..."""
MERGE_PARAM_EPS = 1e-4
MERGE_CHECK_STEPS = 1
"""... and Newton steps before its distance to the samples is measured."""
"""Samples per segment in a merge's least-squares fit and check."""
MERGE_MAX_TURN_DEG = 100.0
"""Merged cubics turn at most this much."""
SIDE_PROBE = 1.5
"""Distance along the normal (at most ``w / 2``) at which the ink side of an edge is probed."""
SIDE_CONTRAST = 0.5
"""An edge is a stroke side when the coverage on its two sides differs by this much."""
STROKE_INK = 0.5
"""A stroked input curve is drawn where the rendered coverage at its centre line is at least
this (times the stroke width, for strokes under a pixel wide) ..."""
STROKE_INK_MARGIN = 1.0
"""... at its centre line and to either side of it up to this many pixels from the stroke's
edge (the whole band a drawn stroke paints) ..."""
STROKE_INK_GAP = 1.5
"""... and off the ink where it stays below that for more than this many pixels of its length:
for a curve under a ``clip-path`` or ``mask``, clipped away (or hidden under a white shape
above it: that cannot be told apart). Only the drawn stretches of such curves are
candidates, so that outlines do not reuse geometry the input cuts away."""
SAMPLE_SPACING = 1.0
SPEED_FLOOR = 0.25
"""Speeds ``|dB/dt|`` below this share of a segment's control polygon length count as this
when a ring vertex's parameter is estimated from its nearest sample (a zero-length handle
has speed 0 at its end)."""
"""Candidates are sampled about this densely for the nearest-neighbour search (distances
are then measured to the samples' tangent lines)."""
MATCH_TOLERANCE = 0.6
"""A ring vertex touches a candidate within this distance ..."""
MATCH_TOLERANCE_PER_WIDTH = 0.03
"""... plus this share of the stroke width ..."""
MATCH_ANGLE_DEG = 20.0
"""... where their directions agree to this angle."""
MATCH_HOLE = 2
MATCH_JUMP = 3.0
"""Consecutive vertices whose candidate positions differ by more than this many segments
are not one contact stretch."""
"""Misses of up to this many vertices inside a contact stretch are ignored."""
MIN_PIECE = 3.0
"""Contact stretches shorter than this (ring arc length) are not reused ..."""
MIN_PIECE_PER_WIDTH = 0.25
"""... nor shorter than this share of the stroke width."""
JOIN_DISTANCE = 0.5
"""Stretch ends closer than this are joined at their midpoint (no bridge); each end, with
its handle, moves by at most half of it. Ends that miss each other by a fraction of a pixel
(two candidates cut where they meet) used to get a sliver bridge: at 0.15 px, 228 of the
dev benchmark's ring segments (SVG input) had a control polygon under 0.5 px, at 0.5 px 3.
On ``cache/tune6`` (SVG) 0.15 / 0.5 / 1.0 px gave 4,832 / 4,792 / 4,770 nodes, 1.33 / 1.26 /
1.21 bridges per part, fidelity 98.66 / 98.66 / 98.65 %, reused share and the share of
parts at most at potrace's nodes (90.5 %) unchanged."""
OVERLAP_JOIN = 0.5
"""Overlapping stretches (the next begins behind the end of this one, running alongside)
are cut back and joined when their ends are then at most this far apart."""
KNOT_SNAP_LENGTH = 2.0
"""A stretch's cut within this arc length of a knot of its candidate moves to the knot.
Flattening splits a stroke's sides where other strokes meet them, so a contact stretch
that ends at a junction ends a pixel or so from a knot; cutting there would leave a sliver
segment. On 50 ``cache/tune2`` cases 0.05 / 2 / 3 px left 81.0 / 84.5 / 84.5 % of the
parts with at most potrace's nodes, at 97.9 % fidelity each time."""
MIN_SEGMENT = 0.05
"""Cuts within this arc length of a knot move to the knot (no sliver segments)."""
CONTINUE_FACTOR = 1.5
"""A candidate runs on to the next stretch when the way along it is at most this times the
ring's way between the stretches, plus a stroke width ..."""
CONTINUE_DEVIATION = 0.5
"""... and the ring's points there stay within this share of the stroke width (plus the
match tolerance) of it."""
CORNER_MIN_TURN_DEG = 20.0
"""Tangent lines meeting at less of a turn are not a corner."""
CORNER_REACH = 2.5
"""Corner extensions are at most this many stroke widths (plus the gap) long."""
CORNER_TOLERANCE = 0.75
"""The ring's points within this of the two extensions: the completer drew that corner."""
MEET_REACH = 0.5
"""Curves continued to a corner must cross within this many stroke widths of the
tangent lines' corner ..."""
MEET_MAX_PARAM = 1.0
"""... and within this parameter range beyond their ends."""
MEET_NEWTON_STEPS = 12
CORNER_INK = 0.5
"""An extension corner on ink at least this dark is a corner of the drawing (the ring,
built from the face's outline, rounds it by up to ``w/2 (1/sin(angle/2) - 1)``)."""
BRIDGE_TOLERANCE = 1.2
"""A single G1 cubic bridges a gap when the ring's points lie within this of it ...
(pixels; the ring is the completer's estimate of a hidden outline. Measured on the tuning
cases, 0.5 -> 1.2 with :data:`COMPACT_TOLERANCE` 0.3 -> 0.8: parts at or under potrace's
node count 86.1 -> 90.1 %, fidelity and the amodal scores unchanged to 0.02 points.)"""
BRIDGE_TOLERANCE_PER_WIDTH = 0.05
"""... plus this share of the stroke width; else it is split (see :func:`_bridge`)."""
BRIDGE_MAX_DEPTH = 4
"""A bridge is split at most this many times (16 cubics at most)."""
TANGENT_STEP = 2
"""Ring tangents are centred differences over this many vertices on each side."""
PROJECT_NEWTON_STEPS = 4
DISTANCE_SAMPLES = 16
"""Samples per cubic when distances to curves are measured (tolerance checks)."""
COMPACT_TOLERANCE = 0.8
"""Consecutive bridge cubics are merged into one where it stays within this of them."""
COLLINEAR_TOLERANCE = 0.02
"""Consecutive straight segments whose shared end lies within this of the line through
their outer ends are one line."""

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


# ---------------------------------------------------------------------------------------
# Candidates
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Candidates:
    """Curves that outlines may reuse: chains of cubics in pixels, with samples for the
    nearest-neighbour search.

    ``chains[c]`` is ``(n_c, 4, 2)``; consecutive segments share end points exactly and a
    closed chain ends where it starts. ``offsets[c]``: the signed distance (along the input
    curve's normal ``(-t_y, t_x)``) chain ``c`` was offset by (0: the input's own curve).
    Sample ``s`` lies on chain ``sample_chain[s]`` at position ``sample_u[s]`` (segment index
    plus parameter), with unit tangent ``sample_tangent[s]``.
    """

    chains: tuple[np.ndarray, ...]
    closed: tuple[bool, ...]
    offsets: tuple[float, ...]
    sources: tuple[int, ...]
    """Index of the input chain each candidate derives from."""
    sample_xy: np.ndarray
    sample_tangent: np.ndarray
    sample_chain: np.ndarray
    sample_u: np.ndarray
    sample_speed: np.ndarray
    """``|dB/du|`` at each sample (pixels per unit of position)."""
    max_error: float = 0.0
    """Largest deviation found of an offset candidate from the exact offset (merges
    included)."""
    input_segments: int = 0
    """Input segments the candidates derive from (after dropping collapsed ones)."""
    _grid: dict = field(default_factory=dict, repr=False, compare=False)

    def __len__(self) -> int:
        return len(self.chains)

    def near(self, points: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """All (point, sample) pairs closer than ``radius``: index arrays ``(P,)`` into
        ``points`` ``(M, 2)`` and into the samples (a uniform grid of ``radius`` cells, built
        on first use for that radius)."""
        pts = np.asarray(points, dtype=np.float64)
        if len(self.sample_xy) == 0 or len(pts) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        key = round(float(radius), 9)
        if key not in self._grid:
            self._grid[key] = _Grid(self.sample_xy, float(radius))
        return self._grid[key].pairs(pts, float(radius))


class _Grid:
    """Points binned in square cells of a given size (a dense table of cell starts and
    counts), for fixed-radius neighbour queries."""

    def __init__(self, xy: np.ndarray, cell: float) -> None:
        self.cell = cell
        self.xy = xy
        ij = np.floor(xy / cell).astype(np.int64)
        # Two empty cells of margin: any query cell next to a filled one has all its
        # eight neighbours in the table.
        self.lo = ij.min(axis=0) - 2
        self.dims = ij.max(axis=0) - self.lo + 3
        flat = self._flat(ij)
        self.order = np.argsort(flat, kind="stable")
        size = int(self.dims[0] * self.dims[1])
        self.count = np.bincount(flat, minlength=size)
        self.start = np.cumsum(self.count) - self.count

    def _flat(self, ij: np.ndarray) -> np.ndarray:
        rel = ij - self.lo
        return rel[:, 0] * self.dims[1] + rel[:, 1]

    def pairs(self, pts: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        ij = np.floor(pts / self.cell).astype(np.int64)
        inside = np.all((ij >= self.lo + 1) & (ij < self.lo + self.dims - 1), axis=1)
        base = self._flat(np.where(inside[:, None], ij, self.lo + 1))
        qs, ss = [], []
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                cell = base + dx * self.dims[1] + dy
                count = np.where(inside, self.count[cell], 0)
                total = int(count.sum())
                if total == 0:
                    continue
                q = np.repeat(np.arange(len(pts)), count)
                offs = np.arange(total) - np.repeat(np.cumsum(count) - count, count)
                qs.append(q)
                ss.append(self.order[np.repeat(self.start[cell], count) + offs])
        if not qs:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        q = np.concatenate(qs)
        si = np.concatenate(ss)
        d = pts[q] - self.xy[si]
        close = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] <= radius * radius
        return q[close], si[close]


def reuse_candidates(
    chains: tuple[CurveChain, ...] | list[CurveChain],
    *,
    stroke_width: float,
    coverage: np.ndarray | None = None,
    merge_tolerance: float | None = None,
) -> Candidates:
    """The candidate reuse curves of a drawing's input chains (already in pixels).

    ``chains``: :class:`~semlayer.geometry.svg_curves.CurveChain` in pixel coordinates.
    Stroked chains are their own candidates; those of clipped or masked shapes only where
    they are drawn (with ``coverage``: :func:`drawn_stretches`). Fill chains (flattened
    strokes) are offset by ``stroke_width / 2`` towards the ink, read from ``coverage``
    (float ``(H, W)`` in [0, 1], the rendered drawing) at :data:`SIDE_PROBE` px on either
    side of each segment; without ``coverage`` fill chains give no candidates. Segments whose two sides do not differ
    (inside the ink or outside it) are not stroke sides and are left out.
    ``merge_tolerance``: see :func:`merge_segments` (default :data:`MERGE_TOLERANCE`; 0 keeps
    the input's segments).

    >>> from semlayer.geometry.svg_curves import CurveChain
    >>> line = bz.line_cubic(np.array([0., 5.]), np.array([9., 5.]))[None]
    >>> cand = reuse_candidates([CurveChain(line, False, "stroke", 2.0, np.array([True]), 0)], stroke_width=2.0)
    >>> len(cand), bool(np.array_equal(cand.chains[0], line))
    (1, True)
    """
    if not (isinstance(stroke_width, (int, float)) and math.isfinite(stroke_width) and stroke_width > 0):
        raise ValueError(f"stroke_width must be positive, got {stroke_width!r}")
    if merge_tolerance is None:
        merge_tolerance = MERGE_TOLERANCE
    if not (isinstance(merge_tolerance, (int, float)) and math.isfinite(merge_tolerance) and merge_tolerance >= 0):
        raise ValueError(f"merge_tolerance must be >= 0, got {merge_tolerance!r}")
    if coverage is not None:
        coverage = np.asarray(coverage, dtype=np.float64)
        if coverage.ndim != 2:
            raise ValueError(f"coverage must be (H, W), got shape {coverage.shape}")
    half = 0.5 * float(stroke_width)
    out: list[tuple[np.ndarray, bool, float, int, float]] = []
    n_input = 0
    # Fill chains: every segment's ink side, then all offsets in one batch.
    fills = [(k, ch) for k, ch in enumerate(chains) if ch.paint == "fill"]
    # Stroked chains: the input's centre lines themselves, where the input draws them.
    for k, chain in enumerate(chains):
        if chain.paint == "stroke":
            curves = np.asarray(chain.curves, dtype=np.float64)
            n_input += len(curves)
            if coverage is None or not chain.clipped:
                # Unclipped: all of it is the shape's, the stretches hidden under white faces
                # above it too (the input's own record of what is hidden).
                out.append((curves.copy(), bool(chain.closed), 0.0, k, 0.0))
                continue
            sw = float(chain.stroke_width)
            level = STROKE_INK * min(1.0, sw)
            reach = max(0.0, 0.5 * sw - STROKE_INK_MARGIN)
            for piece, closed in drawn_stretches(curves, bool(chain.closed), coverage, level=level, reach=reach):
                out.append((piece, closed, 0.0, k, 0.0))
    if fills and coverage is not None:
        # Same-side runs of every fill chain, laid end to end: (segments, lines, run id).
        run_segs, run_lines, run_id, runs = [], [], [], []
        for k, ch in fills:
            curves = np.asarray(ch.curves, dtype=np.float64)
            side = ink_side(curves, coverage, probe=min(SIDE_PROBE, half))
            for lo, hi, sign in _side_runs(side, closed=ch.closed):
                idx = np.arange(lo, hi) % len(curves)
                run_segs.append(curves[idx])
                run_lines.append(np.asarray(ch.lines, dtype=bool)[idx])
                run_id.append(np.full(len(idx), len(runs)))
                runs.append((k, sign, bool(ch.closed) and hi - lo == len(curves)))
        if runs:
            segs = np.concatenate(run_segs)
            lines = np.concatenate(run_lines)
            group = np.concatenate(run_id)
            err = np.zeros(len(segs))
            if merge_tolerance > 0:
                segs, lines, group, err = merge_segments(segs, lines, group, tolerance=merge_tolerance)
            signs = np.array([r[1] for r in runs], dtype=np.float64)
            offset = offset_toward(segs, lines, signs[group] * half)
            n_input += int(np.count_nonzero(offset.kept))
            bounds = np.searchsorted(group, np.arange(len(runs) + 1))
            linked = []
            for r, (k, sign, whole) in enumerate(runs):
                lo, hi = int(bounds[r]), int(bounds[r + 1])
                e_in = float(err[lo:hi].max()) if hi > lo else 0.0
                for piece, closed, e in _link(offset, lo, hi, whole):
                    linked.append((piece, closed, float(sign * half), k, e + e_in))
            if merge_tolerance > 0 and linked:
                refits = refit_chains(
                    [li[0] for li in linked], [li[1] for li in linked], tolerance=min(merge_tolerance, REFIT_TOLERANCE)
                )
                linked = [(c, li[1], li[2], li[3], li[4] + e) for li, (c, e) in zip(linked, refits)]
            out += linked
    xy, tan, cid, uu, speed = _sample([o[0] for o in out])
    return Candidates(
        chains=tuple(o[0] for o in out),
        closed=tuple(o[1] for o in out),
        offsets=tuple(o[2] for o in out),
        sources=tuple(o[3] for o in out),
        sample_xy=xy,
        sample_tangent=tan,
        sample_chain=cid,
        sample_u=uu,
        sample_speed=speed,
        max_error=max((o[4] for o in out), default=0.0),
        input_segments=n_input,
    )


def drawn_stretches(
    curves: np.ndarray,
    closed: bool,
    coverage: np.ndarray,
    *,
    level: float = STROKE_INK,
    gap: float = STROKE_INK_GAP,
    reach: float = 0.0,
) -> list[tuple[np.ndarray, bool]]:
    """The stretches of a chain ``(N, 4, 2)`` (pixels) that lie on the ink: where
    ``coverage`` (``(H, W)`` in [0, 1]) reaches ``level`` at the curve and ``reach`` pixels
    to either side of it (a stroke's band: half its width less a pixel). Runs off the ink longer
    than ``gap`` pixels are cut out exactly (at sample positions :data:`SAMPLE_SPACING`
    apart); shorter ones are kept. Returns ``(piece, closed)`` pairs: the whole chain when it
    is all drawn, nothing when none of it is.

    >>> cov = np.zeros((10, 20)); cov[:, :10] = 1.0          # ink on the left half only
    >>> seg = bz.line_cubic(np.array([2., 5.]), np.array([18., 5.]))[None]
    >>> [(round(float(p[0, 0, 0]), 1), round(float(p[-1, 3, 0]), 1)) for p, _ in drawn_stretches(seg, False, cov)]
    [(2.0, 10.0)]
    """
    c = np.asarray(curves, dtype=np.float64)
    xy, tan, _, uu, _ = _sample([c])
    on = _bilinear(coverage, xy) >= level
    if reach > 0:  # the stroke's band, not only its centre line
        normal = np.stack([-tan[:, 1], tan[:, 0]], axis=1) * reach
        on &= (_bilinear(coverage, xy + normal) >= level) & (_bilinear(coverage, xy - normal) >= level)
    if on.all():
        return [(c.copy(), closed)]
    if not on.any():
        return []
    n = len(on)
    if closed:  # start where an off run starts: then no run wraps around the end
        first = int(np.flatnonzero(~on & np.roll(on, 1))[0])
        order = np.roll(np.arange(n), -first)
    else:
        order = np.arange(n)
    xy, uu, on = xy[order], uu[order], on[order].copy()
    step = np.hypot(*np.diff(xy, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    # Off runs [lo, hi) between drawn samples less than ``gap`` apart count as drawn.
    edges = np.flatnonzero(np.diff(np.concatenate([[1], on.astype(np.int8), [1]])))
    for lo, hi in zip(edges[::2], edges[1::2]):
        if hi == n or (lo == 0 and not closed):
            continue  # an open chain's ends stay cut (a closed one, rotated, has none)
        before = arc[lo - 1] if lo > 0 else -float(np.hypot(*(xy[0] - xy[-1])))
        if arc[hi] - before <= gap:
            on[lo:hi] = True
    pieces: list[tuple[np.ndarray, bool]] = []
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(np.int8), [0]])))
    for lo, hi in zip(edges[::2], edges[1::2]):  # drawn runs [lo, hi)
        length = arc[hi - 1] - arc[lo]
        if length <= max(gap, MIN_PIECE):
            continue
        piece = _span(c, closed, float(uu[lo]), float(uu[hi - 1]), True)
        if piece is None or not len(piece):
            continue
        if closed and np.array_equal(piece[0, 0], piece[-1, 3]):
            continue  # both ends snapped to one knot: the span became the whole ring
        pieces.append((piece, False))
    return pieces


def ink_side(curves: np.ndarray, coverage: np.ndarray, *, probe: float) -> np.ndarray:
    """Which side of each segment is ink: ``+1`` (along the normal ``(-t_y, t_x)``, right of
    travel with y down), ``-1``, or ``0`` (no clear stroke side). ``curves``: ``(N, 4, 2)``
    pixels; ``coverage``: ``(H, W)`` in [0, 1], probed ``probe`` px on either side at
    parameters 1/4, 1/2 and 3/4 (averaged). Returns int8 ``(N,)``.

    >>> cov = np.zeros((10, 10)); cov[5:, :] = 1.0          # ink below y = 5
    >>> seg = bz.line_cubic(np.array([0., 5.]), np.array([9., 5.]))[None]
    >>> ink_side(seg, cov, probe=1.5).tolist()               # normal (0, 1) points down
    [1]
    """
    c, _ = bz._batch(curves)
    t = np.array([0.25, 0.5, 0.75])
    p = _eval(c, t)  # (N, 3, 2)
    n = _normals(c, t)
    diff = (_bilinear(coverage, p + probe * n) - _bilinear(coverage, p - probe * n)).mean(axis=1)
    out = np.zeros(len(c), dtype=np.int8)
    out[diff >= SIDE_CONTRAST] = 1
    out[diff <= -SIDE_CONTRAST] = -1
    return out


@dataclass(frozen=True)
class OffsetPieces:
    """Offset cubics of a batch of segments: ``curves[j]`` is a piece of segment
    ``segment[j]`` starting at parameter ``start[j]`` of it (pieces sorted by segment, then
    start); ``kept[i]``: segment ``i`` has pieces (it did not collapse)."""

    curves: np.ndarray
    segment: np.ndarray
    start: np.ndarray
    error: np.ndarray
    kept: np.ndarray


def offset_toward(curves: np.ndarray, lines: np.ndarray, distance: float | np.ndarray) -> OffsetPieces:
    """Offset cubics ``(N, 4, 2)`` by ``distance`` (scalar or ``(N,)``) along their normals
    ``(-t_y, t_x)``.

    Each segment becomes one or more cubics with the exact offset's end points and end
    tangents (those of ``B'(t) (1 - d curvature(t))``), handle lengths fitted by least
    squares to the exact offset (lines are translated exactly; a circular arc's offset is
    its scaled copy, up to the arc's own error), halved exactly (de Casteljau) until
    the deviation from the exact offset at :data:`OFFSET_SAMPLES` parameters is within
    :data:`OFFSET_TOLERANCE` (at most :data:`OFFSET_MAX_DEPTH` times). ``lines``: ``(N,)``
    bool, straight segments (translated). Segments whose offset collapses anywhere
    (:data:`COLLAPSE_FACTOR`: a round join or cap, a cusp) or whose derivative vanishes
    give no pieces.

    >>> k = 4 / 3 * (math.sqrt(2) - 1)
    >>> quarter = np.array([[[10., 0.], [10., 10 * k], [10 * k, 10.], [0., 10.]]])
    >>> off = offset_toward(quarter, np.array([False]), -2.0)  # the normal points inwards
    >>> bool(np.abs(off.curves[0] - quarter[0] * 1.2).max() < 1e-3), len(off.curves)
    (True, 1)
    """
    c, _ = bz._batch(curves)
    ln = np.asarray(lines, dtype=bool).ravel()
    if ln.shape != (len(c),):
        raise ValueError(f"lines must be ({len(c)},), got {ln.shape}")
    dist = np.broadcast_to(np.asarray(distance, dtype=np.float64), (len(c),))
    if not np.all(np.isfinite(dist)):
        raise ValueError("distance must be finite")
    dead = np.zeros(len(c), dtype=bool)
    idx = np.arange(len(c))
    segs = c
    depth = np.zeros(len(c), dtype=np.int64)
    where = np.zeros(len(c))
    done: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = []
    while len(idx):
        off, err, factor = _hermite_offset(segs, dist[idx], ln[idx] & (depth == 0))
        collapsed = (factor < COLLAPSE_FACTOR) | ~np.isfinite(err)
        dead[idx[collapsed]] = True  # any collapsed part drops the whole segment
        need = ~collapsed & (err > OFFSET_TOLERANCE) & (depth < OFFSET_MAX_DEPTH)
        fin = ~collapsed & ~need
        done.append((off[fin], idx[fin], where[fin], err[fin]))
        if not need.any():
            break
        left, right = bz.split_at(segs[need], 0.5)
        half = 0.5 ** (depth[need] + 1)
        idx = np.repeat(idx[need], 2)
        segs = np.stack([left, right], axis=1).reshape(-1, 4, 2)
        depth = np.repeat(depth[need] + 1, 2)
        where = np.stack([where[need], where[need] + half], axis=1).reshape(-1)
        alive = ~dead[idx]
        idx, segs, depth, where = idx[alive], segs[alive], depth[alive], where[alive]
    curves_out = np.concatenate([d[0] for d in done]) if done else np.zeros((0, 4, 2))
    seg_out = np.concatenate([d[1] for d in done]) if done else np.zeros(0, np.int64)
    start_out = np.concatenate([d[2] for d in done]) if done else np.zeros(0)
    err_out = np.concatenate([d[3] for d in done]) if done else np.zeros(0)
    keep = ~dead[seg_out]
    curves_out, seg_out, start_out, err_out = curves_out[keep], seg_out[keep], start_out[keep], err_out[keep]
    order = np.lexsort((start_out, seg_out))
    curves_out, seg_out, start_out, err_out = curves_out[order], seg_out[order], start_out[order], err_out[order]
    # Pieces of one segment share their knots exactly (the midpoint of the two ends).
    same = seg_out[1:] == seg_out[:-1]
    if same.any():
        j = np.flatnonzero(same)
        mid = 0.5 * (curves_out[j, 3] + curves_out[j + 1, 0])
        curves_out[j, 2] += mid - curves_out[j, 3]
        curves_out[j + 1, 1] += mid - curves_out[j + 1, 0]
        curves_out[j, 3] = mid
        curves_out[j + 1, 0] = mid
    kept = np.zeros(len(c), dtype=bool)
    kept[seg_out] = True
    return OffsetPieces(curves=curves_out, segment=seg_out, start=start_out, error=err_out, kept=kept)


def _hermite_offset(segs: np.ndarray, d: np.ndarray, straight: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hermite offset cubics ``(N, 4, 2)`` by ``d`` ``(N,)``, their deviation from the exact
    offset ``(N,)`` (inf where the derivative vanishes) and least speed factor ``(N,)``."""
    ts = np.linspace(0.0, 1.0, OFFSET_SAMPLES)
    p = _eval(segs, ts)  # (N, S, 2)
    d1 = _deriv(segs, ts)
    d2 = _deriv(segs, ts, order=2)
    speed = np.hypot(d1[..., 0], d1[..., 1])
    size = np.abs(segs - segs[:, :1]).max(axis=(1, 2))
    good = speed > 1e-9 * np.maximum(size, 1.0)[:, None]
    safe = np.where(good, speed, 1.0)
    tan = d1 / safe[..., None]
    kappa = (d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]) / safe**3
    nrm = np.stack([-tan[..., 1], tan[..., 0]], axis=-1)
    dd = d[:, None]
    factor = np.where(good, 1.0 - dd * kappa, -np.inf)
    factor = np.where(straight[:, None], 1.0, factor)
    exact = p + dd[..., None] * nrm
    o = np.empty_like(segs)
    o[:, 0] = exact[:, 0]
    o[:, 3] = exact[:, -1]
    f0 = np.where(np.isfinite(factor[:, 0]), factor[:, 0], 0.0)[:, None]  # vanishing
    f1 = np.where(np.isfinite(factor[:, -1]), factor[:, -1], 0.0)[:, None]  # derivative: err = inf
    o[:, 1] = o[:, 0] + f0 * (segs[:, 1] - segs[:, 0])
    o[:, 2] = o[:, 3] + f1 * (segs[:, 2] - segs[:, 3])
    # Handle lengths by least squares against the exact offset (same parameters): exact
    # for a scaled copy (a circular arc's offset), never worse than the Hermite guess.
    h0 = o[:, 1] - o[:, 0]
    h3 = o[:, 3] - o[:, 2]
    n0 = np.hypot(h0[:, 0], h0[:, 1])
    n3 = np.hypot(h3[:, 0], h3[:, 1])
    fine = (n0 > 1e-12) & (n3 > 1e-12) & ~straight
    if fine.any():
        t0 = h0[fine] / n0[fine, None]
        t3 = h3[fine] / n3[fine, None]
        alpha, beta = _handles(o[fine, 0], t0, o[fine, 3], t3, exact[fine], np.broadcast_to(ts, (int(fine.sum()), len(ts))))
        good_ls = np.isfinite(alpha) & np.isfinite(beta) & (alpha > 0) & (beta > 0)
        rows = np.flatnonzero(fine)[good_ls]
        o[rows, 1] = o[rows, 0] + alpha[good_ls, None] * t0[good_ls]
        o[rows, 2] = o[rows, 3] - beta[good_ls, None] * t3[good_ls]
    if np.any(straight):  # lines: an exact translation (control points keep their thirds)
        o[straight] = segs[straight] + (d[straight, None] * nrm[straight, 0])[:, None, :]
    approx = _eval(np.where(np.isfinite(o), o, 0.0), ts)
    err = np.hypot(*(approx - exact).transpose(2, 0, 1)).max(axis=1)
    err = np.where(good.all(axis=1), err, np.inf)
    err = np.where(straight, 0.0, err)
    return o, err, factor.min(axis=1)


def _side_runs(side: np.ndarray, *, closed: bool) -> list[tuple[int, int, int]]:
    """Maximal runs ``(lo, hi, sign)`` of equal non-zero ``side`` (``hi`` exclusive; it may
    exceed ``len(side)`` for a run that wraps a closed chain)."""
    n = len(side)
    if n == 0:
        return []
    if np.all(side == side[0]):
        return [(0, n, int(side[0]))] if side[0] != 0 else []
    if closed:
        starts = np.flatnonzero(side != np.roll(side, 1))
    else:
        starts = np.concatenate([[0], np.flatnonzero(np.diff(side) != 0) + 1])
    runs = []
    for j, lo in enumerate(starts):
        hi = starts[j + 1] if j + 1 < len(starts) else (starts[0] + n if closed else n)
        s = int(side[lo % n])
        if s != 0:
            runs.append((int(lo), int(hi), s))
    return runs


def _link(offset: OffsetPieces, lo: int, hi: int, whole: bool) -> list[tuple[np.ndarray, bool, float]]:
    """Candidate chains from the offset pieces of the consecutive segments ``lo .. hi - 1``:
    pieces are joined where they meet (within :data:`KNOT_SNAP`) and cut apart where they do
    not or a segment collapsed. ``whole``: the segments are all of a closed chain."""
    p0, p1 = np.searchsorted(offset.segment, [lo, hi])
    if p1 <= p0:
        return []
    cur = offset.curves[p0:p1]
    seg = offset.segment[p0:p1]
    err = offset.error[p0:p1]
    gap = np.hypot(*(cur[1:, 0] - cur[:-1, 3]).T)
    brk = (seg[1:] != seg[:-1]) & ((seg[1:] != seg[:-1] + 1) | (gap > KNOT_SNAP))
    starts = np.concatenate([[0], np.flatnonzero(brk) + 1])
    ends = np.concatenate([starts[1:], [len(cur)]])
    runs = [(int(a), int(b)) for a, b in zip(starts, ends)]
    closes = False
    if whole and seg[0] == lo and seg[-1] == hi - 1:
        meet = np.hypot(*(cur[-1, 3] - cur[0, 0])) <= KNOT_SNAP
        if meet and len(runs) == 1 and offset.kept[lo:hi].all():
            closes = True
        elif meet and len(runs) > 1:
            first = runs.pop(0)
            runs[-1] = (runs[-1][0], runs[-1][1] + first[1])  # wraps: indices mod len
    out = []
    n = len(cur)
    for a, b in runs:
        idx = np.arange(a, b) % n
        out.append((_snap_knots(cur[idx], closed=closes), closes, float(err[idx].max())))
    return out


def _snap_knots(chain: np.ndarray, *, closed: bool) -> np.ndarray:
    """Consecutive segments made to share end points exactly (the midpoint of the two ends;
    the neighbouring handles move with them, keeping their directions)."""
    c = chain.copy()
    n = len(c)
    if n == 0:
        return c
    j = np.arange(n if closed else n - 1)
    nxt = (j + 1) % n
    mid = 0.5 * (c[j, 3] + c[nxt, 0])
    c[j, 2] += mid - c[j, 3]
    c[nxt, 1] += mid - c[nxt, 0]
    c[j, 3] = mid
    c[nxt, 0] = mid
    return c


def refit_chain(chain: np.ndarray, *, closed: bool, tolerance: float = MERGE_TOLERANCE) -> tuple[np.ndarray, float]:
    """The fewest cubics that draw each smooth run of a chain ``(n, 4, 2)`` (consecutive
    segments sharing end points; ``closed``: its end is its start) within ``tolerance`` of it.

    A run is a maximal stretch of curved segments meeting at knots whose tangents agree to
    :data:`MERGE_ANGLE_DEG`; straight segments (:data:`STRAIGHT_TOLERANCE`) and corners end
    runs and are kept as they are. A run's pieces may start and end at its knots and at
    :data:`REFIT_STEPS` equal parameter steps of each segment. A piece within one segment
    is its exact sub-curve; a piece across knots, turning at most
    :data:`MERGE_MAX_TURN_DEG`, becomes one cubic with the run's own points and tangents at
    its ends (G1 where the run was), its handles fitted by least squares (starting from a
    circular arc's, then :data:`REFIT_ROUNDS` rounds of parameter correction). Every such
    piece is screened at :data:`REFIT_SCREEN_SAMPLES` points; dynamic programming finds the
    fewest pieces (ties: the least deviation) from the run's start to its end (a closed run:
    from each knot once round); the pieces it chose are checked at
    :data:`REFIT_PIECE_SAMPLES` points and back, and a failing one is ruled out and the
    search repeated (:data:`REFIT_RETRIES` times). Only fewer cubics than the run had
    replace it. Unlike :func:`merge_segments`, which only joins neighbours pairwise, this
    moves knots: the four segments of a round cap made of unequal arcs become two. A closed
    chain that changed may come back rotated (it then starts at a corner or a straight
    segment); one that did not is returned as it was. Returns the chain and the largest
    deviation.

    >>> k = 4 / 3 * (math.sqrt(2) - 1)
    >>> q = np.array([[1., 0.], [1., k], [k, 1.], [0., 1.]]) * 20
    >>> thirds = bz.split_at_many(q, np.array([0.3, 0.55]))
    >>> c, err = refit_chain(thirds, closed=False, tolerance=0.05)
    >>> len(c), bool(err < 0.05), bool(np.allclose(c[0, [0, 3]], q[[0, 3]]))
    (1, True, True)
    """
    ((c, err),) = refit_chains([chain], [closed], tolerance=tolerance)
    return c, err


def refit_chains(
    chains: list[np.ndarray], closed: list[bool], *, tolerance: float = MERGE_TOLERANCE
) -> list[tuple[np.ndarray, float]]:
    """:func:`refit_chain` of many chains at once (their pieces are fitted in one batch)."""
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be >= 0, got {tolerance!r}")
    prepared = []
    runs: list[tuple[np.ndarray, bool]] = []
    for chain, cl in zip(chains, closed):
        c = np.array(chain, dtype=np.float64)
        if c.ndim != 3 or c.shape[1:] != (4, 2):
            raise ValueError(f"chain must be (n, 4, 2), got {c.shape}")
        if len(c) < 2 or tolerance == 0:
            prepared.append((c, None))
            continue
        c, bounds, whole = _smooth_runs(c, bool(cl))
        ids = []
        for lo, hi in bounds:
            if hi - lo >= 2:
                ids.append(len(runs))
                runs.append((c[lo:hi], whole))
            else:
                ids.append(None)
        prepared.append((c, (bounds, ids)))
    fitted = _refit_runs(runs, tolerance) if runs else []
    out = []
    for chain, cl, (c, info) in zip(chains, closed, prepared):
        if info is None or not any(i is not None and fitted[i][0] is not None for i in info[1]):
            out.append((np.array(chain, dtype=np.float64), 0.0))
            continue
        pieces, worst = [], 0.0
        for (lo, hi), i in zip(*info):
            if i is not None and fitted[i][0] is not None:
                pieces.append(fitted[i][0])
                worst = max(worst, fitted[i][1])
            else:
                pieces.append(c[lo:hi])
        res = np.concatenate(pieces)
        res[1:, 0] = res[:-1, 3]
        if cl:
            res[-1, 3] = res[0, 0]
        out.append((res, worst))
    return out


def _smooth_runs(c: np.ndarray, closed: bool) -> tuple[np.ndarray, list[tuple[int, int]], bool]:
    """A chain's runs (see :func:`refit_chain`): the chain (a closed one rotated to start
    after a corner or a straight segment, if it has one), the runs' segment ranges, and
    whether the chain is one closed run."""
    n = len(c)
    lines = _straight(c)
    cos_max = math.cos(math.radians(MERGE_ANGLE_DEG))
    te, ts = _end_tangents(c, at_end=True), _end_tangents(c, at_end=False)
    knot = np.arange(n)  # knot i joins segment i to segment i + 1 (mod n)
    smooth = ((te * ts[(knot + 1) % n]).sum(axis=1) >= cos_max) & ~lines & ~lines[(knot + 1) % n]
    whole = False
    if closed:
        if smooth.all():
            whole = True
        else:
            start = (int(np.flatnonzero(~smooth)[0]) + 1) % n
            c, smooth = np.roll(c, -start, axis=0), np.roll(smooth, -start)
    smooth = smooth[: n - 1]
    bounds = []
    a = 0
    while a < n:
        b = a + 1
        while b < n and smooth[b - 1]:
            b += 1
        bounds.append((a, b))
        a = b
    return c, bounds, whole


STRAIGHT_TOLERANCE = 0.01
"""A cubic whose handles lie within this of its chord (pixels) is straight for
:func:`refit_chain` (an offset line, whose handles moved with its snapped ends)."""


def _straight(c: np.ndarray) -> np.ndarray:
    """``(N,)``: cubics ``(N, 4, 2)`` whose handles lie on their chord, between its ends."""
    p0, p3 = c[:, 0], c[:, 3]
    d = p3 - p0
    n = np.hypot(d[:, 0], d[:, 1])
    safe = np.maximum(n, 1e-300)[:, None]
    out = n > 1e-9
    for h in (c[:, 1], c[:, 2]):
        r = h - p0
        cross = np.abs(d[:, 0] * r[:, 1] - d[:, 1] * r[:, 0]) / safe[:, 0]
        along = (r * d).sum(axis=1) / safe[:, 0]
        out &= (cross <= STRAIGHT_TOLERANCE) & (along >= -STRAIGHT_TOLERANCE) & (along <= n + STRAIGHT_TOLERANCE)
    return out


REFIT_SAMPLES = 12
"""Points per segment at which :func:`refit_chain` measures a run's turning."""
REFIT_PIECE_SAMPLES = 24
"""Points per piece that a chosen piece's cubic is fitted to and checked at (and 4 times as
many on the piece, as a polyline, for the check from the cubic back to the piece)."""
REFIT_ROUNDS = 5
"""Least-squares / Newton rounds of the pieces' fits in :func:`refit_chain`."""


REFIT_STEPS = 2
"""Steps per segment at whose ends :func:`refit_chain` may cut (its knots and its middle).
On 31 ``cache/train6`` icons (every 12th, SVG input), 2 / 3 / 4 steps gave 2,061 / 2,068 /
2,046 nodes (2,133 without the refit) for 20.5 / 26.3 / 42.1 ms of refitting per icon (one
run each, one after the other)."""
REFIT_SCREEN_SAMPLES = 8
"""Points per span at which every possible piece is first screened ..."""
REFIT_RETRIES = 4
"""... and times the fewest pieces are sought again when a chosen piece fails the close
check (:data:`REFIT_PIECE_SAMPLES` points, and back)."""


def _refit_runs(runs: list[tuple[np.ndarray, bool]], tolerance: float) -> list[tuple[np.ndarray | None, float]]:
    """Fewer cubics for smooth runs ``(m, 4, 2)`` (``True``: the run is a whole closed
    chain), see :func:`refit_chain`: per run the new chain and its largest deviation, or
    ``(None, 0)`` where no fewer cubics do. Every possible piece of every run is screened
    in one batch; the pieces chosen are checked closely, again in one batch."""
    h = REFIT_STEPS
    max_turn = math.radians(MERGE_MAX_TURN_DEG)
    t = np.linspace(0.0, 1.0, REFIT_SAMPLES + 1)
    works, infos = [], []
    offset = 0
    span_lo, span_hi, span_run, span_a, span_b = [], [], [], [], []
    for r, (run, closed) in enumerate(runs):
        m = len(run)
        work = np.concatenate([run, run]) if closed else run
        n_pos = (2 * m if closed else m) * h + 1
        grid = np.arange(n_pos) / h  # cut positions on ``work``
        d1 = _deriv(work, t)
        ang = np.arctan2(d1[..., 1], d1[..., 0])
        dang = np.abs((np.diff(ang, axis=1) + np.pi) % (2 * np.pi) - np.pi)  # an S-bend counts both ways
        cum = np.concatenate([[0.0], np.cumsum(dang.ravel())])
        cum_pos = np.concatenate([(np.arange(len(work))[:, None] + t[None, :-1]).ravel(), [float(len(work))]])
        turn_at = np.interp(grid, cum_pos, cum)
        span = m * h  # a closed run's pieces start in its first copy and end within one turn
        a_idx, b_idx = np.triu_indices(n_pos, k=1)
        keep = (b_idx - a_idx <= span) & (turn_at[b_idx] - turn_at[a_idx] <= max_turn)
        keep &= a_idx // h < (b_idx + h - 1) // h - 1  # crosses a knot (else: an exact sub-curve)
        if closed:
            keep &= a_idx < span
        a_idx, b_idx = a_idx[keep], b_idx[keep]
        works.append(work)
        infos.append((m, closed, n_pos, grid, span, offset))
        span_lo.append(offset + grid[a_idx])
        span_hi.append(offset + grid[b_idx])
        span_run.append(np.full(len(a_idx), r))
        span_a.append(a_idx)
        span_b.append(b_idx)
        offset += len(work)
    big = np.concatenate(works)
    lo_all, hi_all = np.concatenate(span_lo), np.concatenate(span_hi)
    run_all, a_all, b_all = np.concatenate(span_run), np.concatenate(span_a), np.concatenate(span_b)
    out: list[tuple[np.ndarray | None, float]] = [(None, 0.0)] * len(runs)
    if not len(lo_all):
        return out
    _, err = _fit_spans(big, lo_all, hi_all, REFIT_SCREEN_SAMPLES)
    good = err <= tolerance
    tables = []
    for r, (m, closed, n_pos, grid, span, off) in enumerate(infos):
        sel = good & (run_all == r)
        ok = np.zeros((n_pos, n_pos), dtype=bool)
        err_of = np.full((n_pos, n_pos), np.inf)
        ok[a_all[sel], b_all[sel]] = True
        err_of[a_all[sel], b_all[sel]] = err[sel]
        pos = np.arange(n_pos)
        exact = (pos[:, None] < pos[None, :]) & (pos[:, None] // h >= (pos[None, :] + h - 1) // h - 1)
        ok |= exact
        err_of[exact] = 0.0
        tables.append([ok, err_of, exact, {}, sel.any()])
    pending = [r for r in range(len(runs)) if tables[r][4]]
    chosen: dict[int, tuple[int, float, list[tuple[int, int]]]] = {}
    for _ in range(REFIT_RETRIES):
        if not pending:
            break
        checks = []  # (run, a, b) of fitted pieces to check closely
        for r in pending:
            m, closed, n_pos, grid, span, off = infos[r]
            ok, err_of, exact, fits, _ = tables[r]
            best = None
            for s0 in ([j * h for j in range(m)] if closed else [0]):
                path = _fewest_pieces(ok, err_of, s0, s0 + span if closed else n_pos - 1)
                if path is None:
                    continue
                worst = max(float(err_of[a, b]) for a, b in path)
                if best is None or (len(path), worst) < (best[0], best[1]):
                    best = (len(path), worst, path)
            if best is None or best[0] >= m:
                chosen.pop(r, None)
                continue
            chosen[r] = best
            checks += [(r, a, b) for a, b in best[2] if not exact[a, b] and (a, b) not in fits]
        failed = set()
        if checks:
            lo = np.array([infos[r][5] + infos[r][3][a] for r, a, _ in checks])
            hi = np.array([infos[r][5] + infos[r][3][b] for r, _, b in checks])
            fine, e = _fit_spans(big, lo, hi, REFIT_PIECE_SAMPLES)
            for k, (r, a, b) in enumerate(checks):
                ek = float(e[k])
                if ek <= tolerance:
                    ek = max(ek, _back_error(big, float(lo[k]), float(hi[k]), fine[k]))
                ok, err_of, _, fits, _ = tables[r]
                if ek > tolerance:
                    ok[a, b] = False
                    failed.add(r)
                else:
                    fits[(a, b)] = fine[k]
                    err_of[a, b] = ek
        pending = sorted(failed)
    for r, best in chosen.items():
        if r in pending:  # still failing after the retries
            continue
        m, closed, n_pos, grid, span, off = infos[r]
        _, err_of, exact, fits, _ = tables[r]
        work, run = works[r], runs[r][0]
        segs = []
        for a, b in best[2]:
            if (a, b) in fits:
                segs.append(fits[(a, b)])
            else:
                i = a // h
                lo, hi = grid[a] - i, grid[b] - i
                segs.append(work[i] if (lo == 0.0 and hi == 1.0) else _sub(work[i], lo, hi))
        seg = np.array(segs)
        seg[1:, 0] = seg[:-1, 3]
        if closed:
            seg[-1, 3] = seg[0, 0]
        else:
            seg[0, 0], seg[-1, 3] = run[0, 0], run[-1, 3]
        out[r] = (seg, max(float(err_of[a, b]) for a, b in best[2]))
    return out


def _back_error(run: np.ndarray, lo: float, hi: float, seg: np.ndarray) -> float:
    """Largest distance of a cubic's points (:data:`REFIT_PIECE_SAMPLES`) from the span
    ``lo .. hi`` of a chain, measured on the span as a polyline four times as fine."""
    dense = _run_points(run, lo + (hi - lo) * np.linspace(0.0, 1.0, 4 * REFIT_PIECE_SAMPLES + 1))
    back = _eval(seg[None], np.linspace(0.0, 1.0, REFIT_PIECE_SAMPLES + 1)[1:-1])[0]
    return float(_polyline_distance(back, dense).max())


def _fewest_pieces(ok: np.ndarray, err: np.ndarray, start: int, end: int) -> list[tuple[int, int]] | None:
    """The fewest consecutive pieces ``(a, b)`` with ``ok[a, b]`` from ``start`` to ``end``
    (ties: the least largest ``err``), by dynamic programming over the cut positions."""
    n = end - start + 1
    count = np.full(n, np.inf)
    worst = np.full(n, np.inf)
    prev = np.full(n, -1, dtype=np.int64)
    count[0], worst[0] = 0.0, 0.0
    for j in range(1, n):
        b = start + j
        src = np.flatnonzero(ok[start : b, b])
        if not len(src):
            continue
        c = count[src] + 1.0
        w = np.maximum(worst[src], err[start + src, b])
        order = np.lexsort((w, c))
        k = src[order[0]]
        if np.isfinite(c[order[0]]):
            count[j], worst[j], prev[j] = c[order[0]], w[order[0]], k
    if not np.isfinite(count[-1]):
        return None
    path = []
    j = n - 1
    while j > 0:
        i = int(prev[j])
        path.append((start + i, start + j))
        j = i
    return path[::-1]


def _fit_spans(run: np.ndarray, lo: np.ndarray, hi: np.ndarray, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """One cubic per span ``lo[i] .. hi[i]`` of a chain (positions: segment plus parameter)
    with the chain's points and tangents at both ends, handles fitted by least squares to
    ``samples`` points of the span; and the largest distance of those points from it
    ``(P,)`` (inf where no cubic with forward handles fits)."""
    p = len(lo)
    s_fit = np.linspace(0.0, 1.0, samples + 1)
    q = _run_points(run, lo[:, None] + (hi - lo)[:, None] * s_fit[None])  # (P, S + 1, 2)
    chord = np.hypot(*np.diff(q, axis=1).transpose(2, 0, 1))
    tot = np.maximum(chord.sum(axis=1), 1e-12)
    v = (np.cumsum(chord, axis=1) / tot[:, None])[:, :-1]
    inner = q[:, 1:-1]
    p0, p3 = q[:, 0], q[:, -1]
    t0 = _run_tangents(run, lo, at_end=False)
    t3 = _run_tangents(run, hi, at_end=True)
    # Start from the circular arc's handles (4/3 tan(turn / 4) of the radius), the points'
    # parameters projected onto that cubic: most spans are near arcs.
    turn = np.arccos(np.clip((t0 * t3).sum(axis=1), -1.0, 1.0))
    gap = np.hypot(*(p3 - p0).T)
    arc_h = np.where(turn > 1e-3, 4.0 / 3.0 * np.tan(turn / 4.0) * gap / np.maximum(2.0 * np.sin(turn / 2.0), 1e-12), gap / 3.0)
    seg = np.stack([p0, p0 + arc_h[:, None] * t0, p3 - arc_h[:, None] * t3, p3], axis=1)
    v = np.clip(_newton(seg, inner, v), 0.0, 1.0)
    bad = np.zeros(p, dtype=bool)
    for _ in range(REFIT_ROUNDS):
        alpha, beta = _handles(p0, t0, p3, t3, inner, v)
        bad |= ~(np.isfinite(alpha) & np.isfinite(beta) & (alpha > 0) & (beta > 0) & (alpha < 2 * tot) & (beta < 2 * tot))
        alpha = np.where(bad, gap / 3.0, alpha)
        beta = np.where(bad, gap / 3.0, beta)
        seg = np.stack([p0, p0 + alpha[:, None] * t0, p3 - beta[:, None] * t3, p3], axis=1)
        v = np.clip(_newton(seg, inner, v), 0.0, 1.0)
    for _ in range(2):  # the points' feet on the final cubics
        v = np.clip(_newton(seg, inner, v), 0.0, 1.0)
    err = np.hypot(*(_eval_rows(seg, v) - inner).transpose(2, 0, 1)).max(axis=1)
    err = np.where(bad, np.inf, err)
    return seg, err


def _run_points(run: np.ndarray, where: np.ndarray) -> np.ndarray:
    """Points of a chain ``(m, 4, 2)`` at positions ``where`` (segment index plus parameter,
    shape ``(..., S)`` within ``[0, m]``): shape ``where.shape + (2,)``. The last point of
    each row is taken from the segment before it where it is a knot, so that a row ending
    where one of several chains laid end to end ends stays on that chain."""
    w = np.asarray(where, dtype=np.float64)
    i = np.floor(w).astype(np.int64)
    last = np.zeros(w.shape, dtype=bool)
    last[..., -1] = True
    i = np.where(last & (w == i) & (i > 0), i - 1, i)
    i = np.clip(i, 0, len(run) - 1)
    return _point_rows(run[i.ravel()], np.clip(w - i, 0.0, 1.0).ravel()).reshape(w.shape + (2,))


def _run_tangents(run: np.ndarray, where: np.ndarray, *, at_end: bool) -> np.ndarray:
    """Unit tangents ``(P, 2)`` of a chain at positions ``where`` ``(P,)``; at a knot, that of
    the segment before it (``at_end``) or after it."""
    w = np.asarray(where, dtype=np.float64)
    i = np.floor(w).astype(np.int64)
    if at_end:
        i = np.where((w == i) & (i > 0), i - 1, i)
    i = np.clip(i, 0, len(run) - 1)
    t = np.clip(w - i, 0.0, 1.0)
    c = run[i]
    mt = 1.0 - t
    d = 3.0 * ((mt * mt)[:, None] * (c[:, 1] - c[:, 0]) + (2 * mt * t)[:, None] * (c[:, 2] - c[:, 1]) + (t * t)[:, None] * (c[:, 3] - c[:, 2]))
    n = np.hypot(d[:, 0], d[:, 1])
    ends = np.where(t >= 0.5, 1, 0)
    fallback = np.where(ends[:, None] == 1, _end_tangents(c, at_end=True), _end_tangents(c, at_end=False))
    small = n <= 1e-9 * np.maximum(np.abs(c - c[:, :1]).max(axis=(1, 2)), 1.0)
    return np.where(small[:, None], fallback, d / np.maximum(n, 1e-300)[:, None])


def merge_segments(
    curves: np.ndarray,
    lines: np.ndarray,
    group: np.ndarray,
    *,
    tolerance: float = MERGE_TOLERANCE,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Fewer cubics for consecutive segments ``(N, 4, 2)`` (chains laid end to end, chain
    ``group[i]`` for segment ``i``, sorted): neighbours of one group that meet smoothly
    (:data:`MERGE_ANGLE_DEG`) are replaced, pair by pair and level by level, by the single
    cubic through their outer end points with their outer end tangents (handle lengths by
    least squares, Newton reparametrisation) wherever it stays within ``tolerance`` of all
    the original segments it replaces (:data:`MERGE_SAMPLES` samples each). ``lines``:
    ``(N,)`` straight segments (collinear lines become one line). Returns
    ``(curves, lines, group, error)`` of the merged segments, ``error[i]`` the largest
    sampled distance of segment ``i`` from the originals it replaces.

    >>> k = 4 / 3 * (math.sqrt(2) - 1)
    >>> q = np.array([[1., 0.], [1., k], [k, 1.], [0., 1.]]) * 50
    >>> halves = np.stack(bz.split_at(q, 0.5))
    >>> c, ln, g, err = merge_segments(halves, np.zeros(2, bool), np.zeros(2, int), tolerance=0.01)
    >>> c.shape, bool(np.abs(c[0] - q).max() < 1e-6)
    ((1, 4, 2), True)
    """
    c = np.array(curves, dtype=np.float64)
    if c.ndim != 3 or c.shape[1:] != (4, 2):
        raise ValueError(f"curves must be (N, 4, 2), got {c.shape}")
    ln = np.asarray(lines, dtype=bool).ravel().copy()
    g = np.asarray(group).ravel().copy()
    if ln.shape != (len(c),) or g.shape != (len(c),):
        raise ValueError(f"lines and group must be ({len(c)},), got {ln.shape} and {g.shape}")
    if not (math.isfinite(tolerance) and tolerance >= 0):
        raise ValueError(f"tolerance must be >= 0, got {tolerance!r}")
    u = np.arange(1, MERGE_SAMPLES + 1) / MERGE_SAMPLES
    orig_pts = _eval(c, u)  # (N, S, 2), the last sample is the end point
    orig_len = _lengths(c)
    first = np.arange(len(c))  # originals first[i] .. last[i] make segment i
    last = first.copy()
    err = np.zeros(len(c))
    cos_max = math.cos(math.radians(MERGE_ANGLE_DEG))
    changed = np.ones(len(c), dtype=bool)  # pairs of unchanged segments failed before
    while len(c) >= 2:
        a, b = c[:-1], c[1:]
        smooth = (g[:-1] == g[1:]) & (changed[:-1] | changed[1:])
        smooth &= (_end_tangents(a, at_end=True) * _end_tangents(b, at_end=False)).sum(axis=1) >= cos_max
        j = np.flatnonzero(smooth)
        if not len(j):
            break
        fit, fit_err = _merge_fit(a[j], b[j], first[j], last[j + 1], orig_pts, orig_len)
        ok = fit_err <= tolerance
        if not ok.any():
            break
        j, fit, fit_err = j[ok], fit[ok], fit_err[ok]
        # Non-overlapping merges: every other pair of each run of adjacent mergeable pairs.
        new_run = np.concatenate([[True], np.diff(j) != 1])
        run_start = np.maximum.accumulate(np.where(new_run, np.arange(len(j)), 0))
        pick = (np.arange(len(j)) - run_start) % 2 == 0
        j, fit, fit_err = j[pick], fit[pick], fit_err[pick]
        both_lines = ln[j] & ln[j + 1]
        c[j] = fit
        err[j] = fit_err
        last[j] = last[j + 1]
        ln[j] = both_lines & np.array([_is_line(f) for f in fit], dtype=bool)
        changed = np.zeros(len(c), dtype=bool)
        changed[j] = True
        keep = np.ones(len(c), dtype=bool)
        keep[j + 1] = False
        c, ln, g, err, changed, first, last = c[keep], ln[keep], g[keep], err[keep], changed[keep], first[keep], last[keep]
    return c, ln, g, err


def _merge_fit(
    a: np.ndarray, b: np.ndarray, o0: np.ndarray, o1: np.ndarray, orig_pts: np.ndarray, orig_len: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One cubic per pair ``a[i]``, ``b[i]`` (consecutive, ``(P, 4, 2)`` each) from the start
    of ``a`` to the end of ``b`` with their outer tangents, fitted to the samples of the
    original segments ``o0[i] .. o1[i]``; and its largest distance to them ``(P,)`` (inf when
    no sensible cubic exists)."""
    p = len(a)
    s = orig_pts.shape[1]
    count = o1 - o0 + 1
    lmax = int(count.max())
    idx = np.minimum(o0[:, None] + np.arange(lmax)[None], o1[:, None])  # (P, L)
    valid = np.arange(lmax)[None] < count[:, None]
    q = orig_pts[idx].reshape(p, lmax * s, 2)
    wts = np.repeat(valid, s, axis=1).astype(np.float64)
    seg_len = np.where(valid, orig_len[idx], 0.0)
    start = np.cumsum(seg_len, axis=1) - seg_len
    tot = np.maximum(seg_len.sum(axis=1), 1e-300)
    u = np.arange(1, s + 1) / s
    v = ((start[:, :, None] + seg_len[:, :, None] * u[None, None]) / tot[:, None, None]).reshape(p, lmax * s)
    v = np.clip(v, 0.0, 1.0)
    p0, p3 = a[:, 0], b[:, 3]
    t0 = _end_tangents(a, at_end=False)
    t3 = _end_tangents(b, at_end=True)
    chord = np.hypot(*(p3 - p0).T)
    # Start from the cubic that the two would be halves of (split at their length ratio):
    # its handles are theirs stretched; project the samples onto it first.
    la = _lengths(a)
    tau = np.clip(la / tot, 0.05, 0.95)
    alpha0 = np.hypot(*(a[:, 1] - a[:, 0]).T) / tau
    beta0 = np.hypot(*(b[:, 3] - b[:, 2]).T) / (1.0 - tau)
    seg = np.stack([p0, p0 + alpha0[:, None] * t0, p3 - beta0[:, None] * t3, p3], axis=1)
    v = _newton(seg, q, v)
    for _ in range(MERGE_ROUNDS):
        alpha, beta = _handles(p0, t0, p3, t3, q, v, wts)
        bad = ~(np.isfinite(alpha) & np.isfinite(beta)) | (alpha <= 0) | (beta <= 0) | (alpha > 2 * tot) | (beta > 2 * tot)
        alpha = np.where(bad, chord / 3.0, alpha)
        beta = np.where(bad, chord / 3.0, beta)
        seg = np.stack([p0, p0 + alpha[:, None] * t0, p3 - beta[:, None] * t3, p3], axis=1)
        v_new = _newton(seg, q, v)
        done = float(np.abs(v_new - v).max()) < MERGE_PARAM_EPS
        v = v_new
        if done:
            break
    for _ in range(MERGE_CHECK_STEPS):  # the samples' feet on the final cubic
        v = _newton(seg, q, v)
    diff = _eval_rows(seg, v) - q
    err = np.where(wts > 0, np.hypot(diff[..., 0], diff[..., 1]), 0.0).max(axis=1)
    turn = np.degrees(np.arccos(np.clip((t0 * t3).sum(axis=1), -1.0, 1.0)))
    err = np.where(turn > MERGE_MAX_TURN_DEG, np.inf, err)
    return seg, err


def _handles(p0, t0, p3, t3, q, v, wts=None) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares handle lengths ``(P,)`` of cubics with fixed ends ``p0``, ``p3`` and
    unit end tangents ``t0``, ``t3`` (``(P, 2)``) through points ``q`` ``(P, S, 2)`` at
    parameters ``v`` ``(P, S)`` (optional weights ``(P, S)``)."""
    mt = 1.0 - v
    b0, b1, b2, b3 = mt**3, 3 * mt * mt * v, 3 * mt * v * v, v**3
    if wts is not None:
        b1w, b2w = b1 * wts, b2 * wts
    else:
        b1w, b2w = b1, b2
    base = (b0 + b1)[..., None] * p0[:, None] + (b2 + b3)[..., None] * p3[:, None]
    r = q - base
    a1 = b1[..., None] * t0[:, None]
    a2 = -b2[..., None] * t3[:, None]
    a1w = b1w[..., None] * t0[:, None]
    a2w = -b2w[..., None] * t3[:, None]
    c11 = (a1w * a1).sum(axis=(1, 2))
    c12 = (a1w * a2).sum(axis=(1, 2))
    c22 = (a2w * a2).sum(axis=(1, 2))
    x1 = (a1w * r).sum(axis=(1, 2))
    x2 = (a2w * r).sum(axis=(1, 2))
    det = c11 * c22 - c12 * c12
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha = (x1 * c22 - x2 * c12) / det
        beta = (c11 * x2 - c12 * x1) / det
    return alpha, beta


def _end_tangents(c: np.ndarray, *, at_end: bool) -> np.ndarray:
    """Unit directions of travel ``(N, 2)`` at the start or end of cubics ``(N, 4, 2)`` (the
    first non-zero of the handle, the next control point, the chord)."""
    if at_end:
        cands = (c[:, 3] - c[:, 2], c[:, 3] - c[:, 1], c[:, 3] - c[:, 0])
    else:
        cands = (c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], c[:, 3] - c[:, 0])
    d = cands[-1]
    for v in cands[-2::-1]:
        d = np.where((np.hypot(v[:, 0], v[:, 1]) > 1e-12)[:, None], v, d)
    n = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
    return d / n[:, None]


def _bern(t: np.ndarray) -> np.ndarray:
    """Cubic Bernstein basis ``(M, 4)``."""
    mt = 1.0 - t
    return np.stack([mt * mt * mt, 3.0 * mt * mt * t, 3.0 * mt * t * t, t * t * t], axis=1)


def _eval(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cubics ``(N, 4, 2)`` at parameters ``(M,)``: ``(N, M, 2)``."""
    b = _bern(t)
    return (b[None, :, :, None] * c[:, None, :, :]).sum(axis=2)


def _deriv(c: np.ndarray, t: np.ndarray, order: int = 1) -> np.ndarray:
    """First or second derivatives of cubics ``(N, 4, 2)`` at ``(M,)``: ``(N, M, 2)``."""
    mt = 1.0 - t
    if order == 1:
        d = 3.0 * np.diff(c, axis=1)
        b = np.stack([mt * mt, 2.0 * mt * t, t * t], axis=1)
    else:
        d = 6.0 * np.diff(c, n=2, axis=1)
        b = np.stack([mt, t], axis=1)
    return (b[None, :, :, None] * d[:, None, :, :]).sum(axis=2)


def _sub(seg: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """The exact piece of one cubic ``(4, 2)`` between parameters ``lo`` and ``hi``
    (blossoms; the end points are exact at 0 and 1)."""

    def blossom(u1: float, u2: float, u3: float) -> np.ndarray:
        a = (1.0 - u1) * seg[:3] + u1 * seg[1:]
        b = (1.0 - u2) * a[:2] + u2 * a[1:]
        return (1.0 - u3) * b[0] + u3 * b[1]

    return np.stack([blossom(lo, lo, lo), blossom(lo, lo, hi), blossom(lo, hi, hi), blossom(hi, hi, hi)])


def _eval_rows(seg: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``seg[i]`` evaluated at its own parameters ``v[i]``: ``(P, S, 2)``."""
    mt = 1.0 - v
    return (
        (mt**3)[..., None] * seg[:, None, 0]
        + (3 * mt * mt * v)[..., None] * seg[:, None, 1]
        + (3 * mt * v * v)[..., None] * seg[:, None, 2]
        + (v**3)[..., None] * seg[:, None, 3]
    )


def _newton(seg: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """One Newton step of each parameter towards the foot of its point."""
    mt = 1.0 - v
    pt = _eval_rows(seg, v)
    d1c = 3.0 * np.diff(seg, axis=1)[:, None]  # (P, 1, 3, 2)
    d1 = (mt * mt)[..., None] * d1c[:, :, 0] + (2 * mt * v)[..., None] * d1c[:, :, 1] + (v * v)[..., None] * d1c[:, :, 2]
    d2c = 6.0 * np.diff(seg, n=2, axis=1)[:, None]
    d2 = mt[..., None] * d2c[:, :, 0] + v[..., None] * d2c[:, :, 1]
    diff = pt - q
    num = (diff * d1).sum(axis=-1)
    den = (d1 * d1).sum(axis=-1) + (diff * d2).sum(axis=-1)
    step = np.where(np.abs(den) > 1e-12, num / np.where(np.abs(den) > 1e-12, den, 1.0), 0.0)
    return np.clip(v - step, 0.0, 1.0)


def _lengths(curves: np.ndarray) -> np.ndarray:
    """Arc lengths ``(N,)`` of cubics ``(N, 4, 2)`` (8-point Gauss-Legendre, 2 panels)."""
    c = np.asarray(curves, dtype=np.float64).reshape(-1, 4, 2)
    t = np.concatenate([(_GL_X + 1.0) / 4.0, (_GL_X + 3.0) / 4.0])
    wts = np.concatenate([_GL_W, _GL_W]) / 4.0
    d = _deriv(c, t)
    return (np.hypot(d[..., 0], d[..., 1]) * wts).sum(axis=1)


def _sample(chains: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Samples about :data:`SAMPLE_SPACING` apart on every chain: points ``(S, 2)``, unit
    tangents ``(S, 2)``, chain index ``(S,)``, chain position ``(S,)`` and speed
    ``|dB/du|`` ``(S,)``."""
    if not chains:
        z = np.zeros((0, 2))
        return z, z.copy(), np.zeros(0, np.int64), np.zeros(0), np.zeros(0)
    segs = np.concatenate(chains)
    cid = np.concatenate([np.full(len(ch), k, dtype=np.int64) for k, ch in enumerate(chains)])
    sidx = np.concatenate([np.arange(len(ch)) for ch in chains])
    poly = np.hypot(*np.diff(segs, axis=1).transpose(2, 0, 1)).sum(axis=1)
    counts = np.maximum(2, np.ceil(poly / SAMPLE_SPACING).astype(np.int64) + 1)
    seg_of = np.repeat(np.arange(len(segs)), counts)
    starts = np.cumsum(counts) - counts
    t = (np.arange(len(seg_of)) - starts[seg_of]) / (counts[seg_of] - 1.0)
    cc = segs[seg_of]
    mt = 1.0 - t
    xy = np.einsum("sk,skd->sd", np.stack([mt**3, 3 * mt * mt * t, 3 * mt * t * t, t**3], axis=1), cc)
    der = np.einsum("sk,skd->sd", np.stack([mt * mt, 2 * mt * t, t * t], axis=1), 3.0 * np.diff(cc, axis=1))
    norm = np.hypot(der[:, 0], der[:, 1])
    # Where the derivative (nearly) vanishes, at a handle of zero length, a foot's position is
    # estimated with a floor on the speed (a fraction of the segment's polygon length), so
    # that it stays near its sample, and the tangent is the curve's limit direction there.
    speed = np.maximum(norm, np.maximum(SPEED_FLOOR * poly[seg_of], 1e-9))
    der = np.where((norm > 1e-12)[:, None], der, _limit_tangents(cc, t))
    tan = der / np.maximum(np.hypot(der[:, 0], der[:, 1]), 1e-300)[:, None]
    return xy, tan, cid[seg_of], sidx[seg_of] + t, speed


def _limit_tangents(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Directions ``(S, 2)`` of cubics ``(S, 4, 2)`` where their derivative vanishes: at
    ``t < 1/2`` the first control point away from the start, at ``t >= 1/2`` the end away
    from the last one that differs (zero for a cubic that is one point)."""
    start = c[:, 1:] - c[:, :1]  # p1 - p0, p2 - p0, p3 - p0
    end = c[:, 3:] - c[:, 2::-1]  # p3 - p2, p3 - p1, p3 - p0
    pick = lambda d: d[np.arange(len(d)), np.argmax(np.abs(d).max(axis=2) > 1e-12, axis=1)]  # noqa: E731
    return np.where((t < 0.5)[:, None], pick(start), pick(end))


def _normals(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Unit normals ``(N, M, 2)``; the chord's normal where the derivative vanishes."""
    d1 = _deriv(c, t)
    norm = np.hypot(d1[..., 0], d1[..., 1])
    chord = np.broadcast_to((c[:, 3] - c[:, 0])[:, None, :], d1.shape)
    d1 = np.where((norm > 1e-12)[..., None], d1, chord)
    tg = d1 / np.maximum(np.hypot(d1[..., 0], d1[..., 1]), 1e-300)[..., None]
    return np.stack([-tg[..., 1], tg[..., 0]], axis=-1)


def _bilinear(image: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` ``(H, W)`` at pixel points ``(..., 2)`` (pixel centres
    at ``i + 0.5``; zero outside)."""
    from scipy.ndimage import map_coordinates

    flat = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    vals = map_coordinates(image, [flat[:, 1] - 0.5, flat[:, 0] - 0.5], order=1, mode="constant", cval=0.0)
    return vals.reshape(np.shape(pts)[:-1])


# ---------------------------------------------------------------------------------------
# Ring surgery
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RingReuse:
    """One outline ring rebuilt from candidates: a closed chain and where it came from."""

    curves: np.ndarray
    """``(K, 4, 2)`` closed chain in pixels, in the ring's direction of travel."""
    reused: np.ndarray
    """``(K,)`` bool: the segment is a piece of a candidate (exact, up to the end points of
    joins, which move by at most :data:`JOIN_DISTANCE` / 2, and in-line extensions)."""
    pieces: tuple[tuple[int, float, float, bool], ...]
    """``(candidate, u_start, u_end, forward)`` of every reused stretch in ring order
    (positions: segment index plus parameter on the candidate)."""
    bridges: int
    """New cubics made for gaps (bridges and corner extensions)."""
    corners: int
    reused_length: float
    """Length of the candidate pieces (pixels), extensions excluded."""
    extended_length: float
    """Length by which straight pieces were extended along themselves to corners."""
    total_length: float
    seam_angle: float = 0.0
    """Largest turn (degrees) of the tangent where a bridge meets a reused piece (0: G1).
    Corners (extensions to where two ends' tangent lines meet) are not counted."""

    @property
    def reused_share(self) -> float:
        return self.reused_length / self.total_length if self.total_length > 0 else 0.0


@dataclass
class _Piece:
    chain: int
    forward: bool
    i0: int  # first ring vertex (rotated index)
    i1: int  # last ring vertex
    u0: float
    u1: float
    segs: np.ndarray | None = None
    extended: float = 0.0  # length added by in-line corner extensions


def reuse_ring(
    ring: np.ndarray,
    candidates: Candidates,
    *,
    stroke_width: float,
    coverage: np.ndarray | None = None,
) -> RingReuse | None:
    """Rebuild one closed outline ring ``(N, 2)`` (pixels, each vertex once, about a pixel
    apart, as :class:`semlayer.types.AmodalPart.outline`) from ``candidates`` (see the module
    docstring). ``coverage`` (``(H, W)`` ink in [0, 1]) confirms corners of the drawing.
    Returns ``None`` when the ring touches no candidate long enough to reuse.
    """
    pts = np.asarray(ring, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3 or not np.all(np.isfinite(pts)):
        raise ValueError(f"ring must be finite (N >= 3, 2) points, got shape {pts.shape}")
    if not (math.isfinite(stroke_width) and stroke_width > 0):
        raise ValueError(f"stroke_width must be positive, got {stroke_width!r}")
    if len(candidates) == 0:
        return None
    w = float(stroke_width)
    m = len(pts)
    tol = MATCH_TOLERANCE + MATCH_TOLERANCE_PER_WIDTH * w

    # 1. Contacts: per vertex and per (candidate, direction) column, the nearest sample.
    cols, match, best_u = _contacts(pts, _ring_tangents(pts), candidates, tol)
    if match is None:
        return None
    filled = _fill_holes(match, MATCH_HOLE)
    best_u = _carry_u(match, filled, best_u)
    match = filled
    # A stretch also ends where its candidate position jumps (an open candidate's two ends
    # meeting, or the ring passing a candidate's other part): vertex i does not continue i-1.
    du = best_u - np.roll(best_u, 1, axis=0)
    n_seg = np.array([len(candidates.chains[c]) for c, _ in cols], dtype=np.float64)
    closed = np.array([candidates.closed[c] for c, _ in cols], dtype=bool)
    du = np.where(closed[None], (du + n_seg / 2.0) % n_seg - n_seg / 2.0, du)
    jump = np.abs(du) > MATCH_JUMP

    # 2. Greedy cover of the ring by contact stretches, from after a gap (or from the
    #    longest stretch when the ring touches candidates all round).
    order = (np.arange(m) + _cover_start(match)) % m
    match, best_u, rp, jump = match[order], best_u[order], pts[order], jump[order]
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(rp, axis=0).T))])
    perimeter = float(arc[-1] + np.hypot(*(rp[0] - rp[-1])))
    stretches = _cover(match, jump, arc, max(MIN_PIECE, MIN_PIECE_PER_WIDTH * w))
    if not stretches:
        return None

    # 3. Cut the candidates at the stretch ends (the end vertices' feet on them).
    ends = [(cols[col][0], best_u[i, col], rp[i]) for col, i0, i1 in stretches for i in (i0, i1)]
    feet = _project_many(candidates, ends)
    pieces = []
    for k, (col, i0, i1) in enumerate(stretches):
        chain_id, forward = cols[col]
        p = _Piece(chain_id, forward, i0, i1, feet[2 * k], feet[2 * k + 1])
        chain, closed = candidates.chains[chain_id], candidates.closed[chain_id]
        p.segs = _span(chain, closed, p.u0, p.u1, forward)
        run = float(arc[i1] - arc[i0])
        if (
            closed
            and p.segs is not None
            and float(_lengths(p.segs).sum()) < 0.5 * run
            and run > 0.5 * float(_lengths(chain).sum())
        ):
            # The stretch runs all round a closed candidate and ends just past where it
            # began: it is the whole candidate, uncut, not the sliver between its ends.
            # (A short stretch whose piece is shorter still, where the ring bunches at a
            # corner, is not: it would bring the whole candidate in a second time.)
            p.u0 = p.u1 = 0.0
            p.segs = chain.copy() if forward else bz.reverse_chain(chain)
        if p.segs is not None:
            pieces.append(p)
    if not pieces:
        return None

    # 4. A candidate that runs on to its next stretch joins them with its own curves.
    pieces = _merge_continuations(pieces, candidates, rp, arc, perimeter, w)

    # 5. Gaps between consecutive stretches (the one across the ring's start included).
    #    Fills may move piece ends (joins, in-line extensions), so assemble afterwards.
    fills = []
    bridges = corners = 0
    seam = 0.0
    k = len(pieces)
    if k == 1 and pieces[0].segs is not None and _is_closed(pieces[0].segs):
        fills.append(np.zeros((0, 4, 2)))
    else:
        for j in range(k):
            p, q = pieces[j], pieces[(j + 1) % k]
            fill, nb, nc = _fill_gap(p, q, _gap_points(rp, p.i1, q.i0), w, coverage)
            fills.append(fill)
            bridges += nb
            corners += nc
            if len(fill) and not nc:  # a bridge: how far from G1 its two ends are
                seam = max(seam, _seam(p.segs[-1:], fill[:1]), _seam(fill[-1:], q.segs[:1]))
    segs_all: list[np.ndarray] = []
    flags: list[np.ndarray] = []
    for p, fill in zip(pieces, fills):
        segs_all += [p.segs, fill]
        flags += [np.ones(len(p.segs), bool), np.zeros(len(fill), bool)]
    curves, reused = _clean(np.concatenate(segs_all), np.concatenate(flags))
    lengths = _lengths(curves)
    reused_length = float(lengths[reused].sum())
    curves, reused = compact_ring(curves, reused)
    lengths = _lengths(curves)

    extended = float(sum(p.extended for p in pieces))
    return RingReuse(
        curves=curves,
        reused=reused,
        pieces=tuple((p.chain, p.u0, p.u1, p.forward) for p in pieces),
        bridges=int(bridges),
        corners=int(corners),
        reused_length=reused_length - extended,
        extended_length=extended,
        total_length=float(lengths.sum()),
        seam_angle=seam,
    )


def _is_closed(segs: np.ndarray) -> bool:
    return bool(np.all(segs[-1, 3] == segs[0, 0]))


def _ring_tangents(pts: np.ndarray) -> np.ndarray:
    d = np.roll(pts, -TANGENT_STEP, axis=0) - np.roll(pts, TANGENT_STEP, axis=0)
    n = np.hypot(d[:, 0], d[:, 1])
    return d / np.where(n > 1e-12, n, 1.0)[:, None]


def _contacts(
    pts: np.ndarray, tangents: np.ndarray, cand: Candidates, tol: float
) -> tuple[list[tuple[int, bool]], np.ndarray | None, np.ndarray | None]:
    """Columns ``(candidate, forward)``, the contact matrix ``(M, C)`` bool and, per vertex
    and column, the chain position of the vertex's foot estimated from its nearest sample
    (``(M, C)``). Distances are measured to the samples' tangent lines."""
    if len(cand.sample_xy) == 0:
        return [], None, None
    vi, si = cand.near(pts, tol + SAMPLE_SPACING)
    if len(vi) == 0:
        return [], None, None
    tg = cand.sample_tangent[si]
    rel = pts[vi] - cand.sample_xy[si]
    along = (rel * tg).sum(axis=1)
    perp = np.abs(rel[:, 0] * tg[:, 1] - rel[:, 1] * tg[:, 0])
    dots = (tangents[vi] * tg).sum(axis=1)
    ok = (perp <= tol) & (np.abs(along) <= SAMPLE_SPACING) & (np.abs(dots) >= math.cos(math.radians(MATCH_ANGLE_DEG)))
    if not ok.any():
        return [], None, None
    vi, si, along, dots, perp = vi[ok], si[ok], along[ok], dots[ok], perp[ok]
    keys, col = np.unique(cand.sample_chain[si] * 2 + (dots < 0), return_inverse=True)
    cols = [(int(kk // 2), not bool(kk % 2)) for kk in keys]
    match = np.zeros((len(pts), len(keys)), dtype=bool)
    match[vi, col] = True
    best_u = np.zeros((len(pts), len(keys)))
    u = cand.sample_u[si] + along / cand.sample_speed[si]
    # Write the farthest first, so that the nearest sample's position stays.
    order = np.argsort(-(np.hypot(along, perp)), kind="stable")
    best_u[vi[order], col[order]] = u[order]
    return cols, match, best_u


def _fill_holes(match: np.ndarray, hole: int) -> np.ndarray:
    """Misses of at most ``hole`` vertices between contacts of one column closed (cyclic)."""
    m = len(match)
    if hole <= 0 or m <= hole + 1:
        return match
    left = np.full(match.shape, hole + 2)
    right = np.full(match.shape, hole + 2)
    for sft in range(hole, 0, -1):
        left = np.where(np.roll(match, sft, axis=0), sft, left)
        right = np.where(np.roll(match, -sft, axis=0), sft, right)
    return match | (left + right <= hole + 1)


def _carry_u(before: np.ndarray, after: np.ndarray, best_u: np.ndarray) -> np.ndarray:
    """Positions for vertices that hole filling added: the last contact's before them."""
    added = after & ~before
    if not added.any():
        return best_u
    m = len(before)
    idx = np.where(np.vstack([before, before]), np.arange(2 * m)[:, None], -1)
    last = np.maximum.accumulate(idx, axis=0)[m:] % m  # latest contact at or before i (cyclic)
    cols = np.broadcast_to(np.arange(before.shape[1]), before.shape)
    return np.where(added, best_u[last, cols], best_u)


def _cover_start(match: np.ndarray) -> int:
    """Where the cover starts: the first contact after a vertex with none, or, when every
    vertex has contact, the start of the longest single-column stretch."""
    m = len(match)
    anyc = match.any(axis=1)
    if not anyc.all():
        g = int(np.flatnonzero(~anyc)[0])
        after = np.flatnonzero(np.roll(anyc, -g))
        return int((g + after[0]) % m)
    best, best_len = 0, -1
    for c in range(match.shape[1]):
        col = match[:, c]
        if col.all():
            return 0
        for st in np.flatnonzero(col & ~np.roll(col, 1)):
            ln = int(np.argmin(np.roll(col, -st)))
            if ln > best_len:
                best, best_len = int(st), ln
    return best


def _cover(match: np.ndarray, jump: np.ndarray, arc: np.ndarray, min_piece: float) -> list[tuple[int, int, int]]:
    """Greedy cover of the (rotated, linear) ring by contact stretches ``(col, i0, i1)``:
    from each uncovered contact, the column that stays in contact longest (a stretch stops
    before a miss, or before a vertex whose position ``jump`` s from its predecessor's)."""
    m = len(match)
    stop = ~match
    stop[1:] |= jump[1:]
    idx = np.where(stop, np.arange(m)[:, None], m)
    idx[0] = np.where(~match[0], 0, m)  # the first vertex only stops by a miss
    after = np.minimum.accumulate(idx[::-1], axis=0)[::-1]  # first stop at or after i
    next_miss = np.vstack([after[1:], np.full((1, match.shape[1]), m)])  # first stop after i
    next_miss = np.where(match, next_miss, np.arange(m)[:, None])
    anyc = match.any(axis=1)
    out: list[tuple[int, int, int]] = []
    pos = int(np.argmax(anyc)) if anyc.any() else m
    while pos < m:
        reach = np.where(match[pos], next_miss[pos], pos)
        col = int(np.argmax(reach))
        end = int(reach[col]) - 1
        if arc[end] - arc[pos] >= min_piece:
            out.append((col, pos, end))
            nxt = end + 1
        else:
            nxt = pos + 1
        rest = np.flatnonzero(anyc[nxt:])
        pos = nxt + int(rest[0]) if len(rest) else m
    return out


def _project_many(cand: Candidates, queries: list[tuple[int, float, np.ndarray]]) -> list[float]:
    """Chain positions of the feet of points on candidates, each searched on the segment of
    its initial guess and its neighbours (Newton from the guess on each, clamped)."""
    segs, ts, pts, base, owner = [], [], [], [], []
    for q, (chain_id, u, p) in enumerate(queries):
        chain = cand.chains[chain_id]
        n = len(chain)
        k = int(min(max(math.floor(u), 0), n - 1))
        for kk, t0 in ((k, u - k), (k - 1, 1.0), (k + 1, 0.0)):
            if 0 <= kk < n or cand.closed[chain_id]:
                kk %= n
                segs.append(chain[kk])
                ts.append(min(max(t0, 0.0), 1.0))
                pts.append(p)
                base.append(kk)
                owner.append(q)
    c = np.stack(segs)
    t = np.array(ts)
    p = np.stack(pts)
    for _ in range(PROJECT_NEWTON_STEPS):
        mt = 1.0 - t
        b = _point_rows(c, t)
        d1c = 3.0 * np.diff(c, axis=1)
        d2c = 6.0 * np.diff(c, n=2, axis=1)
        d1 = (mt * mt)[:, None] * d1c[:, 0] + (2 * mt * t)[:, None] * d1c[:, 1] + (t * t)[:, None] * d1c[:, 2]
        d2 = mt[:, None] * d2c[:, 0] + t[:, None] * d2c[:, 1]
        diff = b - p
        num = (diff * d1).sum(axis=1)
        den = (d1 * d1).sum(axis=1) + (diff * d2).sum(axis=1)
        t = np.clip(t - np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0), 0.0), 0.0, 1.0)
    dist = np.hypot(*(_point_rows(c, t) - p).T)
    best: dict[int, tuple[float, float]] = {}
    for j, q in enumerate(owner):
        if q not in best or dist[j] < best[q][0]:
            best[q] = (float(dist[j]), base[j] + float(t[j]))
    return [best[q][1] for q in range(len(queries))]


def _point_rows(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``c[i]`` at ``t[i]``: ``(N, 2)``."""
    mt = 1.0 - t
    return (
        (mt**3)[:, None] * c[:, 0] + (3 * mt * mt * t)[:, None] * c[:, 1]
        + (3 * mt * t * t)[:, None] * c[:, 2] + (t**3)[:, None] * c[:, 3]
    )


def _snap_u(chain: np.ndarray, u: float) -> float:
    """``u`` moved to the nearest knot when within :data:`KNOT_SNAP_LENGTH` of it (arc length)."""
    n = len(chain)
    k = int(min(max(math.floor(u), 0), n - 1))
    t = u - k
    poly = float(np.hypot(*np.diff(chain[k], axis=0).T).sum())
    eps = KNOT_SNAP_LENGTH / max(poly, 1e-12)
    if t <= eps:
        return float(k)
    if t >= 1.0 - eps:
        return float(k + 1)
    return u


def _span(chain: np.ndarray, closed: bool, u0: float, u1: float, forward: bool) -> np.ndarray | None:
    """The exact sub-chain of ``chain`` from position ``u0`` to ``u1`` in the direction of
    travel (``forward``: increasing positions; a closed chain wraps, and ``u0 == u1`` there
    is the whole chain), ``(K, 4, 2)``; ``None`` when empty."""
    n = len(chain)
    a, b = _snap_u(chain, u0), _snap_u(chain, u1)
    if not forward:
        a, b = b, a
    if closed:
        a %= n
        b %= n
        if b <= a:
            b += n
    elif b <= a:
        return None
    segs = []
    k = int(math.floor(a))
    while k < b:
        lo, hi = max(a - k, 0.0), min(b - k, 1.0)
        if hi > lo:
            seg = chain[k % n]
            segs.append(seg.copy() if (lo == 0.0 and hi == 1.0) else _sub(seg, lo, hi))
        k += 1
    if not segs:
        return None
    out = np.stack(segs)
    out[1:, 0] = out[:-1, 3]
    return out if forward else bz.reverse_chain(out)


def _gap_points(rp: np.ndarray, i1: int, i0: int) -> np.ndarray:
    """Ring vertices strictly between ``i1`` and ``i0`` (cyclic, rotated indices)."""
    if i0 > i1:
        return rp[i1 + 1 : i0]
    return np.vstack([rp[i1 + 1 :], rp[:i0]])


def _end(segs: np.ndarray, last: bool) -> tuple[np.ndarray, np.ndarray]:
    """End point and unit direction of travel at the end (``last``) or start of a chain."""
    if last:
        return segs[-1, 3].copy(), _end_tangents(segs[-1:], at_end=True)[0]
    return segs[0, 0].copy(), _end_tangents(segs[:1], at_end=False)[0]


def _merge_continuations(pieces: list[_Piece], cand: Candidates, rp, arc, perimeter: float, w: float) -> list[_Piece]:
    """Consecutive stretches on one candidate (same direction) joined by the candidate's own
    curves between them, where that way is short and near the ring (a corner of the input,
    which the ring rounds; a few missed vertices)."""
    out = [pieces[0]]
    for q in pieces[1:]:
        merged = _try_continue(out[-1], q, cand, rp, arc, perimeter, w)
        if merged is None:
            out.append(q)
        else:
            out[-1] = merged
    # Across the ring's start (the last stretch runs on into the first, or into itself).
    merged = _try_continue(out[-1], out[0], cand, rp, arc, perimeter, w)
    if merged is not None:
        if len(out) == 1:
            return [merged]
        merged.i0 = out[-1].i0
        out[0] = merged
        out.pop()
    return out


def _try_continue(p: _Piece, q: _Piece, cand: Candidates, rp, arc, perimeter, w) -> _Piece | None:
    if p.chain != q.chain or p.forward != q.forward:
        return None
    chain = cand.chains[p.chain]
    closed = cand.closed[p.chain]
    ring_way = (arc[q.i0] - arc[p.i1]) if q.i0 > p.i1 else (perimeter - arc[p.i1] + arc[q.i0])
    if p is q:  # one stretch all round a closed candidate
        if not closed:
            return None
    else:
        # Overlapping stretches (the next one starts behind this one's end): their union.
        n = len(chain)
        adv = (q.u0 - p.u1) if p.forward else (p.u1 - q.u0)
        if closed:
            adv = (adv + n / 2.0) % n - n / 2.0
        if adv < 0:
            back = _span(chain, closed, q.u0, p.u1, p.forward)
            if back is None or float(_lengths(back).sum()) > w + ring_way:
                return None
            return _joined(p, q, chain, closed)
    way = _span(chain, closed, p.u1, q.u0, p.forward)
    if way is not None:
        if float(_lengths(way).sum()) > CONTINUE_FACTOR * ring_way + w:
            return None
        gap = _gap_points(rp, p.i1, q.i0)
        if len(gap) and _curve_distance(way, gap).max() > CONTINUE_DEVIATION * w + MATCH_TOLERANCE:
            return None
    elif np.hypot(*(q.segs[0, 0] - p.segs[-1, 3])) > JOIN_DISTANCE:
        return None
    if p is q:
        whole = chain.copy()  # all round: the candidate as it is, uncut
        if not p.forward:
            whole = bz.reverse_chain(whole)
        return _Piece(p.chain, p.forward, p.i0, q.i1, 0.0, 0.0, whole, p.extended + q.extended)
    return _joined(p, q, chain, closed)


def _joined(p: _Piece, q: _Piece, chain: np.ndarray, closed: bool) -> _Piece | None:
    """One piece from the start of ``p`` to the end of ``q`` on their candidate. On a closed
    candidate the two may together run all round it, ``q`` ending just past where ``p``
    began: the piece is then the whole candidate, uncut, not the sliver between."""
    segs = _span(chain, closed, p.u0, q.u1, p.forward)
    if segs is None:
        return None
    if closed and float(_lengths(segs).sum()) < max(float(_lengths(p.segs).sum()), float(_lengths(q.segs).sum())):
        whole = chain.copy() if p.forward else bz.reverse_chain(chain)
        return _Piece(p.chain, p.forward, p.i0, q.i1, 0.0, 0.0, whole, p.extended + q.extended)
    return _Piece(p.chain, p.forward, p.i0, q.i1, p.u0, q.u1, segs, p.extended + q.extended)


def _fill_gap(p: _Piece, q: _Piece, gap: np.ndarray, w: float, coverage: np.ndarray | None) -> tuple[np.ndarray, int, int]:
    """New cubics from the end of ``p`` to the start of ``q`` (``(K, 4, 2)``, maybe empty),
    the number of new cubics and of corners made. May move ``p``'s end and ``q``'s start
    (joins, and in-line corner extensions of straight ends)."""
    a, ta = _end(p.segs, True)
    b, tb = _end(q.segs, False)
    empty = np.zeros((0, 4, 2))
    if np.dot(b - a, ta) < 0 and np.hypot(*(b - a)) < w and _turn(ta, tb) < CORNER_MIN_TURN_DEG:
        # The next stretch starts behind this one's end (two candidates side by side, say):
        # cut this one back to where the next begins.
        a, ta = _trim_back(p, b)
        if np.hypot(*(b - a)) <= OVERLAP_JOIN:
            _move_end(p, q, 0.5 * (a + b))
            return empty, 0, 0
    if np.hypot(*(b - a)) <= JOIN_DISTANCE:
        _move_end(p, q, 0.5 * (a + b))
        return empty, 0, int(_turn(ta, tb) >= CORNER_MIN_TURN_DEG)
    x = _corner(a, ta, b, tb, gap, w, coverage)
    if x is not None and _meet(p, q, x, w):
        return empty, 0, 1
    if x is not None:
        segs = []
        if not _extend_line(p, x, last=True):
            if np.hypot(*(x - a)) > MIN_SEGMENT:
                segs.append(bz.line_cubic(a, x))
            else:
                _move_end(p, None, x)
        if not _extend_line(q, x, last=False):
            if np.hypot(*(b - x)) > MIN_SEGMENT and np.dot(b - x, tb) > 0:
                segs.append(bz.line_cubic(x, b))
            else:  # at (or a hair past) the next stretch's start: move that start
                _move_end(None, q, x)
        if segs:
            segs[0][0] = p.segs[-1, 3]
            segs[-1][3] = q.segs[0, 0]
        else:
            _move_end(p, q, x)
        return (np.stack(segs) if segs else empty), len(segs), 1
    bridge = _bridge(a, ta, b, tb, gap, w)
    bridge[0, 0] = p.segs[-1, 3]
    bridge[-1, 3] = q.segs[0, 0]
    return bridge, len(bridge), 0


def _trim_back(p: _Piece, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cut ``p``'s last cubic back to the point nearest ``b`` (if that is inside it and
    leaves more than :data:`MIN_SEGMENT`); returns ``p``'s new end point and tangent."""
    seg = p.segs[-1]
    t = np.linspace(0.0, 1.0, 65)
    pts = _eval(seg[None], t)[0]
    k = int(np.argmin(np.hypot(*(pts - b).T)))
    if 0 < k < len(t) - 1 and float(_lengths(_sub(seg, 0.0, t[k])[None])[0]) > MIN_SEGMENT:
        p.segs[-1] = _sub(seg, 0.0, float(t[k]))
    return _end(p.segs, True)


def _seam(first: np.ndarray, second: np.ndarray) -> float:
    """Turn (degrees) of the tangent from the end of ``first[-1]`` to the start of ``second[0]``."""
    return _turn(_end_tangents(first[-1:], at_end=True)[0], _end_tangents(second[:1], at_end=False)[0])


def _turn(ta: np.ndarray, tb: np.ndarray) -> float:
    return math.degrees(math.acos(float(np.clip(np.dot(ta, tb), -1.0, 1.0))))


def _corner(a, ta, b, tb, gap, w, coverage) -> np.ndarray | None:
    """The corner where the tangent lines out of ``a`` and into ``b`` meet, when it is a
    corner of the drawing (on ink, the ring rounding it) or the one the completer drew (the
    ring runs along both lines); else ``None``."""
    turn = _turn(ta, tb)
    if turn < CORNER_MIN_TURN_DEG or turn > 179.0:
        return None
    den = ta[0] * tb[1] - ta[1] * tb[0]  # a + lam ta = b - mu tb
    if abs(den) < 1e-12:
        return None
    r = b - a
    lam = (r[0] * tb[1] - r[1] * tb[0]) / den
    mu = (ta[0] * r[1] - ta[1] * r[0]) / den
    reach = CORNER_REACH * w + float(np.hypot(*r))
    if lam < -JOIN_DISTANCE or mu < -JOIN_DISTANCE or lam > reach or mu > reach:
        return None
    x = a + max(lam, 0.0) * ta
    dev = _polyline_distance(gap, np.stack([a, x, b])).max() if len(gap) else 0.0
    if dev <= CORNER_TOLERANCE:
        return x
    if coverage is None:
        return None
    phi = math.radians(180.0 - turn)  # interior angle
    rounding = 0.5 * w * (1.0 / max(math.sin(phi / 2.0), 1e-3) - 1.0)
    ink = float(_bilinear(coverage, x[None])[0])
    if ink >= CORNER_INK and dev <= rounding + MATCH_TOLERANCE + MATCH_TOLERANCE_PER_WIDTH * w:
        return x
    return None


def _meet(p: _Piece, q: _Piece, x: np.ndarray, w: float) -> bool:
    """Continue the last cubic of ``p`` and the first of ``q`` along themselves (the same
    polynomials, extrapolated or trimmed) to where they cross, near the tangent lines'
    corner ``x``; cut both there (no new curve). ``False`` (nothing changed) when they do
    not cross within :data:`MEET_REACH` stroke widths of ``x``."""
    c1, c2 = p.segs[-1], q.segs[0]
    a = _cubic_coeffs(c1)
    b = _cubic_coeffs(c2)
    n1 = 3.0 * math.hypot(*(c1[3] - c1[2]))
    n2 = 3.0 * math.hypot(*(c2[1] - c2[0]))
    if n1 < 1e-9 or n2 < 1e-9:
        return False
    s_ = 1.0 + math.hypot(*(x - c1[3])) / n1
    t_ = -math.hypot(*(x - c2[0])) / n2
    for _ in range(MEET_NEWTON_STEPS):
        (px, py), (dpx, dpy) = _poly_eval(a, s_)
        (qx, qy), (dqx, dqy) = _poly_eval(b, t_)
        fx, fy = px - qx, py - qy
        det = dpx * (-dqy) - dpy * (-dqx)
        if abs(det) < 1e-12:
            return False
        ds = (fx * (-dqy) - fy * (-dqx)) / det
        dt = (dpx * fy - dpy * fx) / det
        s_, t_ = s_ - ds, t_ - dt
        if not (math.isfinite(s_) and math.isfinite(t_)) or abs(s_) > 4.0 or abs(t_) > 4.0:
            return False
        if abs(ds) < 1e-13 and abs(dt) < 1e-13:
            break
    (px, py), _ = _poly_eval(a, s_)
    (qx, qy), _ = _poly_eval(b, t_)
    if math.hypot(px - qx, py - qy) > 1e-6:
        return False
    if not (0.0 < s_ < 1.0 + MEET_MAX_PARAM and -MEET_MAX_PARAM < t_ < 1.0):
        return False
    if math.hypot(px - x[0], py - x[1]) > MEET_REACH * w + MATCH_TOLERANCE:
        return False
    new1 = _sub(c1, 0.0, s_)
    new2 = _sub(c2, t_, 1.0)
    if min(math.hypot(*(new1[3] - new1[0])), math.hypot(*(new2[3] - new2[0]))) <= MIN_SEGMENT:
        return False
    if s_ > 1.0:
        p.extended += float(_lengths(_sub(c1, 1.0, s_)[None])[0])
    if t_ < 0.0:
        q.extended += float(_lengths(_sub(c2, t_, 0.0)[None])[0])
    new2[0] = new1[3]
    p.segs[-1] = new1
    q.segs[0] = new2
    return True


def _cubic_coeffs(c: np.ndarray) -> tuple[tuple[float, float], ...]:
    """Power-basis coefficients ``(k0, k1, k2, k3)`` of a cubic ``(4, 2)``: B(t) = sum k_i t^i."""
    p0, p1, p2, p3 = (tuple(map(float, c[i])) for i in range(4))
    return tuple(
        tuple(v) for v in zip(
            *[
                (p0[d], 3 * (p1[d] - p0[d]), 3 * (p2[d] - 2 * p1[d] + p0[d]), p3[d] - 3 * p2[d] + 3 * p1[d] - p0[d])
                for d in range(2)
            ]
        )
    )


def _poly_eval(k, t: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """Point and derivative of a cubic in power form (see :func:`_cubic_coeffs`) at ``t``."""
    (k0x, k0y), (k1x, k1y), (k2x, k2y), (k3x, k3y) = k
    pt = (k0x + t * (k1x + t * (k2x + t * k3x)), k0y + t * (k1y + t * (k2y + t * k3y)))
    dv = (k1x + t * (2 * k2x + 3 * t * k3x), k1y + t * (2 * k2y + 3 * t * k3y))
    return pt, dv


def _extend_line(p: _Piece, x: np.ndarray, *, last: bool) -> bool:
    """Move the straight end segment of a piece to ``x`` when ``x`` lies on its line (a line
    extended along itself is the same line); ``False`` when that end is not straight."""
    seg = p.segs[-1] if last else p.segs[0]
    if not _is_line(seg):
        return False
    a, b = seg[0], seg[3]
    d = b - a
    ln = float(np.hypot(*d))
    if ln < 1e-12:
        return False
    r = x - a
    if abs(float(r[0] * d[1] - r[1] * d[0])) / ln > 1e-6 * max(1.0, ln):
        return False
    new = bz.line_cubic(a, x) if last else bz.line_cubic(x, b)
    p.extended += float(np.hypot(*(new[3] - new[0]))) - ln
    if last:
        p.segs[-1] = new
    else:
        p.segs[0] = new
    return True


def _is_line(seg: np.ndarray) -> bool:
    """A cubic with its handles at a third and two thirds of its chord (to 1e-9)."""
    p0, p1, p2, p3 = seg
    d = p3 - p0
    return bool(np.abs(p1 - p0 - d / 3.0).max() <= 1e-9 and np.abs(p2 - p0 - 2.0 * d / 3.0).max() <= 1e-9)


def _move_end(p: _Piece | None, q: _Piece | None, x: np.ndarray) -> None:
    """Move ``p``'s end and ``q``'s start to ``x`` (their handles move along)."""
    if p is not None:
        s = p.segs[-1]
        s[2] += x - s[3]
        s[3] = x
    if q is not None:
        s = q.segs[0]
        s[1] += x - s[0]
        s[0] = x


def _bridge(a, ta, b, tb, gap, w) -> np.ndarray:
    """G1 cubic(s) from ``a`` (leaving along ``ta``) to ``b`` (arriving along ``tb``) that
    follow the ring's points ``gap`` between them: ``(K, 4, 2)``. One cubic when it stays
    within :data:`BRIDGE_TOLERANCE` (plus a share of ``w``) of the points; else the points
    are split at the one farthest from it, the ring's own direction taken there, and each
    half bridged the same way (at most :data:`BRIDGE_MAX_DEPTH` times)."""
    tol = BRIDGE_TOLERANCE + BRIDGE_TOLERANCE_PER_WIDTH * w
    return np.stack(_bridge_rec(a, ta, b, tb, gap, tol, BRIDGE_MAX_DEPTH))


def _bridge_rec(a, ta, b, tb, gap, tol, depth) -> list[np.ndarray]:
    single = _bridge_cubic(a, ta, b, tb, gap)
    if len(gap) <= 2 or depth == 0:
        return [single]
    dist = _curve_distance(single[None], gap)
    j = int(np.argmax(dist))
    if dist[j] <= tol:
        return [single]
    j = min(max(j, 1), len(gap) - 2)
    lo, hi = max(j - TANGENT_STEP, 0), min(j + TANGENT_STEP, len(gap) - 1)
    t = gap[hi] - gap[lo]
    n = float(np.hypot(*t))
    m = gap[j]
    if n < 1e-9 or np.hypot(*(m - a)) < 1e-6 or np.hypot(*(b - m)) < 1e-6:
        return [single]
    t = t / n
    return _bridge_rec(a, ta, m, t, gap[:j], tol, depth - 1) + _bridge_rec(m, t, b, tb, gap[j + 1 :], tol, depth - 1)


def _bridge_cubic(a, ta, b, tb, gap) -> np.ndarray:
    """The G1 cubic from ``a`` along ``ta`` to ``b`` along ``tb`` closest (least squares,
    chord-length parameters, one Newton round) to the points ``gap``; the circular-arc
    handles of :func:`semlayer.geometry.bezier.bridge` when there are too few points or
    the fit is not sensible (a handle not pointing forward, or longer than the chord
    twice)."""
    guess = bz.bridge(a, ta, b, tb)
    if len(gap) < 3:
        return guess
    pts = np.vstack([a, gap, b])
    d = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    if d[-1] <= 1e-9:
        return guess
    q, v = pts[None, 1:-1], (d[1:-1] / d[-1])[None]
    chord = float(np.hypot(*(b - a)))
    seg = guess[None]
    for _ in range(2):
        alpha, beta = _handles(a[None], ta[None], b[None], tb[None], q, v)
        al, be = float(alpha[0]), float(beta[0])
        if not (math.isfinite(al) and math.isfinite(be) and 0 < al < 2 * chord and 0 < be < 2 * chord):
            return guess
        seg = np.stack([a, a + al * ta, b - be * tb, b])[None]
        v = _newton(seg, q, v)
    return seg[0]


def _curve_distance(curves: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance ``(P,)`` from points to cubics ``(N, 4, 2)``, measured on their polylines of
    :data:`DISTANCE_SAMPLES` samples each (over-estimates by a hair)."""
    t = np.linspace(0.0, 1.0, DISTANCE_SAMPLES + 1)
    poly = _eval(np.asarray(curves, dtype=np.float64).reshape(-1, 4, 2), t).reshape(-1, 2)
    return _polyline_distance(pts, poly)


def _polyline_distance(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance ``(P,)`` from points ``(P, 2)`` to the polyline ``(V, 2)``."""
    a, b = poly[:-1], poly[1:]
    d = b - a
    l2 = np.maximum((d * d).sum(axis=1), 1e-300)
    rel = pts[:, None, :] - a[None]
    t = np.clip((rel * d[None]).sum(axis=2) / l2[None], 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]
    return np.hypot(*(pts[:, None, :] - foot).transpose(2, 0, 1)).min(axis=1)


def compact_ring(
    curves: np.ndarray, reused: np.ndarray, *, tolerance: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Fewer segments for a closed chain ``(K, 4, 2)`` without touching reused geometry:
    consecutive collinear straight segments (reused or not) become one line, which draws
    exactly the same; runs of new (bridge) segments that meet smoothly are merged by
    :func:`merge_segments` wherever the merged cubic stays within ``tolerance`` (default
    :data:`COMPACT_TOLERANCE`) of the bridges it replaces. Reused curves are never re-fitted.
    Returns ``(curves, reused)``; a merged line is reused only when all its parts were.

    >>> sq = np.array([[0., 0.], [5., 0.], [10., 0.], [10., 10.], [0., 10.]])
    >>> ring = np.stack([bz.line_cubic(a, b) for a, b in zip(sq, np.roll(sq, -1, axis=0))])
    >>> c, r = compact_ring(ring, np.array([True, False, True, True, True]))
    >>> len(c), r.tolist()
    (4, [False, True, True, True])
    """
    tol = COMPACT_TOLERANCE if tolerance is None else float(tolerance)
    c = np.array(curves, dtype=np.float64)
    r = np.asarray(reused, dtype=bool).copy()
    if len(c) < 3:
        return c, r
    # 1. Collinear lines, around the ring (the pair across its start included).
    lines = np.array([_is_line(s) for s in c], dtype=bool)
    changed = True
    while changed and len(c) > 3:
        changed = False
        for i in range(len(c)):
            j = (i + 1) % len(c)
            if not (lines[i] and lines[j]):
                continue
            a, m, b = c[i, 0], c[i, 3], c[j, 3]
            d = b - a
            n = float(np.hypot(*d))
            if n <= 1e-9 or float(np.dot(m - a, d)) <= 0 or float(np.dot(b - m, d)) <= 0:
                continue
            if abs(float(d[0] * (m - a)[1] - d[1] * (m - a)[0])) / n > COLLINEAR_TOLERANCE:
                continue
            c[i] = bz.line_cubic(a, b)
            r[i] = bool(r[i] and r[j])
            c, r, lines = np.delete(c, j, axis=0), np.delete(r, j), np.delete(lines, j)
            if j == 0:  # the ring now starts one segment later
                c, r, lines = np.roll(c, 1, axis=0), np.roll(r, 1), np.roll(lines, 1)
            changed = True
            break
    # 2. Runs of new segments, the ring rotated so that none wraps around its start.
    if tol > 0 and not r.all() and r.any():
        start = int(np.flatnonzero(r & ~np.roll(r, -1))[0]) + 1  # just after a reused one
        c, r, lines = np.roll(c, -start, axis=0), np.roll(r, -start), np.roll(lines, -start)
        # Each reused segment is a group of its own (merge_segments leaves it as it is).
        group = np.cumsum(np.concatenate([[0], (r[1:] | r[:-1]).astype(int)]))
        group_reused = np.zeros(int(group[-1]) + 1, dtype=bool)
        group_reused[group[r]] = True
        c, lines, group, _ = merge_segments(c, lines, group, tolerance=tol)
        r = group_reused[group]
    c[1:, 0] = c[:-1, 3]
    c[-1, 3] = c[0, 0]
    return c, r


def _clean(curves: np.ndarray, reused: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Close the chain exactly and drop segments of (near) zero length."""
    c = curves.copy()
    c[1:, 0] = c[:-1, 3]
    c[-1, 3] = c[0, 0]
    poly = np.hypot(*np.diff(c, axis=1).transpose(2, 0, 1)).sum(axis=1)
    keep = poly > 1e-6
    if keep.all() or not keep.any():
        return c, reused
    c, r = c[keep], reused[keep]
    c[1:, 0] = c[:-1, 3]
    c[-1, 3] = c[0, 0]
    return c, r
