"""The orchestrator: one function whose numbered steps mirror the paper's pipeline."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path

from semlayer import registry
from semlayer.config import PipelineConfig
from semlayer.io.read import read_icon
from semlayer.stages.complete import complete, settle
from semlayer.stages.merge import merge_fragments
from semlayer.stages.order import MILP_TIME_LIMIT, NOT_PROVEN, order_layers
from semlayer.stages.rasterize import rasterize
from semlayer.stages.segment import segment
from semlayer.stages.vectorize import vectorize, vectorize_parts
from semlayer.types import Layer, LayeredIcon


@contextmanager
def _timed(timings: dict[str, float], stage: str) -> Iterator[None]:
    start = time.perf_counter()
    try:
        yield
    finally:
        timings[stage] = timings.get(stage, 0.0) + time.perf_counter() - start


def backend_specs(config: PipelineConfig) -> list[tuple[str, str, dict]]:
    """``(stage, backend name, options)`` of the segment, complete and vectorize backends."""
    return [
        ("segment", config.segment.backend, dict(config.segment.options)),
        ("complete", config.complete.backend, dict(config.complete.options)),
        ("vectorize", config.vectorize.backend, {"tolerance": config.vectorize.tolerance, **config.vectorize.options}),
    ]


def check_backends(config: PipelineConfig) -> None:
    """Raise :class:`semlayer.errors.InputError` for an unknown backend or option of
    ``config`` without building the backends (see :func:`semlayer.registry.check`)."""
    for stage, name, options in backend_specs(config):
        registry.check(stage, name, **options)


def decompose(source: str | Path | bytes, *, config: PipelineConfig | None = None) -> LayeredIcon:
    """Turn a flattened monochrome line-art icon into ordered, completed, vectorized layers.

    ``source``: a path to an icon file (SVG, SVGZ, PNG, JPEG, GIF, BMP, WebP, TIFF, ICO or ICNS),
    ``"-"`` for standard input, or the file's bytes. Raises
    :class:`semlayer.errors.InputError` for unusable input.

    >>> from semlayer import decompose
    >>> icon = decompose("examples/cup.svg")          # doctest: +SKIP
    >>> svg_text = icon.to_svg()                       # doctest: +SKIP
    """
    config = config or PipelineConfig()
    timings: dict[str, float] = {}
    segmenter, completer, vectorizer = (registry.create(*spec[:2], **spec[2]) for spec in backend_specs(config))

    # 1. Read and rasterize to a binary silhouette (512 px on the long side).
    with _timed(timings, "rasterize"):
        source_icon = read_icon(source, config=config.raster)
        drawing = rasterize(source_icon, config=config.raster)

    # 2. Segment into visible part instances, each one connected component.
    with _timed(timings, "segment"):
        visible = segment(drawing, backend=segmenter, max_parts=MAX_PARTS)
        left_out = _ink_left_out(drawing, visible)

    # 3. Amodal completion of every instance (a user's corrections of the order, if any,
    # decide which outlines count as hidden).
    pins = _check_pins(config.order.above, visible)
    with _timed(timings, "complete"):
        completed = complete(drawing, visible, backend=completer, above=pins)

    # 4. Merge completed fragments of one object (IoU > tau).
    with _timed(timings, "merge"):
        merged = merge_fragments(completed, iou_threshold=config.merge.iou_threshold)

    # 5. Order the layers with the ILP.
    with _timed(timings, "order"):
        fixed, held, pin_notes = _fixed_pairs(pins, merged)
        result = order_layers(
            merged, config=config.order, stroke_width=drawing.stroke_width, ink=drawing.ink, fixed=fixed
        )
        stack = [merged[i] for i in result.order]
        # The completion backend may refine its completions now that the order is known
        # (only where the parts above hide it: the drawing stays the same).
        stack = settle(drawing, stack, backend=completer)

    # 6. Vectorize each completed part in the input's coordinates.
    with _timed(timings, "vectorize"):
        paths = vectorize_parts(drawing, stack, backend=vectorizer)
        layers = tuple(Layer(part=part, order=k, path=path) for k, (part, path) in enumerate(zip(stack, paths)))
        # Ink that no layer draws (a short stub on an outline, which segmentation gave to
        # the shape it sticks out of) is drawn by that shape's path: nothing is dropped.
        layers = _undrawn_ink_layers(drawing, layers, vectorizer)
        # An icon the line-art reading cannot reproduce (a solid glyph whose white details
        # were read as faces inside very thick strokes) is drawn as its solid shapes.
        off_domain = _domain_warnings(drawing, visible)
        solid = None
        if config.vectorize.solid_reading:
            drawn = drawn_ink(drawing, layers)
            solid = _solid_reading(drawing, layers, vectorizer, off_domain=bool(off_domain), drawn=drawn)
            # Else a piece of ink the line-art layers draw badly (a bold glyph beside line
            # art) is drawn as its solid shape, and the rest kept.
            if solid is None:
                solid = _solid_pieces(drawing, layers, visible, vectorizer, drawn=drawn)

    warnings = list(drawing.warnings) + left_out + pin_notes
    if result.solver == NOT_PROVEN:
        warnings.append(f"the layer order of {len(merged)} parts is the best found in {MILP_TIME_LIMIT:g} s, not proven optimal")
    warnings.extend(off_domain)
    if solid is not None:
        layers, visible, note = solid
        warnings.append(note)
    kept = _still_held(held, layers)
    warnings.extend(f"--above {a}:{b} left out: the ink was redrawn as its solid shapes" for a, b in held if (a, b) not in kept)
    timings["total"] = sum(timings.values())
    return LayeredIcon(
        canvas=drawing.canvas,
        stroke_width_user=drawing.stroke_width * drawing.canvas.scale,
        layers=layers,
        drawing=drawing,
        timings=timings,
        warnings=tuple(warnings),
        visible_parts=tuple(visible),
        held=kept,
    )


def _check_pins(pins, visible) -> tuple[tuple[int, int], ...]:
    """The user's ``(upper, lower)`` part ids, checked against the visible parts: each id
    must name one, and the pairs must not hold parts above each other in a cycle."""
    from semlayer.errors import InputError
    from semlayer.stages.order import check_fixed

    if not pins:
        return ()
    ids = sorted(p.id for p in visible)
    unknown = sorted({k for pair in pins for k in pair if k not in ids})
    if unknown:
        listed = ", ".join(map(str, ids[:40])) + (", ..." if len(ids) > 40 else "")
        raise InputError(
            f"--above names no part {', '.join(map(str, unknown))}: this input's parts are {listed}"
        )
    index = {k: i for i, k in enumerate(ids)}
    try:
        check_fixed(len(ids), [(index[a], index[b]) for a, b in pins])
    except ValueError:
        raise InputError("--above holds parts above each other in a cycle") from None
    return tuple(dict.fromkeys((int(a), int(b)) for a, b in pins))


def _fixed_pairs(pins, merged) -> tuple[list[tuple[int, int]], tuple[tuple[int, int], ...], list[str]]:
    """The pins as pairs of indices into ``merged`` (a merged part answers for each of its
    fragments), the pins kept (as given), and a note for each pin left out: its two parts
    were merged into one, or, once fragments are one part, it closes a cycle with the pins
    before it."""
    from semlayer.stages.order import check_fixed

    owner = {f: k for k, part in enumerate(merged) for f in part.fragments}
    fixed: list[tuple[int, int]] = []
    kept: list[tuple[int, int]] = []
    notes = []
    for a, b in pins:
        ua, ub = owner[a], owner[b]
        if ua == ub:
            notes.append(f"--above {a}:{b} left out: parts {a} and {b} are fragments of one part, {merged[ua].id}")
            continue
        try:
            check_fixed(len(merged), fixed + [(ua, ub)])
        except ValueError:
            notes.append(
                f"--above {a}:{b} left out: with fragments merged into parts "
                f"{merged[ua].id} and {merged[ub].id}, it closes a cycle with the pins before it"
            )
            continue
        fixed.append((ua, ub))
        kept.append((a, b))
    return fixed, tuple(kept), notes


def _still_held(pins, layers) -> tuple[tuple[int, int], ...]:
    """The pins that the final layers keep: both parts there (as parts or fragments), the
    upper one above. (A drawing redrawn as its solid shapes has other layers.)"""
    level = {f: layer.order for layer in layers for f in layer.part.fragments}
    return tuple((a, b) for a, b in pins if a in level and b in level and level[a] > level[b])


MAX_PARTS = 128
"""Drawings that segment into more visible parts are refused: the exact order has a
transitivity constraint per triple of parts (a million at about 100 parts, which take 8 s),
and the icons of 18 libraries have at most about 50 parts; a photograph or a dithered
bitmap gives thousands."""
UNDRAWN_MIN_AREA = 0.25
"""Undrawn ink pieces need this many ``w**2`` pixels ..."""
UNDRAWN_MIN_THICKNESS = 0.3
"""... and this thickness in stroke widths (anti-aliasing slivers along edges have neither).
A tooth of a gear or a calendar's binder ring that sticks out of an outline by half a
stroke width is a piece of about 0.4 ``w**2``, 0.48 ``w`` thick; the round end of a stroke
that overshoots a corner (a gavel's head, a can's rims) about 0.28 ``w**2``, 0.34 ``w``
thick. With 0.5 and 0.5 lucide lost them all (its 200-icon sample: fidelity 99.73 ->
99.82 %, tabler's 99.66 -> 99.75 %, at 0.3 and 0.4, which kept the teeth but not the
overshoots); the 6 px tuning cases (``cache/tune6``) do not change. Rings for the part
holding a piece are drawn only where they cover no more paper than ink
(:data:`UNDRAWN_OVERPAINT`): lower thresholds find pieces of solid glyphs too. Pieces must also be
a pixel of an input bitmap thick (:attr:`semlayer.types.Drawing.source_pixel`): lucide as 24 px PNGs, upsampled 21
times, lost 0.04 points of fidelity to rings drawn along blurred edges without it."""


UNDRAWN_REACH = 2.5
UNDRAWN_CONTACT = 3
"""A layer whose painted area has this many pixels within :data:`UNDRAWN_REACH` px of an
undrawn piece touches it (the piece lies at least a pixel off the drawn area)."""
UNDRAWN_OVERPAINT = 0.5
"""A piece's rings may paint at most this many ``w * w`` of paper (beyond a pixel of the ink)
to be drawn by the topmost layer that touches it (by the part holding it: no more paper
than of the piece). Giving pieces to the topmost touching
layer, on the 200 twemoji cases of ``cache/train6`` (visible mIoU / PQ / amodal fully
visible, fidelity), PNG input: 91.54 / 85.11 / 97.04, 95.73 % -> 91.77 / 85.36 / 97.32,
95.73 %; SVG: 92.18 / 85.89 / 97.67 -> 92.26 / 85.99 / 97.76 at 97.28 %. Without this
check (rings painting over the white of parts between the two layers) one SVG case lost
4 points of fidelity; 0.1 kept a little less of the gain."""


OPEN_STUB_SAGITTA = 0.4
"""A stub's centre line walked forth and back (a ring that encloses no area) is written
once, as an open subpath, when it stays within this many stroke widths of its chord: the
fill of an open subpath closes it with the chord, and the stroke then covers that sliver
(half a stroke width on each side of the line). Half the nodes, the same drawing."""


def _open_stubs(path, width_user: float):
    """``path`` with each forth-and-back ring whose way out stays within
    :data:`OPEN_STUB_SAGITTA` ``* width_user`` of its chord replaced by that way out alone,
    marked open."""
    import numpy as np

    from semlayer.geometry import bezier as bz

    subpaths = list(path.subpaths)
    opened = list(path.open_subpaths)
    for k, sub in enumerate(subpaths):
        n = len(sub)
        if k in opened or n < 2 or n % 2:
            continue
        half = sub[: n // 2]
        scale = max(1.0, float(np.abs(sub).max()))
        if not np.allclose(sub[n // 2 :], bz.reverse_chain(half), atol=1e-9 * scale):
            continue
        pts = bz.evaluate(half, np.linspace(0.0, 1.0, 17)).reshape(-1, 2)
        chord = pts[-1] - pts[0]
        length = float(np.hypot(*chord))
        if length <= 0.0:
            continue
        off = np.abs(chord[0] * (pts[:, 1] - pts[0, 1]) - chord[1] * (pts[:, 0] - pts[0, 0])) / length
        if float(off.max()) <= OPEN_STUB_SAGITTA * width_user:
            subpaths[k] = half.copy()
            opened.append(k)
    if len(opened) == len(path.open_subpaths):
        return path
    stats = dict(path.stats, nodes=int(sum(len(s) for s in subpaths)))
    return replace(path, subpaths=tuple(subpaths), open_subpaths=tuple(sorted(opened)), stats=stats)


def _piece_rings(drawing, piece, vectorizer, fit):
    """Centre-line rings that draw the ink ``piece``: the input's own stroked centre lines
    where it has them (reuse), else centre lines of the piece's ink."""
    reused = vectorizer.ink_rings(drawing, piece) if hasattr(vectorizer, "ink_rings") else None
    return reused if reused is not None else fit.ink_rings(drawing, piece)


STUB_SLACK = 0.75
"""A straight stub's centre line keeps this many pixels less than half a stroke width from
the paper (as :data:`semlayer.backends.vectorize.THIN_COVER_SLACK` lets a ring stray)."""
STUB_MAX_AREA = 2.0
"""Pieces of at most this many ``w**2`` pixels may be drawn by a straight stub (the end of a
stroke sticking out of an outline by up to about two stroke widths); larger pieces of ink
are the solid areas of glyphs, which the solid reading draws."""
STUB_MIN_COVER = 0.6
"""The stub must draw this share of the piece."""


def _straight_stub(drawing, piece):
    """A straight centre line (or a dot) that draws the small ink ``piece`` without painting
    paper: the segment between two points at least half a stroke width inside the
    drawing's ink (every point along it too) that covers most of the piece, or None when it
    draws less than :data:`STUB_MIN_COVER` of it or the piece is larger than
    :data:`STUB_MAX_AREA`. For pieces whose own centre lines curve round the outline beside
    them: the ends of a calendar's binder rings, seen above and below the outline they
    cross, are cups, whose medial axes stroked would paint the paper beside them; the rings'
    own line runs straight through the outline."""
    import numpy as np
    from scipy import ndimage

    from semlayer.backends.classical.masks import bbox, dilate
    from semlayer.geometry import bezier as bz
    from semlayer.types import VectorPath

    w = float(drawing.stroke_width)
    r = w / 2.0
    if np.count_nonzero(piece) > STUB_MAX_AREA * w * w:
        return None
    box = bbox(piece, int(np.ceil(w)) + 3)
    target = piece[box]
    safe = ndimage.distance_transform_edt(np.pad(drawing.ink[box], 1))[1:-1, 1:-1] >= r - STUB_SLACK
    centres = np.argwhere(safe & dilate(target, r + 1.0)).astype(np.float64)
    if len(centres) == 0:
        return None
    centres = centres[:: max(1, len(centres) // 40)]
    pts = np.argwhere(target).astype(np.float64)
    pts = pts[:: len(pts) // 400 + 1]
    # Every pair of centres (a dot where both are one point): the piece's points within
    # half a stroke width of the segment between them.
    i, j = np.triu_indices(len(centres))
    a, ab = centres[i], centres[j] - centres[i]
    t = ((pts[None] - a[:, None]) * ab[:, None]).sum(axis=2) / np.maximum((ab**2).sum(axis=1), 1e-9)[:, None]
    near = a[:, None] + np.clip(t, 0.0, 1.0)[:, :, None] * ab[:, None]
    gain = (((pts[None] - near) ** 2).sum(axis=2) <= r * r).sum(axis=1)
    for k in np.argsort(-gain, kind="stable"):
        if gain[k] < STUB_MIN_COVER * len(pts):
            return None
        n = int(np.ceil(np.hypot(*ab[k]))) + 2
        line = np.rint(a[k] + np.linspace(0.0, 1.0, n)[:, None] * ab[k]).astype(int)
        if safe[line[:, 0], line[:, 1]].all():
            break
    else:
        return None
    # (row, col) pixel indices -> the pixel centres' canvas coordinates (x, y)
    origin = np.array([box[1].start, box[0].start], dtype=np.float64) + 0.5
    p, q = a[k][::-1] + origin, (a[k] + ab[k])[::-1] + origin
    if np.allclose(p, q):
        q = q + np.array([0.01, 0.0])
    ring = np.stack([bz.line_cubic(p, q), bz.line_cubic(q, p)])  # walked forth and back
    user = drawing.canvas.to_user(ring.reshape(-1, 2)).reshape(ring.shape)
    return VectorPath(subpaths=(user,), closed=True, stats={"backend": "straight stub", "nodes": 2, "subpaths": 1})


def _undrawn_ink_layers(drawing, layers: tuple[Layer, ...], vectorizer) -> tuple[Layer, ...]:
    """``layers`` with the pieces of the drawing's ink that rendering them leaves out drawn
    too, as centre-line rings of a part's path (walked forth and back, so they add no fill).
    A piece goes to the topmost layer that touches it when its rings paint no paper there
    (:data:`UNDRAWN_OVERPAINT`): the tip of a small star whose face came out blunt belongs
    to the star, though segmentation gave its ink to the field around it. Else it goes to
    the part whose visible region holds most of it (a tooth of a gear, a stub on an
    outline); a piece no part holds becomes a part of its own, on top. The owner's path
    stats count what was added: ``undrawn_rings`` (subpaths) and ``undrawn_nodes``, and
    ``undrawn_potrace_nodes``, the nodes of potrace's outlines of the same pieces (what a
    potrace vectorizer would spend to draw that ink)."""
    import numpy as np
    from scipy import ndimage

    from semlayer.backends.classical.masks import dilate, erode
    from semlayer.backends.vectorize import FitVectorizer, potrace_node_count
    from semlayer.stages.rasterize import render_svg
    from semlayer.types import AmodalPart, VectorPath

    if not layers:
        return layers
    w = float(drawing.stroke_width)
    probe = LayeredIcon(
        canvas=drawing.canvas, stroke_width_user=w * drawing.canvas.scale, layers=layers, drawing=drawing,
        timings={}, warnings=(), visible_parts=(),
    )
    drawn = render_svg(probe.to_svg().encode(), drawing.canvas) >= 0.5
    if drawn.shape != drawing.ink.shape:
        return layers
    missing = drawing.ink & ~dilate(drawn, 1.0)
    if np.count_nonzero(missing) < UNDRAWN_MIN_AREA * w * w:
        return layers
    # A piece thinner than a pixel of the input bitmap is not a feature but its blur.
    core = erode(missing, max(UNDRAWN_MIN_THICKNESS * w, drawing.source_pixel) / 2.0)
    labels, n = ndimage.label(missing, structure=np.ones((3, 3), bool))
    fit = FitVectorizer()
    paper = ~dilate(drawing.ink, 1.0)

    def paints_paper(part, rings, piece=None) -> bool:
        """Rings that, stroked, cover more than :data:`UNDRAWN_OVERPAINT` of paper (with
        ``piece``: more paper than of the piece's ink, so that they would cost fidelity)."""
        drawn = replace(probe, layers=(Layer(part=part, order=0, path=rings),)).to_svg().encode()
        painted = render_svg(drawn, drawing.canvas) >= 0.5
        over = np.count_nonzero(painted & paper)
        if piece is not None:
            return over > np.count_nonzero(painted & piece)
        return over > UNDRAWN_OVERPAINT * w * w

    out = list(layers)
    extra: list[Layer] = []
    next_id = max(layer.part.id for layer in layers) + 1
    for lab in range(1, n + 1):
        piece = labels == lab
        if np.count_nonzero(piece) < UNDRAWN_MIN_AREA * w * w or not (core & piece).any():
            continue
        overlap = [int(np.count_nonzero(layer.part.visible & piece)) for layer in out]
        k = int(np.argmax(overlap))
        ring = None
        # A piece that the topmost layer it touches can draw without painting over paper
        # goes to that layer (a star's tip cut short belongs to the star, not to the field
        # around it that segmentation gave its ink to); else to the part holding most of it.
        near = dilate(piece, UNDRAWN_REACH) & ~piece
        touching = [i for i, layer in enumerate(out) if np.count_nonzero(layer.part.amodal & near) >= UNDRAWN_CONTACT]
        top = max(touching, key=lambda i: out[i].order) if touching else k
        if top != k and not out[top].path.filled:
            candidate = _piece_rings(drawing, piece, vectorizer, fit)
            if not candidate.subpaths or paints_paper(out[top].part, candidate):
                candidate = _straight_stub(drawing, piece)
            if candidate is not None and not paints_paper(out[top].part, candidate):
                k, ring = top, candidate
                overlap[k] = max(overlap[k], 1)
        if overlap[k] > 0:
            owner = out[k]
            if ring is not None:
                pass
            elif owner.path.filled:  # an all-ink part drawn by its fill: add the piece's outline
                ring = fit.vectorize(drawing, AmodalPart(id=-1, visible=piece, amodal=piece, kind="thin"))
                if not ring.filled:
                    continue
            else:
                ring = _piece_rings(drawing, piece, vectorizer, fit)
                if not ring.subpaths or paints_paper(owner.part, ring, piece):
                    # Its centre lines, stroked, would cover more paper than ink (or
                    # there are none): a straight one through the ink, if it draws it.
                    ring = _straight_stub(drawing, piece)
                    if ring is None or paints_paper(owner.part, ring, piece):
                        continue
            if not owner.path.filled:
                ring = _open_stubs(ring, w * drawing.canvas.scale)
            stats = dict(owner.path.stats)
            stats["undrawn_rings"] = stats.get("undrawn_rings", 0) + len(ring.subpaths)
            stats["nodes"] = stats.get("nodes", 0) + ring.node_count
            stats["undrawn_nodes"] = stats.get("undrawn_nodes", 0) + ring.node_count
            # What potrace would spend on the same ink: its outline of the piece.
            stats["undrawn_potrace_nodes"] = stats.get("undrawn_potrace_nodes", 0) + potrace_node_count(piece)
            shift = len(owner.path.subpaths)
            path = VectorPath(
                subpaths=owner.path.subpaths + ring.subpaths, closed=owner.path.closed, stats=stats,
                filled=owner.path.filled,
                open_subpaths=owner.path.open_subpaths + tuple(shift + k for k in ring.open_subpaths),
            )
            part = replace(owner.part, amodal=owner.part.amodal | piece)
            out[k] = Layer(part=part, order=owner.order, path=path)
        else:
            part = AmodalPart(
                id=next_id, visible=piece, amodal=piece.copy(), kind="thin", fragments=(next_id,), method="undrawn ink"
            )
            extra.append(Layer(part=part, order=len(layers) + len(extra), path=vectorize(drawing, part, backend=vectorizer)))
            next_id += 1
    return tuple(out) + tuple(extra)


SOLID_READING_BELOW = 0.85
"""Below this fidelity (:func:`ink_fidelity`) of the line-art reading, the solid reading is
tried, and taken when it reproduces the input better by :data:`SOLID_READING_GAIN`.
Line-art icons stay far above it (lucide's worst of 200: 0.887; the tuning cases' worst: 0.94)."""
SOLID_READING_BELOW_OFF_DOMAIN = 0.95
"""The same for an icon that does not look like line art at all (:func:`_domain_warnings`:
ink over 45 % of the canvas, no closed face, or strokes of no common width): solid glyphs
with white details."""
SOLID_READING_GAIN = 0.05


def drawn_ink(drawing, layers: tuple[Layer, ...]):
    """The ink (coverage >= 0.5) of the layers rendered on the drawing's canvas, bool."""
    from semlayer.stages.rasterize import render_svg

    probe = LayeredIcon(
        canvas=drawing.canvas, stroke_width_user=drawing.stroke_width * drawing.canvas.scale, layers=layers,
        drawing=drawing, timings={}, warnings=(), visible_parts=(),
    )
    return render_svg(probe.to_svg().encode(), drawing.canvas) >= 0.5


def ink_fidelity(drawing, layers: tuple[Layer, ...], drawn=None) -> float:
    """IoU of the ink of the layers rendered on the drawing's canvas (``drawn``, when it is
    at hand) and of the drawing's own ink (the silhouette the pipeline read)."""
    import numpy as np

    if drawn is None:
        drawn = drawn_ink(drawing, layers)
    if drawn.shape != drawing.ink.shape:
        return 0.0
    union = int(np.count_nonzero(drawn | drawing.ink))
    return int(np.count_nonzero(drawn & drawing.ink)) / union if union else 1.0


PIECE_READING_BELOW = 0.8
"""A connected piece of ink whose neighbourhood (the piece grown by half a stroke width) the
line-art layers reproduce with an IoU below this is drawn as its solid shape instead
(:func:`_solid_pieces`). On the 370 line drawings of ``cache/train6`` no piece falls below
0.8 (SVG or PNG input; 5 and 4 below 0.85, 11 and 21 below 0.9), nor in 200 icons of
lucide or tabler; in 200 of mingcute, solar, boxicons and simple-icons 3, 4, 4 and 18 icons
have one (bold glyphs, letters in logos). At 0.85 / 0.9 train6 loses 0.06 / 0.11 of visible
mIoU (SVG; PNG 0.05 / 0.55) to pieces of line drawings drawn solid."""
PIECE_READING_GAIN = 0.005
"""... and only when that raises the whole icon's fidelity by at least this."""


def _ink_pieces(drawing):
    """8-connected pieces of ink big enough to draw (a quarter of a stroke width squared):
    ``(labels, [label, ...])``, biggest first."""
    import numpy as np
    from scipy import ndimage

    labels, n = ndimage.label(drawing.ink, structure=np.ones((3, 3), bool))
    if n == 0:
        return labels, []
    sizes = np.bincount(labels.ravel(), minlength=n + 1)
    min_area = max(4.0, 0.25 * float(drawing.stroke_width) ** 2)
    return labels, [int(lab) for lab in np.argsort(-sizes[1:], kind="stable") + 1 if sizes[lab] >= min_area]


def _solid_layers(drawing, masks, vectorizer, first_id: int = 0, first_order: int = 0):
    """``(visible parts, layers)``: each mask one all-ink part drawn by its filled outline."""
    from semlayer.types import AmodalPart, VisiblePart

    visible = tuple(VisiblePart(id=first_id + k, mask=m, kind="thin") for k, m in enumerate(masks))
    layers = tuple(
        Layer(
            part=AmodalPart(id=v.id, visible=v.mask, amodal=v.mask.copy(), kind="thin", fragments=(v.id,), method="solid"),
            order=first_order + k,
            path=vectorize(drawing, AmodalPart(id=v.id, visible=v.mask, amodal=v.mask.copy(), kind="thin"), backend=vectorizer),
        )
        for k, v in enumerate(visible)
    )
    return visible, layers


def _solid_pieces(drawing, layers: tuple[Layer, ...], visible, vectorizer, drawn=None):
    """``(layers, visible parts, warning)`` with each piece of ink that the layers reproduce
    badly (:data:`PIECE_READING_BELOW`) drawn as its solid shape on top, and the layers made
    from it (most of their own ink on it) left out; ``None`` when no piece is that bad or
    the change does not raise the fidelity by :data:`PIECE_READING_GAIN`."""
    import numpy as np

    from semlayer.backends.classical.masks import dilate

    if not layers:
        return None
    ink = drawing.ink
    labels, pieces = _ink_pieces(drawing)
    if len(pieces) < 2:
        return None  # one piece: the whole-icon solid reading decides
    if drawn is None:
        drawn = drawn_ink(drawing, layers)
    if drawn.shape != ink.shape:
        return None
    from scipy import ndimage

    w = float(drawing.stroke_width)
    pad = int(math.ceil(w)) + 2
    boxes = ndimage.find_objects(labels)
    bad = []
    for lab in pieces:
        rows, cols = boxes[lab - 1]
        y0, y1 = max(0, rows.start - pad), rows.stop + pad
        x0, x1 = max(0, cols.start - pad), cols.stop + pad
        near = dilate(labels[y0:y1, x0:x1] == lab, w / 2.0)
        a, b = drawn[y0:y1, x0:x1] & near, ink[y0:y1, x0:x1] & near
        union = int(np.count_nonzero(a | b))
        if union and np.count_nonzero(a & b) / union < PIECE_READING_BELOW:
            bad.append(lab)
    if not bad:
        return None
    kept = []
    dropped: set[int] = set()
    for layer in layers:
        own = labels[layer.part.visible & ink]
        own = own[own > 0]
        if own.size and int(np.bincount(own).argmax()) in bad:
            dropped.update(layer.part.fragments)
            continue
        kept.append(layer)
    next_id = 1 + max([layer.part.id for layer in layers] + [p.id for p in visible])
    solid_visible, solid = _solid_layers(drawing, [labels == lab for lab in bad], vectorizer, next_id, len(kept))
    new = tuple(replace(layer, order=k) for k, layer in enumerate(kept)) + solid
    before, after = ink_fidelity(drawing, layers, drawn), ink_fidelity(drawing, new)
    if after < before + PIECE_READING_GAIN:
        return None
    note = (
        f"{len(bad)} piece{'s' if len(bad) != 1 else ''} of ink the line-art layers drew badly "
        f"{'are' if len(bad) != 1 else 'is'} drawn as solid shape{'s' if len(bad) != 1 else ''} "
        f"(fidelity {before:.0%} -> {after:.0%})"
    )
    kept_visible = tuple(p for p in visible if p.id not in dropped) + solid_visible
    return new, kept_visible, note


def _solid_reading(drawing, layers: tuple[Layer, ...], vectorizer, *, off_domain: bool = False, drawn=None):
    """``(layers, visible parts, warning)`` of the solid reading (each 8-connected piece of
    ink one all-ink part, drawn by its filled outline, holes kept), when the line-art
    reading's fidelity is below :data:`SOLID_READING_BELOW` (``off_domain``:
    :data:`SOLID_READING_BELOW_OFF_DOMAIN`) and the solid reading's beats it by
    :data:`SOLID_READING_GAIN`; else ``None``."""
    fidelity = ink_fidelity(drawing, layers, drawn)
    if fidelity >= (SOLID_READING_BELOW_OFF_DOMAIN if off_domain else SOLID_READING_BELOW):
        return None
    labels, pieces = _ink_pieces(drawing)
    if not pieces:
        return None
    visible, solid = _solid_layers(drawing, [labels == lab for lab in pieces], vectorizer)
    solid_fidelity = ink_fidelity(drawing, solid)
    if solid_fidelity < fidelity + SOLID_READING_GAIN:
        return None
    note = (
        f"the line-art reading reproduced {fidelity:.0%} of the ink; drawn as {len(solid)} solid "
        f"shape{'s' if len(solid) != 1 else ''} instead ({solid_fidelity:.0%})"
    )
    return solid, visible, note


LINE_ART_UNIFORMITY = 0.3
"""Line art has most of its ink's cross-sections about as wide as its stroke
(:attr:`~semlayer.types.Drawing.stroke_uniformity`); below this share the input counts as
not line art. Lowest seen on line art: 0.41 (``cache/train6``, 156 inputs), 0.56 (lucide as
48 px PNGs), 0.38 (as 24 px PNGs); solid glyphs with white details (mdi's map-marker-star,
head-minus), filled tabler and iconoir icons: 0 to 0.26."""


def _ink_left_out(drawing, visible) -> list[str]:
    """Warn of ink that segmentation gave to no part: specks of dust or anti-aliasing that
    are no parts (the classical segmenter's ``min_dot_area``), or what another backend
    missed."""
    import numpy as np

    left = drawing.ink.copy()
    for part in visible:
        left &= ~part.mask
    pixels = int(np.count_nonzero(left))
    if not pixels:
        return []
    from scipy import ndimage

    _, pieces = ndimage.label(left, structure=np.ones((3, 3), bool))
    return [
        f"{pieces} speck{'s' if pieces != 1 else ''} of ink ({pixels} px of the {drawing.shape[1]} x "
        f"{drawing.shape[0]} px silhouette) belong to no part and are left out"
    ]


def _domain_warnings(drawing, visible) -> list[str]:
    """Warn when the input does not look like line art (a solid glyph, say): ink over 45 %
    of the canvas, no closed face, or strokes of no common width. An SVG drawn only with
    strokes of one declared width (``stroke_width_user``: no ink fills) is line art by
    construction, closed face or not: an equal sign, a chevron, a menu's three bars (a
    quarter of lucide's icons have no closed face)."""
    warnings = []
    ink_share = float(drawing.ink.mean())
    closed = sum(1 for p in visible if p.kind == "closed")
    declared = getattr(drawing.source, "stroke_width_user", None) is not None
    uniformity = getattr(drawing, "stroke_uniformity", None)
    if (
        ink_share > 0.45
        or (closed == 0 and not declared)
        or (uniformity is not None and uniformity < LINE_ART_UNIFORMITY)
    ):
        warnings.append(
            "input does not look like line art (dark strokes around light faces); "
            "the layers are a best effort"
        )
    return warnings


def with_layers(icon: LayeredIcon, layers: tuple[Layer, ...]) -> LayeredIcon:
    """A copy of ``icon`` with other layers (for tools that edit the stack)."""
    return replace(icon, layers=layers)
