"""Polyline utilities: arc length, orientation, corner detection and corner sharpening.

Polylines are ``(N, 2)`` float64 arrays of ``(x, y)`` points. A *closed* polyline lists each
vertex once (its last point is not a copy of the first); an *open* one runs from ``points[0]``
to ``points[-1]``. Lengths and windows are in the polyline's own units (pixels or user units).
With y pointing down (the pixel grid), a positive :func:`signed_area` means the ring runs
clockwise on screen.
"""

from __future__ import annotations

import math

import numpy as np

# Tolerances and defaults of this module (one place).
DUPLICATE_EPS = 1e-9
"""Consecutive points closer than this are one point."""
CORNER_ANGLE_DEG = 50.0
"""Smallest turning angle, over the corner window on each side, that can make a corner."""
CORNER_RATIO = 1.45
"""A corner turns over the window about as much as over twice the window; a smooth bend
turns about twice as much. Candidates whose wide turning exceeds this ratio times the
narrow turning are bends, not corners."""
SHARPEN_MIN_ANGLE_DEG = 20.0
SHARPEN_STRAIGHT_TOL = 0.6
"""A side counts as straight while its vertices stay this close to their line (a pixel
staircase strays up to about 0.5)."""
"""Corners whose two side lines meet at less than this are left as they are."""


def as_points(points: np.ndarray, *, name: str = "points", min_points: int = 1) -> np.ndarray:
    """Validate and copy an ``(N, 2)`` array of finite points to float64.

    >>> as_points([[0, 0], [1, 2]]).shape
    (2, 2)
    """
    arr = np.array(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must have shape (N, 2), got {arr.shape}")
    if len(arr) < min_points:
        raise ValueError(f"{name} needs at least {min_points} points, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr


def dedupe(points: np.ndarray, *, closed: bool = False, eps: float = DUPLICATE_EPS) -> np.ndarray:
    """Drop consecutive duplicate points (and, for closed rings, a last point equal to the
    first). Returns a new ``(M, 2)`` array, ``M <= N``.

    >>> dedupe(np.array([[0., 0.], [0., 0.], [1., 0.], [0., 0.]]), closed=True).tolist()
    [[0.0, 0.0], [1.0, 0.0]]
    """
    pts = as_points(points)
    if len(pts) < 2:
        return pts.copy()
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    keep = np.concatenate([[True], step > eps])
    out = pts[keep]
    if closed:
        while len(out) > 1 and np.linalg.norm(out[-1] - out[0]) <= eps:
            out = out[:-1]
    return out


def cumulative_length(points: np.ndarray, *, closed: bool = False) -> np.ndarray:
    """Arc length at each vertex, starting at 0: ``(N,)``; closed rings get ``(N + 1,)``
    with the closing edge's end (the ring's perimeter) last.

    >>> cumulative_length(np.array([[0., 0.], [3., 4.], [3., 5.]])).tolist()
    [0.0, 5.0, 6.0]
    """
    pts = as_points(points)
    if closed:
        pts = np.vstack([pts, pts[:1]])
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(step)])


def signed_area(points: np.ndarray) -> float:
    """Shoelace area of a closed ring ``(N, 2)``: positive when the ring turns from +x to +y
    (clockwise on screen with y down, counter-clockwise in a y-up frame).

    >>> signed_area(np.array([[0., 0.], [1., 0.], [1., 1.], [0., 1.]]))
    1.0
    """
    pts = as_points(points)
    x, y = pts[:, 0], pts[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def _sample_at(points: np.ndarray, s_all: np.ndarray, queries: np.ndarray, closed: bool) -> np.ndarray:
    """Points at arc lengths ``queries`` (clamped for open polylines, wrapped for closed)."""
    if closed:
        pts = np.vstack([points, points[:1]])
        total = s_all[-1]
        q = np.mod(queries, total)
    else:
        pts = points
        q = np.clip(queries, 0.0, s_all[-1])
    x = np.interp(q, s_all, pts[:, 0])
    y = np.interp(q, s_all, pts[:, 1])
    return np.stack([x, y], axis=1)


def turning_angles(points: np.ndarray, window: float, *, closed: bool = False) -> np.ndarray:
    """Absolute turning angle (radians, in ``[0, pi]``) at each vertex between the chords to
    the points ``window`` arc length before and after it. ``(N,)`` for ``(N, 2)`` input;
    open polylines get 0 at their two ends.

    >>> a = turning_angles(np.array([[0., 0.], [1., 0.], [2., 0.], [2., 1.], [2., 2.]]), 1.0)
    >>> round(float(np.degrees(a[2])), 6)
    90.0
    """
    pts = dedupe(points, closed=closed)
    if len(pts) != len(as_points(points)):
        raise ValueError("turning_angles needs a polyline without repeated consecutive points")
    if window <= 0:
        raise ValueError(f"window must be positive, got {window}")
    n = len(pts)
    if n < 3:
        return np.zeros(n)
    s_all = cumulative_length(pts, closed=closed)
    s = s_all[:n]
    before = _sample_at(pts, s_all, s - window, closed)
    after = _sample_at(pts, s_all, s + window, closed)
    u = pts - before
    v = after - pts
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    dot = np.einsum("ij,ij->i", u, v)
    ang = np.abs(np.arctan2(cross, dot))
    if not closed:
        ang[0] = 0.0
        ang[-1] = 0.0
    return ang


def detect_corners(
    points: np.ndarray,
    window: float,
    *,
    closed: bool = False,
    min_angle_deg: float = CORNER_ANGLE_DEG,
    ratio: float = CORNER_RATIO,
) -> np.ndarray:
    """Indices of corner vertices, sorted ``(K,)`` int64.

    A corner turns by at least ``min_angle_deg`` over ``window`` arc length on each side and
    by less than ``ratio`` times that over twice the window (a circle of any radius turns
    twice as much over the doubled window, so it has no corners). Corners closer than
    ``window`` keep only the sharper one. The ends of an open polyline are never reported.

    >>> sq = np.array([[x, 0.] for x in range(10)] + [[9., y] for y in range(1, 10)])
    >>> detect_corners(sq, 2.0).tolist()
    [9]
    """
    pts = as_points(points)
    n = len(pts)
    if n < 3:
        return np.zeros(0, dtype=np.int64)
    if closed:
        perimeter = cumulative_length(pts, closed=True)[-1]
        window = min(window, perimeter / 5.0)
        if window <= 0:
            return np.zeros(0, dtype=np.int64)
    narrow = turning_angles(pts, window, closed=closed)
    wide = turning_angles(pts, 2.0 * window, closed=closed)
    cand = np.flatnonzero((narrow >= math.radians(min_angle_deg)) & (wide <= ratio * narrow))
    if len(cand) == 0:
        return np.zeros(0, dtype=np.int64)
    s_all = cumulative_length(pts, closed=closed)
    total = s_all[-1]
    order = cand[np.argsort(-narrow[cand], kind="stable")]
    accepted: list[int] = []
    for i in order:
        ok = True
        for j in accepted:
            d = abs(s_all[i] - s_all[j])
            if closed:
                d = min(d, total - d)
            if d < window:
                ok = False
                break
        if ok:
            accepted.append(int(i))
    return np.array(sorted(accepted), dtype=np.int64)


def _line_through(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Least-squares line (centroid, unit direction) of ``(K, 2)`` points, or ``None``."""
    if len(pts) < 2:
        return None
    c = pts.sum(axis=0) / len(pts)
    d = pts - c
    (sxx, sxy), (_, syy) = (d.T @ d).tolist()
    if sxx + syy <= DUPLICATE_EPS * DUPLICATE_EPS:
        return None
    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)  # principal axis of the 2x2 scatter
    direction = np.array([math.cos(angle), math.sin(angle)])
    # Orient along the traversal.
    if np.dot(pts[-1] - pts[0], direction) < 0:
        direction = -direction
    return c, direction


def _side_line(
    pts_ext: np.ndarray,
    s_ext: np.ndarray,
    s_c: float,
    side: float,
    cut: float,
    reach: float,
    max_reach: float | None,
    room: float,
    straight_tol: float,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Line through the vertices ``cut..cut + reach`` of arc from a corner at arc length
    ``s_c`` on one side (``side`` -1 before, +1 after), the window doubled while the side
    stays straight. ``pts_ext`` / ``s_ext``: the vertices and their increasing arc lengths
    (a closed ring unrolled three times)."""

    def window(r: float) -> np.ndarray:
        if side > 0:
            i0 = int(np.searchsorted(s_ext, s_c + cut, side="left"))
            i1 = int(np.searchsorted(s_ext, s_c + cut + r, side="right"))
            return pts_ext[i0:i1]
        i0 = int(np.searchsorted(s_ext, s_c - cut - r, side="left"))
        i1 = int(np.searchsorted(s_ext, s_c - cut, side="right"))
        return pts_ext[i0:i1][::-1]

    line = _line_through(window(reach))
    if line is None or max_reach is None:
        return line
    r = reach
    while 2.0 * r <= max_reach and 2.0 * r <= room:
        cand_pts = window(2.0 * r)
        cand = _line_through(cand_pts)
        if cand is None:
            break
        c0, d0 = cand
        rel_p = cand_pts - c0
        resid = np.abs(rel_p[:, 0] * d0[1] - rel_p[:, 1] * d0[0])
        if resid.max() > straight_tol:
            break
        line, r = cand, 2.0 * r
    return line


def sharpen_corners(
    points: np.ndarray,
    corners: np.ndarray,
    *,
    closed: bool,
    cut: float,
    reach: float,
    max_reach: float | None = None,
    straight_tol: float = SHARPEN_STRAIGHT_TOL,
    max_shift: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Restore corners that smoothing has rounded: replace the vertices within ``cut`` arc
    length of each corner by the intersection of lines fitted to the vertices between
    ``cut`` and ``cut + reach`` on either side. With ``max_reach``, a side's window doubles
    (up to ``max_reach``, and never into the next corner's cut) while its vertices stay within
    ``straight_tol`` of their line: long straight sides give accurate corners.

    ``cut`` may be a scalar or one value per corner. A corner is left as it is when its two
    lines are nearly parallel, when the intersection lies more than ``max_shift`` (default
    ``2 * cut``) from the corner vertex, or when its window overlaps a neighbour's.
    Returns ``(new_points (M, 2), new_corners (K,), source (M,))``, ``source[i]`` being the
    input vertex that output vertex ``i`` stands for; inputs are not modified.

    >>> pts = np.array([[0., 0.], [1., 0.], [2., 0.], [2.8, 0.2], [3., 1.], [3., 2.], [3., 3.]])
    >>> p, c, src = sharpen_corners(pts, np.array([3]), closed=False, cut=0.9, reach=2.5)
    >>> p[c[0]].round(6).tolist(), src.tolist()
    ([3.0, 0.0], [0, 1, 3, 5, 6])
    """
    pts = as_points(points)
    idx = np.asarray(corners, dtype=np.int64).ravel()
    if len(idx) == 0:
        return pts.copy(), idx.copy(), np.arange(len(pts))
    if np.any(idx < 0) or np.any(idx >= len(pts)):
        raise ValueError("corner indices out of range")
    cuts = np.broadcast_to(np.asarray(cut, dtype=np.float64), idx.shape).copy()
    if np.any(cuts <= 0) or reach <= 0:
        raise ValueError("cut and reach must be positive")
    n = len(pts)
    s_all = cumulative_length(pts, closed=closed)
    total = s_all[-1]
    s = s_all[:n]
    order = np.argsort(idx)
    idx, cuts = idx[order], cuts[order]
    replaced = np.zeros(n, dtype=bool)
    new_corner_pos: dict[int, np.ndarray] = {}
    span = cuts + reach
    m = len(idx)
    if closed:
        pts_ext = np.vstack([pts, pts, pts])
        s_ext = np.concatenate([s - total, s, s + total])
    else:
        pts_ext, s_ext = pts, s
    for k, (c, cc) in enumerate(zip(idx, cuts)):
        # Arc to the neighbouring corners (or the ends of an open polyline).
        if closed:
            gap_prev = (s[c] - s[idx[k - 1]]) % total if m > 1 else total
            gap_next = (s[idx[(k + 1) % m]] - s[c]) % total if m > 1 else total
            cut_prev = cuts[k - 1] if m > 1 else cc
            cut_next = cuts[(k + 1) % m] if m > 1 else cc
            span_prev = span[k - 1] if m > 1 else span[k]
            span_next = span[(k + 1) % m] if m > 1 else span[k]
        else:
            gap_prev = s[c] - (s[idx[k - 1]] if k > 0 else 0.0)
            gap_next = (s[idx[k + 1]] if k < m - 1 else total) - s[c]
            cut_prev = cuts[k - 1] if k > 0 else 0.0
            cut_next = cuts[k + 1] if k < m - 1 else 0.0
            # Towards a free end only the cut must fit (the side line needs two vertices).
            span_prev = span[k - 1] if k > 0 else -reach
            span_next = span[k + 1] if k < m - 1 else -reach
        # Windows of neighbouring corners must not overlap.
        if gap_prev < span[k] + span_prev or gap_next < span[k] + span_next:
            continue
        rel = s - s[c]
        if closed:
            rel = (rel + total / 2.0) % total - total / 2.0
        room_b = gap_prev - cut_prev - cc
        room_a = gap_next - cut_next - cc
        if closed and m == 1:
            room_b = room_a = total / 2.0 - cc
        lb = _side_line(pts_ext, s_ext, float(s[c]), -1.0, cc, reach, max_reach, room_b, straight_tol)
        la = _side_line(pts_ext, s_ext, float(s[c]), 1.0, cc, reach, max_reach, room_a, straight_tol)
        if lb is None or la is None:
            continue
        (cb, db), (ca, da) = lb, la
        sin_angle = db[0] * da[1] - db[1] * da[0]
        if abs(sin_angle) < math.sin(math.radians(SHARPEN_MIN_ANGLE_DEG)):
            continue
        # cb + u db = ca + v da
        rhs = ca - cb
        u = (rhs[0] * da[1] - rhs[1] * da[0]) / sin_angle
        x = cb + u * db
        limit = 2.0 * cc if max_shift is None else max_shift
        if not np.all(np.isfinite(x)) or np.linalg.norm(x - pts[c]) > limit:
            continue
        inside = np.abs(rel) < cc
        replaced |= inside
        replaced[c] = False
        new_corner_pos[int(c)] = x
    source = np.flatnonzero(~replaced)
    out = pts[source].copy()
    for i, x in new_corner_pos.items():
        out[np.searchsorted(source, i)] = x
    out_corners = np.searchsorted(source, idx)
    return out, out_corners.astype(np.int64), source
