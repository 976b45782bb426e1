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


def _ink(svg: bytes, size: int = 96) -> np.ndarray:
    icon = read_icon(svg)
    return render_svg(icon.svg_bytes, make_canvas(icon.view_box, size)) >= 0.5


SQUARE = b'<rect x="3" y="3" width="12" height="12" rx="2" fill="#fff" stroke="#000" stroke-width="2"/>'


def test_a_symbol_and_a_plain_href_use_draw_like_their_copies():
    head = b'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" viewBox="0 0 24 24">'
    twin = head + SQUARE + b'<circle cx="15" cy="15" r="4" fill="none" stroke="#000" stroke-width="2"/></svg>'
    symbol = (
        head + b'<symbol id="s" viewBox="0 0 10 10" overflow="visible"><circle cx="5" cy="5" r="5" fill="none" '
        b'stroke="#000" stroke-width="2.5"/></symbol>' + SQUARE
        + b'<use xlink:href="#s" x="11" y="11" width="8" height="8"/></svg>'
    )
    plain = (
        head + b'<defs><circle id="c" r="4" fill="none" stroke="#000" stroke-width="2"/></defs>' + SQUARE
        + b'<use href="#c" x="15" y="15"/></svg>'
    )
    want = _ink(twin)
    for svg in (symbol, plain):
        got = _ink(svg)
        assert np.count_nonzero(got ^ want) <= 0.02 * np.count_nonzero(want)
        curves = read_curves(read_icon(svg).svg_bytes)
        assert len(curves) == 2  # the square and the circle, once each
    root, _ = parse_svg(plain)
    assert not [el for el in root.iter() if local_name(el.tag) == "use"]
    # Without overflow="visible" the symbol's viewport clips the stroke that runs past it,
    # as SVG says and browsers draw it.
    clipped = _ink(symbol.replace(b' overflow="visible"', b""))
    assert np.count_nonzero(want & ~clipped) > 0.05 * np.count_nonzero(want) and not np.any(clipped & ~want)


def test_use_references_to_themselves_or_bombs_are_refused_and_missing_ones_warned():
    import pytest

    from semlayer.errors import InputError

    head = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">'
    loop = head + b'<g id="g"><rect width="5" height="5" stroke="#000"/><use href="#g" x="1"/></g></svg>'
    with pytest.raises(InputError, match="refers to itself"):
        parse_svg(loop)
    tens = b'<path id="a" d="M1 1h1" stroke="#000"/>'
    for name, ref in zip("bcde", "abcd"):
        tens += f'<g id="{name}">'.encode() + f'<use href="#{ref}"/>'.encode() * 10 + b"</g>"
    bomb = head + b"<defs>" + tens + b'</defs><use href="#e"/><use href="#e"/><use href="#e"/></svg>'
    with pytest.raises(InputError, match="elements once <use>"):
        parse_svg(bomb)
    _, warnings = parse_svg(head + SQUARE + b'<use href="#nothing"/></svg>')
    assert any("missing element" in w for w in warnings)


def test_a_switch_draws_its_first_unconditional_child():
    head = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">'
    svg = head + b'<switch><g systemLanguage="fr"><circle cx="5" cy="5" r="2"/></g><g>' + SQUARE + b"</g></switch></svg>"
    root, _ = parse_svg(svg)
    assert not [el for el in root.iter() if local_name(el.tag) == "switch"]
    assert [local_name(el.tag) for el in root.iter()].count("circle") == 0
    assert np.array_equal(_ink(svg), _ink(head + SQUARE + b"</svg>"))


def test_functional_colours_become_hex_the_renderer_reads():
    head = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">'
    plain = head + SQUARE + b"</svg>"
    for paint in (b'stroke="hsl(0, 0%, 0%)"', b'style="stroke:hsla(0,0%,0%,1)"', b'stroke="rgba(0,0,0,1)"'):
        svg = plain.replace(b'stroke="#000"', paint)
        assert np.array_equal(_ink(svg), _ink(plain)), paint
    root, _ = parse_svg(head + b'<rect width="5" height="5" fill="rgba(255,0,0,0.5)"/></svg>')
    rect = next(el for el in root.iter() if local_name(el.tag) == "rect")
    assert rect.get("fill") == "#ff0000" and rect.get("fill-opacity") == "0.502"


def test_an_inkscape_file_reads_without_warnings():
    doc = (
        b'<?xml version="1.0" encoding="UTF-8" standalone="no"?><svg xmlns="http://www.w3.org/2000/svg" '
        b'xmlns:rdf="http://www.w3.org/1999/02/22-rdf-syntax-ns#" xmlns:sodipodi="http://sodipodi.sourceforge.net/DTD/sodipodi-0.dtd" '
        b'xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" viewBox="0 0 24 24" inkscape:version="1.0">'
        b'<metadata><rdf:RDF/></metadata><sodipodi:namedview pagecolor="#ffffff" id="nv"/>'
        b'<g inkscape:label="Layer 1" inkscape:groupmode="layer"><circle style="fill:none;stroke:#000000;stroke-width:2" '
        b'cx="12" cy="12" r="8"/></g></svg>'
    )
    root, warnings = parse_svg(doc)
    assert warnings == []
    assert not [el for el in root.iter() if local_name(el.tag) == "metadata"]


def test_css_custom_properties_are_substituted_as_browsers_do():
    from semlayer.io.svg_safe import to_bytes

    svg = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">'
    cases = [
        # Declared on :root in a style sheet, used through a class.
        (svg + b'<style>:root{--ink:#000;--w:2px}.a{fill:none;stroke:var(--ink);stroke-width:var(--w)}</style>'
         b'<circle class="a" cx="12" cy="12" r="8"/></svg>', "stroke:#000", "stroke-width:2px"),
        # Inherited from an ancestor's style attribute; a fallback; a variable naming one.
        (svg + b'<g style="--a:var(--b);--b:#000"><circle cx="12" cy="12" r="8" fill="none" '
         b'style="stroke:var(--a)" stroke-width="var(--w, 2)"/></g></svg>', "stroke:#000", 'stroke-width="2"'),
    ]
    for doc, *expect in cases:
        root, warnings = parse_svg(doc)
        text = to_bytes(root).decode()
        assert "var(" not in text and "--" not in text and warnings == []
        for piece in expect:
            assert piece in text
        assert _ink(doc).sum() > 500  # both renderers lack var(): drawn only once substituted
    # No value and no fallback: the declaration goes, and the parent's stroke is inherited.
    orphan = svg.replace(b">", b' stroke="#000">', 1) + (
        b'<circle cx="12" cy="12" r="8" fill="none" stroke="var(--none)" stroke-width="2"/></svg>'
    )
    root, warnings = parse_svg(orphan)
    assert "var(" not in to_bytes(root).decode() and any("var() with no value" in w for w in warnings)
    assert _ink(orphan).sum() > 500
