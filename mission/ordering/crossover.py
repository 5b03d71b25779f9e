"""Tour construction and recombination kernels of the memetic solver.

- ``nearest_neighbour_tour``: the greedy tour from a given first node (Rosenkrantz et al. 1977),
  with an optional fixed closing edge (fix_a, fix_b) that it keeps.
- ``dpx``: the distance-preserving crossover of Freisleben & Merz ("A genetic local search
  algorithm for solving symmetric and asymmetric TSPs", 1996): the child keeps exactly the edges
  both parents share; the fragments they form are joined greedily, each time to the nearest free
  fragment end by an edge that neither parent has (any edge when no such one is left). A fixed
  edge is in both parents, so the child keeps it too.
"""

from __future__ import annotations

import math

import numpy as np

from mission.ordering._jit import flags, ints, jit


@jit
def nearest_neighbour_tour(dist: np.ndarray, first: int, fa: int, fb: int) -> np.ndarray:
    """Greedy tour (n,) int64 starting at ``first``; with fa >= 0 the tour runs fb ... fa.

    With a fixed edge the tour starts at ``fb`` (``first`` is ignored) and ``fa`` is appended
    last, so the closing edge is (fa, fb).
    """
    n = len(dist)
    used = flags(n)
    tour = ints(n, 0)
    if fa >= 0:
        first = fb
        used[fa] = True
    cur = first
    used[cur] = True
    tour[0] = cur
    m = n - 1 if fa >= 0 else n
    for p in range(1, m):
        best = -1
        bd = math.inf
        for v in range(n):
            if not used[v] and dist[cur][v] < bd:
                bd = dist[cur][v]
                best = v
        tour[p] = best
        used[best] = True
        cur = best
    if fa >= 0 and n > 1:
        tour[n - 1] = fa
    return tour


@jit
def _neighbours_of(tour: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = len(tour)
    nxt = ints(n, 0)
    prv = ints(n, 0)
    for p in range(n):
        nxt[tour[p]] = tour[(p + 1) % n]
        prv[tour[p]] = tour[(p - 1) % n]
    return nxt, prv


@jit
def dpx(dist: np.ndarray, nbr: np.ndarray, tour_a: np.ndarray, tour_b: np.ndarray,
        first: int) -> np.ndarray:
    """Distance-preserving crossover of two closed tours (n,) -> child tour (n,) int64."""
    n = len(tour_a)
    an, ap = _neighbours_of(tour_a)
    bn, bp = _neighbours_of(tour_b)
    # fragments: runs of tour_a whose inner edges are in tour_b too
    frag_of = ints(n, -1)
    start = 0
    for p in range(n):  # begin at a cut so no fragment wraps around position 0
        u = tour_a[p]
        v = tour_a[(p + 1) % n]
        if bn[u] != v and bp[u] != v:
            start = (p + 1) % n
            break
    heads = ints(n, 0)
    tails = ints(n, 0)
    order = ints(n, 0)
    nf = 0
    p = 0
    while p < n:
        q = p
        while q + 1 < n:
            u = tour_a[(start + q) % n]
            v = tour_a[(start + q + 1) % n]
            if bn[u] == v or bp[u] == v:
                q += 1
            else:
                break
        heads[nf] = tour_a[(start + p) % n]
        tails[nf] = tour_a[(start + q) % n]
        for r in range(p, q + 1):
            frag_of[tour_a[(start + r) % n]] = nf
            order[r] = tour_a[(start + r) % n]
        nf += 1
        p = q + 1
    if nf <= 1:
        return tour_a.copy()
    # positions of each fragment in ``order`` (fragments are contiguous there)
    fstart = ints(nf, 0)
    flen = ints(nf, 0)
    for r in range(n):
        f = frag_of[order[r]]
        if flen[f] == 0:
            fstart[f] = r
        flen[f] += 1
    used = flags(nf)
    child = ints(n, 0)
    f = frag_of[first]
    fwd = heads[f] == first or tails[f] != first
    m = 0
    for _k in range(nf):
        used[f] = True
        if fwd:
            for r in range(flen[f]):
                child[m] = order[fstart[f] + r]
                m += 1
        else:
            for r in range(flen[f] - 1, -1, -1):
                child[m] = order[fstart[f] + r]
                m += 1
        if m == n:
            break
        e = child[m - 1]
        # nearest free fragment end by a new edge: neighbour list first, then all fragments
        best = -1
        for t in range(len(nbr[0])):
            c = nbr[e][t]
            g = frag_of[c]
            if used[g] or (heads[g] != c and tails[g] != c):
                continue
            if an[e] == c or ap[e] == c or bn[e] == c or bp[e] == c:
                continue
            best = c
            break
        if best < 0:
            bd = math.inf
            for strict in range(2):
                for g in range(nf):
                    if used[g]:
                        continue
                    for c in (heads[g], tails[g]):
                        if strict == 0 and (an[e] == c or ap[e] == c or bn[e] == c or bp[e] == c):
                            continue
                        if dist[e][c] < bd:
                            bd = dist[e][c]
                            best = c
                if best >= 0:
                    break
        f = frag_of[best]
        fwd = heads[f] == best
    return child
