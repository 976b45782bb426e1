"""Ink the layers leave undrawn goes to the layer that should draw it."""

from dataclasses import replace

import numpy as np

from semlayer import registry
from semlayer.pipeline import _undrawn_ink_layers, decompose
from semlayer.stages.rasterize import render_svg
from semlayer.types import Layer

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
    assert not min(out, key=lambda layer: layer.order).path.stats.get("undrawn_rings")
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
