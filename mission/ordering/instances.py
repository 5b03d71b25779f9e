"""Seeded random instances of the ordering problem, for the tests and benches of the solvers.

Three kinds of symmetric distance matrices (n, n) in metres, each a pure function of ``n`` and
``seed``: points uniform in a 100 m square, points in a few tight clusters (many near-equal
orders between and within clusters), and shortest paths on an 8-connected 1 m grid around
rectangular obstacles (a metric that is not Euclidean, with exact ties, like the geodesic
distances of a scenario; ``mission.world.geodesic`` builds the real ones, at far higher cost).
TSPLIB instances are ``mission.ordering.tsplib``'s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from mission.ordering.tour import check_matrix, euclidean_matrix


def uniform(n: int, seed: int) -> np.ndarray:
    """Distances between ``n`` points uniform in a 100 m square."""
    return euclidean_matrix(np.random.default_rng(seed).uniform(0.0, 100.0, (n, 2)))


def clustered(n: int, seed: int) -> np.ndarray:
    """Distances between ``n`` points in 2-4 Gaussian clusters (sigma 4 m) in a 100 m square."""
    g = np.random.default_rng(seed)
    k = int(g.integers(2, 5))
    centres = g.uniform(0.0, 100.0, (k, 2))
    return euclidean_matrix(centres[g.integers(0, k, n)] + g.normal(0.0, 4.0, (n, 2)))


def grid_geodesic(n: int, seed: int, size: int = 40) -> np.ndarray:
    """Shortest paths between ``n`` free cells of a ``size`` x ``size`` grid of 1 m cells with
    3-6 rectangular obstacles: 8-connected moves (1 or sqrt 2 m), no corner cutting.

    A draw in which an obstacle walls a chosen cell in is replaced by the next one (still a
    function of ``seed``). Requires ``n`` well below the ~1000 free cells.
    """
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    g = np.random.default_rng(seed)
    free = np.ones((size, size), dtype=bool)
    for _ in range(int(g.integers(3, 7))):
        x, y = g.integers(0, size - 8, 2)
        w, h = g.integers(2, 12, 2)
        free[x:x + w, y:y + h] = False
    cells = np.flatnonzero(free.ravel())
    index = np.full(size * size, -1)
    index[cells] = np.arange(len(cells))
    cx, cy = np.divmod(cells, size)
    rows, cols, weights = [], [], []
    for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
        x2, y2 = cx + dx, cy + dy
        ok = (x2 >= 0) & (x2 < size) & (y2 >= 0) & (y2 < size)
        ok[ok] &= free[x2[ok], y2[ok]]
        if dx and dy:
            ok[ok] &= free[cx[ok] + dx, cy[ok]] & free[cx[ok], cy[ok] + dy]
        rows.append(index[cx[ok] * size + cy[ok]])
        cols.append(index[x2[ok] * size + y2[ok]])
        weights.append(np.full(int(ok.sum()), float(np.hypot(dx, dy))))
    m = len(cells)
    graph = csr_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(m, m))
    pick = index[g.choice(cells, n, replace=False)]
    d = dijkstra(graph, directed=False, indices=pick)[:, pick]
    if not np.all(np.isfinite(d)):
        return grid_geodesic(n, seed + 1_000_003, size)
    return check_matrix(d)


KINDS: dict[str, Callable[[int, int], np.ndarray]] = {
    "uniform": uniform, "clustered": clustered, "geodesic": grid_geodesic}
"""The instance kinds by name, each ``make(n, seed) -> (n, n)``."""
