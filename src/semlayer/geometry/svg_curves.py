"""The curves an SVG draws, as cubic Bezier chains in the root's user units.

:func:`read_curves` turns every visible shape of a (sanitized) SVG document into
:class:`CurveChain` objects: one per subpath and per kind of paint, transforms (groups,
``<use>``, the shape's own) baked in, lines, quadratics and arcs converted to cubics
(lines and quadratics exactly, arcs by svgelements' cubic approximation). A shape that is
both filled with a dark colour and stroked gives two chains per subpath: its fill edges
(``paint="fill"``) and its stroke centre line (``paint="stroke"``, with the stroke width).
Light fills (white faces of line art) are not ink and give no fill chain.

Coordinates are user units of the root ``<svg>`` (its viewBox), x right, y down; nothing here
knows about pixels (see :meth:`semlayer.types.Canvas.to_pixels`).

Nothing is fetched: the document is expected to come from :func:`semlayer.io.svg_safe.parse_svg`
(references are local ``#id`` only).

>>> svg = b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10"><path d="M1 1H5V5Z"/></svg>'
>>> [c.curves.shape for c in read_curves(svg)]
[(3, 4, 2)]
"""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Literal

import numpy as np

from semlayer.geometry import bezier as bz

# ---------------------------------------------------------------------------------------
# Tolerances (user units unless stated)
# ---------------------------------------------------------------------------------------
ZERO_SEGMENT = 1e-9
"""Segments whose control points all lie within this of their start (relative to the view
box size) are dropped: they draw nothing."""
DARK_LUMINANCE = 0.5
"""Fills darker than this (relative luminance, over white, alpha included) are ink."""
MIN_ALPHA = 1e-3
"""Paints more transparent than this draw nothing."""
ARC_PIECE_SWEEP = math.pi / 2.0
"""Arcs become one cubic per this much sweep (radians) at most: a quarter circle's cubic is
within 2.7e-4 of its radius."""
MIN_FILL_AREA = 1e-9
"""Fill subpaths enclosing less than this share of the view box area draw nothing (a
``<line>``'s implicit fill, say) and are dropped."""

Paint = Literal["fill", "stroke"]


@dataclass(frozen=True)
class CurveChain:
    """One subpath of one painted shape, as consecutive cubics.

    ``curves[i, 3] == curves[i + 1, 0]`` exactly; a ``closed`` chain also ends where it
    starts (fill chains are always closed, as filling closes them).
    """

    curves: np.ndarray
    """``(N, 4, 2)`` float64 control points, user units."""
    closed: bool
    paint: Paint
    stroke_width: float
    """Stroke width in user units for ``paint="stroke"`` (after transforms), else 0."""
    lines: np.ndarray
    """``(N,)`` bool: the segment is straight (a line cubic, control points at 1/3, 2/3)."""
    element: int
    """Index of the source shape in document order (chains of one shape share it)."""
    clipped: bool = False
    """The shape (or a group around it) has a ``clip-path`` or ``mask``: parts of the curve
    may not be drawn at all."""

    def __post_init__(self) -> None:
        c = np.asarray(self.curves)
        if c.ndim != 3 or c.shape[1:] != (4, 2) or len(c) == 0:
            raise ValueError(f"curves must be (N >= 1, 4, 2), got {c.shape}")
        if np.shape(self.lines) != (len(c),):
            raise ValueError(f"lines must be ({len(c)},), got {np.shape(self.lines)}")

    def transformed(self, scale: float, offset: np.ndarray) -> "CurveChain":
        """The chain mapped by ``p -> (p - offset) / scale`` (user units to pixels with a
        :class:`~semlayer.types.Canvas`'s ``scale`` and ``offset``); stroke width scaled."""
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"scale must be positive, got {scale!r}")
        off = np.asarray(offset, dtype=np.float64).reshape(1, 1, 2)
        return CurveChain(
            curves=(self.curves - off) / scale,
            closed=self.closed,
            paint=self.paint,
            stroke_width=self.stroke_width / scale,
            lines=self.lines.copy(),
            element=self.element,
            clipped=self.clipped,
        )


def read_curves(svg_bytes: bytes, view_box: tuple[float, float, float, float] | None = None) -> tuple[CurveChain, ...]:
    """Every visible painted subpath of an SVG document, in the root's user units.

    ``view_box``: the user coordinate system to report in (default: the root's viewBox;
    required when the root has none, e.g. the ``(0, 0, width, height)`` that
    :func:`semlayer.io.read.read_icon` assumes). Shapes that are hidden (``display:none``,
    ``visibility:hidden``, zero opacity), paint nothing dark (light fills and strokes are no
    ink) or stand inside a ``<mask>``, ``<clipPath>``, ``<pattern>`` or ``<marker>`` are
    skipped; those under a ``clip-path`` or ``mask`` are marked
    :attr:`CurveChain.clipped`. Raises ``ValueError``
    for a document that cannot be parsed or has no coordinate system.
    """
    import svgelements as se

    root = _parse_root(svg_bytes)
    vb = _view_box(root, view_box)
    vx, vy, vw, vh = vb
    # Make the viewport the view box itself (scale 1): svgelements then reports user units
    # shifted by the view box origin, which is added back below.
    root.set("viewBox", f"{vx!r} {vy!r} {vw!r} {vh!r}")
    root.set("width", repr(vw))
    root.set("height", repr(vh))
    root.set("preserveAspectRatio", "none")
    _mark_undrawn(root)
    try:
        doc = se.SVG.parse(io.BytesIO(ET.tostring(root)), reify=True)
    except Exception as exc:  # svgelements raises assorted errors on odd input
        raise ValueError(f"SVG could not be parsed for its curves ({exc})") from None
    size = max(vw, vh)
    origin = np.array([vx, vy], dtype=np.float64)
    chains: list[CurveChain] = []
    element = 0
    for elem in doc.elements():
        if not isinstance(elem, se.Shape) or isinstance(elem, se.SVGText):
            continue
        if not _visible(elem) or _SKIP in elem.values:
            continue
        clipped = _CLIPPED in elem.values
        fill = _dark(elem.fill)
        stroke_w = _stroke_width(elem) if _dark(elem.stroke) else 0.0  # a light stroke is no ink
        if not fill and stroke_w == 0.0:
            continue
        path = se.Path(elem)
        if not path.transform.is_identity():
            path.reify()  # the shape's own transform into its segments (iteration ignores it)
        subpaths = _subpaths(path, origin, ZERO_SEGMENT * size)
        for curves, lines, closed in subpaths:
            if not _near(curves, vb):
                continue  # reusing it would sample it at pixel spacing, however long it is
            if stroke_w > 0.0:
                chains.append(CurveChain(curves.copy(), closed, "stroke", stroke_w, lines.copy(), element, clipped))
            if fill:
                c, ln = curves, lines
                if not closed:  # filling closes the subpath with a straight line
                    c, ln = _close(c, ln, ZERO_SEGMENT * size)
                if abs(chain_area(c)) <= MIN_FILL_AREA * vw * vh:
                    continue
                chains.append(CurveChain(c, True, "fill", 0.0, ln, element, clipped))
        element += 1
    return tuple(chains)


FAR_OUTSIDE = 16.0
"""Subpaths with a point further than this many view box sizes outside the view box (or not
finite) give no curves to reuse: what of them is drawn is traced like any ink."""


def _near(curves: np.ndarray, view_box: tuple[float, float, float, float]) -> bool:
    """Whether all control points of ``curves`` ``(N, 4, 2)`` (user units) are finite and
    lie within :data:`FAR_OUTSIDE` view box sizes of the view box."""
    vx, vy, vw, vh = view_box
    margin = FAR_OUTSIDE * max(vw, vh)
    pts = np.asarray(curves, dtype=np.float64).reshape(-1, 2)
    if not np.isfinite(pts).all():
        return False
    return bool(
        (pts[:, 0] >= vx - margin).all() and (pts[:, 0] <= vx + vw + margin).all()
        and (pts[:, 1] >= vy - margin).all() and (pts[:, 1] <= vy + vh + margin).all()
    )


def chains_to_pixels(chains: tuple[CurveChain, ...], scale: float, offset: tuple[float, float]) -> tuple[CurveChain, ...]:
    """:meth:`CurveChain.transformed` of every chain (user units -> pixels)."""
    off = np.asarray(offset, dtype=np.float64)
    return tuple(c.transformed(scale, off) for c in chains)


def chain_area(curves: np.ndarray) -> float:
    """Signed area enclosed by a closed cubic chain ``(N, 4, 2)`` (exact: Green's theorem on
    each cubic; positive when the chain turns clockwise on a y-down screen).

    >>> from semlayer.geometry.bezier import line_cubic
    >>> sq = np.stack([line_cubic(np.array(a, float), np.array(b, float))
    ...                for a, b in [((0, 0), (2, 0)), ((2, 0), (2, 2)), ((2, 2), (0, 2)), ((0, 2), (0, 0))]])
    >>> round(chain_area(sq), 12)
    4.0
    """
    c, _ = bz._batch(curves, "curves")
    x, y = c[..., 0], c[..., 1]
    # 1/2 * integral of (x dy - y dx) over a cubic is x^T W y with this antisymmetric W.
    w = np.array(
        [[0, 6, 3, 1], [-6, 0, 3, 3], [-3, -3, 0, 6], [-1, -3, -6, 0]], dtype=np.float64
    ) / 20.0
    return float(np.einsum("ni,ij,nj->", x, w, y))


# ---------------------------------------------------------------------------------------
# Helpers
# ---------------------------------------------------------------------------------------
def _parse_root(svg_bytes: bytes) -> ET.Element:
    if not isinstance(svg_bytes, (bytes, bytearray)) or not svg_bytes.strip():
        raise ValueError("svg_bytes must be a non-empty bytes document")
    try:
        root = ET.fromstring(bytes(svg_bytes))
    except ET.ParseError as exc:
        raise ValueError(f"malformed SVG ({exc})") from None
    if root.tag.rsplit("}", 1)[-1] != "svg":
        raise ValueError(f"not an SVG document: root is <{root.tag}>")
    ET.register_namespace("", "http://www.w3.org/2000/svg")
    ET.register_namespace("xlink", "http://www.w3.org/1999/xlink")
    return root


def _view_box(root: ET.Element, given: tuple[float, float, float, float] | None) -> tuple[float, float, float, float]:
    if given is not None:
        vb = tuple(float(v) for v in given)
    else:
        text = root.attrib.get("viewBox")
        if text is None:
            raise ValueError("the SVG has no viewBox; pass view_box")
        try:
            vb = tuple(float(v) for v in text.replace(",", " ").split())
        except ValueError:
            raise ValueError(f"invalid viewBox {text!r}") from None
    if len(vb) != 4 or not all(math.isfinite(v) for v in vb) or vb[2] <= 0 or vb[3] <= 0:
        raise ValueError(f"view_box must be 4 finite numbers with positive size, got {vb!r}")
    return vb  # type: ignore[return-value]


_SKIP = "data-semlayer-undrawn"
_CLIPPED = "data-semlayer-clipped"
_NOT_DRAWN = {"mask", "clipPath", "pattern", "marker"}
"""Containers whose shapes are never drawn as shapes (svgelements already leaves out
``<defs>`` and ``<symbol>`` and draws them where a ``<use>`` refers to them)."""


def _mark_undrawn(root: ET.Element) -> None:
    """Tag the shapes inside :data:`_NOT_DRAWN` containers (svgelements lists a mask's or a
    pattern's shapes as if they were drawn) and those under a ``clip-path`` or ``mask``."""

    def style_has(elem: ET.Element, name: str) -> bool:
        style = elem.attrib.get("style", "")
        return any(d.split(":", 1)[0].strip() == name and "url(" in d for d in style.split(";") if ":" in d)

    def walk(elem: ET.Element, skip: bool, clipped: bool) -> None:
        name = elem.tag.rsplit("}", 1)[-1]
        skip = skip or name in _NOT_DRAWN
        clipped = clipped or any(
            "url(" in elem.attrib.get(a, "") or style_has(elem, a) for a in ("clip-path", "mask")
        )
        if skip:
            elem.set(_SKIP, "1")
        if clipped:
            elem.set(_CLIPPED, "1")
        for child in elem:
            walk(child, skip, clipped)

    for child in root:
        walk(child, False, False)


def _visible(elem) -> bool:
    values = getattr(elem, "values", {}) or {}
    if str(values.get("visibility", "visible")).strip() in ("hidden", "collapse"):
        return False
    if str(values.get("display", "inline")).strip() == "none":
        return False
    try:
        opacity = float(values.get("opacity", 1.0))
    except (TypeError, ValueError):
        opacity = 1.0
    return opacity > MIN_ALPHA


def _luminance(color) -> tuple[float, float]:
    """Relative luminance over white and alpha of an svgelements colour."""
    alpha = float(color.alpha) / 255.0
    r, g, b = (float(v) / 255.0 for v in (color.red, color.green, color.blue))
    lum = 0.2126 * r + 0.7152 * g + 0.0722 * b
    return lum * alpha + (1.0 - alpha), alpha


def _dark(color) -> bool:
    if color is None or getattr(color, "value", None) is None:
        return False
    lum, alpha = _luminance(color)
    return alpha > MIN_ALPHA and lum < DARK_LUMINANCE


def _stroke_width(elem) -> float:
    """The stroke width in user units, 0 when the shape has no visible stroke."""
    stroke = elem.stroke
    if stroke is None or getattr(stroke, "value", None) is None:
        return 0.0
    _, alpha = _luminance(stroke)
    if alpha <= MIN_ALPHA:
        return 0.0
    width = getattr(elem, "implicit_stroke_width", None)
    if width is None:
        width = elem.stroke_width
    try:
        width = float(width)
    except (TypeError, ValueError):
        return 0.0
    return width if math.isfinite(width) and width > 0 else 0.0


def _subpaths(path, origin: np.ndarray, eps: float) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """``(curves (N, 4, 2), lines (N,), closed)`` per subpath of an svgelements Path."""
    import svgelements as se

    ox, oy = float(origin[0]), float(origin[1])
    out: list[tuple[np.ndarray, np.ndarray, bool]] = []
    rows: list[tuple[float, ...]] = []
    lines: list[bool] = []

    def flush(closed: bool) -> None:
        nonlocal rows, lines
        if rows:
            c = np.array(rows, dtype=np.float64).reshape(-1, 4, 2)
            c += (ox, oy)
            keep = np.abs(c - c[:, :1]).max(axis=(1, 2)) > eps
            c, ln = c[keep], np.array(lines, dtype=bool)[keep]
            if len(c):
                c[1:, 0] = c[:-1, 3]  # shared end points exactly
                is_closed = closed or bool(np.all(np.abs(c[-1, 3] - c[0, 0]) <= eps))
                if is_closed:
                    c[-1, 3] = c[0, 0]
                out.append((c, ln, is_closed))
        rows, lines = [], []

    def line(a, b) -> None:
        ax, ay, bx, by = float(a.x), float(a.y), float(b.x), float(b.y)
        dx, dy = (bx - ax) / 3.0, (by - ay) / 3.0
        rows.append((ax, ay, ax + dx, ay + dy, bx - dx, by - dy, bx, by))
        lines.append(True)

    def cubic(p0, p1, p2, p3) -> None:
        rows.append((float(p0.x), float(p0.y), float(p1.x), float(p1.y), float(p2.x), float(p2.y), float(p3.x), float(p3.y)))
        lines.append(False)


    for seg in path:
        if isinstance(seg, se.Move):
            flush(False)
        elif isinstance(seg, se.Close):
            if seg.start is not None and seg.end is not None:
                line(seg.start, seg.end)
            flush(True)
        elif isinstance(seg, se.Line):
            line(seg.start, seg.end)
        elif isinstance(seg, se.QuadraticBezier):
            q0, q1, q2 = seg.start, seg.control, seg.end
            x0, y0, x1, y1, x2, y2 = float(q0.x), float(q0.y), float(q1.x), float(q1.y), float(q2.x), float(q2.y)
            rows.append((x0, y0, x0 + 2.0 / 3.0 * (x1 - x0), y0 + 2.0 / 3.0 * (y1 - y0),
                         x2 + 2.0 / 3.0 * (x1 - x2), y2 + 2.0 / 3.0 * (y1 - y2), x2, y2))
            lines.append(False)
        elif isinstance(seg, se.CubicBezier):
            cubic(seg.start, seg.control1, seg.control2, seg.end)
        elif isinstance(seg, se.Arc):
            for row in _arc_rows(seg):
                rows.append(row)
                lines.append(False)
        else:  # pragma: no cover - svgelements has no other segment types
            raise ValueError(f"unsupported path segment {type(seg).__name__}")
    flush(False)
    return out


def _arc_rows(arc) -> list[tuple[float, ...]]:
    """An svgelements elliptical arc as cubics, one per :data:`ARC_PIECE_SWEEP` of sweep at
    most, with the classic ``4/3 tan(angle/4)`` handles (a quarter circle within 2.7e-4 of
    its radius); the arc's own end points are kept exactly."""
    x0, y0, x1, y1 = float(arc.start.x), float(arc.start.y), float(arc.end.x), float(arc.end.y)
    rx, ry = abs(float(arc.rx)), abs(float(arc.ry))
    sweep = float(arc.sweep)
    if rx <= 0 or ry <= 0 or not math.isfinite(sweep) or sweep == 0.0:
        dx, dy = (x1 - x0) / 3.0, (y1 - y0) / 3.0
        return [(x0, y0, x0 + dx, y0 + dy, x1 - dx, y1 - dy, x1, y1)]
    arc_cubics = bz.ellipse_arc_cubics(
        (float(arc.center.x), float(arc.center.y)),
        (rx, ry),
        float(arc.get_rotation()),
        float(arc.get_start_t()),
        sweep,
        start=(x0, y0),
        end=(x1, y1),
        max_sweep=ARC_PIECE_SWEEP,
    )
    return [tuple(float(v) for v in seg.ravel()) for seg in arc_cubics]


def _close(curves: np.ndarray, lines: np.ndarray, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Append the closing line of an open subpath (when its ends differ)."""
    if np.all(np.abs(curves[-1, 3] - curves[0, 0]) <= eps):
        c = curves.copy()
        c[-1, 3] = c[0, 0]
        return c, lines.copy()
    closing = bz.line_cubic(curves[-1, 3], curves[0, 0])[None]
    return np.concatenate([curves, closing]), np.concatenate([lines, [True]])
