"""The ``--preview`` sheet: input, coloured segmentation, completed layers, exploded stack.

Four panels side by side, as in the paper's figure of progressive outputs:

1. the input silhouette;
2. the visible part instances, one colour each;
3. the completed layers: every part's complete shape in its colour, translucent, with its
   outline, so the geometry that upper parts hide shows through;
4. an exploded 2.5D view: the layers drawn on tilted planes, bottom to top.

The shapes are drawn with skia; the words and part ids with Pillow's built-in font, after
skia is done. Any skia typeface goes through the system's font manager (fontconfig on
Linux): on a machine without fonts (a slim container) skia cannot make one at all, and
with a fontconfig configuration newer than the one bundled in skia's wheel it prints a
warning on every call. Pillow's default font is compiled into Pillow, so the sheet is the
same on every machine.
"""

from __future__ import annotations

import numpy as np

from semlayer.data.palette import PALETTE
from semlayer.types import LayeredIcon, VectorPath

PANEL = 320
MARGIN = 12


def skia_path(path: VectorPath):
    """A ``skia.Path`` of a vector path (same coordinates)."""
    import skia

    out = skia.Path()
    open_subpaths = set(path.open_subpaths)
    for index, sub in enumerate(path.subpaths):
        if len(sub) == 0:
            continue
        out.moveTo(float(sub[0, 0, 0]), float(sub[0, 0, 1]))
        for seg in sub:
            out.cubicTo(*(float(v) for v in seg[1:].ravel()))
        if path.closed and index not in open_subpaths:
            out.close()
    if len(path.subpaths) > 1:
        out.setFillType(skia.PathFillType.kEvenOdd)
    return out


def _colour(k: int, alpha: int = 255):
    import skia

    r, g, b = PALETTE[k % len(PALETTE)]
    return skia.Color(r, g, b, alpha)


def preview_png(icon: LayeredIcon) -> bytes:
    """The preview sheet as PNG bytes."""
    import skia

    drawing = icon.drawing
    width = 4 * PANEL + 5 * MARGIN
    height = PANEL + 2 * MARGIN + 22
    surface = skia.Surface(width, height)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    h, w = drawing.shape
    fit = (PANEL - 16) / max(h, w)
    titles = ("input", "segmentation", "completed layers", "exploded stack")
    # Words to write once the shapes are drawn: (text, x, baseline y, size, centred, halo).
    words: list[tuple[str, float, float, float, bool, bool]] = []
    for k, title in enumerate(titles):
        x0 = MARGIN + k * (PANEL + MARGIN)
        words.append((title, x0, MARGIN + 14, 14.0, False, False))
        frame = skia.Paint(Color=skia.Color(220, 220, 220), Style=skia.Paint.kStroke_Style, StrokeWidth=1)
        canvas.drawRect(skia.Rect.MakeXYWH(x0, MARGIN + 22, PANEL, PANEL), frame)

    def panel_origin(k: int) -> tuple[float, float]:
        return (MARGIN + k * (PANEL + MARGIN) + (PANEL - w * fit) / 2, MARGIN + 22 + (PANEL - h * fit) / 2)

    # 1. Input.
    ink = np.clip(255 - drawing.coverage * 255, 0, 255).astype(np.uint8)
    canvas.save()
    canvas.translate(*panel_origin(0))
    canvas.scale(fit, fit)
    canvas.drawImage(_gray_image(ink), 0, 0)
    canvas.restore()

    # 2. Segmentation: visible instances in colour.
    seg = np.full((h, w, 4), 255, np.uint8)
    for k, part in enumerate(icon.visible_parts):
        r, g, b = PALETTE[k % len(PALETTE)]
        seg[part.mask] = (r, g, b, 255)
    canvas.save()
    canvas.translate(*panel_origin(1))
    canvas.scale(fit, fit)
    canvas.drawImage(skia.Image.fromarray(seg, colorType=skia.kRGBA_8888_ColorType), 0, 0)
    canvas.restore()
    # Each part's id (its data-part; --above takes these) where the part is widest.
    ox1, oy1 = panel_origin(1)
    for part, (x, y, radius) in zip(icon.visible_parts, (_label_spot(p.mask) for p in icon.visible_parts)):
        size = min(14.0, radius * fit * 1.4)
        if size < 8.0:
            continue
        words.append((str(part.id), ox1 + x * fit, oy1 + y * fit + size * 0.36, size, True, True))

    # 3. Completed layers, translucent, in user units mapped to the panel.
    scale = fit / drawing.canvas.scale
    ox, oy = drawing.canvas.offset
    stroke = skia.Paint(
        AntiAlias=True, Color=skia.ColorBLACK, Style=skia.Paint.kStroke_Style,
        StrokeWidth=icon.stroke_width_user * 0.35, StrokeJoin=skia.Paint.kRound_Join,
    )
    canvas.save()
    canvas.translate(*panel_origin(2))
    canvas.scale(scale, scale)
    canvas.translate(-ox, -oy)
    for k, layer in enumerate(icon.layers):
        path = skia_path(layer.path)
        if layer.path.closed:  # ink drawn by its filled outline (solid parts) nearly opaque
            canvas.drawPath(path, skia.Paint(AntiAlias=True, Color=_colour(k, 220 if layer.path.filled else 90)))
        if not layer.path.filled:
            canvas.drawPath(path, stroke)
    canvas.restore()

    # 4. Exploded stack: each layer on a tilted plane, lifted by its order.
    n = max(1, len(icon.layers))
    lift = min(0.5 * PANEL / n, 40.0)
    squash = 0.45
    full = skia.Paint(
        AntiAlias=True, Color=skia.ColorBLACK, Style=skia.Paint.kStroke_Style,
        StrokeWidth=icon.stroke_width_user, StrokeJoin=skia.Paint.kRound_Join, StrokeCap=skia.Paint.kRound_Cap,
    )
    plane = skia.Paint(AntiAlias=True, Color=skia.Color(150, 150, 150, 120), Style=skia.Paint.kStroke_Style, StrokeWidth=1)
    x0, y0 = panel_origin(3)
    small = 0.55
    canvas.save()
    canvas.clipRect(skia.Rect.MakeXYWH(MARGIN + 3 * (PANEL + MARGIN), MARGIN + 22, PANEL, PANEL))
    lift = min(0.45 * PANEL / n, 36.0)
    for k, layer in enumerate(icon.layers):
        canvas.save()
        base_y = MARGIN + 22 + PANEL * 0.5 + (n - 1) * lift / 2 - k * lift
        canvas.translate(MARGIN + 3 * (PANEL + MARGIN) + PANEL / 2, base_y)
        matrix = skia.Matrix()
        matrix.setAll(0.9, -0.55, 0.0, 0.3, squash, 0.0, 0.0, 0.0, 1.0)
        canvas.concat(matrix)
        size = max(h, w) * fit * small
        canvas.drawRect(skia.Rect.MakeXYWH(-size / 2, -size / 2, size, size), plane)
        canvas.scale(scale * small, scale * small)
        canvas.translate(-ox - drawing.canvas.scale * w / 2, -oy - drawing.canvas.scale * h / 2)
        path = skia_path(layer.path)
        if layer.path.filled:  # solid ink: its own colour, so that the layers stay apart
            canvas.drawPath(path, skia.Paint(AntiAlias=True, Color=_colour(k, 255)))
        else:
            if layer.path.closed:
                canvas.drawPath(path, skia.Paint(AntiAlias=True, Color=_colour(k, 235)))
            canvas.drawPath(path, full)
        canvas.restore()
    canvas.restore()
    del x0, y0
    pixels = surface.makeImageSnapshot().toarray(colorType=skia.kRGBA_8888_ColorType)
    return _with_words(pixels[..., :3], words)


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


def _gray_image(gray: np.ndarray):
    import skia

    rgba = np.dstack([gray, gray, gray, np.full_like(gray, 255)])
    return skia.Image.fromarray(np.ascontiguousarray(rgba), colorType=skia.kRGBA_8888_ColorType)
