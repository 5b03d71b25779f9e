"""The lattice pieces both geodesic searches share: a layer's edges and their map samples, against
the per-edge definitions (sample by sample on ``WorldMap.distance_m``, offset by offset)."""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.world.lattice import (
    OFFSETS,
    MapSamples,
    lattice_edges,
    lattice_graph,
    layer_moves,
    undirected_rows,
)
from mission.world.worldmap import WorldMap


def _field(rng: np.random.Generator, ny: int, nx: int, step: float) -> WorldMap:
    """A smooth-ish random field: mostly well above the thresholds below, with a few pits (so
    most boxes of cells are sure and some segments are not clear)."""
    yy, xx = np.mgrid[0:ny, 0:nx] * step
    sdf = np.full((ny, nx), 6.0)
    for _ in range(int(rng.integers(1, 5))):
        cx, cy = rng.uniform(0, nx * step), rng.uniform(0, ny * step)
        sdf = np.minimum(sdf, np.hypot(xx - cx, yy - cy) - rng.uniform(0.2, 1.5))
    sdf = np.round(sdf, 2)  # values on a grid: thresholds at corner values happen
    return WorldMap._frozen(step, -3.0, 1.5, sdf <= 0, sdf, 100.0, True)


def _sampled(world: WorldMap, a: np.ndarray, b: np.ndarray, parts: np.ndarray,
             thr: float) -> np.ndarray:
    """The definition: every sample a + t (b - a), t = k / parts, reads at least thr."""
    out = []
    for p, q, m in zip(a, b, parts, strict=True):
        t = np.arange(1, m) / m
        s = p[None, :] + t[:, None] * (q - p)[None, :]
        out.append(bool((world.distance_m(s) >= thr).all()) if len(t) else True)
    return np.array(out, dtype=bool)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 100_000), st.sampled_from([0.0, 0.7, 1.0, 2.5]))
def test_clear_and_clear_split_answer_as_sampling_the_lookup(seed: int, thr: float) -> None:
    # segments inside the grid (most boxes sure: no sample looked at), across its edge and off
    # it, some ending on cell centres; per-segment sample counts 0..12
    rng = np.random.default_rng(seed)
    ny, nx = (int(v) for v in rng.integers(6, 40, size=2))
    step = float(rng.choice([0.25, 0.5]))
    world = _field(rng, ny, nx, step)
    lo = np.array([world.x0_m - 1.0, world.y0_m - 1.0])
    hi = np.array([world.x0_m + step * (nx - 1) + 1.0, world.y0_m + step * (ny - 1) + 1.0])
    a = rng.uniform(lo, hi, size=(60, 2))
    b = a + rng.normal(0.0, 4 * step, size=(60, 2))
    a[:10] = np.column_stack([world.x0_m + step * rng.integers(0, nx, 10),
                              world.y0_m + step * rng.integers(0, ny, 10)])
    parts = rng.integers(0, 13, size=60)
    samples = MapSamples(world)
    assert np.array_equal(samples.clear_split(a, b, parts, thr),
                          _sampled(world, a, b, parts, thr))
    t = np.arange(1, 7) / 7
    assert np.array_equal(samples.clear(a, b, t, thr),
                          _sampled(world, a, b, np.full(60, 7), thr))


def _edges_one_by_one(free: np.ndarray, g: np.ndarray, ids: np.ndarray, origin: tuple,
                      step: float, world: WorldMap, thr: float, spacing: float) -> tuple:
    """A layer's edges by their definition, move by move and node by node (row-major)."""
    ny, nx = free.shape
    rows, cols, ws = [], [], []
    for dx, dy in OFFSETS:
        length = step * math.hypot(dx, dy)
        m = max(2, int(math.ceil(length / spacing)))
        for j, i in zip(*np.nonzero(free), strict=True):
            jb, ib = j + dy, i + dx
            if not (0 <= jb < ny and 0 <= ib < nx and free[jb, ib]):
                continue
            if min(g[j, i], g[jb, ib]) < thr + length / 2:
                a = np.array([[origin[0] + step * i, origin[1] + step * j]])
                b = np.array([[origin[0] + step * ib, origin[1] + step * jb]])
                if not _sampled(world, a, b, np.array([m]), thr)[0]:
                    continue
            rows.append(ids[j, i])
            cols.append(ids[jb, ib])
            ws.append(length)
    return np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64), np.array(ws)


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 100_000))
def test_lattice_edges_are_the_per_move_per_node_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    world = _field(rng, int(rng.integers(20, 45)), int(rng.integers(20, 45)), 0.25)
    step = float(rng.choice([0.5, 0.66, 0.9]))
    (x0, y0, x1, y1) = world.extent_m
    ny, nx = int((y1 - y0 - 0.5) / step), int((x1 - x0 - 0.5) / step)
    origin = (x0 + 0.25, y0 + 0.25)
    gx, gy = np.meshgrid(origin[0] + step * np.arange(nx), origin[1] + step * np.arange(ny))
    g = world.distance_m(np.column_stack([gx.ravel(), gy.ravel()])).reshape(ny, nx)
    thr = float(rng.choice([0.5, 1.0]))
    free = g >= thr
    ids = np.full((ny, nx), -1, dtype=np.int64)
    ids[free] = np.arange(int(free.sum()))
    got = lattice_edges(free, g, ids, origin, step, MapSamples(world), thr, 0.125)
    want = _edges_one_by_one(free, g, ids, origin, step, world, thr, 0.125)
    for x, y in zip(got, want, strict=True):
        assert x.dtype == y.dtype
        assert np.array_equal(x, y)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 100_000))
def test_undirected_rows_lists_a_row_then_its_transposes(seed: int) -> None:
    # row u: the graph's row u, then the transpose's row u, each in its own order (empty rows,
    # explicit zeros and rows of one part only included)
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 50))
    m = int(rng.integers(0, 4 * n))
    g = sp.coo_matrix((rng.integers(0, 4, m).astype(float),
                       (rng.integers(0, n, m), rng.integers(0, n, m))), shape=(n, n)).tocsr()
    gt = g.T.tocsr()
    got = undirected_rows(g)
    assert got.indices.dtype == np.int32 and got.indptr.dtype == np.int32
    for u in range(n):
        row = slice(got.indptr[u], got.indptr[u + 1])
        a, b = slice(g.indptr[u], g.indptr[u + 1]), slice(gt.indptr[u], gt.indptr[u + 1])
        assert np.array_equal(got.indices[row], np.concatenate([g.indices[a], gt.indices[b]]))
        assert np.array_equal(got.data[row], np.concatenate([g.data[a], gt.data[b]]))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 100_000), st.integers(1, 4), st.booleans())
def test_lattice_graph_is_the_coo_conversion_of_its_edges(seed: int, n_levels: int,
                                                          twice: bool) -> None:
    # layers of random free cells and kept moves, vertical edges between levels, points joined
    # to nodes (some at zero length, some joined twice with ``twice``: the general conversion
    # then sums them): the very CSR arrays of coo_matrix(edges).tocsr()
    rng = np.random.default_rng(seed)
    ny, nx = (int(v) for v in rng.integers(1, 9, size=2))
    step = 0.7
    layers, rows, cols, ws, count = [], [], [], [], 0
    for k in range(n_levels):
        free = rng.random((ny, nx)) < 0.7
        ids = np.full((ny, nx), -1, dtype=np.int64)
        ids[free] = count + np.arange(int(free.sum()))
        count += int(free.sum())
        coin = rng.random((len(OFFSETS), ny, nx)) < 0.6
        kept = np.zeros(coin.shape, dtype=bool)  # as layer_moves: between free nodes only
        for o, (dx, dy) in enumerate(OFFSETS):
            for j, i in zip(*np.nonzero(free), strict=True):
                jb, ib = j + dy, i + dx
                if 0 <= jb < ny and 0 <= ib < nx and free[jb, ib] and coin[o, j, i]:
                    kept[o, j, i] = True
                    rows.append(ids[j, i])
                    cols.append(ids[jb, ib])
                    ws.append(step * math.hypot(dx, dy))
        if k > 0:
            below = layers[-1]
            both = free & below[0]
            rows += ids[both].tolist()
            cols += below[1][both].tolist()
            ws += [0.5 * k] * int(both.sum())
        layers.append((free, ids, kept))
    n_pts = int(rng.integers(1, 4))
    jr, jc, jw = [], [], []
    for p in range(n_pts):
        for q in (rng.choice(count, size=min(count, 3), replace=False) if count else []):
            jr.append(count + p)
            jc.append(int(q))
            jw.append(float(rng.choice([0.0, 1.25, 2.5])))
    if twice and jr:
        jr.append(jr[0])
        jc.append(jc[0])
        jw.append(1.0)
    n = count + n_pts
    want = sp.coo_matrix((np.array(ws + jw), (np.array(rows + jr, dtype=np.int64),
                                              np.array(cols + jc, dtype=np.int64))),
                         shape=(n, n)).tocsr()
    got = lattice_graph(layers, step, [0.5 * k for k in range(1, n_levels)],
                        (np.array(jr, dtype=np.int64), np.array(jc, dtype=np.int64),
                         np.array(jw)), n)
    for a, b in ((got.indptr, want.indptr), (got.indices, want.indices), (got.data, want.data)):
        assert a.dtype == b.dtype
        assert np.array_equal(a, b)


def test_layer_moves_are_the_edges_lattice_edges_lists():
    rng = np.random.default_rng(3)
    world = _field(rng, 30, 34, 0.25)
    step = 0.66
    ny, nx = 10, 11
    origin = (world.x0_m + 0.3, world.y0_m + 0.3)
    gx, gy = np.meshgrid(origin[0] + step * np.arange(nx), origin[1] + step * np.arange(ny))
    g = world.distance_m(np.column_stack([gx.ravel(), gy.ravel()])).reshape(ny, nx)
    free = g >= 0.8
    ids = np.full((ny, nx), -1, dtype=np.int64)
    ids[free] = np.arange(int(free.sum()))
    kept = layer_moves(free, g, origin, step, MapSamples(world), 0.8, 0.125)
    rows, cols, _ = lattice_edges(free, g, ids, origin, step, MapSamples(world), 0.8, 0.125)
    assert kept.sum() == len(rows) and not kept[:, ~free].any()
    some_cut = False
    for o, (dx, dy) in enumerate(OFFSETS):
        j, i = np.nonzero(kept[o])
        assert np.all(free[j + dy, i + dx])
        could = free & np.roll(np.roll(free, -dy, axis=0), -dx, axis=1)
        some_cut |= bool((could & ~kept[o])[3:-3, 3:-3].any())
    assert some_cut  # the samples cut some edges between free nodes
