"""Polylines, mask contours and skeletons: corner detection and sharpening, band-limited
distances, crack rings against skimage's marching squares, centre lines of strokes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage as ndi

from semlayer.geometry.contours import (
    band_distance,
    crack_rings,
    dilate,
    mask_contours,
    polyline_frame,
    shape_from_painted,
)
from semlayer.geometry.polyline import (
    cumulative_length,
    dedupe,
    detect_corners,
    sharpen_corners,
    signed_area,
    turning_angles,
)
from semlayer.geometry.skeleton import extend_free_end, pair_through_junctions, refine_centre_line, skeleton_graph


def _blob(seed: int, shape=(60, 50)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return ndi.gaussian_filter(rng.random(shape), 1.5) > 0.5


def _square_ring(side: float = 20.0, step: float = 0.5) -> np.ndarray:
    s = np.arange(0.0, side, step)
    return np.concatenate(
        [
            np.stack([s, np.zeros_like(s)], 1),
            np.stack([np.full_like(s, side), s], 1),
            np.stack([side - s, np.full_like(s, side)], 1),
            np.stack([np.zeros_like(s), side - s], 1),
        ]
    )


# -- polylines ----------------------------------------------------------------------------
def test_polyline_basics():
    sq = _square_ring(4.0, 1.0)
    assert signed_area(sq) == 16.0  # clockwise on screen (y down) is positive
    assert signed_area(sq[::-1]) == -16.0
    assert cumulative_length(sq, closed=True)[-1] == 16.0
    assert dedupe(np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]), closed=True).tolist() == [
        [0.0, 0.0],
        [1.0, 0.0],
    ]


def test_corners_of_a_square_but_not_of_circles():
    sq = _square_ring()
    idx = detect_corners(sq, 2.0, closed=True)
    assert sorted(map(tuple, sq[idx].tolist())) == [(0.0, 0.0), (0.0, 20.0), (20.0, 0.0), (20.0, 20.0)]
    assert np.degrees(turning_angles(sq, 2.0, closed=True)[idx]) == pytest.approx([90.0] * 4)
    for r in (3.0, 10.0, 80.0):
        t = np.linspace(0, 2 * np.pi, int(8 * r), endpoint=False)
        circle = np.stack([r * np.cos(t), r * np.sin(t)], 1)
        assert len(detect_corners(circle, 2.0, closed=True)) == 0


def test_sharpen_restores_a_cut_corner():
    # An L whose corner at (10, 0) was cut by a chamfer.
    a = np.stack([np.arange(0.0, 9.0), np.zeros(9)], 1)
    b = np.array([[9.6, 0.4]])
    c = np.stack([np.full(9, 10.0), np.arange(1.0, 10.0)], 1)
    pts = np.vstack([a, b, c])
    out, corners, source = sharpen_corners(pts, np.array([9]), closed=False, cut=1.0, reach=3.0, max_reach=8.0)
    np.testing.assert_allclose(out[corners[0]], [10.0, 0.0], atol=1e-9)
    assert len(out) == len(source) and source[corners[0]] == 9


def test_polyline_frame_tangents_and_anchors_of_a_circle():
    t = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    rng = np.random.default_rng(3)
    ring = np.stack([40 * np.cos(t), 40 * np.sin(t)], 1) + rng.normal(0, 0.15, (300, 2))
    tangents, anchors = polyline_frame(ring, closed=True)
    true_t = np.stack([-np.sin(t), np.cos(t)], 1)
    assert np.degrees(np.arccos(np.clip((tangents * true_t).sum(1), -1, 1))).max() < 3.0
    # De-noised and not shrunk: radius close to 40 everywhere.
    assert np.abs(np.hypot(*anchors.T) - 40).max() < 0.15


# -- masks --------------------------------------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_band_distance_matches_the_full_distance_transform(seed):
    m = _blob(seed)
    full = ndi.distance_transform_edt(np.pad(m, 1))[1:-1, 1:-1]  # outside the array counts as background
    for radius in (1.0, 2.5, 6.0):
        np.testing.assert_allclose(band_distance(m, radius), np.minimum(full, radius), atol=1e-5)
    np.testing.assert_array_equal(dilate(m, 3.0), ndi.distance_transform_edt(~m) <= 3.0)


def test_band_distance_with_a_radius_past_the_integer_range():
    # Squared distances above 2**16 (a solid glyph gives a stroke "width" of hundreds of px).
    m = np.zeros((420, 400), bool)
    m[10:410, 20:390] = True
    full = ndi.distance_transform_edt(np.pad(m, 1))[1:-1, 1:-1]
    np.testing.assert_allclose(band_distance(m, 300.0), np.minimum(full, 300.0), atol=1e-3)


def test_shape_from_painted_round_trips():
    yy, xx = np.mgrid[:120, :120] + 0.5
    for w in (2.0, 6.0):
        painted = (xx - 60.3) ** 2 + (yy - 59.6) ** 2 < (40.0 + w / 2) ** 2
        shape = shape_from_painted(painted, w)
        true = (xx - 60.3) ** 2 + (yy - 59.6) ** 2 < 40.0**2
        assert (shape & true).sum() / (shape | true).sum() > 0.98
        back = dilate(shape, w / 2)
        assert (back & painted).sum() / (back | painted).sum() > 0.99


@pytest.mark.parametrize("seed", [0, 4, 7])
def test_crack_rings_match_marching_squares(seed):
    from skimage import measure

    m = _blob(seed)
    mine = crack_rings(m)
    theirs = measure.find_contours(np.pad(m, 1).astype(float), 0.5, positive_orientation="high")
    # skimage winds the other way; same vertices, same areas.
    mine_areas = sorted(round(signed_area(p), 6) for p, _ in mine)
    their_areas = sorted(round(-signed_area(np.stack([c[:-1, 1] - 0.5, c[:-1, 0] - 0.5], 1)), 6) for c in theirs)
    assert mine_areas == their_areas
    mine_pts = {tuple(p) for ring, _ in mine for p in np.round(ring, 6).tolist()}
    their_pts = {tuple(p) for c in theirs for p in np.round(np.stack([c[:, 1] - 0.5, c[:, 0] - 0.5], 1), 6).tolist()}
    assert mine_pts == their_pts


def test_mask_contours_outer_first_and_holes_reversed():
    m = np.zeros((12, 12), bool)
    m[1:11, 1:11] = True
    m[4:8, 4:8] = False
    rings = mask_contours(m)
    assert [c.hole for c in rings] == [False, True]
    assert signed_area(rings[0].points) > 0 > signed_area(rings[1].points)
    assert rings[0].area == pytest.approx(100 - 0.5)  # the crack midpoints cut each corner by 1/8
    assert np.all((rings[0].slack >= 0) & (rings[0].slack <= 0.5))


# -- skeletons ----------------------------------------------------------------------------
def _stroke(points, w: float, shape=(80, 120)) -> np.ndarray:
    yy, xx = np.mgrid[: shape[0], : shape[1]] + 0.5
    m = np.zeros(shape, bool)
    for (x0, y0), (x1, y1) in zip(points[:-1], points[1:]):
        for t in np.linspace(0, 1, int(4 * math.hypot(x1 - x0, y1 - y0)) + 2):
            m |= (xx - (x0 + t * (x1 - x0))) ** 2 + (yy - (y0 + t * (y1 - y0))) ** 2 <= (w / 2) ** 2
    return m


def test_skeleton_of_a_cross_continues_straight_through():
    m = _stroke([(10, 10), (110, 70)], 6) | _stroke([(10, 70), (110, 10)], 6)
    g = skeleton_graph(m, prune=6)
    deg = g.degree()
    assert sorted(deg[deg > 0].tolist()) == [1, 1, 1, 1, 4]  # the two junctions thinning makes are one
    lines = pair_through_junctions(g)
    assert len(lines) == 2
    for line in lines:  # each runs corner to opposite corner
        assert np.hypot(*(line[-1] - line[0])) > 100


def test_centre_line_refinement_and_end_extension():
    m = _stroke([(20, 40), (100, 40)], 6)  # even width: the skeleton sits half a pixel off
    g = skeleton_graph(m)
    (a, b, poly), = g.edges
    d = band_distance(m, 5.0)
    tangents = np.tile([1.0, 0.0], (len(poly), 1))
    refined = refine_centre_line(poly, tangents, d)
    assert np.abs(refined[5:-5, 1] - 40.0).max() < 0.05
    start = refined[np.argmin(refined[:, 0])]
    end = extend_free_end(start, np.array([-1.0, 0.0]), d, 3.0)
    assert end[0] == pytest.approx(20.0, abs=0.5)
