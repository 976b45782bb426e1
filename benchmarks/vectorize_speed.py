"""Speed and node counts of the ``fit`` and ``potrace`` vectorizers on synthetic 512 px masks.

Run: ``python benchmarks/vectorize_speed.py [--repeat N] [--no-potrace]``. Prints one line
per mask (ms per part for each backend, node counts, IoU of the re-stroked path against the
painted region) and a summary. Parts are given as painted (amodal) regions with a 6 px
stroke, so ``fit`` also derives each shape by erosion, as in the pipeline. The potrace column
uses potracecffi when installed, else the pure-Python potracer through
``semlayer.backends.fastpotrace`` (pure Python and numpy, far slower than potracecffi). Masks
are rendered with skia (fill plus round stroke) from exact shapes.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from semlayer.backends.vectorize import FitVectorizer, PotraceVectorizer
from semlayer.types import AmodalPart, Canvas, Drawing, SourceIcon, VectorPath

SIZE = 512
STROKE = 6.0


def _circle_path(cx: float, cy: float, r: float, sk=None):
    import skia

    path = sk if sk is not None else skia.Path()
    path.addCircle(cx, cy, r)
    return path


def circle(cx: float, cy: float, r: float):
    return _circle_path(cx, cy, r)


def ring(cx: float, cy: float, r_out: float, r_in: float):
    import skia

    path = skia.Path()
    path.setFillType(skia.PathFillType.kEvenOdd)
    path.addCircle(cx, cy, r_out)
    path.addCircle(cx, cy, r_in)
    return path


def rounded_rect(cx: float, cy: float, hw: float, hh: float, radius: float, angle: float = 0.0):
    import skia

    path = skia.Path()
    path.addRRect(skia.RRect.MakeRectXY(skia.Rect.MakeLTRB(cx - hw, cy - hh, cx + hw, cy + hh), radius, radius))
    if angle:
        path.transform(skia.Matrix.RotateDeg(angle, skia.Point(cx, cy)))
    return path


def star(cx: float, cy: float, r_out: float, r_in: float, points: int = 5, angle: float = 0.0):
    import skia

    t = np.radians(angle) - np.pi / 2 + np.arange(2 * points) * np.pi / points
    r = np.where(np.arange(2 * points) % 2 == 0, r_out, r_in)
    path = skia.Path()
    path.moveTo(float(cx + r[0] * np.cos(t[0])), float(cy + r[0] * np.sin(t[0])))
    for k in range(1, 2 * points):
        path.lineTo(float(cx + r[k] * np.cos(t[k])), float(cy + r[k] * np.sin(t[k])))
    path.close()
    return path


CASES = {
    "circle r=40": lambda: circle(200.3, 180.7, 40.0),
    "circle r=150": lambda: circle(256.2, 255.7, 150.0),
    "circle r=8 (eye)": lambda: circle(100.4, 120.2, 8.0),
    "rounded rect": lambda: rounded_rect(256, 256, 180, 110, 30),
    "rounded rect 15deg": lambda: rounded_rect(256, 256, 150, 80, 20, 15),
    "square": lambda: rounded_rect(256, 256, 120, 120, 0),
    "star 5": lambda: star(256, 256, 200, 85),
    "star 8 rotated": lambda: star(256, 256, 160, 100, 8, 7),
    "ring": lambda: ring(256.3, 255.6, 170, 120),
    "ring thin (2 px face)": lambda: ring(256.3, 255.6, 100, 92),
}


def rasterize_path(path, stroke_width: float, *, size: int = SIZE) -> tuple[np.ndarray, np.ndarray]:
    """``(shape, painted)`` bool masks of a skia path in pixel units: its fill, and its fill
    plus a round stroke of ``stroke_width`` (what an SVG element with that stroke paints),
    both at 50% anti-aliased coverage."""
    import skia

    def draw(stroke: bool) -> np.ndarray:
        surface = skia.Surface(size, size)
        canvas = surface.getCanvas()
        canvas.clear(skia.ColorWHITE)
        canvas.drawPath(path, skia.Paint(Color=skia.ColorBLACK, Style=skia.Paint.kFill_Style, AntiAlias=True))
        if stroke:
            paint = skia.Paint(
                Color=skia.ColorBLACK,
                Style=skia.Paint.kStroke_Style,
                StrokeWidth=stroke_width,
                StrokeCap=skia.Paint.kRound_Cap,
                StrokeJoin=skia.Paint.kRound_Join,
                AntiAlias=True,
            )
            canvas.drawPath(path, paint)
        return surface.makeImageSnapshot().toarray()[..., 0] < 128

    return draw(False), draw(True)


def make_drawing() -> Drawing:
    canvas = Canvas(SIZE, SIZE, (0.0, 0.0, 24.0, 24.0), 24.0 / SIZE, (0.0, 0.0))
    z = np.zeros((SIZE, SIZE), np.float32)
    return Drawing(
        coverage=z,
        ink=z > 0.5,
        canvas=canvas,
        stroke_width=STROKE,
        source=SourceIcon(kind="raster", view_box=canvas.view_box),
    )


def render(path: VectorPath, drawing: Drawing) -> np.ndarray:
    """Fill (even-odd) plus round stroke of ``path`` on the drawing's pixel grid, bool."""
    import skia

    h, w = drawing.shape
    surface = skia.Surface(w, h)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    sk = skia.Path()
    sk.setFillType(skia.PathFillType.kEvenOdd)
    for sub in path.subpaths:
        pix = drawing.canvas.to_pixels(sub.reshape(-1, 2)).reshape(sub.shape)
        sk.moveTo(*pix[0, 0])
        for seg in pix:
            sk.cubicTo(*seg[1], *seg[2], *seg[3])
        if path.closed:
            sk.close()
    if path.closed:
        canvas.drawPath(sk, skia.Paint(Color=skia.ColorBLACK, Style=skia.Paint.kFill_Style, AntiAlias=True))
    stroke = skia.Paint(
        Color=skia.ColorBLACK,
        Style=skia.Paint.kStroke_Style,
        StrokeWidth=drawing.stroke_width,
        StrokeCap=skia.Paint.kRound_Cap,
        StrokeJoin=skia.Paint.kRound_Join,
        AntiAlias=True,
    )
    canvas.drawPath(sk, stroke)
    return surface.makeImageSnapshot().toarray()[..., 0] < 128


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def _time(fn, repeat: int) -> tuple[float, object]:
    """Best of ``repeat`` runs, in CPU milliseconds of this process (steadier than wall
    time on a shared machine; the work is single-threaded, so the two agree when idle)."""
    out = fn()
    best = math.inf
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best * 1e3, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per mask (best is shown)")
    ap.add_argument("--no-potrace", action="store_true", help="skip the potrace backend")
    args = ap.parse_args(argv)
    drawing = make_drawing()
    fit = FitVectorizer()
    pot = PotraceVectorizer()
    try:
        import potracecffi  # type: ignore[import-not-found]  # noqa: F401

        pot_name = "potracecffi"
    except ImportError:
        pot_name = "potracer (pure Python)"
    print(f"{SIZE}x{SIZE}, stroke {STROKE} px, fit tolerance {fit.tolerance} px, potrace = {pot_name}")
    print(f"{'mask':24s} {'fit ms':>7s} {'nodes':>5s} {'IoU':>6s} | {'potrace ms':>10s} {'nodes':>5s} {'IoU':>6s}")
    fit_ms, fit_nodes, pot_nodes = [], [], []
    for name, make in CASES.items():
        _, painted = rasterize_path(make(), STROKE)
        part = AmodalPart(id=1, visible=painted, amodal=painted)
        ms, path = _time(lambda: fit.vectorize(drawing, part), args.repeat)
        iou = _iou(render(path, drawing), painted)  # type: ignore[arg-type]
        fit_ms.append(ms)
        fit_nodes.append(path.node_count)  # type: ignore[union-attr]
        line = f"{name:24s} {ms:7.2f} {path.node_count:5d} {iou:6.3f} |"  # type: ignore[union-attr]
        if not args.no_potrace:
            pms, ppath = _time(lambda: pot.vectorize(drawing, part), 1)
            piou = _iou(render(ppath, drawing), painted)  # type: ignore[arg-type]
            pot_nodes.append(ppath.node_count)  # type: ignore[union-attr]
            line += f" {pms:10.1f} {ppath.node_count:5d} {piou:6.3f}"  # type: ignore[union-attr]
        print(line)
    print(
        f"fit: median {statistics.median(fit_ms):.2f} ms/part, max {max(fit_ms):.2f} ms, "
        f"6 median parts ~{6 * statistics.median(fit_ms):.1f} ms/icon; nodes {sum(fit_nodes)}"
        + (f" vs potrace {sum(pot_nodes)}" if pot_nodes else "")
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
