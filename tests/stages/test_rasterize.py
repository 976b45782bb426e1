import numpy as np
import pytest

from semlayer.errors import InputError
from semlayer.io.read import read_icon
from semlayer.stages.rasterize import estimate_stroke_width, make_canvas, rasterize
from tests.conftest import svg_string


@pytest.mark.parametrize("width", [2.0, 3.5, 6.0, 9.0, 14.0])
def test_stroke_width_is_measured_to_a_few_hundredths(width):
    svg = svg_string(
        '<circle cx="256" cy="256" r="150"/>',
        '<rect x="50" y="40" width="200" height="120" fill="none"/>',
        '<circle cx="300" cy="250" r="20" fill="#000"/>',  # a thick blob must not bias it
    ).replace(b'stroke-width="6"', f'stroke-width="{width}"'.encode())
    drawing = rasterize(read_icon(svg))
    assert drawing.stroke_width == pytest.approx(width, abs=0.06)


def test_stroke_width_of_a_bar():
    ink = np.zeros((40, 40), bool)
    ink[10:30, 18:24] = True
    assert estimate_stroke_width(ink, ink.astype(np.float32)) == pytest.approx(6.0, abs=0.01)


def test_a_solid_glyph_without_strokes_gets_a_small_default_width():
    # No cross-section of the ink ends within 80 px: not a stroke width of the blobs' size.
    ink = np.zeros((512, 512), bool)
    ink[50:250, 50:250] = True
    ink[300:480, 280:470] = True
    assert estimate_stroke_width(ink, ink.astype(np.float32)) == pytest.approx(512 / 64)


def test_canvas_keeps_aspect_and_maps_to_user_units():
    canvas = make_canvas((10.0, 20.0, 24.0, 12.0), 512)
    assert (canvas.width, canvas.height) == (512, 256)
    user = canvas.to_user(np.array([[0.0, 0.0], [512.0, 256.0]]))
    np.testing.assert_allclose(user, [[10.0, 20.0], [34.0, 32.0]])
    np.testing.assert_allclose(canvas.to_pixels(user), [[0.0, 0.0], [512.0, 256.0]])


def test_small_view_box_is_rendered_at_512():
    svg = svg_string('<circle cx="12" cy="12" r="8" stroke-width="2"/>', view_box="0 0 24 24").replace(
        b'stroke-width="6"', b'stroke-width="2"'
    )
    drawing = rasterize(read_icon(svg))
    assert drawing.shape == (512, 512)
    assert drawing.stroke_width == pytest.approx(2 * 512 / 24, rel=0.02)


def test_svg_that_draws_nothing_is_refused():
    with pytest.raises(InputError, match="draws nothing"):
        rasterize(read_icon(svg_string('<rect x="0" y="0" width="10" height="10" stroke="none"/>')))


def test_ink_over_the_whole_canvas_is_refused():
    # A style sheet's stroke-width of 1e9 (found by fuzzing: it ran the segmenter's filters
    # out of memory): the round caps of one short line paint every pixel.
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><path fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" d="M12 17v4"/><style>path{stroke-width:1e9}</style></svg>'
    )
    from tests.conftest import skia_draws

    # resvg, where skia cannot load, is not asked to draw it at all (semlayer.raster.RESVG_REACH)
    with pytest.raises(InputError, match="covers the whole" if skia_draws() else "beyond its reach"):
        rasterize(read_icon(svg))


def test_a_declared_stroke_width_no_drawing_has_is_measured_instead():
    svg = svg_string('<circle cx="256" cy="256" r="150"/>', '<rect x="50" y="40" width="200" height="120" fill="none"/>')
    declared = read_icon(svg)
    assert declared.stroke_width_user == 6.0
    assert rasterize(declared).stroke_width == 6.0  # taken as declared
    from dataclasses import replace

    drawing = rasterize(replace(declared, stroke_width_user=5000.0))
    assert drawing.stroke_width == pytest.approx(6.0, abs=0.06)  # measured, not 5000


@pytest.mark.parametrize("size", [24, 48, 96, 512])
def test_stroke_width_of_a_small_bitmap_is_measured_on_its_upsampled_edges(size):
    # A 24-unit icon with 2-unit strokes rendered to a PNG of `size` px: on the 512 px
    # canvas its strokes are 2 / 24 * 512 px wide however blurred bicubic upsampling leaves
    # the edges (a fixed 3 px ramp read every cross-section of a <= 48 px icon as unended).
    import io

    from PIL import Image

    from semlayer.stages.rasterize import render_svg

    svg = svg_string(
        '<rect x="3" y="5" width="18" height="14" rx="2"/>', '<circle cx="12" cy="12" r="3"/>', view_box="0 0 24 24"
    ).replace(b'stroke-width="6"', b'stroke-width="2"')
    cov = render_svg(svg, make_canvas((0.0, 0.0, 24.0, 24.0), size))
    buf = io.BytesIO()
    Image.fromarray((255 - 255 * cov).round().astype(np.uint8)).save(buf, format="PNG")
    drawing = rasterize(read_icon(buf.getvalue()))
    assert drawing.stroke_width == pytest.approx(2 / 24 * 512, rel=0.05)


def test_render_follows_plain_href_as_well_as_xlink_href():
    from semlayer.stages.rasterize import render_svg

    def doc(attr, ns=""):
        return (
            f'<svg xmlns="http://www.w3.org/2000/svg"{ns} viewBox="0 0 24 24"><defs><path id="a" d="M4 4h16v16H4z"/></defs>'
            f'<use {attr}="#a" fill="none" stroke="#000" stroke-width="2"/></svg>'
        ).encode()

    canvas = make_canvas((0, 0, 24, 24), 96)
    plain = render_svg(doc("href"), canvas) >= 0.5
    xlink = render_svg(doc("xlink:href", ' xmlns:xlink="http://www.w3.org/1999/xlink"'), canvas) >= 0.5
    assert plain.sum() > 500 and np.array_equal(plain, xlink)


@pytest.mark.parametrize("colour", ["#ffa000", "#90caf9", "#1e88e5", "#777"])
def test_an_svg_in_one_colour_reads_as_the_same_svg_in_black(colour):
    """Amber, light blue, blue or grey line art: its ink's core is stretched to full ink, as
    a bitmap's is, so the strokes are as wide as in black (not refused, nor thinned)."""

    def drawing(paint):
        return rasterize(read_icon(svg_string(f'<circle cx="256" cy="256" r="100" fill="none" stroke="{paint}"/>')))

    black, coloured = drawing("#000"), drawing(colour)
    assert np.count_nonzero(black.ink != coloured.ink) <= 0.02 * np.count_nonzero(black.ink)
    assert abs(coloured.stroke_width - black.stroke_width) < 0.3
    assert any("read as full ink" in w for w in coloured.warnings)
    assert not any("read as full ink" in w for w in black.warnings)


def test_an_svg_of_paint_too_pale_to_be_ink_draws_nothing():
    pale = svg_string('<circle cx="256" cy="256" r="100" fill="none" stroke="#f1f5f9"/>')
    with pytest.raises(InputError, match=r"SVG draws only pale paint \(at most 4 % dark; ink must be at least 10 %\)"):
        rasterize(read_icon(pale))


def test_render_expands_uses_of_symbols_that_skia_cannot_draw():
    from semlayer.stages.rasterize import render_svg

    doc = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><defs><symbol id="s" viewBox="0 0 12 12">'
        '<rect x="2" y="2" width="8" height="8"/></symbol></defs><use href="#s" width="12" height="12" x="6" y="6"/></svg>'
    ).encode()
    ink = render_svg(doc, make_canvas((0, 0, 24, 24), 96)) >= 0.5
    rows, cols = np.nonzero(ink)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (32, 63, 32, 63)  # 8 units at 4 px, from (8, 8)


def test_grey_ink_is_as_wide_as_its_shade_says():
    # A bar of grey ink (a pencil, a gradient): its coverage's integral across is 0.7 of its
    # width; the plateau's level gives the width back.
    from semlayer.stages.rasterize import stroke_statistics

    cov = np.zeros((80, 80), np.float32)
    cov[10:70, 30:42] = 0.7
    width, uniformity = stroke_statistics(cov >= 0.5, cov)
    assert width == pytest.approx(12.0, abs=0.1) and uniformity > 0.5


def _scan_png(svg: bytes, size: int, *, noise: float, blur: float) -> bytes:
    import io

    from PIL import Image, ImageFilter

    from semlayer.stages.rasterize import render_svg

    cov = render_svg(svg, make_canvas((0.0, 0.0, 24.0, 24.0), size))
    h, w = cov.shape
    yy, xx = np.mgrid[0:h, 0:w]
    lamp = 1.0 - 0.4 * (xx / (w - 1)) * (yy / (h - 1))
    ink = 0.2 + 0.25 * xx / (w - 1)
    lum = lamp * ((1.0 - cov) + ink * cov) + np.random.default_rng(0).normal(0.0, noise, cov.shape)
    im = Image.fromarray((np.clip(lum, 0, 1) * 255).round().astype(np.uint8)).filter(ImageFilter.GaussianBlur(blur))
    buf = io.BytesIO()
    im.save(buf, format="JPEG", quality=60)
    return buf.getvalue()


def test_a_noisy_blurred_scan_has_the_stroke_width_and_uniformity_of_line_art():
    # Noise on the paper and blurred edges: the cross-sections still end (on the paper's
    # noise level, further behind the edge), grey ink counts at its shade.
    svg = svg_string(
        '<rect x="3" y="5" width="18" height="14" rx="2"/>', '<circle cx="12" cy="12" r="3"/>', view_box="0 0 24 24"
    ).replace(b'stroke-width="6"', b'stroke-width="2"')
    drawing = rasterize(read_icon(_scan_png(svg, 256, noise=0.03, blur=0.8)))
    assert drawing.stroke_width == pytest.approx(2 / 24 * 512, rel=0.03)
    assert drawing.stroke_uniformity > 0.6


def test_grey_paint_behind_edges_is_not_taken_for_blur(monkeypatch):
    # A duotone icon: black strokes round a 20 % grey face. The face's side of each stroke
    # never reaches the paper, whatever the ramp; looking further behind changes nothing
    # then, and the cross-sections are those of the plain ramp.
    import semlayer.stages.rasterize as rasterize_module

    cov = np.zeros((200, 200), np.float32)
    cov[40:160, 40:160] = 0.2
    cov[48:120, 48:120] = 0.0  # paper 8 px behind the top and left strokes' inner edges
    for a, b in ((30, 40), (160, 170)):
        cov[a:b, 30:170] = 1.0
        cov[30:170, a:b] = 1.0
    ink = cov >= 0.5
    widened = rasterize_module.stroke_statistics(ink, cov)
    monkeypatch.setattr(rasterize_module, "RAMP_WIDENINGS", 0)
    plain = rasterize_module.stroke_statistics(ink, cov)
    assert widened == plain
    # (From a wider ramp on, a share of them do end behind the edges.)
    assert rasterize_module.stroke_statistics(ink, cov, ramp=12.0) != plain


@pytest.mark.parametrize("size", [24, 48])
def test_stroke_width_of_slanted_strokes_in_a_small_bitmap_is_not_overestimated(size):
    # A chevron at 45 degrees and a bar, 2 units wide on 24: the contour's tangent along the
    # slanted staircase is noisy, and a cross-section off the normal is longer than the
    # stroke is wide (this one was measured 3 to 6 % too wide, and the output's strokes with it).
    from tests.conftest import bitmap_of

    svg = svg_string('<path d="M12 19h8M4 17l6-6l-6-6" fill="none"/>', view_box="0 0 24 24").replace(
        b'stroke-width="6"', b'stroke-width="2"'
    )
    drawing = rasterize(read_icon(bitmap_of(svg, size)))
    assert drawing.stroke_width == pytest.approx(2 / 24 * 512, rel=0.02)


def test_markers_are_drawn_as_browsers_draw_them(monkeypatch):
    # skia's SVG DOM leaves markers out; such a document is drawn by resvg.
    arrow = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><defs><marker id="a" viewBox="0 0 10 10" '
        b'refX="5" refY="5" markerWidth="4" markerHeight="4" orient="auto"><path d="M0 0L10 5L0 10z"/></marker>'
        b'</defs><path d="M3 12h14" stroke="#000" stroke-width="2" fill="none" marker-end="url(#a)"/>'
        b'<circle cx="12" cy="12" r="10" fill="none" stroke="#000" stroke-width="1.5"/></svg>'
    )
    bare = arrow.replace(b' marker-end="url(#a)"', b"")
    with_head = rasterize(read_icon(arrow)).ink  # skia loads here, and still draws no marker
    monkeypatch.setenv("SEMLAYER_RENDERER", "fallback")  # the bare drawing by resvg too
    without = rasterize(read_icon(bare)).ink
    head = with_head & ~without
    assert np.count_nonzero(head) > 5000  # the arrowhead: 8 x 8 user units (170 px) centred at x = 17
    ys, xs = np.nonzero(head)
    assert xs.min() > 250 and abs(ys.mean() - 256) < 10


def test_a_stroke_painted_under_its_fill_shows_only_its_outer_half(monkeypatch):
    ring = '<circle cx="12" cy="12" r="8" fill="#fff" stroke="#000" stroke-width="4"{}/>'
    doc = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">{}</svg>'
    under = rasterize(read_icon(doc.format(ring.format(' paint-order="stroke"')).encode()))
    over = rasterize(read_icon(doc.format(ring.format("")).encode()))
    assert 0.4 < np.count_nonzero(under.ink) / np.count_nonzero(over.ink) < 0.6  # outer 2 of 4 units
    assert abs(under.stroke_width - over.stroke_width / 2) < 1.5


def test_a_stroke_width_in_em_is_a_browsers_16_px_font_size():
    doc = '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><circle cx="12" cy="12" r="8" fill="none" stroke="#000" {}/></svg>'
    em = rasterize(read_icon(doc.format('style="stroke-width:0.125em"').encode()))
    units = rasterize(read_icon(doc.format('stroke-width="2"').encode()))
    assert abs(np.count_nonzero(em.ink) - np.count_nonzero(units.ink)) < 0.02 * np.count_nonzero(units.ink)
    assert abs(em.stroke_width - units.stroke_width) < 0.5


CIRCLE_AND_SQUARE = ('<circle cx="200" cy="256" r="110"/>', '<rect x="250" y="130" width="200" height="250"/>')


def _parts_in(svg_text: str, view_box: str) -> np.ndarray:
    """Each part's painted region with the output's viewBox set to ``view_box``, 512 px."""
    import re

    from semlayer.data.contract import amodal_masks, read_layered_svg

    return amodal_masks(read_layered_svg(re.sub(r'viewBox="[^"]+"', f'viewBox="{view_box}"', svg_text, count=1)), 512)


def test_a_small_drawing_in_a_wide_margin_is_read_on_a_canvas_round_its_ink():
    from dataclasses import replace

    from semlayer import PipelineConfig, decompose
    from tests.conftest import iou

    wide = svg_string(*CIRCLE_AND_SQUARE, view_box="-512 -512 1536 1536")
    drawing = rasterize(read_icon(wide))
    x, y, w, h = drawing.canvas.view_box
    assert -512 < x and x + w < 1024 and -512 < y and y + h < 1024  # within the view box
    rows, cols = np.nonzero(drawing.ink)
    assert cols.max() - cols.min() > 440  # the ink's long side gets most of the 512 px
    assert drawing.stroke_width == pytest.approx(6.0 * 512 / w, abs=0.1)
    # Drawn in the input's user units, into the input's viewBox, as the icon alone would be.
    plain = decompose(svg_string(*CIRCLE_AND_SQUARE))
    out = decompose(wide)
    assert 'viewBox="-512 -512 1536 1536"' in out.to_svg()
    want, got = _parts_in(plain.to_svg(), "0 0 512 512"), _parts_in(out.to_svg(), "0 0 512 512")
    assert len(got) == len(want) == 2
    assert min(iou(a, b) for a, b in zip(want, got)) > 0.97
    config = PipelineConfig()
    whole = decompose(wide, config=replace(config, raster=replace(config.raster, crop_below=0.0)))
    assert whole.drawing.canvas.view_box == (-512.0, -512.0, 1536.0, 1536.0)
    # A given stroke width keeps its meaning: pixels at 512 on the view box's long side.
    given = rasterize(read_icon(wide), config=replace(config.raster, stroke_width=2.0))
    assert given.stroke_width == pytest.approx(2.0 * 1536 / 512 * 512 / w)


def test_a_small_icon_in_a_big_bitmap_is_read_round_its_ink():
    import io

    from PIL import Image

    from semlayer import decompose

    icon = rasterize(read_icon(svg_string(*CIRCLE_AND_SQUARE)), config=None)
    grey = (255 - 255 * icon.coverage).astype(np.uint8)
    page = np.full((1200, 900), 255, np.uint8)
    page[300:812, 200:712] = grey  # the 512 px drawing in a 900 x 1200 screenshot
    buf = io.BytesIO()
    Image.fromarray(page).save(buf, format="PNG")
    drawing = rasterize(read_icon(buf.getvalue()))
    x, y, w, h = drawing.canvas.view_box
    assert x >= 0 and y >= 0 and x + w <= 900 and y + h <= 1200 and max(w, h) < 600
    assert x == int(x) and w == int(w)  # whole pixels of the bitmap
    # A box near 512 px is made 512 px: the bitmap read pixel for pixel, not resampled.
    assert drawing.canvas.scale == 1.0 and drawing.source_pixel == 1.0
    own = rasterize(read_icon(svg_string(*CIRCLE_AND_SQUARE)))
    assert drawing.ink.sum() == own.ink.sum()
    out = decompose(buf.getvalue())
    assert 'viewBox="0 0 900 1200"' in out.to_svg() and len(out.layers) == 2


def test_a_shrunk_screenshot_of_an_icon_comes_out_closer_to_the_icon_read_round_its_ink():
    """The camera example at a quarter of a 512 px picture (128 px): read on the whole
    picture it lost a part; read round its ink, every part is there."""
    import io
    from dataclasses import replace
    from pathlib import Path

    from PIL import Image

    from semlayer import PipelineConfig, decompose
    from tests.conftest import iou

    source = (Path(__file__).resolve().parents[2] / "examples" / "camera.svg").read_bytes()
    plain = decompose(source)
    assert 'viewBox="0 0 512 512"' in plain.to_svg()
    want = _parts_in(plain.to_svg(), "0 0 512 512")
    grey = (255 - 255 * rasterize(read_icon(source)).coverage).astype(np.uint8)
    page = np.full((2048, 2048), 255, np.uint8)
    page[512:1024, 512:1024] = grey
    buf = io.BytesIO()
    Image.fromarray(page).resize((512, 512), Image.Resampling.LANCZOS).save(buf, format="PNG")
    config = PipelineConfig()
    scores = []
    for crop_below in (0.0, config.raster.crop_below):
        out = decompose(buf.getvalue(), config=replace(config, raster=replace(config.raster, crop_below=crop_below)))
        got = _parts_in(out.to_svg(), "128 128 128 128")
        scores.append((len(got), min(max(iou(a, b) for b in got) for a in want)))
    assert scores[1][0] == len(want) and scores[1][1] > 0.9, scores
    assert scores[1][1] > scores[0][1] + 0.1, scores


def test_a_drawing_that_fills_its_view_box_keeps_the_whole_of_it():
    drawing = rasterize(read_icon(svg_string('<rect x="40" y="60" width="430" height="300"/>')))
    assert drawing.canvas.view_box == (0.0, 0.0, 512.0, 512.0)
    # A small drawing at the view box's edge: the box round it stops at the edge.
    corner = rasterize(read_icon(svg_string('<rect x="-20" y="-20" width="120" height="100"/>')))
    assert corner.canvas.view_box[:2] == (0.0, 0.0) and corner.canvas.view_box[2] < 200
    assert corner.ink[0].any() and corner.ink[:, 0].any()  # cut by the view box, as before
