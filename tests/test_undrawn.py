"""Ink the layers leave undrawn goes to the layer that should draw it."""

from dataclasses import replace

import numpy as np

from semlayer import registry
from semlayer.backends.vectorize import potrace_node_count
from semlayer.geometry import bezier as bz
from semlayer.pipeline import OPEN_STUB_SAGITTA, _open_stubs, _undrawn_ink_layers, decompose
from semlayer.stages.rasterize import render_svg
from semlayer.types import Layer, VectorPath

SVG = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="white" stroke="black" '
    'stroke-width="1" stroke-linejoin="round" stroke-linecap="round">'
    '<rect x="2" y="2" width="20" height="20"/><rect x="8" y="8" width="6" height="6"/></svg>'
)


def _with_ink(drawing, extra):
    coverage = np.maximum(drawing.coverage, extra.astype(np.float32))
    return replace(drawing, coverage=coverage, ink=coverage >= 0.5)


def _pixel_box(drawing, x0, y0, x1, y1):
    (c0, r0), (c1, r1) = drawing.canvas.to_pixels(np.array([[x0, y0], [x1, y1]], dtype=float))
    box = np.zeros(drawing.shape, dtype=bool)
    box[int(r0):int(r1), int(c0):int(c1)] = True
    return box


def _layers_holding(layers, piece):
    """The field (the lower layer) holds the piece in its visible region, as segmentation
    gives it ink that no face claims."""
    field = min(layers, key=lambda layer: layer.order)
    part = replace(field.part, visible=field.part.visible | piece)
    return tuple(Layer(part=part, order=layer.order, path=layer.path) if layer is field else layer for layer in layers)


def test_a_stub_sticking_out_of_an_upper_part_is_drawn_by_that_part():
    icon = decompose(SVG.encode())
    assert len(icon.layers) == 2
    drawing = icon.drawing
    stub = _pixel_box(drawing, 14.0, 10.5, 16.0, 11.5)  # out of the small square's right side
    drawing = _with_ink(drawing, stub)
    layers = _layers_holding(icon.layers, stub)
    out = _undrawn_ink_layers(drawing, layers, registry.create("vectorize", "reuse"))
    assert len(out) == 2
    square = max(out, key=lambda layer: layer.order)
    assert square.path.stats.get("undrawn_rings") == 1
    # the stub's nodes are counted apart too (the node figures compare the rest with potrace)
    before = max(icon.layers, key=lambda layer: layer.order).path.node_count
    assert square.path.stats["undrawn_nodes"] == square.path.node_count - before > 0
    # and what potrace spends on the same ink, its outline of the stub, is recorded beside
    assert square.path.stats["undrawn_potrace_nodes"] == potrace_node_count(stub)
    assert square.path.stats["undrawn_nodes"] <= square.path.stats["undrawn_potrace_nodes"]
    assert not min(out, key=lambda layer: layer.order).path.stats.get("undrawn_rings")
    # the stub is a straight stroke: written once, open, not forth and back
    assert square.path.open_subpaths == (len(square.path.subpaths) - 1,)
    painted = render_svg(replace(icon, drawing=drawing, layers=out).to_svg().encode(), drawing.canvas) >= 0.5
    assert np.count_nonzero(painted & stub) > 0.9 * np.count_nonzero(stub)


def test_a_piece_only_the_field_touches_stays_with_the_field():
    icon = decompose(SVG.encode())
    drawing = icon.drawing
    blob = _pixel_box(drawing, 4.0, 17.0, 6.0, 18.0)  # in the field, far from the square
    drawing = _with_ink(drawing, blob)
    out = _undrawn_ink_layers(drawing, _layers_holding(icon.layers, blob), registry.create("vectorize", "reuse"))
    field = min(out, key=lambda layer: layer.order)
    assert field.path.stats.get("undrawn_rings") == 1
    assert not max(out, key=lambda layer: layer.order).path.stats.get("undrawn_rings")


def _stub_path(way: np.ndarray) -> VectorPath:
    square = np.array([[[0, 0], [4, 0], [8, 0], [12, 0]], [[12, 0], [12, 4], [12, 8], [12, 12]],
                       [[12, 12], [8, 12], [4, 12], [0, 12]], [[0, 12], [0, 8], [0, 4], [0, 0]]], float)
    return VectorPath(subpaths=(square, np.concatenate([way, bz.reverse_chain(way)])), closed=True)


def _painted(path: VectorPath, width: float) -> np.ndarray:
    from semlayer.io.svg_write import path_data

    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="-4 -4 32 24">'
        f'<path fill="#fff" fill-rule="evenodd" stroke="#000" stroke-width="{width}" stroke-linejoin="round" '
        f'stroke-linecap="round" d="{path_data(path, 3)}"/></svg>'
    )
    from semlayer.stages.rasterize import make_canvas

    return render_svg(svg.encode(), make_canvas((-4.0, -4.0, 32.0, 24.0), 256)) >= 0.5


def test_a_stub_close_to_its_chord_is_written_once_and_draws_the_same():
    width = 2.0
    way = np.array([[[12, 6], [14, 6.3], [16, 6.5], [19, 6.6]]], float)  # bows 0.35 from its chord
    path = _stub_path(way)
    out = _open_stubs(path, width)
    assert out.open_subpaths == (1,) and len(out.subpaths[1]) == 1 and out.node_count == path.node_count - 1
    np.testing.assert_array_equal(out.subpaths[1], way)
    before, after = _painted(path, width), _painted(out, width)
    assert np.count_nonzero(before ^ after) <= 0.002 * np.count_nonzero(before)


def test_a_stub_that_bows_far_from_its_chord_stays_forth_and_back():
    width = 2.0
    bow = 1.5 * OPEN_STUB_SAGITTA * width / 0.75  # a cubic's midpoint bows 3/4 of its handles' offset
    way = np.array([[[12, 6], [14, 6 + bow], [17, 6 + bow], [19, 6]]], float)
    path = _stub_path(way)
    assert _open_stubs(path, width) is path


LUCIDE = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
    b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round">%s</svg>'
)


def _rings_and_fidelity(svg: bytes) -> tuple[int, float]:
    """Undrawn-ink rings added to the layers, and the output's ink IoU with the input's."""
    icon = decompose(svg)
    rings = sum(layer.path.stats.get("undrawn_rings", 0) or 0 for layer in icon.layers)
    out = render_svg(icon.to_svg().encode(), icon.canvas) >= 0.5
    want = render_svg(svg, icon.canvas) >= 0.5
    return rings, np.count_nonzero(out & want) / np.count_nonzero(out | want)


def test_stubs_half_a_stroke_long_are_drawn():
    # lucide's calendar: the binder rings stick out of the top by half a stroke width (their
    # round caps); with strokes a twelfth of the icon (43 px at 512) each is under half a
    # square stroke width of ink, yet plainly part of the drawing.
    body = b'<path d="M8 2v3m8-3v3"/><rect width="18" height="18" x="3" y="3" rx="2"/><path d="M3 9h18"/>'
    rings, fidelity = _rings_and_fidelity(LUCIDE % body)
    assert rings >= 2 and fidelity > 0.995  # 0.982 without the rings


def test_binder_rings_of_a_bitmap_calendar_are_drawn_through_the_outline():
    # The same calendar with three rings as a 256 px bitmap: no input curves to draw the
    # rings by, and each ring's ends above and below the top outline are cups round the
    # outline's stroke, whose own centre lines would paint the paper beside them. A
    # straight stub through the ink draws each.
    from semlayer.pipeline import _straight_stub
    from tests.conftest import bitmap_decomposed

    svg = LUCIDE % (b'<rect x="3" y="4" width="18" height="17" rx="2"/><path d="M3 10h18M7 3v3M12 3v3M17 3v3"/>')
    icon, drawn, ink = bitmap_decomposed(svg)
    assert sum(layer.path.stats.get("undrawn_rings", 0) or 0 for layer in icon.layers) >= 3
    # 2,783 pixels of ink undrawn and an IoU of 0.955 without the stubs
    assert np.count_nonzero(ink & ~drawn) < 800
    assert np.count_nonzero(drawn & ink) / np.count_nonzero(drawn | ink) > 0.975
    # A piece larger than a stub (a solid area) is left to the solid reading.
    drawing = icon.drawing
    w = drawing.stroke_width
    blob = np.zeros(drawing.shape, dtype=bool)
    blob[: int(2 * w), : int(1.5 * w)] = True
    assert _straight_stub(replace(drawing, ink=drawing.ink | blob), blob) is None


def test_a_bitmap_pixel_sets_the_least_thickness_of_a_piece():
    import io

    from PIL import Image

    from semlayer.io.read import read_icon
    from semlayer.stages.rasterize import rasterize

    def png(size, lo=8, hi=7):
        img = np.full((size, size), 255, np.uint8)
        img[size * lo // 8 : size * hi // 8, size * lo // 8 : size * hi // 8] = 0
        buf = io.BytesIO()
        Image.fromarray(img).save(buf, format="PNG")
        return buf.getvalue()

    assert rasterize(read_icon(SVG.encode())).source_pixel == 1.0
    assert rasterize(read_icon(png(512, 1))).source_pixel == 1.0
    assert abs(rasterize(read_icon(png(24, 1))).source_pixel - 512 / 24) < 1e-9
    # A small square in the middle of a wide margin: the canvas is the box round its ink.
    small = rasterize(read_icon(png(512, 3, 5)))
    assert small.source_pixel == 1.0 / small.canvas.scale > 3.0


def test_strokes_overshooting_a_corner_keep_their_ends():
    # lucide's gavel: the head's long sides run past its short ones by a round cap.
    body = b'<path d="m14 13l-8.381 8.38a1 1 0 0 1-3.001-3l8.384-8.381M16 16l6-6m-.5.5l-8-8M8 8l6-6M8.5 7.5l8 8"/>'
    rings, fidelity = _rings_and_fidelity(LUCIDE % body)
    assert rings >= 4 and fidelity > 0.995  # 0.964 without the ends
