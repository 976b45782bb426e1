"""Step 5: layer order by the paper's integer linear programme.

Variables (paper, Sec. 3.4): ``x_ij = 1`` iff part i is above part j, with ``x_ij + x_ji = 1``
and transitivity ``x_ij + x_jk + x_ki <= 2``; coverage indicators ``y`` (reward: the extra
region ``E_i = A_i \\ V_i`` that completion added is covered by an upper part) and ``z``
(penalty: the visible region ``V_i`` would be hidden by an upper part); objective
``max sum y - lambda sum z``.

Two objectives share that form (:class:`semlayer.config.OrderConfig.objective`):

- ``paper``: one ``y_i`` and one ``z_i`` per part with 0/1 indicators
  ``c_ij = |E_i & F_j| > 0`` and ``d_ij = |V_i & F_j| > 0``, exactly as written.
- ``weighted`` (default): the same ILP, but the extra and visible regions are split into
  pixel classes by which fill regions ``F_j`` contain them, with one indicator per class
  weighted by its pixel count. Each pixel still counts once (covering it twice earns
  nothing more), but a part now earns in proportion to how much of its hidden area an upper
  part explains, and a one-pixel anti-aliasing overlap no longer weighs as much as a whole
  hidden half. With the 0/1 form, adjacent parts whose painted regions touch by a few pixels
  get ``d_ij = 1`` both ways and many orders tie; the weighted form resolves those ties by
  evidence.

Two notes on the paper's text. It defines ``E_k = A_k \\ I``; with ``I`` the union of the
visible masks this equals ``A_k \\ V_k`` only up to other parts' pixels, and since the extra
region of a part is by definition what others must hide, we use ``A_k \\ V_k``. And it links
the penalty as ``z_i <= sum_j d_ij x_ji``, which lets a maximiser set every ``z_i = 0``;
a penalty indicator must be forced up, so we use ``z_i >= d_ij x_ji`` for every j.

Both objectives are solved exactly, by scipy's HiGHS ``milp`` or by a dynamic programme
over subsets (placing parts from the top down, the gain of a part depends only on the set
already above it), which reaches the same optimum without importing scipy.optimize.
A tie-break term smaller than any difference of the main objective prefers larger parts
lower, so the result is deterministic.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from semlayer.config import OrderConfig
from semlayer.types import AmodalPart


@dataclass(frozen=True)
class CoverageTerm:
    """``weight`` is earned (or, if negative, paid) when any part in ``coverers`` is above
    ``part``. ``coverers`` is a bitmask over part indices."""

    part: int
    coverers: int
    weight: float


@dataclass(frozen=True)
class OrderProblem:
    n: int
    terms: tuple[CoverageTerm, ...]
    pairwise: np.ndarray
    """``(n, n)`` float: ``pairwise[i, j]`` is earned when i is above j (tie-break, priors)."""
    prior: np.ndarray | None = None
    """The part of ``pairwise`` that is not the tie-break (:func:`tie_break`), when known:
    parts that neither it nor a coverage term links can be ordered apart (:func:`solve`)."""
    fixed: tuple[tuple[int, int], ...] = ()
    """Pairs ``(i, j)``: part i must lie above part j, whatever the objective (a user's
    correction of the order). Every solver keeps them; they must not form a cycle."""


@dataclass(frozen=True)
class OrderResult:
    order: tuple[int, ...]
    """Part indices bottom to top."""
    objective: float
    solver: str


def fill_region(mask: np.ndarray) -> np.ndarray:
    """The region enclosed by the outermost contour of ``mask`` (its holes filled)."""
    from semlayer.backends.classical.masks import fill_holes

    return fill_holes(mask)


def build_problem(
    visible: Sequence[np.ndarray],
    amodal: Sequence[np.ndarray],
    *,
    objective: str = "weighted",
    lam: float = 1.0,
    min_overlap: int = 0,
    prior: np.ndarray | None = None,
    penalty_regions: Sequence[np.ndarray] | None = None,
    ink: np.ndarray | None = None,
    fixed: Sequence[tuple[int, int]] = (),
) -> OrderProblem:
    """Coverage terms of the ordering ILP from visible and amodal painted masks.

    ``min_overlap``: overlaps of at most this many pixels count as none (``paper`` form).
    ``prior``: optional ``(n, n)`` extra reward for "i above j" (added to the tie-break).
    ``penalty_regions``: the part of each visible mask that no upper part may cover
    (default: the visible masks). See :func:`visible_cores`.
    ``fixed``: pairs ``(i, j)`` with i held above j (:attr:`OrderProblem.fixed`).
    ``ink``: when given, extra regions leave out ink pixels: a part's painted region always
    overlaps its neighbours' along the stroke they share (each holds the half stroke on its
    side), whatever the order, while hidden geometry lies under an upper part's face.
    """
    extras = [a & ~v for a, v in zip(amodal, visible)]
    if ink is not None:
        extras = [e & ~ink for e in extras]
    penalty = list(penalty_regions) if penalty_regions is not None else list(visible)
    if objective not in ("weighted", "paper"):
        raise ValueError(f"objective must be 'weighted' or 'paper', got {objective!r}")
    n = len(visible)
    if len(amodal) != n:
        raise ValueError(f"{n} visible masks but {len(amodal)} amodal masks")
    fills = [fill_region(a) for a in amodal]
    terms: list[CoverageTerm] = []
    if n and objective == "paper":
        for i in range(n):
            extra = extras[i]
            c = d = 0
            for j in range(n):
                if j == i:
                    continue
                if int((extra & fills[j]).sum()) > min_overlap:
                    c |= 1 << j
                if int((penalty[i] & fills[j]).sum()) > min_overlap:
                    d |= 1 << j
            if c:
                terms.append(CoverageTerm(i, c, 1.0))
            if d:
                terms.append(CoverageTerm(i, d, -lam))
    elif n:
        # Signature of each pixel: which fill regions contain it, as bits in 64-bit words
        # (one word up to 64 parts).
        words = (n + 63) // 64
        code = np.zeros(visible[0].shape + (words,), dtype=np.uint64)
        for j, f in enumerate(fills):
            code[..., j // 64] |= f.astype(np.uint64) << np.uint64(j % 64)
        for i in range(n):
            others = code.copy()
            others[..., i // 64] &= ~np.uint64(1 << (i % 64))
            for region, sign in ((extras[i], 1.0), (penalty[i], -lam)):
                sig = others[region]
                sig = sig[sig.any(axis=1)]
                if sig.size == 0:
                    continue
                if words == 1:
                    values, counts = np.unique(sig[:, 0], return_counts=True)
                    masks = values.tolist()
                else:
                    rows, counts = np.unique(sig, axis=0, return_counts=True)
                    masks = [sum(int(w) << (64 * k) for k, w in enumerate(row)) for row in rows]
                for v, c in zip(masks, counts.tolist()):
                    terms.append(CoverageTerm(i, int(v), sign * float(c)))
    pairwise = tie_break([int(a.sum()) for a in amodal])
    prior = np.zeros((n, n)) if prior is None else np.asarray(prior, dtype=np.float64)
    return OrderProblem(n, tuple(terms), pairwise + prior, prior, check_fixed(n, fixed))


def check_fixed(n: int, fixed: Sequence[tuple[int, int]]) -> tuple[tuple[int, int], ...]:
    """``fixed`` as a sorted tuple of distinct pairs, or ``ValueError`` where a pair names no
    part, names one part twice, or the pairs hold parts above each other in a cycle."""
    pairs = sorted({(int(i), int(j)) for i, j in fixed})
    for i, j in pairs:
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(f"fixed pair ({i}, {j}) does not name two of the {n} parts")
    if pairs and len(respect_fixed(range(n), pairs)) < n:
        raise ValueError("the fixed pairs hold parts above each other in a cycle")
    return tuple(pairs)


def respect_fixed(order: Sequence[int], fixed: Sequence[tuple[int, int]]) -> tuple[int, ...]:
    """``order`` (bottom to top) with the fewest moves that put every pair ``(i, j)`` of
    ``fixed`` with i above j: from the bottom, the first part of ``order`` with no part
    still to come that it must lie above. Parts in a cycle of ``fixed`` are left out."""
    order = list(order)
    below: dict[int, set[int]] = {}
    for i, j in fixed:
        below.setdefault(int(i), set()).add(int(j))
    placed: set[int] = set()
    out: list[int] = []
    pending = order
    while pending:
        k = next((k for k in pending if below.get(k, set()) <= placed), None)
        if k is None:
            break
        out.append(k)
        placed.add(k)
        pending = [p for p in pending if p != k]
    return tuple(out)


def depth_evidence(parts: Sequence[AmodalPart]) -> np.ndarray:
    """``(n, n)``: evidence that part i is above part j, from the parts' ``above`` maps
    (ids of merged fragments resolve to the part that holds them)."""
    n = len(parts)
    index: dict[int, int] = {}
    for k, p in enumerate(parts):
        for f in p.fragments or (p.id,):
            index[f] = k
        index.setdefault(p.id, k)
    out = np.zeros((n, n))
    for k, p in enumerate(parts):
        for other, weight in p.above.items():
            j = index.get(other)
            if j is not None and j != k:
                out[k, j] += weight
    return out


def pair_cues(parts: Sequence[AmodalPart]) -> dict[str, np.ndarray]:
    """Antisymmetric ``(n, n)`` cues that part i lies above part j, from the parts' shapes:

    - ``inside``: 1 when the bounding box of i's complete shape lies inside j's (and not
      the reverse), -1 the other way round. A detail drawn within a larger part's extent
      is drawn over it; on ``cache/train6`` (3,159 overlapping true pairs) this points the
      right way for 94 % of the 1,468 pairs it speaks for, and for 95 % of the 342 of them
      that no junction or enclosure vote speaks for.
    - ``completed``: the share of i's complete shape that completion added, less j's.
    - ``hull``: the share of i's visible region inside the convex hull of j's, less the
      share of j's inside i's: a part sitting in another's hollow is drawn over it. On
      train6 its sign is right for 76 % of the 2,652 pairs where it is not 0, and for 89 %
      of the 1,935 where it is above 0.1 either way.
    """
    n = len(parts)
    boxes = [_box(p.amodal) for p in parts]
    inside = np.zeros((n, n))
    for i, a in enumerate(boxes):
        for j, b in enumerate(boxes):
            if i != j and a is not None and b is not None and a != b:
                if a[0] >= b[0] and a[1] <= b[1] and a[2] >= b[2] and a[3] <= b[3]:
                    inside[i, j], inside[j, i] = 1.0, -1.0
    added = np.array([
        (p.amodal_area - int((p.visible & p.amodal).sum())) / p.amodal_area if p.amodal_area else 0.0
        for p in parts
    ])
    hull = np.zeros((n, n))
    vboxes = [_box(p.visible) for p in parts]
    hulls: dict[int, np.ndarray] = {}

    def share_in_hull(k: int, m: int) -> float:
        """Share of part k's visible region inside the convex hull of part m's."""
        if m not in hulls:
            hulls[m] = _hull_mask(parts[m].visible, vboxes[m])
        y0, y1, x0, x1 = vboxes[m]
        inside_ = parts[k].visible[y0:y1 + 1, x0:x1 + 1] & hulls[m]
        return float(inside_.sum()) / max(parts[k].visible_area, 1)

    for i in range(n):
        for j in range(i + 1, n):
            a, b = vboxes[i], vboxes[j]
            if a is None or b is None or a[0] > b[1] or b[0] > a[1] or a[2] > b[3] or b[2] > a[3]:
                continue  # disjoint boxes: neither lies in the other's hull
            hull[i, j] = share_in_hull(i, j) - share_in_hull(j, i)
            hull[j, i] = -hull[i, j]
    return {"inside": inside, "completed": added[:, None] - added[None, :], "hull": hull}


def _box(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    rows = np.flatnonzero(mask.any(axis=1))
    if not rows.size:
        return None
    cols = np.flatnonzero(mask.any(axis=0))
    return int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1])


def _hull_mask(mask: np.ndarray, box: tuple[int, int, int, int]) -> np.ndarray:
    """The convex hull of ``mask``'s pixel squares, cropped to ``box`` (``_box(mask)``):
    the pixels whose centres it holds."""
    y0, y1, x0, x1 = box
    crop = mask[y0:y1 + 1, x0:x1 + 1]
    rows = np.flatnonzero(crop.any(axis=1))
    left = crop[rows].argmax(axis=1)
    right = crop.shape[1] - crop[rows, ::-1].argmax(axis=1)
    xs = np.concatenate([left, right, left, right]).astype(np.float64)
    ys = np.concatenate([rows, rows, rows + 1, rows + 1]).astype(np.float64)
    # The support points in 64 directions, in the order of the directions, are a convex
    # ring inside the hull and within R (1 - cos(pi / 64)) of it (0.24 px for R = 200).
    pts = np.stack([xs, ys], axis=1)
    ang = np.linspace(0.0, 2.0 * np.pi, 64, endpoint=False)
    support = (pts @ np.stack([np.cos(ang), np.sin(ang)])).argmax(axis=0)
    support = support[np.r_[True, support[1:] != support[:-1]]]
    if len(support) > 1 and support[0] == support[-1]:
        support = support[:-1]
    ring = pts[support]
    if len(ring) < 3:
        return crop.copy()
    # A convex ring meets each row's centre line in one span: its edges' crossings there.
    a, b = ring, np.roll(ring, -1, axis=0)
    yc = np.arange(crop.shape[0])[:, None] + 0.5
    lo, hi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    crosses = (yc >= lo) & (yc <= hi) & (hi > lo)
    t = (yc - a[:, 1]) / np.where(hi > lo, b[:, 1] - a[:, 1], 1.0)
    x = a[:, 0] + t * (b[:, 0] - a[:, 0])
    left = np.where(crosses, x, np.inf).min(axis=1, keepdims=True)
    right = np.where(crosses, x, -np.inf).max(axis=1, keepdims=True)
    xc = np.arange(crop.shape[1])[None, :] + 0.5
    return ((xc >= left) & (xc <= right)) | crop


def _net(m: np.ndarray) -> np.ndarray:
    return m - m.T


def visible_cores(visible: Sequence[np.ndarray], stroke_width: float) -> list[np.ndarray]:
    """Visible masks without the band of half a stroke width (plus a pixel) at their edge.

    Segmentation gives each stroke pixel to its nearest face, so a part's visible mask
    holds the inner half of the stroke of a part drawn over it; that band lies inside the
    upper part's painted region whatever the order, and counting it as "hidden visible
    area" penalises the right order as much as the wrong one. Parts thinner than the band
    keep their skeleton-near core (eroded by half a stroke width less a pixel).
    """
    from semlayer.backends.classical.masks import erode

    cores = []
    for v in visible:
        core = erode(v, stroke_width / 2.0 + 1.0)
        if core.sum() < 0.05 * v.sum():
            core = erode(v, max(0.0, stroke_width / 2.0 - 1.0))
        cores.append(core)
    return cores


def tie_break(areas: Sequence[int]) -> np.ndarray:
    """Reward below 0.5 in total for putting smaller parts above larger ones."""
    n = len(areas)
    t = np.zeros((n, n))
    if n < 2:
        return t
    eps = 0.4 / (n * (n - 1) / 2)
    a = np.asarray(areas, dtype=np.int64)
    idx = np.arange(n)
    # (areas[i], j) < (areas[j], i), as tuples compare
    smaller = (a[:, None] < a[None, :]) | ((a[:, None] == a[None, :]) & (idx[None, :] < idx[:, None]))
    t[smaller] = eps
    np.fill_diagonal(t, 0.0)
    return t


MILP_TIME_LIMIT = 20.0
"""Seconds HiGHS may spend on one order. Icons with up to about 50 parts are solved in well
under a second; past the limit (a hundred parts of noise) the best order found is used."""
NOT_PROVEN = "milp (time limit: best order found)"
""":attr:`OrderResult.solver` of an order that the time limit left unproven."""


def solve(problem: OrderProblem, *, solver: str = "auto", dp_max_parts: int = 14) -> OrderResult:
    """Solve the ordering ILP exactly.

    ``auto``: the dynamic programme up to ``dp_max_parts`` parts, else HiGHS. Past that
    size, where the problem knows its prior, the parts fall into groups that no coverage
    term or prior links (a grid of separate dots: each dot alone), each group is solved on
    its own, and the groups' orders are interleaved by the tie-break, larger parts lower
    (exact for the coverage terms and priors; the tie-break across groups is followed
    greedily). One order of a hundred separate parts took HiGHS its whole time limit."""
    if solver not in ("auto", "milp", "dp"):
        raise ValueError(f"solver must be 'auto', 'milp' or 'dp', got {solver!r}")
    if problem.n <= 1:
        return OrderResult(tuple(range(problem.n)), 0.0, "trivial")
    if problem.fixed:
        check_fixed(problem.n, problem.fixed)
    if solver == "auto" and problem.n > dp_max_parts and problem.prior is not None:
        groups = _groups(problem)
        if len(groups) > 1:
            return _solve_groups(problem, groups, dp_max_parts)
    if solver == "dp" or (solver == "auto" and problem.n <= dp_max_parts):
        if problem.n > 22:
            raise ValueError(f"the dp solver handles at most 22 parts, got {problem.n}")
        return _solve_dp(problem)
    return _solve_milp(problem)


def _groups(problem: OrderProblem) -> list[list[int]]:
    """Parts linked, directly or not, by a coverage term or a nonzero prior; each group
    sorted, the groups by their first part."""
    from scipy.sparse.csgraph import connected_components

    assert problem.prior is not None
    linked = (problem.prior != 0) | (problem.prior.T != 0)
    for i, j in problem.fixed:
        linked[i, j] = linked[j, i] = True
    for t in problem.terms:
        for j in range(problem.n):
            if (t.coverers >> j) & 1:
                linked[t.part, j] = linked[j, t.part] = True
    _, labels = connected_components(linked, directed=False)
    groups: dict[int, list[int]] = {}
    for k, label in enumerate(labels.tolist()):
        groups.setdefault(label, []).append(k)
    return sorted(groups.values())


def _solve_groups(problem: OrderProblem, groups: list[list[int]], dp_max_parts: int) -> OrderResult:
    orders = []
    proven = True
    for members in groups:
        local = {g: k for k, g in enumerate(members)}
        terms = tuple(
            CoverageTerm(local[t.part], sum(1 << local[j] for j in members if (t.coverers >> j) & 1), t.weight)
            for t in problem.terms
            if t.part in local
        )
        idx = np.array(members)
        fixed = tuple((local[i], local[j]) for i, j in problem.fixed if i in local)
        sub = OrderProblem(len(members), terms, problem.pairwise[np.ix_(idx, idx)], problem.prior[np.ix_(idx, idx)], fixed)
        result = solve(sub, solver="auto", dp_max_parts=dp_max_parts)
        proven = proven and result.solver != NOT_PROVEN
        orders.append([members[k] for k in result.order])
    # The tie-break alone links the groups: place, from the bottom, the largest of the
    # groups' lowest remaining parts (the part more others are "smaller" than).
    tie = problem.pairwise - problem.prior
    larger = (tie > 0).sum(axis=0)  # larger[k]: how many parts the tie-break puts above k
    heads = [0] * len(orders)
    order: list[int] = []
    while len(order) < problem.n:
        g = max((g for g in range(len(orders)) if heads[g] < len(orders[g])), key=lambda g: larger[orders[g][heads[g]]])
        order.append(orders[g][heads[g]])
        heads[g] += 1
    name = f"{len(groups)} groups" if proven else NOT_PROVEN
    return OrderResult(tuple(order), objective_value(problem, order), name)


def objective_value(problem: OrderProblem, order: Sequence[int]) -> float:
    """The objective of the permutation ``order`` (bottom to top)."""
    rank = {p: r for r, p in enumerate(order)}
    total = 0.0
    for t in problem.terms:
        if any((t.coverers >> j) & 1 and rank[j] > rank[t.part] for j in range(problem.n)):
            total += t.weight
    for i in range(problem.n):
        for j in range(problem.n):
            if i != j and rank[i] > rank[j]:
                total += problem.pairwise[i, j]
    return total


def _gains(problem: OrderProblem) -> np.ndarray:
    """``gain[i, S]``: what part i earns when placed directly below the set S."""
    n = problem.n
    subsets = np.arange(1 << n, dtype=np.int64)
    gain = np.zeros((n, 1 << n))
    for t in problem.terms:
        gain[t.part] += t.weight * ((subsets & t.coverers) != 0)
    for i in range(n):
        for j in range(n):
            if i != j and problem.pairwise[j, i]:
                gain[i] += problem.pairwise[j, i] * ((subsets >> j) & 1)
    for i, j in problem.fixed:  # i must lie above j: never directly below a set holding j
        gain[i][((subsets >> j) & 1).astype(bool)] = -np.inf
    return gain


def _solve_dp(problem: OrderProblem) -> OrderResult:
    n = problem.n
    gain = _gains(problem)
    full = (1 << n) - 1
    subsets = np.arange(1 << n, dtype=np.int64)
    popcount = np.zeros(1 << n, dtype=np.int64)
    for j in range(n):
        popcount += (subsets >> j) & 1
    best = np.full(1 << n, -np.inf)
    best[0] = 0.0
    last = np.full(1 << n, -1, dtype=np.int64)  # the part placed lowest within the set
    for size in range(1, n + 1):
        layer = subsets[popcount == size]
        layer_best = np.full(layer.size, -np.inf)
        layer_last = np.full(layer.size, -1, dtype=np.int64)
        for i in range(n):
            has = ((layer >> i) & 1).astype(bool)
            rest = layer[has] ^ (1 << i)
            cand = best[rest] + gain[i, rest]
            idx = np.nonzero(has)[0]
            better = cand > layer_best[idx] + 1e-12
            layer_best[idx[better]] = cand[better]
            layer_last[idx[better]] = i
        best[layer] = layer_best
        last[layer] = layer_last
    order = []
    s = full
    while s:
        i = int(last[s])
        order.append(i)
        s ^= 1 << i
    # ``order`` was built from the bottom up: the last part placed (lowest) comes first.
    return OrderResult(tuple(order), float(best[full]), "dp")


LAZY_TRANSITIVITY_PARTS = 30
"""Past this many parts HiGHS gets the transitivity rows a solution breaks, round by round,
instead of all ``n (n - 1) (n - 2) / 3`` of them at once: a mosaic of 85 linked parts has
197,540 of them (5.3 s in HiGHS with all rows). Up to it, all rows, as before (the
benchmarks' icons have at most 22 parts, and their orders stay as they were)."""


def _solve_milp(problem: OrderProblem, *, lazy: bool | None = None) -> OrderResult:
    import time

    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    n = problem.n
    lazy = n > LAZY_TRANSITIVITY_PARTS if lazy is None else lazy
    pairs = [(i, j) for i in range(n) for j in range(n) if i != j]
    xi = {p: k for k, p in enumerate(pairs)}
    nx = len(pairs)
    nv = nx + len(problem.terms)
    c = np.zeros(nv)
    for (i, j), k in xi.items():
        c[k] = -problem.pairwise[i, j]
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    lo: list[float] = []
    hi: list[float] = []

    def add_row(entries: list[tuple[int, float]], lower: float, upper: float) -> None:
        r = len(lo)
        for col, v in entries:
            rows.append(r)
            cols.append(col)
            vals.append(v)
        lo.append(lower)
        hi.append(upper)

    def add_cycle_row(i: int, j: int, k: int) -> None:
        """Forbid the cycle i above j above k above i."""
        add_row([(xi[i, j], 1.0), (xi[j, k], 1.0), (xi[k, i], 1.0)], -np.inf, 2.0)

    for i in range(n):
        for j in range(i + 1, n):
            add_row([(xi[i, j], 1.0), (xi[j, i], 1.0)], 1.0, 1.0)
    if not lazy:
        # Transitivity: with x_ij + x_ji = 1, the rotations of a cycle give the same row,
        # so each of the two cyclic orientations of a triple is written once.
        for i in range(n):
            for j in range(i + 1, n):
                for k in range(j + 1, n):
                    add_cycle_row(i, j, k)
                    add_cycle_row(i, k, j)
    for t_idx, t in enumerate(problem.terms):
        v = nx + t_idx
        c[v] = -t.weight
        members = [j for j in range(n) if (t.coverers >> j) & 1]
        if t.weight > 0:  # y <= sum_j x_j,part
            add_row([(v, 1.0)] + [(xi[j, t.part], -1.0) for j in members], -np.inf, 0.0)
        else:  # z >= x_j,part for every coverer j
            for j in members:
                add_row([(v, 1.0), (xi[j, t.part], -1.0)], 0.0, np.inf)
    lb = np.zeros(nv)
    ub = np.ones(nv)
    for i, j in problem.fixed:
        lb[xi[i, j]] = 1.0
        ub[xi[j, i]] = 0.0
    deadline = time.monotonic() + MILP_TIME_LIMIT
    while True:
        a = coo_matrix((vals, (rows, cols)), shape=(len(lo), nv)).tocsr()
        res = milp(
            c,
            constraints=LinearConstraint(a, np.array(lo), np.array(hi)),
            integrality=np.ones(nv),
            bounds=Bounds(lb, ub),
            options={"time_limit": max(deadline - time.monotonic(), 0.01)},
        )
        if res.x is None:
            if res.status != 1:  # 1: the time limit, with no integer solution found yet
                raise RuntimeError(f"ordering ILP failed: {res.message}")
            # The pairwise preferences alone: each part above those it is preferred over.
            order = tuple(int(i) for i in np.argsort((problem.pairwise - problem.pairwise.T).sum(axis=1), kind="stable"))
            order = respect_fixed(order, problem.fixed)
            return OrderResult(order, objective_value(problem, order), NOT_PROVEN)
        above_of = np.zeros((n, n), dtype=bool)
        x = np.round(res.x[:nx]).astype(bool)
        for (i, j), k in xi.items():
            above_of[i, j] = x[k]
        cycles = _cycles(above_of) if lazy else []
        if not cycles or res.status == 1 or time.monotonic() >= deadline:
            break
        for i, j, k in cycles:
            add_cycle_row(i, j, k)
    above = above_of.sum(axis=1)
    order = tuple(int(i) for i in np.argsort(above, kind="stable"))
    if cycles:  # out of time with cycles left: the order by wins, kept to the fixed pairs
        order = respect_fixed(order, problem.fixed)
    if res.status == 1 or cycles:  # the time limit: the best order found, not proven optimal
        return OrderResult(order, objective_value(problem, order), NOT_PROVEN)
    return OrderResult(order, float(-res.fun), "milp")


def _cycles(above: np.ndarray) -> list[tuple[int, int, int]]:
    """The 3-cycles ``(i, j, k)`` of the tournament ``above`` (i above j above k above i),
    each once, smallest index first. A tournament without them is an order."""
    m = above.astype(np.int64)
    closing = (m @ m > 0) & above.T  # (i, k): some j has i above j above k, and k is above i
    found = set()
    for i, k in zip(*np.nonzero(closing)):
        for j in np.flatnonzero(above[i] & above[:, k]):
            cycle = (int(i), int(j), int(k))
            r = cycle.index(min(cycle))
            found.add(cycle[r:] + cycle[:r])
    return sorted(found)


def order_layers(
    parts: Sequence[AmodalPart],
    *,
    config: OrderConfig | None = None,
    stroke_width: float | None = None,
    ink: np.ndarray | None = None,
    prior: np.ndarray | None = None,
    fixed: Sequence[tuple[int, int]] = (),
) -> OrderResult:
    """Order completed parts bottom to top with the configured ILP objective and solver.

    ``stroke_width`` (pixels): when given, the visibility penalty uses the visible masks'
    cores (:func:`visible_cores`) instead of the whole masks. ``ink``: when given, the
    reward counts hidden area off the ink only (see :func:`build_problem`). ``fixed``: pairs
    of indices ``(i, j)``, part i held above part j (:attr:`OrderProblem.fixed`).
    """
    config = config or OrderConfig()
    visible = [p.visible for p in parts]
    # The paper's form is kept as written: coverage terms only. The weighted form adds the
    # completion backend's depth evidence (T-junctions): a completion that stops right at
    # an occluder's edge leaves no hidden area to reward, and the order would then rest on
    # the tie-break alone. It adds the shape cues of :func:`pair_cues` too. The four
    # weights (pixels of the raster) were chosen on ``cache/train6`` (the order of
    # overlapping true pairs, all cases pooled, with the ILP solved for each setting) and
    # checked on ``cache/tune6``, ``cache/tune2`` and the 14 px half of ``cache/tune``, SVG
    # input:
    #
    #   evidence / inside / completed / hull   train6   tune6   tune2   tune 14 px
    #   10 sw^2 / 0 / 0 / 0  (before)           86.74   90.59   81.93   85.03
    #   90 / 0 / 0 / 0                          86.99   90.94   82.61   85.03
    #   90 / 144 / 0 / 0                        87.31   91.46   83.64   85.92
    #   90 / 0 / 9 / 0                          87.15   90.77   84.32   84.85
    #   90 / 144 / 9 / 0                        87.84   91.99   85.68   85.74
    #   90 / 144 / 9 / 72  (default)            88.13   91.99   86.25   86.81
    #
    # (parts matched on their visible masks before vectorizing, so these differ a little
    # from the benchmark's, which also averages per case). The weights were first scaled by
    # the stroke width squared, as the evidence weight had been; at 14 px that gave 84.31,
    # too much weight against the coverage terms, which count area, not stroke width. On a
    # 14 px copy of train6's icons (``cache/train14``) the default gives 81.59 against
    # 80.10 before. Once the box and hull cues speak for details drawn within a part, the
    # T-junction votes are worth less than they were given.
    if config.objective == "weighted":
        score = config.evidence_weight * _net(depth_evidence(parts))
        if config.inside_weight or config.completed_weight or config.hull_weight:
            cues = pair_cues(parts)
            score = (
                score
                + config.inside_weight * cues["inside"]
                + config.completed_weight * cues["completed"]
                + config.hull_weight * cues["hull"]
            )
        if np.any(score > 0):
            extra = np.maximum(score, 0.0)
            prior = extra if prior is None else prior + extra
    problem = build_problem(
        visible,
        [p.amodal for p in parts],
        objective=config.objective,
        lam=config.lam,
        min_overlap=config.min_overlap,
        prior=prior,
        penalty_regions=visible_cores(visible, stroke_width) if stroke_width else None,
        ink=ink,
        fixed=fixed,
    )
    return solve(problem, solver=config.solver, dp_max_parts=config.dp_max_parts)
