"""2-opt + Or-opt local search and ILS: never worse, always a permutation, fixed edge kept."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from mission.ordering._jit import rng_state
from mission.ordering.local_search import (
    iterated_local_search,
    neighbour_lists,
    optimise,
    tour_length,
)
from mission.ordering.tour import euclidean_matrix


def _instance(n: int, seed: int) -> np.ndarray:
    return euclidean_matrix(np.random.default_rng(seed).uniform(0, 100, (n, 2)))


def _has_edge(tour: np.ndarray, a: int, b: int) -> bool:
    n = len(tour)
    i = int(np.flatnonzero(tour == a)[0])
    return tour[(i + 1) % n] == b or tour[(i - 1) % n] == b


@given(n=st.integers(4, 60), seed=st.integers(0, 10_000), k=st.integers(1, 12))
def test_local_search_never_worsens_and_keeps_a_permutation(n: int, seed: int, k: int) -> None:
    dist = _instance(n, seed)
    tour = np.random.default_rng(seed + 1).permutation(n).astype(np.int64)
    before = tour_length(dist, tour)
    after = optimise(dist, neighbour_lists(dist, k), tour, -1, -1)
    assert sorted(tour.tolist()) == list(range(n))
    assert after <= before + 1e-9
    assert abs(after - tour_length(dist, tour)) < 1e-6


@given(n=st.integers(5, 60), seed=st.integers(0, 10_000))
def test_fixed_edge_survives_local_search_and_ils(n: int, seed: int) -> None:
    dist = _instance(n, seed)
    fa, fb = n - 1, 0  # the open path's end -> start edge
    rng = np.random.default_rng(seed)
    inner = rng.permutation(np.arange(1, n - 1))
    tour = np.concatenate([[0], inner, [n - 1]]).astype(np.int64)
    before = tour_length(dist, tour)
    nbr = neighbour_lists(dist, 8)
    mid = optimise(dist, nbr, tour, fa, fb)
    assert _has_edge(tour, fa, fb)
    final = iterated_local_search(dist, nbr, tour, fa, fb, 200, 10, rng_state(seed))
    assert sorted(tour.tolist()) == list(range(n))
    assert _has_edge(tour, fa, fb)
    assert final <= mid + 1e-9 <= before + 2e-9


def test_local_search_result_is_2opt_optimal() -> None:
    """With full neighbour lists no improving 2-opt move remains (brute-force check)."""
    n = 40
    dist = _instance(n, 7)
    tour = np.arange(n, dtype=np.int64)
    optimise(dist, neighbour_lists(dist, n - 1), tour, -1, -1)
    for i in range(n):
        for j in range(i + 2, n):
            a, b, c, d = tour[i], tour[(i + 1) % n], tour[j], tour[(j + 1) % n]
            if a == d:
                continue
            assert dist[a, c] + dist[b, d] >= dist[a, b] + dist[c, d] - 1e-9


def test_ils_is_deterministic_per_seed_and_improves() -> None:
    dist = _instance(120, 3)
    nbr = neighbour_lists(dist, 10)
    base = np.arange(120, dtype=np.int64)
    lo = optimise(dist, nbr, base, -1, -1)
    runs = []
    for seed in (5, 5, 6):
        t = base.copy()
        runs.append((iterated_local_search(dist, nbr, t, -1, -1, 3000, 30, rng_state(seed)), t))
    assert runs[0][0] == runs[1][0] and np.array_equal(runs[0][1], runs[1][1])
    assert all(length <= lo + 1e-9 for length, _ in runs)
    assert runs[0][0] < lo  # 3000 kicks find something on a random 120-node instance


def test_neighbour_lists_are_sorted_nearest_first() -> None:
    dist = _instance(30, 1)
    nbr = neighbour_lists(dist, 5)
    assert nbr.shape == (30, 5)
    for v in range(30):
        assert v not in nbr[v]
        d = dist[v, nbr[v]]
        assert np.all(np.diff(d) >= 0)
        others = np.delete(dist[v], v)
        assert np.allclose(d, np.sort(others)[:5])
