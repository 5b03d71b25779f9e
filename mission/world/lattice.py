"""The lattice-graph pieces both geodesic searches share (``mission.world.geodesic`` in the
plane, ``mission.world.geodesic3d`` over height levels): edges sampled on a map
(:class:`MapSamples`), the undirected graph as scipy's Dijkstra scans it
(:func:`undirected_rows`), the points' joins to the lattice (:func:`lattice_joins`) and string
pulling (:func:`pull_string`)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from mission.world.worldmap import WorldMap

_CORNER_TOL_M = 1e-9  # MapSamples: above the few ulps a bilinear value can fall below its corners


class MapSamples:
    """Whether segments sampled on a map's bilinear lookup (``WorldMap.distance_m``) read at least
    a threshold at every sample, with the same answer as that lookup and most samples spared the
    interpolation: a sample inside the grid whose cell's four corners all read at least the
    threshold plus ``_CORNER_TOL_M`` reads at least the threshold (the bilinear value is a convex
    combination of the corners, up to a few ulps); only the others are interpolated."""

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

    def clear(self, a_m: NDArray[np.float64], b_m: NDArray[np.float64], t: NDArray[np.float64],
              thr_m: float) -> NDArray[np.bool_]:
        """(E,) for the segments a_m[e] -> b_m[e] (E, 2) ENU m sampled at the fractions t (m,):
        ``distance_m(a + t (b - a)).min() >= thr_m`` per segment, exactly (the same samples)."""
        w = self.world
        ny, nx = w.shape
        # the samples, coordinate by coordinate (the same numbers as a + t (b - a) in (E, m, 2))
        sx = a_m[:, 0, None] + t[None, :] * (b_m[:, 0] - a_m[:, 0])[:, None]
        sy = a_m[:, 1, None] + t[None, :] * (b_m[:, 1] - a_m[:, 1])[:, None]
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
        return ok.all(axis=1)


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
    rows_a = np.repeat(np.arange(n), na)
    rows_b = np.repeat(np.arange(n), nb)
    pos_a = indptr[rows_a] + np.arange(g.nnz) - g.indptr[rows_a]
    pos_b = indptr[rows_b] + na[rows_b] + np.arange(gt.nnz) - gt.indptr[rows_b]
    indices = np.empty(g.nnz + gt.nnz, dtype=np.int32)
    data = np.empty(g.nnz + gt.nnz)
    indices[pos_a], indices[pos_b] = g.indices, gt.indices
    data[pos_a], data[pos_b] = g.data, gt.data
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
