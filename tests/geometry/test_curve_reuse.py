"""Curve reuse on tiny shapes built in code: offsets, merges, and ring surgery."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semlayer.geometry import bezier as bz
from semlayer.geometry import curve_reuse as cr
from semlayer.geometry.svg_curves import CurveChain

K = 4.0 / 3.0 * (math.sqrt(2.0) - 1.0)


def circle_chain(cx: float, cy: float, r: float) -> np.ndarray:
    """Four quarter-circle cubics, clockwise on a y-down screen (x right, then down)."""
    q = np.array([[1.0, 0.0], [1.0, K], [K, 1.0], [0.0, 1.0]])
    rot = lambda p, k: np.stack([-p[:, 1], p[:, 0]], axis=1) if k % 2 else p  # noqa: E731
    quarters = [q]
    for _ in range(3):
        quarters.append(rot(quarters[-1], 1))
    chain = np.stack(quarters) * r + np.array([cx, cy])
    chain[1:, 0] = chain[:-1, 3]
    chain[-1, 3] = chain[0, 0]
    return chain


def square_chain(x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=np.float64)
    return np.stack([bz.line_cubic(corners[i], corners[(i + 1) % 4]) for i in range(4)])


def stroke(chain: np.ndarray, width: float = 6.0, closed: bool = True) -> CurveChain:
    lines = np.array([cr._is_line(s) for s in chain])
    return CurveChain(chain, closed, "stroke", width, lines, 0)


def polyline(chain: np.ndarray, spacing: float = 1.0) -> np.ndarray:
    """Points about ``spacing`` apart along a closed chain (each once)."""
    n = max(8, int(cr._lengths(chain).sum() / spacing))
    t = np.linspace(0.0, len(chain), n, endpoint=False)
    k = np.minimum(t.astype(int), len(chain) - 1)
    return cr._point_rows(chain[k], t - k)


def g1_errors(res: cr.RingReuse) -> list[float]:
    """Tangent angles (degrees) at both ends of every run of new (bridge) cubics."""
    c, reused = res.curves, res.reused
    n = len(c)
    out = []
    for i in range(n):
        j = (i + 1) % n
        if reused[i] != reused[j]:  # a reused piece meets a bridge here
            t_out = cr._end_tangents(c[i : i + 1], at_end=True)[0]
            t_in = cr._end_tangents(c[j : j + 1], at_end=False)[0]
            out.append(math.degrees(math.acos(float(np.clip(np.dot(t_out, t_in), -1, 1)))))
    return out


# -- offsets ------------------------------------------------------------------------------
def test_offset_of_a_line_is_an_exact_translation():
    line = bz.line_cubic(np.array([10.0, 20.0]), np.array([40.0, 20.0]))[None]
    off = cr.offset_toward(line, np.array([True]), 3.0)
    # The normal (-t_y, t_x) of a line running +x points +y (down on screen).
    np.testing.assert_array_equal(off.curves[0], line[0] + [0.0, 3.0])
    assert off.error.tolist() == [0.0]


@pytest.mark.parametrize("distance", [-7.0, 3.0])
def test_offset_of_a_circle_is_the_concentric_circle(distance):
    chain = circle_chain(100.0, 100.0, 40.0)
    off = cr.offset_toward(chain, np.zeros(4, bool), distance)
    assert len(off.curves) == 4  # one cubic each: a circular arc's offset is its scaled copy
    pts = bz.evaluate(off.curves, np.linspace(0, 1, 33)).reshape(-1, 2)
    # The normal of a clockwise (on screen) circle points inwards: +d shrinks it.
    radius = np.hypot(pts[:, 0] - 100, pts[:, 1] - 100)
    assert np.abs(radius - (40.0 - distance)).max() < 40 * 3e-4 + cr.OFFSET_TOLERANCE


def test_round_join_collapses_and_is_dropped():
    # An arc of radius w/2 around a centre-line corner, offset by w/2 towards its centre.
    arc = circle_chain(50.0, 50.0, 3.0)[:1]
    off = cr.offset_toward(arc, np.array([False]), 3.0)
    assert off.kept.tolist() == [False] and len(off.curves) == 0


def test_ink_side_reads_the_coverage():
    cov = np.zeros((40, 40))
    cov[10:16, :] = 1.0  # a horizontal stroke 6 px thick, y in [10, 16)
    top = bz.line_cubic(np.array([2.0, 10.0]), np.array([38.0, 10.0]))
    bottom = bz.line_cubic(np.array([38.0, 16.0]), np.array([2.0, 16.0]))
    outside = bz.line_cubic(np.array([2.0, 30.0]), np.array([38.0, 30.0]))
    assert cr.ink_side(np.stack([top, bottom, outside]), cov, probe=1.5).tolist() == [1, 1, 0]


def _stroke_coverage(chain: np.ndarray, width: float, size: int = 100) -> np.ndarray:
    """Coverage of a stroked chain, by distance from the centre line's dense samples."""
    pts = polyline(chain, 0.25)
    yy, xx = np.mgrid[0:size, 0:size] + 0.5
    d = np.hypot(xx[..., None] - pts[:, 0], yy[..., None] - pts[:, 1]).min(axis=-1)
    return (d <= width / 2).astype(np.float64)


def test_drawn_stretches_cut_a_clipped_circle_exactly():
    circle = circle_chain(50.0, 50.0, 30.0)  # starts at (80, 50), clockwise (down first)
    cov = _stroke_coverage(circle, 6.0)
    assert [len(p) for p, closed in cr.drawn_stretches(circle, True, cov, reach=2.0)] == [4]
    cov[:, 50:] = 0.0  # clipped to x < 50: the left half is drawn
    (piece, closed), = cr.drawn_stretches(circle, True, cov, reach=2.0)
    assert not closed
    # the left half, from the bottom to the top (ends within a sample spacing, or on a knot)
    assert piece[0, 0, 0] <= 50.5 and piece[-1, 3, 0] <= 50.5
    assert abs(piece[0, 0, 1] - 80.0) < 0.5 and abs(piece[-1, 3, 1] - 20.0) < 0.5
    on_circle = np.hypot(*(cr._point_rows(piece, np.full(len(piece), 0.3)) - 50.0).T)
    np.testing.assert_allclose(on_circle, 30.0, atol=0.01)  # pieces of the input's cubics
    assert cr.drawn_stretches(circle, True, np.zeros_like(cov)) == []


def test_drawn_stretches_bridge_short_gaps_and_need_the_whole_band():
    line = bz.line_cubic(np.array([5.0, 50.0]), np.array([95.0, 50.0]))[None]
    cov = _stroke_coverage(line, 8.0)
    cov[:, 40] = 0.0  # a one-pixel break: still drawn as one stretch
    assert len(cr.drawn_stretches(line, False, cov, reach=3.0)) == 1
    cov[:, 40:60] = 0.0  # a 20 px gap: two stretches, ending at it
    a, b = cr.drawn_stretches(line, False, cov, reach=3.0)
    assert abs(a[0][-1, 3, 0] - 40.0) <= 1.0 and abs(b[0][0, 0, 0] - 60.0) <= 1.0
    # a thinner stroke along the centre line does not cover the band of a wide one
    thin = _stroke_coverage(line, 2.0)
    assert len(cr.drawn_stretches(line, False, thin, reach=0.0)) == 1
    assert cr.drawn_stretches(line, False, thin, reach=3.0) == []


def test_samples_at_a_zero_length_handle_keep_a_direction_and_a_speed():
    seg = np.array([[[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]])  # p0 == p1
    xy, tan, _, uu, speed = cr._sample([seg])
    np.testing.assert_allclose(tan[0], [1.0, 0.0])  # towards p2, the limit direction
    np.testing.assert_allclose(tan[-1], [0.0, 1.0])
    assert speed.min() >= cr.SPEED_FLOOR * 20.0 - 1e-9  # the polygon is 20 long


def test_only_clipped_stroke_chains_are_cut_to_the_ink():
    circle = circle_chain(50.0, 50.0, 30.0)
    hidden = np.zeros((100, 100))  # e.g. all of it under a white face above
    free = cr.reuse_candidates([stroke(circle)], stroke_width=6.0, coverage=hidden)
    assert len(free) == 1 and np.array_equal(free.chains[0], circle)
    clipped = CurveChain(circle, True, "stroke", 6.0, np.zeros(4, bool), 0, clipped=True)
    assert len(cr.reuse_candidates([clipped], stroke_width=6.0, coverage=hidden)) == 0


# -- merges -------------------------------------------------------------------------------
def test_merge_restores_a_split_cubic_and_respects_corners_and_groups():
    quarter = circle_chain(0.0, 0.0, 50.0)[0]
    pieces = bz.split_at_many(quarter, np.array([0.25, 0.5, 0.75]))
    c, ln, g, err = cr.merge_segments(pieces, np.zeros(4, bool), np.zeros(4, int), tolerance=0.01)
    assert c.shape == (1, 4, 2) and err[0] <= 0.01
    # The same end points and tangents; within the tolerance of the quarter circle.
    np.testing.assert_array_equal(c[0, [0, 3]], quarter[[0, 3]])
    dist = bz.point_distance(c[0], bz.evaluate(quarter, np.linspace(0, 1, 33)))
    assert dist.max() < 0.01
    # Two groups are never merged across; nor is a corner (two sides of a square).
    c, _, g, _ = cr.merge_segments(pieces, np.zeros(4, bool), np.array([0, 0, 1, 1]), tolerance=0.01)
    assert len(c) == 2 and g.tolist() == [0, 1]
    sq = square_chain(0, 0, 10, 10)
    c, ln, _, _ = cr.merge_segments(sq, np.ones(4, bool), np.zeros(4, int), tolerance=0.5)
    assert len(c) == 4 and ln.all()
    # Collinear lines become one line.
    two = np.stack([bz.line_cubic(np.array([0.0, 0.0]), np.array([5.0, 0.0])), bz.line_cubic(np.array([5.0, 0.0]), np.array([9.0, 0.0]))])
    c, ln, _, _ = cr.merge_segments(two, np.ones(2, bool), np.zeros(2, int), tolerance=0.01)
    assert len(c) == 1 and ln.tolist() == [True]
    np.testing.assert_allclose(c[0], bz.line_cubic(np.array([0.0, 0.0]), np.array([9.0, 0.0])), atol=1e-9)


def _capsule(r: float, length: float, cap_cuts: tuple[float, ...]) -> np.ndarray:
    """A closed capsule (two straight sides, two round caps of radius ``r``), clockwise; the
    left cap's two quarter circles are cut at ``cap_cuts`` (parameters of the first)."""
    top0, top1 = np.array([0.0, -r]), np.array([length, -r])
    bot1, bot0 = np.array([length, r]), np.array([0.0, r])
    right = circle_chain(length, 0.0, r)  # quarters: +x to +y, +y to -x, -x to -y, -y to +x
    left = circle_chain(0.0, 0.0, r)
    segs = [bz.line_cubic(top0, top1), right[3], right[0], bz.line_cubic(bot1, bot0)]
    # the left cap from (0, r) through (-r, 0) to (0, -r): quarters 1 and 2 of the left circle
    first = bz.split_at_many(left[1], np.array(cap_cuts)) if cap_cuts else left[1][None]
    segs += list(first) + [left[2]]
    chain = np.array(segs, dtype=np.float64)
    chain[1:, 0] = chain[:-1, 3]
    chain[-1, 3] = chain[0, 0]
    return chain


def test_refit_puts_unequal_arcs_of_a_cap_into_two_cubics_and_keeps_the_lines():
    chain = _capsule(10.0, 50.0, (0.3, 0.7))
    assert len(chain) == 8
    c, err = cr.refit_chain(chain, closed=True, tolerance=0.15)
    assert len(c) == 6 and err <= 0.15
    # Closed and G1 everywhere (the capsule has no corner), straight sides kept exactly.
    np.testing.assert_array_equal(c[1:, 0], c[:-1, 3])
    np.testing.assert_array_equal(c[-1, 3], c[0, 0])
    te, ts = cr._end_tangents(c, at_end=True), cr._end_tangents(c, at_end=False)
    turns = np.degrees(np.arccos(np.clip((te * np.roll(ts, -1, axis=0)).sum(axis=1), -1, 1)))
    assert turns.max() < 0.1
    for line in chain[[0, 3]]:
        assert any(np.allclose(seg, line) for seg in c)
    # Within the tolerance of the original, both ways.
    dense = bz.evaluate(chain, np.linspace(0, 1, 41)).reshape(-1, 2)
    assert bz.point_distance(c, dense).max() <= 0.15
    assert bz.point_distance(chain, bz.evaluate(c, np.linspace(0, 1, 41)).reshape(-1, 2)).max() <= 0.15


def test_refit_of_a_finely_cut_circle_and_what_it_leaves_alone():
    circle = circle_chain(0.0, 0.0, 30.0)
    fine = np.concatenate([bz.split_at_many(q, np.array([0.2, 0.5, 0.9])) for q in circle])
    c, err = cr.refit_chain(fine, closed=True, tolerance=0.05)
    assert len(c) == 4 and err <= 0.05
    # A square: corners and lines only, nothing to refit.
    sq = square_chain(0, 0, 10, 10)
    c, err = cr.refit_chain(sq, closed=True, tolerance=0.5)
    np.testing.assert_array_equal(c, sq)
    assert err == 0.0
    # Tolerance 0 keeps every segment; a wavy run no single cubic follows is kept.
    c, _ = cr.refit_chain(fine, closed=True, tolerance=0.0)
    np.testing.assert_array_equal(c, fine)
    wave = np.array([[[0, 0], [2, 6], [4, 6], [6, 0]], [[6, 0], [8, -6], [10, -6], [12, 0]], [[12, 0], [14, 6], [16, 6], [18, 0]]], dtype=np.float64)
    c, _ = cr.refit_chain(wave, closed=False, tolerance=0.05)
    assert len(c) == 3
    with pytest.raises(ValueError):
        cr.refit_chain(fine, closed=True, tolerance=-1.0)


# -- ring surgery ---------------------------------------------------------------------------
def test_a_ring_along_a_closed_input_curve_takes_it_whole():
    chain = circle_chain(100.0, 100.0, 50.0)
    cand = cr.reuse_candidates([stroke(chain)], stroke_width=6.0)
    rng = np.random.default_rng(0)
    ring = polyline(chain) + rng.normal(0.0, 0.1, (1, 2))  # the completer's ring: close, not exact
    res = cr.reuse_ring(ring, cand, stroke_width=6.0)
    assert res is not None and res.bridges == 0
    np.testing.assert_array_equal(res.curves, chain)  # uncut, bit for bit
    assert res.reused_share == pytest.approx(1.0)


def test_hidden_span_gets_a_g1_bridge_and_kept_pieces_are_exact_subcurves():
    # A circle whose right third is hidden: the completer bridged it with a flatter curve.
    chain = circle_chain(100.0, 100.0, 50.0)
    cand = cr.reuse_candidates([stroke(chain)], stroke_width=6.0)
    pts = polyline(chain)
    ang = np.degrees(np.arctan2(pts[:, 1] - 100, pts[:, 0] - 100))
    hidden = np.abs(ang) < 50
    ring = pts.copy()
    # Pull the hidden span in towards the centre smoothly (a made-up completion).
    pull = np.cos(np.radians(ang[hidden]) * 90 / 50) * 12.0
    ring[hidden] -= (pts[hidden] - 100) / 50 * pull[:, None]
    res = cr.reuse_ring(ring, cand, stroke_width=6.0)
    assert res is not None and res.bridges >= 1
    assert max(g1_errors(res)) < 2.0
    # Every reused segment is the candidate's own curve between two parameters.
    for c, u0, u1, fwd in res.pieces:
        piece = cr._span(cand.chains[c], cand.closed[c], u0, u1, fwd)
        k = int(math.floor(min(u0, u1))) % 4
        t = np.linspace(0, 1, 7)
        src = bz.evaluate(piece[0], t)
        lo = u0 - math.floor(u0)
        want = bz.evaluate(chain[k], lo + t * (min(1.0, lo + 1.0) - lo) if len(piece) > 1 else lo + t * (u1 - u0))
        np.testing.assert_allclose(src, want, atol=1e-9)
    kept = res.curves[res.reused]
    assert np.abs(bz.point_distance(chain, bz.evaluate(kept, np.linspace(0, 1, 9)).reshape(-1, 2))).max() < 1e-9
    # About 5/18 of the circle was hidden.
    assert 0.6 < res.reused_share < 0.8
    assert res.curves[-1, 3].tolist() == res.curves[0, 0].tolist()


def test_corner_rounded_by_the_ring_is_taken_from_the_input():
    # A square centre line; the ring rounds its corners (as a face outline offset by w/2 does).
    sq = square_chain(50.0, 50.0, 150.0, 120.0)
    cand = cr.reuse_candidates([stroke(sq)], stroke_width=6.0)
    inner = np.array([[53.0, 53.0], [147.0, 53.0], [147.0, 117.0], [53.0, 117.0]])
    ring = []
    for i in range(4):
        a, b = inner[i], inner[(i + 1) % 4]
        d = (b - a) / np.linalg.norm(b - a)
        n = np.array([d[1], -d[0]])  # outwards for this clockwise (on screen) square
        steps = np.arange(0.0, np.linalg.norm(b - a), 1.0)
        ring.append(a + steps[:, None] * d + 3.0 * n)
        turn = np.linspace(0, math.pi / 2, 6)[1:-1]
        nxt = np.array([-n[1], n[0]]) * -1.0
        ring.append(b + 3.0 * (np.cos(turn)[:, None] * n + np.sin(turn)[:, None] * -nxt))
    res = cr.reuse_ring(np.vstack(ring), cand, stroke_width=6.0)
    assert res is not None
    assert len(res.curves) == 4 and res.reused.all() and res.bridges == 0
    np.testing.assert_allclose(np.sort(res.curves[:, 0], axis=0), np.sort(sq[:, 0], axis=0), atol=1e-9)


def test_no_contact_gives_none_and_bad_input_raises():
    cand = cr.reuse_candidates([stroke(circle_chain(100.0, 100.0, 50.0))], stroke_width=6.0)
    far = polyline(circle_chain(300.0, 300.0, 20.0))
    assert cr.reuse_ring(far, cand, stroke_width=6.0) is None
    with pytest.raises(ValueError, match="ring"):
        cr.reuse_ring(np.zeros((2, 2)), cand, stroke_width=6.0)
    with pytest.raises(ValueError, match="stroke_width"):
        cr.reuse_candidates([], stroke_width=0.0)


def test_neighbour_grid_finds_every_pair_within_the_radius():
    rng = np.random.default_rng(1)
    xy = rng.random((3000, 2)) * 100.0
    queries = rng.random((200, 2)) * 110.0 - 5.0
    qi, si = cr._Grid(xy, 1.5).pairs(queries, 1.5)
    dist = np.hypot(queries[:, None, 0] - xy[None, :, 0], queries[:, None, 1] - xy[None, :, 1])
    want = {tuple(p) for p in np.argwhere(dist <= 1.5).tolist()}
    assert set(zip(qi.tolist(), si.tolist())) == want and len(want) > 50


# -- compaction -----------------------------------------------------------------------------
def test_compaction_joins_collinear_lines_and_merges_bridges_but_keeps_reused_curves():
    # A ring: reused quarter circle, then a hidden span bridged by two smooth halves of one
    # cubic, then three collinear lines (one reused), closing back.
    arc = circle_chain(0.0, 0.0, 50.0)[0]  # (50, 0) -> (0, 50)
    tail = np.array([[0.0, 50.0], [-20.0, 50.0], [-40.0, 30.0], [-50.0, 0.0]])
    halves = np.stack(bz.split_at(tail, 0.4))
    pts = [np.array([-50.0, 0.0]), np.array([-50.0, -20.0]), np.array([-50.0, -35.0]), np.array([-50.0, -50.0])]
    lines = [bz.line_cubic(a, b) for a, b in zip(pts[:-1], pts[1:])]
    back = bz.line_cubic(pts[-1], arc[0])
    ring = np.stack([arc, *halves, *lines, back])
    reused = np.array([True, False, False, False, True, False, False])
    c, r = cr.compact_ring(ring, reused)
    assert len(c) == 4  # arc, one bridge, one line, the closing line
    assert r.tolist().count(True) == 1
    k = int(np.flatnonzero(r)[0])
    np.testing.assert_array_equal(c[k], arc)  # the reused curve is untouched
    # the merged bridge stays within the tolerance of the cubic the halves came from
    bridge = c[(k + 1) % len(c)]
    np.testing.assert_array_equal(bridge[[0, 3]], tail[[0, 3]])
    dist = cr._curve_distance(bridge[None], bz.evaluate(tail[None], np.linspace(0, 1, 41)).reshape(-1, 2))
    assert dist.max() <= cr.COMPACT_TOLERANCE
    # ... and the lines run straight through
    assert any(np.abs(s - bz.line_cubic(pts[0], pts[-1])).max() < 1e-9 for s in c)
    # closed and continuous
    np.testing.assert_array_equal(c[1:, 0], c[:-1, 3])
    np.testing.assert_array_equal(c[-1, 3], c[0, 0])


def test_compaction_leaves_corners_and_non_collinear_lines():
    sq = square_chain(0.0, 0.0, 10.0, 10.0)
    c, r = cr.compact_ring(sq, np.zeros(4, bool))
    np.testing.assert_array_equal(c, sq)
    assert not r.any()


def test_a_cut_near_a_knot_moves_to_it_and_leaves_no_sliver():
    # A circle hidden from just past the top knot (270 degrees on screen) to the right
    # knot: the contact stretch ends a pixel after the top knot.
    chain = circle_chain(100.0, 100.0, 50.0)
    cand = cr.reuse_candidates([stroke(chain)], stroke_width=6.0)
    pts = polyline(chain, spacing=0.5)
    ang = np.degrees(np.arctan2(pts[:, 1] - 100, pts[:, 0] - 100)) % 360
    gap_from = 270.0 + math.degrees(1.2 / 50.0)  # 1.2 px of arc past the knot
    hidden = ang > gap_from
    ring = pts.copy()
    pull = np.sin(np.radians((ang[hidden] - gap_from) * 180 / (360 - gap_from))) * 8.0
    ring[hidden] -= (pts[hidden] - 100) / 50 * pull[:, None]
    res = cr.reuse_ring(ring, cand, stroke_width=6.0)
    assert res is not None
    lengths = cr._lengths(res.curves)
    assert lengths.min() > cr.KNOT_SNAP_LENGTH
    # the reused stretch ends exactly on the top knot, not 1.2 px past it
    ends = np.concatenate([res.curves[res.reused][:, 0], res.curves[res.reused][:, 3]])
    assert np.hypot(*(ends - chain[3, 0]).T).min() < 1e-9


def _piece(segs: np.ndarray) -> cr._Piece:
    return cr._Piece(chain=0, forward=True, i0=0, i1=1, u0=0.0, u1=float(len(segs)), segs=segs.copy())


@pytest.mark.parametrize("gap", [0.3, 0.45])
def test_ends_a_sub_pixel_apart_are_joined_without_a_sliver_bridge(gap):
    # Two stretches of a gentle arc whose ends miss each other by less than half a pixel
    # (two candidates' cuts): they are joined at the midpoint, the handles moved along.
    left = np.array([[[0.0, 0.0], [10.0, 0.5], [20.0, 0.8], [30.0, 1.0]]])
    right = np.array([[[30.0 + gap, 1.0], [40.0, 1.2], [50.0, 1.5], [60.0, 2.0]]])
    p, q = _piece(left), _piece(right)
    new, bridges, corners = cr._fill_gap(p, q, np.zeros((0, 2)), 6.0, None)
    assert len(new) == 0 and bridges == 0 and corners == 0
    mid = np.array([30.0 + gap / 2, 1.0])
    np.testing.assert_allclose(p.segs[-1, 3], mid)
    np.testing.assert_allclose(q.segs[0, 0], mid)
    # the tangents at the join are the stretches' own: the handles moved with the ends
    np.testing.assert_allclose(p.segs[-1, 3] - p.segs[-1, 2], left[0, 3] - left[0, 2])
    np.testing.assert_allclose(q.segs[0, 1] - q.segs[0, 0], right[0, 1] - right[0, 0])
    assert gap / 2 <= cr.JOIN_DISTANCE / 2


def test_ends_a_pixel_apart_get_a_g1_bridge():
    left = np.array([[[0.0, 0.0], [10.0, 0.5], [20.0, 0.8], [30.0, 1.0]]])
    right = np.array([[[32.0, 1.1], [40.0, 1.2], [50.0, 1.5], [60.0, 2.0]]])
    p, q = _piece(left), _piece(right)
    gap = np.array([[30.5, 1.02], [31.0, 1.05], [31.5, 1.08]])
    new, bridges, _ = cr._fill_gap(p, q, gap, 6.0, None)
    assert bridges == len(new) >= 1
    np.testing.assert_array_equal(new[0, 0], left[0, 3])  # the stretches stay exact
    np.testing.assert_array_equal(new[-1, 3], right[0, 0])
