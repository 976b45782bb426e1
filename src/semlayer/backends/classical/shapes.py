"""Small geometry for the classical completer: polylines, bridges, conic fits, filling.

Points are ``(N, 2)`` float64 ``(x, y)`` in pixels (y down); a pixel ``(col, row)`` covers
``[col, col + 1) x [row, row + 1)``. Closed polylines do not repeat their first point.
"""

from __future__ import annotations

import math

import numpy as np


def signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def arc_length(points: np.ndarray, closed: bool) -> np.ndarray:
    """Cumulative arc length at each vertex (``s[0] = 0``)."""
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(d)])


def perimeter(ring: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(np.vstack([ring, ring[:1]]), axis=0), axis=1).sum())


def resample_closed(ring: np.ndarray, spacing: float = 1.0) -> np.ndarray:
    """Resample a closed polyline at (about) uniform arc-length ``spacing``."""
    pts = np.vstack([ring, ring[:1]])
    s = arc_length(pts, closed=False)
    total = s[-1]
    if total <= 0:
        return ring.copy()
    n = max(8, int(round(total / spacing)))
    t = np.linspace(0.0, total, n, endpoint=False)
    x = np.interp(t, s, pts[:, 0])
    y = np.interp(t, s, pts[:, 1])
    return np.stack([x, y], axis=1)


def tangents_closed(ring: np.ndarray, span: int = 2) -> np.ndarray:
    """Unit tangents of a closed polyline by central differences over ``span`` vertices."""
    d = np.roll(ring, -span, axis=0) - np.roll(ring, span, axis=0)
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return d / np.maximum(n, 1e-12)


def offset_closed(ring: np.ndarray, distance: float | np.ndarray) -> np.ndarray:
    """Offset a closed polyline of positive signed area outward by ``distance`` (a number, or
    one per vertex).

    Vertices move along their outward normals; where the offset folds over itself (a
    concave corner tighter than ``distance``), the vertices that come nearer than
    ``distance`` to the original polyline are dropped, which cuts the swallowtail loops.
    """
    t = tangents_closed(ring, 1)
    normal = np.stack([t[:, 1], -t[:, 0]], axis=1)
    dist = np.asarray(distance, dtype=np.float64)
    out = ring + (dist[:, None] if dist.ndim else dist) * normal
    n = len(ring)
    if n < 4 or dist.max() <= 0:
        return out
    step = float(np.median(np.linalg.norm(np.diff(ring, axis=0), axis=1))) or 1.0
    m = int(np.ceil(2.5 * float(dist.max()) / step)) + 2
    m = min(m, n // 2)
    idx = (np.arange(n)[:, None] + np.arange(-m, m + 1)[None, :]) % n
    d = np.linalg.norm(out[:, None, :] - ring[idx], axis=2).min(axis=1)
    keep = d >= distance - 0.2
    if keep.sum() < 4:
        return out
    return out[keep]


def cubic_points(p0, t0, p3, t3, h0: float, h3: float, n: int) -> np.ndarray:
    """``n`` points (ends included) of the cubic with ends p0, p3 and handles along t0, -t3."""
    p0 = np.asarray(p0, float)
    p3 = np.asarray(p3, float)
    p1 = p0 + h0 * np.asarray(t0, float)
    p2 = p3 - h3 * np.asarray(t3, float)
    t = np.linspace(0.0, 1.0, max(2, n))[:, None]
    mt = 1.0 - t
    return mt**3 * p0 + 3 * mt * mt * t * p1 + 3 * mt * t * t * p2 + t**3 * p3


def bridge_handles(p0, t0, p3, t3) -> tuple[float, float]:
    """Handle lengths of a G1 cubic bridge that follows a circular arc where one fits.

    For tangents symmetric about the chord, an arc of turning angle ``theta`` has handles
    ``(4/3) tan(theta / 4) r`` with ``r = chord / (2 sin(theta / 2))``; otherwise the mean
    of the two half-turns is used. Straight continuations get a third of the chord.
    """
    chord_vec = np.asarray(p3, float) - np.asarray(p0, float)
    chord = float(np.linalg.norm(chord_vec))
    if chord < 1e-9:
        return 0.0, 0.0
    c = chord_vec / chord
    a0 = math.atan2(float(c[0] * t0[1] - c[1] * t0[0]), float(np.dot(c, t0)))
    a3 = math.atan2(float(c[0] * t3[1] - c[1] * t3[0]), float(np.dot(c, t3)))
    half = 0.5 * (abs(a0) + abs(a3))
    if half < 1e-3:
        h = chord / 3.0
    else:
        theta = min(2.0 * half, math.radians(340))
        r = chord / (2.0 * math.sin(theta / 2.0)) if math.sin(theta / 2.0) > 1e-6 else chord
        h = (4.0 / 3.0) * math.tan(theta / 4.0) * r
    h = float(np.clip(h, chord * 0.15, chord * 1.5))
    return h, h


def line_intersection(p0, t0, p1, t1) -> tuple[float, float] | None:
    """Parameters ``(a, b)`` with ``p0 + a t0 == p1 + b t1``; ``None`` when parallel."""
    m = np.array([[t0[0], -t1[0]], [t0[1], -t1[1]]], dtype=float)
    det = float(np.linalg.det(m))
    if abs(det) < 1e-9:
        return None
    a, b = np.linalg.solve(m, np.asarray(p1, float) - np.asarray(p0, float))
    return float(a), float(b)


def fit_ellipse(points: np.ndarray) -> tuple[float, float, float, float, float] | None:
    """Least-squares ellipse ``(cx, cy, a, b, angle)`` through ``points`` (Fitzgibbon's
    direct method on normalised coordinates); ``None`` if no ellipse fits."""
    if len(points) < 6:
        return None
    mean = points.mean(axis=0)
    scale = float(np.abs(points - mean).max()) or 1.0
    x = (points[:, 0] - mean[0]) / scale
    y = (points[:, 1] - mean[1]) / scale
    d1 = np.stack([x * x, x * y, y * y], axis=1)
    d2 = np.stack([x, y, np.ones_like(x)], axis=1)
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    try:
        t = -np.linalg.solve(s3, s2.T)
    except np.linalg.LinAlgError:
        return None
    m = s1 + s2 @ t
    m = np.array([m[2] / 2.0, -m[1], m[0] / 2.0])
    try:
        vals, vecs = np.linalg.eig(m)
    except np.linalg.LinAlgError:
        return None
    vecs = np.real(vecs)
    cond = 4 * vecs[0] * vecs[2] - vecs[1] ** 2
    ok = np.flatnonzero(cond > 0)
    if ok.size == 0:
        return None
    a1 = vecs[:, ok[0]]
    a, b, c = a1
    d, e, f = t @ a1
    den = b * b - 4 * a * c
    if den >= 0:
        return None
    cx = (2 * c * d - b * e) / den
    cy = (2 * a * e - b * d) / den
    num = 2 * (a * e * e + c * d * d - b * d * e + den * f)
    root = math.sqrt((a - c) ** 2 + b * b)
    try:
        ra = -math.sqrt(num * (a + c + root)) / den
        rb = -math.sqrt(num * (a + c - root)) / den
    except ValueError:
        return None
    angle = 0.5 * math.atan2(-b, c - a)
    if not (np.isfinite(ra) and np.isfinite(rb)) or ra <= 0 or rb <= 0:
        return None
    return (
        float(cx * scale + mean[0]),
        float(cy * scale + mean[1]),
        float(ra * scale),
        float(rb * scale),
        float(angle),
    )


def ellipse_points(ellipse, n: int | None = None) -> np.ndarray:
    cx, cy, a, b, ang = ellipse
    if n is None:
        n = max(16, int(2 * math.pi * max(a, b)))
    t = np.linspace(0, 2 * math.pi, n, endpoint=False)
    ca, sa = math.cos(ang), math.sin(ang)
    x = a * np.cos(t)
    y = b * np.sin(t)
    return np.stack([cx + ca * x - sa * y, cy + sa * x + ca * y], axis=1)


def rounded_rect_points(x0: float, y0: float, x1: float, y1: float, radius: float, spacing: float = 1.0) -> np.ndarray:
    """Closed ring ``(N, 2)`` of the rectangle ``[x0, x1] x [y0, y1]`` with its corners
    rounded by ``radius`` (clamped to half the shorter side), positive signed area, points
    about ``spacing`` apart."""
    r = max(0.0, min(float(radius), (x1 - x0) / 2.0, (y1 - y0) / 2.0))
    pieces = []
    # corners in the order of positive signed area (y down): top-left, top-right, ...
    for cx, cy, start in ((x0 + r, y0 + r, math.pi), (x1 - r, y0 + r, 1.5 * math.pi), (x1 - r, y1 - r, 0.0), (x0 + r, y1 - r, 0.5 * math.pi)):
        n = max(2, int(math.ceil(0.5 * math.pi * r / spacing)) + 1)
        t = start + np.linspace(0.0, 0.5 * math.pi, n)
        pieces.append(np.stack([cx + r * np.cos(t), cy + r * np.sin(t)], axis=1))
    ring = []
    for k, arc in enumerate(pieces):
        ring.append(arc)
        nxt = pieces[(k + 1) % 4][0]
        steps = int(np.linalg.norm(nxt - arc[-1]) / spacing)
        if steps > 1:
            t = np.linspace(0.0, 1.0, steps, endpoint=False)[1:, None]
            ring.append(arc[-1] + t * (nxt - arc[-1]))
    out = np.vstack(ring)
    keep = np.ones(len(out), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(out, axis=0), axis=1) > 1e-9
    out = out[keep]
    return out if signed_area(out) > 0 else out[::-1]


def ellipse_distance(ellipse, points: np.ndarray) -> np.ndarray:
    """Approximate distance of points to the ellipse outline (radial, in the ellipse frame)."""
    cx, cy, a, b, ang = ellipse
    ca, sa = math.cos(ang), math.sin(ang)
    dx = points[:, 0] - cx
    dy = points[:, 1] - cy
    u = ca * dx + sa * dy
    v = -sa * dx + ca * dy
    r = np.hypot(u, v)
    phi = np.arctan2(v, u)
    # radius of the ellipse in the direction phi
    re = (a * b) / np.sqrt((b * np.cos(phi)) ** 2 + (a * np.sin(phi)) ** 2)
    return np.abs(r - re)


def fill_rings(rings: list[np.ndarray], shape: tuple[int, int], *, evenodd: bool = False) -> np.ndarray:
    """Rasterize closed polylines (pixel coordinates) to a bool mask: a pixel is inside when
    its centre is (non-zero winding unless ``evenodd``). Only the rings' bounding box is
    rendered."""
    from semlayer import raster

    h, w = shape
    rings = [r for r in rings if len(r) >= 3]
    out = np.zeros(shape, dtype=bool)
    if not rings:
        return out
    allpts = np.vstack(rings)
    x0 = max(0, int(np.floor(allpts[:, 0].min())) - 1)
    y0 = max(0, int(np.floor(allpts[:, 1].min())) - 1)
    x1 = min(w, int(np.ceil(allpts[:, 0].max())) + 2)
    y1 = min(h, int(np.ceil(allpts[:, 1].max())) + 2)
    if x1 <= x0 or y1 <= y0:
        return out
    skia = raster.skia_or_none()
    if skia is None:  # no system OpenGL (see semlayer.raster)
        out[y0:y1, x0:x1] = raster.fill_rings_numpy(rings, (x0, y0), (y1 - y0, x1 - x0), evenodd)
        return out
    surface = skia.Surface(x1 - x0, y1 - y0)
    canvas = surface.getCanvas()
    canvas.clear(skia.ColorBLACK)
    path = skia.Path()
    for ring in rings:
        r = np.asarray(ring, dtype=np.float64)
        path.addPoly(list(map(skia.Point, (r[:, 0] - x0).tolist(), (r[:, 1] - y0).tolist())), True)
    path.setFillType(skia.PathFillType.kEvenOdd if evenodd else skia.PathFillType.kWinding)
    canvas.drawPath(path, skia.Paint(AntiAlias=False, Color=skia.ColorWHITE))
    img = surface.makeImageSnapshot().toarray()
    out[y0:y1, x0:x1] = img[..., 0] > 127
    return out


def hull_vertex_indices(points: np.ndarray) -> np.ndarray:
    """Sorted indices of the exact convex hull's vertices among ``(N, 2)`` points (collinear
    and repeated points left out), empty when the points span no area. The points inside the
    polygon of 16 extreme points are dropped at once (Akl-Toussaint), the monotone chain
    takes the rest; the same vertices as Qhull's, without importing ``scipy.spatial``."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3:
        return np.zeros(0, dtype=np.intp)
    keep = np.arange(len(pts))
    ang = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
    extreme = np.unique((pts @ np.stack([np.cos(ang), np.sin(ang)])).argmax(axis=0))
    poly = pts[extreme]
    if len(poly) >= 3:
        centre = poly.mean(axis=0)
        poly = poly[np.argsort(np.arctan2(poly[:, 1] - centre[1], poly[:, 0] - centre[0]))]
        edge = np.roll(poly, -1, axis=0) - poly
        # Strictly left of every edge of the counter-clockwise polygon: strictly inside.
        cross = edge[None, :, 0] * (pts[:, None, 1] - poly[None, :, 1]) - edge[None, :, 1] * (pts[:, None, 0] - poly[None, :, 0])
        keep = keep[~(cross > 1e-9).all(axis=1)]
    order = keep[np.lexsort((keep, pts[keep, 1], pts[keep, 0]))]

    xy = pts.tolist()  # plain floats: the loop below is several times faster on them

    def half(seq: list[int]) -> list[int]:
        out: list[int] = []
        for i in seq:
            px, py = xy[i]
            while len(out) >= 2:
                ax, ay = xy[out[-2]]
                bx, by = xy[out[-1]]
                if (bx - ax) * (py - ay) - (by - ay) * (px - ax) <= 0:
                    out.pop()
                else:
                    break
            out.append(i)
        return out

    seq = order.tolist()
    chain = half(seq)[:-1] + half(seq[::-1])[:-1]
    if len(chain) < 3:
        return np.zeros(0, dtype=np.intp)
    return np.unique(np.array(chain, dtype=np.intp))


def convex_hull(points: np.ndarray, directions: int = 128) -> np.ndarray:
    """Convex hull of ``(N, 2)`` points as a ring of positive signed area.

    The support points in ``directions`` evenly spread directions are found at once, then
    their hull is taken by the monotone chain: for a shape of radius R the result is within
    ``R (1 - cos(pi / directions))`` of the exact hull (0.06 px for R = 200).
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) > directions:
        ang = np.linspace(0.0, 2.0 * np.pi, directions, endpoint=False)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        pts = pts[np.unique((pts @ dirs.T).argmax(axis=0))]
    pts = np.unique(pts, axis=0)
    if len(pts) < 3:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(seq):
        out: list[np.ndarray] = []
        for p in seq:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) <= 0:
                    out.pop()
                else:
                    break
            out.append(p)
        return out

    lower = half(pts)
    upper = half(pts[::-1])
    ring = np.array(lower[:-1] + upper[:-1])
    if signed_area(ring) < 0:
        ring = ring[::-1]
    return ring
