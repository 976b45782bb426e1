"""Reading untrusted input: every kind of bad input gets one clear InputError."""

import io
import struct
import zlib

import numpy as np
import pytest
from PIL import Image

from semlayer.errors import InputError
from semlayer.io.read import read_icon
from tests.conftest import svg_string


def png_bytes(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(array).save(buf, format="PNG")
    return buf.getvalue()


def png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width x height`` (the pixel data is a stub)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64)) + chunk(b"IEND", b"")


BAD_INPUTS = [
    # (name, bytes, message fragment)
    ("truncated XML", svg_string('<circle cx="10" cy="10" r="5"/>')[:-20], "malformed SVG"),
    ("not svg root", b'<?xml version="1.0"?><html xmlns="x"><body/></html>', "root element"),
    ("empty file", b"", "empty"),
    (
        "external entity",
        b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>'
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><text>&xxe;</text></svg>',
        "entities",
    ),
    (
        "entity expansion bomb",
        b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
        b'<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]>'
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><desc>&c;</desc></svg>',
        "entities",
    ),
    (
        "external image",
        svg_string('<image href="http://example.com/x.png" width="10" height="10"/>'),
        "not supported",
    ),
    (
        "external use",
        svg_string('<use href="other.svg#shape"/>'),
        "external reference",
    ),
    (
        "external css url",
        svg_string('<rect width="10" height="10" style="fill:url(http://example.com/p.svg#g)"/>'),
        "external reference",
    ),
    ("css import", svg_string("<style>@import url(x.css);</style>"), "@import"),
    # (the readers walk the tree recursively: a RecursionError before)
    ("deep nesting", svg_string("<g>" * 5000 + '<circle cx="5" cy="5" r="3"/>' + "</g>" * 5000), "nested more than 200 deep"),
    ("no size", b'<svg xmlns="http://www.w3.org/2000/svg"><circle r="3"/></svg>', "viewBox"),
    ("uniform png", png_bytes(np.full((64, 64), 255, np.uint8)), "uniform"),
    ("uniform black png", png_bytes(np.zeros((64, 64), np.uint8)), "uniform"),
    ("tiny png", png_bytes(np.zeros((4, 4), np.uint8)), "at least"),
    ("huge png", png_header_only(20000, 20000), "pixels"),
    ("random bytes", bytes(np.random.default_rng(0).integers(0, 256, 2000, dtype=np.uint8)), "format"),
]


@pytest.mark.parametrize("name,data,message", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_bytes_raise_one_line_input_error(name, data, message):
    with pytest.raises(InputError, match=message) as info:
        read_icon(data)
    assert "\n" not in str(info.value)


def test_groups_nested_150_deep_are_read():
    icon = read_icon(svg_string("<g>" * 150 + '<circle cx="5" cy="5" r="3"/>' + "</g>" * 150))
    assert icon.kind == "svg" and icon.svg_bytes.count(b"<g") == 151  # and svg_string's own


def test_random_bytes_named_png_are_refused(tmp_path):
    path = tmp_path / "noise.png"
    path.write_bytes(bytes(np.random.default_rng(1).integers(0, 256, 5000, dtype=np.uint8)))
    with pytest.raises(InputError, match="noise.png: not a valid PNG"):
        read_icon(path)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        read_icon(tmp_path / "missing.svg")
    with pytest.raises(InputError, match="not a regular file"):
        read_icon(tmp_path)


def test_svg_is_sanitized_and_scripts_dropped():
    icon = read_icon(svg_string('<circle cx="5" cy="5" r="3"/>', "<script>alert(1)</script>"))
    assert b"script" not in icon.svg_bytes
    assert any("script" in w for w in icon.warnings)


def test_view_box_and_stroke_width_are_read():
    icon = read_icon(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="currentColor" '
        b'stroke-width="2"><path d="M4 4h16v16H4z"/><circle cx="12" cy="12" r="3"/></svg>'
    )
    assert icon.view_box == (0.0, 0.0, 24.0, 24.0)
    assert icon.stroke_width_user == 2.0


def test_dark_background_png_is_inverted_with_a_warning():
    img = np.zeros((64, 64), np.uint8)
    img[20:40, 20:40] = 255
    icon = read_icon(png_bytes(img))
    assert icon.image[30, 30] > 0.9 and icon.image[2, 2] < 0.1
    assert any("dark background" in w for w in icon.warnings)


def test_a_glyph_filling_the_frame_is_no_dark_background():
    # Bootstrap's filled square as a bitmap: black up to the frame but for its rounded
    # corners, a white detail inside. Read as light ink on dark it came out as the white
    # detail alone (fidelity 0); the border is not dark all round.
    yy, xx = np.mgrid[0:64, 0:64] + 0.5
    corner = np.hypot(np.maximum(np.abs(xx - 32) - 22, 0), np.maximum(np.abs(yy - 32) - 22, 0))
    img = np.where(corner > 10, 255, 0).astype(np.uint8)
    img[28:36, 20:44] = 255  # a white bar inside
    icon = read_icon(png_bytes(img))
    assert icon.image[32, 10] > 0.9 and icon.image[32, 32] < 0.1 and icon.image[1, 1] < 0.1
    assert not any("dark background" in w for w in icon.warnings)
    # The same glyph black on a transparent background, drawn up to its frame all round.
    rgba = np.zeros((64, 64, 4), np.uint8)
    rgba[..., 3] = 255 - img
    rgba[:, :, 3][:, :2] = rgba[:, :, 3][:, -2:] = 255  # ink along the whole border
    icon = read_icon(png_bytes(rgba))
    assert icon.image[32, 10] > 0.9 and icon.image[32, 32] < 0.1
    assert not any("dark background" in w for w in icon.warnings)


@pytest.mark.parametrize(
    "inner, px", [("", 173), ('<rect x="8" y="8" width="8" height="8" rx="3"/>', 128)]
)
def test_a_half_opaque_disc_is_no_uneven_paper(inner, px):
    # A duotone icon as a bitmap (solar's stop-circle-bold-duotone): a disc at half opacity,
    # here alone or round a black square. The paper the lighting fit kept was only the
    # corners round the disc, and the surface fitted to them bulged into the disc: it was
    # "evened out" into a pale ring, and its rim into a hundred specks.
    from semlayer.stages.rasterize import make_canvas, render_svg

    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">'
        f'<circle cx="12" cy="12" r="10" opacity=".5"/>{inner}</svg>'
    ).encode()
    cov = render_svg(svg, make_canvas((0.0, 0.0, 24.0, 24.0), px))
    icon = read_icon(png_bytes(((1 - cov) * 255).round().astype(np.uint8)))
    assert not any("uneven paper" in w for w in icon.warnings)
    disc = [float(icon.image[y, x]) for y, x in ((px // 2, px // 6), (px // 6, px // 2), (px // 4, px // 4))]
    assert max(disc) - min(disc) < 0.01 and min(disc) >= 0.49  # one shade, all of it ink


def _negative_tile() -> np.ndarray:
    """A white bar cut out of a black tile that fills the frame (grey levels, 64 x 64)."""
    img = np.zeros((64, 64), np.uint8)
    img[28:36, 16:48] = 255
    return img


def test_the_background_can_be_given():
    from semlayer.config import RasterConfig

    # A negative tile: dark all round, so it reads as light ink on dark unless told.
    icon = read_icon(png_bytes(_negative_tile()))
    assert icon.image[32, 32] > 0.9 and icon.image[4, 4] < 0.1
    assert any("--background light" in w for w in icon.warnings)
    icon = read_icon(png_bytes(_negative_tile()), config=RasterConfig(background="light"))
    assert icon.image[32, 32] < 0.1 and icon.image[4, 4] > 0.9
    assert not any("dark background" in w for w in icon.warnings)
    # A ring on white paper, read as light ink on dark as asked: its paper is the ink.
    cov = _ring_coverage()
    icon = read_icon(png_bytes(((1 - cov) * 255).astype(np.uint8)), config=RasterConfig(background="dark"))
    assert icon.image[2, 2] > 0.9 and icon.image[17, 17] < 0.1
    with pytest.raises(ValueError, match="background"):
        from semlayer.io.read import bitmap_coverage

        bitmap_coverage(np.ones((8, 8, 4), np.float32), "grey")


def _ring_coverage(size: int = 64) -> np.ndarray:
    """A square outline 4 px wide: 1 on the ink, 0 elsewhere."""
    cov = np.zeros((size, size), np.float32)
    cov[16:48, 16:48] = 1.0
    cov[20:44, 20:44] = 0.0
    return cov


def test_light_ink_on_a_transparent_background_reads_its_opacity():
    cov = _ring_coverage()
    rgba = np.zeros((64, 64, 4), np.uint8)
    rgba[..., :3] = 255  # white ink, for dark themes: over white it draws nothing
    rgba[..., 3] = (cov * 255).astype(np.uint8)
    icon = read_icon(png_bytes(rgba))
    assert np.array_equal(icon.image >= 0.5, cov >= 0.5)
    assert any("transparent" in w for w in icon.warnings)


def test_dark_ink_on_a_transparent_background_needs_no_warning():
    cov = _ring_coverage()
    rgba = np.zeros((64, 64, 4), np.uint8)
    rgba[..., 3] = (cov * 255).astype(np.uint8)
    icon = read_icon(png_bytes(rgba))
    assert np.array_equal(icon.image >= 0.5, cov >= 0.5)
    assert icon.warnings == ()


@pytest.mark.parametrize(
    "ink, paper",
    [((30, 90, 200), (255, 255, 255)), ((170, 170, 170), (255, 255, 255)), ((90, 90, 90), (235, 225, 205))],
    ids=["blue ink", "light grey ink", "grey ink on tinted paper"],
)
def test_faint_or_coloured_ink_is_stretched_to_full_ink(ink, paper):
    cov = _ring_coverage()
    rgb = np.array(paper, np.float32) * (1 - cov[..., None]) + np.array(ink, np.float32) * cov[..., None]
    icon = read_icon(png_bytes(rgb.round().astype(np.uint8)))
    assert icon.image[18, 30] > 0.99 and icon.image[2, 2] < 0.01 and icon.image[32, 32] < 0.01
    assert np.array_equal(icon.image >= 0.5, cov >= 0.5)


def test_black_on_white_is_left_as_it_is():
    cov = _ring_coverage()
    cov[15, 16:48] = 0.3  # an anti-aliased edge row
    icon = read_icon(png_bytes(((1 - cov) * 255).round().astype(np.uint8)))
    assert np.allclose(icon.image, cov, atol=1.5 / 255)  # unchanged, to the 8-bit step


def test_ink_along_the_whole_border_is_no_background():
    # An outline drawn from edge to edge (Bootstrap's square as a PNG): the border is all
    # ink, yet the paper inside is the background (it was refused as uniform).
    cov = np.zeros((64, 64), np.float32)
    cov[:6, :] = cov[-6:, :] = cov[:, :6] = cov[:, -6:] = 1.0
    cov[6, 6:58] = 0.4  # an anti-aliased edge row
    icon = read_icon(png_bytes(((1 - cov) * 255).round().astype(np.uint8)))
    assert np.allclose(icon.image, cov, atol=1.5 / 255)
    assert not any("dark background" in w for w in icon.warnings)


def test_faint_specks_only_are_uniform():
    img = np.full((64, 64), 255, np.uint8)
    img[30:34, 30:34] = 225  # 12 % darker than the paper
    with pytest.raises(InputError, match="uniform"):
        read_icon(png_bytes(img))


def _wrapped(png: bytes, image_attrs: str, view_box: str = "0 0 24 24", extra: str = "") -> bytes:
    import base64

    href = "data:image/png;base64," + base64.b64encode(png).decode()
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" viewBox="{view_box}">'
        f'<image {image_attrs} xlink:href="{href}"/>{extra}</svg>'
    ).encode()


def test_an_svg_that_wraps_a_bitmap_is_read_as_that_bitmap_in_its_view_box():
    cov = _ring_coverage()
    png = png_bytes(((1 - cov) * 255).astype(np.uint8))
    icon = read_icon(_wrapped(png, 'x="0" y="0" width="24" height="24"'))
    assert icon.kind == "raster" and icon.view_box == (0.0, 0.0, 24.0, 24.0)
    assert np.array_equal(icon.image >= 0.5, cov >= 0.5)
    assert any("wraps a bitmap" in w for w in icon.warnings)
    # In the right half of a 48 x 24 box (meet, centred): the ring sits there, at 64 px per 24 units.
    icon = read_icon(_wrapped(png, 'x="24" y="0" width="24" height="24"', view_box="0 0 48 24"))
    assert icon.image.shape == (64, 128)
    assert not (icon.image[:, :64] >= 0.5).any()
    assert np.array_equal(icon.image[:, 64:] >= 0.5, cov >= 0.5)


@pytest.mark.parametrize(
    "extra, attrs, message",
    [
        ('<rect width="5" height="5"/>', 'width="24" height="24"', "only alone"),
        ("", 'width="24" height="24" transform="rotate(10)"', "transformed"),
    ],
    ids=["next to vector shapes", "transformed"],
)
def test_wrapped_bitmaps_that_cannot_be_placed_are_refused(extra, attrs, message):
    png = png_bytes(((1 - _ring_coverage()) * 255).astype(np.uint8))
    with pytest.raises(InputError, match=message):
        read_icon(_wrapped(png, attrs, extra=extra))


def test_an_image_that_is_not_an_embedded_png_or_jpeg_is_refused():
    svg = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><image href="icon.png" width="24" height="24"/></svg>'
    with pytest.raises(InputError, match="not supported|external"):
        read_icon(svg)
    bad = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><image href="data:image/png;base64,AAAA" width="24" height="24"/></svg>'
    with pytest.raises(InputError, match="not a readable image"):
        read_icon(bad)


def test_black_strokes_around_large_grey_fills_are_not_stretched():
    """Two tones: a big dark grey face (60 % ink) inside black strokes; the grey is not
    mistaken for the ink's core, so a light grey (35 %) elsewhere stays paper."""
    cov = np.zeros((64, 64), np.float32)
    cov[4:60, 4:60] = 0.6
    cov[8:56, 8:56][::6] = 1.0  # black stripes, a tenth of the dark pixels
    cov[60:63, 4:60] = 0.35
    icon = read_icon(png_bytes(((1 - cov) * 255).round().astype(np.uint8)))
    assert np.allclose(icon.image, cov, atol=1.5 / 255)


# --- Compressed SVG (.svgz) and the other bitmap formats icon libraries ship -------------

def test_svgz_reads_as_the_svg_it_compresses(tmp_path):
    import gzip

    svg = svg_string('<circle cx="20" cy="20" r="12" fill="none" stroke="#000" stroke-width="2"/>', view_box="0 0 40 40")
    plain = read_icon(svg)
    path = tmp_path / "icon.svgz"
    path.write_bytes(gzip.compress(svg))
    packed = read_icon(path)
    assert packed.kind == "svg" and packed.view_box == plain.view_box
    assert packed.svg_bytes == plain.svg_bytes and packed.stroke_width_user == plain.stroke_width_user


def test_svgz_bombs_truncated_and_foreign_content_are_refused(tmp_path):
    import gzip

    from semlayer.config import RasterConfig

    svg = svg_string('<rect width="10" height="10"/>')
    bomb = gzip.compress(svg[:-6] + b"<desc>" + b" " * 2_000_000 + b"</desc></svg>")
    assert len(bomb) < 10_000
    small = RasterConfig(max_input_bytes=1_000_000)
    with pytest.raises(InputError, match="expands to over 1,000,000 bytes"):
        read_icon(bomb, config=small)
    with pytest.raises(InputError, match="truncated"):
        read_icon(gzip.compress(svg)[:-12])
    with pytest.raises(InputError, match="not a valid gzip"):
        read_icon(b"\x1f\x8b" + b"\x00" * 40)
    with pytest.raises(InputError, match="not an SVG"):
        read_icon(gzip.compress(png_bytes(np.zeros((16, 16), np.uint8))))
    with pytest.raises(InputError, match="compressed file is empty"):
        read_icon(gzip.compress(b"   "))


@pytest.mark.parametrize("fmt,options", [("GIF", {}), ("BMP", {}), ("TIFF", {}), ("WEBP", {"lossless": True})])
def test_gif_bmp_tiff_and_webp_read_like_the_png(fmt, options):
    yy, xx = np.mgrid[0:64, 0:64]
    ring = np.abs(np.hypot(yy - 32, xx - 32) - 20) < 3
    grey = np.where(ring, 0, 255).astype(np.uint8)
    want = read_icon(png_bytes(grey)).image
    buf = io.BytesIO()
    Image.fromarray(grey).save(buf, format=fmt, **options)
    got = read_icon(buf.getvalue())
    assert got.kind == "raster" and got.view_box == (0.0, 0.0, 64.0, 64.0)
    np.testing.assert_array_equal(got.image, want)


def test_a_windows_icon_reads_its_largest_image(tmp_path):
    yy, xx = np.mgrid[0:64, 0:64]
    ring = np.abs(np.hypot(yy - 32, xx - 32) - 20) < 3
    grey = np.where(ring, 0, 255).astype(np.uint8)
    want = read_icon(png_bytes(grey)).image
    buf = io.BytesIO()
    Image.fromarray(grey).save(buf, format="ICO", sizes=[(16, 16), (32, 32), (64, 64)])
    got = read_icon(buf.getvalue())
    assert got.kind == "raster" and got.view_box == (0.0, 0.0, 64.0, 64.0)
    np.testing.assert_array_equal(got.image, want)
    assert_broken_files_are_refused(tmp_path, b"\x00\x00\x01\x00" + b"\xff" * 40, "ico")


def assert_broken_files_are_refused(tmp_path, broken: bytes, suffix: str):
    """A file of the format's magic and garbage, and garbage named like the format: one-line
    errors that name the problem."""
    with pytest.raises(InputError, match="not a readable image") as info:
        read_icon(broken)
    assert "\n" not in str(info.value) and " at 0x" not in str(info.value)  # no object reprs
    fake = tmp_path / f"x.{suffix}"
    fake.write_bytes(b"\x01\x02\x03\x04" * 10)
    with pytest.raises(InputError, match=f"not a valid {suffix.upper()} image"):
        read_icon(fake)


def test_a_macos_icon_reads_its_largest_image(tmp_path):
    yy, xx = np.mgrid[0:128, 0:128]
    ring = np.abs(np.hypot(yy - 64, xx - 64) - 40) < 6
    grey = np.where(ring, 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(grey).convert("RGBA").save(buf, format="ICNS")
    with Image.open(io.BytesIO(buf.getvalue())) as im:
        largest = im.size
    path = tmp_path / "ring.icns"
    path.write_bytes(buf.getvalue())
    got = read_icon(path)
    assert got.kind == "raster" and got.view_box == (0.0, 0.0, float(largest[0]), float(largest[1]))
    want = np.asarray(Image.fromarray(grey).resize(largest, Image.Resampling.NEAREST)) < 128
    ink = got.image > 0.5
    assert (ink & want).sum() / (ink | want).sum() > 0.9
    assert_broken_files_are_refused(tmp_path, b"icns\x00\x00\x00\x40" + b"\xff" * 56, "icns")


def test_bytes_no_reader_recognises_name_the_formats_read():
    with pytest.raises(InputError, match=r"not a readable image \(not PNG, JPEG, .* or ICNS data") as info:
        read_icon(b"\x89PNG\r\n\x1a\n")
    assert " at 0x" not in str(info.value)


def test_a_broken_gif_is_one_line_error():
    with pytest.raises(InputError, match="not a readable image") as info:
        read_icon(b"GIF89a" + b"\x00" * 30)
    assert "\n" not in str(info.value)


def test_only_icon_bitmap_formats_are_opened_whatever_the_bytes_claim(monkeypatch):
    """Pillow opens many formats by their content; an EPS (which it loads by running
    Ghostscript) or an ICO inside a ``data:image/png`` URI is refused, and Pillow's EPS
    reader is never reached."""
    import base64

    from PIL import EpsImagePlugin

    def never(self):
        raise AssertionError("the EPS reader was reached")

    monkeypatch.setattr(EpsImagePlugin.EpsImageFile, "_open", never)
    buf = io.BytesIO()
    Image.fromarray(((1 - _ring_coverage()) * 255).astype(np.uint8)).save(buf, format="ICO")
    eps = b"%!PS-Adobe-3.0 EPSF-3.0\n%%BoundingBox: 0 0 16 16\nnewpath 0 0 moveto 16 16 lineto stroke\n%%EOF\n"
    for payload in (buf.getvalue(), eps):
        wrapped = (
            b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16"><image width="16" height="16" href="data:image/png;base64,'
            + base64.b64encode(payload) + b'"/></svg>'
        )
        with pytest.raises(InputError, match="not a readable image"):
            read_icon(wrapped)


def test_a_wrapped_gif_reads_like_a_wrapped_png():
    import base64

    cov = _ring_coverage()
    grey = ((1 - cov) * 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(grey).save(buf, format="GIF")
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24"><image width="24" height="24" href="data:image/gif;base64,'
        + base64.b64encode(buf.getvalue()) + b'"/></svg>'
    )
    icon = read_icon(svg)
    assert icon.kind == "raster" and np.array_equal(icon.image >= 0.5, cov >= 0.5)


def test_the_bitmap_readers_warnings_become_the_icons(monkeypatch):
    import warnings

    import PIL.Image

    opened = PIL.Image.open

    def open_with_a_warning(*args, **kwargs):
        warnings.warn("Corrupt EXIF data.  Expecting to read 12 bytes but only got 0. ", UserWarning)
        return opened(*args, **kwargs)

    monkeypatch.setattr(PIL.Image, "open", open_with_a_warning)
    grey = np.full((32, 32), 255, np.uint8)
    grey[8:24, 8:24] = 0
    with warnings.catch_warnings(record=True) as escaped:
        warnings.simplefilter("always")
        icon = read_icon(png_bytes(grey))
    assert escaped == []
    assert "bitmap reader: Corrupt EXIF data. Expecting to read 12 bytes but only got 0." in icon.warnings


def test_a_big_bitmap_is_box_reduced_before_it_is_read():
    from semlayer.stages.rasterize import make_canvas, resample_bitmap

    yy, xx = np.mgrid[0:600, 0:4100]
    ring = np.abs(np.hypot((yy - 300) * 6.0, xx - 2050) - 1500) < 60
    grey = np.where(ring, 0, 255).astype(np.uint8)
    icon = read_icon(png_bytes(grey))
    assert icon.view_box == (0.0, 0.0, 4100.0, 600.0)  # user units stay the input's pixels
    assert icon.image.shape == (200, 1367)  # reduced by 3: at most 2,048 px long
    canvas = make_canvas(icon.view_box, 512)
    full = resample_bitmap(ring.astype(np.float32), canvas)
    got = resample_bitmap(icon.image, canvas)
    assert np.abs(got - full).mean() < 0.01 and ((got >= 0.5) != (full >= 0.5)).mean() < 0.01


def _lit_from_one_side(cov: np.ndarray, darkest: float, ink: float = 0.2) -> np.ndarray:
    """A scan's brightness: the light falls from 1 at the top left to ``darkest`` at the
    bottom right, and the ink reflects ``ink`` of it."""
    h, w = cov.shape
    yy, xx = np.mgrid[0:h, 0:w]
    lamp = 1.0 - (1.0 - darkest) * (xx / (w - 1)) * (yy / (h - 1))
    return lamp * ((1.0 - cov) + ink * cov)


def test_uneven_paper_is_evened_out_with_a_warning():
    yy, xx = np.mgrid[0:128, 0:128]
    r = np.hypot(yy - 64, xx - 64)
    cov = ((r > 30) & (r < 40)).astype(np.float64)
    lum = _lit_from_one_side(cov, 0.5)
    icon = read_icon(png_bytes((lum * 255).round().astype(np.uint8)))
    assert any("uneven paper" in w for w in icon.warnings)
    assert icon.image[120, 120] < 0.05  # the dark corner is paper
    assert icon.image[64, 100] > 0.9 and icon.image[100, 64] > 0.9  # the ring is ink all round
    assert np.array_equal(icon.image >= 0.5, cov >= 0.5)
    # Read as it was before: the dark corner's paper is half way to ink.
    from semlayer.io.read import even_paper

    assert even_paper(1.0 - lum)[1] == pytest.approx(0.5, abs=0.05)


def test_evenly_lit_paper_and_large_solid_ink_are_not_evened():
    from semlayer.io.read import even_paper

    cov = np.zeros((200, 200))
    cov[20:180, 20:150] = 1.0  # a solid glyph over half the image
    cov[60:140, 60:110] = 0.0  # with a white window
    out, spread = even_paper(cov)
    assert spread is None and out is cov
    # Light grey fills are not paper in shadow either.
    cov[60:140, 60:110] = 0.25
    assert even_paper(cov)[1] is None
