"""The ``--preview`` sheet: input, coloured segmentation, completed layers, exploded stack.

Four panels side by side, as in the paper's figure of progressive outputs:

1. the input silhouette;
2. the visible part instances, one colour each;
3. the completed layers: every part's complete shape in its colour, translucent, with its
   outline, so the geometry that upper parts hide shows through;
4. an exploded 2.5D view: the layers drawn on tilted planes, bottom to top.

The shapes are one SVG sheet, drawn by skia's SVG DOM (its two bitmap panels by skia's
canvas), or by resvg where skia cannot load (``semlayer.raster``). The words and part ids
are written with Pillow's built-in font afterwards: a skia typeface goes through the
system's font manager (fontconfig on Linux), which on a machine without fonts (a slim
container) cannot make one at all, and which prints a warning on every call where the
system's fontconfig configuration is newer than the one in skia's wheel.
"""

from __future__ import annotations

import numpy as np

from semlayer.data.palette import PALETTE
from semlayer.types import LayeredIcon

PANEL = 320
MARGIN = 12


def preview_png(icon: LayeredIcon) -> bytes:
    """The preview sheet as PNG bytes."""
    from semlayer import raster

    skia = raster.skia_or_none()
    svg, images, words, (width, height) = _sheet_svg(icon, embed_images=skia is None)
    if skia is None:  # no system OpenGL (see semlayer.raster)
        return _with_words(raster.render_svg_rgb_resvg(svg.encode(), width, height, check_reach=False), words)
    surface = skia.Surface(width, height)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    dom = skia.SVGDOM.MakeFromStream(skia.MemoryStream(svg.encode(), True))
    dom.setContainerSize(skia.Size(width, height))
    dom.render(canvas)
    for (x, y, fit), rgb in images:  # skia's SVG DOM draws no data: URI image
        rgba = np.dstack([rgb, np.full(rgb.shape[:2], 255, np.uint8)])
        canvas.save()
        canvas.translate(x, y)
        canvas.scale(fit, fit)
        canvas.drawImage(skia.Image.fromarray(np.ascontiguousarray(rgba), colorType=skia.kRGBA_8888_ColorType), 0, 0)
        canvas.restore()
    pixels = surface.makeImageSnapshot().toarray(colorType=skia.kRGBA_8888_ColorType)
    return _with_words(pixels[..., :3], words)


def _sheet_svg(icon: LayeredIcon, *, embed_images: bool):
    """The sheet's shapes as an SVG document; its two bitmap panels ((x, y, scale), RGB),
    which the document holds as data: URIs only if ``embed_images``; the words to write on
    it ((text, x, baseline y, size, centred, halo) in pixels); and its size in pixels."""
    from semlayer.io.svg_write import path_data

    drawing = icon.drawing
    width = 4 * PANEL + 5 * MARGIN
    height = PANEL + 2 * MARGIN + 22
    h, w = drawing.shape
    fit = (PANEL - 16) / max(h, w)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" xmlns:xlink="http://www.w3.org/1999/xlink" '
        f'width="{width}" height="{height}" viewBox="0 0 {width} {height}">',
        f'<rect width="{width}" height="{height}" fill="#fff"/>',
    ]
    titles = ("input", "segmentation", "completed layers", "exploded stack")
    words: list[tuple[str, float, float, float, bool, bool]] = []
    for k, title in enumerate(titles):
        x0 = MARGIN + k * (PANEL + MARGIN)
        words.append((title, x0, MARGIN + 14, 14.0, False, False))
        out.append(f'<rect x="{x0}" y="{MARGIN + 22}" width="{PANEL}" height="{PANEL}" fill="none" stroke="rgb(220,220,220)"/>')

    def panel_origin(k: int) -> tuple[float, float]:
        return (MARGIN + k * (PANEL + MARGIN) + (PANEL - w * fit) / 2, MARGIN + 22 + (PANEL - h * fit) / 2)

    images: list[tuple[tuple[float, float, float], np.ndarray]] = []

    def image(k: int, rgb: np.ndarray) -> str:
        x, y = panel_origin(k)
        images.append(((x, y, fit), rgb))
        if not embed_images:
            return ""
        return (
            f'<image x="{x:.3f}" y="{y:.3f}" width="{w * fit:.3f}" height="{h * fit:.3f}" '
            f'preserveAspectRatio="none" xlink:href="data:image/png;base64,{_png_base64(rgb)}"/>'
        )

    # 1. Input.
    ink = np.clip(255 - drawing.coverage * 255, 0, 255).astype(np.uint8)
    out.append(image(0, np.dstack([ink, ink, ink])))

    # 2. Segmentation: visible instances in colour, and each part's id (its data-part;
    # --above takes these) where the part is widest.
    seg = np.full((h, w, 3), 255, np.uint8)
    for k, part in enumerate(icon.visible_parts):
        seg[part.mask] = PALETTE[k % len(PALETTE)]
    out.append(image(1, seg))
    ox1, oy1 = panel_origin(1)
    for part, (x, y, radius) in zip(icon.visible_parts, (_label_spot(p.mask) for p in icon.visible_parts)):
        size = min(14.0, radius * fit * 1.4)
        if size < 8.0:
            continue
        words.append((str(part.id), ox1 + x * fit, oy1 + y * fit + size * 0.36, size, True, True))

    # 3. Completed layers, translucent, in user units mapped to the panel.
    scale = fit / drawing.canvas.scale
    ox, oy = drawing.canvas.offset
    px, py = panel_origin(2)
    out.append(f'<g transform="translate({px:.4f} {py:.4f}) scale({scale:.6g}) translate({-ox:.6g} {-oy:.6g})">')
    thin = icon.stroke_width_user * 0.35
    for k, layer in enumerate(icon.layers):
        d = path_data(layer.path, 4)
        rule = ' fill-rule="evenodd"' if len(layer.path.subpaths) > 1 else ""
        if layer.path.closed:  # ink drawn by its filled outline (solid parts) nearly opaque
            out.append(f'<path d="{d}" fill="{_rgb(k)}" fill-opacity="{(220 if layer.path.filled else 90) / 255:.4f}"{rule}/>')
        if not layer.path.filled:
            out.append(f'<path d="{d}" fill="none" stroke="#000" stroke-width="{thin:.6g}" stroke-linejoin="round"/>')
    out.append("</g>")

    # 4. Exploded stack: each layer on a tilted plane, lifted by its order.
    n = max(1, len(icon.layers))
    lift = min(0.45 * PANEL / n, 36.0)
    small = 0.55
    size = max(h, w) * fit * small
    x3 = MARGIN + 3 * (PANEL + MARGIN)
    out.append(f'<clipPath id="stack"><rect x="{x3}" y="{MARGIN + 22}" width="{PANEL}" height="{PANEL}"/></clipPath>')
    out.append('<g clip-path="url(#stack)">')
    for k, layer in enumerate(icon.layers):
        base_y = MARGIN + 22 + PANEL * 0.5 + (n - 1) * lift / 2 - k * lift
        out.append(f'<g transform="translate({x3 + PANEL / 2:.4f} {base_y:.4f}) matrix(0.9 0.3 -0.55 {0.45} 0 0)">')
        out.append(
            f'<rect x="{-size / 2:.4f}" y="{-size / 2:.4f}" width="{size:.4f}" height="{size:.4f}" fill="none" '
            f'stroke="rgb(150,150,150)" stroke-opacity="{120 / 255:.4f}"/>'
        )
        cx = -ox - drawing.canvas.scale * w / 2
        cy = -oy - drawing.canvas.scale * h / 2
        out.append(f'<g transform="scale({scale * small:.6g}) translate({cx:.6g} {cy:.6g})">')
        d = path_data(layer.path, 4)
        rule = ' fill-rule="evenodd"' if len(layer.path.subpaths) > 1 else ""
        if layer.path.filled:  # solid ink: its own colour, so that the layers stay apart
            out.append(f'<path d="{d}" fill="{_rgb(k)}"{rule}/>')
        else:
            fill = f'fill="{_rgb(k)}" fill-opacity="{235 / 255:.4f}"' if layer.path.closed else 'fill="none"'
            out.append(
                f'<path d="{d}" {fill}{rule} stroke="#000" stroke-width="{icon.stroke_width_user:.6g}" '
                'stroke-linejoin="round" stroke-linecap="round"/>'
            )
        out.append("</g></g>")
    out.append("</g></svg>")
    return "\n".join(out), images, words, (width, height)


def _rgb(k: int) -> str:
    r, g, b = PALETTE[k % len(PALETTE)]
    return f"rgb({r},{g},{b})"


def _png_base64(rgb: np.ndarray) -> str:
    import base64
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgb), "RGB").save(buf, format="PNG", compress_level=1)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _with_words(rgb: np.ndarray, words) -> bytes:
    """``rgb`` with ``words`` written on it in black (ids with a white halo), as PNG bytes."""
    import io

    from PIL import Image, ImageDraw, ImageFont

    sheet = Image.fromarray(np.ascontiguousarray(rgb), "RGB")
    draw = ImageDraw.Draw(sheet)
    for text, x, y, size, centred, halo in words:
        font = ImageFont.load_default(size=size)
        stroke = {"stroke_width": 1, "stroke_fill": (255, 255, 255)} if halo else {}
        if isinstance(font, ImageFont.FreeTypeFont):
            draw.text((x, y), text, fill=(0, 0, 0), font=font, anchor="ms" if centred else "ls", **stroke)
        else:  # a Pillow built without FreeType: its fixed bitmap font, placed by its box
            left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
            dx = (right - left) / 2 if centred else 0.0
            draw.text((x - dx, y - bottom), text, fill=(0, 0, 0), font=font, **stroke)
    out = io.BytesIO()
    sheet.save(out, format="PNG")
    return out.getvalue()


def _label_spot(mask: np.ndarray) -> tuple[float, float, float]:
    """A point of ``mask`` far from its edge, as ``(x, y, distance)`` in pixels: of the
    points at least 0.8 times as far as the farthest, the one nearest the mask's centroid
    (a band's middle, not its end)."""
    from scipy import ndimage

    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return 0.0, 0.0, 0.0
    crop = np.pad(mask[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1], 1)
    dist = ndimage.distance_transform_edt(crop)
    ys, xs = np.nonzero(dist >= 0.8 * dist.max())
    cy, cx = (np.argwhere(crop).mean(axis=0))
    k = int(np.argmin((ys - cy) ** 2 + (xs - cx) ** 2))
    y, x = int(ys[k]), int(xs[k])
    return float(x - 1 + cols[0]) + 0.5, float(y - 1 + rows[0]) + 0.5, float(dist[y, x])
