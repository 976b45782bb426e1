"""The ``reuse`` vectorizer end to end: a circle behind a square, flattened and stroked."""

from __future__ import annotations

import math

import numpy as np
import pytest

from semlayer import registry
from semlayer.backends.reuse import ReuseVectorizer
from semlayer.config import PipelineConfig
from semlayer.geometry import bezier as bz
from semlayer.geometry.curve_reuse import _end_tangents, _is_line
from semlayer.geometry.svg_curves import read_curves
from semlayer.pipeline import decompose
from semlayer.stages.rasterize import make_canvas, render_svg
from semlayer.types import AmodalPart
from tests.conftest import skia_drawn

STROKE = 6.0
CIRCLE = (200.0, 256.0, 110.0)
SQUARE = (290.0, 130.0, 450.0, 380.0)
REUSE = PipelineConfig().with_backends(vectorize="reuse")


def _pp_circle(cx: float, cy: float, r: float):
    import pathops

    k = 4.0 / 3.0 * (math.sqrt(2.0) - 1.0) * r
    p = pathops.Path()
    p.moveTo(cx + r, cy)
    p.cubicTo(cx + r, cy + k, cx + k, cy + r, cx, cy + r)
    p.cubicTo(cx - k, cy + r, cx - r, cy + k, cx - r, cy)
    p.cubicTo(cx - r, cy - k, cx - k, cy - r, cx, cy - r)
    p.cubicTo(cx + k, cy - r, cx + r, cy - k, cx + r, cy)
    p.close()
    return p


def _pp_rect(x0: float, y0: float, x1: float, y1: float):
    import pathops

    p = pathops.Path()
    p.moveTo(x0, y0)
    for x, y in ((x1, y0), (x1, y1), (x0, y1)):
        p.lineTo(x, y)
    p.close()
    return p


def _path_data(path) -> str:
    """SVG path data of a pathops path (TrueType-style quadratic runs split at midpoints)."""
    out = []
    for verb, pts in path.segments:
        if verb == "moveTo":
            out.append("M%r %r" % pts[0])
        elif verb == "lineTo":
            out.append("L%r %r" % pts[0])
        elif verb == "curveTo":
            out.append("C" + " ".join("%r %r" % p for p in pts))
        elif verb == "qCurveTo":
            offs, end = pts[:-1], pts[-1]
            for i, c in enumerate(offs):
                nxt = end if i == len(offs) - 1 else ((c[0] + offs[i + 1][0]) / 2, (c[1] + offs[i + 1][1]) / 2)
                out.append("Q%r %r %r %r" % (c + nxt))
        elif verb == "closePath":
            out.append("Z")
    return "".join(out)


def flattened_svg(paths, width: float = STROKE) -> bytes:
    """The visible ink of white-filled, round-stroked paths (bottom to top) as one black
    compound path (exact booleans with skia-pathops)."""
    import pathops

    ink, covered = pathops.Path(), pathops.Path()
    for path in reversed(paths):
        ring = pathops.Path(path)
        ring.stroke(width, pathops.LineCap.ROUND_CAP, pathops.LineJoin.ROUND_JOIN, 4.0)
        ring.convertConicsToQuads(0.01)
        ring.simplify()
        fill = pathops.Path(path)
        fill.simplify()
        ink = pathops.op(ink, pathops.op(ring, covered, pathops.PathOp.DIFFERENCE), pathops.PathOp.UNION)
        covered = pathops.op(covered, pathops.op(fill, ring, pathops.PathOp.UNION), pathops.PathOp.UNION)
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">'
        f'<path fill="#000" d="{_path_data(ink)}"/></svg>'
    ).encode()


def stroked_svg(square=(250.0, 130.0, 450.0, 380.0)) -> bytes:
    cx, cy, r = CIRCLE
    x0, y0, x1, y1 = square
    return (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">'
        f'<g fill="#fff" stroke="#000" stroke-width="{STROKE:g}" stroke-linejoin="round" stroke-linecap="round">'
        f'<circle cx="{cx:g}" cy="{cy:g}" r="{r:g}"/>'
        f'<rect x="{x0:g}" y="{y0:g}" width="{x1 - x0:g}" height="{y1 - y0:g}"/></g></svg>'
    ).encode()


def dark(svg: bytes | str) -> np.ndarray:
    data = svg.encode() if isinstance(svg, str) else svg
    return render_svg(data, make_canvas((0.0, 0.0, 512.0, 512.0), 512)) >= 0.5


def iou(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.count_nonzero(a & b) / np.count_nonzero(a | b))


def tangent_breaks(chain: np.ndarray, reused: np.ndarray) -> list[float]:
    """Angles (degrees) where a run of new cubics meets a reused one."""
    out = []
    n = len(chain)
    for i in range(n):
        j = (i + 1) % n
        if reused[i] != reused[j]:
            t_out = _end_tangents(chain[i : i + 1], at_end=True)[0]
            t_in = _end_tangents(chain[j : j + 1], at_end=False)[0]
            out.append(math.degrees(math.acos(float(np.clip(np.dot(t_out, t_in), -1.0, 1.0)))))
    return out


@pytest.fixture(scope="module")
def flat_icon():
    svg = flattened_svg([_pp_circle(*CIRCLE), _pp_rect(*SQUARE)])
    return svg, decompose(svg, config=REUSE)


@skia_drawn
def test_flattened_input_reuses_the_stroke_sides(flat_icon):
    svg, icon = flat_icon
    assert len(icon.layers) == 2
    bottom, top = icon.layers
    cx, cy, r = CIRCLE
    # Both outlines are mostly input curves; the circle's hidden span is bridged.
    for layer in icon.layers:
        assert layer.path.stats["backend"] == "reuse"
        assert layer.path.stats["reused_share"] > 0.7
    assert top.path.stats["bridges"] == 0 and top.path.node_count == 4
    assert bottom.path.stats["bridges"] >= 1
    # The square: the input's straight stroke sides moved by half the stroke width, i.e.
    # the square's own corners (to the measured width).
    half = icon.drawing.stroke_width / 2.0
    corners = top.path.subpaths[0][:, 0]
    want = np.array([[SQUARE[0], SQUARE[1]], [SQUARE[2], SQUARE[1]], [SQUARE[2], SQUARE[3]], [SQUARE[0], SQUARE[3]]])
    d = np.abs(corners[:, None, :] - want[None]).max(axis=2).min(axis=1)
    assert d.max() < abs(half - STROKE / 2.0) + 1e-9
    # Every straight reused segment is an input line translated by half the width.
    lines = [c for ch in read_curves(svg) for c, ln in zip(ch.curves, ch.lines) if ln]
    for seg in top.path.subpaths[0]:
        assert _is_line(seg)
        n = np.array([-(seg[3] - seg[0])[1], (seg[3] - seg[0])[0]]) / np.hypot(*(seg[3] - seg[0]))
        back = [seg[[0, 3]] + s * half * n for s in (-1.0, 1.0)]
        assert any(
            float(bz.point_distance(ln_seg, b).max()) < 1e-9 or _on_line(ln_seg, b) for ln_seg in lines for b in back
        )
    # The circle's kept arcs follow the true centre line (input quadratics, merged).
    chain = bottom.path.subpaths[0]
    reused = _reused_mask(icon, bottom)
    pts = bz.evaluate(chain[reused], np.linspace(0, 1, 9)).reshape(-1, 2)
    assert np.abs(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - r).max() < 0.35
    # Bridges leave and join the kept curves with the same tangent (G1).
    assert max(tangent_breaks(chain, reused)) < 2.0


def _on_line(seg: np.ndarray, pts: np.ndarray) -> bool:
    """Points on the infinite line of a straight segment (to 1e-9)."""
    a, b = seg[0], seg[3]
    d = (b - a) / np.hypot(*(b - a))
    rel = pts - a
    return bool(np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() < 1e-9)


def _reused_mask(icon, layer) -> np.ndarray:
    """Which segments of a layer's (only) subpath came from input curves, recomputed."""
    from semlayer.geometry.curve_reuse import reuse_ring

    v = ReuseVectorizer()
    cand = v._candidates(icon.drawing)
    res = reuse_ring(layer.part.outline[0], cand, stroke_width=icon.drawing.stroke_width, coverage=icon.drawing.coverage)
    assert len(res.curves) == len(layer.path.subpaths[0])
    return res.reused


def test_flattened_output_redraws_the_input_and_reports(flat_icon):
    svg, icon = flat_icon
    assert iou(dark(icon.to_svg()), dark(svg)) > 0.98
    parts = icon.to_report()["parts"]
    assert all({"reused_share", "bridges", "nodes"} <= set(p) for p in parts)
    for seg in np.concatenate([s for layer in icon.layers for s in layer.path.subpaths]):
        assert np.hypot(*np.diff(seg, axis=0).T).sum() > 1e-6  # no zero-length segments


def test_stroked_input_reuses_the_centre_lines_exactly():
    svg = stroked_svg()
    icon = decompose(svg, config=REUSE)
    circle, square = read_curves(svg)
    assert [layer.path.node_count for layer in icon.layers] == [4, 4]
    for layer in icon.layers:
        assert layer.path.stats["reused_share"] == pytest.approx(1.0)
        assert layer.path.stats["bridges"] == 0
    # The circle's hidden part is in the input (under the square's white face): the whole
    # input circle comes back uncut, equal up to the pixel round trip (1e-9).
    assert icon.layers[0].part.method == "ellipse"
    np.testing.assert_allclose(icon.layers[0].path.subpaths[0], circle.curves, atol=1e-9)
    got_square = icon.layers[1].path.subpaths[0]
    assert all(_is_line(s) for s in got_square)
    np.testing.assert_allclose(np.sort(got_square[:, 0], axis=0), np.sort(square.curves[:, 0], axis=0), atol=1e-9)
    assert iou(dark(icon.to_svg()), dark(svg)) > 0.99


LUCIDE = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
    'stroke-width="2" stroke-linecap="round" stroke-linejoin="round">{}</svg>'
)


def lucide_fidelity(icon, svg: str | bytes) -> float:
    """Ink IoU of the output and the input, both rendered on a 24-unit view box at 512 px."""
    canvas = make_canvas((0.0, 0.0, 24.0, 24.0), 512)
    text = svg.encode() if isinstance(svg, str) else svg
    out, want = (render_svg(x, canvas) >= 0.5 for x in (icon.to_svg().encode(), text))
    return iou(out, want)


@pytest.mark.parametrize(
    "body, centre, radius",
    [
        # camera: the lens ring is met as overlapping stretches that together run all round
        ('<path d="M14.5 4h-5L7 7H4a2 2 0 0 0-2 2v9a2 2 0 0 0 2 2h16a2 2 0 0 0 2-2V9a2 2 0 0 0-2-2h-3l-2.5-3z"/>'
         '<circle cx="12" cy="13" r="3"/>', (12.0, 13.0), 3.0),
        # user: the head is met as one stretch that ends just past where it began
        ('<path d="M19 21v-2a4 4 0 0 0-4-4H9a4 4 0 0 0-4 4v2"/><circle cx="12" cy="7" r="4"/>', (12.0, 7.0), 4.0),
    ],
)
def test_a_closed_input_curve_met_all_round_comes_back_whole(body, centre, radius):
    # Stroked icons in a 24-unit view box (lucide style). However the contact stretches
    # along a circle are cut, together they run all round it: the part is the whole input
    # circle, not the sliver between where they start and end.
    svg = LUCIDE.format(body)
    icon = decompose(svg.encode(), config=REUSE)
    closed = [layer for layer in icon.layers if layer.part.kind == "closed"]
    (sub,) = min(closed, key=lambda layer: layer.part.visible.sum()).path.subpaths
    assert len(sub) == 4  # the input's four arcs
    pts = bz.evaluate(sub, np.linspace(0.0, 1.0, 9)).reshape(-1, 2)
    np.testing.assert_allclose(np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1]), radius, atol=2e-3)
    assert lucide_fidelity(icon, svg) > 0.98


def test_a_zero_length_handle_does_not_throw_the_outline_off_its_curve():
    # lucide's cat: the left ear's cubic starts with a handle of zero length ("c0 0 ..."),
    # where the curve's derivative vanishes. The face is the input outline itself, every
    # segment once: no bridge doubling back over the ear.
    face = (
        "M12 5c.67 0 1.35.09 2 .26c1.78-2 5.03-2.84 6.42-2.26c1.4.58-.42 7-.42 7c.57 1.07 1 2.24 "
        "1 3.44C21 17.9 16.97 21 12 21s-9-3-9-7.56c0-1.25.5-2.4 1-3.44c0 0-1.89-6.42-.5-7s4.72.23 "
        "6.5 2.23A9 9 0 0 1 12 5"
    )
    svg = LUCIDE.format(f'<path d="{face}m-4 9v.5m8-.5v.5"/><path d="M11.25 16.25h1.5L12 17z"/>')
    icon = decompose(svg.encode(), config=REUSE)
    layer = max(icon.layers, key=lambda layer: layer.part.visible.sum())
    assert layer.path.stats["bridges"] == 0
    (sub,) = layer.path.subpaths
    want = read_curves(svg.encode())[0]
    assert len(sub) == len(want.curves) == 10
    got = {tuple(np.round(s[0], 6)) for s in sub}
    assert got == {tuple(np.round(s[0], 6)) for s in want.curves}
    assert lucide_fidelity(icon, svg) > 0.99


def test_a_short_stretch_at_a_corner_is_not_taken_for_the_whole_ring():
    # lucide's plane-takeoff: where the outline's centre line bunches at a sharp corner, one
    # contact stretch is cut to a piece shorter than half its own run. That is the sign of a
    # stretch running all round a closed curve, but only when the run is most of the curve:
    # else the whole outline came in twice, with two bridges between the copies.
    body = (
        '<path d="M2 22h20M6.36 17.4L4 17l-2-4l1.1-.55a2 2 0 0 1 1.8 0l.17.1a2 2 0 0 0 1.8 0L8 12L5 6'
        "l.9-.45a2 2 0 0 1 2.09.2l4.02 3a2 2 0 0 0 2.1.2l4.19-2.06a2.4 2.4 0 0 1 1.73-.17L21 7a1.4 1.4 "
        '0 0 1 .87 1.99l-.38.76c-.23.46-.6.84-1.07 1.08L7.58 17.2a2 2 0 0 1-1.22.18Z"/>'
    )
    svg = LUCIDE.format(body)
    icon = decompose(svg.encode(), config=REUSE)
    (plane,) = [layer for layer in icon.layers if layer.part.kind == "closed"]
    assert plane.path.stats["bridges"] == 0
    (sub,) = plane.path.subpaths
    outline = read_curves(svg.encode())[1]
    assert len(sub) <= len(outline.curves)  # each input segment at most once
    assert lucide_fidelity(icon, svg) > 0.99


def test_open_strokes_of_stroked_input_are_the_input_paths():
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24" fill="none" stroke="#000" '
        b'stroke-width="2" stroke-linecap="round" stroke-linejoin="round">'
        b'<rect x="3" y="3" width="12" height="12" rx="2"/><path d="M17 21 L21 13"/>'
        b'<path d="M12 18 Q 15 24 19 19"/></svg>'
    )
    icon = decompose(svg, config=REUSE)
    (open_layer,) = [layer for layer in icon.layers if layer.part.kind == "open"]
    assert open_layer.path.stats["backend"] == "reuse" and not open_layer.path.closed
    rect, line, quad = read_curves(svg)
    got = sorted(open_layer.path.subpaths, key=len)
    assert len(got) == 2
    for sub, want in zip(got, (line, quad)):
        np.testing.assert_allclose(sub, want.curves, atol=1e-9)


def test_curves_clipped_away_are_not_reused():
    # A circle clipped to its left half, crossed by a bar whose right end meets the place
    # where the circle's (clipped) right side would run: that side is not drawn, so the bar
    # keeps its own straight end and square corners.
    svg = (
        b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 24 24">'
        b'<clipPath id="k"><rect width="12" height="24"/></clipPath>'
        b'<circle cx="12" cy="12" r="8" fill="none" stroke="#000" stroke-width="2" clip-path="url(#k)"/>'
        b'<rect x="4" y="10" width="16" height="4" fill="none" stroke="#000" stroke-width="2"/></svg>'
    )
    icon = decompose(svg, config=REUSE)
    (bar,) = [layer for layer in icon.layers if layer.part.kind == "closed"]
    (chain,) = bar.path.subpaths
    right = chain[chain[:, :, 0].min(axis=1) > 12.0]  # the segments on the right half
    assert len(right) and all(_is_line(s) for s in right)
    ends = np.concatenate([right[:, 0], right[:, 3]])
    assert {(round(x, 6), round(y, 6)) for x, y in ends} >= {(20.0, 10.0), (20.0, 14.0)}
    assert lucide_fidelity(icon, svg) > 0.95  # the arcs' round caps reach past the clip's straight cuts


def test_bitmap_input_falls_back_to_the_fit_vectorizer():
    import io

    from PIL import Image

    img = (255 - 255 * dark(stroked_svg()).astype(np.uint8)).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    icon = decompose(buf.getvalue(), config=REUSE)
    for layer in icon.layers:
        assert layer.path.stats["backend"] == "reuse (fit fallback)"
        assert layer.path.stats["reused_share"] == 0.0 and layer.path.stats["bridges"] == 0
        assert layer.path.node_count > 0


def test_with_the_node_cap_on_every_part_no_flattened_part_outnodes_potrace(flat_icon):
    from semlayer.backends.vectorize import potrace_node_count

    _, icon = flat_icon
    for layer in icon.layers:  # the default caps every part, whatever its size
        assert layer.path.stats["potrace_nodes"] == potrace_node_count(layer.part.shape)
        assert layer.path.node_count - layer.path.stats.get("undrawn_nodes", 0) <= layer.path.stats["potrace_nodes"]
    everything = ReuseVectorizer(node_cap_perimeter=math.inf)
    for layer in icon.layers:
        path = everything.vectorize(icon.drawing, layer.part)
        assert path.stats["potrace_nodes"] == potrace_node_count(layer.part.shape)
        assert path.node_count <= path.stats["potrace_nodes"]
    off = ReuseVectorizer(node_cap_perimeter=0)
    assert all(off.vectorize(icon.drawing, layer.part).stats.get("potrace_nodes") is None for layer in icon.layers)
    small = ReuseVectorizer(node_cap_perimeter=10)  # a limit below every part's outline, and no dense path
    assert all(small.vectorize(icon.drawing, layer.part).stats.get("potrace_nodes") is None for layer in icon.layers)


def test_the_input_own_curves_are_kept_however_many_nodes_they_take():
    # A small stroked circle drawn as twelve exact arcs: potrace traces it with fewer
    # nodes, but the output keeps the input's own curves (the node cap skips them).
    cx, cy, r, n = 150.0, 160.0, 20.0, 12
    k = 4.0 / 3.0 * math.tan(math.pi / (2 * n)) * r
    d = f"M{cx + r:g} {cy:g}"
    for i in range(n):
        a, b = 2 * math.pi * i / n, 2 * math.pi * (i + 1) / n
        c1 = (cx + r * math.cos(a) - k * math.sin(a), cy + r * math.sin(a) + k * math.cos(a))
        c2 = (cx + r * math.cos(b) + k * math.sin(b), cy + r * math.sin(b) - k * math.cos(b))
        d += "C%r %r %r %r %r %r" % (*c1, *c2, cx + r * math.cos(b), cy + r * math.sin(b))
    svg = (
        '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 512 512">'
        f'<path d="{d}Z" fill="#fff" stroke="#000" stroke-width="{STROKE:g}"/></svg>'
    ).encode()
    icon = decompose(svg, config=REUSE)
    (layer,) = icon.layers
    from semlayer.backends.vectorize import potrace_node_count

    assert potrace_node_count(layer.part.shape) < n
    assert layer.path.node_count == n and layer.path.stats["exact_input"]
    assert layer.path.stats["source"] == "input curves"


def test_parts_without_outline_fall_back_and_options_are_checked(flat_icon):
    _, icon = flat_icon
    part = icon.layers[0].part
    bare = AmodalPart(id=part.id, visible=part.visible, amodal=part.amodal, kind="closed", shape=part.shape)
    path = ReuseVectorizer().vectorize(icon.drawing, bare)
    assert path.stats["backend"] == "reuse (fit fallback)" and path.node_count > 0
    assert type(registry.create("vectorize", "reuse")).__name__ == "ReuseVectorizer"
    with pytest.raises(ValueError, match="unknown ReuseVectorizer options"):
        ReuseVectorizer(colour="red")
    with pytest.raises(ValueError, match="node_cap_perimeter"):
        ReuseVectorizer(node_cap_perimeter=-1)
    with pytest.raises(ValueError, match="node_cap_perimeter"):
        ReuseVectorizer(node_cap_perimeter=math.nan)


@skia_drawn
def test_stubs_on_an_outline_are_drawn_by_the_part_they_stick_out_of():
    # A gear (lucide style): four teeth one stroke width long on a circle. Too short for
    # open strokes, segmentation gives them to the circle's part; its path draws them too.
    svg = LUCIDE.format('<circle cx="12" cy="12" r="7"/><path d="M12 2v3M12 19v3M2 12h3M19 12h3"/>')
    icon = decompose(svg.encode(), config=REUSE)
    assert len(icon.layers) == 1
    path = icon.layers[0].path
    assert path.stats["undrawn_rings"] == 4
    assert lucide_fidelity(icon, svg) > 0.98  # 0.80 with the teeth left out, 0.93 drawn from skeletons


@skia_drawn
def test_diagonal_stubs_are_drawn_from_the_input_stroke_lines():
    # Teeth at 30 degree steps, as in lucide's cog: each tooth is the input's own stroked
    # line, reused (walked forth and back), not a centre line read off the bitmap.
    teeth = "".join(
        f"M{12 + 7 * math.cos(a):.3f} {12 + 7 * math.sin(a):.3f}L{12 + 9.5 * math.cos(a):.3f} {12 + 9.5 * math.sin(a):.3f}"
        for a in (k * math.pi / 6 for k in range(12))
    )
    svg = LUCIDE.format(f'<circle cx="12" cy="12" r="7"/><path d="{teeth}"/>')
    icon = decompose(svg.encode(), config=REUSE)
    path = max(icon.layers, key=lambda layer: layer.path.stats.get("undrawn_rings") or 0).path
    assert path.stats["undrawn_rings"] == 12
    assert lucide_fidelity(icon, svg) > 0.98


def test_stubs_of_a_bitmap_gear_are_drawn_from_tip_into_the_outline():
    # The same gear as a 512 px PNG: no input curves, so each tooth's centre line is read
    # off the bitmap, with the ink around it so that it runs from the tip into the circle
    # (the tooth alone has a forked medial axis that fattens its base: 0.89 fidelity).
    import io

    from PIL import Image

    teeth = "".join(
        f"M{12 + 7 * math.cos(a):.3f} {12 + 7 * math.sin(a):.3f}L{12 + 9.5 * math.cos(a):.3f} {12 + 9.5 * math.sin(a):.3f}"
        for a in (k * math.pi / 6 for k in range(12))
    )
    svg = LUCIDE.format(f'<circle cx="12" cy="12" r="7"/><path d="{teeth}"/>').encode()
    cov = render_svg(svg, make_canvas((0.0, 0.0, 24.0, 24.0), 512))
    buf = io.BytesIO()
    Image.fromarray((255 - 255 * cov).round().astype(np.uint8)).save(buf, format="PNG")
    icon = decompose(buf.getvalue())
    out = render_svg(icon.to_svg().encode(), make_canvas(icon.canvas.view_box, 512)) >= 0.5
    assert iou(out, cov >= 0.5) > 0.97


def test_vectorize_many_gives_what_vectorize_gives_part_by_part(flat_icon):
    from semlayer.stages.vectorize import vectorize_parts

    _, icon = flat_icon
    parts = [layer.part for layer in icon.layers]
    backend = ReuseVectorizer()
    together = vectorize_parts(icon.drawing, parts, backend=backend)
    for part, path in zip(parts, together):
        alone = backend.vectorize(icon.drawing, part)
        assert path.stats == alone.stats
        assert all(np.array_equal(a, b) for a, b in zip(path.subpaths, alone.subpaths))

    class OneByOne:  # a backend without vectorize_many
        def vectorize(self, drawing, part):
            return backend.vectorize(drawing, part)

    assert [p.stats for p in vectorize_parts(icon.drawing, parts, backend=OneByOne())] == [p.stats for p in together]

    class Short(OneByOne):
        def vectorize_many(self, drawing, parts):
            return []

    with pytest.raises(ValueError, match="gave 0 paths for 2 parts"):
        vectorize_parts(icon.drawing, parts, backend=Short())
