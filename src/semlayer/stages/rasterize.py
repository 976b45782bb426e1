"""Step 1: rasterize the input to a binary silhouette, 512 px on the long side."""

from __future__ import annotations

import math

import numpy as np

from semlayer.config import RasterConfig
from semlayer.errors import InputError
from semlayer.io.read import LEVELS_BELOW, ink_level
from semlayer.types import Canvas, Drawing, SourceIcon


def make_canvas(view_box: tuple[float, float, float, float], size: int) -> Canvas:
    """The pixel grid with ``size`` pixels on the view box's long side."""
    x, y, w, h = view_box
    scale = max(w, h) / size
    width = max(1, int(math.ceil(w / scale - 1e-6)))
    height = max(1, int(math.ceil(h / scale - 1e-6)))
    return Canvas(width=width, height=height, view_box=view_box, scale=scale, offset=(x, y))


def render_svg(svg_bytes: bytes, canvas: Canvas) -> np.ndarray:
    """Ink coverage (1 - luminance over white) of an SVG on ``canvas``, float32 (H, W)."""
    import xml.etree.ElementTree as ET

    from semlayer import raster
    from semlayer.io.svg_safe import SVG_NS, XLINK_NS, expand_uses, local_name

    ET.register_namespace("", SVG_NS)  # serialize without ns0: prefixes (skia needs plain tags)
    ET.register_namespace("xlink", XLINK_NS)
    root = ET.fromstring(svg_bytes)
    # Skia draws nothing for a <use> of a <symbol> (Iconify's meteocons): uses are expanded
    # as the reader expands them (documents the reader gave back have none left).
    if any(local_name(el.tag) == "use" for el in root.iter()):
        expand_uses(root, [])
    # Skia follows only xlink:href; SVG 2's plain href (on <use>, in Iconify's tdesign set)
    # would draw nothing.
    for el in root.iter():
        if "href" in el.attrib:
            ref = el.attrib.pop("href")
            el.attrib.setdefault(f"{{{XLINK_NS}}}href", ref)
    vx, vy, vw, vh = canvas.view_box
    root.set("viewBox", f"{vx} {vy} {vw} {vh}")
    root.set("width", str(canvas.width * 1.0 * vw / (canvas.scale * canvas.width)))
    root.set("height", str(canvas.height * 1.0 * vh / (canvas.scale * canvas.height)))
    root.set("preserveAspectRatio", "xMinYMin meet")
    data = ET.tostring(root)
    skia = raster.skia_or_none()
    if skia is None or _beyond_skias_svg_dom(root, local_name):
        # No system OpenGL, or what skia's SVG DOM lacks: resvg draws it (semlayer.raster),
        # and skia, where it loads, draws what resvg cannot.
        try:
            rgb = raster.render_svg_rgb_resvg(data, canvas.width, canvas.height).astype(np.float32) / 255.0
        except InputError:
            if skia is None:
                raise
        else:
            lum = rgb[..., 0] * 0.2126 + rgb[..., 1] * 0.7152 + rgb[..., 2] * 0.0722
            return np.clip(1.0 - lum, 0.0, 1.0)
    dom = skia.SVGDOM.MakeFromStream(skia.MemoryStream(data, True))
    if dom is None:
        raise InputError("SVG could not be rendered")
    surface = skia.Surface(canvas.width, canvas.height)
    c = surface.getCanvas()
    c.clear(skia.ColorWHITE)
    dom.setContainerSize(skia.Size(vw / canvas.scale, vh / canvas.scale))
    dom.render(c)
    rgba = surface.makeImageSnapshot().toarray().astype(np.float32) / 255.0  # BGRA order
    lum = rgba[..., 2] * 0.2126 + rgba[..., 1] * 0.7152 + rgba[..., 0] * 0.0722
    return np.clip(1.0 - lum, 0.0, 1.0)


def _beyond_skias_svg_dom(root, local_name) -> bool:
    """Whether the document uses what skia's SVG DOM does not draw as SVG says (and browsers
    and resvg do): markers (an arrowhead's ``marker-end``), which it leaves out; a nested
    ``<svg>`` (what an expanded ``<symbol>`` becomes), which it does not clip to its
    viewport; ``paint-order`` (a stroke painted under its fill), which it ignores; and
    lengths in ``em``, ``ex`` or ``rem`` (a browser's 16 px font), which it misreads."""
    import re

    font_relative = re.compile(r"\d(?:em|ex|rem)\b")
    for el in root.iter():
        if not isinstance(el.tag, str):
            continue
        if el is not root and local_name(el.tag) == "svg":
            return True
        for key, value in el.attrib.items():
            name = local_name(key)
            if name.startswith("marker-") or name == "paint-order":
                return True
            if name == "style" and ("marker" in value or "paint-order" in value):
                return True
            if font_relative.search(value) and name not in ("d", "points", "viewBox"):
                return True
    return False


def svg_coverage(svg_bytes: bytes, canvas: Canvas) -> tuple[np.ndarray, float | None]:
    """The SVG's ink coverage on ``canvas`` (:func:`render_svg`), and the level its ink's core
    was stretched from (else ``None``): an icon drawn in one colour (amber, light blue, grey)
    reads as full ink, as a bitmap's does, so that its anti-aliased edges fall at the 0.5
    level as black's do (see :data:`LIGHT_PAINT`)."""
    coverage = render_svg(svg_bytes, canvas)
    if not LIGHT_PAINT <= float(coverage.max()) < LEVELS_BELOW:
        return coverage, None
    level = ink_level(coverage)
    if not LIGHT_PAINT <= level < LEVELS_BELOW:
        return coverage, None
    return np.clip(coverage / level, 0.0, 1.0), level


def resample_bitmap(image: np.ndarray, canvas: Canvas) -> np.ndarray:
    """Resize a coverage bitmap to the canvas (area-averaging down, bicubic up)."""
    from PIL import Image

    h, w = image.shape
    if (w, h) == (canvas.width, canvas.height):
        return image.astype(np.float32)
    im = Image.fromarray(image.astype(np.float32), mode="F")
    method = Image.Resampling.BOX if w > canvas.width else Image.Resampling.BICUBIC
    out = np.asarray(im.resize((canvas.width, canvas.height), method), dtype=np.float32)
    return np.clip(out, 0.0, 1.0)


def bilinear(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` at pixel coordinates ``(x, y)`` (pixel centres at
    ``i + 0.5``); zero outside the image."""
    h, w = image.shape
    fx = np.asarray(x, dtype=np.float64) - 0.5
    fy = np.asarray(y, dtype=np.float64) - 0.5
    x0 = np.floor(fx).astype(np.int64)
    y0 = np.floor(fy).astype(np.int64)
    ax = fx - x0
    ay = fy - y0
    out = np.zeros(fx.shape, dtype=np.float64)
    for dy, wy in ((0, 1 - ay), (1, ay)):
        for dx, wx in ((0, 1 - ax), (1, ax)):
            xi, yi = x0 + dx, y0 + dy
            ok = (xi >= 0) & (xi < w) & (yi >= 0) & (yi < h)
            vals = np.zeros(fx.shape)
            vals[ok] = image[yi[ok], xi[ok]]
            out += wx * wy * vals
    return out


SOLID_STROKE_SHARE = 1.0 / 64.0
"""Stroke width, as a share of the long side, of a drawing that has no strokes."""


def _solid_width(ink: np.ndarray) -> float:
    return float(max(1.0, SOLID_STROKE_SHARE * max(ink.shape)))


EDGE_RAMP = 3.0
"""Pixels behind an ink edge (the 0.5 level) within which a stroke's cross-section must reach
the paper (coverage below 0.02): the anti-aliasing ramp of a rendering at canvas size."""
UPSAMPLED_RAMP = 1.5
"""The same for a bitmap upsampled to the canvas, in the bitmap's own pixels: bicubic
interpolation spreads each edge over about two of them (a 48 px icon: 16 canvas pixels)."""


BLURRED_BELOW = 0.8
"""Where fewer of the sampled edges than this share reach the paper within ``ramp`` px
behind them, the edges are blurred: :func:`stroke_statistics` looks twice as far behind, at
most :data:`RAMP_WIDENINGS` times (a clean rendering's edges all reach it at once)."""
RAMP_WIDENINGS = 2
PAPER = 0.02
"""Coverage below which a cross-section has reached the paper (:func:`stroke_statistics`);
a noisy bitmap's is the noise on its paper (:func:`paper_level`)."""
PAPER_NOISE = 3.0
"""Standard deviations of a bitmap's paper noise above its median that still count as
paper (:func:`paper_level`; about its 99.9th percentile)."""
NOISE_AT_MOST = 0.05
"""A deviation of the paper's coverage above this is no noise but grey paint on it."""
PLATEAU = 3.0
"""Pixels of a cross-section's core within :data:`PLATEAU_LEVEL` of its peak that make the
peak the ink's shade (grey ink): the cross-section's width is its area over that shade.
Three of the source's pixels for an upsampled bitmap."""
PLATEAU_LEVEL = 0.9


UNIFORM_BAND = 0.2
"""Cross-sections within this share of the median width count as strokes of that width
(:func:`stroke_statistics`' uniformity)."""


def paper_level(coverage: np.ndarray, ink: np.ndarray, ramp: float) -> float:
    """The coverage that counts as paper in a bitmap: :data:`PAPER`, or the noise on its
    paper where that is more (a scan, a JPEG). Of the coverage farther than ``ramp + 2`` px
    from ink (along rows and columns): its median plus :data:`PAPER_NOISE` times the noise's standard deviation, read
    as the 84th percentile's height over the median (the paper's noise is clipped at 0
    below, not above). A median that is not paper (over :data:`PAPER`) or a deviation over
    :data:`NOISE_AT_MOST` (not noise: a duotone icon's 20 % grey faces) leaves
    :data:`PAPER`, as on a clean rendering.

    >>> import numpy as np
    >>> ink = np.zeros((64, 64), bool); ink[20:40, 30:36] = True
    >>> round(paper_level(ink.astype(np.float32), ink, 3.0), 2)
    0.02
    >>> noisy = np.clip(ink + np.random.default_rng(0).normal(0, 0.02, ink.shape), 0, 1)
    >>> bool(0.04 < paper_level(noisy, ink, 3.0) < 0.08)
    True
    >>> grey = ink.astype(np.float32); grey[:, :20] = 0.2    # a duotone face
    >>> round(paper_level(grey, ink, 3.0), 2)
    0.02
    """
    from scipy import ndimage

    reach = int(np.ceil(ramp)) + 2
    near = ndimage.maximum_filter(ink, size=2 * reach + 1)
    far = coverage[~near]
    if far.size < 100:
        return PAPER
    median = float(np.median(far))
    deviation = float(np.percentile(far, 84.13)) - median
    if median >= PAPER or deviation > NOISE_AT_MOST:
        return PAPER
    return max(PAPER, median + PAPER_NOISE * deviation)


def estimate_stroke_width(
    ink: np.ndarray, coverage: np.ndarray | None = None, *, samples: int = 300, ramp: float = EDGE_RAMP
) -> float:
    """Typical stroke width of a line drawing, in pixels: :func:`stroke_statistics`' width.

    >>> import numpy as np
    >>> ink = np.zeros((40, 40), bool); ink[10:30, 18:24] = True
    >>> round(estimate_stroke_width(ink, ink.astype(np.float32)), 1)
    6.0
    """
    return stroke_statistics(ink, coverage, samples=samples, ramp=ramp)[0]


def stroke_statistics(
    ink: np.ndarray,
    coverage: np.ndarray | None = None,
    *,
    samples: int = 300,
    ramp: float = EDGE_RAMP,
    plateau: float = PLATEAU,
    paper: float = PAPER,
) -> tuple[float, float]:
    """``(width, uniformity)``: the typical stroke width of a line drawing, in pixels
    (sub-pixel accurate), and the share of the cross-sections sampled along its edges that
    end within :data:`UNIFORM_BAND` of it (line art, strokes of one width: most of them;
    a solid glyph with white details: few).

    From points spread along the ink's edges (the 0.5 level of the coverage), the
    anti-aliased coverage is integrated along the edge normal across the stroke until the
    other side is reached: for an area-sampled rendering that integral is the stroke's
    width (and it stays so for a blurred one); for grey ink, whose core is a plateau at
    least ``plateau`` px wide below full ink, it is divided by the plateau's level. The paper must be reached within ``ramp`` px
    behind the edge (:data:`EDGE_RAMP`; more for an upsampled bitmap, whose edges are blurred). The median over the samples is returned; cross-sections that do not end within
    80 px (solid blobs) are left out, and junctions and caps are outvoted. A drawing with
    no cross-section that ends (a solid glyph: no strokes at all) gets
    :data:`SOLID_STROKE_SHARE` of its long side, a width at which its blobs are thin
    (all-ink) parts drawn filled, and uniformity 0.

    >>> import numpy as np
    >>> ink = np.zeros((40, 40), bool); ink[10:30, 18:24] = True
    >>> width, uniformity = stroke_statistics(ink, ink.astype(np.float32))
    >>> round(width, 1), uniformity > 0.5
    (6.0, True)
    """
    from skimage.measure import find_contours

    if not ink.any():
        return 0.0, 0.0
    cov = ink.astype(np.float32) if coverage is None else np.asarray(coverage, dtype=np.float32)
    contours = [c for c in find_contours(np.pad(cov, 1), 0.5) if len(c) >= 3]
    if not contours:
        return _solid_width(ink), 0.0
    # All contours at once (noise has tens of thousands): each point's tangent runs from
    # the point before it to the point after it on its own (closed) contour.
    lengths = np.array([len(c) for c in contours])
    rc = np.concatenate(contours)
    xy = np.stack([rc[:, 1] - 0.5, rc[:, 0] - 0.5], axis=1)  # padded index -> pixel coords
    starts = np.repeat(np.cumsum(lengths) - lengths, lengths)
    n = np.repeat(lengths, lengths)
    k = np.arange(len(xy)) - starts
    tan = xy[starts + (k + 1) % n] - xy[starts + (k - 1) % n]
    norm = np.linalg.norm(tan, axis=1)
    good = norm > 1e-9
    xy, tan = xy[good], tan[good] / norm[good, None]
    if len(xy) > samples:
        pick = np.linspace(0, len(xy) - 1, samples).astype(int)
        xy, tan = xy[pick], tan[pick]
    normal = np.stack([-tan[:, 1], tan[:, 0]], axis=1)
    # Point the normals into the ink.
    probe = bilinear(cov, xy[:, 0] + 0.75 * normal[:, 0], xy[:, 1] + 0.75 * normal[:, 1])
    normal[probe < 0.5] *= -1.0
    step = 0.25

    def sections(normal: np.ndarray, behind: float, reach: float = 80.0, step: float = step):
        ts = np.arange(-float(behind), reach + 1e-9, step)
        qx = xy[:, 0:1] + ts[None, :] * normal[:, 0:1]
        qy = xy[:, 1:2] + ts[None, :] * normal[:, 1:2]
        vals = bilinear(cov, qx, qy)
        start = int(np.searchsorted(ts, 0.0))
        low = vals < paper
        return ts, vals, start, low, low[:, :start][:, ::-1]

    behind = ramp
    ts, vals, start, low, before = sections(normal, behind)
    # Edges blurred more than ``ramp`` (a scan, a photo): most never reach the paper behind
    # them in time. Look twice as far behind, and four times; where that does not help
    # either (grey paint behind the edges, not blur), the cross-sections stay as they were.
    for widening in range(1, RAMP_WIDENINGS + 1):
        if np.count_nonzero(before.any(axis=1)) >= BLURRED_BELOW * len(before):
            break
        wider = sections(normal, ramp * 2.0**widening)
        if np.count_nonzero(wider[4].any(axis=1)) >= BLURRED_BELOW * len(before):
            ts, vals, start, low, before = wider
            behind = ramp * 2.0**widening
            break
    widths, ok = _section_widths(ts, vals, start, low, before, step, plateau)
    if not ok.any():
        return _solid_width(ink), 0.0
    # A contour's tangent is noisy (a staircase's, a small bitmap's), and a cross-section
    # off the stroke's normal by ``e`` is ``1 / cos(e)`` times longer than the stroke is
    # wide, never shorter: each is measured again turned by NORMAL_TURNS either way, and the
    # narrowest that ends counts (a clean rendering's straight edge, whose normal is right,
    # keeps its exact width). The turned sections are sampled more coarsely where strokes
    # are wide (an upsampled bitmap's), and only about as far as the first ones end.
    coarse = max(step, float(np.median(widths[ok])) / 64.0)
    reach = min(80.0, float(np.percentile(widths[ok], 90)) * 1.5 + 2.0 * behind + 4.0)
    for turn in NORMAL_TURNS:
        for sign in (1.0, -1.0):
            c, s_ = math.cos(math.radians(turn)), sign * math.sin(math.radians(turn))
            rot = np.stack([c * normal[:, 0] - s_ * normal[:, 1], s_ * normal[:, 0] + c * normal[:, 1]], axis=1)
            w2, ok2 = _section_widths(*sections(rot, behind, reach, coarse), coarse, plateau)
            widths = np.where(ok & ok2 & (w2 < widths), w2, widths)
    width = float(np.median(widths[ok]))
    uniformity = float(np.count_nonzero(np.abs(widths[ok] - width) < UNIFORM_BAND * width)) / len(ok)
    return width, uniformity


NORMAL_TURNS = (6.0, 12.0)
"""Degrees either way of a contour's normal at which :func:`stroke_statistics` measures each
cross-section again: the narrowest is nearest the stroke's true normal (within 3 degrees of
it for errors up to 15, a width at most 0.14 % too wide)."""


def _section_widths(ts, vals, start, low, before, step, plateau):
    """Each cross-section's width (its coverage integrated from the paper behind the edge to
    the paper beyond), and whether it reached both."""
    after = low[:, start + 2 :]
    ok = before.any(axis=1) & after.any(axis=1)
    li = start - 1 - before.argmax(axis=1)
    ri = start + 2 + after.argmax(axis=1)
    idx = np.arange(ts.size)[None, :]
    inside = (idx >= li[:, None]) & (idx <= ri[:, None])
    section = vals * inside
    widths = section.sum(axis=1) * step
    # Grey ink (a scan's pencil, a gradient): a cross-section whose core is a plateau at
    # least ``plateau`` px wide is as wide as its area divided by the plateau's level. A
    # narrower peak below full ink is a stroke thinner than a pixel of the source, or one
    # on the slant, whose coverage is its geometry, not its shade.
    peak = section.max(axis=1)
    in_core = section >= PLATEAU_LEVEL * peak[:, None]
    core = np.count_nonzero(in_core, axis=1) * step
    grey = (core >= plateau) & (peak < 1.0) & (peak > 0.0)
    if grey.any():  # the plateau's level: its median (a noisy plateau's peak is its noise)
        level = np.nanmedian(np.where(in_core[grey], section[grey], np.nan), axis=1)
        widths[grey] /= level
    return widths, ok


LIGHT_PAINT = 0.1
"""An SVG whose ink's core (:func:`~semlayer.io.read.ink_level`) covers at least this much
and less than :data:`~semlayer.io.read.LEVELS_BELOW` is drawn in colour or grey: its core
is stretched to full ink. Paler paint (white faces' antialiasing, ``#f8fafc``) is no ink."""
MAX_DECLARED_STROKE = 0.25
"""A stroke width the SVG declares is taken up to this share of the canvas's long side;
beyond it, the width is measured on the drawing as for a bitmap."""


CROP_MARGIN = 1.0 / 32.0
"""... with this share of the new canvas's long side left around the ink on each side
(16 px of 512, as the benchmark's cases have), within the view box."""


SNAP_UP = 1.5
SNAP_DOWN = 1.1
"""A bitmap's box round its ink that the canvas would enlarge by at most ``SNAP_UP`` or
shrink by at most ``SNAP_DOWN`` is made the canvas's size in the bitmap's own pixels
instead, its margin grown or narrowed (see :func:`content_box`)."""


def content_box(
    ink: np.ndarray, canvas: Canvas, *, pixels: bool, below: float, size: int | None = None
) -> tuple[float, float, float, float] | None:
    """The box in user units to draw again on when the ink spans at most ``below`` of the
    canvas's long side (:attr:`semlayer.config.RasterConfig.crop_below`: an icon in the
    middle of a wide margin, a screenshot with an icon in it): the ink's bounding box with
    :data:`CROP_MARGIN`, kept within the view box, in whole input pixels where ``pixels`` (a
    bitmap's user units); else ``None``. Without it, the dev cases drawn at a third of their
    canvas lost 6 points of visible mIoU as SVG and 8 as PNG; icon sets fill 80 % or more of
    their view box, and keep the whole of it."""
    rows = np.flatnonzero(ink.any(axis=1))
    cols = np.flatnonzero(ink.any(axis=0))
    if rows.size == 0:
        return None
    span = max(rows[-1] + 1 - rows[0], cols[-1] + 1 - cols[0])
    if span > below * max(canvas.width, canvas.height):
        return None
    margin = (span + 2.0) * CROP_MARGIN / (1.0 - 2.0 * CROP_MARGIN) + 1.0  # + a pixel for the ramp
    lo = canvas.to_user(np.array([[cols[0] - margin, rows[0] - margin]]))[0]
    hi = canvas.to_user(np.array([[cols[-1] + 1 + margin, rows[-1] + 1 + margin]]))[0]
    vx, vy, vw, vh = canvas.view_box
    x0, y0 = max(lo[0], vx), max(lo[1], vy)
    x1, y1 = min(hi[0], vx + vw), min(hi[1], vy + vh)
    if pixels:
        x0, y0 = math.floor(x0), math.floor(y0)
        x1, y1 = math.ceil(x1), math.ceil(y1)
        # A box near the canvas's size is made that size in input pixels, where the bitmap
        # has them and the ink fits: read pixel for pixel, not resampled (resampling 526
        # pixels to 512 cost the dev cases' PNGs up to 7 points of fidelity).
        if size is not None and size / SNAP_UP <= max(x1 - x0, y1 - y0) <= size * SNAP_DOWN:
            ink_lo = canvas.to_user(np.array([[cols[0], rows[0]]], dtype=float))[0]
            ink_hi = canvas.to_user(np.array([[cols[-1] + 1, rows[-1] + 1]], dtype=float))[0]
            box = [[x0, x1], [y0, y1]]
            frame = [(vx, vw), (vy, vh)]
            long_axis = 0 if x1 - x0 >= y1 - y0 else 1
            for axis in (0, 1):
                side = box[axis][1] - box[axis][0]
                start, length = frame[axis]
                if not (side > size or (axis == long_axis and side < size)):
                    continue
                if length < size or ink_hi[axis] - ink_lo[axis] + 2 > size:
                    continue
                centre = (ink_lo[axis] + ink_hi[axis]) / 2.0
                first = int(min(max(start, round(centre - size / 2.0)), start + length - size))
                box[axis] = [first, first + size]
            (x0, x1), (y0, y1) = box
    if x1 <= x0 or y1 <= y0:
        return None
    return (float(x0), float(y0), float(x1 - x0), float(y1 - y0))


def _draw(source: SourceIcon, canvas: Canvas) -> tuple[np.ndarray, float | None]:
    """Ink coverage of ``source`` on ``canvas`` (and an SVG's stretched paint level)."""
    if source.kind == "svg":
        return svg_coverage(source.svg_bytes or b"", canvas)
    x, y, w, h = canvas.view_box  # a bitmap's user units are its pixels
    image = source.image
    if (x, y, w, h) != (0.0, 0.0, float(image.shape[1]), float(image.shape[0])):
        image = image[int(y) : int(y + h), int(x) : int(x + w)]
    return resample_bitmap(image, canvas), None


def rasterize(source: SourceIcon, *, config: RasterConfig | None = None) -> Drawing:
    """Render ``source`` to ink coverage, threshold it and measure the stroke width.

    The canvas has ``config.size`` pixels on the view box's long side, or, for a drawing
    small within its view box, on the long side of the box around its ink
    (:func:`content_box`); either way it maps back to the input's user units."""
    config = config or RasterConfig()
    canvas = make_canvas(source.view_box, config.size)
    warnings = list(source.warnings)
    coverage, level = _draw(source, canvas)
    whole_scale = canvas.scale
    box = content_box(coverage >= 0.5, canvas, pixels=source.kind != "svg", below=config.crop_below, size=config.size)
    if box is not None:
        canvas = make_canvas(box, config.size)
        coverage, level = _draw(source, canvas)
    if level is not None:
        warnings.append(f"coloured or light paint ({100 * level:.0f} % dark at its core) read as full ink")
    ink = coverage >= 0.5
    if not ink.any():
        if source.kind == "svg" and float(coverage.max()) >= 0.02:
            raise InputError(
                f"SVG draws only pale paint (at most {100 * float(coverage.max()):.0f} % dark; "
                f"ink must be at least {100 * LIGHT_PAINT:.0f} %)"
            )
        what = "SVG draws nothing" if source.kind == "svg" else "image has no dark ink"
        raise InputError(f"{what} (no ink after rasterizing at {canvas.width}x{canvas.height})")
    if ink.all():
        raise InputError(f"ink covers the whole {canvas.width}x{canvas.height} canvas (nothing to decompose)")
    uniformity = None
    if config.stroke_width is not None:  # given in pixels of the whole view box's canvas
        width = float(config.stroke_width) * whole_scale / canvas.scale
    elif source.stroke_width_user is not None and (
        source.stroke_width_user / canvas.scale <= MAX_DECLARED_STROKE * max(canvas.width, canvas.height)
    ):
        width = source.stroke_width_user / canvas.scale
    else:  # none declared, or one no drawing has (a stroke-width of 1e9): measured
        ramp, plateau, paper = EDGE_RAMP, PLATEAU, PAPER
        if source.kind != "svg" and source.image is not None:  # upsampled: blurred edges
            upsampled = 1.0 / canvas.scale  # canvas pixels per input pixel
            ramp = max(EDGE_RAMP, UPSAMPLED_RAMP * upsampled)
            plateau = max(PLATEAU, PLATEAU * upsampled)
            paper = paper_level(coverage, ink, ramp)
        width, uniformity = stroke_statistics(ink, coverage, ramp=ramp, plateau=plateau, paper=paper)
    width = max(width, 1.0)
    return Drawing(
        coverage=coverage,
        ink=ink,
        canvas=canvas,
        stroke_width=width,
        stroke_uniformity=uniformity,
        source=source,
        warnings=tuple(warnings),
    )
