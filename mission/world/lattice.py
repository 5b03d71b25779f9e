"""The lattice-graph pieces both geodesic searches share (``mission.world.geodesic`` in the
plane, ``mission.world.geodesic3d`` over height levels): a layer's edges (:func:`lattice_edges`)
sampled on a map (:class:`MapSamples`), the undirected graph as scipy's Dijkstra scans it
(:func:`undirected_rows`), the points' joins to the lattice (:func:`lattice_joins`) and string
pulling (:func:`pull_string`)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from mission.world.worldmap import WorldMap

_CORNER_TOL_M = 1e-9  # MapSamples: above the few ulps a bilinear value can fall below its corners
_BOX_SLACK = 1e-6  # MapSamples: cells a sample's rounding can move it beyond its segment's ends
# (dx, dy) of the lattice's undirected edges: 32-connected (king, knight and (3, 1), (3, 2) moves);
# reads a straight run at most 1/cos(18.4 deg / 2) - 1 = 1.3 % long (16-connected: 2.7 %, 8-: 8.2 %)
OFFSETS = ((1, 0), (0, 1), (1, 1), (1, -1), (2, 1), (1, 2), (2, -1), (1, -2),
           (3, 1), (3, 2), (1, 3), (2, 3), (3, -1), (3, -2), (1, -3), (2, -3))


class MapSamples:
    """Whether segments sampled on a map's bilinear lookup (``WorldMap.distance_m``) read at least
    a threshold at every sample, with the same answer as that lookup and most samples spared the
    interpolation: a sample inside the grid whose cell's four corners all read at least the
    threshold plus ``_CORNER_TOL_M`` reads at least the threshold (the bilinear value is a convex
    combination of the corners, up to a few ulps); only the others are interpolated.

    Most segments are not even sampled: one whose end points are inside the grid has every
    sample in the box of cells spanned by its ends' cells, one more on each side (the samples'
    rounding moves them by far less than a cell); when every cell of that box is sure as above,
    so is every sample, and the segment is clear (a count of the unsure cells in the box, from
    a summed-area table per threshold)."""

    def __init__(self, world: WorldMap):
        self.world = world
        sdf = world.sdf_m
        low = np.minimum(np.minimum(sdf[:-1, :-1], sdf[:-1, 1:]),
                         np.minimum(sdf[1:, :-1], sdf[1:, 1:]))
        if not np.isfinite(sdf).all():
            # inf times a zero weight is NaN: interpolate every cell with a non-finite corner
            high = np.maximum(np.maximum(sdf[:-1, :-1], sdf[:-1, 1:]),
                              np.maximum(sdf[1:, :-1], sdf[1:, 1:]))
            low[~np.isfinite(high)] = -np.inf
        ny, nx = world.shape
        # indexed like GridCells.k (j * nx + i, i <= nx - 2, j <= ny - 2)
        self.cell_low = np.full(ny * nx, -np.inf)
        self.cell_low.reshape(ny, nx)[:-1, :-1] = low
        self._unsure: dict[float, NDArray[np.int32]] = {}

    def _unsure_table(self, thr_m: float) -> NDArray[np.int32]:
        """(ny, nx) summed-area table of the cells not sure to read ``thr_m``: entry [j, i] counts
        the unsure cells [< j, < i] (cells as ``cell_low``: j <= ny - 2, i <= nx - 2)."""
        table = self._unsure.get(thr_m)
        if table is None:
            ny, nx = self.world.shape
            unsure = ~(self.cell_low.reshape(ny, nx)[:-1, :-1] >= thr_m + _CORNER_TOL_M)
            table = np.zeros((ny, nx), dtype=np.int32)
            np.cumsum(np.cumsum(unsure, axis=0, dtype=np.int32), axis=1, out=table[1:, 1:])
            self._unsure[thr_m] = table
        return table

    def _boxes_sure(self, a_m: NDArray[np.float64], b_m: NDArray[np.float64], thr_m: float
                    ) -> NDArray[np.bool_]:
        """(E,) True where every cell of segment e's box (see the class docstring) is sure to
        read ``thr_m``: then each of its samples is; False where not or not provably so."""
        w = self.world
        ny, nx = w.shape
        ua = (a_m[:, 0] - w.x0_m) / w.step_m
        ub = (b_m[:, 0] - w.x0_m) / w.step_m
        va = (a_m[:, 1] - w.y0_m) / w.step_m
        vb = (b_m[:, 1] - w.y0_m) / w.step_m
        u0, u1 = np.minimum(ua, ub), np.maximum(ua, ub)
        v0, v1 = np.minimum(va, vb), np.maximum(va, vb)
        # ends a cell inside the grid: every sample is on it (NaN fails here too)
        inner = (u0 >= 1.0) & (u1 <= nx - 2.0) & (v0 >= 1.0) & (v1 <= ny - 2.0)
        u0, u1, v0, v1 = (np.where(inner, x, 1.0) for x in (u0, u1, v0, v1))
        # the box's cells, inclusive: floor(end -+ _BOX_SLACK), within the cells
        i0 = (u0 - _BOX_SLACK).astype(np.int64)
        j0 = (v0 - _BOX_SLACK).astype(np.int64)
        i1 = np.minimum((u1 + _BOX_SLACK).astype(np.int64), nx - 2) + 1  # exclusive
        j1 = np.minimum((v1 + _BOX_SLACK).astype(np.int64), ny - 2) + 1
        flat = self._unsure_table(thr_m).ravel()
        count = (flat.take(j1 * nx + i1) - flat.take(j0 * nx + i1)
                 - flat.take(j1 * nx + i0) + flat.take(j0 * nx + i0))
        return inner & (count == 0)

    def clear(self, a_m: NDArray[np.float64], b_m: NDArray[np.float64], t: NDArray[np.float64],
              thr_m: float) -> NDArray[np.bool_]:
        """(E,) for the segments a_m[e] -> b_m[e] (E, 2) ENU m sampled at the fractions t (m,):
        ``distance_m(a + t (b - a)).min() >= thr_m`` per segment, exactly (the same samples)."""
        if len(t) and not (t.min() >= 0.0 and t.max() <= 1.0):  # samples beyond the ends
            return self._samples_ok(*_samples(a_m, b_m, t), thr_m).all(axis=1)
        out = self._boxes_sure(a_m, b_m, thr_m)
        rest = np.flatnonzero(~out)
        if len(rest):
            sx, sy = _samples(a_m[rest], b_m[rest], t)
            out[rest] = self._samples_ok(sx, sy, thr_m).all(axis=1)
        return out

    def clear_split(self, a_m: NDArray[np.float64], b_m: NDArray[np.float64],
                    parts: NDArray[np.int64], thr_m: float) -> NDArray[np.bool_]:
        """``clear`` with a sample count per segment: (E,) whether segment e, sampled at the
        fractions ``arange(1, parts[e]) / parts[e]``, reads at least ``thr_m`` at every sample
        (the same numbers as ``clear`` on each alone), for segments of many lengths at once."""
        out = self._boxes_sure(a_m, b_m, thr_m)
        rest = np.flatnonzero(~out)
        if len(rest) == 0:
            return out
        m = np.asarray(parts, dtype=np.int64)[rest]
        count = np.maximum(m - 1, 0)
        seg = np.repeat(np.arange(len(rest)), count)  # each sample's segment (of rest)
        first = np.cumsum(count) - count
        t = (np.arange(len(seg)) - first[seg] + 1) / m[seg]  # k / m, as arange(1, m) / m
        a, b = a_m[rest], b_m[rest]
        sx = a[:, 0][seg] + t * (b[:, 0] - a[:, 0])[seg]
        sy = a[:, 1][seg] + t * (b[:, 1] - a[:, 1])[seg]
        ok = self._samples_ok(sx, sy, thr_m)
        out[rest] = np.bincount(seg[~ok], minlength=len(rest)) == 0
        return out

    def _samples_ok(self, sx: NDArray[np.float64], sy: NDArray[np.float64], thr_m: float
                    ) -> NDArray[np.bool_]:
        """Per sample (any shape), ``distance_m((sx, sy)) >= thr_m`` (each answer its own,
        whatever the other samples)."""
        w = self.world
        ny, nx = w.shape
        u = (sx - w.x0_m) / w.step_m
        v = (sy - w.y0_m) / w.step_m
        on_grid = (u.size == 0 or (u.min() >= 0.0 and u.max() <= nx - 1.0
                                  and v.min() >= 0.0 and v.max() <= ny - 1.0))
        with np.errstate(invalid="ignore"):  # NaN (never on the grid) casts to garbage
            k = np.minimum(v.astype(np.int64), ny - 2)
            k *= nx
            k += np.minimum(u.astype(np.int64), nx - 2)
        sure = self.cell_low.take(k, mode="clip") >= thr_m + _CORNER_TOL_M
        if not on_grid:  # off the grid the lookup reads less (GridCells.off): interpolate there
            sure &= (u >= 0.0) & (u <= nx - 1.0) & (v >= 0.0) & (v <= ny - 1.0)
        ok = np.ones(sx.shape, dtype=bool)
        look = np.nonzero(~sure)
        if len(look[0]):
            ok[look] = w.distance_m(np.column_stack([sx[look], sy[look]])) >= thr_m
        return ok


def _samples(a_m: NDArray[np.float64], b_m: NDArray[np.float64], t: NDArray[np.float64]
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The samples (E, m) x and y of segments a -> b at the fractions t (the same numbers as
    a + t (b - a) in (E, m, 2))."""
    sx = a_m[:, 0, None] + t[None, :] * (b_m[:, 0] - a_m[:, 0])[:, None]
    sy = a_m[:, 1, None] + t[None, :] * (b_m[:, 1] - a_m[:, 1])[:, None]
    return sx, sy


def lattice_edges(free: NDArray[np.bool_], g_m: NDArray[np.float64], ids: NDArray[np.int64],
                  origin_m: tuple[float, float], step_m: float, samples: MapSamples,
                  thr_m: float, spacing_m: float
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """The level edges (rows, cols, weights) of one lattice layer: for each move of
    ``OFFSETS`` in turn, from every free node (row-major) to the free node that far on, kept
    unless the edge is low (an end's map value ``g_m`` below ``thr_m`` plus half its length) and
    a sample every ``spacing_m`` or less along it (``samples.clear_split``) reads below ``thr_m``.

    ``free``, ``g_m``, ``ids`` (ny, nx): the free nodes, the map at the nodes, the node ids; node
    [j, i] sits at ``origin_m + step_m * (i, j)``."""
    ny, nx = free.shape
    ox, oy = origin_m
    kept, low_a, low_b, low_m, low_at = [], [], [], [], []
    for dx, dy in OFFSETS:
        ja, ia = max(0, -dy), max(0, -dx)
        jn, i_n = ny - abs(dy), nx - abs(dx)  # the nodes an edge can start from (a window)
        if jn <= 0 or i_n <= 0:
            kept.append(None)
            continue
        sa = (slice(ja, ja + jn), slice(ia, ia + i_n))
        sb = (slice(ja + dy, ja + dy + jn), slice(ia + dx, ia + dx + i_n))
        both = free[sa] & free[sb]
        length = step_m * math.hypot(dx, dy)
        jl, il = np.nonzero(both & (np.minimum(g_m[sa], g_m[sb]) < thr_m + length / 2))
        if len(jl):
            j, i = jl + ja, il + ia
            low_a.append(np.column_stack([ox + step_m * i, oy + step_m * j]))
            low_b.append(np.column_stack([ox + step_m * (i + dx), oy + step_m * (j + dy)]))
            low_m.append(np.full(len(jl), max(2, int(math.ceil(length / spacing_m)))))
            low_at.append((len(kept), jl, il))
        kept.append((both, sa, sb, length))
    if low_a:
        ok = samples.clear_split(np.vstack(low_a), np.vstack(low_b), np.concatenate(low_m),
                                 thr_m)
        start = 0
        for k, jl, il in low_at:
            bad = ~ok[start:start + len(jl)]
            start += len(jl)
            kept[k][0][jl[bad], il[bad]] = False
    rows, cols, ws = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)], [np.zeros(0)]
    for part in kept:
        if part is None:
            continue
        both, sa, sb, length = part
        rows.append(ids[sa][both])
        cols.append(ids[sb][both])
        ws.append(np.full(len(rows[-1]), length))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(ws)


def undirected_rows(graph: sp.csr_matrix) -> sp.csr_matrix:
    """The undirected ``graph`` as a directed CSR graph whose row ``u`` lists ``graph``'s row
    ``u`` and then its transpose's, in their order: the very sequence ``dijkstra(graph,
    directed=False)`` scans at ``u``, so ``dijkstra(undirected_rows(graph))`` takes the same
    heap operations (the same distances and predecessors, ties included) without transposing the
    graph on every call."""
    g = sp.csr_matrix(graph, dtype=np.float64)
    gt = g.T.tocsr()  # as scipy's undirected search takes it
    n = g.shape[0]
    na, nb = np.diff(g.indptr), np.diff(gt.indptr)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(na + nb, out=indptr[1:])
    # which slots of the result are the graph's (a row's first na) and which its transpose's:
    # each part fills its slots in order, row after row
    counts = np.empty(2 * n, dtype=np.int64)
    counts[0::2], counts[1::2] = na, nb
    mine = np.repeat(np.tile(np.array([True, False]), n), counts)
    theirs = ~mine
    indices = np.empty(g.nnz + gt.nnz, dtype=np.int32)
    data = np.empty(g.nnz + gt.nnz)
    indices[mine], indices[theirs] = g.indices, gt.indices
    data[mine], data[theirs] = g.data, gt.data
    return sp.csr_matrix((data, indices, indptr.astype(np.int32)), shape=g.shape)


def pull_string(k_last: int, sees: Callable[[int, int], bool]) -> list[int]:
    """Greedy string pulling over the vertices 0..``k_last`` of a polyline: from each kept
    vertex ``a``, the farthest ``k`` with ``sees(a, k)`` (galloping, then bisection; a visible
    stretch is assumed contiguous) is kept next. Returns the kept indices, 0 and ``k_last``
    included."""
    keep = [0]
    a = 0
    while a < k_last:
        good, bad, probe = a + 1, -1, 2
        while good < k_last:
            k = min(a + probe, k_last)
            if sees(a, k):
                good = k
                probe *= 2
            else:
                bad = k
                break
        if bad > 0:
            while bad - good > 1:
                mid = (good + bad) // 2
                if sees(a, mid):
                    good = mid
                else:
                    bad = mid
        keep.append(good)
        a = good
    return keep


def lattice_joins(pts: NDArray[np.float64], clear_m: NDArray[np.float64], thr_m: float,
                  step_m: float, origin_m: NDArray[np.float64], shape: tuple[int, int],
                  id_grids: list[NDArray[np.int64]], node_pos: NDArray[np.float64],
                  judge: Callable[..., tuple[NDArray[np.bool_], NDArray[np.float64]]]
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """Edges (rows, cols, weights) from each point ``pts[k]`` (node id ``len(node_pos) + k``)
    to the lattice nodes within reach in the plane: ``thr_m`` less the point's clearance
    ``clear_m[k]`` plus 2.5 steps, doubled up to three times until ``judge(k, p, ids, q, dd)``
    (the candidates' ids, positions and planar distances) accepts one; it returns the accepted
    mask and the edges' weights. ``id_grids``: the (ny, nx) node-id grids (one per level; -1:
    no node) of the lattice of ``shape`` with cell [0, 0] at ``origin_m``."""
    ny, nx = shape
    h = step_m
    base = len(node_pos)
    rows, cols, ws = [], [], []
    for k, p in enumerate(pts):
        reach = max(0.0, thr_m - clear_m[k]) + 2.5 * h
        for _ in range(4):
            u = (p[0] - origin_m[0]) / h
            v = (p[1] - origin_m[1]) / h
            r = reach / h
            i0, i1 = max(0, int(u - r)), min(nx - 1, int(u + r) + 1)
            j0, j1 = max(0, int(v - r)), min(ny - 1, int(v + r) + 1)
            ids = np.concatenate([g[j0:j1 + 1, i0:i1 + 1].ravel() for g in id_grids])
            ids = ids[ids >= 0]
            q = node_pos[ids]
            dd = np.hypot(q[:, 0] - p[0], q[:, 1] - p[1])
            near = dd <= reach
            ids, q, dd = ids[near], q[near], dd[near]
            if len(ids):
                ok, w = judge(k, p, ids, q, dd)
                if ok.any():
                    rows.append(np.full(int(ok.sum()), base + k))
                    cols.append(ids[ok])
                    ws.append(w[ok])
                    break
            reach *= 2
    if not rows:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(ws)
