"""potrace's result on a part's mask, computed faster than by ``potracer`` alone.

The pure-Python ``potracer`` (potrace's algorithm, line by line) spends most of its time on
a part's mask in searching the whole canvas for the next path to trace, in walking the path
through a numpy array pixel by pixel, and in two loops per point of the path: ``calc_lon``
(for each point, the farthest point it sees along a straight line) and the penalties of
``bestpolygon``'s candidate edges. Here:

- the mask is cropped to the part with a margin wide enough that every neighbourhood
  potrace looks at (the turn policy's majority test reaches four pixels out) reads the same
  pixels as on the whole canvas, and the path points are shifted back, so every later stage
  sees the absolute coordinates it would (its choices between near-equal fits depend on
  them, through rounding);
- the walk reads a list copy of the bitmap (:func:`pathlist`);
- ``calc_lon`` runs for all points of a path at once, in numpy, integer for integer the
  same computation (:func:`calc_lon`);
- ``bestpolygon``'s penalties are computed all at once, with the same floating-point
  operations in the same order (:func:`bestpolygon`);
- every other stage (sums, vertex adjustment, smoothing, curve optimisation) is
  ``potracer``'s own function.

The result is ``potracer``'s, curve for curve and bit for bit: checked against
``potrace.Bitmap.trace`` on the 172 shape masks of twelve dev cases and on the 1,661 shape
masks of 120 training cases (SVG and PNG input), and in ``tests/backends/test_fastpotrace.py``.
``benchmarks/potrace_speed.py`` (one core, the twelve dev cases): 9.4 ms per mask where
``potracer`` takes 19.5 ms. If the installed ``potracer`` lacks the functions used here,
:func:`trace` falls back to ``potrace.Bitmap(~mask).trace()``.
"""

from __future__ import annotations

import math

import numpy as np

MARGIN = 6
"""Pixels kept round the mask's ink when cropping: potrace's turn policy reads up to four
pixels beyond a path point, and a read outside the array counts otherwise than a read of a
blank pixel, so the crop must keep every read inside it."""

_STAGES = ("xor_path", "_Path", "_Point", "_calc_sums", "_adjust_vertices", "reverse", "_smooth", "_opticurve")


def _core():
    """potracer's module with the stage functions, or ``None``."""
    try:
        from potrace import potrace as core  # type: ignore[import-untyped]
    except ImportError:  # pragma: no cover - potracer is a dependency
        return None
    return core if all(hasattr(core, name) for name in _STAGES) and hasattr(core, "Path") else None


def _crop(mask: np.ndarray) -> tuple[np.ndarray, int, int]:
    """``mask`` cut to its ink plus :data:`MARGIN` (never past its own edges), and the
    row and column of the cut's origin."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    r0 = max(0, int(rows[0]) - MARGIN)
    c0 = max(0, int(cols[0]) - MARGIN)
    r1 = min(mask.shape[0], int(rows[-1]) + 1 + MARGIN)
    c1 = min(mask.shape[1], int(cols[-1]) + 1 + MARGIN)
    return mask[r0:r1, c0:c1], r0, c0


def trace(mask: np.ndarray, *, turdsize: int = 2, alphamax: float = 1.0, opttolerance: float = 0.2):
    """potrace's curves for the bool mask ``(H, W)`` (ink ``True``), as ``potracer``'s
    ``Bitmap(~mask).trace()`` returns them (a ``potrace.Path``: a list of curves), in the
    coordinates of the whole mask."""
    return trace_many([mask], turdsize=turdsize, alphamax=alphamax, opttolerance=opttolerance)[0]


def trace_many(masks: list, *, turdsize: int = 2, alphamax: float = 1.0, opttolerance: float = 0.2) -> list:
    """:func:`trace` of each mask, with the straight-line search of all their paths run
    together (:func:`calc_lon_many`)."""
    ms = [np.ascontiguousarray(m, dtype=bool) for m in masks]
    for m in ms:
        if m.ndim != 2:
            raise ValueError(f"a mask to trace must be a 2-D array, got shape {m.shape}")
    core = _core()
    if core is None:  # pragma: no cover - depends on the installed potracer
        import potrace  # type: ignore[import-untyped]

        out = []
        for m in ms:
            try:
                out.append(potrace.Bitmap(~m).trace(turdsize=turdsize, alphamax=alphamax, opttolerance=opttolerance))
            except ValueError:  # see _opticurve below
                out.append(potrace.Bitmap(~m).trace(turdsize=turdsize, alphamax=alphamax, opticurve=False))
        return out
    plists = []
    for m in ms:
        if not m.any():
            plists.append([])
            continue
        crop, r0, c0 = _crop(m)
        plist = pathlist(core, np.pad(crop, [(0, 1), (0, 1)], mode="constant"), turdsize)
        for p in plist:
            for q in p.pt:
                q.x += c0
                q.y += r0
            core._calc_sums(p)
        plists.append(plist)
    calc_lon_many([p for plist in plists for p in plist])
    for plist in plists:
        for p in plist:
            bestpolygon(p)
            core._adjust_vertices(p)
            if not p.sign:
                core.reverse(p._curve)
            core._smooth(p._curve, alphamax)
            try:
                core._opticurve(p, opttolerance)
                p._fcurve = p._ocurve
            except ValueError:
                # potracer's curve optimisation takes the square root of ``4 - R / 0.3``
                # for a run of segments whose relative area R is above 1.2 (C's potrace
                # gets NaN there and goes on): this path keeps its curve unoptimised, as
                # potrace leaves it with optimisation off.
                p._fcurve = p._curve
    return [core.Path(plist) for plist in plists]


def _offsets(cx: int, cy: int) -> tuple[int, int, int, int]:
    """potrace's offsets of a point ``cur`` (by its signs) that bound the two constraints."""
    return (
        1 if (cy >= 0 and (cy > 0 or cx < 0)) else -1,
        1 if (cx <= 0 and (cx < 0 or cy < 0)) else -1,
        1 if (cy <= 0 and (cy < 0 or cx < 0)) else -1,
        1 if (cx >= 0 and (cx > 0 or cy < 0)) else -1,
    )


# indexed by 3 * sign(cx) + sign(cy) + 4
_OFF0X, _OFF0Y, _OFF1X, _OFF1Y = (
    np.array(col, dtype=np.int64) for col in zip(*(_offsets(sx, sy) for sx in (-1, 0, 1) for sy in (-1, 0, 1)))
)


def _cyclic(a, b, c) -> bool:
    """``a <= b < c`` in the cyclic sense (potrace's ``cyclic``); false when ``b`` is NaN."""
    if a <= c:
        return a <= b < c
    return a <= b or b < c


def calc_lon(path) -> None:
    """potrace's ``calc_lon`` on a ``potracer`` path: sets ``path._lon`` (for each point,
    the farthest later point with all points between on a straight line through both).
    See :func:`calc_lon_many`."""
    calc_lon_many([path])


def calc_lon_many(paths: list) -> None:
    """potrace's ``calc_lon`` on each of ``paths`` (sets their ``_lon``).

    The per-point search (walk from corner to corner until all four directions occurred or
    the cone of lines through the pixels seen so far excludes the next corner) runs for
    all points of all the paths at once: each round advances every search still going by
    one corner, so the rounds are as many as the longest search takes, not their sum over
    the paths. Integer arithmetic throughout, so the answers are potrace's; a search that
    ends with no bound gives NaN, as ``potracer``'s infinite ``INFTY`` does. Indices are
    global (the paths' points one after another): a search stays within its own path, and
    potrace's cyclic comparisons of three indices of one path keep their outcome when all
    three are shifted alike.
    """
    if not paths:
        return
    sizes = [len(p.pt) for p in paths]
    starts = np.cumsum([0] + sizes[:-1]).tolist()
    total = sum(sizes)
    xs = [q.x for p in paths for q in p.pt]
    ys = [q.y for p in paths for q in p.pt]
    X = np.array(xs, dtype=np.int64)
    Y = np.array(ys, dtype=np.int64)
    # nc[i]: the next corner after i (the first point not on an axis line with the last one).
    nc = [0] * total
    for off, n in zip(starts, sizes):
        k = off
        for i in range(off + n - 1, off - 1, -1):
            if xs[i] != xs[k] and ys[i] != ys[k]:
                k = i + 1
            nc[i] = k
    NC = np.array(nc, dtype=np.int64)
    idx = np.arange(total, dtype=np.int64)
    base = np.repeat(np.array(starts, dtype=np.int64), sizes)
    size = np.repeat(np.array(sizes, dtype=np.int64), sizes)
    nxt = np.where(idx + 1 < base + size, idx + 1, base)
    # Each round steps from corner k1 to k = nc[k1]; the step's direction bit depends on k1 only.
    bit = np.left_shift(1, (3 + 3 * np.sign(X[NC] - X) + np.sign(Y[NC] - Y)) // 2)
    first = np.left_shift(1, (3 + 3 * (X[nxt] - X) + (Y[nxt] - Y)) // 2)
    pivk = np.zeros(total, dtype=np.float64)  # global, until the end
    ends: list[np.ndarray] = []  # rows i, k, k1, c0x, c0y, c1x, c1y at a violation
    # state, one column per search still going: i, k, k1, c0x, c0y, c1x, c1y, directions seen
    S = np.zeros((8, total), dtype=np.int64)
    S[0] = idx
    S[1] = NC
    S[2] = idx
    S[7] = first
    while S.shape[1]:
        i, k, k1 = S[0], S[1], S[2]
        S[7] |= bit[k1]
        full = S[7] == 15
        if full.any():
            pivk[i[full]] = k1[full]
        cx = X[k] - X[i]
        cy = Y[k] - Y[i]
        stop = full | (S[3] * cy < S[4] * cx) | (S[5] * cy > S[6] * cx)
        if stop.any():
            viol = stop & ~full
            if viol.any():
                ends.append(S[:7, viol])
            go = ~stop
            S = S[:, go]
            cx = cx[go]
            cy = cy[go]
            i, k = S[0], S[1]
        code = 3 * np.sign(cx) + np.sign(cy) + 4
        far = (np.abs(cx) > 1) | (np.abs(cy) > 1)
        ox = cx + _OFF0X[code]
        oy = cy + _OFF0Y[code]
        m = far & (S[3] * oy >= S[4] * ox)
        S[3] = np.where(m, ox, S[3])
        S[4] = np.where(m, oy, S[4])
        ox = cx + _OFF1X[code]
        oy = cy + _OFF1Y[code]
        m = far & (S[5] * oy <= S[6] * ox)
        S[5] = np.where(m, ox, S[5])
        S[6] = np.where(m, oy, S[6])
        nk = NC[k]
        on = np.where(nk <= k, (nk <= i) & (i < k), (nk <= i) | (i < k))  # cyclic(nk, i, k)
        S[2] = k
        S[1] = nk
        if not on.all():
            ends.append(S[:7, ~on])
            S = S[:, on]
    pivk -= base  # local indices from here on (NaN stays NaN)
    if ends:
        i, k, k1, a0x, a0y, a1x, a1y = np.concatenate(ends, axis=1)
        dx = np.sign(X[k] - X[k1])
        dy = np.sign(Y[k] - Y[k1])
        cx = X[k1] - X[i]
        cy = Y[k1] - Y[i]
        a = a0x * cy - a0y * cx
        b = a0x * dy - a0y * dx
        c = a1x * cy - a1y * cx
        d = a1x * dy - a1y * dx
        # the largest integer j with a + j b >= 0 and c + j d <= 0
        j = np.full(len(i), np.inf)
        neg = b < 0
        j[neg] = np.floor_divide(a[neg], -b[neg])
        pos = d > 0
        j[pos] = np.minimum(j[pos], np.floor_divide(-c[pos], d[pos]))
        with np.errstate(invalid="ignore"):
            pivk[i] = np.mod(k1 - base[i] + j, size[i])
    allpiv = [int(v) if not math.isnan(v) else v for v in pivk.tolist()]
    for path, off, n in zip(paths, starts, sizes):
        piv = allpiv[off : off + n]
        # lon[i]: the largest k such that every i' in [i, k) has i' < k <= pivk[i'].
        lon = [0] * n
        j = piv[n - 1]
        lon[n - 1] = j
        for i in range(n - 2, -1, -1):
            if _cyclic(i + 1, piv[i], j):
                j = piv[i]
            lon[i] = j
        i = n - 1
        while _cyclic((i + 1) % n, j, lon[i]):
            lon[i] = j
            i -= 1
        path._lon = lon


def _penalties(path, k: np.ndarray, i: np.ndarray) -> list[float]:
    """potrace's ``penalty3(path, k, i)`` for arrays of pairs ``k < i <= n``: the same
    operations in the same order on the same doubles, so the same values bit for bit."""
    pt = path.pt
    n = len(pt)
    xs = np.array([p.x for p in pt], dtype=np.int64)
    ys = np.array([p.y for p in pt], dtype=np.int64)
    dx = xs - pt[0].x
    dy = ys - pt[0].y
    zero = np.zeros(1, dtype=np.int64)
    sx = np.concatenate([zero, np.cumsum(dx)])
    sy = np.concatenate([zero, np.cumsum(dy)])
    # potracer sums float(x * x) one by one; the sums are integers below 2**53, so exact
    sx2 = np.concatenate([zero, np.cumsum(dx * dx)]).astype(np.float64)
    sxy = np.concatenate([zero, np.cumsum(dx * dy)]).astype(np.float64)
    sy2 = np.concatenate([zero, np.cumsum(dy * dy)]).astype(np.float64)
    wrap = i >= n
    j = np.where(wrap, i - n, i)
    x = sx[j + 1] - sx[k]
    y = sy[j + 1] - sy[k]
    x2 = sx2[j + 1] - sx2[k]
    xy = sxy[j + 1] - sxy[k]
    y2 = sy2[j + 1] - sy2[k]
    cnt = j + 1 - k
    if wrap.any():
        x = np.where(wrap, x + sx[n], x)
        y = np.where(wrap, y + sy[n], y)
        x2 = np.where(wrap, x2 + sx2[n], x2)
        xy = np.where(wrap, xy + sxy[n], xy)
        y2 = np.where(wrap, y2 + sy2[n], y2)
        cnt = np.where(wrap, cnt + n, cnt)
    px = (xs[k] + xs[j]) / 2.0 - pt[0].x
    py = (ys[k] + ys[j]) / 2.0 - pt[0].y
    ey = xs[j] - xs[k]
    ex = -(ys[j] - ys[k])
    a = (x2 - 2 * x * px) / cnt + px * px
    b = (xy - x * py - y * px) / cnt + px * py
    c = (y2 - 2 * y * py) / cnt + py * py
    s = ex * ex * a + 2 * ex * ey * b + ey * ey * c
    return np.sqrt(s).tolist()


def bestpolygon(path) -> None:
    """potrace's ``bestpolygon`` on a ``potracer`` path with ``_lon`` set: sets ``_m`` and
    ``_po`` (the optimal polygon). The penalties of all candidate edges are computed at
    once (:func:`_penalties`); the shortest-path search over them is potrace's, ties
    included (the later start wins when two are equal, as potrace's strict ``<`` while
    counting down gives)."""
    n = len(path.pt)
    lon = path._lon
    clip0 = [0] * n
    for i in range(n):
        c = (lon[(i - 1) % n] - 1) % n
        if c == i:
            c = (i + 1) % n
        clip0[i] = n if c < i else c
    clip1 = [0] * (n + 1)
    j = 1
    for i in range(n):
        while j <= clip0[i]:
            clip1[j] = i
            j += 1
    seg0 = [0] * (n + 1)
    seg1 = [0] * (n + 1)
    i = j = 0
    while i < n:
        seg0[j] = i
        i = clip0[i]
        j += 1
    seg0[j] = n
    m = j
    i = n
    for j in range(m, 0, -1):
        seg1[j] = i
        i = clip1[i]
    seg1[0] = 0
    # every candidate edge (k, i), row by row: j, then i, then k counting down
    rows = [(i, seg0[j - 1], clip1[i]) for j in range(1, m + 1) for i in range(seg1[j], seg0[j] + 1)]
    ri = np.array([r[0] for r in rows], dtype=np.int64)
    hi = np.array([r[1] for r in rows], dtype=np.int64)
    lo = np.array([r[2] for r in rows], dtype=np.int64)
    counts = np.maximum(hi - lo + 1, 0)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    kk = np.repeat(hi, counts) - (np.arange(int(counts.sum()), dtype=np.int64) - starts)
    pens = _penalties(path, kk, np.repeat(ri, counts))
    ks = kk.tolist()
    pen = [0.0] * (n + 1)
    prev = [0] * (n + 1)
    at = 0
    for (i, _, _), cnt in zip(rows, counts.tolist()):
        best = -1.0
        for q in range(at, at + cnt):
            this = pens[q] + pen[ks[q]]
            if best < 0 or this < best:
                prev[i] = ks[q]
                best = this
        pen[i] = best
        at += cnt
    path._m = m
    po = [0] * m
    i = n
    j = m - 1
    while i > 0:
        i = prev[i]
        po[j] = i
        j -= 1
    path._po = po


def pathlist(core, bm: np.ndarray, turdsize: int) -> list:
    """potrace's decomposition of the padded bitmap ``bm`` into paths (``potracer``'s
    ``bm_to_pathlist`` with the minority turn policy): the lowest row's leftmost ink pixel
    starts a path, its inside is inverted (``core.xor_path``), and so on while ink is left.
    Paths enclosing at most ``turdsize`` pixels are dropped. The walk reads a list copy of
    the bitmap, with ``potracer``'s reading rules (a negative index counts from the end, a
    read past the end is blank, or left out of the majority count)."""
    original = bm.copy()
    work = bm.copy()
    out = []
    while True:
        ys, xs = np.nonzero(work)
        if not len(ys):
            return out
        q = int(np.searchsorted(ys, ys[-1]))
        y, x = int(ys[q]), int(xs[q])
        sign = bool(original[y, x])
        pts, area = _walk(work.tolist(), x, y + 1)
        path = core._Path([core._Point(px, py) for px, py in pts], area, sign)
        core.xor_path(work, path)
        if area > turdsize:
            out.append(path)


def _at(rows: list, y: int, x: int) -> bool:
    try:
        return bool(rows[y][x])
    except IndexError:
        return False


def _majority(rows: list, x: int, y: int) -> bool:
    """``potracer``'s ``majority`` (its ranges, which end one short of potrace's C code's)."""
    for i in range(2, 5):
        ct = 0
        for a in range(-i + 1, i - 2):
            for yy, xx in ((y + i - 1, x + a), (y + a - 1, x + i - 1), (y - i, x + a - 1), (y + a, x - i)):
                try:
                    ct += 1 if rows[yy][xx] else -1
                except IndexError:
                    pass
        if ct > 0:
            return True
        if ct < 0:
            return False
    return False


def _walk(rows: list, x0: int, y0: int) -> tuple[list[tuple[int, int]], int]:
    """The path's points from ``(x0, y0)`` (an upper left pixel corner) and its area,
    turning as potrace does with the minority policy."""
    x, y = x0, y0
    dx, dy = 0, -1
    pts = []
    area = 0
    while True:
        pts.append((x, y))
        x += dx
        y += dy
        area += x * dy
        if x == x0 and y == y0:
            return pts, area
        c = _at(rows, y + (dy - dx - 1) // 2, x + (dx + dy - 1) // 2)
        d = _at(rows, y + (dy + dx - 1) // 2, x + (dx - dy - 1) // 2)
        if c and not d:
            right = not _majority(rows, x, y)
        elif c:
            right = True
        elif not d:
            right = False
        else:
            continue
        dx, dy = (dy, -dx) if right else (-dy, dx)
