"""2-opt + Or-opt local search with neighbour lists and don't-look bits, and its iterated form.

The kernels work on a closed tour over the nodes of a symmetric distance matrix ``dist (n, n)``
held as two int64 arrays: ``tour[p]`` the node at position p and ``pos[v]`` the position of node
v. An open path with fixed ends is the closed tour whose closing edge ``(fix_a, fix_b)`` is
fixed: no move ever removes it (``fix_a = fix_b = -1`` means nothing is fixed).

- 2-opt: replace edges (a, succ a), (c, succ c) by (a, c), (succ a, succ c), or the mirror move
  with predecessors; c runs over a's K nearest neighbours while d(a, c) < d(a, succ a).
- Or-opt: move a segment of 1-3 nodes with ``a`` at one end between two other adjacent nodes,
  forwards or reversed; the insertion point is next to a neighbour of a segment end.
- Don't-look bits: a FIFO queue of "active" nodes; a node leaves it when no improving move
  starts there and re-enters when one of its tour edges changes.
- Iterated local search: a double-bridge kick on a short stretch (swap two adjacent segments of
  at most ``seg_max`` nodes, so it costs O(seg_max)), local search from the 6 touched nodes,
  keep the result if it is no longer than before, else restore the saved tour.

References: Bentley, "Fast algorithms for geometric traveling salesman problems" (1992) for
neighbour lists and don't-look bits; Johnson & McGeoch, "The TSP: a case study in local
optimization" (1997) for Or-opt and ILS with double-bridge kicks.
"""

from __future__ import annotations

import numpy as np

from mission.ordering._jit import flags, ints, jit, rand_below

_EPS = 1e-9


def neighbour_lists(dist: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` nearest other nodes of every node, nearest first.

    Parameters
    ----------
    dist : (n, n) float64 symmetric distances.
    k : list length (clipped to n - 1).

    Returns
    -------
    (n, k) int64 node indices.
    """
    n = len(dist)
    k = max(1, min(k, n - 1))
    d = dist.astype(np.float64, copy=True)
    np.fill_diagonal(d, np.inf)
    part = np.argpartition(d, k - 1, axis=1)[:, :k]
    rows = np.arange(n)[:, None]
    order = np.argsort(d[rows, part], axis=1, kind="stable")
    return np.ascontiguousarray(part[rows, order].astype(np.int64))


@jit
def tour_length(dist: np.ndarray, tour: np.ndarray) -> float:
    """Length of the closed tour ``tour (n,)``."""
    n = len(tour)
    total = 0.0
    for p in range(n):
        total += dist[tour[p]][tour[(p + 1) % n]]
    return total


@jit
def _fixed(u: int, v: int, fa: int, fb: int) -> bool:
    return (u == fa and v == fb) or (u == fb and v == fa)


@jit
def _reverse(tour: np.ndarray, pos: np.ndarray, i: int, j: int) -> None:
    """Reverse the cyclic stretch of positions i..j (inclusive), or its shorter complement."""
    n = len(tour)
    length = (j - i) % n + 1
    if 2 * length > n:
        i, j = (j + 1) % n, (i - 1) % n
        length = n - length
    for k in range(length // 2):
        a = (i + k) % n
        b = (j - k) % n
        ta = tour[a]
        tb = tour[b]
        tour[a] = tb
        tour[b] = ta
        pos[tb] = a
        pos[ta] = b


@jit
def _push(queue: np.ndarray, inq: np.ndarray, head_tail: np.ndarray, v: int) -> None:
    if not inq[v]:
        n = len(queue)
        queue[head_tail[1] % n] = v
        head_tail[1] += 1
        inq[v] = True


@jit
def _try_2opt(dist: np.ndarray, nbr: np.ndarray, tour: np.ndarray, pos: np.ndarray, a: int,
              fa: int, fb: int, touched: np.ndarray) -> float:
    """Apply the first improving 2-opt move at node ``a``; returns its (negative) delta or 0."""
    n = len(tour)
    pa = pos[a]
    for direction in range(2):
        b = tour[(pa + 1) % n] if direction == 0 else tour[(pa - 1) % n]
        if _fixed(a, b, fa, fb):
            continue
        dab = dist[a][b]
        for t in range(len(nbr[0])):
            c = nbr[a][t]
            dac = dist[a][c]
            if dac >= dab - _EPS:
                break
            d = tour[(pos[c] + 1) % n] if direction == 0 else tour[(pos[c] - 1) % n]
            if c == b or d == a or _fixed(c, d, fa, fb):
                continue
            delta = dac + dist[b][d] - dab - dist[c][d]
            if delta < -_EPS:
                if direction == 0:
                    _reverse(tour, pos, pos[b], pos[c])
                else:
                    _reverse(tour, pos, pos[a], pos[d])
                touched[0] = a
                touched[1] = b
                touched[2] = c
                touched[3] = d
                return delta
    return 0.0


@jit
def _move_segment(tour: np.ndarray, pos: np.ndarray, i: int, k: int, pu: int, rev: bool) -> None:
    """Move the k nodes at positions i..i+k-1 between positions pu and pu+1 (reversed if rev)."""
    n = len(tour)
    seg = ints(3, 0)
    for q in range(k):
        seg[q] = tour[(i + q) % n]
    if rev:
        for q in range(k // 2):
            tmp = seg[q]
            seg[q] = seg[k - 1 - q]
            seg[k - 1 - q] = tmp
    m_fwd = (pu - (i + k)) % n + 1  # nodes nx..u, shifted back by k
    m_bwd = n - k - m_fwd           # nodes v..p, shifted forward by k
    if m_fwd <= m_bwd:
        for q in range(m_fwd):
            v = tour[(i + k + q) % n]
            tour[(i + q) % n] = v
            pos[v] = (i + q) % n
        for q in range(k):
            p = (i + m_fwd + q) % n
            tour[p] = seg[q]
            pos[seg[q]] = p
    else:
        pv = (pu + 1) % n
        for q in range(m_bwd - 1, -1, -1):
            v = tour[(pv + q) % n]
            tour[(pv + q + k) % n] = v
            pos[v] = (pv + q + k) % n
        for q in range(k):
            p = (pv + q) % n
            tour[p] = seg[q]
            pos[seg[q]] = p


@jit
def _try_oropt(dist: np.ndarray, nbr: np.ndarray, tour: np.ndarray, pos: np.ndarray, a: int,
               fa: int, fb: int, touched: np.ndarray) -> float:
    """Apply the first improving Or-opt move of a segment (1-3 nodes) ending at ``a``."""
    n = len(tour)
    pa = pos[a]
    for k in range(1, 4):
        if n < k + 3:
            break
        for side in range(2):
            i = pa if side == 0 else (pa - k + 1) % n  # segment positions i..i+k-1
            s1 = tour[i]
            s2 = tour[(i + k - 1) % n]
            p = tour[(i - 1) % n]
            nx = tour[(i + k) % n]
            if _fixed(p, s1, fa, fb) or _fixed(s2, nx, fa, fb):
                continue
            gain = dist[p][s1] + dist[s2][nx] - dist[p][nx]
            if gain <= _EPS:
                continue
            for end in range(2):
                s = s1 if end == 0 else s2
                for t in range(len(nbr[0])):
                    c = nbr[s][t]
                    if dist[s][c] >= gain - _EPS:
                        break
                    if (pos[c] - i) % n < k:
                        continue
                    for where in range(2):
                        # where 0: edge (c, succ c); where 1: edge (pred c, c)
                        if where == 0:
                            u = c
                            v = tour[(pos[c] + 1) % n]
                        else:
                            u = tour[(pos[c] - 1) % n]
                            v = c
                        if (pos[u] - i) % n < k or (pos[v] - i) % n < k:
                            continue
                        if _fixed(u, v, fa, fb):
                            continue
                        # c adjacent to s: s1 next to u (forward) or next to v (reversed), etc.
                        rev = (end == 0) == (where == 1)
                        if rev:
                            add = dist[u][s2] + dist[s1][v] - dist[u][v]
                        else:
                            add = dist[u][s1] + dist[s2][v] - dist[u][v]
                        delta = add - gain
                        if delta < -_EPS:
                            _move_segment(tour, pos, i, k, pos[u], rev)
                            touched[0] = p
                            touched[1] = nx
                            touched[2] = s1
                            touched[3] = s2
                            touched[4] = u
                            touched[5] = v
                            return delta
    return 0.0


@jit
def local_search(dist: np.ndarray, nbr: np.ndarray, tour: np.ndarray, pos: np.ndarray,
                 queue: np.ndarray, inq: np.ndarray, head_tail: np.ndarray,
                 fa: int, fb: int) -> float:
    """Run 2-opt + Or-opt from the queued active nodes until none is left; returns the delta.

    ``queue (n,)``, ``inq (n,) bool`` and ``head_tail (2,)`` are the don't-look-bit queue; the
    caller fills it (``_push``). ``tour``/``pos`` are changed in place.
    """
    n = len(tour)
    touched = ints(6, 0)
    total = 0.0
    while head_tail[0] < head_tail[1]:
        a = queue[head_tail[0] % n]
        head_tail[0] += 1
        inq[a] = False
        delta = _try_2opt(dist, nbr, tour, pos, a, fa, fb, touched)
        m = 4
        if delta == 0.0:
            delta = _try_oropt(dist, nbr, tour, pos, a, fa, fb, touched)
            m = 6
        if delta != 0.0:
            total += delta
            for q in range(m):
                _push(queue, inq, head_tail, touched[q])
            _push(queue, inq, head_tail, a)
    return total


@jit
def optimise(dist: np.ndarray, nbr: np.ndarray, tour: np.ndarray, fa: int, fb: int) -> float:
    """Local search from every node of ``tour`` (in place); returns the tour length."""
    n = len(tour)
    pos = ints(n, 0)
    for p in range(n):
        pos[tour[p]] = p
    queue = ints(n, 0)
    inq = flags(n)
    head_tail = ints(2, 0)
    for p in range(n):
        _push(queue, inq, head_tail, tour[p])
    if n >= 5:
        local_search(dist, nbr, tour, pos, queue, inq, head_tail, fa, fb)
    return tour_length(dist, tour)


@jit
def _kick(tour: np.ndarray, pos: np.ndarray, dist: np.ndarray, fa: int, fb: int,
          seg_max: int, rng: np.ndarray, touched: np.ndarray) -> float:
    """Local double bridge: x A B y -> x B A y with |A|, |B| <= seg_max; returns the delta."""
    n = len(tour)
    lmax = min(seg_max, (n - 2) // 2)
    for _attempt in range(20):
        p0 = rand_below(rng, n)
        l1 = 1 + rand_below(rng, lmax)
        l2 = 1 + rand_below(rng, lmax)
        x = tour[p0]
        a0 = tour[(p0 + 1) % n]
        a1 = tour[(p0 + l1) % n]
        b0 = tour[(p0 + l1 + 1) % n]
        b1 = tour[(p0 + l1 + l2) % n]
        y = tour[(p0 + l1 + l2 + 1) % n]
        if _fixed(x, a0, fa, fb) or _fixed(a1, b0, fa, fb) or _fixed(b1, y, fa, fb):
            continue
        delta = (dist[x][b0] + dist[b1][a0] + dist[a1][y]
                 - dist[x][a0] - dist[a1][b0] - dist[b1][y])
        buf = ints(l1 + l2, 0)
        for q in range(l2):
            buf[q] = tour[(p0 + l1 + 1 + q) % n]
        for q in range(l1):
            buf[l2 + q] = tour[(p0 + 1 + q) % n]
        for q in range(l1 + l2):
            p = (p0 + 1 + q) % n
            tour[p] = buf[q]
            pos[buf[q]] = p
        touched[0] = x
        touched[1] = a0
        touched[2] = a1
        touched[3] = b0
        touched[4] = b1
        touched[5] = y
        return delta
    return 0.0


@jit
def iterated_local_search(dist: np.ndarray, nbr: np.ndarray, tour: np.ndarray, fa: int, fb: int,
                          n_kicks: int, seg_max: int, rng: np.ndarray) -> float:
    """``n_kicks`` rounds of kick + local search on a locally optimal ``tour`` (in place).

    A round's result is kept when it is not longer than the current tour, else undone. Returns
    the final tour length. Deterministic for a given ``rng`` state (advanced in place).
    """
    n = len(tour)
    if n < 8:
        return optimise(dist, nbr, tour, fa, fb)
    pos = ints(n, 0)
    for p in range(n):
        pos[tour[p]] = p
    saved_tour = tour.copy()
    saved_pos = pos.copy()
    queue = ints(n, 0)
    inq = flags(n)
    head_tail = ints(2, 0)
    touched = ints(6, 0)
    cur = tour_length(dist, tour)
    for _it in range(n_kicks):
        delta = _kick(tour, pos, dist, fa, fb, seg_max, rng, touched)
        for q in range(6):
            _push(queue, inq, head_tail, touched[q])
        delta += local_search(dist, nbr, tour, pos, queue, inq, head_tail, fa, fb)
        if delta <= _EPS:
            cur += delta
            saved_tour[:] = tour
            saved_pos[:] = pos
        else:
            tour[:] = saved_tour
            pos[:] = saved_pos
    return tour_length(dist, tour)
