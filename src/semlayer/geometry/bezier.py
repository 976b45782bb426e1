"""Cubic Bezier maths on numpy batches.

Conventions:

- A cubic is a ``(4, 2)`` float64 array of control points ``P0, P1, P2, P3`` in ``(x, y)``;
  a batch (or a *chain*) is ``(N, 4, 2)``. In a chain, ``curves[i, 3] == curves[i + 1, 0]``;
  a closed chain also has ``curves[-1, 3] == curves[0, 0]``.
- Functions accept a single cubic or a batch and answer in kind: a ``(4, 2)`` input drops the
  leading batch axis of the result.
- Units are whatever the points are in (pixels or user units); nothing here assumes a grid.
  Normals are tangents turned by +90 degrees, ``n = (-t_y, t_x)``: on a y-down screen that is
  to the right of the direction of travel.
- Every function is pure and returns new arrays.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from semlayer.geometry.polyline import as_points, dedupe, detect_corners

# ---------------------------------------------------------------------------------------
# Tolerances and defaults (one place)
# ---------------------------------------------------------------------------------------
ZERO_LENGTH = 1e-9
"""Chords, handles and steps at most this long (relative to the curve's size for
derivatives) count as zero."""
ARC_LENGTH_RTOL = 1e-10
"""Relative accuracy of :func:`arc_length` (composite Gauss-Legendre, panels doubled)."""
ARC_LENGTH_MAX_PANELS = 1024
NEAREST_SAMPLES = 32
"""Samples per segment before the Newton refinement of :func:`nearest`."""
NEAREST_NEWTON_STEPS = 10
NEAREST_CANDIDATES = 3
FIT_REPARAM_FACTOR = 4.0
"""Newton reparametrisation is tried when a fit's error is below this times the tolerance;
above it the points are split straight away."""
FIT_REPARAM_STEPS = 4
FIT_MERGE_REPARAM_FACTOR = 4.0
"""The same threshold for joins of two fitted cubics (2 to 3 saves some time on masks but
leaves tight fits of exact curves with a node or two more)."""
FIT_TANGENT_NEIGHBOURS = 2
"""Neighbours on each side used for the centred tangent at a smooth split point."""
FIT_END_TANGENT_NEIGHBOURS = 3
"""Vertices used for the one-sided tangent at a corner or an open end."""
FIT_PRESPLIT_TURN_DEG = 90.0
"""With per-vertex tangents given, runs are first cut into pieces that turn about this much
(a cubic with fixed end tangents fits up to a quarter circle well): fewer failed fits."""
FIT_END_TANGENT_GROWTH = 4
"""With a tangent window, the one-sided window at a fixed end doubles up to this many times
while the side stays straight."""
FIT_MERGE_MAX_TURN_DEG = 150.0
"""With tangents given, joins whose union would turn more than this are not tried."""
FIT_STRAIGHT_TURN_DEG = 5.0
"""A stretch counts as straight for :func:`fit_polyline`'s ``straight_run`` while its given
tangents turn less than this."""
FIT_SPLIT_SEARCH = 3
"""With per-vertex slack, a split moves to the vertex of least slack within this many
vertices of the worst one."""
FIT_MAX_HANDLE_RATIO = 2.0
"""Least-squares handles longer than this times the fitted points' arc length are
rejected in favour of the chord / 3 heuristic (they make loops)."""
FIT_LINE_SNAP_DEG = 2.0
"""A fitted piece whose points all lie within tolerance of its chord and whose end tangents
are within this angle of the chord (or are corners) becomes an exact straight line."""
CORNER_WINDOW_PER_TOLERANCE = 8.0
"""Default corner-detection window of :func:`fit_polyline`, in units of the tolerance."""
BRIDGE_COS_FLOOR = -0.5
""":func:`bridge` handles stop growing once a tangent is more than 120 degrees off the chord."""
OFFSET_SAMPLES = 64
OFFSET_REFINE_ROUNDS = 4


# ---------------------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------------------
def _batch(curves: np.ndarray, name: str = "curves") -> tuple[np.ndarray, bool]:
    """``(N, 4, 2)`` float64 copy of ``curves`` and whether a single ``(4, 2)`` came in."""
    arr = np.array(curves, dtype=np.float64)
    single = arr.ndim == 2
    if single:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 2):
        raise ValueError(f"{name} must have shape (4, 2) or (N, 4, 2), got {np.shape(curves)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr, single


def _params(t: float | np.ndarray, name: str = "t") -> tuple[np.ndarray, bool]:
    """``(M,)`` float64 parameters and whether a scalar came in."""
    arr = np.asarray(t, dtype=np.float64)
    scalar = arr.ndim == 0
    arr = np.atleast_1d(arr)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a scalar or a 1-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    return arr, scalar


def _shape_out(out: np.ndarray, single: bool, scalar: bool) -> np.ndarray:
    """Drop the parameter axis (1) for a scalar ``t`` and the batch axis (0) for one curve."""
    if scalar:
        out = out[:, 0]
    if single:
        out = out[0]
    return out


def _bernstein(t: np.ndarray) -> np.ndarray:
    """Cubic Bernstein basis ``(M, 4)`` at parameters ``(M,)``."""
    mt = 1.0 - t
    return np.stack([mt * mt * mt, 3.0 * mt * mt * t, 3.0 * mt * t * t, t * t * t], axis=1)


def _unit(v: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    if v.shape != (2,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be a finite (2,) vector, got {v!r}")
    n = float(np.hypot(v[0], v[1]))
    if n <= ZERO_LENGTH:
        raise ValueError(f"{name} must be non-zero")
    return v / n


# ---------------------------------------------------------------------------------------
# Evaluation
# ---------------------------------------------------------------------------------------
def evaluate(curves: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """Points on cubics at parameters ``t``.

    ``curves``: ``(4, 2)`` or ``(N, 4, 2)``; ``t``: scalar or ``(M,)`` (any real value;
    outside ``[0, 1]`` extrapolates). Returns ``(2,)``, ``(M, 2)``, ``(N, 2)`` or
    ``(N, M, 2)``.

    >>> line = np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]])
    >>> evaluate(line, 0.5).tolist()
    [1.5, 0.0]
    """
    c, single = _batch(curves)
    tt, scalar = _params(t)
    out = np.einsum("mk,nkd->nmd", _bernstein(tt), c)
    return _shape_out(out, single, scalar)


def derivative(curves: np.ndarray, t: float | np.ndarray, order: int = 1) -> np.ndarray:
    """First (``order=1``) or second (``order=2``) derivative with respect to ``t``.

    Shapes as in :func:`evaluate`.

    >>> line = np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]])
    >>> derivative(line, 0.3).round(12).tolist()
    [3.0, 0.0]
    """
    c, single = _batch(curves)
    tt, scalar = _params(t)
    mt = 1.0 - tt
    if order == 1:
        d = 3.0 * np.diff(c, axis=1)  # (N, 3, 2)
        basis = np.stack([mt * mt, 2.0 * mt * tt, tt * tt], axis=1)
    elif order == 2:
        d = 6.0 * np.diff(c, n=2, axis=1)  # (N, 2, 2)
        basis = np.stack([mt, tt], axis=1)
    else:
        raise ValueError(f"order must be 1 or 2, got {order}")
    out = np.einsum("mk,nkd->nmd", basis, d)
    return _shape_out(out, single, scalar)


def tangent(curves: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """Unit tangents (direction of increasing ``t``). Shapes as in :func:`evaluate`.

    Where the first derivative vanishes (a handle of zero length at an end, or a cusp) the
    limit direction is used: the second derivative (reversed at ``t = 1``), else the chord.
    Raises ``ValueError`` for a curve whose four control points coincide.

    >>> c = np.array([[0., 0.], [0., 0.], [1., 1.], [2., 1.]])
    >>> tangent(c, 0.0).round(6).tolist()
    [0.707107, 0.707107]
    """
    c, single = _batch(curves)
    tt, scalar = _params(t)
    d1 = derivative(c, tt)  # (N, M, 2)
    size = np.abs(c - c[:, :1]).max(axis=(1, 2))  # (N,)
    if np.any(size <= ZERO_LENGTH):
        raise ValueError("tangent of a curve whose control points all coincide is undefined")
    eps = ZERO_LENGTH * np.maximum(size, 1.0)[:, None]
    n1 = np.hypot(d1[..., 0], d1[..., 1])
    bad = n1 <= eps
    if np.any(bad):
        d2 = derivative(c, tt, order=2)
        sign = np.where(tt >= 1.0, -1.0, 1.0)[None, :, None]
        d1 = np.where(bad[..., None], sign * d2, d1)
        n1 = np.hypot(d1[..., 0], d1[..., 1])
        bad = n1 <= eps
        if np.any(bad):
            chord = np.broadcast_to((c[:, 3] - c[:, 0])[:, None, :], d1.shape)
            d1 = np.where(bad[..., None], chord, d1)
            n1 = np.hypot(d1[..., 0], d1[..., 1])
            if np.any(n1 <= eps):
                raise ValueError("tangent is undefined (closed degenerate curve)")
    out = d1 / n1[..., None]
    return _shape_out(out, single, scalar)


def normal(curves: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """Unit normals ``(-t_y, t_x)`` (to the right of travel with y down). Shapes as in
    :func:`evaluate`.

    >>> normal(np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]]), 0.5).tolist()
    [-0.0, 1.0]
    """
    tg = tangent(curves, t)
    return np.stack([-tg[..., 1], tg[..., 0]], axis=-1)


def curvature(curves: np.ndarray, t: float | np.ndarray) -> np.ndarray:
    """Signed curvature ``(x' y'' - y' x'') / |B'|^3`` (positive turning from +x to +y).
    Shapes as in :func:`evaluate` without the last axis.

    >>> k = np.float64(4 / 3 * (math.sqrt(2) - 1))
    >>> quarter = np.array([[1., 0.], [1., k], [k, 1.], [0., 1.]])
    >>> round(float(curvature(quarter, 0.5)), 2)
    0.99
    """
    d1 = derivative(curves, t)
    d2 = derivative(curves, t, order=2)
    num = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    den = np.hypot(d1[..., 0], d1[..., 1]) ** 3
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.inf)


# ---------------------------------------------------------------------------------------
# Subdivision
# ---------------------------------------------------------------------------------------
def _lerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(1 - t) a + t b``: exact at ``t = 0`` and ``t = 1``."""
    return (1.0 - t) * a + t * b


def split_at(curves: np.ndarray, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact de Casteljau split of each cubic at ``t`` (scalar, or ``(N,)`` one per curve),
    ``0 <= t <= 1``. Returns ``(left, right)``, each shaped like ``curves``; the pieces meet
    at ``left[..., 3, :] == right[..., 0, :]`` and keep the original end points.

    >>> c = np.array([[0., 0.], [1., 2.], [3., 2.], [4., 0.]])
    >>> left, right = split_at(c, 0.5)
    >>> left[3].tolist(), right[0].tolist()
    ([2.0, 1.5], [2.0, 1.5])
    """
    c, single = _batch(curves)
    tt = np.asarray(t, dtype=np.float64)
    if tt.ndim > 1 or (tt.ndim == 1 and len(tt) != len(c)):
        raise ValueError(f"t must be a scalar or one value per curve, got shape {tt.shape}")
    tt = np.broadcast_to(tt, (len(c),))
    if not np.all(np.isfinite(tt)) or np.any((tt < 0.0) | (tt > 1.0)):
        raise ValueError("split parameters must lie in [0, 1]")
    w = tt[:, None]
    p0, p1, p2, p3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
    p01, p12, p23 = _lerp(p0, p1, w), _lerp(p1, p2, w), _lerp(p2, p3, w)
    p012, p123 = _lerp(p01, p12, w), _lerp(p12, p23, w)
    mid = _lerp(p012, p123, w)
    left = np.stack([p0, p01, p012, mid], axis=1)
    right = np.stack([mid.copy(), p123, p23, p3], axis=1)
    if single:
        return left[0], right[0]
    return left, right


def _blossom(c: np.ndarray, t1: np.ndarray, t2: np.ndarray, t3: np.ndarray) -> np.ndarray:
    """Blossom (polar form) of cubics ``(N, 4, 2)`` at ``(t1, t2, t3)``, each ``(N,)``."""
    a = _lerp(c[:, :3], c[:, 1:], t1[:, None, None])
    b = _lerp(a[:, :2], a[:, 1:], t2[:, None, None])
    return _lerp(b[:, 0], b[:, 1], t3[:, None])


def subcurve(curves: np.ndarray, t0: float | np.ndarray, t1: float | np.ndarray) -> np.ndarray:
    """The exact piece of each cubic between parameters ``t0`` and ``t1`` (scalars or
    ``(N,)``; ``t0 > t1`` gives the reversed piece). Shaped like ``curves``.

    >>> c = np.array([[0., 0.], [1., 2.], [3., 2.], [4., 0.]])
    >>> np.allclose(subcurve(c, 0.0, 0.5), split_at(c, 0.5)[0])
    True
    """
    c, single = _batch(curves)
    a = np.broadcast_to(np.asarray(t0, dtype=np.float64), (len(c),))
    b = np.broadcast_to(np.asarray(t1, dtype=np.float64), (len(c),))
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("subcurve parameters must be finite")
    out = np.stack(
        [_blossom(c, a, a, a), _blossom(c, a, a, b), _blossom(c, a, b, b), _blossom(c, b, b, b)],
        axis=1,
    )
    return out[0] if single else out


def split_at_many(curve: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """Split one cubic ``(4, 2)`` at the increasing parameters ``ts`` ``(K,)`` in ``(0, 1)``:
    a chain ``(K + 1, 4, 2)`` whose pieces share end points exactly and whose first and last
    points are the curve's own.

    >>> c = np.array([[0., 0.], [1., 2.], [3., 2.], [4., 0.]])
    >>> chain = split_at_many(c, np.array([0.25, 0.5]))
    >>> chain.shape, bool(np.all(chain[:-1, 3] == chain[1:, 0]))
    ((3, 4, 2), True)
    """
    c, single = _batch(curve, "curve")
    if not single:
        raise ValueError("split_at_many takes one curve (4, 2)")
    tt, _ = _params(ts, "ts")
    if np.any((tt <= 0.0) | (tt >= 1.0)) or np.any(np.diff(tt) <= 0.0):
        raise ValueError("ts must be strictly increasing inside (0, 1)")
    knots = np.concatenate([[0.0], tt, [1.0]])
    k = len(knots) - 1
    cc = np.broadcast_to(c, (k, 4, 2))
    out = subcurve(cc, knots[:-1], knots[1:])
    out[1:, 0] = out[:-1, 3]
    out[0, 0] = c[0, 0]
    out[-1, 3] = c[0, 3]
    return out


def reverse(curves: np.ndarray) -> np.ndarray:
    """Each cubic traversed backwards (control points in reverse order); for a chain,
    :func:`reverse_chain` also reverses the segment order.

    >>> reverse(np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]]))[0].tolist()
    [3.0, 0.0]
    """
    c, single = _batch(curves)
    out = c[:, ::-1].copy()
    return out[0] if single else out


def reverse_chain(chain: np.ndarray) -> np.ndarray:
    """A chain ``(N, 4, 2)`` traversed backwards: the same points, end to start.

    >>> ch = np.array([[[0., 0.], [1., 0.], [2., 0.], [3., 0.]], [[3., 0.], [3., 1.], [3., 2.], [3., 3.]]])
    >>> reverse_chain(ch)[0, 0].tolist()
    [3.0, 3.0]
    """
    c, _ = _batch(chain, "chain")
    return c[::-1, ::-1].copy()


# ---------------------------------------------------------------------------------------
# Measures
# ---------------------------------------------------------------------------------------
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(8)


def _gl_length(c: np.ndarray, a: np.ndarray, b: np.ndarray, panels: int) -> np.ndarray:
    """Composite 8-point Gauss-Legendre length of cubics ``(N, 4, 2)`` over ``[a, b]``."""
    edges = np.linspace(0.0, 1.0, panels + 1)
    lo = a[:, None] + (b - a)[:, None] * edges[None, :-1]  # (N, P)
    half = 0.5 * (b - a)[:, None] / panels  # (N, 1)
    t = lo[:, :, None] + half[:, :, None] * (_GL_NODES + 1.0)[None, None, :]  # (N, P, 8)
    mt = 1.0 - t
    d = 3.0 * np.diff(c, axis=1)  # (N, 3, 2)
    basis = np.stack([mt * mt, 2.0 * mt * t, t * t], axis=-1)  # (N, P, 8, 3)
    deriv = np.einsum("npgk,nkd->npgd", basis, d)
    speed = np.hypot(deriv[..., 0], deriv[..., 1])
    return (speed * _GL_WEIGHTS).sum(axis=(1, 2)) * half[:, 0]


def arc_length(curves: np.ndarray, t0: float | np.ndarray = 0.0, t1: float | np.ndarray = 1.0) -> np.ndarray | float:
    """Arc length of each cubic between ``t0`` and ``t1`` (scalars or ``(N,)``): a float for
    one curve, ``(N,)`` for a batch. Composite Gauss-Legendre with the number of panels
    doubled until the relative change is below :data:`ARC_LENGTH_RTOL`.

    >>> line = np.array([[0., 0.], [1., 1.], [2., 2.], [3., 3.]])
    >>> round(arc_length(line), 12) == round(3 * math.sqrt(2), 12)
    True
    """
    c, single = _batch(curves)
    a = np.broadcast_to(np.asarray(t0, dtype=np.float64), (len(c),)).copy()
    b = np.broadcast_to(np.asarray(t1, dtype=np.float64), (len(c),)).copy()
    panels = 1
    prev = _gl_length(c, a, b, panels)
    while panels < ARC_LENGTH_MAX_PANELS:
        panels *= 2
        cur = _gl_length(c, a, b, panels)
        done = np.abs(cur - prev) <= ARC_LENGTH_RTOL * np.maximum(np.abs(cur), ZERO_LENGTH)
        prev = cur
        if np.all(done):
            break
    return float(prev[0]) if single else prev


def bounding_box(curves: np.ndarray) -> np.ndarray:
    """Exact axis-aligned bounds ``[[xmin, ymin], [xmax, ymax]]`` of each cubic: ``(2, 2)``
    for one curve, ``(N, 2, 2)`` for a batch (extremes from the roots of the derivative).

    >>> c = np.array([[0., 0.], [0., 4.], [4., 4.], [4., 0.]])
    >>> bounding_box(c).tolist()
    [[0.0, 0.0], [4.0, 3.0]]
    """
    c, single = _batch(curves)
    # B'(t)/3 = a t^2 + b t + cc per axis.
    p0, p1, p2, p3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
    qa = -p0 + 3.0 * p1 - 3.0 * p2 + p3
    qb = 2.0 * (p0 - 2.0 * p1 + p2)
    qc = p1 - p0
    cand = [np.zeros_like(qa), np.ones_like(qa)]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = qb * qb - 4.0 * qa * qc
        sq = np.sqrt(np.maximum(disc, 0.0))
        lin = np.abs(qa) <= ZERO_LENGTH * np.maximum(np.abs(qb), 1.0)
        r_lin = np.where(np.abs(qb) > 0, -qc / np.where(qb != 0, qb, 1.0), 0.0)
        den = np.where(lin, 1.0, 2.0 * qa)
        r1 = np.where(lin, r_lin, (-qb + sq) / den)
        r2 = np.where(lin, r_lin, (-qb - sq) / den)
        valid = ~lin & (disc < 0)
        r1 = np.where(valid, 0.0, r1)
        r2 = np.where(valid, 0.0, r2)
    cand += [np.clip(np.nan_to_num(r1), 0.0, 1.0), np.clip(np.nan_to_num(r2), 0.0, 1.0)]
    ts = np.stack(cand, axis=-1)  # (N, 2 axes, 4 candidates)
    lo = np.empty((len(c), 2))
    hi = np.empty((len(c), 2))
    for axis in range(2):
        tt = ts[:, axis, :]  # (N, 4)
        mt = 1.0 - tt
        vals = (
            mt**3 * p0[:, axis, None]
            + 3 * mt**2 * tt * p1[:, axis, None]
            + 3 * mt * tt**2 * p2[:, axis, None]
            + tt**3 * p3[:, axis, None]
        )
        lo[:, axis] = vals.min(axis=1)
        hi[:, axis] = vals.max(axis=1)
    out = np.stack([lo, hi], axis=1)
    return out[0] if single else out


@dataclass(frozen=True)
class Nearest:
    """Closest points of a chain to query points (all arrays ``(M,)`` or ``(M, 2)``)."""

    segment: np.ndarray
    """Index of the segment holding the closest point, int64 ``(M,)``."""
    t: np.ndarray
    """Its parameter on that segment, float64 ``(M,)`` in ``[0, 1]``."""
    point: np.ndarray
    """The closest points, ``(M, 2)``."""
    distance: np.ndarray
    """Euclidean distances, ``(M,)``."""


def nearest(curves: np.ndarray, points: np.ndarray) -> Nearest:
    """The closest point of a set of cubics ``(N, 4, 2)`` (or one ``(4, 2)``) to each query
    point ``(M, 2)``: dense sampling, then Newton steps on ``(B(t) - p) . B'(t) = 0`` from the
    best few samples, clamped to ``[0, 1]``.

    >>> line = np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]])
    >>> r = nearest(line, np.array([[1.5, 2.0], [-1.0, 0.0]]))
    >>> r.distance.round(9).tolist(), r.t.round(9).tolist()
    ([2.0, 1.0], [0.5, 0.0])
    """
    c, _ = _batch(curves)
    q = as_points(points, name="points")
    n = len(c)
    ts = np.linspace(0.0, 1.0, NEAREST_SAMPLES)
    samples = evaluate(c, ts).reshape(-1, 2)  # (N*S, 2)
    k = min(NEAREST_CANDIDATES, len(samples))
    m = len(q)
    chunk = max(1, 2_000_000 // max(1, len(samples)))
    seg_idx = np.empty((m, k), dtype=np.int64)
    t_init = np.empty((m, k))
    for start in range(0, m, chunk):
        qq = q[start : start + chunk]
        d2 = ((qq[:, None, :] - samples[None, :, :]) ** 2).sum(axis=2)
        if k < d2.shape[1]:
            best = np.argpartition(d2, k - 1, axis=1)[:, :k]
        else:
            best = np.broadcast_to(np.arange(d2.shape[1]), d2.shape).copy()
        seg_idx[start : start + chunk] = best // NEAREST_SAMPLES
        t_init[start : start + chunk] = ts[best % NEAREST_SAMPLES]
    seg = seg_idx.ravel()
    t = t_init.ravel()
    pts = np.repeat(q, k, axis=0)
    cc = c[seg]  # (M*k, 4, 2)
    for _ in range(NEAREST_NEWTON_STEPS):
        b = _eval_each(cc, t)
        d1 = _deriv_each(cc, t, 1)
        d2v = _deriv_each(cc, t, 2)
        diff = b - pts
        f = (diff * d1).sum(axis=1)
        fp = (d1 * d1).sum(axis=1) + (diff * d2v).sum(axis=1)
        step = np.where(fp > 0, f / np.where(fp > 0, fp, 1.0), 0.0)
        t = np.clip(t - step, 0.0, 1.0)
    b = _eval_each(cc, t)
    # Compare with the segment ends too (Newton may stop at a boundary local minimum).
    dist = np.hypot(*(b - pts).T).reshape(m, k)
    choice = np.argmin(dist, axis=1)
    rows = np.arange(m)
    seg_out = seg.reshape(m, k)[rows, choice]
    t_out = t.reshape(m, k)[rows, choice]
    pt_out = b.reshape(m, k, 2)[rows, choice]
    ends = np.concatenate([c[:, 0], c[:, 3]])  # (2N, 2)
    de = np.hypot(q[:, None, 0] - ends[None, :, 0], q[:, None, 1] - ends[None, :, 1])
    je = np.argmin(de, axis=1)
    better = de[rows, je] < dist[rows, choice]
    if np.any(better):
        seg_out = np.where(better, je % n, seg_out)
        t_out = np.where(better, (je >= n).astype(np.float64), t_out)
        pt_out = np.where(better[:, None], ends[je], pt_out)
    dist_out = np.hypot(*(pt_out - q).T)
    return Nearest(segment=seg_out, t=t_out, point=pt_out, distance=dist_out)


def point_distance(curves: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance ``(M,)`` from each point ``(M, 2)`` to the nearest of the cubics.

    >>> line = np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]])
    >>> point_distance(line, np.array([[1.0, -2.0]])).round(9).tolist()
    [2.0]
    """
    return nearest(curves, points).distance


def sample_by_length(chain: np.ndarray, spacing: float) -> np.ndarray:
    """Points along a chain of cubics ``(N, 4, 2)`` about ``spacing`` apart in arc length
    (evenly in each cubic's parameter; where the cubics are shorter, as in a polyline of
    100,000 tiny segments, the start of one per ``spacing``), and its end: ``(M, 2)``.

    >>> line = np.array([[[0., 0.], [1., 0.], [2., 0.], [3., 0.]]])
    >>> sample_by_length(line, 1.0)[:, 0].tolist()
    [0.0, 1.0, 2.0, 3.0]
    """
    c, _ = _batch(chain, "chain")
    if not (math.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be positive, got {spacing!r}")
    lengths = np.asarray(arc_length(c), dtype=np.float64).reshape(-1)
    per = np.maximum(1, np.ceil(lengths / spacing).astype(np.int64))
    idx = np.repeat(np.arange(len(c)), per)
    t = (np.arange(len(idx)) - np.repeat(np.cumsum(per) - per, per)) / per[idx]
    at = np.concatenate([[0.0], np.cumsum(lengths)])[idx] + t * lengths[idx]
    # Cubics shorter than the spacing give their start only where it opens a new stretch
    # of ``spacing``; longer ones keep all their samples.
    bins = np.floor(at / spacing)
    keep = np.concatenate([[True], bins[1:] != bins[:-1]]) | (per[idx] > 1)
    points = _eval_each(c[idx[keep]], t[keep])
    return np.concatenate([points, c[-1:, 3]])


def _eval_each(c: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``B_i(t_i)`` for cubics ``(K, 4, 2)`` and parameters ``(K,)``: ``(K, 2)``."""
    return np.einsum("kj,kjd->kd", _bernstein(t), c)


def _deriv_each(c: np.ndarray, t: np.ndarray, order: int) -> np.ndarray:
    mt = 1.0 - t
    if order == 1:
        d = 3.0 * np.diff(c, axis=1)
        basis = np.stack([mt * mt, 2.0 * mt * t, t * t], axis=1)
    else:
        d = 6.0 * np.diff(c, n=2, axis=1)
        basis = np.stack([mt, t], axis=1)
    return np.einsum("kj,kjd->kd", basis, d)


# ---------------------------------------------------------------------------------------
# Construction
# ---------------------------------------------------------------------------------------
def line_cubic(p0: np.ndarray, p1: np.ndarray) -> np.ndarray:
    """The straight cubic from ``p0`` to ``p1`` (handles at a third and two thirds):
    ``(4, 2)`` for ``(2,)`` points, ``(N, 4, 2)`` for ``(N, 2)`` batches.

    >>> line_cubic(np.array([0., 0.]), np.array([3., 0.]))[1].tolist()
    [1.0, 0.0]
    """
    a = np.asarray(p0, dtype=np.float64)
    b = np.asarray(p1, dtype=np.float64)
    if a.shape != b.shape or a.shape[-1:] != (2,) or a.ndim > 2:
        raise ValueError(f"p0 and p1 must both be (2,) or (N, 2), got {a.shape} and {b.shape}")
    d = b - a
    out = np.stack([a, a + d / 3.0, a + 2.0 * d / 3.0, b], axis=-2)
    return out


def polyline_to_cubics(points: np.ndarray, *, closed: bool) -> np.ndarray:
    """Exact conversion of a polyline ``(N, 2)`` into a chain of straight cubics: ``(N - 1,
    4, 2)`` open, ``(N, 4, 2)`` closed (the closing edge added; repeated points dropped).

    >>> polyline_to_cubics(np.array([[0., 0.], [1., 0.], [0., 1.]]), closed=True).shape
    (3, 4, 2)
    """
    pts = dedupe(points, closed=closed)
    if len(pts) < 2:
        raise ValueError("a polyline needs at least two distinct points")
    ends = np.vstack([pts[1:], pts[:1]]) if closed else pts[1:]
    starts = pts if closed else pts[:-1]
    out = line_cubic(starts, ends)
    out[:, 3] = ends
    out[1:, 0] = out[:-1, 3]
    return out


def bridge(p0: np.ndarray, tangent0: np.ndarray, p1: np.ndarray, tangent1: np.ndarray) -> np.ndarray:
    """A G1 cubic from ``p0`` leaving along ``tangent0`` to ``p1`` arriving along
    ``tangent1`` (both directions of travel, any length): ``(4, 2)``.

    The handle at each end is ``2/3 * chord / (1 + cos a)``, ``a`` the angle between that end's
    tangent and the chord; for symmetric tangents this is the classic ``4/3 tan(theta/4) r``
    circular-arc handle, and a straight configuration gives chord / 3 (a line). ``cos a`` is
    floored at :data:`BRIDGE_COS_FLOOR` so handles stay bounded. Raises ``ValueError`` when
    ``p0 == p1`` or a tangent is zero.

    >>> b = bridge(np.array([1., 0.]), np.array([0., 1.]), np.array([0., 1.]), np.array([-1., 0.]))
    >>> round(float(np.linalg.norm(evaluate(b, 0.5))), 6)
    1.0
    """
    a = np.asarray(p0, dtype=np.float64)
    b = np.asarray(p1, dtype=np.float64)
    if a.shape != (2,) or b.shape != (2,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        raise ValueError("bridge end points must be finite (2,) vectors")
    t0 = _unit(tangent0, "tangent0")
    t1 = _unit(tangent1, "tangent1")
    chord_vec = b - a
    chord = float(np.hypot(*chord_vec))
    if chord <= ZERO_LENGTH:
        raise ValueError("bridge end points coincide")
    u = chord_vec / chord
    cos0 = max(float(np.dot(t0, u)), BRIDGE_COS_FLOOR)
    cos1 = max(float(np.dot(t1, u)), BRIDGE_COS_FLOOR)
    h0 = (2.0 / 3.0) * chord / (1.0 + cos0)
    h1 = (2.0 / 3.0) * chord / (1.0 + cos1)
    return np.stack([a, a + h0 * t0, b - h1 * t1, b])


# ---------------------------------------------------------------------------------------
# Fitting (Schneider-style, corner aware)
# ---------------------------------------------------------------------------------------
@dataclass
class _Piece:
    seg: np.ndarray  # (4, 2)
    a: int  # first vertex index (into the fitter's ring; may exceed the period)
    b: int  # last vertex index
    tan_a: np.ndarray
    tan_b: np.ndarray


class _Fitter:
    """Fits runs of a polyline ``P`` between fixed ends (corners or chain ends).

    Indices of a ``period``-ic ring are taken modulo the period, so a run may cross the
    ring's start. ``tol`` is the tolerance of every vertex (tolerance plus its slack).
    Runs never look past ``lo``/``hi`` (the fixed ends) for tangents unless periodic.
    """

    def __init__(
        self,
        pts: np.ndarray,
        tol: np.ndarray,
        lo: int,
        hi: int,
        period: int | None,
        tangent_window: float | None,
        tangents: np.ndarray | None = None,
        anchors: np.ndarray | None = None,
        straight_run: float | None = None,
        rms_tol: float | None = None,
    ) -> None:
        self.P = pts  # modified in place where a vertex becomes a node (see make_node)
        self.T = tangents
        self.A = anchors
        self.straight_run = straight_run
        self.tol = tol
        self.rms_tol = rms_tol
        self.w = 1.0 / (tol * tol)
        self.has_slack = bool(np.ptp(tol) > 0)
        self.lo = lo
        self.hi = hi
        self.period = period
        self.window = tangent_window
        self._cache: dict[tuple[int, int], tuple[np.ndarray, float, int]] = {}
        self._turn: np.ndarray | None = None
        if tangents is not None:
            tt = tangents if period is None else np.vstack([tangents, tangents[:1]])
            ang = np.unwrap(np.arctan2(tt[:, 1], tt[:, 0]))
            self._turn = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(ang)))])
        closed_pts = np.vstack([pts, pts[:1]]) if period is not None else pts
        steps = np.hypot(*np.diff(closed_pts, axis=0).T)
        self.s = np.concatenate([[0.0], np.cumsum(steps)])  # arc length at each vertex
        self.total = float(self.s[-1])

    def for_run(self, lo: int, hi: int) -> "_Fitter":
        """The same polyline (shared arrays and derived data) fitted between ``lo`` and
        ``hi``, with an empty cache."""
        other = copy.copy(self)
        other.lo, other.hi = lo, hi
        other._cache = {}
        return other

    # -- indexing ----------------------------------------------------------------------
    def idx(self, a: int, b: int) -> np.ndarray:
        r = np.arange(a, b + 1)
        return r % self.period if self.period is not None else r

    def arc(self, i: int) -> float:
        """Arc length of (unrolled) vertex ``i``."""
        if self.period is None:
            return float(self.s[i])
        k, r = divmod(i, self.period)
        return float(self.s[r] + k * self.total)

    def at_arc(self, s: float) -> np.ndarray:
        """Point at (unrolled) arc length ``s``."""
        if self.period is None:
            s = min(max(s, self.s[self.lo]), self.s[self.hi])
            return np.array([np.interp(s, self.s, self.P[:, 0]), np.interp(s, self.s, self.P[:, 1])])
        s = s % self.total
        ring = np.vstack([self.P, self.P[:1]])
        return np.array([np.interp(s, self.s, ring[:, 0]), np.interp(s, self.s, ring[:, 1])])

    # -- tangents ----------------------------------------------------------------------
    def centred_tangent(self, i: int) -> np.ndarray:
        """Tangent at a smooth vertex from its neighbours (or ``tangent_window`` of arc)."""
        if self.T is not None:
            return self.T[self.idx(i, i)[0]]
        if self.window is not None:
            s = self.arc(i)
            lo_s = s - self.window
            hi_s = s + self.window
            if self.period is None:
                lo_s = max(lo_s, float(self.s[self.lo]))
                hi_s = min(hi_s, float(self.s[self.hi]))
            d = self.at_arc(hi_s) - self.at_arc(lo_s)
            n = float(np.hypot(*d))
            if n > ZERO_LENGTH:
                return d / n
        k = FIT_TANGENT_NEIGHBOURS
        if self.period is None:
            k = min(k, i - self.lo, self.hi - i)
        for kk in range(max(k, 1), 0, -1):
            j0, j1 = i - kk, i + kk
            if self.period is None:
                j0, j1 = max(j0, self.lo), min(j1, self.hi)
            d = self.P[self.idx(j1, j1)[0]] - self.P[self.idx(j0, j0)[0]]
            n = float(np.hypot(*d))
            if n > ZERO_LENGTH:
                return d / n
        raise ValueError("cannot estimate a tangent among coincident points")

    def end_tangent(self, i: int, forward: bool) -> np.ndarray:
        """One-sided tangent (direction of travel) at a fixed end ``i`` of ``[lo, hi]``: the
        least-squares direction of a line through ``P[i]`` and the next vertices (a
        ``tangent_window`` of arc, or a few vertices), the window doubled while every vertex
        in it stays within its tolerance of that line (straight sides, long windows)."""

        def run_for(length: float | None) -> np.ndarray:
            if forward:
                j = min(i + FIT_END_TANGENT_NEIGHBOURS, self.hi)
                if length is not None:
                    far = int(np.searchsorted(self.s, self.s[i] + length, side="right")) - 1
                    j = int(min(max(far, j), self.hi))
                return self.idx(i, j)
            j = max(i - FIT_END_TANGENT_NEIGHBOURS, self.lo)
            if length is not None:
                near = int(np.searchsorted(self.s, self.s[i] - length, side="left"))
                j = int(max(min(near, j), self.lo))
            return self.idx(j, i)[::-1]

        def direction(ids: np.ndarray) -> np.ndarray:
            run = self.P[ids]
            rel = run - run[0]
            d = rel[-1]
            if len(run) > 2:
                # Principal axis of the scatter about the fixed end (closed form for 2 x 2).
                (sxx, sxy), (_, syy) = (rel.T @ rel).tolist()
                if sxx + syy > ZERO_LENGTH:
                    angle = 0.5 * math.atan2(2.0 * sxy, sxx - syy)
                    axis = np.array([math.cos(angle), math.sin(angle)])
                    d = axis if float(axis @ d) >= 0 else -axis
            n = float(np.hypot(*d))
            if n <= ZERO_LENGTH:
                raise ValueError("cannot fit a run of coincident points")
            return d / n

        ids = run_for(self.window)
        d = direction(ids)
        if self.window is not None:
            length = self.window
            for _ in range(FIT_END_TANGENT_GROWTH):
                length *= 2.0
                wider = run_for(length)
                if len(wider) <= len(ids):
                    break
                dw = direction(wider)
                rel = self.P[wider] - self.P[wider[0]]
                if np.any(np.abs(rel[:, 0] * dw[1] - rel[:, 1] * dw[0]) > self.tol[wider]):
                    break
                ids, d = wider, dw
        return d if forward else -d

    def straight(self, a: int, b: int) -> bool:
        """Whether every vertex of ``a..b`` lies within its tolerance of the chord."""
        ids = self.idx(a, b)
        rel = self.P[ids] - self.P[ids[0]]
        chord = rel[-1]
        n = float(np.hypot(*chord))
        if n <= ZERO_LENGTH:
            return False
        u = chord / n
        tol = self.tol[ids]
        off = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
        along = rel @ u
        return bool(np.all(off <= tol) and np.all(along >= -tol) and np.all(along <= n + tol))

    # -- one cubic ---------------------------------------------------------------------
    def fit_one(
        self, a: int, b: int, ta: np.ndarray, tb: np.ndarray, reparam_factor: float = FIT_REPARAM_FACTOR
    ) -> tuple[np.ndarray, float, int]:
        """Best cubic for vertices ``a..b`` with fixed end tangents.

        Returns ``(seg, worst error / tolerance, index of the worst vertex)``. Attempts are
        remembered by ``(a, b)``: the tangents at a vertex never change during one fit.
        """
        key = (a, b)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        result = self._fit_one(a, b, ta, tb, reparam_factor)
        self._cache[key] = result
        return result

    def _fit_one(
        self, a: int, b: int, ta: np.ndarray, tb: np.ndarray, reparam_factor: float
    ) -> tuple[np.ndarray, float, int]:
        # Written for few numpy calls per iteration: at tens to hundreds of points the cost
        # is the number of calls, not their size.
        ids = self.idx(a, b)
        pts = self.P[ids]
        m = len(pts)
        p0, p3 = pts[0], pts[-1]
        diff = pts[1:] - pts[:-1]
        cum = np.cumsum(np.sqrt((diff * diff).sum(axis=1)))
        arclen = float(cum[-1])
        if m == 2:
            h = arclen / 3.0
            return np.array([p0, p0 + h * ta, p3 - h * tb, p3]), 0.0, a
        w = self.w[ids]
        w2 = w[:, None]
        u = np.empty(m)
        u[0] = 0.0
        np.divide(cum, arclen, out=u[1:])
        ctrl0 = np.array([p0, p0, p3, p3])
        ta_rows = np.zeros((4, 2))
        ta_rows[1] = ta
        tb_rows = np.zeros((4, 2))
        tb_rows[2] = tb
        tans_t = np.array([ta, tb]).T
        dot_ab = float(ta @ tb)
        chord = float(np.hypot(*(p3 - p0)))
        heuristic = (chord if chord > ZERO_LENGTH else arclen) / 3.0
        eps = ZERO_LENGTH * max(arclen, 1.0)
        limit = FIT_MAX_HANDLE_RATIO * arclen
        basis = np.empty((m, 4))
        dbasis = np.empty((m, 3))
        lin = np.empty((m, 2))
        best: tuple[np.ndarray, float, int] | None = None
        for step in range(FIT_REPARAM_STEPS + 1):
            mu = 1.0 - u
            mm = mu * mu
            uu = u * u
            np.multiply(mm, mu, out=basis[:, 0])
            np.multiply(mm, 3.0 * u, out=basis[:, 1])
            np.multiply(uu, 3.0 * mu, out=basis[:, 2])
            np.multiply(uu, u, out=basis[:, 3])
            # Least-squares handle lengths (P1 = P0 + alpha_a ta, P2 = P3 - alpha_b tb).
            rt = (pts - basis @ ctrl0) @ tans_t  # (m, 2): residual . ta, residual . tb
            mid = basis[:, 1:3]
            wb = mid * w2
            (c11, c12), (_, c22) = (wb.T @ mid).tolist()
            x1, x2 = (wb * rt).sum(axis=0).tolist()
            c12 = -c12 * dot_ab
            x2 = -x2
            det = c11 * c22 - c12 * c12
            alpha_a = alpha_b = heuristic
            if abs(det) > ZERO_LENGTH * max(c11 * c22, ZERO_LENGTH):
                aa = (x1 * c22 - c12 * x2) / det
                ab = (c11 * x2 - c12 * x1) / det
                if eps < aa < limit and eps < ab < limit:
                    alpha_a, alpha_b = aa, ab
            seg = ctrl0 + alpha_a * ta_rows - alpha_b * tb_rows
            dev = basis @ seg - pts
            dd = (dev * dev).sum(axis=1)
            d2 = dd * w
            worst = int(d2.argmax())
            ratio = math.sqrt(float(d2[worst]))
            if self.rms_tol is not None:
                # Slack lets single vertices stray; the run as a whole may not.
                ratio = max(ratio, math.sqrt(float(dd.mean())) / self.rms_tol)
            if best is None or ratio < best[1]:
                best = (seg, ratio, a + worst)
            if ratio <= 1.0 or ratio >= reparam_factor or step == FIT_REPARAM_STEPS:
                break
            # Newton step on (B(u) - p) . B'(u) = 0 for every vertex.
            dseg = 3.0 * (seg[1:] - seg[:-1])
            ddseg = 2.0 * (dseg[1:] - dseg[:-1])
            dbasis[:, 0] = mm
            np.multiply(mu, 2.0 * u, out=dbasis[:, 1])
            dbasis[:, 2] = uu
            lin[:, 0] = mu
            lin[:, 1] = u
            d1 = dbasis @ dseg
            num = (dev * d1).sum(axis=1)
            den = (d1 * d1 + dev * (lin @ ddseg)).sum(axis=1)
            step_u = np.zeros(m)
            np.divide(num, den, out=step_u, where=np.abs(den) > ZERO_LENGTH)
            u = np.clip(u - step_u, 0.0, 1.0)
            u[0], u[-1] = 0.0, 1.0
            np.maximum.accumulate(u, out=u)
        if best is None:  # pragma: no cover - the loop runs at least once
            raise RuntimeError("no fit attempted")
        return best

    # -- recursion, merging, straight lines ----------------------------------------------
    def turning(self, a: int, b: int) -> float:
        """Absolute turning (radians) of the given tangents over vertices ``a..b``
        (``inf``-free 0 when no tangents were given)."""
        if self._turn is None:
            return 0.0
        if self.period is None:
            return float(self._turn[b] - self._turn[a])
        total = float(self._turn[-1])
        ka, ra = divmod(a, self.period)
        kb, rb = divmod(b, self.period)
        return float(self._turn[rb] + kb * total - self._turn[ra] - ka * total)

    def make_node(self, i: int) -> None:
        """Vertex ``i`` becomes a node between two cubics: move it to its anchor (a
        de-noised position) when anchors are known."""
        if self.A is not None:
            k = i % self.period if self.period is not None else i
            self.P[k] = self.A[k]

    def presplit(self, a: int, b: int) -> tuple[list[int], set[tuple[int, int]]]:
        """First cuts inside ``a..b`` (given tangents only): at both ends of every straight
        stretch at least ``straight_run`` long (turning less than
        :data:`FIT_STRAIGHT_TURN_DEG`), so that lines and arcs get cubics of their own, then
        inside the other stretches wherever they have turned by another
        :data:`FIT_PRESPLIT_TURN_DEG` (absolute turning, so S-bends count both ways).
        Returns the cuts and the ``(start, end)`` vertex pairs of the straight stretches."""
        if self.T is None or b - a < 4:
            return [], set()
        ids = self.idx(a, b)
        m = len(ids)
        t = self.T[ids]
        ang = np.unwrap(np.arctan2(t[:, 1], t[:, 0]))
        turn = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(ang)))])
        stretches: list[tuple[int, int, bool]] = [(0, m - 1, False)]
        if self.straight_run is not None:
            pts = self.P[ids]
            d = pts[1:] - pts[:-1]
            s = np.concatenate([[0.0], np.cumsum(np.sqrt((d * d).sum(axis=1)))])
            j = np.searchsorted(s, s + self.straight_run)
            ok = j < m
            jj = np.minimum(j, m - 1)
            flat = ok & (turn[jj] - turn <= math.radians(FIT_STRAIGHT_TURN_DEG))
            if flat.any():
                cover = np.zeros(m + 1, dtype=np.int64)
                np.add.at(cover, np.flatnonzero(flat), 1)
                np.add.at(cover, jj[flat] + 1, -1)
                covered = np.cumsum(cover[:m]) > 0
                edges = np.flatnonzero(np.diff(np.concatenate([[0], covered.astype(np.int8), [0]])))
                starts, stops = edges[0::2], edges[1::2] - 1
                stretches = []
                prev = 0
                for st, sp in zip(starts.tolist(), stops.tolist()):
                    if st > prev:
                        stretches.append((prev, st, False))
                    stretches.append((st, sp, True))
                    prev = sp
                if prev < m - 1:
                    stretches.append((prev, m - 1, False))
        cuts: list[int] = []
        step = math.radians(FIT_PRESPLIT_TURN_DEG)
        for lo, hi, straight in stretches:
            cuts += [lo, hi]
            if straight or hi - lo < 4:
                continue
            total = float(turn[hi] - turn[lo])
            pieces = int(math.floor(total / step + 0.5))
            if pieces >= 2:
                levels = turn[lo] + total * np.arange(1, pieces) / pieces
                cuts += np.searchsorted(turn, levels).tolist()
        inner = sorted({c for c in cuts if 2 <= c <= m - 3})
        # Keep cuts at least two vertices apart.
        kept: list[int] = []
        for c in inner:
            if not kept or c - kept[-1] >= 2:
                kept.append(c)
        bounds = [0] + kept + [m - 1]
        straight_pairs = {(a + lo, a + hi) for lo, hi, st in stretches if st}
        straight_pairs = {pr for pr in straight_pairs if pr[0] - a in bounds and pr[1] - a in bounds}
        return [a + c for c in kept], straight_pairs

    def fit(self, a: int, b: int, ta: np.ndarray, tb: np.ndarray) -> list[_Piece]:
        """Split vertices ``a..b`` at the worst vertex until every cubic fits (after a first
        split wherever the tangents have turned by a quarter turn, when tangents are known)."""
        out: list[_Piece] = []
        cuts, straight = self.presplit(a, b)
        for c in cuts:
            self.make_node(c)
        bounds = [a] + cuts + [b]
        tans = [ta] + [self.centred_tangent(c) for c in cuts] + [tb]
        lines = [False] * (len(bounds) - 1)
        for k in range(len(bounds) - 1):
            lo, hi = bounds[k], bounds[k + 1]
            if (lo, hi) in straight and self.straight(lo, hi):
                # A straight stretch: an exact line, its direction shared by its neighbours.
                lines[k] = True
                chord = self.P[self.idx(hi, hi)[0]] - self.P[self.idx(lo, lo)[0]]
                u = chord / float(np.hypot(*chord))
                if k > 0:
                    tans[k] = u
                if k + 1 < len(bounds) - 1:
                    tans[k + 1] = u
        stack = [
            (bounds[k], bounds[k + 1], tans[k], tans[k + 1], lines[k]) for k in range(len(bounds) - 2, -1, -1)
        ]
        while stack:
            i, j, ti, tj, is_line = stack.pop()
            if is_line:
                p_i, p_j = self.P[self.idx(i, i)[0]], self.P[self.idx(j, j)[0]]
                out.append(_Piece(line_cubic(p_i, p_j), i, j, ti, tj))
                continue
            seg, ratio, worst = self.fit_one(i, j, ti, tj)
            if ratio <= 1.0 or j - i < 2:
                out.append(_Piece(seg, i, j, ti, tj))
                continue
            split = min(max(worst, i + 1), j - 1)
            if self.has_slack:
                # Prefer the best-known vertex near the worst one as the new node.
                lo_k, hi_k = max(i + 1, split - FIT_SPLIT_SEARCH), min(j - 1, split + FIT_SPLIT_SEARCH)
                cand = np.arange(lo_k, hi_k + 1)
                split = int(cand[np.argmin(self.tol[self.idx(lo_k, hi_k)])])
            self.make_node(split)
            ts = self.centred_tangent(split)
            stack.append((split, j, ts, tj, False))  # right half below: the left comes out first
            stack.append((i, split, ti, ts, False))
        return out

    def merge(self, pieces: list[_Piece], *, wrap: bool) -> list[_Piece]:
        """Greedily join neighbouring cubics whose union still fits (G1 kept at the ends).

        With ``wrap`` (a periodic ring) the join across the start is tried too and at least
        two pieces are kept (one cubic cannot close smoothly on itself).
        """
        min_pieces = 2 if wrap else 1
        changed = True
        while changed and len(pieces) > min_pieces:
            changed = False
            k = 0
            while k < len(pieces) - (0 if wrap else 1) and len(pieces) > min_pieces:
                across = k + 1 >= len(pieces)
                left = pieces[k]
                right = pieces[0] if across else pieces[k + 1]
                a = left.a
                b = right.b + self.period if across else right.b  # type: ignore[operator]
                if self.turning(a, b) > math.radians(FIT_MERGE_MAX_TURN_DEG):
                    k += 1  # no single cubic turns that far within tolerance
                    continue
                seg, ratio, _ = self.fit_one(a, b, left.tan_a, right.tan_b, FIT_MERGE_REPARAM_FACTOR)
                if across:
                    self._cache.pop((a, b), None)  # indices past the period are not reused
                if ratio <= 1.0:
                    joined = _Piece(seg, a, b, left.tan_a, right.tan_b)
                    if across:
                        # The joined piece starts the ring; the others follow one period on.
                        shift: int = self.period  # type: ignore[assignment]
                        rest = [_Piece(p.seg, p.a + shift, p.b + shift, p.tan_a, p.tan_b) for p in pieces[1:-1]]
                        pieces = [joined] + rest
                    else:
                        pieces = pieces[:k] + [joined] + pieces[k + 2 :]
                    changed = True
                else:
                    k += 1
        return pieces

    def snap_lines(self, pieces: list[_Piece], *, free_ends: tuple[bool, bool]) -> list[_Piece]:
        """Make nearly straight pieces exact lines where that keeps the joins G1."""
        cos_snap = math.cos(math.radians(FIT_LINE_SNAP_DEG))
        out = []
        for pc in pieces:
            p0, p3 = pc.seg[0], pc.seg[3]
            chord = p3 - p0
            n = float(np.hypot(*chord))
            if n <= ZERO_LENGTH:
                out.append(pc)
                continue
            u = chord / n
            ids = self.idx(pc.a, pc.b)
            rel = self.P[ids] - p0
            tol = self.tol[ids]
            off = np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])
            along = rel @ u
            straight = bool(np.all(off <= tol) and np.all(along >= -tol) and np.all(along <= n + tol))
            a_ok = (free_ends[0] and pc.a == self.lo) or float(np.dot(pc.tan_a, u)) >= cos_snap
            b_ok = (free_ends[1] and pc.b == self.hi) or float(np.dot(pc.tan_b, u)) >= cos_snap
            if straight and a_ok and b_ok:
                out.append(_Piece(line_cubic(p0, p3), pc.a, pc.b, u, u))
            else:
                out.append(pc)
        return out


def _assemble(segs: list[np.ndarray], closed: bool) -> np.ndarray:
    out = np.array(segs, dtype=np.float64).reshape(-1, 4, 2)
    if len(out) > 1:
        out[1:, 0] = out[:-1, 3]
    if closed:
        out[-1, 3] = out[0, 0]
    return out


def fit_polyline(
    points: np.ndarray,
    tolerance: float,
    *,
    closed: bool = False,
    corners: np.ndarray | Literal["detect"] | None = "detect",
    corner_window: float | None = None,
    slack: np.ndarray | None = None,
    tangent_window: float | None = None,
    tangents: np.ndarray | None = None,
    anchors: np.ndarray | None = None,
    straight_run: float | None = None,
    start_tangent: np.ndarray | None = None,
    end_tangent: np.ndarray | None = None,
) -> np.ndarray:
    """Fit a chain of cubics to an ordered polyline so that every vertex ``i`` lies within
    ``tolerance + slack[i]`` of the chain (measured at the vertex's fitted parameter, which
    bounds the true distance from above).

    ``points``: ``(N, 2)``; a closed ring lists each vertex once. ``corners``: ``"detect"``
    (:func:`semlayer.geometry.polyline.detect_corners` with ``corner_window``, default
    :data:`CORNER_WINDOW_PER_TOLERANCE` times the tolerance), an array of vertex indices that
    become corners (the chain passes through them with independent tangents), or ``None``.
    Between corners the chain is G1 (shared tangent directions at every join).
    ``slack``: optional ``(N,)`` non-negative extra tolerance per vertex, for vertices known
    only up to an uncertainty (a pixel staircase); vertices are also weighted by
    ``1 / (tolerance + slack)^2`` in the least squares, and with slack each cubic's RMS
    distance to its vertices must also stay within ``tolerance`` (single vertices may use
    their slack, a whole stretch may not). ``tangent_window``: arc length over
    which tangents at splits and corners are estimated (default: a few neighbours).
    ``tangents``: optional ``(N, 2)`` unit tangents (direction of travel) at every vertex,
    used at smooth split points instead of estimates (e.g. from a smoothed copy); runs are
    then first cut where they have turned by :data:`FIT_PRESPLIT_TURN_DEG`. ``anchors``:
    optional ``(N, 2)`` de-noised positions that a vertex takes when it becomes a node at a
    smooth split (corners and open ends keep their own points). ``straight_run``: with
    tangents given, straight stretches at least this long are cut out first, so that lines
    and arcs get cubics of their own (a rounded rectangle's natural nodes). Open
    polylines may have their end tangents (direction of travel) given.

    Method: chord-length parametrisation, least-squares handle lengths with fixed end
    tangents, Newton reparametrisation, split at the worst vertex with a centred tangent
    (Schneider, Graphics Gems 1990); then neighbours are joined greedily while the union still
    fits, and nearly straight pieces between corners become exact lines.

    Returns ``(K, 4, 2)``: consecutive segments share end points exactly, a closed chain ends
    where it starts (at its first corner, if any), an open chain runs from ``points[0]`` to
    ``points[-1]``, and no segment has zero length.

    >>> t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> circle = np.stack([50 * np.cos(t), 50 * np.sin(t)], axis=1)
    >>> chain = fit_polyline(circle, 0.05, closed=True)
    >>> len(chain) <= 6, bool(np.all(chain[-1, 3] == chain[0, 0]))
    (True, True)
    """
    if not (isinstance(tolerance, (int, float)) and math.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be a positive number, got {tolerance!r}")
    if tangent_window is not None and not (math.isfinite(tangent_window) and tangent_window > 0):
        raise ValueError(f"tangent_window must be positive, got {tangent_window!r}")
    raw = as_points(points, min_points=2)
    keep_map = _dedupe_map(raw, closed)
    pts = dedupe(raw, closed=closed)
    if len(pts) < 2 or (closed and len(pts) < 3):
        raise ValueError("fit_polyline needs at least two distinct points (three for a closed ring)")
    n = len(pts)
    tol = np.full(n, float(tolerance))
    if slack is not None:
        sl = np.asarray(slack, dtype=np.float64).ravel()
        if sl.shape != (len(raw),) or not np.all(np.isfinite(sl)) or np.any(sl < 0):
            raise ValueError(f"slack must be {len(raw)} finite non-negative values")
        # A deduplicated vertex keeps the smallest slack of its copies.
        tol_sl = np.full(n, np.inf)
        np.minimum.at(tol_sl, keep_map, sl)
        tol = tol + tol_sl
    tan_all: np.ndarray | None = None
    if tangents is not None:
        tg = np.asarray(tangents, dtype=np.float64)
        if tg.shape != raw.shape or not np.all(np.isfinite(tg)):
            raise ValueError(f"tangents must be finite with shape {raw.shape}")
        norm = np.hypot(*tg.T)
        if np.any(norm <= ZERO_LENGTH):
            # A zero tangent (repeated samples upstream): use the local chord instead.
            prev = np.roll(raw, 1, axis=0) if closed else np.vstack([raw[:1], raw[:-1]])
            nxt = np.roll(raw, -1, axis=0) if closed else np.vstack([raw[1:], raw[-1:]])
            chord = nxt - prev
            bad = norm <= ZERO_LENGTH
            tg = tg.copy()
            tg[bad] = chord[bad]
            norm = np.hypot(*tg.T)
            if np.any(norm <= ZERO_LENGTH):
                tg[norm <= ZERO_LENGTH] = (1.0, 0.0)
                norm = np.hypot(*tg.T)
        tan_all = np.zeros((n, 2))
        tan_all[keep_map] = tg / norm[:, None]
    anc_all: np.ndarray | None = None
    if anchors is not None:
        an = np.asarray(anchors, dtype=np.float64)
        if an.shape != raw.shape or not np.all(np.isfinite(an)):
            raise ValueError(f"anchors must be finite with shape {raw.shape}")
        anc_all = np.zeros((n, 2))
        anc_all[keep_map] = an
    rms_tol = float(tolerance) if slack is not None else None
    corner_idx: np.ndarray
    if isinstance(corners, str):
        if corners != "detect":
            raise ValueError(f"corners must be 'detect', an index array or None, got {corners!r}")
        window = CORNER_WINDOW_PER_TOLERANCE * tolerance if corner_window is None else float(corner_window)
        corner_idx = detect_corners(pts, window, closed=closed) if n >= 3 else np.zeros(0, np.int64)
    elif corners is None:
        corner_idx = np.zeros(0, dtype=np.int64)
    else:
        given = np.asarray(corners, dtype=np.int64).ravel()
        if np.any(given < 0) or np.any(given >= len(raw)):
            raise ValueError(f"corner indices must lie in [0, {len(raw) - 1}]")
        corner_idx = np.unique(keep_map[given])

    def fit_runs(
        ring: np.ndarray,
        ring_tol: np.ndarray,
        ring_tan: np.ndarray | None,
        ring_anc: np.ndarray | None,
        bounds: np.ndarray,
        first: np.ndarray | None,
        last: np.ndarray | None,
    ) -> list[np.ndarray]:
        segs: list[np.ndarray] = []
        base = _Fitter(ring, ring_tol, 0, len(ring) - 1, None, tangent_window, ring_tan, ring_anc, straight_run, rms_tol)
        for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist()):
            f = base.for_run(a, b)
            ta = first if (first is not None and a == bounds[0]) else f.end_tangent(a, True)
            tb = last if (last is not None and b == bounds[-1]) else f.end_tangent(b, False)
            if (first is None or a != bounds[0]) and (last is None or b != bounds[-1]) and f.straight(a, b):
                segs.append(line_cubic(ring[a], ring[b]))  # a straight side between corners
                continue
            pieces = f.merge(f.fit(a, b, ta, tb), wrap=False)
            # A run end may turn into a line's direction unless its tangent was given.
            free = (first is None or a != bounds[0], last is None or b != bounds[-1])
            segs.extend(pc.seg for pc in f.snap_lines(pieces, free_ends=free))
        return segs

    if not closed:
        bounds = np.unique(np.concatenate([[0], corner_idx, [n - 1]]))
        first = None if start_tangent is None else _unit(start_tangent, "start_tangent")
        last = None if end_tangent is None else _unit(end_tangent, "end_tangent")
        return _assemble(fit_runs(pts, tol, tan_all, anc_all, bounds, first, last), closed=False)

    if len(corner_idx) > 0:
        # Rotate so that the ring starts at its first corner; unroll it (last = first).
        start = int(corner_idx[0])
        order = np.concatenate([np.arange(start, n), np.arange(0, start + 1)])
        bounds = np.concatenate([np.sort((corner_idx - start) % n), [n]])
        ring_tan = None if tan_all is None else tan_all[order]
        ring_anc = None if anc_all is None else anc_all[order]
        return _assemble(fit_runs(pts[order], tol[order], ring_tan, ring_anc, bounds, None, None), closed=True)

    # A smooth ring: two halves from a start vertex and the vertex farthest from it, then
    # joins are merged, the one across the start included. With tangents the start is the
    # sharpest bend, so that it never cuts a straight stretch in two.
    if tan_all is not None:
        ang = np.arctan2(tan_all[:, 1], tan_all[:, 0])
        k = max(1, min(FIT_TANGENT_NEIGHBOURS * 2, n // 8))
        bend = np.abs(np.angle(np.exp(1j * (np.roll(ang, -k) - np.roll(ang, k)))))
        start = int(np.argmax(bend))
        if start:
            order = np.roll(np.arange(n), -start)
            pts, tol, tan_all = pts[order], tol[order], tan_all[order]
            anc_all = None if anc_all is None else anc_all[order]
    far = int(np.argmax(np.hypot(*(pts - pts[0]).T)))
    far = min(max(far, 1), n - 1)
    fitter = _Fitter(pts, tol, 0, n, n, tangent_window, tan_all, anc_all, straight_run, rms_tol)
    fitter.make_node(0)
    fitter.make_node(far)
    t0 = fitter.centred_tangent(0)
    tf = fitter.centred_tangent(far)
    pieces = fitter.fit(0, far, t0, tf) + fitter.fit(far, n, tf, t0)
    pieces = fitter.merge(pieces, wrap=True)
    pieces = fitter.snap_lines(pieces, free_ends=(False, False))
    return _assemble([pc.seg for pc in pieces], closed=True)


def _dedupe_map(raw: np.ndarray, closed: bool) -> np.ndarray:
    """For each raw vertex, the index of its representative after :func:`dedupe`."""
    from semlayer.geometry.polyline import DUPLICATE_EPS

    step = np.hypot(*np.diff(raw, axis=0).T)
    idx = np.cumsum(np.concatenate([[True], step > DUPLICATE_EPS])) - 1
    if closed:
        # dedupe() drops trailing copies of the first point: they map to vertex 0.
        kept = len(dedupe(raw, closed=True))
        idx = np.where(idx >= kept, 0, idx)
    return idx


def fit_closed_polyline(points: np.ndarray, tolerance: float, **options: object) -> np.ndarray:
    """Closed cubic chain through a closed polyline ``(N, 2)``, within ``tolerance``:
    :func:`fit_polyline` with ``closed=True`` (same options). ``(K, 4, 2)``.

    >>> square = np.array([[0., 0.], [4., 0.], [4., 4.], [0., 4.]])
    >>> fit_closed_polyline(square, 0.1, corners=np.arange(4)).shape
    (4, 4, 2)
    """
    return fit_polyline(points, tolerance, closed=True, **options)  # type: ignore[arg-type]


def fit_error(curves: np.ndarray, points: np.ndarray) -> float:
    """Largest distance from the points ``(M, 2)`` to the cubics ``(N, 4, 2)``.

    >>> line = np.array([[0., 0.], [1., 0.], [2., 0.], [3., 0.]])
    >>> fit_error(line, np.array([[1., 0.5], [2., -0.25]]))
    0.5
    """
    return float(point_distance(curves, points).max())

# ---------------------------------------------------------------------------------------
# Offsetting
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Offset:
    """An approximate offset curve and its measured error."""

    curves: np.ndarray
    """The offset chain, ``(K, 4, 2)``."""
    max_error: float
    """Largest deviation found of ``|distance to the original| - |d|`` along the chain, and
    of the exact offset samples' distance to the chain."""


def offset(curve: np.ndarray, distance: float, tolerance: float) -> Offset:
    """Approximate the offset of one cubic ``(4, 2)`` by ``distance`` along its normal
    ``(-t_y, t_x)`` (positive: right of travel with y down) with a cubic chain: samples of
    the exact offset are fitted (end tangents kept parallel to the original's), the samples
    are doubled until the measured error is within ``tolerance`` or the rounds run out, and
    the error is returned with the result. Offsets past a centre of curvature (``|d|`` larger
    than the radius of curvature on the offset side) have cusps; there the bound reports the
    deviation honestly rather than meeting the tolerance.

    >>> k = 4 / 3 * (math.sqrt(2) - 1)
    >>> quarter = np.array([[10., 0.], [10., 10 * k], [10 * k, 10.], [0., 10.]])
    >>> off = offset(quarter, -2.0, 0.01)  # the normal points inwards here: -2 goes out
    >>> off.max_error <= 0.01
    True
    """
    c, single = _batch(curve, "curve")
    if not single:
        raise ValueError("offset takes one curve (4, 2)")
    if not math.isfinite(distance):
        raise ValueError("distance must be finite")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise ValueError("tolerance must be positive")
    cc = c[0]
    if abs(distance) <= ZERO_LENGTH:
        return Offset(curves=cc[None].copy(), max_error=0.0)
    t_start = tangent(cc, 0.0)
    t_end = tangent(cc, 1.0)
    samples = OFFSET_SAMPLES
    best: Offset | None = None
    for _ in range(OFFSET_REFINE_ROUNDS):
        t = np.linspace(0.0, 1.0, samples)
        exact = evaluate(cc, t) + distance * normal(cc, t)
        chain = fit_polyline(exact, 0.5 * tolerance, corners=None, start_tangent=t_start, end_tangent=t_end)
        # Deviation of the chain from the offset, measured both ways.
        probe = evaluate(chain, np.linspace(0.0, 1.0, 17)).reshape(-1, 2)
        dev1 = np.abs(point_distance(cc, probe) - abs(distance)).max()
        fine_t = np.linspace(0.0, 1.0, 2 * samples + 1)
        fine = evaluate(cc, fine_t) + distance * normal(cc, fine_t)
        dev2 = point_distance(chain, fine).max()
        result = Offset(curves=chain, max_error=float(max(dev1, dev2)))
        if best is None or result.max_error < best.max_error:
            best = result
        if result.max_error <= tolerance:
            break
        samples *= 2
    if best is None:  # pragma: no cover - OFFSET_REFINE_ROUNDS >= 1
        raise RuntimeError("offset made no attempt")
    return best


# ---------------------------------------------------------------------------------------
# Chain checks
# ---------------------------------------------------------------------------------------
def check_chain(chain: np.ndarray, *, closed: bool, min_length: float = ZERO_LENGTH) -> None:
    """Raise ``ValueError`` unless ``chain`` ``(N, 4, 2)`` is finite, its segments share end
    points exactly, a closed chain ends where it starts, and no segment's control polygon is
    shorter than ``min_length``.

    >>> check_chain(polyline_to_cubics(np.array([[0., 0.], [1., 0.], [0., 1.]]), closed=True), closed=True)
    """
    c, _ = _batch(chain, "chain")
    problems = []
    if len(c) == 0:
        problems.append("no segments")
    else:
        gaps = np.flatnonzero(np.any(c[:-1, 3] != c[1:, 0], axis=1))
        if len(gaps):
            problems.append(f"segments {gaps.tolist()} do not end where the next one starts")
        if closed and np.any(c[-1, 3] != c[0, 0]):
            problems.append("closed chain does not end where it starts")
        poly = np.hypot(*np.diff(c, axis=1).transpose(2, 0, 1)).sum(axis=1)
        short = np.flatnonzero(poly <= min_length)
        if len(short):
            problems.append(f"segments {short.tolist()} have zero length")
    if problems:
        raise ValueError("invalid chain: " + "; ".join(problems))


def ellipse_arc_cubics(
    centre: tuple[float, float],
    radii: tuple[float, float],
    rotation: float,
    start_angle: float,
    sweep: float,
    *,
    start: tuple[float, float] | None = None,
    end: tuple[float, float] | None = None,
    max_sweep: float = math.pi / 2.0,
) -> np.ndarray:
    """Cubics ``(N, 4, 2)`` of the elliptical arc ``centre + R(rotation) (rx cos t, ry sin t)``
    for ``t`` from ``start_angle`` over ``sweep`` radians, one cubic per ``max_sweep`` at most,
    with the classic ``4/3 tan(step/4)`` handles (a quarter circle within 2.7e-4 of its
    radius). ``start``/``end`` replace the computed end points exactly when given.

    >>> arc = ellipse_arc_cubics((0.0, 0.0), (1.0, 1.0), 0.0, 0.0, math.pi / 2)
    >>> np.round(arc[0, [0, 3]], 9).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    cx, cy = centre
    rx, ry = radii
    cos_p, sin_p = math.cos(rotation), math.sin(rotation)
    pieces = max(1, int(math.ceil(abs(sweep) / max_sweep - 1e-9)))
    step = sweep / pieces
    k = 4.0 / 3.0 * math.tan(step / 4.0)
    t = start_angle + step * np.arange(pieces + 1)
    ex, ey = rx * np.cos(t), ry * np.sin(t)
    pts = np.stack([cx + cos_p * ex - sin_p * ey, cy + sin_p * ex + cos_p * ey], axis=1)
    dx, dy = -rx * np.sin(t), ry * np.cos(t)
    der = np.stack([cos_p * dx - sin_p * dy, sin_p * dx + cos_p * dy], axis=1)
    if start is not None:
        pts[0] = start
    if end is not None:
        pts[-1] = end
    out = np.empty((pieces, 4, 2))
    out[:, 0] = pts[:-1]
    out[:, 1] = pts[:-1] + k * der[:-1]
    out[:, 2] = pts[1:] - k * der[1:]
    out[:, 3] = pts[1:]
    return out
