"""Renders of a layered icon: the inputs the models see, and the ground truth.

A *scene* is a list of closed shapes in pixel coordinates (bottom to top) plus a stroke
width. From it:

- :func:`line_art`: every part white-filled with a black stroke, in paint order, so hidden
  outlines vanish (anti-aliased grey levels, uint8 ``(H, W)``, 255 = white);
- :func:`ink_path`: the visible black ink of that drawing as one exact compound path
  (skia-pathops booleans), :func:`ink_svg` the flattened SVG holding it;
- :func:`silhouette_path` / :func:`silhouette_art`: the solid silhouette (union of the
  painted regions); :func:`knockout_path` / :func:`knockout_art`: black parts with a white
  gap around each upper part (the mdi style);
- :func:`painted_masks`: each part's amodal painted region (fill plus stroke), bool
  ``(K, H, W)``; :func:`semlayer.data.geometry.visible_masks` gives the visible ones;
- :func:`colorized`: the segmentation target, each visible part a flat palette colour.

Pixel masks threshold skia's anti-aliased coverage at 0.5; the benchmark reads SVG files
the same way (:mod:`semlayer.data.contract`), so masks from files match these exactly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from semlayer import raster
from semlayer.data.geometry import (
    Command,
    PaintSpec,
    Placement,
    SvgPath,
    close_subpaths,
    coverage,
    format_path_data,
    difference,
    draw_resvg,
    from_pathops,
    painted_region,
    parse_path_data,
    stroke_outline,
    to_pathops,
    to_skia,
    transform_commands,
    union,
    visible_masks,
)
from semlayer.data.palette import BACKGROUND, PALETTE

Shapes = Sequence[Sequence[Command]]


@dataclass(frozen=True)
class Scene:
    """Closed shapes on a square canvas of ``size`` pixels, drawn with ``stroke_width``."""

    shapes: tuple[str, ...]
    """Each part's path data in pixels (``M L Q C Z``, one closed contour), bottom to top."""
    stroke_width: float
    size: int
    colors: tuple[str, ...] = ()
    """The parts' original fills (``#rrggbb``), for reference only."""

    def commands(self) -> list[list[Command]]:
        return [parse_path_data(d) for d in self.shapes]


def place_shapes(
    shapes_user: Shapes,
    view_box: Sequence[float],
    *,
    size: int,
    padding: float,
    stroke_width: float,
    colors: Sequence[str] = (),
    decimals: int = 2,
) -> Scene:
    """Fit shapes given in ``view_box`` user units into a ``size`` px square.

    Coordinates are rounded to ``decimals`` so that the scene equals what its SVG says.
    """
    placement = Placement.fit(view_box, size, padding=padding)
    out = []
    for cmds in shapes_user:
        px = transform_commands(close_subpaths(list(cmds)), placement)
        out.append(format_path_data(px, decimals=decimals))
    return Scene(shapes=tuple(out), stroke_width=float(stroke_width), size=int(size), colors=tuple(colors))


def _skia_paths(shapes: Shapes) -> list:
    return [to_skia(close_subpaths(list(c))) for c in shapes]


def painted_masks(shapes: Shapes, stroke_width: float, size: int) -> np.ndarray:
    """Amodal painted regions (fill plus round-joined stroke), bool ``(K, size, size)``."""
    spec = PaintSpec(fill=True, stroke_width=stroke_width)
    masks = np.zeros((len(shapes), size, size), dtype=bool)
    for k, path in enumerate(_skia_paths(shapes)):
        masks[k] = coverage([(path, spec)], (size, size)) >= 0.5
    return masks


def line_art(shapes: Shapes, stroke_width: float, size: int) -> np.ndarray:
    """Line drawing: white fills, black strokes, paint order; uint8 ``(size, size)``, 255 = white."""
    return line_art_of_paths(_skia_paths(shapes), stroke_width, size)


def line_art_of_paths(paths: Sequence, stroke_width: float, size: int) -> np.ndarray:
    """:func:`line_art` of ``skia.Path`` objects (or :class:`SvgPath`), bottom to top."""
    if paths and isinstance(paths[0], SvgPath):
        fill = PaintSpec(fill=True)
        stroke = PaintSpec(fill=False, stroke_width=stroke_width)  # round joins and caps
        ops = []
        for path in paths:
            ops.append((path, fill, "#fff"))
            if stroke_width > 0:
                ops.append((path, stroke, "#000"))
        return draw_resvg(ops, (size, size), background="#fff")
    import skia

    surface = skia.Surface(size, size)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    fill = skia.Paint(AntiAlias=True, Color=skia.ColorWHITE, Style=skia.Paint.kFill_Style)
    stroke = skia.Paint(AntiAlias=True, Color=skia.ColorBLACK, Style=skia.Paint.kStroke_Style)
    stroke.setStrokeWidth(stroke_width)
    stroke.setStrokeJoin(skia.Paint.kRound_Join)
    stroke.setStrokeCap(skia.Paint.kRound_Cap)
    for path in paths:
        canvas.drawPath(path, fill)
        if stroke_width > 0:
            canvas.drawPath(path, stroke)
    return surface.makeImageSnapshot().toarray()[..., 1].copy()


def _draw_black_white(shapes: Shapes, size: int, steps, svg_steps) -> np.ndarray:
    """Each shape drawn with the skia paints ``steps`` in turn, on white; where skia cannot
    load, with the ``(PaintSpec, colour)`` pairs ``svg_steps`` by resvg."""
    paths = _skia_paths(shapes)
    if paths and isinstance(paths[0], SvgPath):
        return draw_resvg([(path, spec, color) for path in paths for spec, color in svg_steps], (size, size), background="#fff")
    import skia

    surface = skia.Surface(size, size)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorWHITE)
    for path in paths:
        for paint in steps:
            canvas.drawPath(path, paint)
    return surface.makeImageSnapshot().toarray()[..., 1].copy()


def silhouette_art(shapes: Shapes, stroke_width: float, size: int) -> np.ndarray:
    """Solid silhouette (every painted region black), uint8 ``(size, size)``."""
    if raster.skia_or_none() is None:
        spec = PaintSpec(fill=True, stroke_width=max(stroke_width, 0.0), linecap="butt")
        return _draw_black_white(shapes, size, None, [(spec, "#000")])
    import skia

    paint = skia.Paint(AntiAlias=True, Color=skia.ColorBLACK, Style=skia.Paint.kStrokeAndFill_Style)
    paint.setStrokeWidth(stroke_width)
    paint.setStrokeJoin(skia.Paint.kRound_Join)
    if stroke_width <= 0:
        paint.setStyle(skia.Paint.kFill_Style)
    return _draw_black_white(shapes, size, [paint], None)


def knockout_art(shapes: Shapes, gap: float, size: int) -> np.ndarray:
    """Black filled parts, each upper part cut free by a white gap of ``gap`` px; uint8."""
    if raster.skia_or_none() is None:
        white = PaintSpec(fill=False, stroke_width=2.0 * gap, linecap="butt")
        return _draw_black_white(shapes, size, None, [(white, "#fff"), (PaintSpec(fill=True), "#000")])
    import skia

    white = skia.Paint(AntiAlias=True, Color=skia.ColorWHITE, Style=skia.Paint.kStroke_Style)
    white.setStrokeWidth(2.0 * gap)
    white.setStrokeJoin(skia.Paint.kRound_Join)
    black = skia.Paint(AntiAlias=True, Color=skia.ColorBLACK, Style=skia.Paint.kFill_Style)
    return _draw_black_white(shapes, size, [white, black], None)


def _pathops_shapes(shapes: Shapes) -> list:
    return [to_pathops(close_subpaths(list(c))) for c in shapes]


def ink_path(shapes: Shapes, stroke_width: float):
    """The visible ink of :func:`line_art` as one simplified ``pathops.Path`` (exact booleans).

    Painting top-down: part ``k`` contributes its stroke outline minus everything the parts
    above it paint (fill plus stroke).
    """
    import pathops

    paths = _pathops_shapes(shapes)
    ink = pathops.Path()
    covered = pathops.Path()
    for path in reversed(paths):
        ring = stroke_outline(path, stroke_width)
        ink = union(ink, difference(ring, covered))
        covered = union(covered, painted_region(path, stroke_width))
    return ink


def silhouette_path(shapes: Shapes, stroke_width: float):
    """Union of the painted regions as one ``pathops.Path``."""
    import pathops

    out = pathops.Path()
    for path in _pathops_shapes(shapes):
        out = union(out, painted_region(path, stroke_width))
    return out


def knockout_path(shapes: Shapes, gap: float):
    """Each part's fill minus the fills above it grown by ``gap`` px, unioned (``pathops.Path``)."""
    import pathops

    paths = _pathops_shapes(shapes)
    out = pathops.Path()
    covered = pathops.Path()
    for path in reversed(paths):
        fill = pathops.Path(path)
        fill.simplify()
        out = union(out, difference(fill, covered))
        covered = union(covered, painted_region(path, 2.0 * gap))
    return out


def compound_svg(path, size: int, *, decimals: int = 2) -> str:
    """A flattened SVG: one black compound ``<path>`` on a ``0 0 size size`` viewBox."""
    d = format_path_data(from_pathops(path), decimals=decimals)
    return (
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {size} {size}" width="{size}" height="{size}">\n'
        f'  <path fill="#000" d="{d}"/>\n</svg>\n'
    )


def ink_svg(shapes: Shapes, stroke_width: float, size: int, *, decimals: int = 2) -> str:
    """The flattened line drawing as SVG (one compound path of the visible ink)."""
    return compound_svg(ink_path(shapes, stroke_width), size, decimals=decimals)


def colorized(visible: np.ndarray) -> np.ndarray:
    """Segmentation target: white background, visible part ``k`` in ``PALETTE[k % len]``.

    ``visible``: bool ``(K, H, W)`` (disjoint, paint order). Returns uint8 ``(H, W, 3)``,
    hard edges (no anti-aliasing, no outlines).
    """
    k, h, w = visible.shape
    out = np.empty((h, w, 3), dtype=np.uint8)
    out[:] = BACKGROUND
    for i in range(k):
        out[visible[i]] = PALETTE[i % len(PALETTE)]
    return out


def scene_masks(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """``(amodal, visible)`` bool ``(K, size, size)`` of a scene."""
    amodal = painted_masks(scene.commands(), scene.stroke_width, scene.size)
    return amodal, visible_masks(amodal)
