"""Classical segmentation and completion on hand-built icons whose answers are known."""

from dataclasses import replace

import numpy as np
import pytest

from semlayer.backends.classical.complete import ClassicalCompleter, _End, _mean_width
from semlayer.backends.classical.segment import ClassicalSegmenter
from semlayer.stages.merge import merge_fragments
from semlayer.stages.order import order_layers
from tests.conftest import drawing_of, iou, painted_mask, skia_drawn


def run(drawing):
    parts = ClassicalSegmenter().segment(drawing)
    completed = ClassicalCompleter().complete(drawing, parts)
    merged = merge_fragments(completed)
    order = order_layers(merged, stroke_width=drawing.stroke_width, ink=drawing.ink).order
    return parts, [merged[i] for i in order]


def best_match(stack, truth):
    return max(stack, key=lambda p: iou(p.amodal, truth))


def test_circle_half_behind_a_square(circle_behind_square):
    drawing, circle, square = circle_behind_square
    parts, stack = run(drawing)
    assert [p.kind for p in parts] == ["closed", "closed"]
    c = best_match(stack, painted_mask(circle))
    s = best_match(stack, painted_mask(square))
    assert c is not s
    assert stack.index(c) < stack.index(s)  # the square is drawn above the circle
    # The hidden part of the circle is recovered (without completion IoU would be ~0.8).
    assert iou(c.amodal, painted_mask(circle)) > 0.97
    assert c.method == "ellipse"
    assert iou(s.amodal, painted_mask(square)) > 0.98


def test_part_fully_inside_another_is_on_top_and_the_hole_is_filled():
    outer = '<rect x="100" y="100" width="300" height="300" rx="30"/>'
    inner = '<circle cx="250" cy="250" r="60"/>'
    parts, stack = run(drawing_of(outer, inner))
    o = best_match(stack, painted_mask(outer))
    i = best_match(stack, painted_mask(inner))
    assert stack.index(o) < stack.index(i)
    assert iou(o.amodal, painted_mask(outer)) > 0.98  # the hole under the circle is filled
    assert o.method == "enclosed"


def test_ring_face_around_an_inner_part_completes_to_a_disk():
    # The lower disk is seen as a ring (annulus) around the upper disk.
    disk = '<circle cx="256" cy="256" r="160"/>'
    top = '<circle cx="256" cy="256" r="90"/>'
    parts, stack = run(drawing_of(disk, top))
    ring_face = max(parts, key=lambda p: p.mask.sum())
    assert ring_face.face is not None
    from scipy import ndimage

    assert ndimage.label(~ring_face.mask)[1] == 2  # the visible part is a ring (one hole)
    d = best_match(stack, painted_mask(disk))
    assert iou(d.amodal, painted_mask(disk)) > 0.98
    assert stack.index(d) == 0


def test_open_stroke_inside_a_face_is_a_part():
    face = '<circle cx="256" cy="256" r="180"/>'
    mouth = '<path d="M170 300 Q256 370 342 300" fill="none"/>'
    parts, stack = run(drawing_of(face, mouth))
    kinds = sorted(p.kind for p in parts)
    assert kinds == ["closed", "open"]
    m = next(p for p in stack if p.kind == "open")
    assert iou(m.amodal, painted_mask(mouth.replace('fill="none"', 'fill="none"'))) > 0.8
    assert stack.index(m) > stack.index(next(p for p in stack if p.kind == "closed"))


def test_thin_all_ink_part_is_found_by_its_width():
    face = '<rect x="80" y="80" width="350" height="350"/>'
    bar = '<rect x="150" y="240" width="200" height="8" fill="#000"/>'  # 14 px of ink, no face
    parts, stack = run(drawing_of(face, bar))
    thin = [p for p in parts if p.kind == "thin"]
    assert len(thin) == 1
    truth = painted_mask(bar)
    assert iou(thin[0].mask, truth) > 0.8


def test_two_strokes_side_by_side_are_no_thin_part():
    # Two boxes whose outlines touch: their strokes lie side by side, 12 px of ink (as wide
    # as a 1.4 w thin part's), between two faces: a doubled stroke, split between the two.
    left = '<rect x="80" y="120" width="170" height="260"/>'
    right = '<rect x="256" y="120" width="170" height="260"/>'
    drawing = drawing_of(left, right)
    parts = ClassicalSegmenter().segment(drawing)
    assert [p.kind for p in parts] == ["closed", "closed"]
    # The old reading (any ink a disk of 0.85 w fits in) made the doubled stroke a part.
    old = ClassicalSegmenter(thin_margin=-np.inf).segment(drawing)
    assert sorted(p.kind for p in old) == ["closed", "closed", "thin"]
    for box in (left, right):
        truth = painted_mask(box)
        assert max(iou(p.mask, truth) for p in parts) > 0.85


@pytest.mark.parametrize("width", [6, 32])
def test_an_outline_drawn_up_to_the_canvas_edge_is_one_closed_part(width):
    # Bootstrap's square: a rounded square whose stroke runs along the very edge of the
    # view box. Beyond the canvas lies paper: the stroke lies between the face and the
    # background. Read without that frame, the stroke's outer half saw one face only and
    # its four sides became parts of their own (five parts).
    half = width / 2
    square = f'<rect x="{half}" y="{half}" width="{512 - width}" height="{512 - width}" rx="40"/>'
    drawing = drawing_of(square.replace("/>", f' stroke-width="{width}"/>'))
    parts, stack = run(drawing)
    assert [p.kind for p in parts] == ["closed"]
    truth = painted_mask(square, stroke_width=width)
    assert iou(stack[0].amodal, truth) > 0.98


def test_a_thick_band_on_one_faces_outline_stays_a_thin_part():
    # The same width of ink, but with one face beside it (a battery's base, a page's
    # dog-ear): a part whose fill is all ink.
    face = '<rect x="100" y="100" width="300" height="200"/>'
    band = '<rect x="100" y="303" width="300" height="3.5" fill="#000"/>'
    parts = ClassicalSegmenter().segment(drawing_of(face, band))
    assert sorted(p.kind for p in parts) == ["closed", "thin"]
    thin = next(p for p in parts if p.kind == "thin")
    assert iou(thin.mask, painted_mask(band)) > 0.5


def test_dots_on_the_background_and_inside_a_face_are_parts_of_their_own():
    # Dots (a zero-length stroke with round caps: a disk of one stroke width) are too small
    # for open strokes; they must not be absorbed by the nearest shape across white.
    face = '<rect x="80" y="80" width="250" height="250"/>'
    inner = '<path d="M200 200h.01" fill="none"/>'
    outer = '<path d="M420 420h.01" fill="none"/>'
    parts, stack = run(drawing_of(face, inner, outer))
    assert sorted(p.kind for p in parts) == ["closed", "thin", "thin"]
    for dot in (inner, outer):
        truth = painted_mask(dot)
        part = max(stack, key=lambda p: iou(p.visible, truth))
        assert part.kind == "thin" and iou(part.visible, truth) > 0.8
    # and the whole pipeline draws them
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg
    from tests.conftest import svg_string

    data = svg_string(face, inner, outer)
    out = render_svg(decompose(data).to_svg().encode(), make_canvas((0, 0, 512, 512), 512)) >= 0.5
    want = render_svg(data, make_canvas((0, 0, 512, 512), 512)) >= 0.5
    assert iou(out, want) > 0.97


def test_a_dot_beside_a_thick_stroke_takes_none_of_the_strokes_ink():
    # A dot 3 px off a 20 px stroke: every ink pixel nearer the dot than the face inside
    # the stroke went to the dot across the white between them (a bite out of the ring).
    ring = '<circle cx="256" cy="256" r="120" stroke-width="20"/>'
    dot = '<circle cx="256" cy="115" r="8" fill="#000" stroke="none"/>'
    drawing = drawing_of(ring, dot)
    parts = ClassicalSegmenter().segment(drawing)
    assert sorted(p.kind for p in parts) == ["closed", "thin"]
    closed = next(p for p in parts if p.kind == "closed")
    thin = next(p for p in parts if p.kind == "thin")
    assert (painted_mask(ring, stroke_width=20) & drawing.ink & ~closed.mask).sum() == 0
    assert iou(thin.mask, painted_mask(dot)) > 0.9


def test_specks_of_ink_are_no_parts_and_are_warned_of():
    # Sixteen pixel-sized specks around and inside a ring (dust on a scan): no part each, no ink taken
    # from the ring, and a warning names them; a dot a stroke wide is still a part.
    from semlayer.pipeline import decompose
    from tests.conftest import svg_string

    ring = '<circle cx="256" cy="256" r="120"/>'
    specks = [
        f'<rect x="{256 + r * np.cos(a):.1f}" y="{256 + r * np.sin(a):.1f}" width="1.2" height="1.2" fill="#000" stroke="none"/>'
        for r, n in ((128, 12), (60, 4)) for a in np.linspace(0, 2 * np.pi, n, endpoint=False)
    ]
    dot = '<path d="M420 420h.01" fill="none"/>'
    drawing = drawing_of(ring, dot, *specks)
    parts = ClassicalSegmenter().segment(drawing)
    assert sorted(p.kind for p in parts) == ["closed", "thin"]
    covered = np.logical_or.reduce([p.mask for p in parts])
    left = drawing.ink & ~covered
    assert 16 <= left.sum() <= 16 * 4
    stroke = painted_mask('<circle cx="256" cy="256" r="120" fill="none"/>')
    assert (stroke & drawing.ink & ~covered).sum() == 0
    result = decompose(svg_string(ring, dot, *specks))
    assert len(result.layers) == 2
    assert any("16 specks of ink" in w and "belong to no part" in w for w in result.warnings)
    # the same as a bitmap
    import io

    from PIL import Image

    png = io.BytesIO()
    Image.fromarray(np.where(drawing.ink, 0, 255).astype(np.uint8)).save(png, format="PNG")
    result = decompose(png.getvalue())
    assert len(result.layers) == 2
    assert any("specks of ink" in w for w in result.warnings)
    # Kept as parts where the user asks (a drawing of fine dots):
    kept = ClassicalSegmenter(max_speck_area=0.0).segment(drawing)
    assert len(kept) == 18


def test_three_parts_in_a_stack():
    bottom = '<rect x="60" y="60" width="220" height="220"/>'
    middle = '<circle cx="280" cy="280" r="110"/>'
    top = '<rect x="300" y="300" width="160" height="160" rx="20"/>'
    parts, stack = run(drawing_of(bottom, middle, top))
    masks = [painted_mask(e) for e in (bottom, middle, top)]
    found = [best_match(stack, m) for m in masks]
    assert len({id(f) for f in found}) == 3
    ranks = [stack.index(f) for f in found]
    assert ranks == sorted(ranks)
    assert iou(found[0].amodal, masks[0]) > 0.97  # its hidden corner comes back
    assert iou(found[1].amodal, masks[1]) > 0.97


def test_bar_cut_in_two_by_an_upper_bar_is_one_part():
    lower = '<rect x="60" y="230" width="390" height="50"/>'
    upper = '<rect x="230" y="80" width="50" height="350"/>'
    parts, stack = run(drawing_of(lower, upper))
    assert len(parts) == 3  # the lower bar is seen as two fragments
    assert len(stack) == 2
    low = best_match(stack, painted_mask(lower))
    assert len(low.fragments) == 2
    assert iou(low.amodal, painted_mask(lower)) > 0.97
    assert stack.index(low) == 0


def test_two_boxes_whose_sides_line_up_under_a_band_stay_two_boxes():
    # The boxes' right sides run on under a band that hides the gap between the boxes;
    # a tab beside the band leaves only a strip of each box in view there. Continuing the
    # sides straight would make one C of two boxes that meet across that strip alone.
    boxes = ('<rect x="60" y="80" width="340" height="120" rx="16"/>',
             '<rect x="60" y="220" width="340" height="120" rx="16"/>')
    tab = '<path d="M 380 130 L 380 290 L 300 210 Z"/>'
    band = '<rect x="370" y="185" width="100" height="50"/>'
    drawing = drawing_of(*boxes, tab, band)
    parts = ClassicalSegmenter().segment(drawing)

    def merged(**options):
        return merge_fragments(ClassicalCompleter(**options).complete(drawing, parts))

    assert any(len(p.fragments) == 2 for p in merged(join_min_contact=0.0))  # the C
    apart = merged()
    assert all(len(p.fragments) == 1 for p in apart)
    for box in boxes:
        assert iou(best_match(apart, painted_mask(box)).amodal, painted_mask(box)) > 0.9


@pytest.mark.parametrize(
    "q_box, sides, narrow",
    [
        ((0, 100), (100, 0), False),  # a bar under a band: they meet across its width
        ((0, 100), (90, 70), True),  # two boxes meeting across a strip of 20 px
        ((40, 60), (60, 40), False),  # a piece meeting a wider one across its own width
        ((40, 60), (55, 45), True),  # 10 px of the narrower piece's 20
    ],
)
def test_fragments_joined_both_ways_must_meet_across_their_width(q_box, sides, narrow):
    class Outline:  # a rectangle's outline, a point every pixel
        def __init__(self, x0, x1, y0, y1):
            t = np.arange(0, 1, 1 / 400)[:, None]
            corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]], float)
            self.pts = np.vstack([a + t * (b - a) for a, b in zip(corners, corners[1:])])

    contours = {0: Outline(0, 100, 0, 50), 1: Outline(*q_box, 80, 130)}

    def end(part, x, y, down):
        tan = np.array([0.0, 1.0 if down else -1.0])
        return _End(part, 0, np.array([x, y], float), tan, True, 0.0, 0, frozenset({2}))

    there, back = sides  # x of the bridge from part 0 down to 1, and of the one back up
    exits = [end(0, there, 50, True), end(1, back, 80, False)]
    entries = [end(1, there, 80, True), end(0, back, 50, False)]
    links = {(0, 0): np.array([[there, 65.0]]), (1, 1): np.array([[back, 65.0]])}
    args = (np.array([0, 1]), exits, entries, links, contours, 6.0)
    assert ClassicalCompleter()._narrow_joins(*args) == ([(0, 1)] if narrow else [])
    assert ClassicalCompleter(join_min_contact=0.0)._narrow_joins(*args) == []


def test_completion_only_grows_under_upper_parts(circle_behind_square):
    drawing, circle, square = circle_behind_square
    parts, stack = run(drawing)
    covered = np.logical_or.reduce([p.mask for p in parts])
    for p in stack:
        assert not (p.amodal & ~covered).any()


SOLID_GLYPHS = {
    # Four filled squares: no strokes at all.
    "squares": '<path fill="#000" d="M60 60h160v160H60zM292 60h160v160H292zM60 292h160v160H60zM292 292h160v160H292z"/>',
    # A disc with a square cut out of it.
    "disc with a hole": '<path fill="#000" fill-rule="evenodd" d="M256 56a200 200 0 1 0 0.01 0zM196 196h120v120H196z"/>',
    # A line drawing with one solid black part (a pupil, a dark claw).
    "solid part in line art": '<circle cx="256" cy="256" r="180" fill="none" stroke="#000" stroke-width="6"/>'
    '<ellipse cx="256" cy="256" rx="70" ry="45" fill="#000"/>',
}


@pytest.mark.parametrize("name", sorted(SOLID_GLYPHS))
def test_solid_ink_is_drawn_solid(name):
    """All-ink regions many stroke widths thick (solid glyphs, filled icon variants, solid
    parts of line art) come out as parts painted by their filled outline, so the layered
    SVG still looks like the input."""
    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg

    data = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">' + SOLID_GLYPHS[name].encode() + b"</svg>"
    )
    icon = decompose(data)
    canvas = make_canvas((0, 0, 512, 512), 512)
    out = render_svg(icon.to_svg().encode(), canvas) >= 0.5
    want = render_svg(data, canvas) >= 0.5
    assert iou(out, want) > 0.98
    filled = [layer for layer in icon.layers if layer.path.filled]
    assert filled and all(layer.part.kind == "thin" for layer in filled)
    assert 'stroke="none"' in icon.to_svg()
    if name == "squares":
        assert len(filled) == 4


@pytest.mark.parametrize("force_outline", [False, True])
def test_a_thick_open_stroke_is_drawn_by_its_centre_line_or_else_its_outline(monkeypatch, force_outline):
    """A bitmap chevron as thick as a solid icon variant's strokes (40 px at 512): its
    stroked centre line reproduces the ink; where a centre line would not (forced here by
    demanding a fit no path reaches), the filled outline of the ink does."""
    import io

    import semlayer.backends.vectorize as vec

    if force_outline:
        monkeypatch.setattr(vec, "OPEN_MIN_IOU", 1.01)

    from PIL import Image

    from semlayer.pipeline import decompose
    from semlayer.stages.rasterize import make_canvas, render_svg

    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512"><path d="M330 110L180 256L330 402" '
        b'fill="none" stroke="#000" stroke-width="40" stroke-linecap="round" stroke-linejoin="round"/></svg>'
    )
    canvas = make_canvas((0, 0, 512, 512), 512)
    cov = render_svg(svg, canvas)
    buf = io.BytesIO()
    Image.fromarray((255 - 255 * cov).round().astype(np.uint8)).save(buf, format="PNG")
    icon = decompose(buf.getvalue())
    (layer,) = icon.layers
    assert layer.part.kind == "open"
    out = render_svg(icon.to_svg().encode(), canvas) >= 0.5
    assert iou(out, cov >= 0.5) > 0.97
    assert layer.path.filled == force_outline
    if force_outline:
        assert layer.path.stats["source"].startswith("ink outline")
    else:
        assert layer.path.stats["centre_line_iou"] > 0.95


SOLID_EYE = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512"><path fill="#000" d="M256 30C400 30 500 256 500 256'
    b'C500 256 400 482 256 482C112 482 12 256 12 256C12 256 112 30 256 30Z"/>'
    b'<circle cx="256" cy="256" r="120" fill="#fff"/><circle cx="256" cy="256" r="70" fill="#000"/></svg>'
)


def test_a_solid_glyph_the_line_art_reading_cannot_draw_is_drawn_as_its_solid_shapes():
    """A solid eye (an almond with a white ring and a pupil) read with a 70 px stroke: the
    white ring is a face inside a stroke far thicker than the ink around it, and the
    line-art layers miss a fifth of the ink; the solid reading (each piece of ink one
    filled part) draws it, with a warning that says so."""
    from dataclasses import replace

    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose, ink_fidelity

    config = PipelineConfig()
    config = replace(config, raster=replace(config.raster, stroke_width=70.0))
    icon = decompose(SOLID_EYE, config=config)
    assert ink_fidelity(icon.drawing, icon.layers) > 0.98
    assert [layer.part.kind for layer in icon.layers] == ["thin", "thin"]
    assert all(layer.path.filled for layer in icon.layers)
    assert any("solid shape" in w for w in icon.warnings)
    assert len(icon.visible_parts) == 2
    # Off (as for the benchmark's baselines, scored as they are): the line-art layers stay.
    off = replace(config, vectorize=replace(config.vectorize, solid_reading=False))
    icon = decompose(SOLID_EYE, config=off)
    assert not any("solid shape" in w for w in icon.warnings)
    assert ink_fidelity(icon.drawing, icon.layers) < 0.85


def test_line_art_is_never_given_the_solid_reading(monkeypatch):
    """Even when the solid reading is tried on every icon, a line drawing keeps its layers:
    the solid reading does not draw it better."""
    import semlayer.pipeline as pipeline
    from tests.conftest import svg_string

    monkeypatch.setattr(pipeline, "SOLID_READING_BELOW", 1.01)
    data = svg_string('<circle cx="200" cy="256" r="110"/>', '<rect x="250" y="130" width="200" height="250"/>')
    icon = pipeline.decompose(data)
    assert [layer.part.kind for layer in icon.layers] == ["closed", "closed"]
    assert not any("solid shape" in w for w in icon.warnings)


SOLID_BUS = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16"><path fill-rule="evenodd" d="M4 0h8a3 3 0 0 1 3 3'
    b"v9a2 2 0 0 1-1 1.7V16h-3v-2H5v2H2v-2.3A2 2 0 0 1 1 12V3a3 3 0 0 1 3-3zM3.5 2.5v4.5Q8 6 12.5 7V2.5zM4 9.5"
    b'a1 1 0 1 0 0 2a1 1 0 1 0 0-2zM12 9.5a1 1 0 1 0 0 2a1 1 0 1 0 0-2zM7 9.8h2a.7.7 0 0 1 0 1.4H7a.7.7 0 0 1 0-1.4z"/></svg>'
)


def test_a_glyph_that_is_not_line_art_takes_the_solid_reading_sooner():
    """A solid bus front (ink over 60 % of the canvas, white window and lights cut out): its
    line-art reading draws 88 % of the ink, above the line-art threshold, but the icon does
    not look like line art, so the solid reading (one filled part, holes kept) is taken."""
    _takes_the_solid_reading(SOLID_BUS, line_art_below=0.92)


def _takes_the_solid_reading(data: bytes, *, line_art_below: float):
    """Decompose ``data`` without and with the solid reading: the line-art layers draw at
    least :data:`SOLID_READING_BELOW` but under ``line_art_below`` of the ink; with it, one
    filled part draws it all and the warnings say the input is not line art. Returns the
    line-art reading."""
    from dataclasses import replace

    from semlayer.config import PipelineConfig
    from semlayer.pipeline import SOLID_READING_BELOW, decompose, ink_fidelity

    off = PipelineConfig()
    off = replace(off, vectorize=replace(off.vectorize, solid_reading=False))
    line_art = decompose(data, config=off)
    assert SOLID_READING_BELOW <= ink_fidelity(line_art.drawing, line_art.layers) < line_art_below
    icon = decompose(data)
    assert ink_fidelity(icon.drawing, icon.layers) > 0.99
    assert [layer.part.kind for layer in icon.layers] == ["thin"] and icon.layers[0].path.filled
    assert any("solid shape" in w for w in icon.warnings)
    assert any("does not look like line art" in w for w in icon.warnings)
    return line_art


def _solid_marker() -> bytes:
    """A solid map marker (a teardrop) with a white five-pointed star cut out of it."""
    import math

    pts = []
    for k in range(10):
        r = 90 if k % 2 == 0 else 38
        a = -math.pi / 2 + k * math.pi / 5
        pts.append(f"{256 + r * math.cos(a):.1f} {200 + r * math.sin(a):.1f}")
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512"><path fill="#000" fill-rule="evenodd" '
        'd="M256 40C150 40 90 120 90 200C90 310 256 480 256 480C256 480 422 310 422 200C422 120 362 40 256 40Z'
        f'M{" L".join(pts)}Z"/></svg>'
    ).encode()


@skia_drawn
def test_a_glyph_whose_ink_has_no_common_stroke_width_is_not_line_art():
    """A solid marker with a star cut out: under 10 % of its cross-sections are as wide as
    the measured "stroke" (line art: over 40 %), so it does not look like line art although
    it has a closed face and little ink; its line-art reading (91 % of the ink) gives way to
    the solid reading, with warnings that say so."""
    from semlayer.io.read import read_icon
    from semlayer.pipeline import LINE_ART_UNIFORMITY, decompose
    from semlayer.stages.rasterize import make_canvas, rasterize, render_svg
    from tests.conftest import svg_string

    line_art = _takes_the_solid_reading(_solid_marker(), line_art_below=0.93)
    assert line_art.drawing.stroke_uniformity < LINE_ART_UNIFORMITY
    # Line art (strokes of one width, measured on the ink of the flattened drawing) is not.
    data = svg_string('<circle cx="200" cy="256" r="110"/>', '<rect x="250" y="130" width="200" height="250"/>')
    cov = render_svg(data, make_canvas((0.0, 0.0, 512.0, 512.0), 512))
    drawing = rasterize(read_icon(_png_bytes(cov)))
    assert drawing.stroke_uniformity > 0.6
    assert not decompose(_png_bytes(cov)).warnings


def _png_bytes(coverage) -> bytes:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray((255 - 255 * coverage).round().astype(np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def _straight_end(pos, tan):
    from semlayer.backends.classical.complete import _End

    t = np.asarray(tan, dtype=float)
    return _End(part=0, block=0, pos=np.asarray(pos, dtype=float), tan=t / np.linalg.norm(t),
                straight=True, curvature=0.0, index=0, occluders=frozenset({1}))


def test_straight_ends_meet_at_a_near_corner_but_bridge_smoothly_when_it_lies_far_off():
    completer = ClassicalCompleter()
    # A right angle: the corner of the two lines is the bridge's turning point.
    pts, _ = completer._bridge(_straight_end((0, 0), (1, 0)), _straight_end((50, 50), (0, 1)), 6.0)
    assert np.min(np.linalg.norm(pts - [50.0, 0.0], axis=1)) < 1.0
    # The two sides of a lobe that runs under its neighbour, nearly antiparallel: their
    # lines meet some 660 px off; the bridge is a smooth curve near the two ends.
    e = _straight_end((160, 138), (0.99, 0.14))
    f = _straight_end((190, 468), (-0.935, 0.354))
    pts, bend = completer._bridge(e, f, 6.0)
    assert pts[:, 0].max() < 160 + 0.6 * 331
    assert np.allclose(pts[0], e.pos) and np.allclose(pts[-1], f.pos)
    assert np.isfinite(bend)


def test_good_continuation_votes_shape_the_completion_but_are_no_order_evidence(monkeypatch, circle_behind_square):
    """The hiding votes feed the provisional rank only; ``hiding_in_order`` passes them on."""
    drawing, _, _ = circle_behind_square
    parts = ClassicalSegmenter().segment(drawing)
    plain = {a.id: dict(a.above) for a in ClassicalCompleter().complete(drawing, parts)}
    marker = 100.0

    def loud(self, contours, votes, w):
        votes[0, 1] += marker  # an outsized "part 0 above part 1"

    monkeypatch.setattr(ClassicalCompleter, "_hiding_votes", loud)
    default = {a.id: dict(a.above) for a in ClassicalCompleter().complete(drawing, parts)}
    passed = {a.id: dict(a.above) for a in ClassicalCompleter(hiding_in_order=True).complete(drawing, parts)}
    net_plain = plain[0].get(1, 0.0) - plain[1].get(0, 0.0)
    net_default = default[0].get(1, 0.0) - default[1].get(0, 0.0)
    net_passed = passed[0].get(1, 0.0) - passed[1].get(0, 0.0)
    assert net_passed > marker / 2  # the evidence carries the marker vote ...
    assert abs(net_default) < marker / 2  # ... only when asked to
    # Without it the evidence is the junction and enclosure votes, whatever the hiding votes.
    assert default == plain


def test_cue_votes_are_the_votes_complete_ranks_by(circle_behind_square):
    """Per cue: the circle's outline ends at the square's stroke, so the junction votes put the
    square above; the enclosure and junction votes are the depth evidence ``complete`` hands on."""
    drawing, circle, square = circle_behind_square
    parts = ClassicalSegmenter().segment(drawing)
    cues = ClassicalCompleter().cue_votes(drawing, parts)
    assert set(cues) == {"enclosure", "junction", "continuation"}
    c = max(range(len(parts)), key=lambda k: iou(parts[k].mask, painted_mask(circle)))
    s = 1 - c
    junction = cues["junction"]
    assert junction[s, c] > junction[c, s]
    evidence = cues["enclosure"] + cues["junction"]
    completed = {a.id: a for a in ClassicalCompleter().complete(drawing, parts)}
    net = evidence[s, c] - evidence[c, s]
    assert completed[parts[s].id].above.get(parts[c].id, 0.0) == pytest.approx(net)


def test_stripes_whose_order_only_the_tie_break_decides_are_not_continued_under_each_other():
    # A flag of three stripes: each divider meets the outline in two T-junctions that vote
    # both ways alike, so no stripe is known to lie under another one.
    flag = '<rect x="60" y="100" width="392" height="312" rx="40"/>'
    dividers = '<path d="M60 204H452M60 308H452" fill="none"/>'
    drawing = drawing_of(flag, dividers)
    tiles = [
        painted_mask(f'<rect x="60" y="{y}" width="392" height="104"/>') & painted_mask(flag) for y in (100, 204, 308)
    ]
    parts, stack = run(drawing)
    assert len(stack) == 3
    for tile in tiles:
        stripe = best_match(stack, tile)
        assert stripe.amodal_area < 1.15 * stripe.visible_area
        assert iou(stripe.amodal, tile) > 0.9
    # By the rank alone, a stripe would be continued under its neighbours.
    parts = ClassicalSegmenter().segment(drawing)
    grown = ClassicalCompleter(hide_evidence=None).complete(drawing, parts)
    assert max(p.amodal_area / p.visible_area for p in grown) > 1.3


BLOB = '<path d="M100 256C100 120 200 90 256 150C312 90 412 120 412 256C412 380 330 420 256 420C182 420 100 380 100 256Z"/>'


def test_a_part_whose_hollow_an_upper_part_fills_grows_over_the_hollow():
    # Two lobes with a dip between them, and a disk sitting in the dip: the bridge under the
    # disk leaves the dip open; the convexity prior fills it where the disk covers it.
    disk = '<circle cx="256" cy="180" r="80"/>'
    drawing = drawing_of(BLOB, disk)
    parts = ClassicalSegmenter().segment(drawing)
    truth = painted_mask(BLOB)
    grown = max(ClassicalCompleter().complete(drawing, parts), key=lambda p: iou(p.amodal, truth))
    bridged = max(ClassicalCompleter(hull=False).complete(drawing, parts), key=lambda p: iou(p.amodal, truth))
    assert grown.method == "hull" and bridged.method == "bridge"
    assert iou(bridged.amodal, truth) < 0.85
    assert iou(grown.amodal, truth) > 0.97
    # It grew only where the disk covers it: the dip above the disk stays outside.
    assert not (grown.amodal & ~painted_mask(disk) & ~truth & ~drawing.ink).any()
    # The outline is a ring of its visible spans, bridges and hull stretches, so the vector
    # stage can still reuse the input's curves.
    assert grown.outline is not None and len(grown.outline) == 1


BODY = '<path d="M256 100C380 100 420 200 420 270C420 360 340 420 256 420C172 420 92 360 92 270C92 200 132 100 256 100Z"/>'


def _crescent_over_body(crescent: str):
    """The drawing of a crescent over the left edge of BODY, its parts, and a function
    completing them with options and returning the crescent's completed part."""
    drawing = drawing_of(BODY, crescent)
    parts = ClassicalSegmenter().segment(drawing)
    truth = painted_mask(crescent)

    def crescent_part(**options):
        out = ClassicalCompleter(**options).complete(drawing, parts)
        return max(out, key=lambda p: iou(p.visible, truth))

    return drawing, max(parts, key=lambda p: iou(p.mask, truth)), crescent_part


def test_a_shading_crescent_is_not_grown_under_the_body_beside_it():
    # The body does not lie inside the crescent's convex hull, so the crescent is not grown
    # under it.
    _, _, crescent_part = _crescent_over_body(
        '<path d="M256 100C132 100 92 200 92 270C92 360 172 420 256 420C190 380 160 330 160 270C160 200 190 130 256 100Z"/>'
    )
    assert crescent_part().amodal_area < 1.1 * crescent_part().visible_area
    # Without the test that the upper part lies inside the hull, it would be.
    assert crescent_part(hull_inside=0.0).amodal_area > 1.5 * crescent_part().visible_area


def test_a_thin_shading_strip_is_not_grown_to_its_hull():
    # The same layout with a crescent only about two strokes wide: its concavity is its
    # shape. Even with the inside test off, the width gate keeps it as bridged.
    drawing, strip, crescent_part = _crescent_over_body(
        '<path d="M256 100C132 100 92 200 92 270C92 360 172 420 256 420C182 410 102 360 102 270C102 200 142 110 256 100Z"/>'
    )
    assert _mean_width(strip.mask) < 2.5 * drawing.stroke_width
    assert crescent_part(hull_inside=0.0, hull_min_width=0.0).method == "hull"
    kept = crescent_part(hull_inside=0.0, hull_min_width=2.5)
    assert kept.method == "bridge" and kept.amodal_area < 1.5 * kept.visible_area


def test_mean_width_is_a_strips_width_and_a_discs_radius():
    strip = np.zeros((200, 200), bool)
    strip[50:60, 20:180] = True
    assert abs(_mean_width(strip) - 10) < 1
    yy, xx = np.mgrid[:200, :200]
    disc = (yy - 100) ** 2 + (xx - 100) ** 2 <= 40**2
    # Boundary pixels undercount a slanted edge's length, so a disc reads a little wide.
    assert 40 <= _mean_width(disc) < 46
    assert _mean_width(np.zeros((8, 8), bool)) == 0.0


def test_hull_vertex_indices_are_qhulls_vertices():
    from scipy.spatial import ConvexHull

    from semlayer.backends.classical.shapes import hull_vertex_indices

    rng = np.random.default_rng(3)
    for k in range(200):
        if k % 3 == 0:
            pts = rng.normal(size=(int(rng.integers(3, 300)), 2)) * 100
        elif k % 3 == 1:  # a noisy ring, most points on the hull
            a = np.sort(rng.uniform(0, 2 * np.pi, 500))
            pts = np.c_[np.cos(a), np.sin(a)] * (100 + rng.uniform(-3, 3, (500, 1))) + 256
        else:  # integer points: ties, repeats and collinear runs
            pts = np.round(rng.uniform(0, 40, size=(int(rng.integers(5, 200)), 2)))
        got = hull_vertex_indices(pts)
        want = np.sort(ConvexHull(pts).vertices)
        # Of repeated points either copy may be the vertex.
        assert np.array_equal(np.unique(pts[got], axis=0), np.unique(pts[want], axis=0))
        assert len(got) == len(want)
    # A square's edge midpoints are collinear, not vertices; a segment spans no area.
    square = np.array([[0, 0], [1, 0], [2, 0], [2, 2], [0, 2], [0, 1]], float)
    assert hull_vertex_indices(square).tolist() == [0, 2, 3, 4]
    assert len(hull_vertex_indices(np.array([[0, 0], [1, 1], [2, 2], [3, 3]], float))) == 0


def test_a_dome_continues_under_the_far_half_of_a_saucer_it_never_touches():
    # A dome behind a saucer drawn as two halves: the dome meets only the upper half, so no
    # vote relates it to the lower half, which the provisional rank's area tie-break puts
    # below the dome. The dome's circle runs under that half too.
    dome = '<circle cx="256" cy="230" r="100"/>'
    upper = '<path d="M36 300A220 70 0 0 1 476 300Z"/>'
    lower = '<path d="M36 300A220 70 0 0 0 476 300Z"/>'
    drawing = drawing_of(dome, lower, upper)
    parts = ClassicalSegmenter().segment(drawing)
    truth = painted_mask(dome)

    def dome_part(**options):
        return max(ClassicalCompleter(**options).complete(drawing, parts), key=lambda p: iou(p.amodal, truth))

    assert dome_part(room_unrelated=False).method == "bridge"
    assert iou(dome_part(room_unrelated=False).amodal, truth) < 0.65
    assert dome_part().method == "ellipse" and iou(dome_part().amodal, truth) > 0.98
    _, stack = run(drawing)
    order = [stack.index(best_match(stack, painted_mask(e))) for e in (dome, lower, upper)]
    assert order == sorted(order)


NOTCHED = np.array([[100, 100], [100, 400], [400, 400], [400, 100], [300, 100], [300, 160], [200, 160], [200, 100]], float)
"""The centre line of a square with a notch in its top edge (y down)."""


def _notched_stack(cover: str):
    """A notched square whose notch the convexity prior left open, under ``cover``, as the
    completer returned them (method ``hull``), bottom to top."""
    from semlayer.backends.classical import shapes as geo
    from semlayer.types import AmodalPart

    square = "M" + " ".join(f"{x:g} {y:g}" for x, y in NOTCHED) + "Z"
    element = f'<path d="{square}"/>'
    drawing = drawing_of(element, cover)
    ring = NOTCHED if geo.signed_area(NOTCHED) > 0 else NOTCHED[::-1]
    below, above = painted_mask(element), painted_mask(cover)
    part = AmodalPart(
        id=0, visible=below & ~above, amodal=below, fragments=(0,),
        shape=geo.fill_rings([ring], drawing.shape), outline=(ring.copy(),), method="hull",
    )
    top = AmodalPart(id=1, visible=above, amodal=above, fragments=(1,), method="visible")
    return drawing, part, top


def test_settle_grows_a_hull_part_to_its_hull_under_the_parts_now_above_it():
    from semlayer.stages.complete import settle

    cover = '<rect x="170" y="60" width="160" height="140"/>'
    drawing, part, top = _notched_stack(cover)
    full = painted_mask('<rect x="100" y="100" width="300" height="300"/>')
    assert iou(part.amodal, full) < 0.95
    on = ClassicalCompleter()  # on by default
    grown, same = settle(drawing, [part, top], backend=on)
    assert same is top
    assert iou(grown.amodal, full) > 0.99
    assert not (grown.amodal & ~part.amodal & ~top.amodal).any()  # added only under the cover
    assert grown.outline is not None and len(grown.outline) == 1
    # Nothing changes where the cover is not above, or with the option off.
    assert settle(drawing, [top, part], backend=on)[1] is part
    assert settle(drawing, [part, top], backend=ClassicalCompleter(settle_hull=False, settle_box=False))[0] is part


def test_settle_grows_a_hull_part_only_under_upper_parts_lying_mostly_inside_its_hull():
    from semlayer.stages.complete import settle

    # Half of this cover's visible area lies above the square, outside its hull.
    drawing, part, top = _notched_stack('<rect x="170" y="0" width="160" height="200"/>')
    full = painted_mask('<rect x="100" y="100" width="300" height="300"/>')
    assert settle(drawing, [part, top], backend=ClassicalCompleter())[0] is part
    grown = settle(drawing, [part, top], backend=ClassicalCompleter(settle_hull_inside=0.0))[0]
    assert iou(grown.amodal, full) > 0.99


PAGES = tuple(f'<rect x="{x}" y="{y}" width="280" height="340" rx="30"/>' for x, y in ((160, 40), (120, 80), (80, 120)))
"""Three stacked pages, back to front, each showing along its top and right edges."""


def test_settle_completes_pages_whose_corners_hide_under_the_pages_in_front_to_their_boxes():
    from semlayer.stages.complete import settle

    drawing = drawing_of(*PAGES)
    truths = [painted_mask(page) for page in PAGES]
    _, stack = run(drawing)
    pages = [best_match(stack, t) for t in truths]
    assert [stack.index(p) for p in pages] == [0, 1, 2]
    settled = settle(drawing, stack, backend=ClassicalCompleter())
    for k in (0, 1):
        assert iou(stack[k].amodal, truths[k]) < 0.9  # the completer alone leaves the corner out
        assert settled[k].method == "box"
        assert iou(settled[k].amodal, truths[k]) > 0.98
        covered = np.logical_or.reduce([p.amodal for p in stack[k + 1 :]])
        assert not (settled[k].amodal & ~stack[k].amodal & ~covered).any()  # added only under the pages in front
        assert settled[k].outline is not None and len(settled[k].outline) == 1
    assert settled[2] is stack[2]
    assert [p.method for p in settle(drawing, stack, backend=ClassicalCompleter(settle_box=False))].count("box") == 0


def _seen_under(points, cover: str, method: str = "visible"):
    """The polygon ``points`` as the completer left it (method ``method``) under ``cover``,
    and the cover, bottom to top."""
    from semlayer.backends.classical import shapes as geo
    from semlayer.types import AmodalPart

    corners = np.asarray(points, dtype=float)
    ring = np.vstack([np.linspace(corners[i], corners[(i + 1) % len(corners)], 100, endpoint=False) for i in range(len(corners))])
    if geo.signed_area(ring) < 0:
        ring = ring[::-1]
    element = "<path d='M" + " ".join(f"{x:g} {y:g}" for x, y in corners) + "Z'/>"
    drawing = drawing_of(element, cover)
    below, above = painted_mask(element), painted_mask(cover)
    part = AmodalPart(
        id=0, visible=below & ~above, amodal=below, fragments=(0,),
        shape=geo.fill_rings([ring], drawing.shape), outline=(ring,), method=method,
    )
    top = AmodalPart(id=1, visible=above, amodal=above, fragments=(1,), method="visible")
    return drawing, part, top


def test_box_corners_show_where_the_part_fills_them():
    from semlayer.backends.classical import shapes as geo
    from semlayer.backends.classical.complete import _box_corner

    def filled(ring):
        return geo.fill_rings([np.asarray(ring, dtype=float)], (512, 512))

    rounded = filled(geo.rounded_rect_points(100, 100, 400, 400, 30))
    assert all(_box_corner(rounded, x, y, sx, sy, 45) for x, y, sx, sy in ((100, 100, 1, 1), (400, 100, -1, 1), (100, 400, 1, -1), (400, 400, -1, -1)))
    # A page showing along its top and right edges, 25 px wide, under the page in front.
    sliver = rounded & ~filled([(60, 125), (375, 125), (375, 460), (60, 460)])
    assert _box_corner(sliver, 400, 100, -1, 1, 45) and _box_corner(sliver, 100, 100, 1, 1, 45)
    assert not _box_corner(sliver, 100, 400, 1, -1, 45)  # hidden under the front page


def test_settle_keeps_a_triangle_whose_box_would_show_a_triangle():
    from semlayer.stages.complete import settle

    # The cover hides the triangle's lower tip; the rest of its box is paper.
    drawing, part, top = _seen_under([(100, 100), (400, 100), (100, 400)], '<rect x="60" y="330" width="120" height="120"/>', "bridge")
    # Three corners of its box show (two of them tips), but the box would lie on paper.
    assert settle(drawing, [part, top], backend=ClassicalCompleter())[0] is part


def test_settle_keeps_a_c_round_a_nested_part_a_c():
    from semlayer.stages.complete import settle

    # Four corners of the C's box show and its slot lies under the nested part, but the
    # slot is a pocket the C surrounds on three sides, not a hidden corner.
    c_shape = [(400, 120), (110, 120), (110, 300), (400, 300), (400, 250), (170, 250), (170, 170), (400, 170)]
    drawing, part, top = _seen_under(c_shape, '<rect x="170" y="170" width="260" height="80" rx="10"/>')
    assert settle(drawing, [part, top], backend=ClassicalCompleter())[0] is part
    assert settle(drawing, [part, top], backend=ClassicalCompleter(settle_box_border=0.0))[0].method == "box"


def test_settle_keeps_a_part_whose_new_outline_would_show():
    from semlayer.stages.complete import settle

    # The cover hides only half of the notch: closing it would draw a stroke in the open.
    drawing, part, top = _notched_stack('<rect x="170" y="60" width="80" height="140"/>')
    grown = settle(drawing, [part, top], backend=ClassicalCompleter(settle_hull=True))[0]
    assert not (grown.amodal & ~part.amodal & ~top.amodal).any()


def _capped_disc(cover: str):
    """A disc whose cap above y = 200 lies under ``cover``, as the convexity prior left it
    (the disc cut along the chord, method ``hull``), and the cover, bottom to top."""
    from semlayer.backends.classical import shapes as geo
    from semlayer.types import AmodalPart

    angles = np.linspace(np.arcsin(-80 / 150), np.pi - np.arcsin(-80 / 150), 400)
    ring = np.column_stack([256 + 150 * np.cos(angles), 280 + 150 * np.sin(angles)])  # y down: the lower arc
    if geo.signed_area(ring) < 0:
        ring = ring[::-1]
    cut = "<path d='M" + " ".join(f"{x:.2f} {y:.2f}" for x, y in ring) + "Z'/>"
    drawing = drawing_of(cut, cover)
    shape = geo.fill_rings([ring], drawing.shape)
    above = painted_mask(cover)
    cut = painted_mask(cut)
    part = AmodalPart(
        id=0, visible=cut & ~above, amodal=cut, fragments=(0,), shape=shape, outline=(ring.copy(),), method="hull",
    )
    top = AmodalPart(id=1, visible=above, amodal=above, fragments=(1,), method="visible")
    return drawing, part, top, painted_mask('<circle cx="256" cy="280" r="150"/>')


def test_settle_completes_a_hull_part_whose_outline_is_an_ellipse_to_the_ellipse():
    from semlayer.stages.complete import settle

    drawing, part, top, disc = _capped_disc('<rect x="80" y="100" width="352" height="106"/>')
    assert iou(part.amodal, disc) < 0.9
    grown, same = settle(drawing, [part, top], backend=ClassicalCompleter())
    assert same is top
    assert grown.method == "ellipse" and iou(grown.amodal, disc) > 0.98
    assert not (grown.amodal & ~part.amodal & ~top.amodal).any()  # added only under the cover
    # A bridged part too; not a part left as seen, nor where the cover lies below, nor
    # with the option off.
    assert settle(drawing, [replace(part, method="bridge"), top], backend=ClassicalCompleter())[0].method == "ellipse"
    assert settle(drawing, [replace(part, method="visible"), top], backend=ClassicalCompleter())[0].method == "visible"
    assert settle(drawing, [top, part], backend=ClassicalCompleter())[1] is part
    assert settle(drawing, [part, top], backend=ClassicalCompleter(settle_ellipse=()))[0] is part


def test_settle_keeps_the_chord_where_the_ellipse_would_show():
    from semlayer.stages.complete import settle

    # The cover hides the left half of the cap only: the ellipse's stroke would show on the
    # paper right of it.
    drawing, part, top, _ = _capped_disc('<rect x="80" y="100" width="176" height="106"/>')
    assert settle(drawing, [part, top], backend=ClassicalCompleter())[0] is part


def test_settle_refuses_a_backend_that_grows_a_part_outside_the_parts_above_it():
    from dataclasses import replace

    from semlayer.stages.complete import settle

    drawing, part, top = _notched_stack('<rect x="170" y="60" width="160" height="140"/>')

    class Greedy:
        def settle(self, drawing, stack):
            return [replace(stack[0], amodal=np.ones_like(stack[0].amodal)), stack[1]]

    with pytest.raises(ValueError, match="outside the parts above it"):
        settle(drawing, [part, top], backend=Greedy())
    # A backend without settle keeps the stack.
    assert settle(drawing, [part, top], backend=object()) == [part, top]


def test_the_ellipse_prior_may_cross_the_parts_own_face_along_its_visible_outline(monkeypatch):
    # A knob more than half above a body: the ellipse fitted to its visible outline runs
    # along that outline, where it may dip a pixel into the knob's own face (fits and
    # rasterized strokes differ by that much). The test of where the ellipse may run counts
    # the part's visible area as allowed, not only the upper parts and its own stroke.
    import semlayer.backends.classical.complete as module

    knob = '<circle cx="256" cy="140" r="32"/>'
    drawing = drawing_of(knob, '<rect x="100" y="150" width="312" height="250" rx="20"/>')
    parts = ClassicalSegmenter().segment(drawing)
    seen = max(parts, key=lambda p: iou(p.mask, painted_mask(knob)))
    calls = []
    inside = module._inside_fraction

    def spy(pts, allowed, w):
        calls.append((len(pts), allowed))
        return inside(pts, allowed, w)

    monkeypatch.setattr(module, "_inside_fraction", spy)
    out = ClassicalCompleter().complete(drawing, parts)
    part = max(out, key=lambda p: iou(p.amodal, painted_mask(knob)))
    assert part.method == "ellipse" and iou(part.amodal, painted_mask(knob)) > 0.97
    rings = [allowed for n, allowed in calls if n >= 150]  # the ellipse ring, 2 pi r points
    assert rings and all((allowed | ~seen.mask).all() for allowed in rings)


def test_a_solid_piece_beside_line_art_is_drawn_solid_and_the_line_art_kept():
    """A rounded square drawn with a 30 px stroke beside a small solid eye (an almond with a
    white ring and a pupil): read at the square's stroke width, the eye's ring is a face in
    ink far thicker than a stroke and its layers miss part of its ink. That piece alone is
    drawn as its solid shape; the square keeps its line-art part."""
    from dataclasses import replace

    from semlayer.config import PipelineConfig
    from semlayer.pipeline import decompose, ink_fidelity

    eye = SOLID_EYE.decode().split(">", 1)[1].rsplit("</svg>", 1)[0]
    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">'
        '<rect x="30" y="150" width="200" height="200" rx="30" fill="none" stroke="#000" stroke-width="30"/>'
        f'<g transform="translate(270 140) scale(0.45)">{eye}</g></svg>'
    ).encode()
    config = PipelineConfig()
    icon = decompose(svg, config=config)
    assert ink_fidelity(icon.drawing, icon.layers) > 0.98
    assert any("drawn as solid shape" in w for w in icon.warnings)
    solid = [layer for layer in icon.layers if layer.part.method == "solid"]
    assert len(solid) == 1 and solid[0].path.filled and icon.layers[-1] is solid[0]
    box = np.argwhere(solid[0].part.visible)
    assert box[:, 1].min() > 260  # the eye, on the right
    square = [layer for layer in icon.layers if layer.part.kind == "closed"]
    assert square and all(np.argwhere(layer.part.visible)[:, 1].max() < 260 for layer in square)
    ids = [layer.part.id for layer in icon.layers]
    assert len(set(ids)) == len(ids) and [layer.order for layer in icon.layers] == list(range(len(ids)))
    assert solid[0].part.id in {p.id for p in icon.visible_parts}
    off = replace(config, vectorize=replace(config.vectorize, solid_reading=False))
    assert ink_fidelity(icon.drawing, decompose(svg, config=off).layers) < 0.9


@pytest.mark.parametrize("shape", ["ring", "dot"])
def test_too_many_parts_are_refused_before_their_masks_are_built(monkeypatch, shape):
    from semlayer.backends.classical import segment as classical
    from semlayer.stages.segment import TooManyParts

    # 12 x 12 rings (144 faces) or dots (144 blobs seeded by no face)
    def element(k):
        x, y = 24 + 40 * (k % 12), 24 + 40 * (k // 12)
        return f'<circle cx="{x}" cy="{y}" r="12"/>' if shape == "ring" else f'<path d="M{x} {y}h.01" fill="none"/>'

    drawing = drawing_of(*(element(k) for k in range(144)))
    assert len(ClassicalSegmenter().segment(drawing, max_parts=144)) == 144
    built = []
    monkeypatch.setattr(classical, "VisiblePart", lambda **kw: built.append(kw))
    with pytest.raises(TooManyParts, match=r"^(at least )?1(29|44) visible parts found; at most 128 are decomposed") as info:
        ClassicalSegmenter().segment(drawing, max_parts=128)
    assert info.value.limit == 128 and built == []


BALL = '<circle cx="256" cy="256" r="160"/>'
BAND = '<path d="M216 99.1 L296 99.1 L296 412.9 L216 412.9 Z" fill="none"/>'


@skia_drawn
def test_a_users_order_decides_what_is_hidden_and_completed():
    from semlayer.pipeline import decompose
    from semlayer.config import PipelineConfig
    from dataclasses import replace
    from tests.conftest import svg_string

    # A ball with a band across it: three faces, and the drawing does not say which is on
    # top. Held above both caps, the band hides their seams: the caps are one ball.
    svg = svg_string(BALL, BAND)
    plain = decompose(svg)
    assert len(plain.layers) == 3
    band = min(plain.layers, key=lambda layer: layer.part.visible.sum()).part.id
    caps = [layer.part.id for layer in plain.layers if layer.part.id != band]
    config = PipelineConfig()
    config = replace(config, order=replace(config.order, above=tuple((band, c) for c in caps)))
    pinned = decompose(svg, config=config)
    assert [layer.part.id for layer in pinned.layers] == [min(caps), band]
    ball = pinned.layers[0].part
    assert sorted(ball.fragments) == sorted(caps)
    assert iou(ball.amodal, painted_mask(BALL)) > 0.98
    assert pinned.warnings == ()


def test_the_completer_keeps_pins_against_its_votes(circle_behind_square):
    drawing, circle, square = circle_behind_square
    parts = ClassicalSegmenter().segment(drawing)
    c = max(parts, key=lambda p: iou(p.mask, painted_mask(circle)))
    s = max(parts, key=lambda p: iou(p.mask, painted_mask(square)))
    free = {a.id: a for a in ClassicalCompleter().complete(drawing, parts)}
    assert free[c.id].method == "ellipse"
    held = {a.id: a for a in ClassicalCompleter().complete(drawing, parts, above=[(c.id, s.id)])}
    # The circle held above the square is not completed under it; the square has nothing
    # hidden (its whole outline shows), and the evidence now says the circle is above.
    assert held[c.id].method == "visible"
    def grown(a):
        return np.count_nonzero(a.amodal & ~a.visible)

    assert grown(held[c.id]) < 0.1 * grown(free[c.id])
    assert held[c.id].above.get(s.id, 0) > 0 and c.id not in held[s.id].above
    with pytest.raises(ValueError, match="no part with id 99"):
        ClassicalCompleter().complete(drawing, parts, above=[(c.id, 99)])


def test_a_hull_chord_does_not_paint_the_notch_beside_a_roof():
    """A house whose shoulders step in beside its roof, with a window and a door inside it,
    as a bitmap (no input curves to fall back on). The body's hull closes the pockets of
    its outline; the shoulders' pockets lie in the body's own stroke, but a chord across
    them would paint the background in the notches, so they stay as drawn."""
    from tests.conftest import bitmap_decomposed

    _, drawn, ink = bitmap_decomposed(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round"><path d="M2 7h3l7-5 7 5h3v14H2z"/>'
        b'<circle cx="12" cy="10" r="2"/><path d="M10 21v-3a2 2 0 0 1 4 0v3"/></svg>'
    )
    # Before, the chords painted 4,697 pixels of background (fidelity 0.885).
    assert np.count_nonzero(drawn & ~ink) < 0.02 * np.count_nonzero(ink)
    assert iou(drawn, ink) > 0.97


def test_an_upsampled_bitmaps_outline_follows_the_middle_of_its_stroke():
    """A bell as a 48 px bitmap: upsampling puts the 0.5 level of its face's edge up to two
    canvas pixels off the drawn edge, and half the stroke width from there put the outline
    as far off the stroke's middle (fidelity 0.950). Halfway to the stroke's far edge it
    lies within what strays on both edges."""
    from semlayer.backends.classical import shapes as geo
    from semlayer.backends.classical.complete import _midline_offsets
    from tests.conftest import bitmap_decomposed, iou

    _, drawn, ink = bitmap_decomposed(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round"><path d="M10.268 21a2 2 0 0 0 '
        b'3.464 0m-10.47-5.674A1 1 0 0 0 4 17h16a1 1 0 0 0 .74-1.673C19.41 13.956 18 12.499 18 8A6 6 0 0 0 6 '
        b'8c0 4.499-1.411 5.956-2.738 7.326"/></svg>',
        px=48,
    )
    assert iou(drawn, ink) > 0.958
    # The offsets themselves: a ring stroke 10 px wide, read as if 8 px were the width.
    yy, xx = np.mgrid[0:100, 0:100] + 0.5
    r = np.hypot(xx - 50, yy - 50)
    coverage = np.clip(35.5 - r, 0.0, 1.0) * np.clip(r - 24.5, 0.0, 1.0)  # ink from 25 to 35
    t = np.linspace(0.0, 2 * np.pi, 200, endpoint=False)
    edge = np.stack([50 + 25 * np.cos(t), 50 + 25 * np.sin(t)], axis=1)
    if geo.signed_area(edge) < 0:
        edge = edge[::-1]
    # Upsampled 8 times: a 10 px section is within a quarter of a 9 px stroke and of half a
    # bitmap pixel (4 px) of it, so it is the stroke; not of a 6 px one.
    assert np.allclose(_midline_offsets(edge, coverage, 9.0, 8.0), 5.0, atol=0.3)
    assert np.allclose(_midline_offsets(edge, coverage, 6.0, 8.0), 3.0)
    # At one canvas pixel per bitmap pixel, 1 px more than the stroke is a wider stroke
    # (a solid glyph's ink round a cut-out), which keeps half the stroke width.
    assert np.allclose(_midline_offsets(edge, coverage, 9.0, 1.0), 4.5)
    assert np.allclose(_midline_offsets(edge, coverage, 10.2, 1.0), 5.0, atol=0.3)


def test_the_midline_of_an_outline_drawn_up_to_the_frame_reaches_the_frame():
    """A rounded square outline drawn up to the edge of its 16-unit frame, as a 173 px
    bitmap: past the canvas the coverage was read as 0 from the last pixel's centre on, the
    stroke's far edge came half a pixel short of the frame, and the outline sat that much
    inside (fidelity 0.953)."""
    from tests.conftest import bitmap_decomposed, iou

    icon, drawn, ink = bitmap_decomposed(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16"><path d="M14 1a1 1 0 0 1 1 1v12a1 1 '
        b'0 0 1-1 1H2a1 1 0 0 1-1-1V2a1 1 0 0 1 1-1zM2 0a2 2 0 0 0-2 2v12a2 2 0 0 0 2 2h12a2 2 0 0 0 2-2V2a2 '
        b'2 0 0 0-2-2z"/></svg>',
        px=173,
        view_box=(0.0, 0.0, 16.0, 16.0),
    )
    assert len(icon.layers) == 1
    assert iou(drawn, ink) > 0.99


def test_a_square_cut_across_two_corners_by_a_band_is_one_square_under_it():
    """The band hides two corners off-centre: 25 px of one side and 60 px of the other run
    under it at each, so the ends to be joined lie further than 60 degrees off their chord
    but their lines meet at the hidden corner (Kellman and Shipley's relatability)."""
    square = '<rect x="100" y="100" width="300" height="300"/>'
    band = '<path d="M40 15 L440 415 L440 500 L40 100 Z"/>'  # between y = x - 25 and y = x + 60
    parts, stack = run(drawing_of(square, band))
    assert len(parts) == 3  # the square is seen as two fragments
    sq = best_match(stack, painted_mask(square))
    assert len(sq.fragments) == 2
    assert iou(sq.amodal, painted_mask(square)) > 0.97
    assert stack.index(sq) < stack.index(best_match(stack, painted_mask(band)))


def test_relatable_ends_head_for_each_other_or_meet_at_a_corner():
    from semlayer.backends.classical.complete import _relatable

    down, left = (0, 1), (-1, 0)
    # A corner hidden off-centre: legs of 37 and 73 px, the exit 63 degrees off the chord.
    assert _relatable(_straight_end((400, 363), down), _straight_end((327, 400), left), 60.0)
    # Lines that meet behind the exit, or a turn of more than 90 degrees: not relatable.
    assert not _relatable(_straight_end((400, 437), down), _straight_end((327, 400), left), 60.0)
    assert not _relatable(_straight_end((400, 363), down), _straight_end((327, 400), (-1, -0.3)), 60.0)
    # Two sides of a lobe, side by side and antiparallel (their lines never meet).
    assert not _relatable(_straight_end((400, 363), down), _straight_end((370, 363), (0, -1)), 60.0)
