"""Centre lines of thin bool masks as a graph of pixel polylines.

Pixel-grid conventions as in :mod:`semlayer.types`: masks are bool ``(H, W)``; polyline
points are pixel centres ``(col + 0.5, row + 0.5)`` in ``(x, y)`` float64, y down.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

JUNCTION_MERGE = 1.5
"""Junctions closer than this times ``prune`` (along their link) become one."""
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


@dataclass(frozen=True)
class SkeletonGraph:
    """Nodes (end points and junctions) joined by edges (pixel polylines)."""

    nodes: np.ndarray
    """``(K, 2)`` node positions ``(x, y)`` (junction clusters at their centroid)."""
    edges: tuple[tuple[int, int, np.ndarray], ...]
    """``(start node, end node, polyline (M, 2))``; the polyline starts and ends exactly at
    its nodes' positions. A loop without nodes gets one node of its own and starts and
    ends there."""

    def degree(self) -> np.ndarray:
        """Number of edge ends at each node, ``(K,)`` int64."""
        deg = np.zeros(len(self.nodes), dtype=np.int64)
        for a, b, _ in self.edges:
            deg[a] += 1
            deg[b] += 1
        return deg


def skeleton_graph(mask: np.ndarray, *, prune: float = 0.0) -> SkeletonGraph:
    """The centre-line graph of a bool mask ``(H, W)``: skimage's thinning, 8-connected
    pixel walks between end points and junctions, junction pixel clusters merged, and
    spurs (edges to an end point) shorter than ``prune`` pixels removed (repeatedly, keeping
    at least one edge per connected part), and junctions joined by a link shorter than
    :data:`JUNCTION_MERGE` times that merged into one (thinning splits a crossing of two
    strokes into two junctions about a stroke width apart).

    >>> m = np.zeros((7, 20), bool); m[2:5, 2:18] = True
    >>> g = skeleton_graph(m)
    >>> len(g.edges), round(float(np.ptp(g.edges[0][2][:, 0])), 1) >= 10
    (1, True)
    """
    from scipy import ndimage as ndi
    from skimage.morphology import skeletonize

    m = np.asarray(mask)
    if m.dtype != bool or m.ndim != 2:
        raise ValueError(f"mask must be a 2-D bool array, got {m.dtype} {m.shape}")
    if prune < 0:
        raise ValueError(f"prune must be >= 0, got {prune}")
    skel = np.pad(skeletonize(m), 1)
    if not skel.any():
        return SkeletonGraph(nodes=np.zeros((0, 2)), edges=())
    s8 = skel.astype(np.uint8)
    count = ndi.convolve(s8, np.ones((3, 3), np.uint8), mode="constant") - s8
    count = np.where(skel, count, 0)
    is_node = skel & (count != 2)
    junction = skel & (count >= 3)
    labels, n_junctions = ndi.label(junction, structure=np.ones((3, 3), bool))
    node_id = -np.ones(skel.shape, dtype=np.int64)
    node_pos: list[np.ndarray] = []
    if n_junctions:
        idx = np.arange(1, n_junctions + 1)
        cy = ndi.mean(np.indices(skel.shape)[0], labels, idx)
        cx = ndi.mean(np.indices(skel.shape)[1], labels, idx)
        for k in range(n_junctions):
            node_pos.append(np.array([cx[k] - 1 + 0.5, cy[k] - 1 + 0.5]))
        node_id[junction] = labels[junction] - 1
    for r, c in zip(*np.nonzero(is_node & ~junction)):
        node_id[r, c] = len(node_pos)
        node_pos.append(np.array([c - 1 + 0.5, r - 1 + 0.5]))

    visited = np.zeros(skel.shape, dtype=bool)
    edges: list[tuple[int, int, list[tuple[int, int]]]] = []

    def walk(start: tuple[int, int], first: tuple[int, int]) -> tuple[int, list[tuple[int, int]]]:
        """Follow non-node pixels from ``first`` until a node pixel; returns (node, path)."""
        path = [first]
        prev, cur = start, first
        while node_id[cur] < 0:
            visited[cur] = True
            nxt = None
            for dr, dc in _NEIGHBOURS:
                q = (cur[0] + dr, cur[1] + dc)
                if q == prev or not skel[q]:
                    continue
                if node_id[q] >= 0 and (q != start or len(path) > 2):
                    nxt = q
                    break
                if not visited[q] and node_id[q] < 0:
                    nxt = q if nxt is None else nxt
            if nxt is None:
                # Dead end without a node pixel (cannot happen in a thinned skeleton).
                return -1, path
            prev, cur = cur, nxt
            path.append(cur)
        return int(node_id[cur]), path

    node_pixels = list(zip(*np.nonzero(is_node)))
    seen_pairs: set[tuple[int, int]] = set()
    for p in node_pixels:
        a = int(node_id[p])
        for dr, dc in _NEIGHBOURS:
            q = (p[0] + dr, p[1] + dc)
            if not skel[q] or visited[q]:
                continue
            if node_id[q] >= 0:
                # Two node pixels side by side: a one-step edge unless one cluster.
                b = int(node_id[q])
                key = (min(a, b), max(a, b))
                if b == a or key in seen_pairs:
                    continue
                seen_pairs.add(key)
                edges.append((a, b, [p, q]))
                continue
            b, path = walk(p, q)
            if b < 0:
                continue
            edges.append((a, b, [p] + path))
    # Loops without any node pixel.
    rest = skel & ~visited & ~is_node
    while rest.any():
        r, c = map(int, np.argwhere(rest)[0])
        start = (r, c)
        node = len(node_pos)
        node_pos.append(np.array([c - 1 + 0.5, r - 1 + 0.5]))
        node_id[start] = node
        visited[start] = True
        nb = [(r + dr, c + dc) for dr, dc in _NEIGHBOURS if skel[r + dr, c + dc]]
        if not nb:
            rest[start] = False
            continue
        b, path = walk(start, nb[0])
        edges.append((node, node if b < 0 else b, [start] + path))
        rest = skel & ~visited & ~is_node & (node_id < 0)

    nodes = np.array(node_pos, dtype=np.float64).reshape(-1, 2)
    poly_edges = []
    for a, b, pix in edges:
        arr = np.array([[c - 1 + 0.5, r - 1 + 0.5] for r, c in pix], dtype=np.float64)
        arr[0] = nodes[a]
        arr[-1] = nodes[b]
        poly_edges.append((a, b, arr))
    graph = SkeletonGraph(nodes=nodes, edges=tuple(poly_edges))
    if prune > 0:
        graph = contract_short_links(prune_spurs(graph, prune), JUNCTION_MERGE * prune)
    return graph


def _length(poly: np.ndarray) -> float:
    return float(np.hypot(*np.diff(poly, axis=0).T).sum()) if len(poly) > 1 else 0.0


def prune_spurs(graph: SkeletonGraph, min_length: float) -> SkeletonGraph:
    """Remove edges shorter than ``min_length`` that end at a free end point while their
    other node is a junction (all of a junction's such spurs at once, but never its last
    two edges), then join the two edges left at former junctions.

    >>> nodes = np.array([[0., 0.], [10., 0.], [5., 0.], [5., 1.]])
    >>> e = ((0, 2, np.array([[0., 0.], [5., 0.]])), (2, 1, np.array([[5., 0.], [10., 0.]])),
    ...      (2, 3, np.array([[5., 0.], [5., 1.]])))
    >>> len(prune_spurs(SkeletonGraph(nodes, e), 2.0).edges)
    1
    """
    edges = [(a, b, p) for a, b, p in graph.edges]
    changed = True
    while changed:
        changed = False
        deg = np.zeros(len(graph.nodes), dtype=np.int64)
        for a, b, _ in edges:
            deg[a] += 1
            deg[b] += 1
        # The short spurs of each junction go together (a flat cap's skeleton forks into
        # two short branches to its corners: removing one would leave the other as a hook);
        # a junction that would keep no edge keeps its two longest, a line through it.
        spurs: dict[int, list[int]] = {}
        for k, (a, b, p) in enumerate(edges):
            if a != b and _length(p) < min_length and (deg[a] == 1 and deg[b] >= 3 or deg[b] == 1 and deg[a] >= 3):
                spurs.setdefault(int(b) if deg[a] == 1 else int(a), []).append(k)
        drop: set[int] = set()
        for v, ks in spurs.items():
            if len(ks) >= deg[v]:
                ks = sorted(ks, key=lambda k: _length(edges[k][2]))[:-2]
            drop.update(ks)
        if drop:
            changed = True
            edges = [e for k, e in enumerate(edges) if k not in drop]
        # Join edges through nodes of degree two.
        joined = True
        while joined:
            joined = False
            deg = np.zeros(len(graph.nodes), dtype=np.int64)
            for a, b, _ in edges:
                deg[a] += 1
                deg[b] += 1
            for v in np.flatnonzero(deg == 2):
                inc = [k for k, (a, b, _) in enumerate(edges) if a == v or b == v]
                if len(inc) != 2:
                    continue  # a loop through v counts twice in one edge
                (a1, b1, p1), (a2, b2, p2) = edges[inc[0]], edges[inc[1]]
                p1 = p1 if b1 == v else p1[::-1]
                s1 = a1 if b1 == v else b1
                p2 = p2 if a2 == v else p2[::-1]
                e2 = b2 if a2 == v else a2
                merged = (s1, e2, np.vstack([p1, p2[1:]]))
                edges = [e for k, e in enumerate(edges) if k not in inc] + [merged]
                joined = True
                break
    return SkeletonGraph(nodes=graph.nodes, edges=tuple(edges))


def contract_short_links(graph: SkeletonGraph, min_length: float) -> SkeletonGraph:
    """Merge pairs of junctions (degree 3 or more) joined by an edge shorter than
    ``min_length`` into one node at their midpoint; the other edges at them are re-ended
    there. Unused nodes stay in ``nodes`` (edges refer to nodes by index).

    >>> nodes = np.array([[0., 0.], [2., 0.], [-5., -5.], [-5., 5.], [7., -5.], [7., 5.]])
    >>> e = ((0, 1, np.array([[0., 0.], [2., 0.]])),
    ...      (0, 2, np.array([[0., 0.], [-5., -5.]])), (0, 3, np.array([[0., 0.], [-5., 5.]])),
    ...      (1, 4, np.array([[2., 0.], [7., -5.]])), (1, 5, np.array([[2., 0.], [7., 5.]])))
    >>> g = contract_short_links(SkeletonGraph(nodes, e), 3.0)
    >>> len(g.edges), g.edges[0][2][0].tolist()
    (4, [1.0, 0.0])
    """
    nodes = graph.nodes.copy()
    edges = [(a, b, p.copy()) for a, b, p in graph.edges]
    changed = True
    while changed:
        changed = False
        deg = np.zeros(len(nodes), dtype=np.int64)
        for a, b, _ in edges:
            deg[a] += 1
            deg[b] += 1
        for k, (a, b, p) in enumerate(edges):
            if a == b or deg[a] < 3 or deg[b] < 3 or _length(p) >= min_length:
                continue
            mid = 0.5 * (nodes[a] + nodes[b])
            nodes[a] = mid
            rest = []
            for j, (u, v, q) in enumerate(edges):
                if j == k:
                    continue
                u2, v2 = (a if u == b else u), (a if v == b else v)
                q = q.copy()
                if u2 == a:
                    q[0] = mid
                if v2 == a:
                    q[-1] = mid
                rest.append((u2, v2, q))
            edges = rest
            changed = True
            break
    return SkeletonGraph(nodes=nodes, edges=tuple(edges))


def pair_through_junctions(graph: SkeletonGraph, *, reach: float = 4.0) -> list[np.ndarray]:
    """Open polylines covering every edge once, continuing straight through junctions:
    at each node the incident edge ends are paired by the smallest turning angle
    (directions read ``reach`` pixels away from the node), and paired edges are chained.
    Returns a list of ``(M, 2)`` polylines.

    >>> nodes = np.array([[0., 0.], [10., 0.], [5., 0.], [5., 5.]])
    >>> e = ((0, 2, np.array([[0., 0.], [5., 0.]])), (2, 1, np.array([[5., 0.], [10., 0.]])),
    ...      (2, 3, np.array([[5., 0.], [5., 5.]])))
    >>> sorted(len(p) for p in pair_through_junctions(SkeletonGraph(nodes, e)))
    [2, 3]
    """
    edges = list(graph.edges)
    if not edges:
        return []

    def direction(poly: np.ndarray) -> np.ndarray:
        """Unit direction leaving ``poly[0]`` (read ``reach`` along it)."""
        s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])
        j = int(np.searchsorted(s, min(reach, s[-1])))
        j = min(max(j, 1), len(poly) - 1)
        d = poly[j] - poly[0]
        n = float(np.hypot(*d))
        return d / n if n > 0 else d

    # Edge ends at each node: (edge index, 0 = start / 1 = end).
    ends: dict[int, list[tuple[int, int]]] = {}
    for k, (a, b, _) in enumerate(edges):
        ends.setdefault(a, []).append((k, 0))
        ends.setdefault(b, []).append((k, 1))
    partner: dict[tuple[int, int], tuple[int, int]] = {}
    for v, lst in ends.items():
        if len(lst) < 2:
            continue
        dirs = {}
        for k, side in lst:
            poly = edges[k][2]
            dirs[(k, side)] = direction(poly if side == 0 else poly[::-1])
        free = list(lst)
        while len(free) >= 2:
            best = None
            for i in range(len(free)):
                for j in range(i + 1, len(free)):
                    if free[i][0] == free[j][0]:
                        continue  # both ends of one loop edge
                    # Straight continuation: leaving directions opposite.
                    score = float(np.dot(dirs[free[i]], dirs[free[j]]))
                    if best is None or score < best[0]:
                        best = (score, i, j)
            if best is None:
                break
            _, i, j = best
            partner[free[i]] = free[j]
            partner[free[j]] = free[i]
            free = [f for t, f in enumerate(free) if t not in (i, j)]
    used = [False] * len(edges)
    out: list[np.ndarray] = []

    def chain_from(k: int, side: int) -> np.ndarray:
        """Walk from edge ``k`` entered at end ``side`` along partners."""
        parts = []
        while True:
            used[k] = True
            poly = edges[k][2] if side == 0 else edges[k][2][::-1]
            parts.append(poly if not parts else poly[1:])
            exit_end = (k, 1 - side)
            nxt = partner.get(exit_end)
            if nxt is None or used[nxt[0]]:
                break
            k, side = nxt
        return np.vstack(parts)

    # Start at ends without a partner (free ends), then whatever is left (cycles).
    for k, (a, b, _) in enumerate(edges):
        for side in (0, 1):
            if not used[k] and (k, side) not in partner:
                out.append(chain_from(k, side))
    for k in range(len(edges)):
        if not used[k]:
            out.append(chain_from(k, 0))
    return out


def _bilinear(field: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear samples of a pixel-centre field ``(H, W)`` at points ``(N, 2)`` (x, y)."""
    h, w = field.shape
    x = np.clip(pts[:, 0] - 0.5, 0.0, w - 1.0)
    y = np.clip(pts[:, 1] - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(np.floor(x).astype(np.int64), w - 2) if w > 1 else np.zeros(len(x), np.int64)
    y0 = np.minimum(np.floor(y).astype(np.int64), h - 2) if h > 1 else np.zeros(len(y), np.int64)
    fx = x - x0
    fy = y - y0
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    f = field
    return (
        f[y0, x0] * (1 - fx) * (1 - fy)
        + f[y0, x1] * fx * (1 - fy)
        + f[y1, x0] * (1 - fx) * fy
        + f[y1, x1] * fx * fy
    )


CENTRE_SHIFT_LIMIT = 0.75
"""Largest sub-pixel shift of a skeleton point towards the true centre line (px)."""


def refine_centre_line(points: np.ndarray, tangents: np.ndarray, distance: np.ndarray) -> np.ndarray:
    """Move skeleton points ``(N, 2)`` (pixel centres, one-pixel accurate) across the
    stroke onto its sub-pixel centre line. ``distance``: each pixel's distance to the region's
    outside (e.g. :func:`semlayer.geometry.contours.band_distance`), which across a stroke
    is a tent ``h - |t - t0|`` peaking on the centre line: sampled one pixel either side
    along the normal it gives ``t0 = (d(+1) - d(-1)) / 2`` (clamped to
    :data:`CENTRE_SHIFT_LIMIT`). Returns new points ``(N, 2)``.

    >>> d = np.tile(np.array([0., 1, 2, 3, 3, 2, 1, 0])[:, None], (1, 5))  # 6 px wide, rows
    >>> p = refine_centre_line(np.array([[2.5, 4.5]]), np.array([[1.0, 0.0]]), d)
    >>> p.round(6).tolist()
    [[2.5, 4.0]]
    """
    pts = np.asarray(points, dtype=np.float64)
    t = np.asarray(tangents, dtype=np.float64)
    if pts.shape != t.shape or pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"points and tangents must both be (N, 2), got {pts.shape} and {t.shape}")
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    plus = _bilinear(distance, pts + n)
    minus = _bilinear(distance, pts - n)
    shift = np.clip(0.5 * (plus - minus), -CENTRE_SHIFT_LIMIT, CENTRE_SHIFT_LIMIT)
    return pts + shift[:, None] * n


CORNER_END_DROP = 0.85
"""A free end's last skeleton points may run into a corner of the stroke's end (not along its
middle): there the distance to the outside falls below this share of the stroke's half width.
The medial axis of a flat or slanted cut forks to the cut's corners, and what pruning leaves
of the fork is a hook, which a round-capped stroke draws as a curl over the paper."""
CORNER_END_TURN = 20.0
"""... and only where the cut-off end turns away from the line's direction by at least this
many degrees: a line that runs straight on into a pointed tip (an arrow's, a V's) keeps it."""
CORNER_END_MIN_HALF = 4.0
"""Strokes less than twice this wide (px) keep their ends: the corners of a thinner cut lie
within the pixel noise of its middle, and its hook is that small too."""


def trim_corner_end(
    points: np.ndarray, distance: np.ndarray, radius: float, *, drop: float = CORNER_END_DROP,
    ink: np.ndarray | None = None,
) -> np.ndarray:
    """The centre line ``points`` ``(N, 2)`` (its free end last) without the hook that runs
    from the stroke's middle into a corner of its cut end, where that draws the stroke better.

    The stroke's half width is the median ``distance`` (to the outside, at pixel centres) of
    the line's points; the candidate end is the last point still at least ``drop`` of that
    deep (the cut keeps at least half of the line). Both ends are drawn as a stroke of
    ``radius`` with a round cap (the straight one marched out along its direction by
    :func:`extend_free_end`), and the one that paints less paper plus leaves less ink of the
    two strokes' area unpainted is kept: a wedge of ink where the line runs into other ink
    keeps its spur, a cut end loses its hook. A round cap's skeleton ends at the cap's centre,
    deep inside the ink, and is never a candidate. Returns the kept points (``points`` itself
    when nothing is cut). ``ink``: the ink those errors count (default: where ``distance`` is
    positive), where the distance is that of a crop of it.

    >>> d = np.tile(np.array([0., 1, 2, 3, 4, 5, 6, 6, 5, 4, 3, 2, 1, 0])[:, None], (1, 30))
    >>> d[:, 23:] = 0  # the stroke's flat end
    >>> line = np.array([[x + 0.5, 7.0] for x in range(20)] + [[20.5, 10.0], [21.5, 12.0]])
    >>> trim_corner_end(line, d, 6.0)[-1].tolist()
    [19.5, 7.0]
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 4 or radius <= 0:
        return pts
    depth = _bilinear(distance, pts)
    half = float(np.median(depth))
    if half <= CORNER_END_MIN_HALF:
        return pts  # a thin stroke: its corners lie a pixel or two from its middle
    deep = np.flatnonzero(depth >= drop * half)
    if len(deep) == 0:
        return pts
    last = int(deep[-1])
    if last == len(pts) - 1 or last < 1 or last < len(pts) // 2:
        return pts
    kept = pts[: last + 1]
    run = np.cumsum(np.hypot(*np.diff(kept[::-1], axis=0).T))
    back = kept[-1 - min(len(run), int(np.searchsorted(run, half)) + 1)]
    direction = kept[-1] - back
    if not np.hypot(*direction) > 0:
        return pts
    direction = direction / np.hypot(*direction)
    off = pts[-1] - kept[-1]
    if np.dot(off, direction) > np.cos(np.radians(CORNER_END_TURN)) * np.hypot(*off):
        return pts  # straight on into a pointed end (an arrow's tip): not a hook
    straight_end = extend_free_end(kept[-1], direction, distance, radius)
    # The two ends' strokes from a common point on, on the pixels near either.
    common = pts[max(0, last - 1) :]
    hooked = _densify(common)
    straight = _densify(np.vstack([kept[max(0, last - 1) :], straight_end[None, :]]))
    lo = np.floor(np.minimum(hooked.min(axis=0), straight.min(axis=0)) - radius - 1).astype(int)
    hi = np.ceil(np.maximum(hooked.max(axis=0), straight.max(axis=0)) + radius + 1).astype(int)
    h, w = distance.shape
    lo = np.maximum(lo, 0)
    hi = np.minimum(hi, [w, h])
    if not (hi > lo).all():
        return pts
    xs, ys = np.meshgrid(np.arange(lo[0], hi[0]) + 0.5, np.arange(lo[1], hi[1]) + 0.5)
    centres = np.stack([xs.ravel(), ys.ravel()], axis=1)
    region = distance > 0 if ink is None else np.asarray(ink, dtype=bool)
    if region.shape != distance.shape:
        raise ValueError(f"ink {region.shape} and distance {distance.shape} differ in shape")
    ink = region[lo[1] : hi[1], lo[0] : hi[0]].ravel()

    def painted(line: np.ndarray) -> np.ndarray:
        from scipy.spatial import cKDTree

        near, _ = cKDTree(line).query(centres, distance_upper_bound=radius + 1.0)
        return near <= radius

    ph, ps = painted(hooked), painted(straight)
    either = ph | ps
    err_hooked = np.count_nonzero(ph & ~ink) + np.count_nonzero(either & ~ph & ink)
    err_straight = np.count_nonzero(ps & ~ink) + np.count_nonzero(either & ~ps & ink)
    return kept if err_straight < err_hooked else pts


def _densify(line: np.ndarray, step: float = 0.5) -> np.ndarray:
    """Points along the polyline ``line`` ``(N, 2)`` no more than ``step`` apart."""
    out = [line[:1]]
    for a, b in zip(line[:-1], line[1:]):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step)))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.vstack(out)


RETRACT_SLACK = 0.1
"""A free end's vertices shallower than the half width by more than this share of it (at
least a pixel and a half) lie in the round cap, beyond its centre."""


def retract_free_end(points: np.ndarray, distance: np.ndarray, half_width: float) -> np.ndarray:
    """The centre line ``points`` ``(N, 2)`` (its free end last) without the trailing vertices
    that lie in its round cap, beyond the cap's centre: shallower than ``half_width`` (the
    ``distance`` to the outside, at pixel centres) by more than :data:`RETRACT_SLACK` of it.
    Stroked with a round cap, such an end (a thinned skeleton's curl towards the tip, seen
    where a line's edges fall on pixel edges) paints past the tip. At most ``half_width`` of
    arc is dropped, at least two points are kept, and a line never that deep (a stroke
    thinner than ``half_width``) is kept whole.

    >>> d = np.tile(np.minimum(np.arange(30.0), 6.0)[::-1], (13, 1))  # a stroke ending at x = 30
    >>> line = np.array([[x + 0.5, 6.5] for x in range(27)])
    >>> retract_free_end(line, d, 6.0)[-1].tolist()
    [24.5, 6.5]
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3 or half_width <= 0:
        return pts
    floor = half_width - max(1.5, RETRACT_SLACK * half_width)
    depth = _bilinear(distance, pts)
    if not (depth >= floor).any():
        return pts
    steps = np.hypot(*np.diff(pts, axis=0).T)
    end = len(pts)
    dropped = 0.0
    while end > 2 and depth[end - 1] < floor and dropped + steps[end - 2] <= half_width:
        dropped += steps[end - 2]
        end -= 1
    return pts[:end].copy() if end < len(pts) else pts


def extend_free_end(
    end: np.ndarray, direction: np.ndarray, distance: np.ndarray, half_width: float, *, step: float = 0.25
) -> np.ndarray:
    """Where a stroke's centre line really ends, beyond the end of its skeleton: march from
    ``end`` along the unit ``direction`` (outwards) until the ``distance`` field (distance to
    the outside, at pixel centres) falls to 0.5, the level of the region's edge; a round cap
    puts the centre line's end ``half_width`` before that edge. Returns the new end ``(2,)``
    (``end`` itself when the skeleton already reaches that far).

    >>> d = np.tile(np.array([0., 1, 2, 3, 3, 3, 3, 3]), (7, 1))  # a stroke ending at x = 1
    >>> extend_free_end(np.array([5.5, 3.5]), np.array([-1.0, 0.0]), d, 3.0).round(2).tolist()
    [4.0, 3.5]
    """
    p = np.asarray(end, dtype=np.float64)
    t = np.asarray(direction, dtype=np.float64)
    n = float(np.hypot(*t))
    if p.shape != (2,) or t.shape != (2,) or n <= 0:
        raise ValueError("end and direction must be (2,) vectors, direction non-zero")
    t = t / n
    ts = np.arange(0.0, 2.0 * half_width + 2.0, step)
    vals = _bilinear(distance, p[None, :] + ts[:, None] * t[None, :])
    below = np.flatnonzero(vals <= 0.5)
    if len(below) == 0 or below[0] == 0:
        return p.copy()
    k = int(below[0])
    v0, v1 = vals[k - 1], vals[k]
    frac = (v0 - 0.5) / (v0 - v1) if v0 != v1 else 0.0
    t_edge = ts[k - 1] + frac * step
    t_end = t_edge - half_width
    return p + t * t_end if t_end > 0 else p.copy()


SHARPEN_NEAR = 1.0
SHARPEN_FAR = 2.5
"""A leg of a junction is read between these arc lengths from it (stroke widths): beyond
the blob where the strokes meeting there overlap, and near enough to be its last straight
stretch. Thinning bends an arrow's head strokes toward the junction over most of a stroke
width: read from 0.75 widths, lucide's arrow-up-down as a 256 px PNG had its tips moved
only 19 of 26 px out (IoU 0.958; from 1.0 widths, 0.980)."""
SHARPEN_LEG_MIN = 1.5
"""A leg shorter than this (stroke widths) is not read; a shorter one than ``SHARPEN_FAR`` is
read up to its end. The stroke that a K's upper arm sends on to its stem, past the lower
arm's junction, is 1.76 widths long in lucide's letter-k as a 48 px PNG: with no leg but the
stem's two, that junction stayed where thinning puts it, in the arm's bend (fidelity 0.971;
0.975 read from 1.5)."""
SHARPEN_MAX_SHIFT = 1.5
"""A junction moves at most this far (stroke widths) to where its legs' lines cross."""


def sharpen_junctions(graph: SkeletonGraph, distance: np.ndarray, half_width: float) -> tuple[SkeletonGraph, int]:
    """The graph with each junction where two straight legs meet at an angle (an arrow's
    tip, where its head's two strokes and its shaft end together) moved out to where the
    two legs' lines cross, when that point lies ahead of the junction, within
    ``SHARPEN_MAX_SHIFT`` stroke widths and inside the ink (``distance``, the distance to the
    outside at pixel centres, at least half of ``half_width`` there). Thinning puts such a
    junction where the strokes' overlap is widest, short of the tip, and the round caps
    drawn there leave the tip's ink out. Every edge at a moved junction loses its stretch
    within ``SHARPEN_NEAR`` stroke widths of it and runs straight to the new position.
    Returns the graph and the number of junctions moved; callers keep whichever version
    draws the ink better (the test here is local).

    >>> up = np.stack([np.linspace(20.0, 54.0, 35), np.linspace(20.0, 48.0, 35)], axis=1)
    >>> down = up * [1.0, -1.0] + [0.0, 96.0]
    >>> nodes = np.array([[54.0, 48.0], [20.0, 20.0], [20.0, 76.0]])
    >>> g = SkeletonGraph(nodes, ((1, 0, up), (0, 2, down[::-1])))
    >>> d = np.full((100, 100), 10.0)
    >>> sharp, n = sharpen_junctions(g, d, 4.0)
    >>> n, sharp.nodes[0].round(1).tolist()   # no junction: two legs only
    (0, [54.0, 48.0])
    >>> shaft = np.stack([np.linspace(54.0, 10.0, 45), np.full(45, 48.0)], axis=1)
    >>> nodes3 = np.array([[50.0, 48.0], [20.0, 20.0], [20.0, 76.0], [10.0, 48.0]])
    >>> bent = lambda leg: np.vstack([leg[:-6], [[50.0, 48.0]]])   # hooked in short of the tip
    >>> g3 = SkeletonGraph(nodes3, ((1, 0, bent(up)), (0, 2, bent(down)[::-1]), (0, 3, np.vstack([[[50.0, 48.0]], shaft[5:]]))))
    >>> sharp, n = sharpen_junctions(g3, d, 4.0)
    >>> n, sharp.nodes[0].round(1).tolist()
    (1, [54.0, 48.0])
    """
    w = 2.0 * half_width
    deg = graph.degree()
    nodes = graph.nodes.astype(np.float64).copy()
    polys = [poly for _, _, poly in graph.edges]
    moved = 0
    for v in np.flatnonzero(deg >= 3):
        ends = []  # (edge, side, anchor, unit direction away from v)
        for k, (a, b, poly) in enumerate(graph.edges):
            if a == b:
                continue
            for side, node in ((0, a), (1, b)):
                if node != v:
                    continue
                pts = polys[k] if side == 0 else polys[k][::-1]
                s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
                ends.append((k, side, pts, s))
        legs = []
        for k, side, pts, s in ends:
            if s[-1] < SHARPEN_LEG_MIN * w:
                continue
            seg = pts[(s >= SHARPEN_NEAR * w) & (s <= SHARPEN_FAR * w)]
            if len(seg) < 3:
                continue
            d = seg[-1] - seg[0]
            n = float(np.hypot(*d))
            if n <= 0:
                continue
            d = d / n
            off = np.abs((seg[:, 0] - seg[0, 0]) * d[1] - (seg[:, 1] - seg[0, 1]) * d[0])
            if off.max() <= 0.15 * w:
                legs.append((k, seg[0], d))
        best = None
        for i in range(len(legs)):
            for j in range(i + 1, len(legs)):
                (ki, pi, di), (kj, pj, dj) = legs[i], legs[j]
                if ki == kj:
                    continue
                cos = float(np.clip(np.dot(di, dj), -1.0, 1.0))
                if not (math.cos(math.radians(150.0)) < cos < math.cos(math.radians(20.0))):
                    continue
                det = di[0] * (-dj[1]) - di[1] * (-dj[0])
                if abs(det) < 1e-9:
                    continue
                r = pj - pi
                t = (r[0] * (-dj[1]) - r[1] * (-dj[0])) / det
                u = (di[0] * r[1] - di[1] * r[0]) / det
                if t >= 0 or u >= 0:
                    continue
                p = pi + t * di
                out = -(di + dj)
                shift = p - nodes[v]
                if float(np.dot(shift, out)) <= 0 or float(np.hypot(*shift)) > SHARPEN_MAX_SHIFT * w:
                    continue
                if float(_bilinear(distance, p[None, :])[0]) < 0.5 * half_width:
                    continue
                size = float(np.hypot(*shift))
                if size >= 0.1 * w and (best is None or size > best[0]):
                    best = (size, p)
        if best is None:
            continue
        p = best[1]
        nodes[v] = p
        for k, side, pts, s in ends:
            rest = pts[s >= SHARPEN_NEAR * w]
            if len(rest) == 0:
                rest = pts[-1:]
            new = _densify(np.vstack([p[None, :], rest]), 1.0)
            new = new[np.r_[True, np.any(np.diff(new, axis=0) != 0, axis=1)]]  # no repeated points
            polys[k] = new if side == 0 else new[::-1].copy()
        moved += 1
    if not moved:
        return graph, 0
    edges = tuple((a, b, polys[k]) for k, (a, b, _) in enumerate(graph.edges))
    return SkeletonGraph(nodes=nodes, edges=edges), moved
