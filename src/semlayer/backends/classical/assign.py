"""Minimum-cost assignment (Hungarian method) for small square cost matrices.

A few dozen rows at most here, so an O(n^3) pure-numpy version beats importing
scipy.optimize (about 0.6 s) in a command-line call.
"""

from __future__ import annotations

import numpy as np


def min_cost_assignment(cost: np.ndarray) -> np.ndarray:
    """``col[i]`` assigned to row ``i`` minimising the total cost of a square matrix.

    Infinite entries are forbidden pairs; they are replaced by a large finite cost, so a
    row with only forbidden pairs still gets a column (callers check ``cost[i, col[i]]``).

    >>> min_cost_assignment(np.array([[4.0, 1.0], [2.0, 3.0]])).tolist()
    [1, 0]
    """
    c = np.asarray(cost, dtype=np.float64)
    n, m = c.shape
    if n != m:
        raise ValueError(f"cost matrix must be square, got {c.shape}")
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    finite = c[np.isfinite(c)]
    big = (np.abs(finite).max() + 1.0) * (n + 1) if finite.size else 1.0
    c = np.where(np.isfinite(c), c, big)
    u = np.zeros(n + 1)
    v = np.zeros(n + 1)
    p = np.zeros(n + 1, dtype=np.int64)  # p[j]: row matched to column j (1-based, 0 = none)
    way = np.zeros(n + 1, dtype=np.int64)
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        minv = np.full(n + 1, np.inf)
        used = np.zeros(n + 1, dtype=bool)
        while True:
            used[j0] = True
            i0 = p[j0]
            cur = c[i0 - 1] - u[i0] - v[1:]
            free = ~used[1:]
            better = free & (cur < minv[1:])
            minv[1:][better] = cur[better]
            way[1:][better] = j0
            cand = np.where(free, minv[1:], np.inf)
            j1 = int(cand.argmin()) + 1
            delta = cand[j1 - 1]
            u[p[used]] += delta
            v[used] -= delta
            minv[1:][free] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while True:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
            if j0 == 0:
                break
    col = np.zeros(n, dtype=np.int64)
    for j in range(1, n + 1):
        col[p[j] - 1] = j - 1
    return col
