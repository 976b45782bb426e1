"""Reading an SVG's drawn curves: transforms baked, shapes to cubics, paint tagged."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semlayer.geometry import bezier as bz
from semlayer.geometry.svg_curves import chain_area, chains_to_pixels, read_curves


def svg(*elements: str, view_box: str = "0 0 100 100", attrs: str = "") -> bytes:
    body = "".join(elements)
    return f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{view_box}" {attrs}>{body}</svg>'.encode()


def test_path_segments_become_exact_cubics():
    (chain,) = read_curves(svg('<path d="M10 10 L40 10 Q60 10 60 30 C60 50 40 60 20 50 Z"/>'))
    assert chain.paint == "fill" and chain.closed and chain.stroke_width == 0.0
    assert chain.curves.shape == (4, 4, 2)
    assert chain.lines.tolist() == [True, False, False, True]
    np.testing.assert_array_equal(chain.curves[0], bz.line_cubic(np.array([10.0, 10.0]), np.array([40.0, 10.0])))
    # The quadratic, degree-elevated: same curve.
    q = np.array([[40.0, 10.0], [60.0, 10.0], [60.0, 30.0]])
    t = np.linspace(0, 1, 9)[:, None]
    quad = (1 - t) ** 2 * q[0] + 2 * (1 - t) * t * q[1] + t**2 * q[2]
    np.testing.assert_allclose(bz.evaluate(chain.curves[1], t[:, 0]), quad, atol=1e-12)
    np.testing.assert_array_equal(chain.curves[2], [[60, 30], [60, 50], [40, 60], [20, 50]])
    # Shared end points are exact and the chain closes on itself.
    assert np.all(chain.curves[1:, 0] == chain.curves[:-1, 3])
    assert np.all(chain.curves[-1, 3] == chain.curves[0, 0])


def test_transforms_and_view_box_origin_are_baked_into_user_units():
    # The viewport (width/height) scales the view box, which must not leak into user units.
    doc = svg(
        '<g transform="translate(5 7) scale(2)">'
        '<path d="M1 1 H11" fill="none" stroke="#000" stroke-width="1.5"/></g>',
        view_box="-20 -10 100 50",
        attrs='width="400" height="100"',
    )
    (chain,) = read_curves(doc)
    assert chain.paint == "stroke" and not chain.closed
    np.testing.assert_allclose(chain.curves[0, [0, 3]], [[7.0, 9.0], [27.0, 9.0]], atol=1e-9)
    assert chain.stroke_width == pytest.approx(3.0)  # scaled with the shape


def test_shapes_and_arcs():
    chains = read_curves(svg('<circle cx="50" cy="40" r="20"/>', '<rect x="10" y="70" width="30" height="20" rx="5"/>'))
    circle, rect = chains
    # One cubic per quarter circle, within the classic cubic's 2.7e-4 radius error.
    assert len(circle.curves) == 4
    pts = bz.evaluate(circle.curves, np.linspace(0, 1, 33)).reshape(-1, 2)
    radius = np.hypot(pts[:, 0] - 50, pts[:, 1] - 40)
    assert np.abs(radius - 20).max() < 20 * 3e-4
    assert chain_area(circle.curves) == pytest.approx(math.pi * 400, rel=1e-3)
    # A rounded rectangle: 4 lines and 4 quarter arcs.
    assert int(rect.lines.sum()) == 4 and len(rect.curves) == 8
    assert abs(chain_area(rect.curves)) == pytest.approx(30 * 20 - (4 - math.pi) * 25, rel=1e-3)


def test_shape_transform_applies_to_arcs():
    (chain,) = read_curves(svg('<ellipse cx="50" cy="40" rx="20" ry="10" transform="rotate(90 50 40)"/>'))
    pts = bz.evaluate(chain.curves, np.linspace(0, 1, 17)).reshape(-1, 2)
    # Rotated a quarter turn about its centre: 10 wide, 20 high.
    np.testing.assert_allclose(pts.min(axis=0), [40.0, 20.0], atol=0.01)
    np.testing.assert_allclose(pts.max(axis=0), [60.0, 60.0], atol=0.01)


@pytest.mark.parametrize(
    "element, paints",
    [
        # black fill, no stroke: fill edges only
        ('<path d="M0 0H10V10Z"/>', ["fill"]),
        # line art: white face, black stroke: the centre line only
        ('<path d="M0 0H10V10Z" fill="#fff" stroke="#000" stroke-width="2"/>', ["stroke"]),
        # dark fill and a stroke: both
        ('<path d="M0 0H10V10Z" fill="#222" stroke="#000"/>', ["stroke", "fill"]),
        # a <line> is never filled
        ('<line x1="0" y1="0" x2="10" y2="10" stroke="#000"/>', ["stroke"]),
        # hidden or transparent elements draw nothing
        ('<path d="M0 0H10V10Z" visibility="hidden"/>', []),
        ('<path d="M0 0H10V10Z" opacity="0"/>', []),
        ('<g style="display:none"><path d="M0 0H10V10Z"/></g>', []),
        ('<path d="M0 0H10V10Z" fill="none"/>', []),
        # a light stroke is no ink (a white knock-out line)
        ('<path d="M0 0H10V10" fill="none" stroke="#fff" stroke-width="2"/>', []),
        # shapes that define a mask, clip path, pattern or marker are not drawn as shapes
        ('<mask id="m"><rect width="100" height="100" fill="#fff"/><circle cx="5" cy="5" r="2"/></mask>', []),
        ('<clipPath id="k"><rect width="50" height="100"/></clipPath>', []),
        ('<pattern id="p" width="4" height="4"><path d="M0 0H4V4Z"/></pattern>', []),
        ('<marker id="a"><path d="M0 0L5 5L0 5Z"/></marker>', []),
    ],
)
def test_paint_tagging(element, paints):
    assert [c.paint for c in read_curves(svg(element))] == paints


def test_clipped_and_masked_shapes_are_marked():
    chains = read_curves(
        svg(
            '<clipPath id="k"><rect width="50" height="100"/></clipPath>',
            '<mask id="m"><rect width="100" height="100" fill="#fff"/></mask>',
            '<g clip-path="url(#k)"><g><circle cx="50" cy="50" r="30" fill="none" stroke="#000"/></g></g>',
            '<path d="M0 0H10" stroke="#000" mask="url(#m)"/>',
            '<path d="M0 20H10" stroke="#000" style="clip-path: url(#k)"/>',
            '<path d="M0 40H10" stroke="#000"/>',
        )
    )
    assert [(c.paint, c.clipped) for c in chains] == [("stroke", True)] * 3 + [("stroke", False)]
    # the flag survives the move to pixels
    assert chains_to_pixels(chains, 0.5, (0.0, 0.0))[0].clipped


def test_subpaths_and_zero_length_segments():
    (a, b) = read_curves(svg('<path d="M0 0L0 0L10 0L10 10ZM20 20h5v5z"/>'))
    assert len(a.curves) == 3  # the zero-length L dropped
    np.testing.assert_array_equal(b.curves[0, 0], [20.0, 20.0])
    assert a.element == b.element == 0


def test_chains_to_pixels_matches_canvas():
    (chain,) = read_curves(svg('<path d="M10 20H50" fill="none" stroke="#000"/>', view_box="10 20 200 100"))
    (px,) = chains_to_pixels((chain,), 0.5, (10.0, 20.0))
    np.testing.assert_allclose(px.curves[0, [0, 3]], [[0.0, 0.0], [80.0, 0.0]])


def test_errors():
    with pytest.raises(ValueError, match="no viewBox"):
        read_curves(b'<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0H1"/></svg>')
    with pytest.raises(ValueError, match="malformed"):
        read_curves(b"<svg")
    with pytest.raises(ValueError, match="view_box"):
        read_curves(svg('<path d="M0 0H1"/>'), (0, 0, 0, 10))


def test_subpaths_far_outside_the_view_box_give_no_curves():
    # Found by fuzzing: reuse samples every curve at pixel spacing, and a line to
    # (-1e9, -1e9) asked for 60 billion samples.
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path fill="none" stroke="#000" '
        b'stroke-width="2" d="M1e9 1e9L-1e9 -1e9M4 4h16v16H4z"/></svg>'
    )
    (chain,) = read_curves(svg)
    assert np.abs(chain.curves).max() <= 20


def test_the_far_subpath_decomposes_without_running_out_of_memory():
    from semlayer import decompose

    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><g fill="none" stroke="#000" '
        b'stroke-width="2"><path d="M1e9 1e9L-1e9 -1e9m8 10.5l6.5-6.5M8 6a2 2 0 0 1 2-2h8a2 2 0 0 1 2 2v8a2 2 0 0 1-2 '
        b'2h-8a2 2 0 0 1-2-2z"/></g></svg>'
    )
    from semlayer.errors import InputError
    from tests.conftest import skia_draws

    if skia_draws():
        assert len(decompose(svg).layers) >= 1
    else:  # resvg cannot draw a line 4e10 px long, and is not asked to
        with pytest.raises(InputError, match="beyond its reach"):
            decompose(svg)
