"""Step 1: rasterize the input to a binary silhouette, 512 px on the long side."""

from __future__ import annotations

import math

import numpy as np

from semlayer.config import RasterConfig
from semlayer.errors import InputError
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

    import skia

    root = ET.fromstring(svg_bytes)
    vx, vy, vw, vh = canvas.view_box
    root.set("viewBox", f"{vx} {vy} {vw} {vh}")
    root.set("width", str(canvas.width * 1.0 * vw / (canvas.scale * canvas.width)))
    root.set("height", str(canvas.height * 1.0 * vh / (canvas.scale * canvas.height)))
    root.set("preserveAspectRatio", "xMinYMin meet")
    data = ET.tostring(root)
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


def estimate_stroke_width(ink: np.ndarray, coverage: np.ndarray | None = None) -> float:
    """Typical stroke width of a line drawing, in pixels: ink area over centre-line length.

    The centre line is the ink's skeleton. Its length is taken between two pixel-grid
    estimates that bracket it (skeleton pixel count, which over-counts diagonal runs' width,
    and the sum of 4- and 8-neighbour steps, which over-counts their length); the harmonic
    mean of the two width estimates is within about 2% on strokes of 2 to 14 px.
    """
    from skimage.morphology import skeletonize

    if not ink.any():
        return 0.0
    skel = skeletonize(ink)
    s = skel.astype(np.uint8)
    count = float(s.sum())
    if count < 2:
        return float(max(1.0, np.sqrt(ink.sum())))
    straight = float((s[:, 1:] & s[:, :-1]).sum() + (s[1:, :] & s[:-1, :]).sum())
    diagonal = float((s[1:, 1:] & s[:-1, :-1]).sum() + (s[1:, :-1] & s[:-1, 1:]).sum())
    steps = max(straight + diagonal * np.sqrt(2.0), 1.0)
    area = float(coverage.sum()) if coverage is not None else float(ink.sum())
    return 2.0 / (count / area + steps / area)


def rasterize(source: SourceIcon, *, config: RasterConfig | None = None) -> Drawing:
    """Render ``source`` to ink coverage, threshold it and measure the stroke width."""
    config = config or RasterConfig()
    canvas = make_canvas(source.view_box, config.size)
    if source.kind == "svg":
        coverage = render_svg(source.svg_bytes or b"", canvas)
    else:
        coverage = resample_bitmap(source.image, canvas)
    ink = coverage >= 0.5
    if not ink.any():
        what = "SVG draws nothing" if source.kind == "svg" else "image has no dark ink"
        raise InputError(f"{what} (no ink after rasterizing at {canvas.width}x{canvas.height})")
    warnings = list(source.warnings)
    if config.stroke_width is not None:
        width = float(config.stroke_width)
    elif source.stroke_width_user is not None:
        width = source.stroke_width_user / canvas.scale
    else:
        width = estimate_stroke_width(ink, coverage)
    width = max(width, 1.0)
    return Drawing(
        coverage=coverage,
        ink=ink,
        canvas=canvas,
        stroke_width=width,
        source=source,
        warnings=tuple(warnings),
    )
