"""Cubic Bezier maths against analytic values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semlayer.geometry import bezier as bz

K = 4.0 / 3.0 * (math.sqrt(2.0) - 1.0)
# The classic quarter-circle cubic of radius 1 (from (1, 0) to (0, 1)).
QUARTER = np.array([[1.0, 0.0], [1.0, K], [K, 1.0], [0.0, 1.0]])
# A straight cubic whose handles are not at the thirds (uneven speed along the line).
UNEVEN_LINE = np.array([[0.0, 0.0], [0.5, 0.5], [3.5, 3.5], [4.0, 4.0]])
ARCH = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 2.0], [4.0, 0.0]])


# -- evaluation ---------------------------------------------------------------------------
def test_evaluate_shapes_and_values():
    batch = np.stack([QUARTER, ARCH])
    assert bz.evaluate(QUARTER, 0.0).tolist() == [1.0, 0.0]
    assert bz.evaluate(QUARTER, 1.0).tolist() == [0.0, 1.0]
    assert bz.evaluate(batch, 0.5).shape == (2, 2)
    assert bz.evaluate(batch, np.linspace(0, 1, 7)).shape == (2, 7, 2)
    # The arch's apex: B(1/2) = (P0 + 3 P1 + 3 P2 + P3) / 8.
    np.testing.assert_allclose(bz.evaluate(ARCH, 0.5), [2.0, 1.5], atol=1e-15)


def test_quarter_circle_radius_error():
    r = np.hypot(*bz.evaluate(QUARTER, np.linspace(0, 1, 2001)).T)
    # The well-known maximum radial error of this approximation: 2.7e-4 of the radius.
    assert abs(r.max() - 1.0) == pytest.approx(2.7253e-4, rel=2e-3)
    assert r.min() >= 1.0 - 1e-12  # it never dips inside the circle
    assert bz.evaluate(QUARTER, 0.5) == pytest.approx([math.sqrt(0.5)] * 2, abs=1e-15)


def test_tangents_of_known_cubic():
    c = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    t = bz.tangent(c, np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(t, [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]], atol=1e-15)
    # B'(1/2) = 3/4 (P1 - P0) + 3/2 (P2 - P1) + 3/4 (P3 - P2) = (0, 1.5)
    np.testing.assert_allclose(bz.derivative(c, 0.5), [0.0, 1.5], atol=1e-15)
    # Second derivative B''(0) = 6 (P2 - 2 P1 + P0).
    np.testing.assert_allclose(bz.derivative(c, 0.0, order=2), [-6.0, 6.0], atol=1e-15)
    # A zero-length handle: the limit direction (towards P2) at t = 0, from P1 at t = 1.
    c2 = np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 4.0], [3.0, 4.0]])
    np.testing.assert_allclose(bz.tangent(c2, 0.0), [0.6, 0.8], atol=1e-12)
    np.testing.assert_allclose(bz.tangent(c2, 1.0), [0.6, 0.8], atol=1e-12)
    np.testing.assert_allclose(bz.normal(c, 0.0), [0.0, 1.0], atol=1e-15)
    assert bz.curvature(QUARTER, 0.5) == pytest.approx(1.0, abs=0.01)
    with pytest.raises(ValueError, match="coincide"):
        bz.tangent(np.zeros((4, 2)), 0.5)


# -- subdivision --------------------------------------------------------------------------
@pytest.mark.parametrize("t", [0.0, 0.3, 0.5, 0.77, 1.0])
def test_split_halves_re_evaluate_to_the_original(t):
    left, right = bz.split_at(ARCH, t)
    u = np.linspace(0, 1, 11)
    np.testing.assert_allclose(bz.evaluate(left, u), bz.evaluate(ARCH, u * t), atol=1e-13)
    np.testing.assert_allclose(bz.evaluate(right, u), bz.evaluate(ARCH, t + u * (1 - t)), atol=1e-13)
    assert np.array_equal(left[3], right[0])
    assert np.array_equal(left[0], ARCH[0]) and np.array_equal(right[3], ARCH[3])


def test_split_at_many_is_an_exact_chain():
    ts = np.array([0.1, 0.4, 0.85])
    chain = bz.split_at_many(ARCH, ts)
    assert chain.shape == (4, 4, 2)
    bz.check_chain(chain, closed=False)
    assert np.array_equal(chain[0, 0], ARCH[0]) and np.array_equal(chain[-1, 3], ARCH[3])
    knots = np.concatenate([[0.0], ts, [1.0]])
    for k in range(4):
        u = np.linspace(0, 1, 5)
        np.testing.assert_allclose(
            bz.evaluate(chain[k], u), bz.evaluate(ARCH, knots[k] + u * (knots[k + 1] - knots[k])), atol=1e-13
        )
    with pytest.raises(ValueError, match="increasing"):
        bz.split_at_many(ARCH, np.array([0.5, 0.2]))


def test_subcurve_and_reverse():
    piece = bz.subcurve(ARCH, 0.8, 0.2)  # reversed piece
    np.testing.assert_allclose(bz.evaluate(piece, 0.0), bz.evaluate(ARCH, 0.8), atol=1e-14)
    np.testing.assert_allclose(bz.evaluate(piece, 1.0), bz.evaluate(ARCH, 0.2), atol=1e-14)
    np.testing.assert_allclose(bz.evaluate(bz.reverse(ARCH), 0.25), bz.evaluate(ARCH, 0.75), atol=1e-15)
    chain = bz.split_at_many(ARCH, np.array([0.5]))
    back = bz.reverse_chain(chain)
    bz.check_chain(back, closed=False)
    assert np.array_equal(back[0, 0], ARCH[3])


# -- measures -----------------------------------------------------------------------------
def test_arc_length():
    assert bz.arc_length(UNEVEN_LINE) == pytest.approx(4.0 * math.sqrt(2.0), rel=1e-10)
    assert bz.arc_length(UNEVEN_LINE, 0.0, 0.5) == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-10)
    # The quarter-circle cubic is a hair longer than pi / 2.
    assert bz.arc_length(QUARTER) == pytest.approx(math.pi / 2, rel=2e-4)
    lengths = bz.arc_length(np.stack([UNEVEN_LINE, 2 * UNEVEN_LINE]))
    np.testing.assert_allclose(lengths, [4 * math.sqrt(2), 8 * math.sqrt(2)], rtol=1e-10)


def test_bounding_box_uses_the_extremes():
    box = bz.bounding_box(np.array([[0.0, 0.0], [0.0, 4.0], [4.0, 4.0], [4.0, 0.0]]))
    np.testing.assert_allclose(box, [[0.0, 0.0], [4.0, 3.0]], atol=1e-12)
    # An S-curve overshoots its end points in x.
    s = np.array([[0.0, 0.0], [3.0, 1.0], [-2.0, 2.0], [1.0, 3.0]])
    box = bz.bounding_box(s)
    x = bz.evaluate(s, np.linspace(0, 1, 100001))[:, 0]
    assert box[0, 0] == pytest.approx(x.min(), abs=1e-8) and box[1, 0] == pytest.approx(x.max(), abs=1e-8)


def test_distance_to_a_line_like_cubic():
    pts = np.array([[0.0, 2.0], [3.0, 1.0], [-1.0, -1.0], [6.0, 4.0]])
    res = bz.nearest(UNEVEN_LINE, pts)
    # Perpendicular distances to y = x, clamped to the segment's ends for the outside ones.
    expected = [math.sqrt(2.0), math.sqrt(2.0), math.sqrt(2.0), math.hypot(2.0, 0.0)]
    np.testing.assert_allclose(res.distance, expected, atol=1e-9)
    np.testing.assert_allclose(bz.evaluate(UNEVEN_LINE, res.t[:2]), [[1.0, 1.0], [2.0, 2.0]], atol=1e-9)
    assert res.t[2] == 0.0 and res.t[3] == 1.0
    # On a chain, the nearest segment is reported.
    chain = bz.split_at_many(UNEVEN_LINE, np.array([0.5]))
    assert bz.nearest(chain, np.array([[3.5, 3.5]])).segment.tolist() == [1]


# -- construction -------------------------------------------------------------------------
def test_bridge_matches_tangents_and_positions():
    p0, p1 = np.array([1.0, 2.0]), np.array([7.0, -1.0])
    t0, t1 = np.array([1.0, 1.0]), np.array([0.2, -1.0])
    b = bz.bridge(p0, t0, p1, t1)
    assert np.array_equal(b[0], p0) and np.array_equal(b[3], p1)
    np.testing.assert_allclose(bz.tangent(b, 0.0), t0 / np.linalg.norm(t0), atol=1e-9)
    np.testing.assert_allclose(bz.tangent(b, 1.0), t1 / np.linalg.norm(t1), atol=1e-9)
    # Symmetric tangents: the classic circular handle, so a quarter circle comes back.
    q = bz.bridge(np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.array([-1.0, 0.0]))
    np.testing.assert_allclose(q, QUARTER, atol=1e-12)
    # Aligned tangents: a straight line with handles at the thirds.
    line = bz.bridge(np.zeros(2), np.array([1.0, 0.0]), np.array([3.0, 0.0]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(line, bz.line_cubic(np.zeros(2), np.array([3.0, 0.0])), atol=1e-12)
    with pytest.raises(ValueError, match="coincide"):
        bz.bridge(p0, t0, p0, t1)
    with pytest.raises(ValueError, match="non-zero"):
        bz.bridge(p0, np.zeros(2), p1, t1)


def test_polyline_to_cubics_is_exact():
    pts = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    closed = bz.polyline_to_cubics(pts, closed=True)
    assert closed.shape == (3, 4, 2)
    bz.check_chain(closed, closed=True)
    np.testing.assert_allclose(bz.evaluate(closed[0], 0.25), [0.5, 0.0])
    assert bz.polyline_to_cubics(pts, closed=False).shape == (2, 4, 2)


def test_check_chain_lists_problems():
    chain = bz.polyline_to_cubics(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]]), closed=False)
    broken = chain.copy()
    broken[1, 0] += 0.1
    with pytest.raises(ValueError, match="do not end where"):
        bz.check_chain(broken, closed=False)
    with pytest.raises(ValueError, match="closed chain"):
        bz.check_chain(chain, closed=True)


# -- fitting ------------------------------------------------------------------------------
def test_fit_sampled_circle_within_tolerance_with_few_segments():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    circle = np.stack([100 + 50 * np.cos(t), 80 + 50 * np.sin(t)], axis=1)
    chain = bz.fit_polyline(circle, 0.05, closed=True)
    bz.check_chain(chain, closed=True)
    assert 2 <= len(chain) <= 6
    assert bz.fit_error(chain, circle) <= 0.05
    r = np.hypot(*(bz.evaluate(chain, np.linspace(0, 1, 50)).reshape(-1, 2) - [100, 80]).T)
    assert np.abs(r - 50).max() < 0.06
    # G1 at every join (no corners on a circle).
    ends = bz.tangent(chain, 1.0)
    starts = np.roll(bz.tangent(chain, 0.0), -1, axis=0)
    np.testing.assert_allclose(ends, starts, atol=1e-9)


def test_fit_noisy_circle_with_tangents_and_slack():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 2 * np.pi, 600, endpoint=False)
    clean = np.stack([60 * np.cos(t), 60 * np.sin(t)], axis=1)
    noisy = clean + rng.uniform(-0.3, 0.3, clean.shape)
    tangents = np.stack([-np.sin(t), np.cos(t)], axis=1)
    chain = bz.fit_polyline(noisy, 0.35, closed=True, corners=None, slack=np.full(600, 0.3), tangents=tangents)
    assert len(chain) <= 6
    assert bz.fit_error(chain, noisy) <= 0.65 + 1e-9
    r = np.hypot(*bz.evaluate(chain, np.linspace(0, 1, 50)).reshape(-1, 2).T)
    assert np.abs(r - 60).max() < 0.35


def test_fit_keeps_detected_corners_and_makes_lines():
    side = np.linspace(0, 40, 41)[:-1]
    square = np.concatenate(
        [
            np.stack([side, np.zeros_like(side)], 1),
            np.stack([np.full_like(side, 40), side], 1),
            np.stack([40 - side, np.full_like(side, 40)], 1),
            np.stack([np.zeros_like(side), 40 - side], 1),
        ]
    )
    chain = bz.fit_polyline(square, 0.1, closed=True, corner_window=3.0)
    assert len(chain) == 4
    corners = sorted(map(tuple, chain[:, 0].round(9).tolist()))
    assert corners == [(0.0, 0.0), (0.0, 40.0), (40.0, 0.0), (40.0, 40.0)]
    for seg in chain:  # exact lines: handles at the thirds
        np.testing.assert_allclose(seg[1], seg[0] + (seg[3] - seg[0]) / 3, atol=1e-12)


def test_fit_open_polyline_keeps_its_ends_and_given_tangents():
    x = np.linspace(0, 30, 121)
    pts = np.stack([x, 5 * np.sin(x / 5)], axis=1)
    chain = bz.fit_polyline(pts, 0.02, start_tangent=np.array([1.0, 1.0]), end_tangent=np.array([1.0, 0.0]))
    bz.check_chain(chain, closed=False)
    assert np.array_equal(chain[0, 0], pts[0]) and np.array_equal(chain[-1, 3], pts[-1])
    np.testing.assert_allclose(bz.tangent(chain[0], 0.0), [math.sqrt(0.5)] * 2, atol=1e-12)
    np.testing.assert_allclose(bz.tangent(chain[-1], 1.0), [1.0, 0.0], atol=1e-12)
    assert bz.fit_error(chain, pts) <= 0.02 + 1e-9


def test_fit_validates_input():
    with pytest.raises(ValueError, match="tolerance"):
        bz.fit_polyline(np.zeros((3, 2)), 0.0)
    with pytest.raises(ValueError, match="shape"):
        bz.fit_polyline(np.zeros((3, 3)), 0.1)
    with pytest.raises(ValueError, match="distinct"):
        bz.fit_polyline(np.zeros((5, 2)), 0.1)
    with pytest.raises(ValueError, match="slack"):
        bz.fit_polyline(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]]), 0.1, slack=np.array([-1.0, 0.0, 0.0]))


def test_fit_closed_polyline_converts_a_polygon_exactly():
    poly = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]])
    chain = bz.fit_closed_polyline(poly, 0.01, corners=np.arange(4))
    np.testing.assert_allclose(chain, bz.polyline_to_cubics(poly, closed=True), atol=1e-12)


# -- offsetting ---------------------------------------------------------------------------
def test_offset_of_a_quarter_circle_is_a_concentric_arc():
    arc = 10.0 * QUARTER
    # The normal (-t_y, t_x) points to the centre on this counter-clockwise arc: -2 goes out.
    off = bz.offset(arc, -2.0, 0.01)
    assert off.max_error <= 0.01
    bz.check_chain(off.curves, closed=False)
    r = np.hypot(*bz.evaluate(off.curves, np.linspace(0, 1, 40)).reshape(-1, 2).T)
    assert np.abs(r - 12.0).max() < 0.02
    np.testing.assert_allclose(off.curves[0, 0], [12.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(bz.tangent(off.curves[0], 0.0), [0.0, 1.0], atol=1e-9)


@pytest.mark.parametrize("segments", [1, 7, 20_000])
def test_samples_by_length_are_spaced_along_the_chain_whatever_its_segments(segments):
    # A half circle of radius 50: two long arcs, or `segments` lines (20,000 tiny ones).
    theta = np.linspace(0.0, math.pi, segments + 1)
    pts = 50.0 * np.stack([np.cos(theta), np.sin(theta)], axis=1)
    if segments == 1:
        chain = bz.ellipse_arc_cubics((0.0, 0.0), (50.0, 50.0), 0.0, 0.0, math.pi)  # two cubics
    else:
        chain = np.stack([bz.line_cubic(a, b) for a, b in zip(pts[:-1], pts[1:])])
    got = bz.sample_by_length(chain, 2.0)
    length = float(np.sum(bz.arc_length(chain)))
    assert length / 2.0 <= len(got) <= 1.1 * length / 2.0 + 2
    np.testing.assert_allclose(got[0], chain[0, 0])
    np.testing.assert_allclose(got[-1], chain[-1, 3])
    gaps = np.linalg.norm(np.diff(got, axis=0), axis=1)
    assert gaps.max() <= 1.3 * 2.0 and np.median(gaps) > 1.8
    sagitta = 0.0 if segments == 1 else 50.0 * (1.0 - math.cos(math.pi / (2 * segments)))
    radii = np.linalg.norm(got, axis=1)
    assert np.all(radii <= 50.05) and np.all(radii >= 50.0 - sagitta - 0.05)  # on the chain
    with pytest.raises(ValueError, match="spacing"):
        bz.sample_by_length(chain, 0.0)
