"""Read an icon file (SVG or gzip-compressed SVGZ; PNG, JPEG, GIF, BMP, WebP, TIFF, ICO or ICNS) into a
:class:`~semlayer.types.SourceIcon`."""

from __future__ import annotations

import io
import math
import re
import warnings as warnings_module
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from semlayer.config import RasterConfig
from semlayer.errors import InputError
from semlayer.io.smil import SETTLED
from semlayer.io.svg_safe import local_name, parse_svg, to_bytes
from semlayer.types import SourceIcon

_PNG = b"\x89PNG\r\n\x1a\n"
_JPEG = b"\xff\xd8\xff"
_GZIP = b"\x1f\x8b"
BITMAP_FORMATS = ("PNG", "JPEG", "GIF", "BMP", "WEBP", "TIFF")
"""The bitmap formats read inside an SVG (Pillow's names); anything else is refused, whatever
it claims."""
FILE_FORMATS = BITMAP_FORMATS + ("ICO", "ICNS")
"""The bitmap formats read as files: those, Windows icons (``.ico``) and macOS icons
(``.icns``), of each of which the largest image is read."""
_BITMAPS = {
    # the other bitmap formats icon libraries ship, by their first bytes (Pillow reads them)
    "gif": (b"GIF87a", b"GIF89a"),
    "bmp": (b"BM",),
    "tiff": (b"II*\x00", b"MM\x00*"),
    "ico": (b"\x00\x00\x01\x00",),
    "icns": (b"icns",),
}
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def read_bytes(source: str | Path | bytes, *, max_bytes: int) -> tuple[bytes, str]:
    """The file's bytes and a name for messages; ``"-"`` reads standard input."""
    if isinstance(source, (bytes, bytearray)):
        data, name = bytes(source), "<bytes>"
    elif str(source) == "-":
        import sys

        data, name = sys.stdin.buffer.read(max_bytes + 1), "<stdin>"
    else:
        path = Path(source)
        if not path.exists():
            raise InputError(f"{path}: no such file")
        if not path.is_file():
            raise InputError(f"{path}: not a regular file")
        size = path.stat().st_size
        if size > max_bytes:
            raise InputError(f"{path}: file is {size:,} bytes; at most {max_bytes:,} are read")
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise InputError(f"{path}: cannot read ({exc.strerror})") from None
        name = str(path)
    if len(data) > max_bytes:
        raise InputError(f"{name}: input is over {max_bytes:,} bytes")
    if not data.strip():
        raise InputError(f"{name}: file is empty")
    return data, name


def sniff(data: bytes, name: str) -> str:
    """``"svg"``, ``"png"``, ``"jpeg"``, ``"gif"``, ``"bmp"``, ``"tiff"``, ``"webp"``,
    ``"ico"`` or ``"icns"`` from the content (the name is only a hint)."""
    if data.startswith(_PNG):
        return "png"
    if data.startswith(_JPEG):
        return "jpeg"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "webp"
    for kind, magics in _BITMAPS.items():
        if data.startswith(magics):
            return kind
    head = data[:4096].lstrip(b"\xef\xbb\xbf").lstrip()
    if head.startswith(b"<") or name.lower().endswith((".svg", ".xml")):
        return "svg"
    suffix = name.lower().rsplit(".", 1)[-1] if "." in name else ""
    if suffix in ("png", "jpg", "jpeg", "gif", "bmp", "webp", "tif", "tiff", "ico", "icns"):
        raise InputError(f"{name}: not a valid {suffix.upper()} image (unrecognised content)")
    raise InputError(f"{name}: unrecognised file format (expected SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO or ICNS)")


def gunzip(data: bytes, name: str, *, max_bytes: int) -> bytes:
    """The content of a gzip file (an ``.svgz``), refused when it expands to more than
    ``max_bytes`` (a decompression bomb) or is not a whole gzip stream."""
    import zlib

    inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
    try:
        out = inflater.decompress(data, max_bytes + 1)
    except zlib.error as exc:
        raise InputError(f"{name}: not a valid gzip file ({exc})") from None
    if len(out) > max_bytes or inflater.unconsumed_tail:
        raise InputError(f"{name}: compressed file expands to over {max_bytes:,} bytes")
    if not inflater.eof:
        raise InputError(f"{name}: gzip file is truncated")
    if not out.strip():
        raise InputError(f"{name}: compressed file is empty")
    return out


def read_icon(source: str | Path | bytes, *, config: RasterConfig | None = None) -> SourceIcon:
    """Read an SVG or bitmap icon. Raises :class:`InputError` on any unusable input."""
    config = config or RasterConfig()
    data, name = read_bytes(source, max_bytes=config.max_input_bytes)
    if data.startswith(_GZIP):
        data = gunzip(data, name, max_bytes=config.max_input_bytes)
        head = data[:4096].lstrip(b"\xef\xbb\xbf").lstrip()
        if not head.startswith(b"<"):
            raise InputError(f"{name}: compressed file is not an SVG")
    kind = sniff(data, name)
    try:
        if kind == "svg":
            return _read_svg(data, config)
        return _read_bitmap(data, config, formats=FILE_FORMATS)
    except InputError as exc:
        if name != "<bytes>" and not str(exc).startswith(name):
            raise InputError(f"{name}: {exc}") from None
        raise


def _length(value: str | None) -> float | None:
    if not value:
        return None
    value = value.strip()
    if value.endswith("%"):
        return None
    m = _NUMBER.match(value)
    if not m:
        return None
    number = float(m.group(0))
    unit = value[m.end():].strip()
    factor = {"": 1, "px": 1, "pt": 4 / 3, "pc": 16, "mm": 96 / 25.4, "cm": 96 / 2.54, "in": 96}.get(unit)
    return number * factor if factor else None


def _draws_anything(svg: bytes, view_box: tuple[float, float, float, float], size: int = 512) -> bool:
    """Whether the document puts ink on the canvas as the rasterizer sees it (coverage of at
    least 0.5 at ``size`` px): a spinner whose dots all fade to 20 % opacity draws nothing."""
    from semlayer.stages.rasterize import make_canvas, render_svg

    return bool((render_svg(svg, make_canvas(view_box, size)) >= 0.5).any())


FRAMES = 24
"""Frames of the animations' first cycle tried when they never rest on a drawing."""


def _busiest_frame(
    data: bytes, view_box: tuple[float, float, float, float], size: int
) -> tuple[ET.Element, list[str]] | None:
    """The document as its animations draw it at the time of their first cycle (of
    :data:`FRAMES` evenly spaced) with the most ink; ``None`` when no frame draws any."""
    import defusedxml.ElementTree as DET

    from semlayer.io.smil import timeline_end
    from semlayer.stages.rasterize import make_canvas, render_svg

    end = timeline_end(DET.fromstring(data, forbid_dtd=False, forbid_entities=True, forbid_external=True))
    if end <= 0:
        return None
    best, most = None, 0
    canvas = make_canvas(view_box, 128)
    for k in range(1, FRAMES + 1):
        at = round(end * k / FRAMES, 3)
        root, warnings = parse_svg(data, images=True, animations=at)
        ink = int(np.count_nonzero(render_svg(to_bytes(root), canvas) >= 0.5))
        if ink > most:
            best, most = (root, warnings), ink
    if best is None or not _draws_anything(to_bytes(best[0]), view_box, size):
        return None
    return best


def _read_svg(data: bytes, config: RasterConfig | None = None) -> SourceIcon:
    root, warnings = parse_svg(data, images=True)
    view_box = None
    if "viewBox" in root.attrib:
        nums = [float(v) for v in _NUMBER.findall(root.attrib["viewBox"])]
        if len(nums) != 4 or nums[2] <= 0 or nums[3] <= 0:
            raise InputError(f"invalid viewBox {root.attrib['viewBox']!r}")
        view_box = (nums[0], nums[1], nums[2], nums[3])
    else:
        w, h = _length(root.attrib.get("width")), _length(root.attrib.get("height"))
        if w and h and w > 0 and h > 0:
            view_box = (0.0, 0.0, w, h)
            warnings.append("SVG has no viewBox; using its width and height")
    if view_box is None:
        raise InputError("SVG has neither a viewBox nor a width and height")
    size = (config or RasterConfig()).size
    if SETTLED in warnings and not _draws_anything(to_bytes(root), view_box, size):
        # An exit animation draws the icon away: its end is empty, the document is not.
        root, warnings = parse_svg(data, images=True, animations=False)
        if not _draws_anything(to_bytes(root), view_box, size):
            # Neither is anything (a spinner: a dot that grows and fades, for ever): the
            # frame of the first cycle with the most ink.
            root, warnings = _busiest_frame(data, view_box, size) or (root, warnings)
    images = [el for el in root.iter() if local_name(el.tag) == "image"]
    if images:
        return _read_embedded_bitmap(root, images, view_box, warnings, config or RasterConfig())
    stroke = _common_stroke_width(root)
    return SourceIcon(
        kind="svg",
        view_box=view_box,
        svg_bytes=to_bytes(root),
        stroke_width_user=stroke,
        warnings=tuple(warnings),
    )


def _light(color: str) -> bool:
    """A paint light enough to be a face of line art, not ink (``#fff``, ``white`` ...)."""
    from svgelements import Color

    try:
        c = Color(color.strip())
    except (ValueError, TypeError):
        return False
    if getattr(c, "value", None) is None or c.alpha < 255:
        return False
    return 0.2126 * c.red + 0.7152 * c.green + 0.0722 * c.blue >= 0.5 * 255


_DRAWN = {"path", "rect", "circle", "ellipse", "line", "polyline", "polygon", "use"}


def _read_embedded_bitmap(root, images, view_box, warnings, config: RasterConfig) -> SourceIcon:
    """An SVG that only wraps a bitmap (one ``<image>`` with a PNG, JPEG, GIF, BMP, WebP or
    TIFF ``data:`` URI):
    the bitmap, read as a bitmap input and placed in the SVG's viewBox (its ``x``, ``y``,
    ``width``, ``height`` and ``preserveAspectRatio``), so that the output keeps the SVG's
    user units. Bitmaps next to vector shapes, several bitmaps and transformed ones are
    refused."""
    import base64
    import binascii

    from PIL import Image

    from semlayer.io.svg_safe import embedded_image_href

    if len(images) > 1 or any(local_name(el.tag) in _DRAWN for el in root.iter()):
        raise InputError(
            "unsafe or unsupported SVG: embedded bitmaps are supported only alone (one <image>, no vector shapes)"
        )
    image = images[0]
    parents = {child: parent for parent in root.iter() for child in parent}
    node = image
    while node is not None:
        if node.get("transform") or (node is not root and local_name(node.tag) == "svg"):
            raise InputError("unsafe or unsupported SVG: a transformed or nested embedded bitmap")
        node = parents.get(node)
    href = embedded_image_href(image)
    try:
        payload = base64.b64decode(href.split(",", 1)[1], validate=False)
    except (binascii.Error, ValueError):
        raise InputError("embedded bitmap: invalid base64 data") from None
    icon = _read_bitmap(payload, config)
    cov = icon.image
    ih, iw = cov.shape
    vx, vy, vw, vh = view_box
    x, y = (_length(image.get(k)) or 0.0 for k in ("x", "y"))
    w = _length(image.get("width")) or float(iw)
    h = _length(image.get("height")) or float(ih)
    aspect = (image.get("preserveAspectRatio") or "xMidYMid meet").split()
    if aspect[0] != "none":  # meet (slice is read as meet): the bitmap fits the box, aligned
        k = min(w / iw, h / ih)
        dw, dh = w - k * iw, h - k * ih
        ax, ay = aspect[0][1:4].lower(), aspect[0][5:8].lower()
        x += {"min": 0.0, "mid": dw / 2, "max": dw}.get(ax, dw / 2)
        y += {"min": 0.0, "mid": dh / 2, "max": dh}.get(ay, dh / 2)
        w, h = k * iw, k * ih
    if w <= 0 or h <= 0:
        raise InputError("embedded bitmap has no area")
    # A coverage bitmap of the whole viewBox at the bitmap's own density (capped).
    density = min(iw / w, ih / h)
    density = min(density, math.sqrt(config.max_input_pixels / (vw * vh)))
    cw, ch = max(8, int(round(vw * density))), max(8, int(round(vh * density)))
    sx, sy = cw / vw, ch / vh
    left, top = (x - vx) * sx, (y - vy) * sy
    pw, ph = max(1, int(round(w * sx))), max(1, int(round(h * sy)))
    placed = Image.fromarray(cov).resize((pw, ph), Image.BILINEAR)
    canvas = Image.new("F", (cw, ch), 0.0)
    canvas.paste(placed, (int(round(left)), int(round(top))))
    coverage = np.asarray(canvas, dtype=np.float32)
    if not coverage.any():
        raise InputError("embedded bitmap lies outside the viewBox")
    return SourceIcon(
        kind="raster",
        view_box=view_box,
        image=np.clip(coverage, 0.0, 1.0),
        warnings=tuple(warnings) + icon.warnings + ("the SVG wraps a bitmap; it is read as a bitmap",),
    )


def _common_stroke_width(root) -> float | None:
    """The stroke width shared by every stroked element, when the SVG is pure line art
    (strokes, no shapes filled with ink: light faces are fine; no transforms); else ``None``."""
    widths: set[float] = set()
    shapes = {"path", "rect", "circle", "ellipse", "line", "polyline", "polygon"}

    def walk(elem, inherited: dict[str, str]) -> bool:
        style = dict(inherited)
        for key in ("fill", "stroke", "stroke-width"):
            if key in elem.attrib:
                style[key] = elem.attrib[key]
        if "style" in elem.attrib:
            for decl in elem.attrib["style"].split(";"):
                if ":" in decl:
                    k, v = decl.split(":", 1)
                    if k.strip() in ("fill", "stroke", "stroke-width"):
                        style[k.strip()] = v.strip()
        if "transform" in elem.attrib or (local_name(elem.tag) == "svg" and elem is not root):
            return False  # scaled (a transform, a nested viewport): the width is not as written
        if "paint-order" in elem.attrib or "paint-order" in elem.attrib.get("style", ""):
            return False  # a stroke under its fill shows half its width
        if local_name(elem.tag) in shapes:
            stroked = style.get("stroke", "none") not in ("none", "transparent")
            fill = style.get("fill", "black")
            filled = fill not in ("none", "transparent") and not _light(fill)
            if filled or not stroked:
                return False
            width = _length(style.get("stroke-width", "1"))
            if width is None:
                return False
            widths.add(round(width, 6))
        return all(walk(child, style) for child in elem if isinstance(child.tag, str))

    if walk(root, {}) and len(widths) == 1:
        return widths.pop()
    return None


UNIFORM_RANGE = 0.2
"""Images whose ink coverage varies by less than this are uniform: nothing to decompose."""
DARK_BORDER_SHARE = 0.9
"""An opaque image is light ink on a dark background (inverted) when at least this share of
its border is dark (and most of it is)."""
LEVELS_BELOW = 0.9
"""Ink darker than the background by less than this (coloured or grey ink, a tinted
background) is stretched so that the ink's core reads as full ink."""


def bitmap_coverage(rgba: np.ndarray, background: str = "auto") -> tuple[np.ndarray, list[str]]:
    """Ink coverage in [0, 1] ``(H, W)`` of an RGBA image (floats in [0, 1]), and warnings.

    - Colours are composited over white; the coverage is one minus the luminance.
    - Light ink on a transparent background (white icons for dark themes) composites to
      nothing over white: its alpha is the coverage then.
    - A dark background (an opaque image dark along at least :data:`DARK_BORDER_SHARE` of
      its border, and mostly dark) is inverted (light ink on dark), with a warning.
    - Levels: the background (the border's median; where ink runs along most of the
      border, the median of the light pixels) reads as 0 and the ink's core (the
      90th percentile of the pixels past halfway to the darkest: black strokes around
      large dark grey fills still read as black) as 1, when they are less than
      :data:`LEVELS_BELOW` apart: blue ink, grey ink, scans on tinted paper.

    ``background``: ``"auto"`` as above, ``"light"`` never inverts, ``"dark"`` always does
    (light ink on dark; light ink on a transparent background is read by its opacity either
    way) (:attr:`semlayer.config.RasterConfig.background`).

    Raises :class:`~semlayer.errors.InputError` when no ink stands out of the background.
    """
    lum = rgba[..., 0] * 0.2126 + rgba[..., 1] * 0.7152 + rgba[..., 2] * 0.0722
    alpha = rgba[..., 3]
    coverage = 1.0 - (lum * alpha + (1.0 - alpha))  # composited over white
    warnings: list[str] = []
    if background not in ("auto", "light", "dark"):
        raise ValueError(f"background must be 'auto', 'light' or 'dark', got {background!r}")
    from_alpha = False
    if float(coverage.max() - coverage.min()) < UNIFORM_RANGE and float(alpha.max() - alpha.min()) >= UNIFORM_RANGE:
        coverage = alpha.copy()
        from_alpha = True
        warnings.append("light ink on a transparent background; its opacity is read as the ink")
    if float(coverage.max() - coverage.min()) < UNIFORM_RANGE:
        raise InputError("image is uniform (no ink to decompose)")
    border = np.concatenate([coverage[0], coverage[-1], coverage[:, 0], coverage[:, -1]])
    # A dark background is dark all round; a glyph drawn up to the frame (Bootstrap's
    # filled square, its rounded corners light) is not, and neither is ink on a
    # transparent background, whose transparent pixels are the paper.
    transparent = float(alpha.min()) < 0.5
    dark_all_round = float(np.count_nonzero(border > 0.5)) >= DARK_BORDER_SHARE * border.size
    if background == "dark" and not from_alpha:
        coverage = 1.0 - coverage
        border = 1.0 - border
    elif background == "auto" and dark_all_round and not transparent and float(coverage.mean()) > 0.6:
        coverage = 1.0 - coverage
        border = 1.0 - border
        warnings.append(
            "image has a dark background; treated as light ink on dark, inverted (--background light keeps it)"
        )
    coverage, spread = even_paper(coverage)
    if spread is not None:
        border = np.concatenate([coverage[0], coverage[-1], coverage[:, 0], coverage[:, -1]])
        warnings.append(
            f"uneven paper (its brightness varies by {100 * spread:.0f} % across the image) evened out"
        )
    back = float(np.median(border))
    if back > 0.5:
        # Ink along most of the frame, but no dark background (an outline drawn edge to
        # edge: Bootstrap's square, octicons' 16 px tables): the paper is what lies inside.
        light = coverage[coverage < 0.5]
        if light.size:
            back = float(np.median(light))
    ink = ink_level(coverage, back)
    if ink - back < UNIFORM_RANGE:
        raise InputError("image is uniform (no ink to decompose)")
    if ink - back < LEVELS_BELOW:
        coverage = np.clip((coverage - back) / (ink - back), 0.0, 1.0)
    return coverage.astype(np.float32), warnings


PAPER_BLOCKS = 24
"""The paper's brightness is sampled in this many blocks along the image's long side."""
PAPER_ABOVE = 0.05
"""Blocks whose paper level lies more than this above the fitted surface (in coverage)
hold no paper: the inside of a thick stroke, a grey fill."""
PAPER_MISFIT = 0.03
"""The most the paper blocks kept may lie off the fitted surface (root mean square, in
coverage): more, and what varies is no lighting but the drawing (a grey face's step)."""
PAPER_UNEVEN = 0.08
"""Paper whose fitted brightness varies by less than this across the image is left as it
is (every clean rendering and most scans: their output does not change)."""
PAPER_DARKEST = 0.7
"""Paper darker than this much coverage (30 % bright) anywhere is not evened out (it would
stretch the noise there into ink): the image is read as it is."""


def even_paper(coverage: np.ndarray) -> tuple[np.ndarray, float | None]:
    """``coverage`` with uneven paper (a scan or a photo lit from one side) evened out, and
    how much the paper varied (``None`` when it was left as it is).

    The paper's level is the 5th percentile of the coverage in each of about
    :data:`PAPER_BLOCKS` x :data:`PAPER_BLOCKS` blocks; a quadratic surface is fitted to
    those levels, again and again without the blocks that lie more than
    :data:`PAPER_ABOVE` above it (blocks with no paper in them), so that it follows the
    paper's lower envelope. Light falls on ink and paper alike, so the brightness is divided
    by the paper's: ``1 - c`` becomes ``(1 - c) / (1 - paper)``. A surface that misses the
    blocks it kept by more than :data:`PAPER_MISFIT` is no lighting (a large grey face).

    >>> import numpy as np
    >>> yy, xx = np.mgrid[0:64, 0:64] / 63.0
    >>> cov = 0.4 * xx * yy                      # paper 100 % to 60 % bright
    >>> cov[20:44, 30:34] = 1.0                  # a black stroke
    >>> flat, spread = even_paper(cov)
    >>> bool(0.35 < spread < 0.45), bool(flat[60, 60] < 0.05), bool(flat[30, 31] > 0.99)
    (True, True, True)
    """
    h, w = coverage.shape
    size = max(2, -(-max(h, w) // PAPER_BLOCKS))
    ny, nx = h // size, w // size  # whole blocks; the fit reaches the last rows and columns
    if ny * nx < 12:
        return coverage, None
    blocks = coverage[: ny * size, : nx * size].reshape(ny, size, nx, size).transpose(0, 2, 1, 3)
    blocks = blocks.reshape(ny, nx, size * size)
    k = int(0.05 * size * size)
    levels = np.partition(blocks, k, axis=-1)[..., k].astype(np.float64)
    cy, cx = np.mgrid[0:ny, 0:nx].reshape(2, -1)
    values = levels[cy, cx]

    def basis(y, x):
        y, x = np.broadcast_arrays(y, x)
        y = 2.0 * y - 1.0
        x = 2.0 * x - 1.0
        return np.stack([np.ones_like(x), x, y, x * x, x * y, y * y], axis=-1)

    design = basis((cy + 0.5) * size / h, (cx + 0.5) * size / w)
    keep = np.ones(values.size, dtype=bool)
    for _ in range(8):
        if np.count_nonzero(keep) < 12:
            return coverage, None
        coef, *_ = np.linalg.lstsq(design[keep], values[keep], rcond=None)
        fitted = design @ coef
        new_keep = values <= fitted + PAPER_ABOVE
        if np.array_equal(new_keep, keep):
            break
        keep = new_keep
    # Light varies smoothly: where the surface does not follow the paper it kept (a large
    # grey face inside black strokes, whose edge is a step), it is no lighting.
    misfit = values[keep] - fitted[keep]
    if float(np.sqrt(np.mean(misfit * misfit))) > PAPER_MISFIT:
        return coverage, None
    # Nor is a surface that must dip below white paper to pass through the blocks it kept
    # (some inside a half-opaque disc, some round it: a duotone icon's, fitted to 0.03).
    if float(fitted.min()) < -PAPER_ABOVE:
        return coverage, None
    def surface(y, x):  # the fitted quadratic at rows y and columns x (in [0, 1])
        y, x = 2.0 * y - 1.0, 2.0 * x - 1.0
        c0, c1, c2, c3, c4, c5 = coef
        rows = c0 + c2 * y + c5 * y * y
        return np.clip(rows[:, None] + (c1 * x + c3 * x * x)[None, :] + c4 * y[:, None] * x[None, :], 0.0, 1.0)

    coarse = surface(np.linspace(0.0, 1.0, 33), np.linspace(0.0, 1.0, 33))
    spread = float(coarse.max() - coarse.min())
    if spread < PAPER_UNEVEN or float(coarse.max()) > PAPER_DARKEST:
        return coverage, None
    # Nor is a surface darker anywhere than all the paper it kept: fitted to the paper
    # round a large grey face only (a duotone icon's half-opaque disc), it bulges into
    # the face, where it has no paper to follow.
    if float(coarse.max()) > float(values[keep].max()) + PAPER_ABOVE:
        return coverage, None
    paper = surface((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w)
    bright = (1.0 - coverage) / (1.0 - paper)
    return np.clip(1.0 - bright, 0.0, 1.0).astype(np.float32), spread


def ink_level(coverage: np.ndarray, back: float = 0.0) -> float:
    """The coverage of the ink's core: the 90th percentile of the pixels past halfway from
    ``back`` to the darkest (black strokes around large dark grey fills still read as
    black)."""
    top = float(np.percentile(coverage, 99.9))
    core = coverage[coverage > 0.5 * (back + top)]
    return float(np.percentile(core, 90)) if core.size else top


REDUCE_ABOVE = 4
"""Bitmaps longer than this many canvas sizes (2,048 px) are box-reduced by a whole factor
to no less than half that before they are read as coverage (which the rasterizer
box-averages to the canvas anyway): a 5,000 px PNG took 850 MB and 3.6 s, its float
copies at full size."""


def _rgba_at_most(im, longest: int) -> np.ndarray:
    """The image as float RGBA in [0, 1], box-reduced by the smallest whole factor that
    brings its long side to at most ``longest`` (averaged with premultiplied alpha, so
    that transparent pixels lend no colour to the ink beside them)."""
    rgba = im.convert("RGBA")
    factor = -(-max(rgba.size) // longest)
    if factor > 1:
        rgba = rgba.convert("RGBa").reduce(factor).convert("RGBA")
    out = np.asarray(rgba, dtype=np.float32)
    out /= 255.0
    return out


def _format_names(formats: tuple[str, ...]) -> str:
    names = list(formats)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


def _read_bitmap(data: bytes, config: RasterConfig, *, formats: tuple[str, ...] = BITMAP_FORMATS) -> SourceIcon:
    from PIL import Image, UnidentifiedImageError

    Image.MAX_IMAGE_PIXELS = config.max_input_pixels
    caught: list[warnings_module.WarningMessage] = []
    try:
        # Only the formats icons come in: Pillow would otherwise open whatever the bytes
        # are (an EPS in a "data:image/png" URI runs Ghostscript to load). Its warnings
        # (corrupt EXIF data, ...) become the icon's, not lines on stderr.
        with warnings_module.catch_warnings(record=True) as caught, Image.open(io.BytesIO(data), formats=formats) as im:
            warnings_module.simplefilter("always")
            w, h = im.size
            if w * h > config.max_input_pixels:
                raise InputError(
                    f"image is {w}x{h} pixels; at most {config.max_input_pixels:,} pixels are supported"
                )
            if w < 8 or h < 8:
                raise InputError(f"image is {w}x{h} pixels; at least 8x8 is needed")
            im.load()
            rgba = _rgba_at_most(im, REDUCE_ABOVE * config.size)
    except InputError:
        raise
    except Image.DecompressionBombError:
        raise InputError(f"image is too large (over {config.max_input_pixels:,} pixels)") from None
    except UnidentifiedImageError:
        raise InputError(f"not a readable image (not {_format_names(formats)} data, or cut short before its header ends)") from None
    except (OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"not a readable image ({exc})") from None
    coverage, warnings = bitmap_coverage(rgba, config.background)
    for message in dict.fromkeys(" ".join(str(c.message).split()) for c in caught):
        warnings.append(f"bitmap reader: {message}"[:200])
    return SourceIcon(
        kind="raster",
        view_box=(0.0, 0.0, float(w), float(h)),
        image=coverage.astype(np.float32),
        warnings=tuple(warnings),
    )
