"""From bool masks to sub-pixel contours, and the shape of a stroked region.

Pixel-grid conventions (see :mod:`semlayer.types`): masks are bool ``(H, W)`` indexed
``[row, col]``; pixel ``(col, row)`` covers ``[col, col + 1) x [row, row + 1)`` and is sampled
at its centre ``(col + 0.5, row + 0.5)``; points are ``(x, y)`` float64 with y down. Outside
the array counts as background.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from semlayer.geometry.polyline import signed_area

LATTICE_SLACK = 0.01
"""Pixels this much farther than a radius still count as within it (here and in
:mod:`semlayer.backends.classical.masks`): pixel centres lie at lattice distances (3 px,
sqrt(10) px, ...), and a measured radius a hair short of one (half of a stroke width
measured 5.9999 px where it is 6) would otherwise drop a whole ring of pixels (an outline's
hull test then let chords paint where a 6.0 px stroke width kept them off: one case's
fidelity 92.8 -> 87.0 %)."""

# Tolerances and defaults of this module (one place).
MIN_CONTOUR_AREA = 0.75
"""Rings enclosing less than this many square pixels are dropped (single-pixel specks keep
0.5 px^2 rings of marching squares; anything larger is kept)."""
ANCHOR_SMOOTHING = 32
"""Binomial ``[1, 2, 1] / 4`` passes (as a Gaussian of ``sqrt(passes / 2)`` vertices, here
4, about 3 px) behind a ring's de-noised vertex positions."""
TANGENT_SMOOTHING = 32
"""The same for tangents (kept separate: stronger smoothing, 6 px, gave no better fits): tangents of the staircase itself wobble by
tens of degrees; a circle's smoothed copy shrinks, but its tangents keep their directions."""
SMOOTHING_MIN_VERTICES_PER_SIGMA = 10.0
"""A polyline of N vertices is smoothed with sigma at most N / this."""
BAND_EDT_RADIUS = 16
"""Above this radius :func:`band_distance` uses scipy's full Euclidean distance transform."""
VERTEX_UNCERTAINTY = 0.5
"""A marching-squares vertex of a bool mask lies half-way between a pixel centre inside and
one outside: the true boundary crosses that grid edge anywhere within +-0.5 px of it."""


def band_distance(mask: np.ndarray, radius: float) -> np.ndarray:
    """Euclidean distance from each ``True`` pixel centre to the nearest ``False`` pixel
    centre (outside the array counts as ``False``), exact up to ``radius`` and clipped there;
    ``False`` pixels get 0. float32 ``(H, W)``.

    Separable and band-limited: a horizontal pass finds each pixel's distance to the nearest
    background pixel in its row, then ``2 * ceil(radius) + 1`` vertical shifts take the
    minimum of ``dy^2 + g^2`` (Felzenszwalb & Huttenlocher's decomposition, cut at the band).
    Costs about ``radius`` array passes, a few ms at 512 x 512, where a full EDT costs 25 ms;
    past :data:`BAND_EDT_RADIUS` it hands over to scipy's full transform.

    >>> m = np.zeros((7, 7), bool); m[1:6, 1:6] = True
    >>> band_distance(m, 5)[3].tolist()
    [0.0, 1.0, 2.0, 3.0, 2.0, 1.0, 0.0]
    """
    m = np.asarray(mask)
    if m.dtype != bool or m.ndim != 2:
        raise ValueError(f"mask must be a 2-D bool array, got {m.dtype} {m.shape}")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be positive, got {radius}")
    h, w = m.shape
    r = int(math.ceil(radius))
    if r > BAND_EDT_RADIUS:
        # Wide bands cost a pass per pixel of radius; scipy's exact transform costs the same
        # at any radius.
        from scipy.ndimage import distance_transform_edt

        full = distance_transform_edt(np.pad(m, 1))[1:-1, 1:-1].astype(np.float32)
        np.minimum(full, np.float32(radius), out=full)
        full[~m] = 0.0
        return full
    big = r + 1
    # g: distance to the nearest background pixel in the same row, clipped at big: the
    # number of k in [0, big) for which the window [x - k, x + k] is all foreground.
    padded = np.zeros((h, w + 2 * big), dtype=bool)
    padded[:, big : big + w] = m
    # Squared distances up to 2 (r + 1)^2 must fit the integer type.
    itype = np.uint16 if 2 * (big * big) < np.iinfo(np.uint16).max else np.uint32
    alive = m.copy()
    g = alive.astype(itype)
    for k in range(1, big):
        alive &= padded[:, big - k : big - k + w]
        alive &= padded[:, big + k : big + k + w]
        if not alive.any():
            break
        g += alive
    g2 = g * g
    # Vertical pass: d^2 = min over dy of dy^2 + g(row + dy)^2; the rows just outside the
    # array are background (g = 0 there, so d^2 <= dy^2 for the nearest one).
    d2 = g2.copy()
    for dy in range(1, min(r, h - 1) + 1):
        dd = itype(dy * dy)
        np.minimum(d2[dy:], g2[:-dy] + dd, out=d2[dy:])
        np.minimum(d2[:-dy], g2[dy:] + dd, out=d2[:-dy])
    rows = np.arange(h)
    edge = np.minimum(np.minimum(rows + 1, h - rows), big).astype(itype)
    np.minimum(d2, (edge * edge)[:, None], out=d2)
    out = np.sqrt(d2, dtype=np.float32)
    np.minimum(out, np.float32(radius), out=out)
    out[~m] = 0.0
    return out


def shape_from_painted(painted: np.ndarray, stroke_width: float) -> np.ndarray:
    """The region whose stroke of width ``stroke_width`` (pixels) paints ``painted``: the
    pixels whose centre is more than ``stroke_width / 2`` from every unpainted pixel centre.
    bool ``(H, W)``.

    A bitmap paints the pixels whose centre lies within ``w / 2`` of the shape, so every
    centre inside the shape sees its nearest unpainted centre more than ``w / 2`` away:
    thresholding the centre-to-centre distance at ``w / 2`` (no half-pixel shift) keeps the
    whole digitized shape, and dilating the result by ``w / 2`` the same way gives the
    painted region back (IoU above 0.99 on disks and rectangles, strokes 2-9 px).

    >>> p = np.zeros((9, 9), bool); p[1:8, 1:8] = True
    >>> int(shape_from_painted(p, 4.0).sum())
    9
    """
    p = np.asarray(painted)
    if p.dtype != bool or p.ndim != 2:
        raise ValueError(f"painted must be a 2-D bool array, got {p.dtype} {p.shape}")
    if not (math.isfinite(stroke_width) and stroke_width >= 0):
        raise ValueError(f"stroke_width must be >= 0, got {stroke_width}")
    half = stroke_width / 2.0
    if half <= 0:
        return p.copy()
    return band_distance(p, half + 1.0) > half + LATTICE_SLACK


def dilate(mask: np.ndarray, radius: float) -> np.ndarray:
    """Pixels whose centre is within ``radius`` of a ``True`` pixel centre (a disc
    dilation), bool ``(H, W)``; the counterpart of :func:`shape_from_painted`.

    >>> m = np.zeros((5, 5), bool); m[2, 2] = True
    >>> int(dilate(m, 1.0).sum())
    5
    """
    m = np.asarray(mask)
    if m.dtype != bool or m.ndim != 2:
        raise ValueError(f"mask must be a 2-D bool array, got {m.dtype} {m.shape}")
    if radius <= 0:
        return m.copy()
    # Distance from background centres to the nearest mask centre = band distance of ~m,
    # with the outside of the array counted as background (not as mask).
    pad = int(math.ceil(radius)) + 1
    inv = np.pad(~m, pad, constant_values=True)
    d = band_distance(inv, radius + 1.0)[pad:-pad, pad:-pad]
    return m | (d <= radius + LATTICE_SLACK)


@dataclass(frozen=True)
class Contour:
    """One closed boundary ring of a mask, in pixel coordinates."""

    points: np.ndarray
    """``(N, 2)`` float64 ``(x, y)``; each vertex once (not repeated at the end)."""
    slack: np.ndarray
    """``(N,)`` how far (px) the true boundary may lie from each vertex along the normal."""
    tangents: np.ndarray
    """``(N, 2)`` unit tangents (direction of travel) of a smoothed copy of the ring."""
    anchors: np.ndarray
    """``(N, 2)`` de-noised vertex positions: the smoothed ring with its shrinkage undone
    to second order (see :func:`polyline_frame`)."""
    hole: bool
    """``True`` for the ring around a hole; outer rings run clockwise on screen
    (positive :func:`semlayer.geometry.polyline.signed_area`), holes the other way."""

    @property
    def area(self) -> float:
        return abs(signed_area(self.points))


def _odd_extend(run: np.ndarray, pad: int) -> np.ndarray:
    """An open run ``(N, 2)`` extended by ``pad`` vertices at each end by point reflection
    through its end points (which keeps the end tangents of a smoothed copy)."""
    pad = min(pad, len(run) - 1)
    if pad <= 0:
        return run
    head = 2.0 * run[0] - run[pad:0:-1]
    tail = 2.0 * run[-1] - run[-2 : -pad - 2 : -1]
    return np.vstack([head, run, tail])


def _smooth_frame(p: np.ndarray, sigma: float, sigma_t: float, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Tangent-smoothed copy (Gaussian of ``sigma_t`` vertices) and de-shrunk smoothed copy
    (``sigma``) of ``p`` ``(N, 2)``: smoothing moves a curve by about ``sigma^2 / 2`` times its
    second derivative, which the de-shrunk copy subtracts again."""
    from scipy.ndimage import gaussian_filter1d

    if sigma <= 0:
        anchors = p.copy()
        sm = anchors
    else:
        sm = gaussian_filter1d(p, sigma, axis=0, mode=mode)
        anchors = sm - 0.5 * sigma * sigma * gaussian_filter1d(p, sigma, axis=0, order=2, mode=mode)
    if sigma_t != sigma:
        sm = gaussian_filter1d(p, sigma_t, axis=0, mode=mode) if sigma_t > 0 else p
    return sm, anchors


def polyline_frame(
    points: np.ndarray,
    *,
    closed: bool,
    corners: np.ndarray | None = None,
    passes: int = ANCHOR_SMOOTHING,
    tangent_passes: int = TANGENT_SMOOTHING,
) -> tuple[np.ndarray, np.ndarray]:
    """Unit tangents and de-noised positions ``(N, 2)`` each of a polyline ``(N, 2)``, read
    off copies smoothed by Gaussians equivalent to ``tangent_passes`` and ``passes``
    binomial passes (sigma ``sqrt(passes / 2)`` vertices); positions have the smoothing's
    shrinkage undone to second order.

    A closed ring without ``corners`` is smoothed round; otherwise each run between corners
    (and the ends of an open polyline) is smoothed on its own with its ends reflected through
    themselves, so nothing blends the two sides of a corner, and corners and ends keep their
    own positions.

    >>> t, a = polyline_frame(np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]]), closed=True,
    ...                       passes=0, tangent_passes=0)
    >>> t[0].round(6).tolist(), a[2].tolist()
    ([0.707107, -0.707107], [1.0, 1.0])
    """
    p = np.asarray(points, dtype=np.float64)
    n = len(p)
    if n < 2:
        raise ValueError("a polyline needs at least two points")
    # Small rings and short runs get proportionally less smoothing (a Gaussian that spans a
    # good part of a ring shrinks it more than the second-order correction restores).
    limit = n / SMOOTHING_MIN_VERTICES_PER_SIGMA
    sigma = min(math.sqrt(passes / 2.0), limit)
    sigma_t = min(math.sqrt(tangent_passes / 2.0), limit)
    c = np.zeros(0, np.int64) if corners is None else np.unique(np.asarray(corners, dtype=np.int64))
    if closed and len(c) == 0:
        sm, anchors = _smooth_frame(p, sigma, sigma_t, "wrap")
        d = np.roll(sm, -1, axis=0) - np.roll(sm, 1, axis=0)
    else:
        if closed:
            bounds = np.concatenate([c, [c[0] + n]])
        else:
            bounds = np.unique(np.concatenate([[0], c, [n - 1]]))
        d = np.zeros_like(p)
        anchors = p.copy()
        pad = int(math.ceil(4 * max(sigma, sigma_t))) + 1
        for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
            ids = np.arange(a, b + 1) % n
            run = p[ids]
            ext = _odd_extend(run, pad)
            off = (len(ext) - len(run)) // 2
            sm, anc = _smooth_frame(ext, sigma, sigma_t, "nearest")
            if off >= 1:
                dr = sm[off + 1 : off + len(run) + 1] - sm[off - 1 : off + len(run) - 1]
            else:
                dr = np.gradient(sm, axis=0)
            # Interior vertices take the run's values; run ends keep their own positions and,
            # at corners, the tangent of the run that leaves them (open ends: their own run).
            d[ids[1:-1]] = dr[1:-1]
            anchors[ids[1:-1]] = anc[off + 1 : off + len(run) - 1]
            if a == bounds[0] and not closed:
                d[ids[0]] = dr[0]
            if b == bounds[-1] and not closed:
                d[ids[-1]] = dr[-1]
            if closed or a != bounds[0]:
                d[ids[0]] = dr[0]
    norm = np.hypot(d[:, 0], d[:, 1])
    bad = norm <= 1e-12
    if np.any(bad):
        fallback = np.gradient(p, axis=0) if not closed else np.roll(p, -1, axis=0) - np.roll(p, 1, axis=0)
        d = np.where(bad[:, None], fallback, d)
        norm = np.hypot(d[:, 0], d[:, 1])
    return d / np.maximum(norm, 1e-12)[:, None], anchors


def vertex_slack(axis_is_x: np.ndarray, tangents: np.ndarray) -> np.ndarray:
    """Uncertainty along the normal of marching-squares vertices: a vertex between two
    column centres (``axis_is_x``) is known up to +-0.5 px in x, one between two row
    centres up to +-0.5 px in y; along the normal ``n = (-t_y, t_x)`` that is
    ``0.5 |n_x|`` or ``0.5 |n_y|``. ``(N,)``.

    >>> vertex_slack(np.array([True, False]), np.array([[1., 0.], [1., 0.]])).tolist()
    [0.0, 0.5]
    """
    t = np.asarray(tangents, dtype=np.float64)
    return VERTEX_UNCERTAINTY * np.where(np.asarray(axis_is_x, bool), np.abs(t[:, 1]), np.abs(t[:, 0]))


def crack_rings(mask: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Boundary rings of a bool mask ``(H, W)`` through the midpoints of its *cracks* (the
    pixel sides between a foreground and a background pixel), which are also the vertices
    marching squares puts half-way between inside and outside pixel centres.

    Each crack is directed so that the foreground lies on its right on screen: outer rings run
    clockwise (positive :func:`semlayer.geometry.polyline.signed_area`), holes the other
    way. Where two foreground pixels touch only at a corner the rings keep them apart
    (4-connected foreground). Returns ``[(points (N, 2), axis_is_x (N,)), ...]``:
    ``axis_is_x`` marks the vertices of vertical cracks (between two pixels side by side),
    whose position along x is what the grid leaves uncertain.

    >>> m = np.zeros((3, 3), bool); m[1, 1] = True
    >>> [p.tolist() for p, _ in crack_rings(m)]
    [[[1.5, 1.0], [2.0, 1.5], [1.5, 2.0], [1.0, 1.5]]]
    """
    m = np.asarray(mask)
    if m.dtype != bool or m.ndim != 2:
        raise ValueError(f"mask must be a 2-D bool array, got {m.dtype} {m.shape}")
    h, w = m.shape
    pm = np.pad(m, 1)
    stride = w + 3  # corner ids: (y + 1) * stride + (x + 1), x in [-1, w + 1]
    # Horizontal cracks between padded rows i and i + 1 at padded column c: y = i, x in [c-1, c].
    hi, hc = np.nonzero(pm[1:, :] != pm[:-1, :])
    h_lower_fg = pm[hi + 1, hc]
    h_start_x = np.where(h_lower_fg, hc - 1, hc)
    h_end_x = np.where(h_lower_fg, hc, hc - 1)
    h_owner = np.where(h_lower_fg, (hi + 1) * (w + 2) + hc, hi * (w + 2) + hc)
    h_start = (hi + 1) * stride + (h_start_x + 1)
    h_end = (hi + 1) * stride + (h_end_x + 1)
    h_mid = np.stack([hc - 0.5, hi.astype(np.float64)], axis=1)
    # Vertical cracks between padded columns j and j + 1 at padded row r: x = j, y in [r-1, r].
    vr, vj = np.nonzero(pm[:, 1:] != pm[:, :-1])
    v_left_fg = pm[vr, vj]
    v_start_y = np.where(v_left_fg, vr - 1, vr)
    v_end_y = np.where(v_left_fg, vr, vr - 1)
    v_owner = np.where(v_left_fg, vr * (w + 2) + vj, vr * (w + 2) + vj + 1)
    v_start = (v_start_y + 1) * stride + (vj + 1)
    v_end = (v_end_y + 1) * stride + (vj + 1)
    v_mid = np.stack([vj.astype(np.float64), vr - 0.5], axis=1)
    start = np.concatenate([h_start, v_start])
    end = np.concatenate([h_end, v_end])
    owner = np.concatenate([h_owner, v_owner])
    mids = np.concatenate([h_mid, v_mid])
    axis_is_x = np.concatenate([np.zeros(len(hi), bool), np.ones(len(vr), bool)])
    n = len(start)
    if n == 0:
        return []
    # Successor of each crack: the crack leaving its end corner (at a corner with two, the
    # one around the same foreground pixel).
    order = np.argsort(start, kind="stable")
    start_sorted = start[order]
    pos = np.searchsorted(start_sorted, end)
    first = order[pos]
    second = order[np.minimum(pos + 1, n - 1)]
    saddle = (pos + 1 < n) & (start_sorted[np.minimum(pos + 1, n - 1)] == end)
    succ = np.where(saddle & (owner[first] != owner), second, first)
    nxt = succ.tolist()
    seen = bytearray(n)
    rings = []
    for k0 in range(n):
        if seen[k0]:
            continue
        ring = []
        k = k0
        while not seen[k]:
            seen[k] = 1
            ring.append(k)
            k = nxt[k]
        ids = np.array(ring)
        rings.append((mids[ids], axis_is_x[ids]))
    return rings


def mask_contours(mask: np.ndarray, *, min_area: float = MIN_CONTOUR_AREA) -> list[Contour]:
    """All boundary rings of a bool mask ``(H, W)`` (:func:`crack_rings`: the marching-squares
    vertices half-way between inside and outside pixel centres, 4-connected foreground),
    with each vertex's slack, smoothed tangent and de-noised position. Outer rings first
    (clockwise on screen), larger first; holes after them.

    >>> m = np.zeros((6, 6), bool); m[1:5, 1:5] = True; m[2:4, 2:4] = False
    >>> [(c.hole, round(c.area, 2)) for c in mask_contours(m)]
    [(False, 15.5), (True, 3.5)]
    """
    m = np.asarray(mask)
    if m.dtype != bool or m.ndim != 2:
        raise ValueError(f"mask must be a 2-D bool array, got {m.dtype} {m.shape}")
    if not m.any():
        return []
    out: list[Contour] = []
    for pts, axis_is_x in crack_rings(m):
        area = signed_area(pts)
        if abs(area) < min_area:
            continue
        tangents, anchors = polyline_frame(pts, closed=True)
        out.append(
            Contour(
                points=pts,
                slack=vertex_slack(axis_is_x, tangents),
                tangents=tangents,
                anchors=anchors,
                hole=bool(area < 0),
            )
        )
    out.sort(key=lambda c: (c.hole, -c.area))
    return out
