"""Write the layered SVG (the output contract).

- The root ``<svg>`` keeps the input's viewBox.
- Each part is exactly one ``<path>`` with a ``data-part`` attribute (its id), listed bottom
  to top in document order; the area the element paints (fill plus stroke) is the part's
  complete shape. Its ``id`` is ``part-<id>``: design tools show it as the layer's name,
  and style sheets and animations address the part by it.
- It draws like the input: white fill (none for open strokes), black stroke of the measured
  stroke width, round joins and caps.
"""

from __future__ import annotations

import math

import numpy as np

from semlayer.types import LayeredIcon, VectorPath


def _quoted(value: str) -> str:
    """An XML attribute value in double quotes (``xml.sax.saxutils.quoteattr`` imports
    ``urllib.request``, a tenth of a CLI call's import time for one attribute)."""
    return '"' + value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;") + '"'


def coordinate_decimals(scale: float, pixel_precision: float = 0.1) -> int:
    """Decimals that resolve ``pixel_precision`` pixels in user units (``scale`` units/px)."""
    return max(0, int(math.ceil(-math.log10(pixel_precision * scale) - 1e-9)))


def _fmt(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    if text in ("-0", ""):
        text = "0"
    return text


def path_data(path: VectorPath, decimals: int) -> str:
    """SVG path data of cubic subpaths, dropping segments that round to zero length."""
    parts: list[str] = []
    open_subpaths = set(path.open_subpaths)
    for index, sub in enumerate(path.subpaths):
        raw = np.asarray(sub, dtype=np.float64)
        if len(raw) == 0:
            continue
        lines = _lines(raw).tolist()  # decided before rounding moves the handles
        rounded = np.round(raw, decimals)
        keep = [(seg, line) for seg, line in zip(rounded, lines) if np.abs(seg - seg[0]).max() > 0]
        if not keep:
            continue
        f = lambda p: f"{_fmt(p[0], decimals)} {_fmt(p[1], decimals)}"  # noqa: E731
        cmds = [f"M{f(keep[0][0][0])}"]
        for seg, line in keep:
            if line:
                cmds.append(f"L{f(seg[3])}")
            else:
                cmds.append(f"C{f(seg[1])} {f(seg[2])} {f(seg[3])}")
        if path.closed and index not in open_subpaths:
            if np.allclose(keep[-1][0][3], keep[0][0][0]) and cmds[-1].startswith("L"):
                cmds.pop()
            cmds.append("Z")
        parts.append("".join(cmds))
    return "".join(parts)


def _lines(segs: np.ndarray) -> np.ndarray:
    """Which segments of ``(N, 4, 2)`` are straight: control points on the chord at a third
    and two thirds (to a millionth of the coordinates' size)."""
    p0, p1, p2, p3 = (segs[:, k] for k in range(4))
    tol = 1e-6 * np.maximum(1.0, np.abs(segs).max(axis=(1, 2)))[:, None]
    q1, q2 = p0 + (p3 - p0) / 3, p0 + 2 * (p3 - p0) / 3
    # np.allclose's test, |a - b| <= atol + rtol |b| with its rtol of 1e-5
    near = lambda a, b: (np.abs(a - b) <= tol + 1e-5 * np.abs(b)).all(axis=1)  # noqa: E731
    return near(p1, q1) & near(p2, q2)


def layered_svg(icon: LayeredIcon, *, decimals: int | None = None) -> str:
    x, y, w, h = icon.view_box
    if decimals is None:
        decimals = coordinate_decimals(icon.canvas.scale)
    sw = _fmt(icon.stroke_width_user, max(decimals, 2))
    lines = [
        '<svg xmlns="http://www.w3.org/2000/svg" '
        f'viewBox="{_fmt(x, 6)} {_fmt(y, 6)} {_fmt(w, 6)} {_fmt(h, 6)}">'
    ]
    for layer in icon.layers:
        d = path_data(layer.path, decimals)
        rule = ' fill-rule="evenodd"' if len(layer.path.subpaths) > 1 else ""
        if layer.path.filled:
            # An all-ink part given by its exact outline: painted by its fill alone.
            lines.append(
                f'  <path id="part-{layer.part.id}" data-part="{layer.part.id}" data-kind={_quoted(layer.part.kind)} '
                f'fill="#000"{rule} stroke="none" d="{d}"/>'
            )
            continue
        # A thin part is all ink: its inside is black like its stroke (its centre-line
        # rings are walked forth and back and enclose no area to fill).
        if not layer.path.closed:
            fill = "none"
        else:
            fill = "#000" if layer.part.kind == "thin" else "#fff"
        lines.append(
            f'  <path id="part-{layer.part.id}" data-part="{layer.part.id}" data-kind={_quoted(layer.part.kind)} '
            f'fill="{fill}"{rule} stroke="#000" stroke-width="{sw}" '
            f'stroke-linejoin="round" stroke-linecap="round" d="{d}"/>'
        )
    lines.append("</svg>")
    return "\n".join(lines) + "\n"
