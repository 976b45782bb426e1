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


def estimate_stroke_width(ink: np.ndarray, coverage: np.ndarray | None = None, *, samples: int = 240) -> float:
    """Typical stroke width of a line drawing, in pixels (sub-pixel accurate).

    At points of the ink's skeleton away from junctions and ends, the anti-aliased coverage
    is integrated along the normal across the stroke: for an area-sampled rendering that
    integral is the stroke's width. The median over the samples is returned (thick blobs,
    whose cross-sections do not end within three stroke widths, are left out).

    >>> import numpy as np
    >>> ink = np.zeros((40, 40), bool); ink[10:30, 18:24] = True
    >>> round(estimate_stroke_width(ink, ink.astype(np.float32)), 1)
    6.0
    """
    from scipy import ndimage
    from skimage.morphology import skeletonize

    if not ink.any():
        return 0.0
    cov = ink.astype(np.float32) if coverage is None else coverage.astype(np.float32)
    skel = skeletonize(ink)
    ys, xs = np.nonzero(skel)
    if ys.size < 3:
        return float(max(1.0, np.sqrt(ink.sum())))
    s = skel.astype(np.int32)
    neighbours = ndimage.convolve(s, np.ones((3, 3), np.int32), mode="constant") - s
    keep = neighbours[ys, xs] == 2
    if keep.sum() >= 8:
        ys, xs = ys[keep], xs[keep]
    if ys.size > samples:
        pick = np.linspace(0, ys.size - 1, samples).astype(int)
        ys, xs = ys[pick], xs[pick]
    # Local skeleton direction by PCA over a 7 x 7 window (closed-form 2 x 2 eigenvector).
    h, w = ink.shape
    dy, dx = np.mgrid[-3:4, -3:4]
    dy, dx = dy.ravel(), dx.ravel()
    py = np.clip(ys[:, None] + dy[None, :], 0, h - 1)
    px = np.clip(xs[:, None] + dx[None, :], 0, w - 1)
    wgt = skel[py, px].astype(np.float64)
    cnt = wgt.sum(axis=1)
    mx = (wgt * dx).sum(axis=1) / cnt
    my = (wgt * dy).sum(axis=1) / cnt
    sxx = (wgt * dx * dx).sum(axis=1) / cnt - mx * mx
    syy = (wgt * dy * dy).sum(axis=1) / cnt - my * my
    sxy = (wgt * dx * dy).sum(axis=1) / cnt - mx * my
    angle = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # major axis = stroke direction
    normals = np.stack([-np.sin(angle), np.cos(angle)], axis=1)
    ok_dir = cnt >= 3
    ys, xs, normals = ys[ok_dir], xs[ok_dir], normals[ok_dir]
    if ys.size == 0:
        return float(max(1.0, 2.0 * np.sqrt(ink.sum() / np.pi)))
    radius = 0.5 * float(cov.sum()) / max(1.0, float(skel.sum()))
    step = 0.25
    reach = 3.0 * radius + 3.0
    ts = np.arange(-reach, reach + 1e-9, step)
    qx = xs[:, None] + ts[None, :] * normals[:, 0:1]
    qy = ys[:, None] + ts[None, :] * normals[:, 1:2]
    vals = ndimage.map_coordinates(cov, [qy.ravel(), qx.ravel()], order=1, mode="constant").reshape(qx.shape)
    centre = ts.size // 2
    low = vals < 0.02
    left = low[:, :centre][:, ::-1]
    right = low[:, centre:]
    has_left = left.any(axis=1)
    has_right = right.any(axis=1)
    li = centre - 1 - left.argmax(axis=1)
    ri = centre + right.argmax(axis=1)
    ok = has_left & has_right
    if not ok.any():
        return float(2.0 * radius)
    idx = np.arange(ts.size)[None, :]
    inside = (idx >= li[:, None]) & (idx <= ri[:, None])
    widths = (vals * inside).sum(axis=1) * step
    return float(np.median(widths[ok]))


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
