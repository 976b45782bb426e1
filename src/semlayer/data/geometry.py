"""Path geometry shared by the data builders and the benchmark.

Paths are carried as lists of absolute *commands* ``(letter, coordinates)`` with letters
``M`` (x, y), ``L`` (x, y), ``Q`` (x1, y1, x, y), ``C`` (x1, y1, x2, y2, x, y) and ``Z`` ().
:func:`parse_path_data` turns any SVG path data into that form (relative commands made
absolute, ``H``/``V``/``S``/``T`` expanded, arcs converted to cubics); from there a path goes
to skia-pathops (exact booleans, stroke outlines) or to skia (anti-aliased rasterization).

Coordinates are user units or pixels (x right, y down) as the caller decides; rasterizing
maps user units to pixels with a :class:`Placement` (``pixel = scale * user + offset``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

Command = tuple[str, tuple[float, ...]]

_TOKEN = re.compile(r"\s*,?\s*([MmZzLlHhVvCcSsQqTtAa])|\s*,?\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")
_FLAG = re.compile(r"\s*,?\s*([01])")
_NARGS = {"M": 2, "L": 2, "H": 1, "V": 1, "C": 6, "S": 4, "Q": 4, "T": 2, "A": 7, "Z": 0}


@dataclass(frozen=True)
class Placement:
    """Uniform scale plus offset from user units to pixels: ``pixel = scale * user + offset``."""

    scale: float
    offset: tuple[float, float]

    @staticmethod
    def fit(view_box: Sequence[float], size: int, *, padding: float = 0.0) -> "Placement":
        """Fit ``view_box`` (x, y, w, h) centred into a ``size`` square with ``padding`` px.

        >>> Placement.fit((0, 0, 36, 36), 512, padding=16).scale
        13.333333333333334
        """
        x, y, w, h = (float(v) for v in view_box)
        if w <= 0 or h <= 0:
            raise ValueError(f"view box needs a positive width and height, got {tuple(view_box)}")
        inner = size - 2.0 * padding
        if inner <= 0:
            raise ValueError(f"padding {padding} leaves no room in a {size} px canvas")
        scale = inner / max(w, h)
        ox = (size - w * scale) / 2.0 - x * scale
        oy = (size - h * scale) / 2.0 - y * scale
        return Placement(scale=scale, offset=(ox, oy))


# ---------------------------------------------------------------------------------------
# Parsing and formatting SVG path data


def parse_path_data(d: str) -> list[Command]:
    """Absolute ``M L Q C Z`` commands of SVG path data ``d``.

    Arcs become cubics (at most 90 degrees each); ``H``/``V`` become ``L``; ``S``/``T``
    get their reflected control point. A subpath that is not closed stays open (no ``Z``).
    Raises ``ValueError`` on malformed data.

    >>> parse_path_data("m1 2h3v4z")
    [('M', (1.0, 2.0)), ('L', (4.0, 2.0)), ('L', (4.0, 6.0)), ('Z', ())]
    """
    out: list[Command] = []
    pos = 0
    n = len(d)
    cmd: str | None = None
    cx = cy = 0.0  # current point
    sx = sy = 0.0  # subpath start
    last_ctrl: tuple[float, float] | None = None
    last_cmd = ""

    def number() -> float:
        nonlocal pos
        m = _TOKEN.match(d, pos)
        if not m or m.group(2) is None:
            raise ValueError(f"malformed path data at offset {pos}: {d[pos:pos + 20]!r}")
        pos = m.end()
        return float(m.group(2))

    def flag() -> bool:
        nonlocal pos
        m = _FLAG.match(d, pos)
        if not m:
            raise ValueError(f"malformed arc flag at offset {pos}: {d[pos:pos + 20]!r}")
        pos = m.end()
        return m.group(1) == "1"

    while True:
        m = _TOKEN.match(d, pos)
        if not m:
            if d[pos:].strip(" \t\r\n,"):
                raise ValueError(f"malformed path data at offset {pos}: {d[pos:pos + 20]!r}")
            break
        if m.group(1) is not None:
            cmd = m.group(1)
            pos = m.end()
        elif cmd is None:
            raise ValueError("path data must start with a moveto command")
        elif cmd in "Zz":
            raise ValueError(f"numbers after a closepath at offset {pos}")
        # else: implicit repetition of the previous command
        upper = cmd.upper()
        rel = cmd != upper
        if upper == "Z":
            out.append(("Z", ()))
            cx, cy = sx, sy
            last_ctrl, last_cmd = None, "Z"
            continue
        if upper == "A":
            rx, ry, phi = number(), number(), number()
            large, sweep = flag(), flag()
            x, y = number(), number()
            if rel:
                x, y = x + cx, y + cy
            _start_drawing(out, last_cmd, cx, cy)
            for seg in arc_to_cubics(cx, cy, rx, ry, phi, large, sweep, x, y):
                out.append(("C", seg))
            cx, cy = x, y
            last_ctrl, last_cmd = None, "A"
            continue
        args = [number() for _ in range(_NARGS[upper])]
        if upper == "M":
            x, y = args
            if rel and last_cmd != "":
                x, y = x + cx, y + cy
            out.append(("M", (x, y)))
            cx, cy = sx, sy = x, y
            last_ctrl, last_cmd = None, "M"
            cmd = "l" if rel else "L"  # further pairs are linetos
            continue
        _start_drawing(out, last_cmd, cx, cy)
        if upper == "L":
            x, y = args
            if rel:
                x, y = x + cx, y + cy
            out.append(("L", (x, y)))
            cx, cy = x, y
            last_ctrl = None
        elif upper == "H":
            x = args[0] + (cx if rel else 0.0)
            out.append(("L", (x, cy)))
            cx = x
            last_ctrl = None
        elif upper == "V":
            y = args[0] + (cy if rel else 0.0)
            out.append(("L", (cx, y)))
            cy = y
            last_ctrl = None
        elif upper in ("C", "S"):
            if upper == "C":
                x1, y1, x2, y2, x, y = args
                if rel:
                    x1, y1 = x1 + cx, y1 + cy
            else:
                x2, y2, x, y = args
                if last_ctrl is not None and last_cmd in ("C", "S"):
                    x1, y1 = 2 * cx - last_ctrl[0], 2 * cy - last_ctrl[1]
                else:
                    x1, y1 = cx, cy
            if rel:
                x2, y2, x, y = x2 + cx, y2 + cy, x + cx, y + cy
            out.append(("C", (x1, y1, x2, y2, x, y)))
            last_ctrl = (x2, y2)
            cx, cy = x, y
        elif upper in ("Q", "T"):
            if upper == "Q":
                x1, y1, x, y = args
                if rel:
                    x1, y1, x, y = x1 + cx, y1 + cy, x + cx, y + cy
            else:
                x, y = args
                if rel:
                    x, y = x + cx, y + cy
                if last_ctrl is not None and last_cmd in ("Q", "T"):
                    x1, y1 = 2 * cx - last_ctrl[0], 2 * cy - last_ctrl[1]
                else:
                    x1, y1 = cx, cy
            out.append(("Q", (x1, y1, x, y)))
            last_ctrl = (x1, y1)
            cx, cy = x, y
        last_cmd = upper
    return out


def _start_drawing(out: list[Command], last_cmd: str, cx: float, cy: float) -> None:
    """Check a drawing command has a current point; after ``Z`` it starts a new subpath."""
    if last_cmd == "":
        raise ValueError("path data must start with a moveto command")
    if last_cmd == "Z":
        out.append(("M", (cx, cy)))


def arc_to_cubics(
    x0: float, y0: float, rx: float, ry: float, phi_deg: float,
    large: bool, sweep: bool, x: float, y: float,
) -> list[tuple[float, ...]]:
    """Cubic segments ``(x1, y1, x2, y2, x, y)`` of an SVG elliptical arc (SVG 1.1 F.6).

    Out-of-range radii are scaled up as the SVG spec says; a zero radius gives a line.
    """
    if (x0, y0) == (x, y):
        return []
    rx, ry = abs(rx), abs(ry)
    if rx == 0 or ry == 0:
        return [(x0, y0, x, y, x, y)]
    phi = math.radians(phi_deg % 360.0)
    cos_p, sin_p = math.cos(phi), math.sin(phi)
    dx, dy = (x0 - x) / 2.0, (y0 - y) / 2.0
    x1p = cos_p * dx + sin_p * dy
    y1p = -sin_p * dx + cos_p * dy
    lam = (x1p / rx) ** 2 + (y1p / ry) ** 2
    if lam > 1:
        rx, ry = rx * math.sqrt(lam), ry * math.sqrt(lam)
    num = rx * rx * ry * ry - rx * rx * y1p * y1p - ry * ry * x1p * x1p
    den = rx * rx * y1p * y1p + ry * ry * x1p * x1p
    coef = math.sqrt(max(0.0, num / den)) if den else 0.0
    if large == sweep:
        coef = -coef
    cxp, cyp = coef * rx * y1p / ry, -coef * ry * x1p / rx
    cx = cos_p * cxp - sin_p * cyp + (x0 + x) / 2.0
    cy = sin_p * cxp + cos_p * cyp + (y0 + y) / 2.0

    def angle(ux: float, uy: float, vx: float, vy: float) -> float:
        return math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)

    t1 = angle(1.0, 0.0, (x1p - cxp) / rx, (y1p - cyp) / ry)
    dt = angle((x1p - cxp) / rx, (y1p - cyp) / ry, (-x1p - cxp) / rx, (-y1p - cyp) / ry)
    if not sweep and dt > 0:
        dt -= 2 * math.pi
    elif sweep and dt < 0:
        dt += 2 * math.pi
    from semlayer.geometry.bezier import ellipse_arc_cubics

    arc = ellipse_arc_cubics((cx, cy), (rx, ry), phi, t1, dt, start=(x0, y0), end=(x, y))
    return [tuple(float(v) for v in seg[1:].ravel()) for seg in arc]


def _fmt(value: float, decimals: int) -> str:
    text = f"{value:.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def format_path_data(commands: Iterable[Command], *, decimals: int = 2) -> str:
    """Compact absolute path data of ``commands`` (numbers rounded to ``decimals``)."""
    parts = []
    for letter, coords in commands:
        nums = " ".join(_fmt(v, decimals) for v in coords)
        parts.append(letter + nums)
    return "".join(parts)


def close_subpaths(commands: Sequence[Command]) -> list[Command]:
    """Every subpath closed with ``Z`` (filled subpaths are implicitly closed; an icon
    optimizer that drops the final ``Z`` leaves them open, which matters once stroked)."""
    out: list[Command] = []
    open_ = False
    for letter, coords in commands:
        if letter == "M":
            if open_:
                out.append(("Z", ()))
            open_ = True
        elif letter == "Z":
            if not open_:
                continue
            open_ = False
        out.append((letter, coords))
    if open_:
        out.append(("Z", ()))
    return out


def transform_commands(commands: Sequence[Command], placement: Placement) -> list[Command]:
    """``commands`` mapped from user units to pixels by ``placement``."""
    s = placement.scale
    ox, oy = placement.offset
    out: list[Command] = []
    for letter, coords in commands:
        mapped = tuple(
            (v * s + (ox if i % 2 == 0 else oy)) for i, v in enumerate(coords)
        )
        out.append((letter, mapped))
    return out


# ---------------------------------------------------------------------------------------
# skia-pathops (exact booleans) and skia (rasterization)


def _replay(commands: Sequence[Command], path) -> None:
    """Draw ``commands`` into ``path``: a ``pathops.Path`` or a ``skia.Path``, which share
    the method names ``moveTo``, ``lineTo``, ``quadTo``, ``cubicTo`` and ``close``."""
    for letter, c in commands:
        if letter == "M":
            path.moveTo(*c)
        elif letter == "L":
            path.lineTo(*c)
        elif letter == "Q":
            path.quadTo(*c)
        elif letter == "C":
            path.cubicTo(*c)
        elif letter == "Z":
            path.close()
        else:
            raise ValueError(f"unknown command {letter!r}")


def to_pathops(commands: Sequence[Command], *, fill_rule: str = "nonzero"):
    """A ``pathops.Path`` of ``commands`` with the given SVG fill rule."""
    import pathops

    path = pathops.Path(fillType=_pathops_fill(fill_rule))
    _replay(commands, path)
    return path


def _pathops_fill(fill_rule: str):
    import pathops

    if fill_rule == "nonzero":
        return pathops.FillType.WINDING
    if fill_rule == "evenodd":
        return pathops.FillType.EVEN_ODD
    raise ValueError(f"fill rule must be 'nonzero' or 'evenodd', got {fill_rule!r}")


def from_pathops(path) -> list[Command]:
    """Commands of a ``pathops.Path`` (conics converted to quadratics first)."""
    import pathops

    p = pathops.Path(path)
    p.convertConicsToQuads(0.01)
    letters = {
        pathops.PathVerb.MOVE: "M",
        pathops.PathVerb.LINE: "L",
        pathops.PathVerb.QUAD: "Q",
        pathops.PathVerb.CUBIC: "C",
        pathops.PathVerb.CLOSE: "Z",
    }
    out: list[Command] = []
    for verb, pts in p:
        if verb not in letters:  # pragma: no cover - conics were converted above
            raise ValueError(f"unexpected path verb {verb!r}")
        out.append((letters[verb], tuple(float(v) for pt in pts for v in pt)))
    return out


def stroke_outline(path, width: float):
    """The region a round-joined, round-capped stroke of ``width`` paints (pathops, simplified)."""
    import pathops

    s = pathops.Path(path)
    s.stroke(width, pathops.LineCap.ROUND_CAP, pathops.LineJoin.ROUND_JOIN, 4.0)
    s.convertConicsToQuads(0.01)
    s.simplify()
    return s


BOOLEAN_SLACK = 1e-3
"""Share of the operands' area by which a boolean's area may miss its bounds (the union's
area lies between the larger operand's and their sum, a difference's between ``a - b``
and ``a``)."""


def _raster(path, box: tuple[int, int, int, int]) -> np.ndarray:
    """Pixels of ``box`` (x0, y0, x1, y1) whose centres ``path`` (``pathops.Path``) fills."""
    x0, y0, x1, y1 = box
    path = to_skia(from_pathops(path))
    if isinstance(path, SvgPath):
        ops = [(path, PaintSpec(fill=True), "#000")]
        return draw_resvg(ops, (y1 - y0, x1 - x0), background="#fff", offset=(-x0, -y0), antialias=False) < 128
    import skia

    surface = skia.Surface(x1 - x0, y1 - y0)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    canvas.translate(-x0, -y0)
    canvas.drawPath(path, skia.Paint(AntiAlias=False, Color=skia.ColorBLACK))
    return surface.makeImageSnapshot().toarray()[..., 1] < 128


def _agrees(out, a, b, op: str) -> bool:
    """Whether ``out`` is ``a`` ``op`` ``b`` ("union" or "difference"): its area lies within
    the bounds the operands' areas set, and, rasterized, it differs from the same boolean
    of their pixels only within a pixel of their edges."""
    if op == "union":
        low, high = max(a.area, b.area), a.area + b.area
    else:
        low, high = max(0.0, a.area - b.area), a.area
    slack = BOOLEAN_SLACK * max(high, 1.0) + 1.0
    if not low - slack <= out.area <= high + slack:
        return False
    boxes = [p.bounds for p in (a, b, out) if p.area > 0]
    if not boxes:
        return True
    box = (
        int(math.floor(min(q[0] for q in boxes))) - 2, int(math.floor(min(q[1] for q in boxes))) - 2,
        int(math.ceil(max(q[2] for q in boxes))) + 2, int(math.ceil(max(q[3] for q in boxes))) + 2,
    )
    ma, mb, mo = _raster(a, box), _raster(b, box), _raster(out, box)
    expected = (ma | mb) if op == "union" else (ma & ~mb)
    edges = np.zeros_like(ma)
    for m in (ma, mb):
        e = np.zeros_like(m)
        e[1:] |= m[1:] != m[:-1]
        e[:-1] |= m[1:] != m[:-1]
        e[:, 1:] |= m[:, 1:] != m[:, :-1]
        e[:, :-1] |= m[:, 1:] != m[:, :-1]
        edges |= e
    near = edges.copy()
    near[1:] |= edges[:-1]
    near[:-1] |= edges[1:]
    near[:, 1:] |= edges[:, :-1]
    near[:, :-1] |= edges[:, 1:]
    return int(((mo != expected) & ~near).sum()) <= BOOLEAN_STRAY_PX


BOOLEAN_STRAY_PX = 4
"""Pixels, a pixel or more from both operands' edges, by which a checked boolean may differ
from the same boolean of their rasters."""


def union(a, b):
    """``a`` united with ``b`` (``pathops.Path``), checked (:func:`_agrees`).

    skia-pathops' booleans now and then fill or drop regions where edges touch or coincide:
    twemoji's mountain, whose ink ``cache/train6`` built with plain UNION, came out with an
    area of 114,799 px^2 for operands of 17,947 and 2,825, and its flattened drawing was a
    black silhouette (6 of the 670 cases of ``cache/train6``, ``cache/tune`` and eval6 drew
    something else than their ``input.png``, IoU 0.03 to 0.95 with it; of the dev cases one,
    fluent-emoji-flat's candy at 6 px, lost 22 pixels of ink). Where the result fails
    the check, the same union is tried in other ways: the two paths side by side, simplified
    with the nonzero rule, the operands swapped, and each one's difference beside the
    other. Raises ``pathops.PathOpsError`` when all fail.
    """
    import pathops

    out = pathops.op(a, b, pathops.PathOp.UNION)
    if _agrees(out, a, b, "union"):
        return out

    def side_by_side(p, q):
        both = pathops.Path(p)
        both.addPath(q)
        both.simplify()
        return both

    for attempt in (
        lambda: side_by_side(a, b),
        lambda: pathops.op(b, a, pathops.PathOp.UNION),
        lambda: side_by_side(pathops.op(a, b, pathops.PathOp.DIFFERENCE), b),
        lambda: side_by_side(pathops.op(b, a, pathops.PathOp.DIFFERENCE), a),
    ):
        other = attempt()
        if _agrees(other, a, b, "union"):
            return other
    raise pathops.PathOpsError(f"union of areas {a.area:.0f} and {b.area:.0f} came out {out.area:.0f}")


def difference(a, b):
    """``a`` less ``b`` (``pathops.Path``), checked (:func:`_agrees`); where DIFFERENCE fails
    (fluent-emoji-flat's falafel: 4,227 less 81,754 came out 86,199; emojione's gem stone
    lost a visible edge of its body), ``b``'s REVERSE_DIFFERENCE with ``a``, else ``a``
    intersected with the two's XOR. Raises ``pathops.PathOpsError`` when all three fail."""
    import pathops

    out = pathops.op(a, b, pathops.PathOp.DIFFERENCE)
    if _agrees(out, a, b, "difference"):
        return out
    for attempt in (
        lambda: pathops.op(b, a, pathops.PathOp.REVERSE_DIFFERENCE),
        lambda: pathops.op(a, pathops.op(a, b, pathops.PathOp.XOR), pathops.PathOp.INTERSECTION),
    ):
        other = attempt()
        if _agrees(other, a, b, "difference"):
            return other
    raise pathops.PathOpsError(f"{a.area:.0f} less {b.area:.0f} came out {out.area:.0f}")


def painted_region(path, stroke_width: float):
    """Fill plus stroke of a closed shape (``pathops.Path``), as one simplified path."""
    import pathops

    filled = pathops.Path(path)
    filled.simplify()
    if stroke_width <= 0:
        return filled
    return union(filled, stroke_outline(path, stroke_width))


@dataclass(frozen=True)
class SvgPath:
    """What :func:`to_skia` gives where skia cannot load (no system OpenGL,
    :mod:`semlayer.raster`): the path data and fill rule, drawn by resvg
    (:func:`draw_resvg`) wherever a ``skia.Path`` would be drawn by skia."""

    d: str
    fill_rule: str = "nonzero"


def to_skia(commands: Sequence[Command], *, fill_rule: str = "nonzero"):
    """A ``skia.Path`` of ``commands`` (an :class:`SvgPath` where skia cannot load)."""
    from semlayer import raster

    if raster.skia_or_none() is None:
        if fill_rule not in ("nonzero", "evenodd"):
            raise ValueError(f"fill rule must be 'nonzero' or 'evenodd', got {fill_rule!r}")
        return SvgPath(format_path_data(commands, decimals=6), fill_rule)
    import skia

    path = skia.Path()
    _replay(commands, path)
    if fill_rule == "evenodd":
        path.setFillType(skia.PathFillType.kEvenOdd)
    elif fill_rule != "nonzero":
        raise ValueError(f"fill rule must be 'nonzero' or 'evenodd', got {fill_rule!r}")
    return path


@dataclass(frozen=True)
class PaintSpec:
    """How an SVG ``<path>`` paints: fill on/off, stroke width (0 = no stroke), join, cap."""

    fill: bool = True
    stroke_width: float = 0.0
    linejoin: str = "round"
    linecap: str = "round"
    miter_limit: float = 4.0


def coverage(
    paths: Sequence[tuple[object, PaintSpec]],
    size: tuple[int, int],
    *,
    scale: float = 1.0,
    offset: tuple[float, float] = (0.0, 0.0),
    antialias: bool = True,
) -> np.ndarray:
    """Anti-aliased coverage in [0, 1] of the union of painted ``paths``, float32 ``(H, W)``.

    ``paths`` holds ``(skia.Path, PaintSpec)`` pairs in user units, mapped to pixels by
    ``pixel = scale * user + offset``; ``size`` is ``(H, W)``.
    """
    if paths and isinstance(paths[0][0], SvgPath):
        ops = [(path, spec, "#fff") for path, spec in paths]
        gray = draw_resvg(ops, size, background="#000", scale=scale, offset=offset, antialias=antialias)
        return gray.astype(np.float32) / 255.0
    import skia

    h, w = size
    surface = skia.Surface(w, h)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorBLACK)
    canvas.translate(offset[0], offset[1])
    canvas.scale(scale, scale)
    for path, spec in paths:
        _draw(canvas, path, spec, skia.ColorWHITE, antialias)
    arr = surface.makeImageSnapshot().toarray()
    return arr[..., 1].astype(np.float32) / 255.0


_JOINS = {"round": "kRound_Join", "miter": "kMiter_Join", "bevel": "kBevel_Join", "miter-clip": "kMiter_Join", "arcs": "kRound_Join"}
_CAPS = {"round": "kRound_Cap", "butt": "kButt_Cap", "square": "kSquare_Cap"}


def _draw(canvas, path, spec: PaintSpec, color, antialias: bool) -> None:
    import skia

    if spec.fill:
        paint = skia.Paint(AntiAlias=antialias, Color=color, Style=skia.Paint.kFill_Style)
        canvas.drawPath(path, paint)
    if spec.stroke_width > 0:
        paint = skia.Paint(AntiAlias=antialias, Color=color, Style=skia.Paint.kStroke_Style)
        paint.setStrokeWidth(spec.stroke_width)
        paint.setStrokeJoin(getattr(skia.Paint, _JOINS.get(spec.linejoin, "kMiter_Join")))
        paint.setStrokeCap(getattr(skia.Paint, _CAPS.get(spec.linecap, "kButt_Cap")))
        paint.setStrokeMiter(spec.miter_limit)
        canvas.drawPath(path, paint)


def draw_resvg(
    ops: Sequence[tuple[SvgPath, PaintSpec, str]],
    size: tuple[int, int],
    *,
    background: str,
    scale: float = 1.0,
    offset: tuple[float, float] = (0.0, 0.0),
    antialias: bool = True,
) -> np.ndarray:
    """``(path, spec, colour)`` drawn in order on ``background`` by resvg, as :func:`coverage`
    draws with skia (each path's fill, then its stroke, in its colour): the green channel,
    uint8 ``(H, W)``."""
    from xml.sax.saxutils import quoteattr

    from semlayer import raster

    h, w = size
    crisp = "" if antialias else ' shape-rendering="crispEdges"'
    body = []
    for path, spec, color in ops:
        paint = [f'fill="{color if spec.fill else "none"}"', f'fill-rule="{path.fill_rule}"']
        if spec.stroke_width > 0:
            paint += [
                f'stroke="{color}"',
                f'stroke-width="{spec.stroke_width!r}"',
                f"stroke-linejoin={quoteattr(spec.linejoin)}",
                f"stroke-linecap={quoteattr(spec.linecap)}",
                f'stroke-miterlimit="{spec.miter_limit!r}"',
            ]
        body.append(f"<path d={quoteattr(path.d)} {' '.join(paint)}{crisp}/>")
    doc = (
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}">'
        f'<rect width="{w}" height="{h}" fill="{background}"/>'
        f'<g transform="matrix({scale!r} 0 0 {scale!r} {offset[0]!r} {offset[1]!r})">{"".join(body)}</g></svg>'
    )
    return raster.render_svg_rgb_resvg(doc.encode(), w, h)[..., 1].copy()


def painted_mask(
    path,
    spec: PaintSpec,
    size: tuple[int, int],
    *,
    scale: float = 1.0,
    offset: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """The pixels a path paints (fill plus stroke): anti-aliased coverage >= 0.5, bool ``(H, W)``."""
    return coverage([(path, spec)], size, scale=scale, offset=offset) >= 0.5


def visible_masks(amodal: np.ndarray) -> np.ndarray:
    """Visible masks by painter's order: part ``k`` keeps the pixels no later part paints.

    ``amodal``: bool ``(K, H, W)``, bottom to top. Returns bool ``(K, H, W)``, disjoint.

    >>> a = np.array([[[1, 1]], [[0, 1]]], bool)
    >>> visible_masks(a).astype(int).tolist()
    [[[1, 0]], [[0, 1]]]
    """
    amodal = np.asarray(amodal, dtype=bool)
    if amodal.ndim != 3:
        raise ValueError(f"amodal masks must be (K, H, W), got shape {amodal.shape}")
    out = np.zeros_like(amodal)
    covered = np.zeros(amodal.shape[1:], dtype=bool)
    for k in range(amodal.shape[0] - 1, -1, -1):
        out[k] = amodal[k] & ~covered
        covered |= amodal[k]
    return out
