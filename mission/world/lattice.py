"""The lattice-graph pieces both geodesic searches share (``mission.world.geodesic`` in the
plane, ``mission.world.geodesic3d`` over height levels): a layer's edges (:func:`layer_moves`,
:func:`lattice_edges`) sampled on a map (:class:`MapSamples`), the graph as CSR built in order
(:func:`lattice_graph`), the undirected graph as scipy's Dijkstra scans it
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


def layer_moves(free: NDArray[np.bool_], g_m: NDArray[np.float64], origin_m: tuple[float, float],
                step_m: float, samples: MapSamples, thr_m: float, spacing_m: float
                ) -> NDArray[np.bool_]:
    """(len(OFFSETS), ny, nx) the level edges of one lattice layer: entry [o, j, i] is True when
    the edge from free node [j, i] along ``OFFSETS[o]`` to the free node that far on is kept, i.e.
    unless it is low (an end's map value ``g_m`` below ``thr_m`` plus half its length) and a
    sample every ``spacing_m`` or less along it (``samples.clear_split``) reads below ``thr_m``.

    ``free``, ``g_m`` (ny, nx): the free nodes and the map at the nodes; node [j, i] sits at
    ``origin_m + step_m * (i, j)``."""
    ny, nx = free.shape
    ox, oy = origin_m
    kept = np.zeros((len(OFFSETS), ny, nx), dtype=bool)
    low_a, low_b, low_m, low_at = [], [], [], []
    for o, (dx, dy) in enumerate(OFFSETS):
        sa, sb = _windows(ny, nx, dx, dy)
        if sa is None:
            continue
        both = kept[o][sa]
        np.logical_and(free[sa], free[sb], out=both)
        length = step_m * math.hypot(dx, dy)
        jl, il = np.nonzero(both & (np.minimum(g_m[sa], g_m[sb]) < thr_m + length / 2))
        if len(jl):
            j, i = jl + sa[0].start, il + sa[1].start
            low_a.append(np.column_stack([ox + step_m * i, oy + step_m * j]))
            low_b.append(np.column_stack([ox + step_m * (i + dx), oy + step_m * (j + dy)]))
            low_m.append(np.full(len(jl), max(2, int(math.ceil(length / spacing_m)))))
            low_at.append((o, j, i))
    if low_a:
        ok = samples.clear_split(np.vstack(low_a), np.vstack(low_b), np.concatenate(low_m),
                                 thr_m)
        start = 0
        for o, j, i in low_at:
            bad = ~ok[start:start + len(j)]
            start += len(j)
            kept[o, j[bad], i[bad]] = False
    return kept


def lattice_edges(free: NDArray[np.bool_], g_m: NDArray[np.float64], ids: NDArray[np.int64],
                  origin_m: tuple[float, float], step_m: float, samples: MapSamples,
                  thr_m: float, spacing_m: float
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
    """The level edges (rows, cols, weights) of one lattice layer (``layer_moves``), move by
    move of ``OFFSETS``, each move's from its start nodes in row-major order; ``ids`` (ny, nx)
    the node ids."""
    kept = layer_moves(free, g_m, origin_m, step_m, samples, thr_m, spacing_m)
    rows, cols, ws = [np.zeros(0, dtype=np.int64)], [np.zeros(0, dtype=np.int64)], [np.zeros(0)]
    _append_level_edges(ids, kept, step_m, rows, cols, ws)
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(ws)


def _append_level_edges(ids: NDArray[np.int64], kept: NDArray[np.bool_], step_m: float,
                        rows: list[NDArray[np.int64]], cols: list[NDArray[np.int64]],
                        ws: list[NDArray[np.float64]]) -> None:
    """Append one layer's kept moves (``layer_moves``) to ``rows``, ``cols``, ``ws``: move by
    move of ``OFFSETS``, each move's from its start nodes in row-major order."""
    ny, nx = ids.shape
    for o, (dx, dy) in enumerate(OFFSETS):
        sa, sb = _windows(ny, nx, dx, dy)
        if sa is None:
            continue
        both = kept[o][sa]
        rows.append(ids[sa][both])
        cols.append(ids[sb][both])
        ws.append(np.full(len(rows[-1]), step_m * math.hypot(dx, dy)))


def _windows(ny: int, nx: int, dx: int, dy: int) -> tuple[tuple[slice, slice] | None, ...]:
    """The windows of the start and end nodes of a move (dx, dy) on an (ny, nx) layer, or
    (None, None) when the layer is too small for it."""
    ja, ia = max(0, -dy), max(0, -dx)
    jn, i_n = ny - abs(dy), nx - abs(dx)
    if jn <= 0 or i_n <= 0:
        return None, None
    return ((slice(ja, ja + jn), slice(ia, ia + i_n)),
            (slice(ja + dy, ja + dy + jn), slice(ia + dx, ia + dx + i_n)))


# the moves in the order of their end node's id from a given start node (row-major ids)
_BY_ID = tuple(sorted(range(len(OFFSETS)), key=lambda o: (OFFSETS[o][1], OFFSETS[o][0])))


def lattice_graph(layers: list[tuple[NDArray[np.bool_], NDArray[np.int64], NDArray[np.bool_]]],
                  step_m: float, rises_m: list[float], joins: tuple[NDArray[np.int64], ...],
                  n_nodes: int) -> sp.csr_matrix:
    """The lattice's graph, CSR, the very arrays of ``coo_matrix((w, (rows, cols))).tocsr()``
    over its edges (each row's columns ascending), built in order instead of sorted.

    ``layers``: per level, bottom up, ``(free, ids, moves)``: the free nodes and node ids (ny,
    nx; ids row-major, level after level) and ``layer_moves``'s kept moves. Edges: each level's
    moves (weight ``step_m`` times the move's length), a vertical edge from every node of level
    k > 0 down to the same cell of level k - 1 where both are free (weight ``rises_m[k - 1]``),
    and ``joins`` (rows, cols, weights): from the points (the rows after the lattice's) to
    lattice nodes. A node's row is then its edge down (the lowest id), then its moves in the
    order of their end's id (``_BY_ID``); a point's row its joins by column.
    """
    jr, jc, jw = (np.asarray(x) for x in joins)
    order = np.lexsort((jc, jr))
    jr, jc, jw = jr[order], jc[order], jw[order]
    n_lat = sum(int(free.sum()) for free, _, _ in layers)
    twice = len(jr) > 1 and bool(np.any((jr[1:] == jr[:-1]) & (jc[1:] == jc[:-1])))
    if twice or n_nodes >= 2**31 - 1 or (len(jr) and (jr.min() < n_lat or jr.max() >= n_nodes)):
        return _graph_of(layers, step_m, rises_m, (jr, jc, jw), n_nodes)
    counts, indices, data = [], [], []
    moves = list(_BY_ID)
    lengths = [step_m * math.hypot(*OFFSETS[o]) for o in moves]
    for k, (free, ids, kept) in enumerate(layers):
        ny, nx = free.shape
        at = np.flatnonzero(free.ravel())  # the level's nodes, in id order
        ends = np.full((len(moves), ny, nx), -1, dtype=np.int32)
        for s, o in enumerate(moves):
            sa, sb = _windows(ny, nx, *OFFSETS[o])
            if sa is not None:
                ends[s][sa] = ids[sb]
        # (slots, nodes): a node's slots in its row's order, its edge down first
        present = kept[moves].reshape(len(moves), -1).take(at, axis=1)
        cols = ends.reshape(len(moves), -1).take(at, axis=1)
        weights = np.array(lengths)
        if k > 0:
            below_free, below_ids = layers[k - 1][0], layers[k - 1][1]
            present = np.vstack([below_free.ravel()[at], present])
            cols = np.vstack([below_ids.ravel()[at].astype(np.int32), cols])
            weights = np.concatenate([[rises_m[k - 1]], weights])
        mask = np.ascontiguousarray(present.T)  # (nodes, slots)
        counts.append(mask.sum(axis=1))
        indices.append(np.ascontiguousarray(cols.T)[mask])
        data.append(np.broadcast_to(weights, mask.shape)[mask])
    counts.append(np.bincount(jr - n_lat, minlength=n_nodes - n_lat) if len(jr)
                  else np.zeros(n_nodes - n_lat, dtype=np.int64))
    indices.append(jc.astype(np.int32))
    data.append(jw.astype(np.float64))
    indptr = np.zeros(n_nodes + 1, dtype=np.int64)
    np.cumsum(np.concatenate(counts), out=indptr[1:])
    if indptr[-1] >= 2**31 - 1:
        return _graph_of(layers, step_m, rises_m, (jr, jc, jw), n_nodes)
    return sp.csr_matrix((np.concatenate(data), np.concatenate(indices).astype(np.int32),
                          indptr.astype(np.int32)), shape=(n_nodes, n_nodes))


def _graph_of(layers: list[tuple[NDArray[np.bool_], NDArray[np.int64], NDArray[np.bool_]]],
              step_m: float, rises_m: list[float], joins: tuple[NDArray[np.int64], ...],
              n_nodes: int) -> sp.csr_matrix:
    """``lattice_graph`` by its definition: the edges' coo matrix, converted."""
    rows, cols, ws = [], [], []
    for k, (free, ids, kept) in enumerate(layers):
        _append_level_edges(ids, kept, step_m, rows, cols, ws)
        if k > 0:
            both = free & layers[k - 1][0]
            rows.append(ids[both])
            cols.append(layers[k - 1][1][both])
            ws.append(np.full(int(both.sum()), rises_m[k - 1]))
    rows.append(np.asarray(joins[0]))
    cols.append(np.asarray(joins[1]))
    ws.append(np.asarray(joins[2], dtype=float))
    return sp.coo_matrix((np.concatenate(ws), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n_nodes, n_nodes)).tocsr()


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
