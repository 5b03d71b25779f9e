"""Small instances in plain numpy: iterated 3-opt over the whole neighbourhood at once.

The ordering's solver from ``EXACT_MAX_NODES + 1`` = 9 to :data:`THREEOPT_MAX_NODES` nodes
(``mission.ordering.memetic.solve_closed`` dispatches): no numba, no second process, the same
problem as the memetic solver (a closed tour over every node of a symmetric matrix, optionally
through the fixed edge ``fix_a``–``fix_b``, an open path's end -> start), deterministic per seed.

- **Local search**: 2-opt and full 3-opt, best improvement. At this size every move fits in a few
  arrays: the tour's distance matrix ``P = dist[tour][:, tour]`` once per step, then the deltas
  of all pairs ``i < j`` (2-opt) and all triples ``i < j < k`` of tour edges under the four
  reconnections that are no 2-opt move (``a [b..c] [d..e] f`` -> ``a c..b e..d f``,
  ``a d..e b..c f``, ``a d..e c..b f``, ``a e..d b..c f``) are gathers from ``P`` by index arrays
  built once per size; the best improving 2-opt move is applied if there is one, else the best
  3-opt move, until none improves. Or-opt (a segment moved, either way round) is a 3-opt move.
- **Iterated local search**: a kick of two random segment swaps (``x A B y -> x B A y``, the
  double bridge, twice: six edges, so one 3-opt move cannot simply undo it), local search, keep
  the result when it is not longer; ``kicks_per_node`` kicks from the greedy tour.
- **Fixed edge**: the tour is held as ``fix_b ... fix_a`` and no move cuts the closing edge.

Why, and up to what size (``python bench/order.py --small`` measures it, all in one run; numbers
of 2026-12-20 on the shared 2-core VM at load ~7): the 3-opt solve of 22 nodes (the substation)
takes 0.027 s of CPU, the compiled memetic 0.035 s *after* numba's import and the cached kernels
(0.96 s of CPU in a fresh process, the kernel host's cost), its Python twins 1.28 s. The 3-opt
step costs O(n^3) elements and the kicks grow with n, so its time grows ~n^4: 9 nodes 0.004 s,
16: 0.017, 26: 0.040, 30: 0.076 (the compiled memetic solve alone: 0.061), 40: 0.24 s. Its tours
were never longer than the memetic's (rtol 1e-12) on 600 seeded instances per size (uniform,
clustered and grid-geodesic, open and closed) at 26, 28, 30, 32 and 34 nodes; the first longer
one showed at 36 (1 in 300). :data:`THREEOPT_MAX_NODES` = 30: up to there faster than the
compiled solve itself or within 1.3x of it, 13x and more below numba's load, and six sizes
below the first miss.
Up to 14 nodes its tours are the optimum (Held-Karp) on every tested instance
(``tests/mission/ordering/test_threeopt.py``).

References: Lin, "Computer solutions of the traveling salesman problem" (1965) for 3-opt; Martin,
Otto & Felten, "Large-step Markov chains for the TSP" (1991) and Johnson & McGeoch (1997) for
iterated local search with double-bridge kicks.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from mission.ordering._jit import _rand_below_py, rng_state

THREEOPT_MAX_NODES = 30
"""Largest instance ``memetic.solve_closed`` solves here (measured: see the module docstring);
bigger ones go to the memetic solver."""

KICKS_PER_NODE = 8
"""Kicks of the iterated local search per node (the budget: a count, not a time)."""


class _Moves:
    """Every 2-opt pair and 3-opt triple of removable tour edges, as flat indices into ``P``.

    Edge ``p`` joins positions ``p`` and ``p + 1`` (mod n); with a fixed edge the tour is
    ``fix_b ... fix_a`` and edge ``n - 1`` (``fix_a -> fix_b``) is never removed.
    """

    def __init__(self, n: int, fixed: bool) -> None:
        m = n - 1 if fixed else n
        nx = (np.arange(n) + 1) % n
        i, j = np.triu_indices(m, 1)
        self.i2, self.j2 = i, j
        nn = n * n  # -e[p] sits at nn + p of the extended P (local_search)
        self.idx2 = np.stack([i * n + j, nx[i] * n + nx[j], nn + i, nn + j])
        a, b, c = np.meshgrid(np.arange(m), np.arange(m), np.arange(m), indexing="ij")
        keep = (a < b) & (b < c)
        i, j, k = a[keep], b[keep], c[keep]
        i1, j1, k1 = nx[i], nx[j], nx[k]
        self.i3, self.j3, self.k3 = i, j, k
        # the added edges of the four reconnections, three per row group (see _apply3)
        self.idx3 = np.stack([i * n + j, i1 * n + k, j1 * n + k1,
                              i * n + j1, i1 * n + k, j * n + k1,
                              i * n + j1, j * n + k, i1 * n + k1,
                              i * n + k, i1 * n + j1, j * n + k1,
                              nn + i, nn + j, nn + k]).reshape(5, 3, -1)
        self.diag = np.arange(n) * n + nx
        self.n = n


@lru_cache(maxsize=8)
def _moves(n: int, fixed: bool) -> _Moves:
    return _Moves(n, fixed)


def _apply3(tour: np.ndarray, i: int, j: int, k: int, r: int) -> None:
    """Reconnection ``r`` of ``a [b..c] [d..e] f`` (a = tour[i], c = tour[j], e = tour[k])."""
    s1 = tour[i + 1:j + 1]
    s2 = tour[j + 1:k + 1]
    if r == 0:
        mid = (s1[::-1], s2[::-1])   # a-c, b-e, d-f
    elif r == 1:
        mid = (s2, s1)               # a-d, e-b, c-f
    elif r == 2:
        mid = (s2, s1[::-1])         # a-d, e-c, b-f
    else:
        mid = (s2[::-1], s1)         # a-e, d-b, c-f
    tour[i + 1:k + 1] = np.concatenate(mid)


def local_search(dist: np.ndarray, tour: np.ndarray, fixed: bool, eps: float) -> float:
    """2-opt + 3-opt, best improvement, on ``tour (n,)`` in place; returns its length.

    A move is made when it shortens the tour by more than ``eps``. With ``fixed`` the closing
    edge ``tour[-1] -> tour[0]`` is kept.
    """
    mv = _moves(len(tour), fixed)
    n3 = len(mv.i3)
    while True:
        pf = dist.take(tour, 0).take(tour, 1).ravel()
        e = pf.take(mv.diag)
        pe = np.concatenate([pf, -e])
        if len(mv.i2):
            g2 = pe.take(mv.idx2)
            d2 = g2[0] + g2[1]
            d2 += g2[2]
            d2 += g2[3]
            b = int(d2.argmin())
            if d2[b] < -eps:
                i, j = int(mv.i2[b]), int(mv.j2[b])
                tour[i + 1:j + 1] = tour[i + 1:j + 1][::-1]
                continue
        if n3 == 0:
            return float(e.sum())
        g = pe.take(mv.idx3)
        s = g[:, 0] + g[:, 1]
        s += g[:, 2]
        d3 = s[:4]
        d3 += s[4]
        b = int(d3.argmin())
        r, q = divmod(b, n3)
        if d3[r, q] >= -eps:
            return float(e.sum())
        _apply3(tour, int(mv.i3[q]), int(mv.j3[q]), int(mv.k3[q]), r)


def _greedy(dist: np.ndarray, first: int, last: int) -> np.ndarray:
    """Nearest-neighbour tour from ``first``; with ``last >= 0`` it ends there."""
    n = len(dist)
    free = np.ones(n, dtype=bool)
    tour = np.empty(n, dtype=np.int64)
    tour[0] = cur = first
    free[first] = False
    m = n
    if last >= 0:
        free[last] = False
        tour[n - 1] = last
        m = n - 1
    for p in range(1, m):
        cur = int(np.where(free, dist[cur], np.inf).argmin())
        tour[p] = cur
        free[cur] = False
    return tour


def _swap_segments(tour: np.ndarray, cuts: list[int]) -> np.ndarray:
    """``x A B y -> x B A y`` for the cut positions ``a < b < c`` (A = [a, b), B = [b, c))."""
    a, b, c = sorted(cuts)
    return np.concatenate([tour[:a], tour[b:c], tour[a:b], tour[c:]])


def _cuts(rng: list[int], lo: int, hi: int) -> list[int]:
    """Three distinct positions in [lo, hi) from the xorshift ``rng``."""
    out: list[int] = []
    while len(out) < 3:
        v = lo + _rand_below_py(rng, hi - lo)
        if v not in out:
            out.append(v)
    return out


def solve_threeopt(dist: np.ndarray, *, seed: int = 0, fix_a: int = -1, fix_b: int = -1,
                   kicks_per_node: float = KICKS_PER_NODE) -> np.ndarray:
    """A short closed tour over all nodes of ``dist`` by iterated 3-opt.

    Parameters
    ----------
    dist : (n, n) float64 symmetric non-negative distances (``tour.check_matrix``'s).
    seed : random seed of the kicks; the tour is a pure function of ``dist`` and ``seed``.
    fix_a, fix_b : an edge the tour contains (the open path's end -> start), or -1.
    kicks_per_node : the budget.

    Returns
    -------
    (n,) int64 node indices, a permutation; with a fixed edge it starts at ``fix_b`` and ends at
    ``fix_a``, else it starts at node 0.
    """
    n = int(dist.shape[0])
    if n <= 3:
        return np.arange(n, dtype=np.int64)
    fixed = fix_a >= 0
    tour = _greedy(dist, fix_b if fixed else 0, fix_a if fixed else -1)
    eps = 1e-12 * n * float(dist.max())
    cur = local_search(dist, tour, fixed, eps)
    lo, hi = (1, n - 1) if fixed else (1, n)   # cut positions that keep tour[0] (and tour[-1])
    if hi - lo < 3:
        return tour
    rng = [int(rng_state(seed)[0])]
    for _ in range(int(round(kicks_per_node * n))):
        cand = _swap_segments(_swap_segments(tour, _cuts(rng, lo, hi)), _cuts(rng, lo, hi))
        length = local_search(dist, cand, fixed, eps)
        if length <= cur + eps:
            tour, cur = cand, length
    return tour
