"""The small-instance solver (mission.ordering.threeopt): exact where Held-Karp can tell, never
longer than the memetic solver up to its threshold, and the dispatch that keeps numba away."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.ordering import _jit, memetic
from mission.ordering.instances import KINDS, clustered, uniform
from mission.ordering.kernelhost import worth_a_host
from mission.ordering.memetic import EXACT_MAX_NODES, solve_closed, solve_memetic
from mission.ordering.threeopt import THREEOPT_MAX_NODES, local_search, solve_threeopt
from mission.ordering.tour import tour_length

ROOT = Path(__file__).resolve().parents[3]


def held_karp(dist: np.ndarray, fix_a: int = -1, fix_b: int = -1) -> float:
    """The optimal closed tour length (through the edge fix_a-fix_b if given), by dynamic
    programming over subsets (Held & Karp 1962): O(2^n n^2), fine up to ~16 nodes."""
    n = len(dist)
    fixed = fix_a >= 0
    start = fix_b if fixed else 0
    rest = np.array([v for v in range(n) if v != start and not (fixed and v == fix_a)])
    m = len(rest)
    masks = np.arange(1 << m)
    size = sum((masks >> b) & 1 for b in range(m))
    best = np.full((1 << m, m), np.inf)   # best[S, j]: start -> all of S, ending at rest[j]
    best[1 << np.arange(m), np.arange(m)] = dist[start, rest]
    sub = dist[np.ix_(rest, rest)]
    for k in range(2, m + 1):
        layer = masks[size == k]
        for j in range(m):
            s = layer[(layer >> j) & 1 == 1]
            best[s, j] = (best[s ^ (1 << j)] + sub[:, j]).min(axis=1)
    close = dist[rest, fix_a] + dist[fix_a, start] if fixed else dist[rest, start]
    return float((best[-1] + close).min())


def _ends(n: int, fixed: bool) -> dict[str, int]:
    return {"fix_a": n - 1, "fix_b": 0} if fixed else {}


# --- the reference itself -----------------------------------------------------------------------

@pytest.mark.parametrize("n", [4, 6, 8])
def test_held_karp_agrees_with_enumeration(n: int) -> None:
    for seed, fixed in itertools.product(range(3), (False, True)):
        dist = uniform(n, seed)
        ends = _ends(n, fixed)
        assert held_karp(dist, **ends) == pytest.approx(
            tour_length(dist, memetic._exact(dist, ends.get("fix_a", -1), ends.get("fix_b", -1))),
            rel=1e-12)


# --- quality ------------------------------------------------------------------------------------

@pytest.mark.parametrize("n", range(EXACT_MAX_NODES + 1, 15))
def test_finds_the_optimum_of_seeded_instances(n: int) -> None:
    for (kind, make), seed, fixed in itertools.product(KINDS.items(), range(3), (False, True)):
        dist = make(n, 100 * n + seed)
        ends = _ends(n, fixed)
        got = tour_length(dist, solve_threeopt(dist, seed=seed, **ends))
        assert got == pytest.approx(held_karp(dist, **ends), rel=1e-12), (kind, seed, fixed)


QUALITY_SIZES = (9, 11, 14, 17, 20, 22, 24, 26, 28, THREEOPT_MAX_NODES)


@pytest.mark.parametrize("n", QUALITY_SIZES)
def test_never_longer_than_the_memetic_solver(n: int) -> None:
    assert n <= THREEOPT_MAX_NODES
    for (kind, make), fixed in itertools.product(KINDS.items(), (False, True)):
        seed = 7 * n + fixed
        dist = make(n, seed)
        ends = _ends(n, fixed)
        mine = tour_length(dist, solve_threeopt(dist, seed=seed, **ends))
        theirs = tour_length(dist, solve_memetic(dist, seed=seed, **ends))
        assert mine <= theirs * (1 + 1e-12), (kind, seed, fixed, mine, theirs)


@settings(max_examples=6)
@given(n=st.integers(EXACT_MAX_NODES + 1, THREEOPT_MAX_NODES), seed=st.integers(0, 2**31),
       kind=st.sampled_from(sorted(KINDS)), fixed=st.booleans())
def test_never_longer_than_the_memetic_solver_explored(n: int, seed: int, kind: str,
                                                      fixed: bool) -> None:
    """The same on drawn instances: a few fixed ones here; HYPOTHESIS_PROFILE=explore draws
    new ones every run (bench/order.py --small sweeps wider)."""
    dist = KINDS[kind](n, seed)
    ends = _ends(n, fixed)
    mine = tour_length(dist, solve_threeopt(dist, seed=seed, **ends))
    assert mine <= tour_length(dist, solve_memetic(dist, seed=seed, **ends)) * (1 + 1e-12)


# --- the moves ----------------------------------------------------------------------------------

def _all_moves(tour: np.ndarray, fixed: bool) -> list[np.ndarray]:
    """Every 2-opt and 3-opt neighbour of ``tour``, built the slow way: cut the tour's edges,
    reconnect the segments each possible way (the closing edge kept when ``fixed``)."""
    n = len(tour)
    m = n - 1 if fixed else n
    out = []
    for i, j in itertools.combinations(range(m), 2):
        out.append(np.concatenate([tour[:i + 1], tour[i + 1:j + 1][::-1], tour[j + 1:]]))
    for i, j, k in itertools.combinations(range(m), 3):
        head, s1, s2, tail = tour[:i + 1], tour[i + 1:j + 1], tour[j + 1:k + 1], tour[k + 1:]
        for first, second in ((s1, s2), (s2, s1)):
            for r1, r2 in itertools.product((False, True), repeat=2):
                out.append(np.concatenate([head, first[::-1] if r1 else first,
                                           second[::-1] if r2 else second, tail]))
    return out


@settings(max_examples=25)
@given(n=st.integers(4, 12), seed=st.integers(0, 10_000), fixed=st.booleans(),
       kind=st.sampled_from(sorted(KINDS)))
def test_local_search_leaves_no_improving_2opt_or_3opt_move(n, seed, fixed, kind) -> None:
    dist = KINDS[kind](n, seed)
    tour = np.random.default_rng(seed).permutation(n).astype(np.int64)
    if fixed:   # the solver's layout: fix_b first, fix_a last
        tour = np.concatenate([[0], tour[tour % (n - 1) != 0], [n - 1]]).astype(np.int64)
    before = tour_length(dist, tour)
    length = local_search(dist, tour, fixed, 1e-9)
    assert sorted(tour.tolist()) == list(range(n))
    assert length == pytest.approx(tour_length(dist, tour), rel=1e-12) and length <= before
    if fixed:
        assert tour[0] == 0 and tour[-1] == n - 1
    assert all(tour_length(dist, t) >= length - 1e-6 for t in _all_moves(tour, fixed))


# --- the contract -------------------------------------------------------------------------------

@settings(max_examples=30)
@given(n=st.integers(0, THREEOPT_MAX_NODES), seed=st.integers(0, 10_000), fixed=st.booleans())
def test_a_permutation_that_keeps_the_fixed_edge_and_is_normalised(n, seed, fixed) -> None:
    dist = uniform(n, seed)
    if fixed and n >= 2:
        tour = solve_threeopt(dist, seed=seed, fix_a=n - 1, fix_b=0)
        assert tour[0] == 0 and tour[-1] == n - 1
    else:
        tour = solve_threeopt(dist, seed=seed)
        assert n == 0 or tour[0] == 0
    assert tour.dtype == np.int64 and sorted(tour.tolist()) == list(range(n))


def test_deterministic_per_seed_and_any_fixed_edge() -> None:
    dist = clustered(30, 4)
    a = solve_threeopt(dist, seed=5, fix_a=7, fix_b=19)
    assert a.tolist() == solve_threeopt(dist, seed=5, fix_a=7, fix_b=19).tolist()
    assert a[0] == 19 and a[-1] == 7


def test_solve_closed_dispatches_by_size(monkeypatch) -> None:
    calls = []

    def spy(dist, **kw):
        calls.append(len(dist))
        return solve_memetic(dist, **kw)

    monkeypatch.setattr(memetic, "solve_memetic", spy)
    seen = []
    for n in (EXACT_MAX_NODES, EXACT_MAX_NODES + 1, THREEOPT_MAX_NODES, THREEOPT_MAX_NODES + 1):
        dist = uniform(n, n)
        tour = solve_closed(dist, seed=1, fix_a=n - 1, fix_b=0,
                            progress=lambda f, best_length_m: seen.append((f, best_length_m)))
        assert tour[0] == 0 and tour[-1] == n - 1 and sorted(tour.tolist()) == list(range(n))
        if EXACT_MAX_NODES < n <= THREEOPT_MAX_NODES:
            assert tour.tolist() == solve_threeopt(dist, seed=1, fix_a=n - 1, fix_b=0).tolist()
            assert seen[-1] == (1.0, pytest.approx(tour_length(dist, tour)))
    assert calls == [EXACT_MAX_NODES, THREEOPT_MAX_NODES + 1]


def test_no_kernel_host_up_to_the_threshold(monkeypatch) -> None:
    monkeypatch.setattr(_jit, "HAVE_NUMBA", True)
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert not worth_a_host(22, "memetic")   # the substation
    assert not worth_a_host(THREEOPT_MAX_NODES, "memetic")
    assert worth_a_host(THREEOPT_MAX_NODES + 1, "memetic")


def test_a_solve_up_to_the_threshold_never_imports_numba() -> None:
    code = ("import sys, numpy as np\n"
            "from mission.ordering.memetic import solve_closed\n"
            "from mission.ordering.tour import euclidean_matrix\n"
            f"n = {THREEOPT_MAX_NODES}\n"
            "d = euclidean_matrix(np.random.default_rng(3).uniform(0, 100, (n, 2)))\n"
            "t = solve_closed(d, seed=0, fix_a=n - 1, fix_b=0)\n"
            "print(sorted(t.tolist()) == list(range(n)), 'numba' in sys.modules)\n")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT),
                                                        os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=ROOT, check=True,
                         capture_output=True, text=True, timeout=300).stdout.split()
    assert out == ["True", "False"]
