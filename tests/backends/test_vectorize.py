"""The ``fit`` and ``potrace`` vectorizers on masks rendered from exact shapes.

Ground truth is drawn with skia (with resvg where skia cannot load): a shape's *shape* mask
is its fill, its *painted* mask its fill plus a round stroke of the drawing's width, both at
half coverage. Vector output is drawn back the same way (even-odd fill plus round stroke) to
compare with the painted mask.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from semlayer import raster, registry
from semlayer.backends.vectorize import (
    CAP_REFIT_TOLERANCES,
    FitVectorizer,
    PotraceVectorizer,
    boundary_edges,
    cap_nodes,
    potrace_node_count,
    stroke_fit,
)
from semlayer.geometry import bezier as bz
from semlayer.types import AmodalPart, Canvas, Drawing, SourceIcon, VectorPath
from tests.conftest import skia_drawn

SIZE = 200
STROKE = 6.0
TOLERANCE = 0.35
GRID = 0.5
"""What a bool mask leaves unknown about where its boundary crosses between two pixel
centres; with long flat runs near the top, bottom and sides of a circle, a smooth curve
cannot tell which way the circle went either."""


def make_drawing(size: int = SIZE, stroke: float = STROKE, scale: float = 1.0, offset=(0.0, 0.0)) -> Drawing:
    canvas = Canvas(size, size, (offset[0], offset[1], size * scale, size * scale), scale, offset)
    z = np.zeros((size, size), np.float32)
    return Drawing(
        coverage=z, ink=z > 0.5, canvas=canvas, stroke_width=stroke, source=SourceIcon("raster", canvas.view_box)
    )


EVENODD = "evenodd"


class Path:
    """The little of ``skia.Path`` these tests build shapes with: a ``skia.Path`` where skia
    loads, else SVG path data that resvg draws."""

    def __init__(self) -> None:
        self.ops: list[tuple[str, tuple[float, ...]]] = []
        self.fill_rule = "nonzero"

    def setFillType(self, rule: str) -> None:
        self.fill_rule = rule

    def moveTo(self, x: float, y: float) -> None:
        self.ops.append(("moveTo", (float(x), float(y))))

    def lineTo(self, x: float, y: float) -> None:
        self.ops.append(("lineTo", (float(x), float(y))))

    def cubicTo(self, x1: float, y1: float, x2: float, y2: float, x3: float, y3: float) -> None:
        self.ops.append(("cubicTo", tuple(map(float, (x1, y1, x2, y2, x3, y3)))))

    def close(self) -> None:
        self.ops.append(("close", ()))

    def addCircle(self, cx: float, cy: float, r: float) -> None:
        self.ops.append(("addCircle", (float(cx), float(cy), float(r))))

    def addRoundRect(self, x0: float, y0: float, x1: float, y1: float, radius: float) -> None:
        self.ops.append(("addRoundRect", tuple(map(float, (x0, y0, x1, y1, radius)))))

    def to_skia(self, skia):
        p = skia.Path()
        for op, a in self.ops:
            if op == "addRoundRect":
                p.addRRect(skia.RRect.MakeRectXY(skia.Rect.MakeLTRB(*a[:4]), a[4], a[4]))
            else:
                getattr(p, op)(*a)
        p.setFillType(skia.PathFillType.kEvenOdd if self.fill_rule == EVENODD else skia.PathFillType.kWinding)
        return p

    def to_svg_data(self) -> str:
        d = []
        for op, a in self.ops:
            if op == "addCircle":  # clockwise, as skia's
                cx, cy, r = a
                d.append(f"M{cx + r!r} {cy!r}A{r!r} {r!r} 0 1 1 {cx - r!r} {cy!r}A{r!r} {r!r} 0 1 1 {cx + r!r} {cy!r}Z")
            elif op == "addRoundRect":
                x0, y0, x1, y1, r = a
                r = min(r, (x1 - x0) / 2, (y1 - y0) / 2)
                d.append(
                    f"M{x0 + r!r} {y0!r}H{x1 - r!r}A{r!r} {r!r} 0 0 1 {x1!r} {y0 + r!r}V{y1 - r!r}"
                    f"A{r!r} {r!r} 0 0 1 {x1 - r!r} {y1!r}H{x0 + r!r}A{r!r} {r!r} 0 0 1 {x0!r} {y1 - r!r}"
                    f"V{y0 + r!r}A{r!r} {r!r} 0 0 1 {x0 + r!r} {y0!r}Z"
                )
            else:
                d.append({"moveTo": "M", "lineTo": "L", "cubicTo": "C", "close": "Z"}[op] + " ".join(map(repr, a)))
        return "".join(d)


def _draw(path: Path, *, fill: bool, stroke: float | None, size: int = SIZE) -> np.ndarray:
    skia = raster.skia_or_none()
    if skia is None:  # no system OpenGL: resvg draws the path
        paint = f'fill="#000" fill-rule="{path.fill_rule}"' if fill else 'fill="none"'
        if stroke:
            paint += f' stroke="#000" stroke-width="{stroke!r}" stroke-linecap="round" stroke-linejoin="round"'
        svg = f'<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size}"><path {paint} d="{path.to_svg_data()}"/></svg>'
        return raster.render_svg_rgb_resvg(svg.encode(), size, size)[..., 0] < 128
    sk = path.to_skia(skia)
    surface = skia.Surface(size, size)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    if fill:
        canvas.drawPath(sk, skia.Paint(Color=skia.ColorBLACK, Style=skia.Paint.kFill_Style, AntiAlias=True))
    if stroke:
        paint = skia.Paint(
            Color=skia.ColorBLACK,
            Style=skia.Paint.kStroke_Style,
            StrokeWidth=stroke,
            StrokeCap=skia.Paint.kRound_Cap,
            StrokeJoin=skia.Paint.kRound_Join,
            AntiAlias=True,
        )
        canvas.drawPath(sk, paint)
    return surface.makeImageSnapshot().toarray()[..., 0] < 128


def masks(path: Path, stroke: float = STROKE, *, open_stroke: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(shape, painted)`` of a path in pixel units."""
    shape = np.zeros((SIZE, SIZE), bool) if open_stroke else _draw(path, fill=True, stroke=None)
    painted = _draw(path, fill=not open_stroke, stroke=stroke)
    return shape, painted


def render(vp: VectorPath, drawing: Drawing) -> np.ndarray:
    sk = Path()
    sk.setFillType(EVENODD)
    for sub in vp.subpaths:
        pix = drawing.canvas.to_pixels(sub.reshape(-1, 2)).reshape(sub.shape)
        sk.moveTo(*pix[0, 0])
        for seg in pix:
            sk.cubicTo(*seg[1], *seg[2], *seg[3])
        if vp.closed:
            sk.close()
    if vp.filled:  # an all-ink outline: painted by its fill alone
        return _draw(sk, fill=True, stroke=None, size=drawing.canvas.width)
    return _draw(sk, fill=vp.closed, stroke=drawing.stroke_width, size=drawing.canvas.width)


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def circle(cx: float, cy: float, r: float) -> Path:
    p = Path()
    p.addCircle(cx, cy, r)
    return p


def rect(x0: float, y0: float, x1: float, y1: float, radius: float = 0.0) -> Path:
    p = Path()
    p.addRoundRect(x0, y0, x1, y1, radius)
    return p


def polygon(points) -> Path:
    p = Path()
    p.moveTo(*points[0])
    for q in points[1:]:
        p.lineTo(*q)
    p.close()
    return p


def star(cx: float, cy: float, r_out: float, r_in: float, n: int = 5) -> Path:
    t = -np.pi / 2 + np.arange(2 * n) * np.pi / n
    r = np.where(np.arange(2 * n) % 2 == 0, r_out, r_in)
    return polygon([(float(cx + a * math.cos(b)), float(cy + a * math.sin(b))) for a, b in zip(r, t)])


def part(painted: np.ndarray, shape: np.ndarray | None = None, kind: str = "closed", outline=None) -> AmodalPart:
    return AmodalPart(id=1, visible=painted, amodal=painted, kind=kind, shape=shape, outline=outline)  # type: ignore[arg-type]


def pixel_subpaths(vp: VectorPath, drawing: Drawing) -> list[np.ndarray]:
    return [drawing.canvas.to_pixels(s.reshape(-1, 2)).reshape(s.shape) for s in vp.subpaths]


def check_well_formed(vp: VectorPath) -> None:
    assert vp.subpaths
    for sub in vp.subpaths:
        assert sub.ndim == 3 and sub.shape[1:] == (4, 2) and sub.dtype == np.float64
        assert np.all(np.isfinite(sub))
        bz.check_chain(sub, closed=vp.closed)  # shared end points, closure, no zero-length segment
    assert vp.stats["nodes"] == vp.node_count


def _radial_deviation(vp: VectorPath, d: Drawing, cx: float, cy: float, r: float) -> np.ndarray:
    pts = bz.evaluate(np.concatenate(pixel_subpaths(vp, d)), np.linspace(0, 1, 40)).reshape(-1, 2)
    return np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r


# -- closed parts -------------------------------------------------------------------------
@pytest.mark.parametrize("given_shape", [True, False], ids=["shape", "amodal"])
@skia_drawn
def test_disk_outline_follows_the_circle_and_restrokes_the_painted_disk(given_shape):
    cx, cy, r = 100.3, 99.6, 60.2
    shape, painted = masks(circle(cx, cy, r))
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted, shape if given_shape else None))
    check_well_formed(vp)
    assert vp.closed and len(vp.subpaths) == 1
    dev = _radial_deviation(vp, d, cx, cy, r)
    # Within the tolerance of the true circle, up to what the pixel grid leaves unknown.
    assert np.abs(dev).max() < TOLERANCE + GRID
    assert abs(dev.mean()) < 0.2
    # potrace, on the same mask, strays at least as far.
    potrace = PotraceVectorizer().vectorize(d, part(painted, shape if given_shape else None))
    assert np.abs(dev).max() <= np.abs(_radial_deviation(potrace, d, cx, cy, r)).max() + 0.05
    assert iou(render(vp, d), painted) > 0.98
    assert vp.node_count <= 6


def test_square_keeps_sharp_corners():
    shape, painted = masks(rect(50, 60, 150, 140))
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted))
    check_well_formed(vp)
    (sub,) = pixel_subpaths(vp, d)
    assert len(sub) == 4  # four straight sides
    for seg in sub:
        np.testing.assert_allclose(seg[1], seg[0] + (seg[3] - seg[0]) / 3, atol=1e-9)
    corners = sorted(map(tuple, sub[:, 0].tolist()))
    np.testing.assert_allclose(corners, [(50, 60), (50, 140), (150, 60), (150, 140)], atol=0.3)
    assert vp.stats["corners"] == 4
    assert iou(render(vp, d), painted) > 0.99


def test_rotated_rectangle_and_star_have_straight_sides():
    c, s = math.cos(math.radians(20)), math.sin(math.radians(20))
    corners = [(100 + x * c - y * s, 100 + x * s + y * c) for x, y in [(-70, -35), (70, -35), (70, 35), (-70, 35)]]
    shape, painted = masks(polygon(corners))
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted, shape))
    (sub,) = pixel_subpaths(vp, d)
    assert len(sub) == 4
    got = np.array(sorted(map(tuple, sub[:, 0].tolist())))
    np.testing.assert_allclose(got, np.array(sorted(corners)), atol=0.35)
    shape, painted = masks(star(100, 100, 90, 40))
    vp = FitVectorizer().vectorize(d, part(painted, shape))
    assert vp.node_count == 10 and vp.stats["corners"] == 10
    assert iou(render(vp, d), painted) > 0.98


def test_ring_gives_an_outer_subpath_and_a_hole():
    ring = circle(100.2, 99.7, 70)
    ring.addCircle(100.2, 99.7, 40)
    ring.setFillType(EVENODD)
    shape, painted = masks(ring)
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted))
    check_well_formed(vp)
    assert len(vp.subpaths) == 2
    outer, hole = pixel_subpaths(vp, d)
    for sub, r in ((outer, 70), (hole, 40)):
        pts = bz.evaluate(sub, np.linspace(0, 1, 20)).reshape(-1, 2)
        assert np.abs(np.hypot(pts[:, 0] - 100.2, pts[:, 1] - 99.7) - r).max() < TOLERANCE + GRID
    # Outer clockwise on screen, the hole the other way (either is fine for even-odd).
    area = lambda sub: 0.5 * np.sum(sub[:, 0, 0] * sub[:, 3, 1] - sub[:, 3, 0] * sub[:, 0, 1])  # noqa: E731
    assert area(outer) > 0 > area(hole)
    assert iou(render(vp, d), painted) > 0.98


def short_bar() -> np.ndarray:
    """The painted region of a stroke from (40, 90) to (160, 110): a bar one stroke wide."""
    line = Path()
    line.moveTo(40, 90)
    line.lineTo(160, 110)
    return masks(line, open_stroke=True)[1]


def test_thin_part_is_its_filled_ink_outline():
    # A closed part so thin that it is all ink: a short bar as wide as the stroke.
    painted = short_bar()
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted, kind="thin"))
    check_well_formed(vp)
    assert vp.closed and vp.filled and vp.stats["source"] == "ink outline"
    assert iou(render(vp, d), painted) > 0.94  # a 6 px bar: a pixel off is 15 % of its width
    (sub,) = pixel_subpaths(vp, d)
    # The outline is the ink's own edge (not a centre line half a stroke inside it).
    cols = np.flatnonzero(painted.any(axis=0))
    xs = sub[:, [0, 3]].reshape(-1, 2)[:, 0]
    assert xs.max() - xs.min() == pytest.approx(cols.max() + 1 - cols.min(), abs=2.0)


def test_solid_blob_with_a_hole_keeps_the_hole():
    # All ink, many stroke widths thick (a solid glyph's ring): a stroked centre line
    # could not paint it; its outline and its hole, filled, do.
    blob = Path()
    blob.addCircle(100, 100, 70)
    blob.addCircle(100, 100, 25)
    blob.setFillType(EVENODD)
    painted = _draw(blob, fill=True, stroke=None)
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted, kind="thin"))
    check_well_formed(vp)
    assert vp.filled and len(vp.subpaths) == 2
    drawn = render(vp, d)
    assert iou(drawn, painted) > 0.98
    assert not drawn[100, 100]


def test_ink_rings_are_centre_lines_that_enclose_nothing():
    painted = short_bar()
    d = make_drawing()
    vp = FitVectorizer().ink_rings(d, painted)
    check_well_formed(vp)
    assert vp.closed and not vp.filled and vp.stats["thin_rings"] >= 1
    assert iou(render(vp, d), painted) > 0.95
    (sub,) = pixel_subpaths(vp, d)
    assert sub[:, [0, 3]].reshape(-1, 2)[:, 0].min() == pytest.approx(40, abs=0.8)


# -- open strokes ---------------------------------------------------------------------------
def test_open_stroke_gives_an_open_centre_line():
    stroke = Path()
    stroke.moveTo(30, 40)
    stroke.lineTo(150, 50)
    stroke.lineTo(160, 170)
    _, painted = masks(stroke, open_stroke=True)
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted, kind="open"))
    check_well_formed(vp)
    assert not vp.closed and len(vp.subpaths) == 1
    (sub,) = pixel_subpaths(vp, d)
    ends = sorted([tuple(sub[0, 0]), tuple(sub[-1, 3])])
    np.testing.assert_allclose(ends, [(30, 40), (160, 170)], atol=0.8)
    assert len(sub) <= 3  # two sides (and at most one extra piece)
    assert iou(render(vp, d), painted) > 0.95


def test_a_thick_stroke_cut_on_a_slant_keeps_its_centre_line_straight():
    # A bar 23 px wide cut flat at the top and bottom, across it on a slant (a digit 9's
    # tail): the skeleton's ends run off to the cut's acute corners, and drawn with round
    # caps those hooks curl over the paper (IoU 0.84, then drawn by its filled outline).
    bar = Path()
    bar.moveTo(120, 20)
    bar.lineTo(146, 20)
    bar.lineTo(66, 180)
    bar.lineTo(40, 180)
    bar.close()
    shape, _ = masks(bar, stroke=None)
    d = make_drawing(stroke=23.0)
    vp = FitVectorizer().vectorize(d, part(shape, kind="open"))
    check_well_formed(vp)
    assert not vp.filled and vp.stats["trimmed_ends"]
    assert vp.stats["centre_line_iou"] > 0.95
    (sub,) = pixel_subpaths(vp, d)
    for x, y in (sub[0, 0], sub[-1, 3]):
        assert abs(x - (133 - 0.5 * (y - 20))) < 2.0  # on the bar's axis, not in a corner
        assert 25 < y < 175


@pytest.mark.parametrize("width", [8.0, 16.0])
def test_an_arrow_drawn_as_ink_keeps_its_tip(width):
    # Three round-capped strokes ending together at the tip (icon sets that ship strokes
    # expanded to filled outlines, and bitmaps): the centre lines run out to the tip.
    arrow = Path()
    for a, b in (((30, 100), (160, 100)), ((110, 50), (160, 100)), ((110, 150), (160, 100))):
        arrow.moveTo(*a)
        arrow.lineTo(*b)
    _, painted = masks(arrow, stroke=width, open_stroke=True)
    d = make_drawing(stroke=width)
    vp = FitVectorizer().vectorize(d, part(painted, kind="open"))
    check_well_formed(vp)
    assert not vp.filled and vp.stats["sharpened_junctions"] == 1
    pts = np.vstack([s.reshape(-1, 2) for s in pixel_subpaths(vp, d)])
    assert np.hypot(*(pts - [160, 100]).T).min() < 1.5
    assert vp.stats["centre_line_iou"] > 0.98 and iou(render(vp, d), painted) > 0.98


# -- inputs given as outlines --------------------------------------------------------------
def test_given_outline_takes_precedence():
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    ring = np.stack([100 + 50 * np.cos(t), 100 + 30 * np.sin(t)], axis=1)
    _, painted = masks(circle(100, 100, 10))  # deliberately unrelated: the outline wins
    d = make_drawing()
    vp = FitVectorizer().vectorize(d, part(painted, outline=(ring,)))
    check_well_formed(vp)
    assert vp.stats["source"] == "outline"
    (sub,) = pixel_subpaths(vp, d)
    assert bz.fit_error(sub, ring) <= TOLERANCE + 1e-9
    assert len(sub) <= 6


def rounded_square_ring(x0: float, y0: float, x1: float, y1: float, r: float, step: float = 1.0) -> np.ndarray:
    """Points about ``step`` apart round a square whose corners are arcs of radius ``r``."""
    pts = []
    corners = [(x1 - r, y0 + r, -np.pi / 2), (x1 - r, y1 - r, 0.0), (x0 + r, y1 - r, np.pi / 2), (x0 + r, y0 + r, np.pi)]
    for k, (cx, cy, a0) in enumerate(corners):
        for a in np.linspace(a0, a0 + np.pi / 2, max(2, int(np.pi / 2 * r / step)), endpoint=False):
            pts.append((cx + r * np.cos(a), cy + r * np.sin(a)))
        nx, ny, _ = corners[(k + 1) % 4]
        ex, ey = cx + r * np.cos(a0 + np.pi / 2), cy + r * np.sin(a0 + np.pi / 2)
        sx, sy = nx + r * np.cos(a0 + np.pi / 2), ny + r * np.sin(a0 + np.pi / 2)
        n = max(2, int(np.hypot(sx - ex, sy - ey) / step))
        for t in np.linspace(0, 1, n, endpoint=False):
            pts.append((ex + t * (sx - ex), ey + t * (sy - ey)))
    return np.array(pts)


def test_outline_corners_rounded_by_half_the_stroke_come_back_sharp():
    # A completed outline is the face boundary moved out by w / 2: a square centre line
    # arrives with corners rounded to radius w / 2. The fit restores the four corners.
    ring = rounded_square_ring(40, 50, 160, 150, STROKE / 2.0)
    d = make_drawing()
    _, painted = masks(rect(40, 50, 160, 150))
    vp = FitVectorizer().vectorize(d, part(painted, outline=(ring,)))
    check_well_formed(vp)
    (sub,) = pixel_subpaths(vp, d)
    assert len(sub) == 4
    np.testing.assert_allclose(np.sort(sub[:, 0, 0]), [40, 40, 160, 160], atol=0.3)
    np.testing.assert_allclose(np.sort(sub[:, 0, 1]), [50, 50, 150, 150], atol=0.3)


def test_outline_rounded_by_half_the_stroke_stays_round_where_the_ink_is_round():
    # The same ring, but the drawing's outline itself was rounded by w / 2 (its ink's
    # corners are arcs of radius w, not round joins of radius w / 2 on a sharp corner):
    # sharpened corners would stroke past the ink, so the arcs stay. (At 6 px the two differ
    # by a pixel, within the test's slack: a stroke of 24.)
    ring = rounded_square_ring(40, 50, 160, 150, 12.0)
    d = make_drawing(stroke=24.0)
    _, painted = masks(rect(40, 50, 160, 150, radius=12.0), stroke=24.0)
    vp = FitVectorizer().vectorize(d, part(painted, outline=(ring,)))
    check_well_formed(vp)
    assert vp.stats["corners"] == 0
    drawn = render(vp, d)
    assert np.count_nonzero(drawn & ~painted) < 0.002 * np.count_nonzero(painted)
    # ... where sharpening them (no ink to check against) paints past it at each corner.
    sharp = FitVectorizer().vectorize(d, part(painted | ~painted, outline=(ring,)))
    assert sharp.stats["corners"] == 4
    assert np.count_nonzero(render(sharp, d) & ~painted) > 4 * np.count_nonzero(drawn & ~painted)


def test_outline_with_really_round_corners_keeps_them():
    ring = rounded_square_ring(40, 50, 160, 150, 25.0)
    d = make_drawing()
    _, painted = masks(rect(40, 50, 160, 150, radius=25.0))
    vp = FitVectorizer().vectorize(d, part(painted, outline=(ring,)))
    (sub,) = pixel_subpaths(vp, d)
    assert vp.stats["corners"] == 0
    assert bz.fit_error(sub, ring) <= TOLERANCE + 1e-9


def test_merging_fitted_neighbours_saves_nodes_within_its_tolerance():
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    wobble = 1.0 + 0.08 * np.sin(3 * t)
    ring = np.stack([100 + 70 * wobble * np.cos(t), 100 + 45 * wobble * np.sin(t)], axis=1)
    ring += np.random.default_rng(0).normal(scale=0.15, size=ring.shape)
    d = make_drawing()
    _, painted = masks(circle(100, 100, 10))
    plain = FitVectorizer(merge_tolerance=0.0).vectorize(d, part(painted, outline=(ring,)))
    merged = FitVectorizer(merge_tolerance=0.4).vectorize(d, part(painted, outline=(ring,)))
    check_well_formed(merged)
    assert merged.node_count < plain.node_count
    (sub,) = pixel_subpaths(merged, d)
    assert bz.fit_error(sub, ring) <= TOLERANCE + 0.4 + 0.15 * 3
    with pytest.raises(ValueError, match="merge_tolerance"):
        FitVectorizer(merge_tolerance=-1.0)


def test_compaction_moves_knots_of_a_finely_cut_circle():
    """Twelve arcs of 30 degrees: pairwise merging stops at six (two 120-degree cubics would
    turn too far); moving the knots gives one cubic per quarter."""
    h = 4.0 / 3.0 * np.tan(np.radians(30.0) / 4.0) * 60.0
    arcs = []
    for i in range(12):
        a0, a1 = np.radians(30.0 * i), np.radians(30.0 * (i + 1))
        p0, p3 = np.array([np.cos(a0), np.sin(a0)]) * 60.0, np.array([np.cos(a1), np.sin(a1)]) * 60.0
        t0, t3 = np.array([-np.sin(a0), np.cos(a0)]), np.array([-np.sin(a1), np.cos(a1)])
        arcs.append([p0, p0 + h * t0, p3 - h * t3, p3])
    fine = np.array(arcs) + 100.0
    fine[1:, 0] = fine[:-1, 3]
    fine[-1, 3] = fine[0, 0]
    out = FitVectorizer(merge_tolerance=0.5)._compact(fine, closed=True)
    assert len(out) == 4
    dense = bz.evaluate(fine, np.linspace(0, 1, 21)).reshape(-1, 2)
    assert bz.point_distance(out, dense).max() <= 0.5
    np.testing.assert_array_equal(FitVectorizer(merge_tolerance=0.0)._compact(fine, closed=True), fine)
    # The same loop as an open centre line (a skeleton edge from a node back to it) keeps
    # its ends at the node, so that a tour through the node still closes.
    edge = fine[[3, 4, 5, 6, 7, 8, 9, 10, 11, 0, 1, 2]]  # starts at 90 degrees, not at a knot of the fit
    out = FitVectorizer(merge_tolerance=0.5)._compact(edge, closed=False)
    assert len(out) < len(edge)
    np.testing.assert_array_equal(out[0, 0], edge[0, 0])
    np.testing.assert_array_equal(out[-1, 3], edge[-1, 3])


# -- coordinates -----------------------------------------------------------------------------
def test_user_units_follow_the_canvas_mapping():
    shape, painted = masks(rect(50, 60, 150, 140, 20))
    pixel = FitVectorizer().vectorize(make_drawing(), part(painted))
    scaled = make_drawing(scale=0.12, offset=(-3.0, 7.5))
    user = FitVectorizer().vectorize(scaled, part(painted))
    assert user.node_count == pixel.node_count
    for a, b in zip(pixel.subpaths, user.subpaths):
        np.testing.assert_allclose(b, a * 0.12 + np.array([-3.0, 7.5]), atol=1e-9)
    check_well_formed(user)
    box = bz.bounding_box(np.concatenate(user.subpaths))
    np.testing.assert_allclose(box[:, 0].min(axis=0), [-3.0 + 0.12 * 50, 7.5 + 0.12 * 60], atol=0.12 * 0.5)
    np.testing.assert_allclose(box[:, 1].max(axis=0), [-3.0 + 0.12 * 150, 7.5 + 0.12 * 140], atol=0.12 * 0.5)


# -- against potrace -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "make",
    [
        lambda: circle(100.3, 99.6, 70),
        lambda: rect(30, 50, 170, 150, 25),
        lambda: star(100, 100, 90, 40),
        lambda: rect(40, 40, 160, 160),
    ],
    ids=["disk", "rounded-rect", "star", "square"],
)
def test_fit_needs_no_more_nodes_than_potrace(make):
    shape, painted = masks(make())
    d = make_drawing()
    fit = FitVectorizer(compare_potrace=True).vectorize(d, part(painted, shape))
    assert fit.stats["potrace_nodes"] == potrace_node_count(shape)
    assert fit.node_count <= fit.stats["potrace_nodes"]
    assert iou(render(fit, d), painted) > 0.98


def test_potrace_backend_traces_the_shape():
    shape, painted = masks(rect(40, 50, 160, 150))
    d = make_drawing(scale=0.5, offset=(10.0, 0.0))
    vp = PotraceVectorizer().vectorize(d, part(painted, shape))
    check_well_formed(vp)
    assert vp.stats["backend"] == "potrace"
    assert vp.node_count == 8  # potrace: four corners, each two straight cubics
    pts = np.concatenate(vp.subpaths).reshape(-1, 2)
    np.testing.assert_allclose(pts.min(axis=0), [10 + 0.5 * 40, 0.5 * 50], atol=0.01)
    np.testing.assert_allclose(pts.max(axis=0), [10 + 0.5 * 160, 0.5 * 150], atol=0.01)
    assert iou(render(vp, d), painted) > 0.98
    # Open strokes have nothing to trace: the fit backend's centre line stands in.
    line = Path()
    line.moveTo(30, 30)
    line.lineTo(170, 60)
    _, painted = masks(line, open_stroke=True)
    vp = PotraceVectorizer().vectorize(make_drawing(), part(painted, kind="open"))
    assert not vp.closed and "fallback" in vp.stats["backend"]


def _circle_in(n: int, cx: float, cy: float, r: float, drawing: Drawing) -> VectorPath:
    """A circle in user units cut into ``n`` exact arcs (more nodes than it needs)."""
    k = 4.0 / 3.0 * math.tan(math.pi / (2 * n)) * r
    segs = []
    for i in range(n):
        a, b = 2 * math.pi * i / n, 2 * math.pi * (i + 1) / n
        p0, p3 = np.array([math.cos(a), math.sin(a)]), np.array([math.cos(b), math.sin(b)])
        t0, t3 = np.array([-math.sin(a), math.cos(a)]), np.array([-math.sin(b), math.cos(b)])
        segs.append([cx + r * p0, cx + r * p0 + k * t0, cx + r * p3 - k * t3, cx + r * p3])
    pix = np.array(segs)
    pix[:, :, 1] += cy - cx
    user = drawing.canvas.to_user(pix.reshape(-1, 2)).reshape(pix.shape)
    return VectorPath((user,), True, {"nodes": n, "source": "input curves", "reused_share": 1.0})


def test_boundary_edges_count_the_outline_in_pixels():
    m = np.zeros((10, 10), bool)
    m[2:5, 3:8] = True  # 3 x 5: 16 edges
    m[7, 7] = True  # a lone pixel: 4
    assert boundary_edges(m) == 20
    assert boundary_edges(np.ones((3, 3), bool)) == 12  # the frame counts as outside
    assert boundary_edges(np.zeros((4, 4), bool)) == 0


def _polygon_in(n: int, cx: float, cy: float, r: float, drawing: Drawing) -> VectorPath:
    """A regular ``n``-gon of straight cubics round ``(cx, cy)`` (pixels), in user units."""
    ang = 2 * math.pi * np.arange(n + 1) / n
    pts = np.stack([cx + r * np.cos(ang), cy + r * np.sin(ang)], axis=1)
    pix = np.array([bz.line_cubic(pts[i], pts[i + 1]) for i in range(n)])
    user = drawing.canvas.to_user(pix.reshape(-1, 2)).reshape(pix.shape)
    return VectorPath((user,), True, {"nodes": n, "source": "input curves", "reused_share": 1.0})


def test_node_cap_redraws_small_parts_with_no_more_nodes_than_potrace():
    d = make_drawing(scale=0.5, offset=(10.0, 0.0))
    shape, painted = masks(circle(60.3, 70.6, 14))
    p = part(painted, shape)
    budget = potrace_node_count(shape)
    # Too many arcs: the part's own rings, refitted within the first tolerance, suffice.
    many = _circle_in(budget + 4, 60.3, 70.6, 14, d)
    assert iou(render(many, d), painted) > 0.97
    refit = cap_nodes(d, p, many, max_perimeter=500)
    check_well_formed(refit)
    assert refit.node_count <= budget == refit.stats["potrace_nodes"]
    assert refit.stats["refit_px"] == CAP_REFIT_TOLERANCES[0]
    assert refit.stats["capped_from"] == {"nodes": budget + 4, "source": "input curves"}
    assert refit.stats["source"] == "input curves" and refit.stats["reused_share"] == 1.0
    assert iou(render(refit, d), render(many, d)) > 0.99
    # Straight sides the refit cannot join: potrace's own outline, in user units.
    gon = _polygon_in(24, 60.3, 70.6, 14, d)
    traced = cap_nodes(d, p, gon, max_perimeter=500)
    check_well_formed(traced)
    assert traced.node_count == budget == traced.stats["potrace_nodes"]
    assert traced.stats["source"] == "potrace" and traced.stats["reused_share"] == 0.0
    assert "refit_px" not in traced.stats
    assert iou(render(traced, d), painted) > 0.96  # potrace is looser than the arcs
    # A path with no more nodes than potrace's is kept, and told potrace's count.
    few = _circle_in(4, 60.3, 70.6, 14, d)
    kept = cap_nodes(d, p, few, max_perimeter=500)
    assert kept.subpaths[0] is few.subpaths[0] and kept.stats["potrace_nodes"] == budget
    # Parts over the perimeter limit are traced only when their paths are dense; open
    # paths, filled paths and parts without a shape are not traced.
    assert boundary_edges(shape) > 50
    assert cap_nodes(d, p, many, max_perimeter=50).node_count <= budget  # 10 nodes on ~110 edges
    assert cap_nodes(d, p, many, max_perimeter=50, min_density=0.5) is many
    # With no limit (the default), every part is traced, however sparse its path.
    assert cap_nodes(d, p, many, max_perimeter=math.inf, min_density=0.5).node_count <= budget
    open_ = VectorPath(many.subpaths, False, many.stats)
    assert cap_nodes(d, p, open_, max_perimeter=500) is open_
    filled = VectorPath(many.subpaths, True, many.stats, filled=True)
    assert cap_nodes(d, p, filled, max_perimeter=500) is filled
    assert cap_nodes(d, part(painted), many, max_perimeter=500) is many


# -- construction -----------------------------------------------------------------------------
def test_registry_builds_both_backends_and_options_are_checked():
    assert isinstance(registry.create("vectorize", "fit", tolerance=0.2), FitVectorizer)
    assert isinstance(registry.create("vectorize", "potrace", tolerance=0.2), PotraceVectorizer)
    with pytest.raises(ValueError, match="unknown FitVectorizer options"):
        FitVectorizer(0.35, corner_angel=40)
    with pytest.raises(ValueError, match="tolerance"):
        FitVectorizer(-1.0)
    d = make_drawing()
    with pytest.raises(ValueError, match="part.amodal must be bool"):
        FitVectorizer().vectorize(d, part(np.zeros((10, 10), bool)))


def test_stroke_fit_is_the_iou_of_the_stroked_centre_line_and_the_ink():
    painted = short_bar()
    chain = np.array([[[40.0, 90.0], [80.0, 96.67], [120.0, 103.33], [160.0, 110.0]]])
    assert stroke_fit([chain], np.zeros(2), painted, STROKE) > 0.9
    half = np.array([[[40.0, 90.0], [60.0, 93.33], [80.0, 96.67], [100.0, 100.0]]])
    assert 0.4 < stroke_fit([half], np.zeros(2), painted, STROKE) < 0.6  # half the bar, round cap


def test_a_bitmap_lines_round_ends_do_not_curl_past_its_tips():
    """A line whose edges fall on pixel edges of a 256 px bitmap (y = 9 of 24 units): the
    thinned skeleton curls into one round cap, and stroked that curl painted 10 px (at 512)
    past the tip. Both ends now stop at the caps' centres."""
    from tests.conftest import bitmap_decomposed

    icon, _, _ = bitmap_decomposed(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round"><path d="M5 9h14"/></svg>'
    )
    (layer,) = icon.layers
    xs = np.sort(layer.path.subpaths[0].reshape(-1, 2)[[0, -1], 0]) * 24 / 256
    np.testing.assert_allclose(xs, [5.0, 19.0], atol=0.1)  # 4.57 before


def test_a_wide_bitmap_strokes_corner_is_rebuilt_from_its_sides():
    """A chevron 2 units wide on 24 as a 256 px bitmap: on the canvas its stroke is 43 px
    wide, and thinning rounds the corner's centre line over about that, so the stroked tip
    fell 14 px short (IoU with the ink 0.975). The corner is now found over the stroke's
    width and rebuilt where the ink holds its round join; a round arc of the same width
    (a circle) stays round."""
    from tests.conftest import bitmap_decomposed, iou

    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round">%s</svg>'
    )
    icon, drawn, ink = bitmap_decomposed(svg % b'<path d="M4 17l6-6l-6-6"/>')
    (layer,) = icon.layers
    pts = layer.path.subpaths[0].reshape(-1, 2) * 24 / 256
    assert np.min(np.hypot(pts[:, 0] - 10.0, pts[:, 1] - 11.0)) < 0.1  # the apex itself
    assert iou(drawn, ink) > 0.985
    icon, drawn, ink = bitmap_decomposed(svg % b'<path d="M6 16a4 4 0 1 1 8 0"/>')
    assert iou(drawn, ink) > 0.97


def test_an_arrow_tip_in_a_bitmap_is_moved_out_to_where_its_head_strokes_cross():
    """An arrow as a 256 px bitmap (strokes 43 px wide on the canvas): thinning puts the
    junction of shaft and head short of the tip and bends the head strokes toward it over
    most of a stroke width; read from there, their lines crossed 0.35 units short of the
    tip (IoU 0.958 for the up-and-down pair of arrows)."""
    from tests.conftest import bitmap_decomposed, iou

    icon, drawn, ink = bitmap_decomposed(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round"><path d="M3 8l4-4l4 4M7 4v16"/></svg>'
    )
    pts = np.concatenate([s.reshape(-1, 2) for layer in icon.layers for s in layer.path.subpaths]) * 24 / 256
    assert np.min(np.hypot(pts[:, 0] - 7.0, pts[:, 1] - 4.0)) < 0.1
    assert iou(drawn, ink) > 0.975


def test_wide_corners_of_a_centre_line_with_a_repeated_vertex():
    """Rebuilding a centre line's narrow corners can leave a vertex twice in a row (carbon's
    visual-recognition as a 173 px PNG): looking for its wide corners then raised."""
    from semlayer.backends.vectorize import FitVectorizer

    t = np.linspace(-1.0, 1.0, 161)
    pts = np.stack([100.0 + 80.0 * t, 150.0 - 80.0 * np.sqrt(t * t + 0.01)], axis=1)  # a rounded V
    pts = np.insert(pts, 40, pts[40], axis=0)
    support = np.ones((300, 300), bool)
    out, corners = FitVectorizer()._sharpen_wide(pts, np.array([40], dtype=int), False, 30.0, support)
    assert np.all(np.any(np.diff(out, axis=0) != 0, axis=1))
    assert len(corners) >= 1 and np.all(corners < len(out))


@skia_drawn
def test_a_page_outline_meeting_its_dog_ear_in_a_bitmap_has_no_spurs_poking_out():
    """A page whose outline meets its dog-ear, as a 173 px bitmap (strokes 29 px wide on the
    canvas): at the two junctions the outline's share of the ink thinned to a leg about a
    stroke width long into the dog-ear's stroke, whose round cap painted past the ink
    (fidelity 0.973). Each open stroke is now also drawn without such legs, which wins
    where it draws the stroke's ink better."""
    from tests.conftest import bitmap_decomposed, iou

    icon, drawn, ink = bitmap_decomposed(
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round">'
        b'<path d="M5 21h13a2 2 0 0 0 2-2V8l-5-5H7a2 2 0 0 0-2 2v4"/><path d="M15 3v3a2 2 0 0 0 2 2h3"/></svg>',
        px=173,
    )
    opened = [layer for layer in icon.layers if layer.part.kind == "open"]
    assert opened and all(layer.path.stats.get("dropped_spurs") for layer in opened)
    assert iou(drawn, ink) > 0.978


def test_only_short_legs_to_free_ends_are_spurs():
    from semlayer.backends.vectorize import _without_spurs
    from semlayer.geometry.skeleton import SkeletonGraph

    line = lambda p, q: np.array([p, q], dtype=float)  # noqa: E731
    nodes = np.array([[0.0, 0.0], [100.0, 0.0], [50.0, 0.0], [50.0, 10.0], [50.0, -60.0]])
    graph = SkeletonGraph(nodes, (
        (0, 2, line(nodes[0], nodes[2])), (2, 1, line(nodes[2], nodes[1])),
        (2, 3, line(nodes[2], nodes[3])),  # 10 px from the junction to a free end
    ))
    bare, dropped = _without_spurs(graph, 15.0)
    assert dropped == 1 and [(a, b) for a, b, _ in bare.edges] == [(0, 2), (2, 1)]
    assert _without_spurs(graph, 9.0)[1] == 0  # longer than the limit: a leg of its own
    # Three legs of one junction, all ending free: only the shortest goes (the junction
    # is then a joint of the other two).
    star = SkeletonGraph(nodes, (
        (0, 2, line(nodes[0], nodes[2])), (2, 4, line(nodes[2], nodes[4])), (2, 3, line(nodes[2], nodes[3])),
    ))
    bare, dropped = _without_spurs(star, 100.0)
    assert dropped == 1 and [(a, b) for a, b, _ in bare.edges] == [(0, 2), (2, 4)]
    # A plain line has no junction, hence no spur.
    assert _without_spurs(SkeletonGraph(nodes[:2], ((0, 1, line(nodes[0], nodes[1])),)), 1e9)[1] == 0


LINE_ICON = (
    b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
    b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round">%s</svg>'
)


def test_a_grid_in_a_small_bitmap_keeps_its_cells_corners_sharp():
    """A table (a rounded square cut into six cells) as a 24 px bitmap, upsampled 21 times:
    the upsampling rounds each cell's corners over most of a bitmap pixel beyond the half
    stroke that the outline's offset adds, and the turn, measured over one corner window,
    came out near 64 degrees for a right angle, so the sharpening cut too little of the arc.
    Where the cells meet the frame their round corners left notches in its edge (fidelity
    0.962)."""
    from tests.conftest import bitmap_decomposed, iou

    icon, drawn, ink = bitmap_decomposed(
        LINE_ICON % b'<path d="M12 3v18"/><rect width="18" height="18" x="3" y="3" rx="2"/><path d="M3 9h18M3 15h18"/>',
        px=24,
    )
    assert len(icon.layers) == 6
    assert iou(drawn, ink) > 0.975


@skia_drawn
def test_a_junction_whose_third_leg_is_short_is_moved_to_where_the_legs_cross():
    """A K as a 24 px bitmap: its upper arm runs on past the lower arm's junction to the
    stem for less than two stroke widths, too short a leg to read, so the stem's junction
    stayed where thinning puts it, in the arm's bend, and the stem bent toward it (fidelity
    0.971)."""
    from tests.conftest import bitmap_decomposed, iou

    icon, drawn, ink = bitmap_decomposed(LINE_ICON % b'<path d="M17 4L6 15m0 5V4m3 8l8 8"/>', px=24)
    assert iou(drawn, ink) > 0.978
