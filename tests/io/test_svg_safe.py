"""Style sheets are inlined, so that the renderer, the stroke-width reader and the curve
reader all see the paint a design tool's export puts in ``<style>``."""

import numpy as np

from semlayer.geometry.svg_curves import read_curves
from semlayer.io.read import read_icon
from semlayer.io.svg_safe import local_name, parse_svg
from semlayer.stages.rasterize import make_canvas, render_svg

EXPORT = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 48 48"><defs><style>'
    b"/* exported */ .cls-1,.cls-2{fill:none;} .cls-1{stroke:#231f20;stroke-width:4px;}"
    b" .cls-2 { stroke: #231f20; stroke-width: 4px } circle.cls-3{fill:#fff;stroke:#231f20;stroke-width:4px}"
    b" #lid{stroke-width:2px} @media print { .cls-1 { stroke: red } } g > .x {fill:red}"
    b'</style></defs><rect class="cls-1" x="6" y="6" width="24" height="24" rx="4"/>'
    b'<circle class="cls-3" cx="30" cy="30" r="8"/><path class="cls-2" d="M10 40 L20 40"/></svg>'
)


def _styles(svg: bytes) -> dict[str, str]:
    root, _ = parse_svg(svg)
    return {local_name(el.tag): el.get("style", "") for el in root.iter() if local_name(el.tag) in ("rect", "circle", "path")}


def test_class_and_type_selectors_are_inlined_and_the_sheet_removed():
    root, warnings = parse_svg(EXPORT)
    assert not [el for el in root.iter() if local_name(el.tag) == "style"]
    styles = _styles(EXPORT)
    assert styles["rect"] == "fill:none;stroke:#231f20;stroke-width:4px"
    assert styles["circle"] == "fill:#fff;stroke:#231f20;stroke-width:4px"
    assert "ignored CSS @media rule" in warnings
    assert any("g > .x" in w for w in warnings)


def test_specificity_then_source_order_then_the_own_style_attribute_wins():
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><style>'
        b"#a{stroke-width:3} rect.b{stroke-width:2} .b{stroke-width:1} rect{stroke:#000;stroke-width:9}"
        b'</style><rect id="a" class="b" width="5" height="5"/><rect class="b" width="5" height="5"/>'
        b'<rect class="b" style="stroke-width:7" width="5" height="5"/></svg>'
    )
    root, _ = parse_svg(svg)
    rects = [el.get("style") for el in root.iter() if local_name(el.tag) == "rect"]
    last = [dict(d.split(":") for d in s.split(";"))["stroke-width"] for s in rects]
    assert last == ["3", "2", "7"]


def test_a_styled_export_reads_like_its_presentation_attribute_twin():
    twin = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 48 48">'
        b'<rect fill="none" stroke="#231f20" stroke-width="4" x="6" y="6" width="24" height="24" rx="4"/>'
        b'<circle fill="#fff" stroke="#231f20" stroke-width="4" cx="30" cy="30" r="8"/>'
        b'<path fill="none" stroke="#231f20" stroke-width="4" d="M10 40 L20 40"/></svg>'
    )
    a, b = read_icon(EXPORT), read_icon(twin)
    assert a.stroke_width_user == b.stroke_width_user == 4.0  # a white face does not hide the width
    canvas = make_canvas(a.view_box, 128)
    ink_a, ink_b = render_svg(a.svg_bytes, canvas) >= 0.5, render_svg(b.svg_bytes, canvas) >= 0.5
    assert ink_a.sum() > 500 and np.array_equal(ink_a, ink_b)
    paints = lambda icon: sorted((c.paint, c.curves.shape[0]) for c in read_curves(icon.svg_bytes))  # noqa: E731
    assert paints(a) == paints(b)


def test_no_style_sheet_leaves_the_tree_alone():
    svg = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><rect width="5" height="5" style="fill:#000"/></svg>'
    assert _styles(svg) == {"rect": "fill:#000"}
