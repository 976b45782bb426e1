"""Which renderer draws: skia-python where it loads, else a renderer with no system library.

skia-python is the renderer of every stage: fast (about 1 ms for a 512 px icon) and the one
every figure in ``docs/measurements.md`` was measured with. On Linux its wheel links the
system's OpenGL libraries (``libGL.so.1``, ``libEGL.so.1``), which desktops have and slim
containers (``python:3.11-slim``, many CI images) do not: there ``import skia`` fails. The
default pipeline then draws with what needs no system library:

- SVG documents with resvg (``resvg-py``, a Rust wheel that links only the C library);
- closed polylines with :func:`fill_rings_numpy`, the pixel-centre rule of skia's aliased
  fill, in numpy;
- stroked centre lines with :func:`stroked_mask_numpy`, the pixels whose centre lies within
  half the stroke of the line (what skia's anti-aliased stroke covers at least half of).

``SEMLAYER_RENDERER=fallback`` picks these on any machine (the tests run the whole pipeline
so); ``skia`` fails where skia cannot load instead of falling back. resvg also draws, where
skia loads, the input documents that use what skia's SVG DOM leaves out
(``stages.rasterize._beyond_skias_svg_dom``). The dataset builders and the benchmark's
reading of ground truth draw with resvg too where skia cannot load. resvg is not asked to
draw geometry far off the canvas (:data:`RESVG_REACH`), where its rasterizer errs or aborts.
"""

from __future__ import annotations

import contextlib
import io
import os
import re

import numpy as np

_UNSET = object()
_skia = _UNSET


def skia_or_none():
    """The ``skia`` module, or ``None`` where it cannot be loaded (or the fallback is asked
    for with ``SEMLAYER_RENDERER=fallback``)."""
    global _skia
    choice = os.environ.get("SEMLAYER_RENDERER", "auto").strip().lower()
    if choice == "fallback":
        return None
    if _skia is _UNSET:
        try:
            import skia
        except ImportError:
            if choice == "skia":
                raise
            skia = None
        _skia = skia
    if _skia is None and choice == "skia":
        import skia  # noqa: F401 - raises the loader's own error
    return _skia


RESVG_REACH = 1e7
"""Pixels from the canvas's origin beyond which resvg is not asked to draw. Its rasterizer
(tiny-skia) loses precision far out: a two-unit line from (-v, -v) to (v, v) across a
24-unit view box at 512 px is drawn right at v = 1e5 (2.1e6 px), 396 of the 262,144 pixels
wrong at 2e5 and 5e5 (1.1e7 px), 1,984 at 1e6, 16 % more ink than it has at 1e7; where a
path or a stroke reaches about 2e9 px it panics, and at some sizes the panic's clean-up
panics again and aborts the whole process (exit 134, no Python error). Documents beyond
this reach go to skia where it loads, else are refused."""

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_VIEW_BOX = re.compile(r"<(?:\w+:)?svg\b[^>]*?\bviewBox\s*=\s*[\"']([^\"']*)[\"']", re.S)
_STROKE_WIDTH = re.compile(r"stroke-width\s*[:=]\s*[\"']?\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")


def resvg_reach(text: str, width: int, height: int) -> float:
    """How far from the canvas's origin, in pixels, the document may draw (a bound, not the
    drawing's box): every number in it (coordinates, lengths, stroke widths) times the view
    box's scale; where transforms could carry geometry further or that bound passes
    :data:`RESVG_REACH`, the shapes' boxes with their strokes after transforms
    (svgelements), and the stroke widths the document declares."""
    values = [abs(float(v)) for v in _NUMBER.findall(text)]
    biggest = max(values, default=0.0)
    scale = float(max(width, height))
    match = _VIEW_BOX.search(text)
    if match:
        box = [abs(float(v)) for v in _NUMBER.findall(match.group(1))[2:4]]
        if len(box) == 2 and min(box) > 0:
            scale = max(width, height) / min(box)
    bound = biggest * scale
    if bound <= RESVG_REACH and "transform" not in text:
        return bound
    import svgelements as se

    try:
        doc = se.SVG.parse(io.BytesIO(text.encode("utf-8")), reify=True)
        # svgelements places the document at its own size; resvg scales that to the canvas
        own = min(float(doc.width or 0.0), float(doc.height or 0.0))
        factor = max(width, height) / own if own > 0 else scale
        reach = 0.0
        for elem in doc.elements():
            if isinstance(elem, se.Shape) and not isinstance(elem, se.SVGText):
                box = elem.bbox(with_stroke=True)
                if box is not None:
                    reach = max(reach, *(abs(float(v)) * factor for v in box))
    except Exception:  # svgelements raises assorted errors on odd input: keep the plain bound
        return bound
    widths = [abs(float(v)) for v in _STROKE_WIDTH.findall(text)]
    return max(reach, max(widths, default=0.0) * scale)


def render_svg_rgb_resvg(data: bytes, width: int, height: int, *, check_reach: bool = True) -> np.ndarray:
    """An SVG document drawn by resvg on a white ``(height, width)`` canvas, uint8 RGB.
    The document's own width, height and viewBox place it, as skia's SVG DOM does. One it
    cannot draw (a panic, or geometry beyond :data:`RESVG_REACH`) is an
    :class:`~semlayer.errors.InputError`; what a panic prints on the standard error is
    dropped (the error says it in one line). ``check_reach=False`` skips the check, for
    documents drawn from the pipeline's own paths (traced on the canvas: the preview sheet)."""
    from PIL import Image

    import resvg_py

    from semlayer.errors import InputError

    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    reach = resvg_reach(text, width, height) if check_reach else 0.0
    if not reach <= RESVG_REACH:
        raise InputError(
            f"SVG could not be rendered (resvg: it draws {reach:.3g} px from the canvas, beyond its reach of {RESVG_REACH:.0e})"
        )
    try:
        with _panic_output_dropped():
            png = resvg_py.svg_to_bytes(
                svg_string=text, width=int(width), height=int(height), background="#ffffff", skip_system_fonts=True
            )
    except BaseException as exc:  # a Rust panic arrives as pyo3's PanicException, a BaseException
        if not isinstance(exc, Exception) and type(exc).__name__ != "PanicException":
            raise  # KeyboardInterrupt, SystemExit, a batch's time limit
        raise InputError(f"SVG could not be rendered (resvg: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    image = Image.open(io.BytesIO(bytes(png))).convert("RGB")
    if image.size != (width, height):  # resvg keeps the document's aspect ratio
        canvas = Image.new("RGB", (width, height), (255, 255, 255))
        canvas.paste(image, (0, 0))
        image = canvas
    return np.asarray(image)


@contextlib.contextmanager
def _panic_output_dropped():
    """Run the block with the process's standard error (file descriptor 2, where Rust's
    panic hook writes) going to a temporary file: what was written there is passed on when
    the block ends normally and dropped when it raises (a panic's message and backtrace)."""
    import sys
    import tempfile

    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no standard error to redirect
        saved = None
    if saved is None:
        yield
        return
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        except BaseException:
            os.dup2(saved, 2)
            os.close(saved)
            raise
        os.dup2(saved, 2)
        os.close(saved)
        held.seek(0)
        written = held.read()
        if written:
            os.write(2, written)


def fill_rings_numpy(rings: list[np.ndarray], origin: tuple[int, int], size: tuple[int, int], evenodd: bool) -> np.ndarray:
    """Closed polylines filled on the grid of ``size = (h, w)`` pixels whose top left pixel
    is ``origin = (x0, y0)``: a pixel is inside when its centre is (non-zero winding unless
    ``evenodd``); bool (h, w)."""
    h, w = size
    x0, y0 = origin
    starts = np.vstack([np.asarray(r, dtype=np.float64) for r in rings]) - (x0, y0)
    ends = np.vstack([np.roll(np.asarray(r, dtype=np.float64), -1, axis=0) for r in rings]) - (x0, y0)
    ya, yb = starts[:, 1], ends[:, 1]
    keep = ya != yb
    xa, xb, ya, yb = starts[keep, 0], ends[keep, 0], ya[keep], yb[keep]
    direction = np.where(yb > ya, 1, -1)
    lo, hi = np.minimum(ya, yb), np.maximum(ya, yb)
    # Rows whose centre (r + 0.5) lies in [lo, hi): r from ceil(lo - 0.5) to ceil(hi - 0.5) - 1.
    r0 = np.clip(np.ceil(lo - 0.5).astype(np.int64), 0, h)
    r1 = np.clip(np.ceil(hi - 0.5).astype(np.int64), 0, h)
    counts = r1 - r0
    winding = np.zeros((h, w + 1), dtype=np.int32)
    if counts.sum() > 0:
        edge = np.repeat(np.arange(len(counts)), counts)
        rows = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(r0, counts)
        yc = rows + 0.5
        t = (yc - ya[edge]) / (yb[edge] - ya[edge])
        xc = xa[edge] + t * (xb[edge] - xa[edge])
        # The pixels right of the crossing: their centre c + 0.5 > xc.
        col = np.clip(np.floor(xc - 0.5).astype(np.int64) + 1, 0, w)
        np.add.at(winding, (rows, col), direction[edge])
    total = np.cumsum(winding, axis=1)[:, :w]
    return (total % 2 == 1) if evenodd else (total != 0)


def stroked_mask_numpy(chains, shift: np.ndarray, size: tuple[int, int], width: float) -> np.ndarray:
    """The pixels of a ``size = (h, w)`` grid whose centre lies within ``width / 2`` of the
    cubic ``chains`` (segments of 4 points, moved by ``shift``): a stroke with round caps
    and joins; bool (h, w)."""
    from scipy.spatial import cKDTree

    h, w = size
    out = np.zeros((h, w), dtype=bool)
    points = []
    for sub in chains:
        if len(sub) == 0:
            continue
        ctrl = np.asarray(sub, dtype=np.float64) + shift
        ctrl[1:, 0] = ctrl[:-1, 3]  # each segment starts where the last ended, as a path does
        for seg in ctrl:
            span = float(np.abs(np.diff(seg, axis=0)).sum())
            n = max(2, int(np.ceil(span / 0.25)) + 1)
            t = np.linspace(0.0, 1.0, n)[:, None]
            mt = 1.0 - t
            points.append(mt**3 * seg[0] + 3 * mt**2 * t * seg[1] + 3 * mt * t**2 * seg[2] + t**3 * seg[3])
    if not points or h == 0 or w == 0:
        return out
    tree = cKDTree(np.vstack(points))
    ys, xs = np.mgrid[0:h, 0:w]
    centres = np.column_stack([xs.ravel() + 0.5, ys.ravel() + 0.5])
    # Samples every 0.25 px at most lie within 0.125 px of the curve.
    dist, _ = tree.query(centres, k=1, distance_upper_bound=width / 2.0 + 0.125)
    out.ravel()[:] = dist <= width / 2.0
    return out
