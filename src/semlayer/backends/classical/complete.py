"""Classical amodal completion: T-junctions give the order, contour continuation the shape.

For each closed part the centre line of its visible outline is the boundary of its face
grown by half a stroke width. Walking along it, the part on the far side of the stroke is
read off the segmentation:

1. **Junction cues.** Where that neighbour changes, the outline either passes smoothly
   (this part owns the stroke on both sides: it is above both neighbours) or turns a
   corner (its own outline ends at a T-junction: the neighbour whose stroke continues is
   above it). A part whose outline borders a single other part all round lies inside it
   and is above it. The votes give a provisional order (the same exact solver as the
   layer-order ILP, with the votes as pairwise rewards).
2. **Own and hidden spans.** Spans of the outline that border an upper part are the
   upper part's stroke: this part continues underneath. The visible spans are kept.
3. **Continuation.** Each hidden span is bridged from the end of one visible span to the
   start of another: a G1 cubic (or, between two straight ends, the corner where their
   lines meet). Ends of different fragments of one object may be joined: all exits are
   matched to all entries by minimum bending energy (the good-continuation cue), so an
   object cut in two by an occluder comes back as one part.
4. **Shape priors.** When the visible outline is an ellipse (a circle, most often), the
   ellipse is the completion. Otherwise a bridged outline's concave pockets that upper parts
   lying in its convex hull fill are filled (an iris in an eye, a screen in its frame).
5. **Constraint.** A completion only grows into area the upper parts cover.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from semlayer.backends.classical import shapes as geo
from semlayer.backends.classical.assign import min_cost_assignment
from semlayer.backends.classical.masks import bbox, dilate, erode
from semlayer.types import UPSAMPLED, AmodalPart, Drawing, VisiblePart


CORNER_LEGS = 1.0
"""Two straight ends meet at the corner of their lines only where each leg to it is at most
this many times the distance between the ends; else a smooth cubic bridges them. Nearly
antiparallel straight ends (the two sides of a lobe that runs under its neighbour) have
their lines meet far off, outside the hidden area, and the part kept its visible outline.
3 -> 1, SVG input (visible mIoU / PQ / amodal fully visible / partly hidden / order):
``cache/train6`` 92.98 / 88.16 / 97.65 / 79.11 / 85.05 -> 93.03 / 88.21 / 97.67 / 79.19 /
85.10 (PNG 92.57 / 87.68 / 96.92 / 78.90 / 85.48 -> 92.67 / 87.74 / 96.97 / 78.95 / 85.47);
``cache/tune6`` order 91.18 -> 91.55, ``cache/tune2`` 78.96 -> 79.35, the rest within 0.05."""


RELATABLE_TURN = 90.5
"""Degrees: the largest turn between two relatable ends whose lines meet (Kellman and
Shipley's 90, and half a degree for the tangents' noise: a square's sides measure 90.0 and
a hair more). Measured with the chord test alone before (SVG input, ``cache/train6``):
one case of 370 changed, fluent-emoji-flat's bell with a slash, whose two halves are now
one bell under the slash (order 89.02 -> 89.11 %, partly hidden mIoU 80.58 -> 80.63,
visible 93.65 -> 93.69); as PNGs none changed, nor in ``cache/tune``."""


@dataclass
class _Contour:
    part: int
    pts: np.ndarray  # (N, 2), positive signed area, first vertex at a run boundary
    s: np.ndarray  # (N + 1,) cumulative arc length, s[N] = perimeter
    runs: list[tuple[int, int, int]] = field(default_factory=list)  # (start, end, label)
    holes: bool = False


@dataclass
class _End:
    part: int
    block: int  # index of the own block it ends or starts
    pos: np.ndarray
    tan: np.ndarray  # unit, pointing along the contour direction
    straight: bool
    curvature: float
    index: int  # vertex index in the contour
    occluders: frozenset[int]


@dataclass(frozen=True)
class _Seen:
    """A part's visible mask, as :meth:`ClassicalCompleter._hull_pockets` reads parts."""

    mask: np.ndarray


PIN_VOTES = 1.0
"""Votes added for a pair of parts a user holds in order (``complete(..., above=...)``),
over the votes the other way, which are dropped."""


RESAMPLE_STEP = 0.75
"""Spacing (px) of a face's boundary before it is offset to the centre line."""
MIDLINE_BLUR = UPSAMPLED
"""Bitmaps upsampled at least this many times get the stroke's midline as the centre line
around a face (:func:`_midline_offsets`): the 0.5 level of an upsampled bitmap strays by a
good share of its pixels from the drawn edge (lucide's bell as a 48 px PNG: 80 % of its
inner edge lay 19.1 to 22.5 px from the true centre line, for a half width of 21.4; fidelity
0.950, 0.963 with the midline), and the middle between the face's edge and the stroke's far
edge halves what strays on both. A crisp rendering's edge is exact: there the far edge adds
only the noise of where strokes meet (``cache/train6`` with the midline for every drawing:
order 89.02 -> 88.73 % for SVG input, 89.18 -> 88.90 % for PNG)."""
MIDLINE_TOLERANCE = 0.25
"""A cross-section whose width is further than this share from the stroke width (where
another stroke meets or merges with it) ...
"""
MIDLINE_PIXELS = 0.5
"""... or further than this many of the bitmap's pixels keeps half the stroke width: what
the upsampling makes an edge stray is a fraction of a pixel, and more is a true difference
of width, which the stroke of one width cannot follow (mdi's z-wave as a 173 px PNG, a Z cut
out of a solid disc whose ink round the cut is now and then as wide as a stroke: its outline
took the disc's width in places and bulged, fidelity 0.984 -> 0.887; with this, 0.987)."""


def _midline_offsets(edge: np.ndarray, coverage: np.ndarray, w: float, blur: float = 1.0) -> np.ndarray:
    """Per vertex of ``edge`` (a face's boundary, positive area, pixel units), half the width
    of the ink across it along its outward normal: where the coverage falls back below 0.5,
    read in half pixels, or half of ``w`` where that width is not within
    :data:`MIDLINE_TOLERANCE` of ``w`` and :data:`MIDLINE_PIXELS` of the bitmap's pixels
    (``blur``: canvas pixels per pixel of it); then a running median over half a stroke width of
    arc, so that single sections where strokes meet do not bend the line. Beyond the canvas
    the coverage is paper, met halfway past the last pixel (an outline drawn up to the frame,
    as Bootstrap's square: read as 0 there, the stroke measured half a pixel short)."""
    from scipy import ndimage as ndi

    t = geo.tangents_closed(edge, 4)
    normal = np.stack([t[:, 1], -t[:, 0]], axis=1)
    tol = min(MIDLINE_TOLERANCE * w, MIDLINE_PIXELS * blur)
    reach = w + tol + 2.0
    h, wd = coverage.shape
    lo = np.clip(np.floor(edge.min(axis=0) - reach).astype(int), 0, [wd, h])
    hi = np.clip(np.ceil(edge.max(axis=0) + reach).astype(int) + 1, 0, [wd, h])
    field = coverage[lo[1] : hi[1], lo[0] : hi[0]].astype(np.float64)  # every sample, or the canvas's edge

    def sample(steps: np.ndarray) -> np.ndarray:
        q = edge[:, None, :] + normal[:, None, :] * steps[None, :, None] - lo
        return ndi.map_coordinates(field, [q[..., 1] - 0.5, q[..., 0] - 0.5], order=1, mode="grid-constant", cval=0.0)

    # Only a far edge within the tolerance counts: the ink must hold up to its near end
    # (looked at every 2 px), and the far edge is read in half pixels beyond.
    start = max(1.0, w - tol - 1.0)
    held = (sample(np.arange(1.0, start, 2.0)) >= 0.5).all(axis=1) if start > 1.0 else np.ones(len(edge), bool)
    step = 0.5
    steps = np.arange(start, w + tol + 1.0 + step, step)
    cov = sample(steps)
    below = cov < 0.5
    rows = np.arange(len(edge))
    first = np.argmax(below, axis=1)
    found = held & below[rows, first] & (first > 0)
    j = np.maximum(first, 1)
    before, after = cov[rows, j - 1], cov[rows, j]
    width = steps[j - 1] + step * (before - 0.5) / np.maximum(before - after, 1e-9)
    half = np.where(found & (np.abs(width - w) < tol), width / 2.0, w / 2.0)
    size = max(3, int(round(w / 2.0 / RESAMPLE_STEP)) | 1)
    return ndi.median_filter(half, size=size, mode="wrap")


@dataclass(frozen=True)
class ClassicalCompleter:
    smooth_angle: float = 25.0
    """Degrees: a label change where the outline turns less than this passes smoothly."""
    corner_angle: float = 40.0
    """Degrees: a convex turn above this at a label change is a T-junction corner."""
    min_run: float = 0.6
    """Label runs shorter than ``min_run * w`` along the outline are noise."""
    trim: float = 1.0
    """Visible spans are cut back by ``trim * w`` at hidden spans (the junction corner)."""
    tangent_window: float = 2.5
    """Tangents at span ends are measured over ``tangent_window * w``."""
    merge_cost: float = 1.5
    """Extra cost of joining two different fragments (prefers closing a fragment alone)."""
    relatable_angle: float = 60.0
    """Degrees: two fragments' ends can be joined only if each end's tangent points within
    this angle of the line to the other end, or if their lines meet as Kellman and
    Shipley's relatability asks (:func:`_relatable`)."""
    ellipse_tolerance: float = 0.04
    """Ellipse prior: max distance of visible outline points, as a share of ``w`` (plus 0.7 px)."""
    hiding_scale: float = 6.0
    """Bridge-cost difference that counts as one vote in the good-continuation cue (votes
    are capped at 1.5). Once these votes no longer reached the order's evidence
    (``hiding_in_order``), 8 -> 6 raised, SVG input, visible mIoU / PQ / amodal fully
    visible / partly hidden / order: ``cache/train6`` 93.07 / 88.88 / 97.50 / 79.30 / 86.84
    -> 93.09 / 88.92 / 97.50 / 79.31 / 86.96, ``cache/tune6`` 94.81 / 89.99 / 98.29 / 80.38 /
    91.90 -> 94.99 / 90.17 / 98.39 / 80.43 / 92.05 (PNG 94.67 / 90.14 / 97.52 / 80.25 / 91.89
    -> 94.86 / 90.33 / 97.63 / 80.30 / 92.14), ``cache/tune2`` 91.62 / 86.85 / 97.07 / 76.88
    / 80.61 -> 91.73 / 86.95 / 97.07 / 76.79 / 81.19. 4 did better on tune6 and tune2 but
    cost ``cache/train6`` 0.17 of partly hidden mIoU; 2 lost fully visible mIoU on tune6
    (97.81)."""
    hull: bool = True
    """Convexity prior: grow each bridged part towards the convex hull of its completed
    outline (see :meth:`_hull_pockets`). Each concave pocket of the outline is closed by
    its hull chord where what fills the pocket is upper parts that lie mostly inside the
    hull (:attr:`hull_inside`) with depth evidence for being above (:attr:`hull_evidence`),
    and the part's own stroke. The outline stays a ring of the visible spans, bridges and
    chords, so the vector stage still reuses the input's curves along the visible spans.
    SVG input, visible mIoU / PQ / amodal fully visible / partly hidden / order,
    ``cache/train6`` (before the width gate, :attr:`hull_min_width`; rebuilt on 2026-12-19,
    the same cases give 93.73 / 89.47 / 98.18 / 79.54 / 89.16 with no hull):

    - no hull: 93.69 / 89.45 / 98.18 / 79.48 / 89.14 (fidelity 97.21);
    - the hull grown under every upper part (the old form, traced from the mask): 93.55 /
      89.19 / 96.97 / 81.30 / 89.09, fidelity 96.30 (shading crescents grown under the body
      beside them; the traced outline reused no input curve);
    - default (inside 0.6, evidence above 0.5): 93.70 / 89.44 / 98.14 / 79.48 -> **80.60** /
      89.14, fidelity 97.24;
    - inside 0.4 / 0.8 (evidence 0): 98.04 / 80.80 and 98.14 / 80.39 fully visible / partly
      hidden; evidence above 0 / 1 / rank alone (inside 0.6): 98.11 / 80.56, 98.14 / 80.53,
      97.96 / 80.73.

    ``cache/tune`` (100 cases, 6 and 14 px), no hull -> default: SVG partly hidden 78.9 ->
    79.3 (6 px 83.6 -> 83.4, 14 px 74.2 -> 75.2), PNG 78.5 -> 78.9; the other figures within
    0.1, PNG fidelity 96.9 -> 96.7."""
    settle_hull: bool = True
    """Once the order is known, grow parts the hull prior completed to their whole hull
    under the parts now above them that lie :attr:`settle_hull_inside` inside that hull
    (:meth:`settle`). During completion the upper parts are the provisional rank's. SVG
    input, fully visible / partly hidden mIoU (``benchmarks/compare.py``, cases better /
    worse), off -> on: ``cache/train6`` 98.30 / 80.88 -> 98.30 / 81.02 (22 / 7), ``cache/noto6``
    94.58 / 75.00 -> 94.55 / 75.31 (18 / 11). With any upper part (inside 0): 98.29 / 81.16
    and 94.37 / 75.37; bridged parts too (inside 0.6): 98.10 / 81.19 and 94.11 / 75.53. Where
    the order is wrong, the part grows under parts that truly lie below it. (Measured before
    :attr:`settle_ellipse`, with inside 0, off -> on: train6 98.14 / 80.67 -> 98.11 / 81.06,
    noto6 93.43 / 74.71 -> 93.22 / 74.92, ``cache/tune`` 97.98 / 79.54 -> 97.89 / 79.92.)"""
    settle_hull_inside: float = 0.6
    """:attr:`hull_inside` for :attr:`settle_hull`."""
    settle_hull_methods: tuple[str, ...] = ("hull",)
    """Completion methods :attr:`settle_hull` grows."""
    settle_box: bool = True
    """Once the order is known, a part that shows at :attr:`settle_box_corners` or more
    corners of its bounding box (that of its outline where it shows), and whose box lies,
    but for :attr:`settle_box_off` of its area, in the part and the parts now above it,
    becomes that box under those parts (:meth:`_settle_box`; its corners rounded about as
    the ones that show): the stacked pages of a book, a flag's field under its bands, a
    button's square under its symbol. What the box leaves out under the parts above (a
    bridge that swung wide) goes. SVG input, ``benchmarks/compare.py`` against
    ``settle_box=false`` (fully visible / partly hidden mIoU, cases better / worse in
    partly hidden): ``cache/train6`` 98.30 / 81.02 -> 98.30 / 81.22 (13 / 5), as PNG 97.60
    / 80.86 -> 97.60 / 81.06 (14 / 5); ``cache/noto6`` 94.55 / 75.31 -> 94.55 / 76.37 (16 /
    0). Fidelity falls by 0.02 to 0.04: a box's hidden edge that runs under an upper
    part's outline draws that stroke twice, a pixel wider where it is antialiased. With any
    number of corners, simulated on the default pipeline's parts: train6 fully visible
    -0.15 (a cricket's wing grown into its body, an envelope's flap down its front)."""
    settle_box_corners: int = 3
    """Corners of its bounding box at which a part must show for :attr:`settle_box`."""
    settle_box_fill: float = 0.45
    """Share of a corner's square (0.15 of the box's shorter side, at least 3 strokes) a
    part must fill to show at that corner, for :attr:`settle_box` (:func:`_box_corner`).
    At 0.35 no case of ``cache/train6`` or ``cache/noto6`` changes (SVG); at 0.6 train6's
    partly hidden gain falls from +0.19 to +0.11 (thin pages lose a corner)."""
    settle_box_off: float = 0.01
    """Share of the box that may lie outside the part and the parts above it (and is left
    out) for :attr:`settle_box`."""
    settle_box_border: float = 0.25
    """Share of the outline of what :attr:`settle_box` adds that must run along the box's
    edge: low where the box fills a pocket that the part surrounds on three sides (noto's
    blue book: the C of its pages' curl round the nested curl, 0.11, where the hidden
    corners of stacked pages and flags' fields give 0.43 to 0.61). SVG input, 0 -> 0.25
    (``benchmarks/compare.py``, on a first version of the step): ``cache/noto6`` fully
    visible 94.33 -> 94.56, partly hidden 76.26 -> 76.24; ``cache/train6`` 98.30 / 81.23
    -> 98.30 / 81.23."""
    settle_ellipse: tuple[str, ...] = ("hull", "bridge")
    """Once the order is known, parts completed by these methods whose outline where it
    shows is an ellipse become that ellipse under the parts now above them (:meth:`settle`,
    with the ellipse prior's tests). During completion the ellipse prior may only run under
    the parts that the provisional rank puts above (or that no vote relates); the outer band
    of twemoji's flying disc, whose far rim the swoosh hides, kept its hull there (amodal
    IoU 0.46, 0.96 as the ellipse). Empty turns it off. SVG input, partly hidden mIoU, off ->
    on: ``cache/train6`` 80.60 -> 80.88 (14 cases better, 2 worse; fully visible 98.29 ->
    98.30), ``cache/noto6`` 74.91 -> 75.00 (4 better, 0 worse); with ``visible`` as well
    80.85 and 75.00, fully visible -0.00 and -0.02; ``hull`` alone 80.74 and 74.91."""
    hull_inside: float = 0.6
    """Share of an upper part's visible area that must lie inside the convex hull for the
    hull to grow under it. A part sitting in another's hollow (an iris in an eye, a screen in
    a television's frame) lies inside the hollow part's hull; the body beside a shading
    crescent does not lie inside the crescent's, and the crescent is not grown under it."""
    hull_evidence: float | None = 0.5
    """The hull grows only under upper parts whose net junction and enclosure evidence for
    being above exceeds this (``None``: the provisional rank alone decides)."""
    hull_min_width: float = 2.5
    """The hull grows only parts whose visible mean width (:func:`_mean_width`) is at least
    this many stroke widths: a thin shading strip or crescent follows the body it lies on,
    and its concavity is its shape, not a hidden pocket. Chosen on ``cache/train6`` and
    ``cache/noto6`` (150 noto cases of the train split at 6 px, where shading strips are
    common), SVG input, fully visible / partly hidden mIoU, gate 0 / 2 / 2.5 / 3 (hull off):
    train6 98.14 / 80.66, 98.14 / 80.66, 98.15 / 80.61, 98.15 / 80.53 (98.18 / 79.54);
    noto6 93.03 / 74.76, 93.26 / 74.78, 93.48 / 74.74, 93.60 / 74.70 (93.55 / 73.42).
    ``cache/tune``, SVG / PNG partly hidden: 79.32 / 78.86 at 0, 79.21 / 78.77 at 2.5 (one or
    two 14 px cases), fully visible unchanged, PQ +0.06 / +0.01, order +0.06 / +0.07."""
    room_unrelated: bool = True
    """The ellipse prior may also run under parts that the provisional rank puts below but
    that no vote relates to (the far half of a saucer, which the dome behind it never
    touches: the rank's area tie-break puts the bigger part below). The order stage then
    puts them above. Bridges keep to the parts ranked above: with them too, ``cache/train6``
    (SVG) fell from 93.73 / 98.14 to 93.56 / 97.87 visible / fully visible mIoU. For the
    ellipse alone: partly hidden 80.63 -> 80.67, the other figures unchanged (``cache/noto6``
    and ``cache/tune``: unchanged)."""
    extend_parallel: bool = True
    """Bars going under an occluder continue as deep as they stay hidden (see _extension)."""
    extension_depths: tuple[float, ...] = (0.25, 0.4)
    """Depths tried for such bars, in bar widths (the deepest that stays hidden wins)."""
    hull_merge: bool = False
    """Join fragments whose joint convex hull hides under upper parts (_hull_objects). Off by
    default: on the tuning cases it joined as many fragments of different objects as of one
    (two lobes of a pepper either side of the middle one), and turning it off raised seg_miou
    / seg_pq on ``cache/tune6`` from 94.2 / 89.3 to 94.6 / 89.6 and on ``cache/tune2`` from
    91.4 / 86.0 to 91.6 / 86.2 (SVG input; PNG input: 94.5 / 89.9 to 94.3 / 89.7 and 90.6 /
    84.9 to 91.0 / 85.3)."""
    hull_single: bool = False
    """Also complete single occluded parts to their convex hull where that stays hidden."""
    use_ellipse: bool = True
    ellipse_min_span: float = 150.0
    """Degrees of the ellipse the visible outline must cover for the ellipse prior."""
    ellipse_max_growth: float = 3.0
    """The ellipse prior may at most multiply the visible area by this."""
    use_corners: bool = True
    hide_evidence: float | None = 0.0
    """A span of an outline is hidden under a neighbour that the provisional rank puts
    above only where the depth evidence (junction and enclosure votes) for that neighbour
    being above exceeds this, or, where that evidence is tied or absent, the
    good-continuation votes exceed :attr:`hide_continuation`. Where the rank rests on its
    tie-break alone (the stripes of a flag or a lantern, whose dividers meet the outline
    in T-junctions that vote both ways alike), parts are left as they are seen instead of
    being continued under their neighbours. ``None``: the rank alone decides. SVG input,
    visible mIoU / PQ / amodal fully visible / partly hidden / order, ``cache/train6``:
    rank alone 93.47 / 89.29 / 97.50 / 79.20 / 88.83; all votes above 1 (no evidence
    test) 93.63 / 89.18 / 97.99 / 79.06 / 88.77; evidence above 0 and no continuation
    test 93.65 / 89.36 / 98.26 / 79.41 / 88.54 (a microphone's head lost the band it
    wears: its two halves were no longer continued under it into one ball); evidence above
    0, else continuation above 0.5 / 1 / 1.4: 93.59 / 89.29 / 98.16 / 79.32 / 89.06, 93.69 /
    89.45 / 98.18 / 79.48 / 89.14 (default), 93.69 / 89.44 / 98.18 / 79.41 / 89.14; evidence
    above 0.5, else continuation above 1: 93.73 / 89.50 / 98.16 / 79.59 / 89.03.
    ``cache/tune`` (100 cases, 6 and 14 px), rank alone -> default, SVG 90.0 / 84.9 / 97.8 /
    78.3 / 89.3 -> 90.4 / 85.3 / 98.0 / 78.9 / 89.5, PNG 89.6 / 84.2 / 97.0 / 77.7 / 88.4 ->
    90.1 / 84.7 / 97.2 / 78.5 / 88.4."""
    hide_continuation: float = 1.0
    """See :attr:`hide_evidence`."""
    hiding_in_order: bool = False
    """Also pass the good-continuation votes (:meth:`_hiding_votes`) on to the order stage
    as depth evidence. They pick which spans of an outline are hidden well (without them,
    ``cache/train6`` visible mIoU / PQ fall from 93.07 / 88.90 to 92.31 / 88.21), but as
    evidence of the final order they are a coin toss: on the 3,160 overlapping pairs of
    ``cache/train6`` they point the right way for 751 and the wrong way for 721 (junction
    votes: 1,098 against 247). So by default they shape the provisional rank only. SVG input,
    order on/off: ``cache/train6`` 85.30 -> 86.84, ``cache/tune6`` 91.86 -> 91.90 (PNG 91.30
    -> 91.89), ``cache/tune2`` 79.38 -> 80.61; the other figures within 0.1."""
    join_min_contact: float = 0.65
    """Two fragments that the matching joins into one object by a bridge each way must meet
    across at least this share of the narrower one's width there (0: any contact), else
    each is closed alone (:meth:`_narrow_joins`). The contact is the distance between the
    two bridges' middles, across their direction; the width is that of the fragment's
    outline within twice the contact (at least 4 strokes) of its ends at those bridges. The
    stacked boxes of a data-backup icon, whose right sides line up under a band that hides
    the gap between them, met across a 20 px strip of boxes 325 px wide (0.33 of the width
    near the strip) and became one C of two boxes. A bar under a band, a drum under its
    hoop, the halves of a U under its buckle and the pieces of a convex part meet across
    their whole width (about 1). On ``cache/train6`` (SVG) the joins below 0.6 all joined two
    true parts (a ribbon's loops 0.18, meat and its bone 0.50, a balloon and its knot 0.54,
    an envelope's flap and letter 0.55), those above 0.7 one part but for a bathtub's rim
    (0.77); on ``cache/noto6`` a basketball's seams rightly at 0.91 and 0.95, and the pieces of
    a dollar sign's S (already mixed with the bar's) at 0.45 and 0.74.
    ``benchmarks/compare.py`` against 0 (visible mIoU / fully visible / partly hidden /
    order, cases better / worse in visible mIoU): train6 93.97 / 98.30 / 81.22 / 89.29 ->
    94.37 / 98.35 / 81.43 / 89.34 (5 / 0), as PNG 93.40 / 97.60 / 81.06 / 89.18 -> 93.73 /
    97.64 / 81.28 / 89.28 (4 / 0); noto6 88.60 / 94.55 / 76.37 / 79.94 -> 88.59 / 94.55 /
    76.35 / 79.98 (0 / 1, the dollar sign). Against the narrower fragment's whole extent
    instead (an L's extent is its height, not its arm's width), train6 is the same, noto6
    88.57 / 94.55 / 76.33 / 79.91."""

    def complete(
        self, drawing: Drawing, parts: Sequence[VisiblePart], *, above: Sequence[tuple[int, int]] = ()
    ) -> list[AmodalPart]:
        """Complete every part. ``above``: pairs of part ids ``(upper, lower)`` that a user
        holds in that order: the provisional rank keeps them, the upper part may hide the
        lower one's outline, and they travel to the order stage as depth evidence."""
        w = float(drawing.stroke_width)
        shape = drawing.shape
        n = len(parts)
        part_map = np.full(shape, -1, dtype=np.int64)
        for i, p in enumerate(parts):
            part_map[p.mask] = i

        # 1. Outline centre lines and the neighbour across the stroke at every vertex.
        contours: dict[int, _Contour] = {}
        white = ~drawing.ink
        for i, p in enumerate(parts):
            if p.kind != "closed":
                continue
            face = p.face if p.face is not None else (p.mask & white)
            c = self._contour(i, face, part_map, drawing.coverage, white, w, blur=drawing.source_pixel)
            if c is not None:
                contours[i] = c

        # 2. Junction votes -> provisional order.
        votes = np.zeros((n, n))
        transitions = []
        for c in contours.values():
            self._region_votes(c, votes)
            transitions.extend(self._transitions(c, w))
        self._junction_votes(transitions, votes, w)
        evidence = votes.copy()
        self._hiding_votes(contours, votes, w)
        if self.hiding_in_order:
            evidence = votes
        index_of = {p.id: i for i, p in enumerate(parts)}
        unknown = sorted({k for pair in above for k in pair if k not in index_of})
        if unknown:
            raise ValueError(f"no part with id {', '.join(map(str, unknown))} to hold in order")
        fixed = tuple((index_of[a], index_of[b]) for a, b in above)
        for a, b in fixed:
            for m in {id(votes): votes, id(evidence): evidence}.values():
                m[a, b] = max(m[a, b], m[b, a]) + PIN_VOTES
                m[b, a] = 0.0
        rank = self._provisional_rank(parts, votes, fixed)

        # 3. Visible spans, hidden spans and their ends.
        exits: list[_End] = []
        entries: list[_End] = []
        blocks: dict[tuple[int, int], tuple[int, int]] = {}  # (part, block) -> (entry idx, exit idx)
        for i, c in contours.items():
            self._ends(c, rank, w, exits, entries, blocks, evidence, votes)

        # 4. Match exits to entries (good continuation), assemble completed outlines.
        # A bridge may run over upper parts and over the part's own stroke (the ink within
        # one stroke width of its face: the nearest-face split gives half of it to the
        # neighbour, but it is this part's outline).
        ranks = rank_map(part_map, rank)
        ink = drawing.ink

        def unrelated_below(members, top):
            """Parts the provisional rank puts below ``members`` that no vote relates to
            them (see :attr:`room_unrelated`)."""
            loose = [
                j for j in range(n)
                if j not in members and rank[j] < top and not any(votes[j, m] or votes[m, j] for m in members)
            ]
            if not loose:
                return np.zeros(shape, dtype=bool)
            lut = np.zeros(n + 1, dtype=bool)  # part_map's -1 reads the last entry
            lut[loose] = True
            return lut[part_map]

        own_ink = {
            i: dilate(parts[i].face if parts[i].face is not None else parts[i].mask, w + 0.5) & ink
            for i in contours
        }
        room: dict[tuple[int, int], np.ndarray] = {}
        pairs = {(e.part, f.part) for e in exits for f in entries if e.part == f.part or e.occluders & f.occluders}
        for k, m in pairs:
            if (m, k) in room:
                continue
            top = max(rank[k], rank[m])
            room[(k, m)] = (ranks > top) | own_ink[k] | own_ink[m]
        touching = set()
        for k, m in pairs:
            if k != m and _touch(parts[k].mask, parts[m].mask):
                touching.update({(k, m), (m, k)})
        objects = self._assemble(contours, exits, entries, blocks, room, w, frozenset(touching))
        if self.hull_merge:
            related = {
                (e.part, f.part)
                for e in exits
                for f in entries
                if e.part != f.part and e.occluders & f.occluders and _relatable(e, f, self.relatable_angle)
            }
            objects = self._hull_objects(objects, parts, contours, ranks, rank, own_ink, related, w, shape)

        # 5. Shapes, priors, constraint -> amodal masks.
        done: set[int] = set()
        out: list[AmodalPart] = []
        for members, rings, own_pts in objects:
            done.update(members)
            top = max(rank[m] for m in members)
            mine = np.logical_or.reduce([own_ink[m] for m in members])
            region = (ranks > top) | mine
            # Computed only where the ellipse prior needs it (a lookup over the raster).
            ellipse_room = (
                (lambda region=region, members=members, top=top: region | unrelated_below(members, top))
                if self.room_unrelated
                else None
            )
            hull_from = self._hull_source(parts, members, rank, evidence, part_map, mine, w)
            out.append(self._build(parts, members, rings, own_pts, contours, region, w, shape, hull_from, ellipse_room))
        for i, p in enumerate(parts):
            if i in done:
                continue
            if i in contours:
                region = (ranks > rank[i]) | own_ink[i]
                out.append(self._build(parts, [i], [contours[i].pts], None, contours, region, w, shape))
            else:
                out.append(
                    AmodalPart(
                        id=p.id, visible=p.mask, amodal=p.mask.copy(), kind=p.kind,
                        fragments=(p.id,), method="visible",
                    )
                )
        # The junction and enclosure votes travel with the parts as depth evidence for the
        # order stage (the good-continuation votes too with ``hiding_in_order``).
        index = {p.id: i for i, p in enumerate(parts)}
        result = []
        for a in out:
            rows = [index[f] for f in a.fragments]
            above: dict[int, float] = {}
            for j in range(n):
                if j in rows:
                    continue
                net = float(evidence[rows, j].sum() - evidence[j, rows].sum())
                if net > 0:
                    above[parts[j].id] = net
            result.append(replace(a, above=above))
        result.sort(key=lambda a: a.id)
        return result

    def _hull_source(self, parts, members, rank, evidence, part_map, mine, w):
        """What :meth:`_hull_pockets` may grow ``members`` under, or None where the hull
        prior does not apply (off, or a part thinner than :attr:`hull_min_width`)."""
        if not self.hull or _mean_width(np.logical_or.reduce([parts[m].mask for m in members])) < self.hull_min_width * w:
            return None
        top = max(rank[m] for m in members)
        uppers = [
            j for j in range(len(parts))
            if j not in members and rank[j] > top and (
                self.hull_evidence is None
                or float(evidence[j, members].sum() - evidence[members, j].sum()) > self.hull_evidence
            )
        ]
        return part_map, uppers, mine

    def settle(self, drawing: Drawing, stack: Sequence[AmodalPart]) -> list[AmodalPart]:
        """Once the order is known (``stack`` bottom to top), three refinements; what any
        of them adds lies under the parts now above.

        Each part completed by a method in :attr:`settle_ellipse` whose outline, where it
        shows, is an ellipse by the ellipse prior's tests becomes that ellipse under the
        parts now above it (:meth:`_settle_ellipse`).

        With :attr:`settle_hull`, each other part the hull prior grew (method ``hull``)
        grows to its whole convex hull where the parts now above it paint that lie
        :attr:`settle_hull_inside` inside the hull (:meth:`_hull_pockets`; during completion
        only the upper parts that the provisional rank puts above could fill a pocket). See
        :attr:`settle_hull`.

        Then, with :attr:`settle_box`, a part that shows at three corners of its bounding
        box, the rest of which the parts now above it hide, becomes that box
        (:meth:`_settle_box`)."""
        settle_hull = self.hull and self.settle_hull
        if not (settle_hull or self.settle_ellipse or self.settle_box) or len(stack) < 2:
            return list(stack)
        w = float(drawing.stroke_width)
        shape = drawing.shape
        n = len(stack)
        visible = [np.zeros(shape, dtype=bool) for _ in range(n)]
        covered = np.zeros(shape, dtype=bool)
        above = [covered] * n
        for k in range(n - 1, -1, -1):
            above[k] = covered.copy()
            visible[k] = stack[k].amodal & ~covered
            covered |= stack[k].amodal
        part_map = np.full(shape, -1, dtype=np.int64)
        for k, v in enumerate(visible):
            part_map[v] = k
        seen = [_Seen(v) for v in visible]
        any_upper = replace(self, hull_inside=self.settle_hull_inside)
        out = list(stack)
        for k, p in enumerate(stack):
            if p.shape is None or p.outline is None or len(p.outline) != 1 or not above[k].any():
                continue
            if p.method in self.settle_ellipse:
                grown = self._settle_ellipse(p, above[k], drawing.ink, w)
                if grown is not None:
                    out[k] = grown
                    continue
            if settle_hull and p.method in self.settle_hull_methods:
                out[k] = self._settle_hull(any_upper, p, k, seen, part_map, above[k], drawing.ink, w) or p
            if self.settle_box:
                out[k] = self._settle_box(out[k], above[k], drawing.ink, w) or out[k]
        return out

    @staticmethod
    def _settle_hull(any_upper, p, k, seen, part_map, above, ink, w) -> AmodalPart | None:
        """``p`` (``k`` in the stack) grown to its hull under the parts above (the hull
        pockets of ``any_upper``, whose uppers are all parts above ``k``), or None."""
        shape = above.shape
        mine = p.visible & ink
        ring = any_upper._hull_pockets(p.outline[0], p.shape, seen, part_map, list(range(k + 1, len(seen))), mine, w, shape)
        if ring is None:
            return None
        grown = geo.fill_rings([ring], shape)
        painted = dilate(grown, w / 2.0)
        if np.count_nonzero(painted & ~(above | p.amodal)) > w:
            return None  # the new outline would show: keep the part as it is
        amodal = (painted & above) | p.amodal
        if np.count_nonzero(amodal & ~p.amodal) <= w * w:
            return None
        return replace(p, amodal=amodal, shape=grown, outline=(ring,))

    def _settle_box(self, p: AmodalPart, above: np.ndarray, ink: np.ndarray, w: float) -> AmodalPart | None:
        """``p`` grown to its bounding box under ``above`` (the parts now above it), or None
        where its shape fills fewer than :attr:`settle_box_corners` corners of the box, more
        than :attr:`settle_box_off` of the box would lie outside the part and ``above``, or
        the grown outline would show. The box is that of the part's outline (its stroke's
        centre line) where it shows, its corners rounded as the sharpest of the corners that
        show, a little sharper."""
        if p.shape is None or p.outline is None or len(p.outline) != 1 or not above.any():
            return None
        ring = np.asarray(p.outline[0], dtype=np.float64)
        h, wd = above.shape
        cols = np.clip(np.floor(ring[:, 0]).astype(int), 0, wd - 1)
        rows = np.clip(np.floor(ring[:, 1]).astype(int), 0, h - 1)
        free = ring[~dilate(above, w / 2.0)[rows, cols]]  # the outline where it shows
        if len(free) < 12:
            return None
        x0, y0 = free.min(axis=0)
        x1, y1 = free.max(axis=0)
        shown = bbox(p.shape & ~above)  # and its region where it shows, to the pixel
        if shown is None:
            return None
        x0, x1 = min(x0, shown[1].start), max(x1, shown[1].stop)
        y0, y1 = min(y0, shown[0].start), max(y1, shown[0].stop)
        side = min(x1 - x0, y1 - y0)
        corner = max(3.0 * w, 0.15 * side)
        if side < 2.5 * corner:
            return None
        radii = []
        for cx, cy, sx, sy in ((x0, y0, 1, 1), (x1, y0, -1, 1), (x0, y1, 1, -1), (x1, y1, -1, -1)):
            if not _box_corner(p.shape, cx, cy, sx, sy, corner, self.settle_box_fill):
                continue
            # how far in along the diagonal the shape begins: r (sqrt 2 - 1) for a corner of radius r
            t = np.arange(0.0, corner, 0.5)
            rows = np.clip((cy + sy * t / math.sqrt(2.0)).astype(int), 0, p.shape.shape[0] - 1)
            cols = np.clip((cx + sx * t / math.sqrt(2.0)).astype(int), 0, p.shape.shape[1] - 1)
            hit = np.flatnonzero(p.shape[rows, cols])
            radii.append((t[hit[0]] if hit.size else corner) / (math.sqrt(2.0) - 1.0))
        if len(radii) < self.settle_box_corners:
            return None
        # The least radius, a little less: a box corner a pixel too sharp stays a superset
        # of a corner that shows (a pixel too round would cut it).
        box_ring = geo.rounded_rect_points(x0, y0, x1, y1, max(0.0, min(radii) - 2.0))
        box = geo.fill_rings([box_ring], above.shape)
        mine = p.visible & ink
        region = box & (p.shape | erode(above | mine, w / 2.0))
        if np.count_nonzero(box & ~region) > self.settle_box_off * np.count_nonzero(box):
            return None  # the box would show on paper
        if np.count_nonzero(p.shape & ~region & ~dilate(above, w / 2.0)) > w:
            return None  # the box would cut the part where it shows
        take = region & ~p.shape
        if np.count_nonzero(take) <= w * w:
            return None
        if self.settle_box_border > 0:
            edge = take & ~erode(take, 1.0)
            rim = box & ~erode(box, 2.0)
            if np.count_nonzero(edge & rim) < self.settle_box_border * np.count_nonzero(edge):
                return None
        new_ring = _merged_outline(ring, region)
        if new_ring is None:
            return None
        grown = geo.fill_rings([new_ring], above.shape)
        painted = dilate(grown, w / 2.0)
        if np.count_nonzero(painted & ~(above | p.amodal)) > w:
            return None  # the new outline would show
        # What the box leaves out under the parts above (a bridge that swung wide) goes.
        amodal = (p.amodal & ~above) | (painted & above) | p.visible
        if np.count_nonzero(amodal & ~p.amodal) <= w * w:
            return None
        return replace(p, amodal=amodal, shape=grown, outline=(new_ring,), method="box")

    def _settle_ellipse(self, p: AmodalPart, above: np.ndarray, ink: np.ndarray, w: float) -> AmodalPart | None:
        """``p`` completed to the ellipse through its outline where the outline shows (not
        under ``above``, the parts now above it), or None when that outline is no ellipse by
        the ellipse prior's tests (:meth:`_build`), the ellipse would leave out some of the
        part's shape, or its stroke would show on paper outside ``above`` and the part's own
        paint (on ``ink`` it draws nothing new). The part grows only under ``above``."""
        ring = p.outline[0]
        h, wd = above.shape
        cols = np.clip(np.floor(ring[:, 0]).astype(int), 0, wd - 1)
        rows = np.clip(np.floor(ring[:, 1]).astype(int), 0, h - 1)
        m = int(math.ceil(w)) + 2
        r0, c0 = max(0, rows.min() - m), max(0, cols.min() - m)
        near_above = dilate(above[r0 : rows.max() + m + 1, c0 : cols.max() + m + 1], w / 2.0)
        free = ring[~near_above[rows - r0, cols - c0]]
        if len(free) < 12:
            return None
        ell = geo.fit_ellipse(free)
        if ell is None:
            return None
        shape_area = float(np.count_nonzero(p.shape))
        if not (
            geo.ellipse_distance(ell, free).max() < 0.7 + self.ellipse_tolerance * w
            and math.pi * ell[2] * ell[3] < self.ellipse_max_growth * max(shape_area, 1.0)
            and _angular_span(ell, free) > self.ellipse_min_span
            and _coverage(ell, free, 1.5) > self.ellipse_min_span / 400.0
        ):
            return None
        outline = geo.ellipse_points(ell)
        if geo.signed_area(outline) < 0:
            outline = outline[::-1]
        grown = geo.fill_rings([outline], above.shape)
        box = bbox(grown | p.shape, m)
        if box is None:
            return None
        g = grown[box]
        if np.count_nonzero(p.shape[box] & ~dilate(g, 1.0)) > w:
            return None  # the ellipse would cut the part's shape
        shift = np.array([box[1].start, box[0].start], dtype=float)
        if _inside_fraction(outline - shift, above[box] | p.amodal[box] | ink[box], w) <= 0.97:
            return None  # its stroke would show (the ellipse prior's test)
        added = dilate(g, w / 2.0 + 0.5) & above[box] & ~p.amodal[box]
        if np.count_nonzero(added) <= w * w:
            return None
        amodal = p.amodal.copy()
        amodal[box] |= added
        return replace(p, amodal=amodal, shape=grown, outline=(outline,), method="ellipse")

    def cue_votes(self, drawing: Drawing, parts: Sequence[VisiblePart]) -> dict[str, np.ndarray]:
        """The depth votes of step 2, one ``(n, n)`` matrix per cue (``[i, j]``: part i above
        part j): ``enclosure``, ``junction`` and ``continuation`` (the good-continuation votes,
        which shape the provisional rank only unless ``hiding_in_order``). Their sum is what
        :meth:`complete` ranks by; for audits (``benchmarks/order_cues.py``)."""
        w = float(drawing.stroke_width)
        n = len(parts)
        part_map = np.full(drawing.shape, -1, dtype=np.int64)
        for i, p in enumerate(parts):
            part_map[p.mask] = i
        white = ~drawing.ink
        contours = {}
        for i, p in enumerate(parts):
            if p.kind == "closed":
                c = self._contour(
                    i, p.face if p.face is not None else (p.mask & white), part_map, drawing.coverage, white, w,
                    blur=drawing.source_pixel,
                )
                if c is not None:
                    contours[i] = c
        out = {name: np.zeros((n, n)) for name in ("enclosure", "junction", "continuation")}
        transitions = []
        for c in contours.values():
            self._region_votes(c, out["enclosure"])
            transitions.extend(self._transitions(c, w))
        self._junction_votes(transitions, out["junction"], w)
        self._hiding_votes(contours, out["continuation"], w)
        return out

    # -- 1 ---------------------------------------------------------------------------
    def _contour(
        self, i: int, face: np.ndarray, part_map: np.ndarray, coverage: np.ndarray, white: np.ndarray, w: float,
        *, blur: float = 1.0,
    ) -> _Contour | None:
        """The centre line of the stroke around ``face``: the face's sub-pixel boundary (the
        0.5 level of the ink coverage) offset outward by half the stroke width, or, for a
        bitmap upsampled at least :data:`MIDLINE_BLUR` times (``blur``: canvas pixels per pixel
        of it), by half the stroke's own width where it is within :data:`MIDLINE_TOLERANCE`
        of the stroke width (:func:`_midline_offsets`)."""
        from skimage.measure import find_contours

        if not face.any():
            return None
        margin = int(math.ceil(w)) + 4
        box = bbox(face, margin)
        field_ = coverage[box].astype(np.float64)
        field_[white[box] & ~face[box]] = 1.0
        field_ = np.pad(field_, 1, constant_values=1.0)
        found = find_contours(field_, 0.5)
        rings = []
        for cc in found:
            if len(cc) < 4:
                continue
            ring = np.stack([cc[:, 1] - 1 + box[1].start + 0.5, cc[:, 0] - 1 + box[0].start + 0.5], axis=1)
            if np.allclose(ring[0], ring[-1]):
                ring = ring[:-1]
            if len(ring) >= 3:
                rings.append(ring)
        if not rings:
            return None
        areas = [abs(geo.signed_area(r)) for r in rings]
        edge = rings[int(np.argmax(areas))]
        if geo.signed_area(edge) < 0:
            edge = edge[::-1]
        holes = sum(1 for a in areas if a > 2.0) > 1
        edge = geo.resample_closed(edge, RESAMPLE_STEP)
        outer = geo.offset_closed(edge, _midline_offsets(edge, coverage, w, blur) if blur >= MIDLINE_BLUR else w / 2.0)
        if len(outer) < 8:
            return None
        outer = geo.resample_closed(outer, 1.0)
        labels = self._labels(i, outer, part_map, w)
        runs = _runs(labels, outer, self.min_run * w)
        if runs and runs[0][0] != 0:
            shift = runs[0][0]
            outer = np.roll(outer, -shift, axis=0)
            runs = [((a - shift) % len(outer), (b - shift) % len(outer) or len(outer), lab) for a, b, lab in runs]
            runs = _normalise_runs(runs, len(outer))
        pts = np.vstack([outer, outer[:1]])
        s = geo.arc_length(pts, closed=False)
        return _Contour(part=i, pts=outer, s=s, runs=runs, holes=holes)

    @staticmethod
    def _labels(i: int, ring: np.ndarray, part_map: np.ndarray, w: float) -> np.ndarray:
        """The part across the stroke at each vertex (-1: background).

        Walking out along the normal from the centre line, the first pixel that is not
        this part's decides: a neighbour's half of the stroke, or the background beyond
        this part's own stroke (whose outer half segmentation gives to this part), or,
        where two strokes merge into one thick line, whatever lies past it.
        """
        t = geo.tangents_closed(ring, 2)
        normal = np.stack([t[:, 1], -t[:, 0]], axis=1)  # outward for positive area
        h, wd = part_map.shape
        lab = np.full(len(ring), -1, dtype=part_map.dtype)
        pending = np.ones(len(ring), dtype=bool)
        for d in np.arange(max(0.75, 0.2 * w), 1.5 * w + 1.5, 1.0):
            q = ring[pending] + normal[pending] * d
            cols = np.clip(np.floor(q[:, 0]).astype(int), 0, wd - 1)
            rows = np.clip(np.floor(q[:, 1]).astype(int), 0, h - 1)
            seen = part_map[rows, cols]
            hit = seen != i
            idx = np.flatnonzero(pending)[hit]
            lab[idx] = seen[hit]
            pending[idx] = False
            if not pending.any():
                break
        return lab

    # -- 2 ---------------------------------------------------------------------------
    def _region_votes(self, c: _Contour, votes: np.ndarray) -> None:
        """Enclosure cues: a part whose outline borders other parts all round lies on top
        of the one it borders most (all of it: enclosed)."""
        i = c.part
        runs = c.runs
        if len(runs) == 1:
            lab = runs[0][2]
            if lab >= 0:
                votes[i, lab] += 3.0
            return
        if all(lab >= 0 for _, _, lab in runs):
            share: dict[int, float] = {}
            for start, end, lab in runs:
                share[lab] = share.get(lab, 0.0) + c.s[end] - c.s[start]
            best = max(share, key=share.get)
            votes[i, best] += 3.0 * share[best] / c.s[-1]

    def _transitions(self, c: _Contour, w: float) -> list[tuple[int, np.ndarray, float, int, int]]:
        """``(part, position, turn in degrees, label before, label after)`` at each place
        where the neighbour across the outline changes (turn > 0: convex)."""
        if len(c.runs) < 2:
            return []
        theta = _tangent_angles(c.pts)
        n = len(c.pts)
        total = c.s[-1]
        l1 = 1.0 * w
        l2 = l1 + max(2.0 * w, 8.0)
        out = []
        for r, (start, end, lab) in enumerate(c.runs):
            prev = c.runs[r - 1]
            tau = _turn_at(c, theta, start, prev, (start, end, lab), l1, l2, total, n)
            if tau is not None:
                out.append((c.part, c.pts[start].copy(), math.degrees(tau), prev[2], lab))
        return out

    def _junction_votes(self, transitions, votes: np.ndarray, w: float) -> None:
        """T-junction cues. Transitions of different outlines that meet at one junction
        are judged together: the outline that passes through most smoothly owns the
        stroke on both sides and is above the others. A transition seen on one outline
        only is judged alone: smooth means above both neighbours; a convex corner where
        the background meets a part means that part is above."""
        m = len(transitions)
        group = list(range(m))

        def find(x: int) -> int:
            while group[x] != x:
                group[x] = group[group[x]]
                x = group[x]
            return x

        radius = 2.0 * w + 2.0
        for x in range(m):
            px, posx, _, ax, bx = transitions[x]
            for y in range(x + 1, m):
                py, posy, _, ay, by = transitions[y]
                if px == py or float(np.linalg.norm(posx - posy)) > radius:
                    continue
                if px in (ay, by) or py in (ax, bx):
                    group[find(y)] = find(x)
        clusters: dict[int, list[int]] = {}
        for x in range(m):
            clusters.setdefault(find(x), []).append(x)
        for members in clusters.values():
            parts_in = {transitions[x][0] for x in members}
            if len(parts_in) >= 2:
                best = min(members, key=lambda x: abs(transitions[x][2]))
                rest = [abs(transitions[x][2]) for x in members if transitions[x][0] != transitions[best][0]]
                gap = min(rest) - abs(transitions[best][2])
                if abs(transitions[best][2]) <= self.smooth_angle + 15.0 and gap >= 15.0:
                    conf = float(np.clip(gap / 45.0, 0.3, 1.5))
                    top = transitions[best][0]
                    others = (parts_in | {transitions[best][3], transitions[best][4]}) - {top, -1}
                    for o in others:
                        votes[top, o] += conf
                    continue
            for x in members:
                i, _, deg, a, b = transitions[x]
                if abs(deg) < self.smooth_angle:
                    conf = 1.0 - abs(deg) / self.smooth_angle
                    for other in (a, b):
                        if other >= 0:
                            votes[i, other] += 0.5 + 0.5 * conf
                elif deg > self.corner_angle:
                    conf = min(1.0, (deg - self.corner_angle) / 30.0 + 0.5)
                    if a < 0 <= b:
                        votes[b, i] += conf
                    elif b < 0 <= a:
                        votes[a, i] += conf

    def _hiding_votes(self, contours: dict[int, _Contour], votes: np.ndarray, w: float) -> None:
        """Good-continuation cue for each pair of neighbours: hiding part i's outline under
        part j means bridging each span where i borders j; the pair's order that needs the
        gentler bridges is the likelier one."""
        cost: dict[tuple[int, int], float] = {}
        for i, c in contours.items():
            labels = {lab for _, _, lab in c.runs if lab >= 0}
            theta = _tangent_angles(c.pts)
            for j in labels:
                cost[(i, j)] = self._hiding_cost(c, j, theta, w)
        for (i, j), cij in cost.items():
            if i > j and (j, i) in cost:
                continue
            cji = cost.get((j, i))
            if cji is None:
                continue
            if not (np.isfinite(cij) or np.isfinite(cji)):
                continue
            diff = (min(cji, 50.0) - min(cij, 50.0))  # > 0: hiding i under j is easier
            weight = float(np.clip(abs(diff) / self.hiding_scale, 0.0, 1.5))
            if diff > 0:
                votes[j, i] += weight
            else:
                votes[i, j] += weight

    def _hiding_cost(self, c: _Contour, j: int, theta: np.ndarray, w: float) -> float:
        """Summed bridge cost of closing every span of ``c`` that borders part ``j``."""
        runs = c.runs
        k = len(runs)
        hidden = [lab == j for _, _, lab in runs]
        if all(hidden):
            return math.inf
        total = 0.0
        for r in range(k):
            if not hidden[r] or hidden[r - 1]:
                continue
            # Block of consecutive runs bordering j starting at r.
            last = r
            while hidden[(last + 1) % k]:
                last = (last + 1) % k
            before = runs[r - 1]
            after = runs[(last + 1) % k]
            len_before = _run_length(c, before[0], before[1])
            len_after = _run_length(c, after[0], after[1])
            i_exit = _index_at(c, runs[r][0], -min(self.trim * w, 0.3 * len_before))
            i_entry = _index_at(c, after[0], min(self.trim * w, 0.3 * len_after))
            e = _end_at(c, theta, i_exit, -min(self.tangent_window * w, 0.5 * len_before), 0, ())
            f = _end_at(c, theta, i_entry, min(self.tangent_window * w, 0.5 * len_after), 0, ())
            _, bend = self._bridge(e, f, w)
            total += bend
        return total

    @staticmethod
    def _provisional_rank(parts: Sequence[VisiblePart], votes: np.ndarray, fixed=()) -> np.ndarray:
        from semlayer.stages.order import OrderProblem, check_fixed, respect_fixed, solve, tie_break

        n = len(parts)
        areas = [int(p.mask.sum()) for p in parts]
        pairwise = votes + tie_break(areas)
        if n > 14:
            # Greedy for very many parts: sort by net votes, ties by area.
            net = votes.sum(axis=1) - votes.sum(axis=0)
            order = list(respect_fixed(sorted(range(n), key=lambda k: (net[k], -areas[k])), check_fixed(n, fixed)))
        else:
            order = list(solve(OrderProblem(n, (), pairwise, None, check_fixed(n, fixed)), solver="dp").order)
        rank = np.zeros(n, dtype=np.int64)
        for r, k in enumerate(order):
            rank[k] = r
        return rank

    # -- 3 ---------------------------------------------------------------------------
    def _ends(self, c, rank, w, exits, entries, blocks, evidence=None, votes=None) -> None:
        i = c.part
        hidden = [
            lab >= 0 and rank[lab] > rank[i] and self._hides(lab, i, evidence, votes) for _, _, lab in c.runs
        ]
        # A visible span shorter than a couple of stroke widths between hidden spans gives
        # no reliable ends to continue from: treat it as hidden.
        k = len(c.runs)
        for r, (start, end, _) in enumerate(c.runs):
            length = _run_length(c, start, end)
            if not hidden[r] and hidden[r - 1] and hidden[(r + 1) % k] and length < 2.0 * w:
                hidden[r] = True
        if not any(hidden) or all(hidden):
            return
        # Own blocks: maximal runs of consecutive non-hidden runs (cyclic).
        k = len(c.runs)
        first = next(r for r in range(k) if hidden[r] and not hidden[(r + 1) % k])
        order = [(first + 1 + t) % k for t in range(k)]
        own_blocks: list[list[int]] = []
        occl_after: list[set[int]] = []
        current: list[int] = []
        for r in order:
            if not hidden[r]:
                current.append(r)
            else:
                if current:
                    own_blocks.append(current)
                    occl_after.append(set())
                    current = []
                occl_after[-1].add(c.runs[r][2])
        if current:
            own_blocks.append(current)
            occl_after.append(set())
        theta = _tangent_angles(c.pts)
        for b, runs_idx in enumerate(own_blocks):
            start = c.runs[runs_idx[0]][0]
            end = c.runs[runs_idx[-1]][1]
            length = _run_length(c, start, end)
            trim = min(self.trim * w, 0.3 * length)
            win = min(self.tangent_window * w, 0.5 * length)
            i_entry = _index_at(c, start, trim)
            i_exit = _index_at(c, end, -trim)
            entries.append(_end_at(c, theta, i_entry, win, b, occl_after[b - 1]))
            exits.append(_end_at(c, theta, i_exit, -win, b, occl_after[b]))
            blocks[(i, b)] = (len(entries) - 1, len(exits) - 1)

    def _hides(self, upper: int, lower: int, evidence, votes) -> bool:
        """Whether part ``lower``'s outline may be hidden under the higher-ranked ``upper``
        (see :attr:`hide_evidence`)."""
        if self.hide_evidence is None or evidence is None or votes is None:
            return True
        net = float(evidence[upper, lower] - evidence[lower, upper])
        if net > self.hide_evidence:
            return True
        return net >= 0.0 and float(votes[upper, lower] - votes[lower, upper]) > self.hide_continuation

    # -- 4 ---------------------------------------------------------------------------
    def _assemble(self, contours, exits, entries, blocks, room, w, touching=frozenset()):
        """Match exits to entries and follow the links into closed outlines.

        ``room[(k, m)]``: where a bridge from part k to part m may run (upper parts' area
        and the two parts' own ink). A bridge that leaves it is not used; a span that
        no bridge can close keeps its visible outline (the hidden span of the contour,
        which runs along the occluder's stroke: no completion there, but nothing wrong
        drawn either).
        """
        ne = len(exits)
        if ne == 0:
            return []
        cost = np.full((ne, ne), np.inf)
        links: dict[tuple[int, int], np.ndarray] = {}
        for a, e in enumerate(exits):
            natural = _next_entry(e, blocks)
            for b, f in enumerate(entries):
                if e.part != f.part and not (
                    e.occluders & f.occluders
                    and (e.part, f.part) not in touching
                    and _relatable(e, f, self.relatable_angle)
                ):
                    continue
                key = (e.part, f.part) if (e.part, f.part) in room else (f.part, e.part)
                pts, bend = self._bridge(e, f, w)
                if _inside_fraction(pts[1:-1], room[key], w) >= 0.97:
                    value = bend + (self.merge_cost if e.part != f.part else 0.0)
                    cost[a, b] = value
                    links[(a, b)] = pts[1:-1]
                elif b == natural:
                    cost[a, b] = 8.0
                    links[(a, b)] = _span(contours[e.part], e.index, f.index)[1:-1]
                if b == natural and self.extend_parallel:
                    ext = self._extension(e, f, room[key], w)
                    if ext is not None and ext[1] < cost[a, b]:
                        cost[a, b] = ext[1]
                        links[(a, b)] = ext[0][1:-1]
            if not np.isfinite(cost[a]).any():
                b = natural
                cost[a, b] = 8.0
                links[(a, b)] = _span(contours[e.part], e.index, entries[b].index)[1:-1]
        match = min_cost_assignment(cost)
        for _ in range(4):
            narrow = self._narrow_joins(match, exits, entries, links, contours, w) if self.join_min_contact > 0 else []
            if not narrow:
                break
            for p, q in narrow:
                rows = [a for a, e in enumerate(exits) if e.part in (p, q)]
                cols = [b for b, f in enumerate(entries) if f.part in (p, q)]
                for a in rows:
                    for b in cols:
                        if exits[a].part != entries[b].part:
                            cost[a, b] = np.inf
                            links.pop((a, b), None)
                    if not np.isfinite(cost[a]).any():
                        b = _next_entry(exits[a], blocks)
                        cost[a, b] = 8.0
                        links[(a, b)] = _span(contours[exits[a].part], exits[a].index, entries[b].index)[1:-1]
            match = min_cost_assignment(cost)
        visited: set[tuple[int, int]] = set()
        cycles = []
        for key in sorted(blocks):
            if key in visited:
                continue
            pieces = []
            members = []
            own = []
            cur = key
            while cur not in visited:
                visited.add(cur)
                part, _ = cur
                i_in, i_out = blocks[cur]
                seg = _span(contours[part], entries[i_in].index, exits[i_out].index)
                pieces.append(seg)
                own.append(seg)
                members.append(part)
                b = int(match[i_out])
                if (i_out, b) not in links:
                    b = _next_entry(exits[i_out], blocks)
                    links[(i_out, b)] = _span(contours[part], exits[i_out].index, entries[b].index)[1:-1]
                pieces.append(links[(i_out, b)])
                cur = (entries[b].part, entries[b].block)
            ring = np.vstack([p for p in pieces if len(p)])
            cycles.append((set(members), ring, np.vstack(own)))
        # Parts sharing a cycle are one object.
        groups: list[tuple[set[int], list[np.ndarray], list[np.ndarray]]] = []
        for members, ring, own in cycles:
            merged = (set(members), [ring], [own])
            for g in [g for g in groups if g[0] & members]:
                merged[0].update(g[0])
                merged[1].extend(g[1])
                merged[2].extend(g[2])
                groups.remove(g)
            groups.append(merged)
        return [(sorted(m), rings, np.vstack(own)) for m, rings, own in groups]

    def _narrow_joins(self, match, exits, entries, links, contours, w) -> list[tuple[int, int]]:
        """Pairs of fragments that the matching joins by a bridge each way but that meet
        across less than :attr:`join_min_contact` of the narrower one's width there: the
        contact is the distance between the bridges' middles across their direction, the
        width that of the fragment's outline within twice the contact (at least 4 strokes)
        of its ends at those bridges."""
        cross: dict[tuple[int, int], list[tuple[np.ndarray, np.ndarray]]] = {}
        ends: dict[tuple[int, int], list[np.ndarray]] = {}
        for a, b in enumerate(match):
            e, f = exits[a], entries[int(b)]
            if e.part == f.part:
                continue
            pts = links.get((a, int(b)))
            mid = pts[len(pts) // 2] if pts is not None and len(pts) else (e.pos + f.pos) / 2.0
            cross.setdefault((e.part, f.part), []).append((np.asarray(mid, float), f.pos - e.pos))
            pair = (min(e.part, f.part), max(e.part, f.part))
            ends.setdefault(pair, []).extend([e, f])
        bad = []
        for (p, q), there in cross.items():
            if p > q or (q, p) not in cross:
                continue
            back = cross[(q, p)]
            d = sum(c for _, c in there) - sum(c for _, c in back)
            norm = float(np.linalg.norm(d))
            if norm < 1e-6:
                continue
            across = np.array([-d[1], d[0]]) / norm
            contact = max(abs(float(np.dot(m1 - m2, across))) for m1, _ in there for m2, _ in back)
            reach = max(2.0 * contact, 4.0 * w)
            width = np.inf
            for k in (p, q):
                pts = contours[k].pts
                at = np.array([x.pos for x in ends[(p, q)] if x.part == k])
                near = pts[np.min(np.linalg.norm(pts[:, None, :] - at[None, :, :], axis=2), axis=1) <= reach]
                if len(near):
                    width = min(width, float(np.ptp(near @ across)))
            if contact < self.join_min_contact * width:
                bad.append((p, q))
        return bad

    def _hull_objects(self, objects, parts, contours, ranks, rank, own_ink, related, w, shape):
        """Convexity prior. An occluded object whose visible outline's convex hull adds only
        area that upper parts hide takes the hull as its completion; two fragments whose
        joint hull passes the same test, that do not touch, and one of whose ends continues
        into the other's across a shared occluder are one object (a convex part cut in two
        by an occluder)."""
        items = [list(o) for o in objects]  # [members, rings, own_pts]

        def hull_of(members, own_pts):
            step = max(1, len(own_pts) // 400)
            ring = geo.convex_hull(own_pts[::step])
            if len(ring) < 3:
                return None
            top = max(rank[m] for m in members)
            region = (ranks > top) | np.logical_or.reduce([own_ink[m] for m in members])
            # Cheap test first: the hull's outline must run where it stays hidden.
            if _inside_fraction(geo.resample_closed(ring, 1.5), region, w) < 0.97:
                return None
            seen = geo.fill_rings([contours[m].pts for m in members if m in contours], shape)
            hull = geo.fill_rings([ring], shape)
            extra = hull & ~seen
            if not extra.any():
                return None
            box = bbox(hull, int(math.ceil(w)) + 2)
            centre = erode(region[box], max(0.0, w / 2.0 - 0.5))
            bad = np.count_nonzero(extra[box] & ~centre)
            if bad > 0.01 * np.count_nonzero(hull) + 2 * w:
                return None
            return ring, int(np.count_nonzero(extra))

        merged = True
        while merged:
            merged = False
            best = None
            for a in range(len(items)):
                for b in range(a + 1, len(items)):
                    ma, mb = items[a][0], items[b][0]
                    if not any((x, y) in related or (y, x) in related for x in ma for y in mb):
                        continue
                    if any(_touch(parts[x].mask, parts[y].mask) for x in ma for y in mb):
                        continue
                    h = hull_of(ma + mb, np.vstack([items[a][2], items[b][2]]))
                    if h is None:
                        continue
                    gap = float(np.linalg.norm(items[a][2].mean(axis=0) - items[b][2].mean(axis=0)))
                    if best is None or gap < best[0]:
                        best = (gap, a, b, h)
            if best is not None:
                _, a, b, (ring, _) = best
                items[a] = [sorted(items[a][0] + items[b][0]), [ring], np.vstack([items[a][2], items[b][2]])]
                items.pop(b)
                merged = True
        if self.hull_single:
            for item in items:
                h = hull_of(item[0], item[2])
                if h is not None and h[1] > w * w:
                    item[1] = [h[0]]
        return [tuple(i) for i in items]

    def _extension(self, e: _End, f: _End, room: np.ndarray, w: float) -> tuple[np.ndarray, float] | None:
        """Two straight, anti-parallel ends (the sides of a bar going under an occluder):
        continue both sides straight as deep under the occluders as they stay hidden, and
        close them with a square cap."""
        if not (e.straight and f.straight) or float(np.dot(e.tan, f.tan)) > -0.94:
            return None
        width = abs(float(np.cross(np.append(e.tan, 0), np.append(f.pos - e.pos, 0))[2]))
        if width < w:
            return None
        offset = float(np.dot(e.pos - f.pos, e.tan))
        best = None
        for depth in self.extension_depths:
            d = depth * width
            d_f = d + offset
            if d <= 0.5 or d_f <= 0.5:
                continue
            p1 = e.pos + d * e.tan
            p2 = f.pos - d_f * f.tan
            pts = np.vstack([
                e.pos + np.linspace(0, 1, max(2, int(d)))[:, None] * (p1 - e.pos),
                p1 + np.linspace(0, 1, max(2, int(width)))[1:, None] * (p2 - p1),
                p2 + np.linspace(0, 1, max(2, int(d_f)))[1:, None] * (f.pos - p2),
            ])
            if _inside_fraction(pts[1:-1], room, w) < 0.97:
                break
            best = pts
        if best is None:
            return None
        return best, 2.5

    def _bridge(self, e: _End, f: _End, w: float) -> tuple[np.ndarray, float]:
        """Points of the bridge from exit ``e`` to entry ``f`` and its bending cost."""
        chord = float(np.linalg.norm(f.pos - e.pos))
        if chord < 1e-6:
            return np.stack([e.pos, f.pos]), 0.0
        if self.use_corners and e.straight and f.straight:
            hit = geo.line_intersection(e.pos, e.tan, f.pos, f.tan)
            if hit is not None:
                a, b = hit
                turn = math.degrees(math.acos(float(np.clip(np.dot(e.tan, f.tan), -1, 1))))
                if a > 0.5 and b < -0.5 and 20.0 < turn < 160.0 and a < CORNER_LEGS * chord and -b < CORNER_LEGS * chord:
                    corner = e.pos + a * e.tan
                    n1 = max(2, int(a))
                    n2 = max(2, int(-b))
                    pts = np.vstack([
                        e.pos + np.linspace(0, 1, n1)[:, None] * (corner - e.pos),
                        corner + np.linspace(0, 1, n2)[1:, None] * (f.pos - corner),
                    ])
                    cost = math.radians(turn) ** 2 * 0.5 + 0.1 * (a - b) / max(chord, 1.0)
                    return pts, cost
        h0, h3 = geo.bridge_handles(e.pos, e.tan, f.pos, f.tan)
        n = max(4, int(chord * 1.3))
        pts = geo.cubic_points(e.pos, e.tan, f.pos, f.tan, h0, h3, n)
        return pts, _bending(pts, e.curvature, f.curvature)

    # -- 5 ---------------------------------------------------------------------------
    def _build(self, parts, members, rings, own_pts, contours, room, w, shape, hull_from=None, ellipse_room=None) -> AmodalPart:
        visible = np.logical_or.reduce([parts[m].mask for m in members])
        method = "bridge" if own_pts is not None else "visible"
        if own_pts is not None and self.use_ellipse and len(own_pts) >= 12:
            ell = geo.fit_ellipse(own_pts)
            if ell is not None:
                dist = geo.ellipse_distance(ell, own_pts)
                tol = 0.7 + self.ellipse_tolerance * w
                vis_area = sum(abs(geo.signed_area(contours[m].pts)) for m in members if m in contours)
                ell_area = math.pi * ell[2] * ell[3]
                span = _angular_span(ell, own_pts)
                if (
                    dist.max() < tol
                    and ell_area < self.ellipse_max_growth * max(vis_area, 1.0)
                    and span > self.ellipse_min_span
                    and _coverage(ell, own_pts, 1.5) > self.ellipse_min_span / 400.0
                ):
                    ring = geo.ellipse_points(ell)
                    if geo.signed_area(ring) < 0:
                        ring = ring[::-1]
                    # The ellipse runs along the visible outline too: its stroke may cross
                    # the part's own face there by the fit's tolerance.
                    if _inside_fraction(ring, room | visible, w) > 0.97:
                        rings = [ring]
                        method = "ellipse"
                    elif ellipse_room is not None:
                        wider = ellipse_room()
                        if _inside_fraction(ring, wider | visible, w) > 0.97:
                            rings = [ring]
                            method = "ellipse"
                            room = wider
        if own_pts is None and any(contours[m].holes for m in members if m in contours):
            method = "enclosed"
        shape_mask = geo.fill_rings(list(rings), shape)
        if own_pts is not None:
            # The completed outline must enclose what is seen of the part; a degenerate
            # cycle (tiny visible spans, a bridge that folds back) keeps the visible outline.
            seen = [contours[m].pts for m in members if m in contours]
            seen_mask = geo.fill_rings(seen, shape) if seen else shape_mask
            if any(geo.signed_area(r) <= 0 for r in rings) or (
                np.count_nonzero(shape_mask & seen_mask) < 0.9 * np.count_nonzero(seen_mask)
            ):
                rings, method = seen, "visible"
                shape_mask = seen_mask
        if self.hull and method == "bridge" and hull_from is not None and len(rings) == 1:
            ring = self._hull_pockets(rings[0], shape_mask, parts, *hull_from, w, shape)
            if ring is not None:
                grown = geo.fill_rings([ring], shape)
                if np.count_nonzero(grown & ~shape_mask) > w * w:
                    rings, shape_mask, method = [ring], grown | shape_mask, "hull"
        amodal = (dilate(shape_mask, w / 2.0 + 0.5) & (room | visible)) | visible
        ids = tuple(sorted(parts[m].id for m in members))
        return AmodalPart(
            id=ids[0],
            visible=visible,
            amodal=amodal,
            kind="closed",
            fragments=ids,
            shape=shape_mask,
            outline=tuple(rings) if rings is not None else None,
            method=method,
        )

    def _hull_pockets(self, ring, shape_mask, parts, part_map, uppers, mine, w, shape) -> np.ndarray | None:
        """``ring`` with its concave pockets filled where upper parts fill them, or None when
        no pocket fills.

        A pocket is the stretch of the ring between two consecutive vertices of its convex
        hull, with the area between that stretch and the hull chord. The area may be taken
        where it lies (half a stroke inside) in upper parts of ``uppers`` that have
        :attr:`hull_inside` of their visible area inside the hull, or in ``mine`` (the
        part's own stroke). A pocket all of which may be taken (but 3 %) is closed by its
        chord; one of which only some may be taken gets the outline of what may be taken in
        place of its stretch (a lobe of a lower part beside the upper one stays outside)."""
        ring = np.asarray(ring, dtype=np.float64)
        if len(ring) < 8 or not uppers:
            return None
        corners = geo.hull_vertex_indices(ring)
        if len(corners) < 3:
            return None
        hull = geo.fill_rings([ring[corners]], shape)
        inside = [
            j for j in uppers
            if np.count_nonzero(parts[j].mask & hull) >= self.hull_inside * max(np.count_nonzero(parts[j].mask), 1)
        ]
        if not inside:
            return None
        under = np.isin(part_map, inside)
        # A pocket's pixel may be taken where the stroke round it stays in what may be
        # painted: the upper parts, the part's own ink and its own painted area. (Taking
        # the own stroke's outer half as it is let a chord across a notch of the outline
        # paint the background in the notch: a house's shoulders beside its roof.)
        paintable = under | mine | dilate(shape_mask, w / 2.0)
        allowed = erode(paintable, w / 2.0) | shape_mask
        tight = erode(under | mine, w / 2.0) | shape_mask
        n = len(ring)
        pockets = []  # (a, b, idx, "chord" | "traced" | None)
        partial = np.zeros(shape, dtype=bool)
        for k, a in enumerate(corners):
            b = corners[(k + 1) % len(corners)]
            idx = np.arange(a, b if b > a else b + n) % n
            kind = None
            path = ring[np.append(idx, b)]
            if len(idx) > 2 and abs(geo.signed_area(path)) > w * w:
                pocket = geo.fill_rings([path], shape) & ~shape_mask
                extra = np.count_nonzero(pocket)
                taken = pocket & tight
                if extra and np.count_nonzero(pocket & ~allowed) <= 0.03 * extra:
                    kind = "chord"
                elif np.count_nonzero(taken) > w * w:
                    kind = "traced"
                    partial |= taken
            pockets.append((a, b, idx, kind))
        if not any(kind for *_, kind in pockets):
            return None
        traced = self._traced_outline(shape_mask | partial, ring) if partial.any() else None
        pieces: list[np.ndarray] = []
        for a, b, idx, kind in pockets:
            if kind == "chord":
                steps = max(int(np.linalg.norm(ring[b] - ring[a])), 1)
                t = np.linspace(0.0, 1.0, steps, endpoint=False)[:, None]
                pieces.append(ring[a] + t * (ring[b] - ring[a]))
                continue
            if kind == "traced" and traced is not None:
                stretch = _between(traced, ring[a], ring[b], 3.0 * _run_length_pts(ring[np.append(idx, b)]) + 4.0 * w)
                if stretch is not None:
                    pieces.append(stretch)
                    continue
            pieces.append(ring[idx])
        out = np.vstack(pieces)
        return out if geo.signed_area(out) > 0 else None

    @staticmethod
    def _traced_outline(mask: np.ndarray, like: np.ndarray) -> np.ndarray | None:
        """The outline of ``mask``'s largest region (pixel centres inside, as
        :func:`geo.fill_rings` fills), oriented as ``like``."""
        from skimage.measure import find_contours

        box = bbox(mask, 2)
        if box is None:
            return None
        found = find_contours(mask[box].astype(np.float64), 0.5)
        if not found:
            return None
        cc = max(found, key=len)
        out = np.stack([cc[:, 1] + box[1].start + 0.5, cc[:, 0] + box[0].start + 0.5], axis=1)
        if np.allclose(out[0], out[-1]):
            out = out[:-1]
        if len(out) < 8:
            return None
        if (geo.signed_area(out) > 0) != (geo.signed_area(like) > 0):
            out = out[::-1]
        return out

def rank_map(part_map: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """Provisional rank of the part visible at each pixel (-1 where none)."""
    lut = np.concatenate([[-1], rank])
    return lut[part_map + 1]


def _box_corner(shape: np.ndarray, cx: float, cy: float, sx: int, sy: int, size: float, fill: float = 0.45) -> bool:
    """Whether ``shape`` shows at the corner ``(cx, cy)`` of its box (``sx``, ``sy``: the
    directions into the box): ``fill`` or more of the square of side ``size`` there. A rounded
    corner fills 0.79 or more of a square no smaller than its radius, a thin L along two
    edges about half (half the square wide), a right-angled tip half; a corner that hides
    under other parts, little or nothing. (That the box lies in the part and the parts
    above it is tested apart.)"""
    h, wd = shape.shape
    c0, c1 = sorted((int(round(cx)), int(round(cx + sx * size))))
    r0, r1 = sorted((int(round(cy)), int(round(cy + sy * size))))
    cell = shape[max(r0, 0) : min(r1, h), max(c0, 0) : min(c1, wd)]
    return bool(cell.size) and float(cell.mean()) >= fill


def _merged_outline(ring: np.ndarray, grown: np.ndarray) -> np.ndarray | None:
    """The outline of the region ``grown``: ``ring`` itself where it still bounds
    ``grown``, the traced outline of ``grown`` where ``ring`` now runs inside it or outside
    it; None when ``grown`` is not one region."""
    traced = ClassicalCompleter._traced_outline(grown, ring)
    if traced is None or abs(geo.signed_area(traced)) < 0.9 * np.count_nonzero(grown):
        return None  # more than one region, or holes
    h, wd = grown.shape
    cols = np.clip(np.floor(ring[:, 0]).astype(int), 0, wd - 1)
    rows = np.clip(np.floor(ring[:, 1]).astype(int), 0, h - 1)
    inner = erode(grown, 2.0)[rows, cols] | ~dilate(grown, 2.0)[rows, cols]
    if not inner.any():
        return None
    if inner.all():
        return traced
    n = len(ring)
    start = int(np.flatnonzero(~inner)[0])
    order = (np.arange(n) + start) % n  # begins on a point that still bounds
    pieces: list[np.ndarray] = []
    k = 0
    while k < n:
        if not inner[order[k]]:
            pieces.append(ring[order[k]][None, :])
            k += 1
            continue
        j = k
        while j < n and inner[order[j]]:
            j += 1
        a, b = ring[order[k - 1]], ring[order[j % n]]
        da, db = np.linalg.norm(traced - a, axis=1), np.linalg.norm(traced - b, axis=1)
        i0, i1 = int(da.argmin()), int(db.argmin())
        if da[i0] > 3.0 or db[i1] > 3.0:
            return traced
        m = len(traced)
        stretch = traced[np.arange(i0, i1 if i1 > i0 else i1 + m) % m]
        pieces.append(stretch[1:] if len(stretch) > 1 else stretch)
        k = j
    out = np.vstack(pieces)
    return out if geo.signed_area(out) > 0 else None


def _run_length_pts(pts: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def _between(outline: np.ndarray, p: np.ndarray, q: np.ndarray, max_length: float) -> np.ndarray | None:
    """The stretch of the closed ``outline`` from its vertex nearest ``p`` forward to its
    vertex nearest ``q`` (``q``'s excluded), or None when either is more than 1.5 px off
    the outline or the stretch is longer than ``max_length``."""
    dp = np.linalg.norm(outline - p, axis=1)
    dq = np.linalg.norm(outline - q, axis=1)
    i, j = int(dp.argmin()), int(dq.argmin())
    if dp[i] > 1.5 or dq[j] > 1.5:
        return None
    n = len(outline)
    idx = np.arange(i, j if j > i else j + n) % n
    if len(idx) < 2:
        return None
    stretch = outline[idx]
    if _run_length_pts(np.vstack([stretch, outline[j]])) > max_length:
        return None
    return stretch


def _runs(labels: np.ndarray, ring: np.ndarray, min_len: float) -> list[tuple[int, int, int]]:
    """Cyclic runs of equal labels as ``(start, end, label)`` (end exclusive, may wrap),
    with runs shorter than ``min_len`` merged into a neighbour."""
    n = len(labels)
    change = np.flatnonzero(labels != np.roll(labels, 1))
    if change.size == 0:
        return [(0, n, int(labels[0]))]
    seg = np.linalg.norm(np.diff(np.vstack([ring, ring[:1]]), axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    runs = []
    for k, a in enumerate(change):
        b = change[(k + 1) % change.size]
        runs.append([int(a), int(b), int(labels[a])])

    def length(r):
        a, b = r[0], r[1]
        return cum[b] - cum[a] if b > a else cum[n] - cum[a] + cum[b]

    while len(runs) > 1:
        lengths = [length(r) for r in runs]
        k = int(np.argmin(lengths))
        if lengths[k] >= min_len:
            break
        prev, nxt = runs[k - 1], runs[(k + 1) % len(runs)]
        if prev[2] == nxt[2] and len(runs) > 2:
            prev[1] = nxt[1]
            runs.pop(k)
            runs.remove(nxt) if nxt in runs else None
        else:
            target = prev if length(prev) >= length(nxt) else nxt
            if target is prev:
                prev[1] = runs[k][1]
            else:
                nxt[0] = runs[k][0]
            runs.pop(k)
        # merge equal neighbours
        merged = []
        for r in runs:
            if merged and merged[-1][2] == r[2]:
                merged[-1][1] = r[1]
            else:
                merged.append(r)
        if len(merged) > 1 and merged[0][2] == merged[-1][2]:
            merged[-1][1] = merged[0][1]
            merged.pop(0)
        runs = merged
    if len(runs) == 1:
        return [(0, n, runs[0][2])]
    return [(a, b, lab) for a, b, lab in runs]


def _normalise_runs(runs, n):
    out = []
    for a, b, lab in runs:
        if b == 0:
            b = n
        out.append((a, b, lab))
    out.sort()
    return out


def _tangent_angles(pts: np.ndarray) -> np.ndarray:
    t = geo.tangents_closed(pts, 2)
    return np.arctan2(t[:, 1], t[:, 0])


def _window(c: _Contour, center: int, lo: float, hi: float, limit: tuple[int, int]) -> np.ndarray:
    """Vertex indices whose signed arc distance from ``center`` is in [lo, hi] and that lie
    within the run ``limit`` (start, end)."""
    n = len(c.pts)
    total = c.s[-1]
    idx = np.arange(n)
    d = c.s[:-1] - c.s[center]
    d = (d + total / 2) % total - total / 2
    a, b = limit
    inside = (idx >= a) & (idx < b) if b > a else ((idx >= a) | (idx < b))
    sel = idx[(d >= lo) & (d <= hi) & inside]
    dd = d[sel]
    return sel[np.argsort(dd)]


def _turn_at(c, theta, t, prev_run, run, l1, l2, total, n) -> float | None:
    """Tangent turn at vertex ``t`` (between ``prev_run`` and ``run``), each side's tangent
    angle extrapolated linearly to ``t`` from a window ``l1..l2`` away."""
    before = _window(c, t, -l2, -l1, (prev_run[0], prev_run[1]))
    after = _window(c, t, l1, l2, (run[0], run[1]))
    if before.size < 3 or after.size < 3:
        before = _window(c, t, -l2, -0.5 * l1, (prev_run[0], prev_run[1]))
        after = _window(c, t, 0.5 * l1, l2, (run[0], run[1]))
        if before.size < 3 or after.size < 3:
            return None
    def dist(idx):
        d = c.s[idx] - c.s[t]
        return (d + total / 2) % total - total / 2

    ang = np.unwrap(np.concatenate([theta[before], theta[after]]))
    ab, aa = ang[: before.size], ang[before.size :]
    db, da = dist(before), dist(after)
    fb = np.polyfit(db, ab, 1) if before.size >= 4 else (0.0, float(ab.mean()))
    fa = np.polyfit(da, aa, 1) if after.size >= 4 else (0.0, float(aa.mean()))
    # Curvature extrapolation is trusted only over a short distance.
    return float(fa[1] - fb[1])


def _index_at(c: _Contour, i: int, delta: float) -> int:
    """Vertex index at arc distance ``delta`` from vertex ``i`` (cyclic)."""
    n = len(c.pts)
    total = c.s[-1]
    target = (c.s[i % n] + delta) % total
    return int(np.searchsorted(c.s[:-1], target, side="right") - 1) % n


def _direction(c: _Contour, theta: np.ndarray, i: int, window: float) -> tuple[np.ndarray, bool]:
    """Unit contour direction at vertex ``i`` measured over ``window`` behind it
    (``window < 0``) or ahead of it; also whether that stretch is straight."""
    n = len(c.pts)
    j = _index_at(c, i, window)
    a, b = (j, i) if window < 0 else (i, j)
    idx = np.arange(a, b + 1) if b >= a else np.concatenate([np.arange(a, n), np.arange(0, b + 1)])
    if idx.size < 3:
        t = c.pts[(i + 1) % n] - c.pts[(i - 1) % n]
        return t / max(np.linalg.norm(t), 1e-9), False, 0.0
    pts = c.pts[idx]
    # Tangent at the end of the window nearest to i, by a quadratic fit in arc length.
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    s0 = s[-1] if window < 0 else 0.0
    deg = 2 if idx.size >= 6 else 1
    px = np.polyfit(s - s0, pts[:, 0], deg)
    py = np.polyfit(s - s0, pts[:, 1], deg)
    t = np.array([px[-2], py[-2]])
    t = t / max(np.linalg.norm(t), 1e-9)
    ang = np.unwrap(theta[idx])
    # Straight: the stretch nearest the end (up to 12 px) turns by less than 6 degrees.
    near = (s >= s[-1] - 12.0) if window < 0 else (s <= 12.0)
    straight = bool(np.ptp(ang[near]) < math.radians(6.0)) and s[-1] > 4.0
    curvature = float(np.polyfit(s, ang, 1)[0]) if idx.size >= 4 else 0.0
    return t, straight, curvature


def _run_length(c: _Contour, start: int, end: int) -> float:
    """Arc length from vertex ``start`` to vertex ``end`` (exclusive end; may wrap)."""
    return float(c.s[end] - c.s[start]) if end > start else float(c.s[-1] - c.s[start] + c.s[end])


def _end_at(c: _Contour, theta: np.ndarray, index: int, window: float, block: int, occluders) -> _End:
    """The contour end at vertex ``index``; ``window`` < 0 measures its tangent behind it
    (an exit), > 0 ahead of it (an entry)."""
    tangent, straight, curvature = _direction(c, theta, index, window)
    return _End(c.part, block, c.pts[index].copy(), tangent, straight, curvature, index, frozenset(occluders))


def _span(c: _Contour, i_from: int, i_to: int) -> np.ndarray:
    if i_to >= i_from:
        return c.pts[i_from : i_to + 1]
    return np.vstack([c.pts[i_from:], c.pts[: i_to + 1]])


def _next_entry(e: _End, blocks) -> int:
    """The entry of the block after ``e``'s block in the same contour."""
    own = sorted(b for (p, b) in blocks if p == e.part)
    nxt = own[(own.index(e.block) + 1) % len(own)]
    return blocks[(e.part, nxt)][0]


def _bending(pts: np.ndarray, k0: float = 0.0, k1: float = 0.0) -> float:
    """Scale-free bending energy of a polyline relative to the curvature its ends continue:
    ``sum((kappa - kappa_expected)^2 ds) * length``, ``kappa_expected`` going linearly from
    ``k0`` to ``k1`` (a circle continued as a circle costs nothing)."""
    d = np.diff(pts, axis=0)
    seg = np.linalg.norm(d, axis=1)
    keep = seg > 1e-9
    d, seg = d[keep], seg[keep]
    if len(d) < 2:
        return 0.0
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.diff(np.unwrap(ang))
    ds = 0.5 * (seg[1:] + seg[:-1])
    length = seg.sum()
    kappa = turn / np.maximum(ds, 1e-9)
    expected = np.linspace(k0, k1, kappa.size)
    return float(np.sum((kappa - expected) ** 2 * ds) * length)


def _inside_fraction(pts: np.ndarray, allowed: np.ndarray, w: float) -> float:
    """Share of points whose stroke (the point and about +-w/2 across the line, a pixel short
    of the stroke edge) lies in ``allowed``; 0 when the points leave ``allowed`` for more
    than half a stroke width in a row (points are about a pixel apart), since a stray
    excursion draws a visible stroke however short the rest keeps it."""
    if len(pts) < 2:
        return 1.0
    h, wd = allowed.shape
    d = np.gradient(pts, axis=0)
    nrm = np.linalg.norm(d, axis=1, keepdims=True)
    t = d / np.maximum(nrm, 1e-9)
    normal = np.stack([t[:, 1], -t[:, 0]], axis=1)
    ok = np.ones(len(pts), dtype=bool)
    band = max(0.0, w / 2.0 - 1.25)
    for off in (0.0, band, -band):
        q = pts + normal * off
        cols = np.floor(q[:, 0]).astype(int)
        rows = np.floor(q[:, 1]).astype(int)
        valid = (cols >= 0) & (cols < wd) & (rows >= 0) & (rows < h)
        hit = np.zeros(len(pts), dtype=bool)
        hit[valid] = allowed[rows[valid], cols[valid]]
        ok &= hit
    if not ok.all():
        bad = np.flatnonzero(np.diff(np.concatenate([[0], (~ok).astype(np.int8), [0]])))
        longest = int((bad[1::2] - bad[0::2]).max())
        if longest > max(3.0, w / 2.0):
            return 0.0
    return float(ok.mean())


def _relatable(e: _End, f: _End, max_angle: float) -> bool:
    """Exit ``e`` heads towards entry ``f`` and ``f`` continues from ``e``: each tangent
    points within ``max_angle`` of the chord between them, or (Kellman and Shipley's
    relatability) the exit's line ahead meets the entry's line behind, turning by at most
    :data:`RELATABLE_TURN` (so neither leg to that point is much longer than the chord). The
    chord test alone refuses a corner hidden off-centre: a bell's side and rim,
    cut where they meet by a slash, whose ends lay 0.45 and 0.87 chords from the corner
    (the side's tangent just over 60 degrees off the chord; the lines turn by 87)."""
    chord = f.pos - e.pos
    length = float(np.linalg.norm(chord))
    if length < 1e-6:
        return True
    c = chord / length
    limit = math.cos(math.radians(max_angle))
    if float(np.dot(e.tan, c)) >= limit and float(np.dot(f.tan, c)) >= limit:
        return True
    hit = geo.line_intersection(e.pos, e.tan, f.pos, f.tan)
    if hit is None:
        return False
    a, b = hit
    turn = math.degrees(math.acos(float(np.clip(np.dot(e.tan, f.tan), -1.0, 1.0))))
    return a > 0.0 and b < 0.0 and turn <= RELATABLE_TURN


def _mean_width(mask: np.ndarray) -> float:
    """Twice the area over the count of boundary pixels: a strip's width, about a disc's
    radius (a slanted edge has fewer boundary pixels than its length, up to 1/sqrt 2)."""
    area = np.count_nonzero(mask)
    if area == 0:
        return 0.0
    return 2.0 * area / max(np.count_nonzero(mask & ~erode(mask, 1)), 1)


def _touch(a: np.ndarray, b: np.ndarray, min_contact: int = 8) -> bool:
    from semlayer.stages.merge import _touch as touch

    return touch(a, b, min_contact)


def _coverage(ell, pts: np.ndarray, tol: float) -> float:
    """Share of the ellipse outline that lies within ``tol`` pixels of ``pts``."""
    ring = geo.ellipse_points(ell)
    step = max(1, len(pts) // 2000)
    sample = pts[::step]
    d = np.full(len(ring), np.inf)
    for chunk in range(0, len(sample), 256):
        part = sample[chunk : chunk + 256]
        d = np.minimum(d, np.linalg.norm(ring[:, None, :] - part[None, :, :], axis=2).min(axis=1))
    return float((d <= tol).mean())


def _angular_span(ell, pts: np.ndarray) -> float:
    """Degrees of the ellipse's parameter circle that the points cover (largest gap removed)."""
    cx, cy, a, b, ang = ell
    ca, sa = math.cos(ang), math.sin(ang)
    dx, dy = pts[:, 0] - cx, pts[:, 1] - cy
    u = (ca * dx + sa * dy) / a
    v = (-sa * dx + ca * dy) / b
    phi = np.sort(np.degrees(np.arctan2(v, u)))
    gaps = np.diff(np.concatenate([phi, phi[:1] + 360]))
    return float(360.0 - gaps.max())
