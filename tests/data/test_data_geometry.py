"""Path data parsing, conversions and masks (semlayer.data.geometry)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semlayer.data.geometry import (
    PaintSpec,
    Placement,
    close_subpaths,
    coverage,
    format_path_data,
    from_pathops,
    painted_mask,
    painted_region,
    parse_path_data,
    stroke_outline,
    to_pathops,
    to_skia,
    visible_masks,
)


@pytest.mark.parametrize(
    "d, expected",
    [
        # relative moveto then implicit relative linetos, H/V, close
        ("m1 2 3 0v4h-3z", [("M", (1, 2)), ("L", (4, 2)), ("L", (4, 6)), ("L", (1, 6)), ("Z", ())]),
        # numbers glued together the way optimizers write them
        ("M1.5.5-1-2", [("M", (1.5, 0.5)), ("L", (-1, -2))]),
        # smooth cubic reflects the previous second control point
        ("M0 0C1 1 2 1 3 0S5-1 6 0", [("M", (0, 0)), ("C", (1, 1, 2, 1, 3, 0)), ("C", (4, -1, 5, -1, 6, 0))]),
        # smooth quadratic reflects the previous control point
        ("M0 0Q1 1 2 0T4 0", [("M", (0, 0)), ("Q", (1, 1, 2, 0)), ("Q", (3, -1, 4, 0))]),
        # drawing after Z starts a new subpath at the old start
        ("M1 1L2 1ZL1 3", [("M", (1, 1)), ("L", (2, 1)), ("Z", ()), ("M", (1, 1)), ("L", (1, 3))]),
        ("M0 0L1 x", None),
    ],
)
def test_parse_path_data(d, expected):
    if expected is None:
        with pytest.raises(ValueError, match="malformed"):
            parse_path_data(d)
        return
    got = parse_path_data(d)
    assert [c[0] for c in got] == [c[0] for c in expected]
    for (_, a), (_, b) in zip(got, expected):
        np.testing.assert_allclose(a, b)


def test_arcs_become_cubics_with_the_right_area():
    # A circle of radius 10 drawn as two arcs; compact flags ("01") as optimizers write them.
    cmds = parse_path_data("M0 10a10 10 0 1 0 20 0A10 10 0 10 0 10z")
    assert all(c[0] in "MCZ" for c in cmds)
    assert abs(to_pathops(cmds).area) == pytest.approx(math.pi * 100, rel=1e-3)
    # Radii too small for the endpoints are scaled up (a half circle of radius 5).
    half = parse_path_data("M0 0A1 1 0 0 1 10 0Z")
    assert abs(to_pathops(half).area) == pytest.approx(math.pi * 25 / 2, rel=1e-3)


def test_errors_name_the_problem():
    with pytest.raises(ValueError, match="moveto"):
        parse_path_data("L1 2")
    with pytest.raises(ValueError, match="arc flag"):
        parse_path_data("M0 0A1 1 0 2 0 3 3")


def test_close_subpaths_and_format_round_trip():
    cmds = close_subpaths(parse_path_data("M0 0h10v10h-10M20 20h5v5z"))
    assert [c[0] for c in cmds] == ["M", "L", "L", "L", "Z", "M", "L", "L", "Z"]
    text = format_path_data(cmds, decimals=2)
    assert text == "M0 0L10 0L10 10L0 10ZM20 20L25 20L25 25Z"
    assert parse_path_data(text) == [(l, tuple(float(v) for v in c)) for l, c in cmds]


def test_placement_fit_centres_the_view_box():
    p = Placement.fit((0, 0, 36, 18), 512, padding=16)
    assert p.scale == pytest.approx(480 / 36)
    assert p.offset == pytest.approx((16.0, 256 - 9 * 480 / 36))
    with pytest.raises(ValueError, match="positive"):
        Placement.fit((0, 0, 0, 5), 512)


def test_pathops_round_trip_and_stroke_areas():
    square = parse_path_data("M100 100H300V300H100Z")
    path = to_pathops(square)
    assert abs(path.area) == pytest.approx(200 * 200)
    back = to_pathops(from_pathops(path))
    assert abs(back.area) == pytest.approx(200 * 200)
    # Round-joined stroke of width w around a square of side s: outer rounded square minus
    # inner square.
    s, w = 200.0, 10.0
    ring = stroke_outline(path, w)
    outer = (s + w) ** 2 - (4 - math.pi) * (w / 2) ** 2
    assert abs(ring.area) == pytest.approx(outer - (s - w) ** 2, rel=1e-4)
    assert abs(painted_region(path, w).area) == pytest.approx(outer, rel=1e-4)


def test_masks_threshold_coverage_at_half():
    spec = PaintSpec(fill=True, stroke_width=6.0)
    m = painted_mask(to_skia(parse_path_data("M10 10H30V30H10Z")), spec, (40, 40))
    # Fill plus a 3 px half-stroke: rows/cols 7..32; the rounded corners lose a few pixels.
    assert m[7:33, 7:33].sum() == m.sum()
    assert 26 * 26 - 12 <= m.sum() <= 26 * 26
    stroke_only = PaintSpec(fill=False, stroke_width=2.0)
    ring = coverage([(to_skia(parse_path_data("M10 10H30V30H10Z")), stroke_only)], (40, 40)) >= 0.5
    assert not ring[15:25, 15:25].any() and ring[10, 20] and ring[20, 10]
    # Scale maps user units to pixels.
    big = painted_mask(to_skia(parse_path_data("M1 1H3V3H1Z")), PaintSpec(), (40, 40), scale=10)
    assert big.sum() == 20 * 20


def test_visible_masks_painters_order():
    a = np.zeros((3, 1, 4), bool)
    a[0, 0, :] = True
    a[1, 0, 1:3] = True
    a[2, 0, 2:] = True
    v = visible_masks(a)
    assert v.astype(int).tolist() == [[[1, 0, 0, 0]], [[0, 1, 0, 0]], [[0, 0, 1, 1]]]
    with pytest.raises(ValueError, match=r"\(K, H, W\)"):
        visible_masks(a[0])


# A gem: a body, a middle facet that shares its bottom point, two upper side facets. With
# skia-pathops' plain booleans its flattened ink lost most of the body's outline (IoU 0.33
# with the line drawing).
GEM = [
    "M320 50L480 170L256 460L32 170L192 50Z",
    "M256 460L160 170L352 170Z",
    "M420 90L480 170L352 170L320 50Z",
    "M92 90L192 50L160 170L32 170Z",
]


def test_the_flattened_ink_draws_the_line_drawing_where_plain_booleans_fail():
    from semlayer.data.cases import _drawn_alike
    from semlayer.data.render import ink_svg, line_art

    shapes = [parse_path_data(d) for d in GEM]
    drawing = line_art(shapes, 6.0, 512)
    assert _drawn_alike(ink_svg(shapes, 6.0, 512), drawing, 512) > 0.98


def test_checked_booleans_agree_with_their_operands_pixels(monkeypatch):
    import pathops

    from semlayer.data import geometry
    from semlayer.data.geometry import _agrees, difference, to_pathops, union

    a = to_pathops(parse_path_data("M100 100H300V300H100Z"))
    b = to_pathops(parse_path_data("M200 200H400V400H200Z"))
    u, d = union(a, b), difference(a, b)
    assert math.isclose(u.area, 70000, rel_tol=1e-6) and math.isclose(d.area, 30000, rel_tol=1e-6)
    assert _agrees(u, a, b, "union") and _agrees(d, a, b, "difference")
    # A result that leaves out a piece, or fills one neither operand holds, is refused.
    assert not _agrees(a, a, b, "union")
    assert not _agrees(a, a, b, "difference")
    whole = to_pathops(parse_path_data("M100 100H400V400H100Z"))
    assert not _agrees(whole, a, b, "union")
    # When no way of computing it passes, the boolean fails (the case is then refused).
    monkeypatch.setattr(geometry, "_agrees", lambda *args: False)
    with pytest.raises(pathops.PathOpsError):
        union(a, b)
    with pytest.raises(pathops.PathOpsError):
        difference(a, b)
