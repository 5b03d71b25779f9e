"""The default (memetic) solver: TSPLIB optimum, fixed ends, determinism, progress."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.ordering import MemeticConfig, solve_closed
from mission.ordering.crossover import dpx, nearest_neighbour_tour
from mission.ordering.local_search import neighbour_lists, optimise
from mission.ordering.tour import euclidean_matrix, tour_length
from mission.ordering.tsplib import TsplibInstance, tour_length_rounded

DATA = Path(__file__).resolve().parents[3] / "bench" / "data"
SMALL = MemeticConfig(population=3, generations=3, init_kicks_per_node=2,
                      child_kicks_per_node=2, best_kicks_per_node=2)


def test_finds_the_proven_optimum_of_eil51_and_berlin52() -> None:
    optima = json.loads((DATA / "optima.json").read_text())
    for name in ("eil51", "berlin52"):
        inst = TsplibInstance.from_file(DATA / f"{name}.tsp")
        tour = solve_closed(inst.distance_matrix(), seed=0)
        assert sorted(tour.tolist()) == list(range(inst.n))
        length = tour_length_rounded(inst.xy, tour)
        assert length <= optima[name] * 1.005, (name, length, optima[name])


@given(n=st.integers(0, 40), seed=st.integers(0, 1000), fixed=st.booleans())
def test_tour_is_a_permutation_and_keeps_the_fixed_ends(n: int, seed: int, fixed: bool) -> None:
    dist = euclidean_matrix(np.random.default_rng(seed).uniform(0, 80, (n, 2)))
    if fixed and n >= 2:
        tour = solve_closed(dist, seed=seed, fix_a=n - 1, fix_b=0, config=SMALL)
        assert tour[0] == 0 and tour[-1] == n - 1
    else:
        tour = solve_closed(dist, seed=seed, config=SMALL)
        assert n == 0 or tour[0] == 0
    assert sorted(tour.tolist()) == list(range(n))


def test_deterministic_per_seed() -> None:
    dist = euclidean_matrix(np.random.default_rng(1).uniform(0, 100, (150, 2)))
    a = solve_closed(dist, seed=3, config=SMALL)
    b = solve_closed(dist, seed=3, config=SMALL)
    assert np.array_equal(a, b)


def test_open_path_beats_or_matches_local_search_alone_and_reports_progress() -> None:
    pts = np.random.default_rng(2).uniform(0, 100, (80, 2))
    dist = euclidean_matrix(pts)
    seen: list[float] = []
    tour = solve_closed(dist, seed=0, fix_a=79, fix_b=0,
                        progress=lambda f, best_length_m: seen.append(best_length_m))
    nn = nearest_neighbour_tour(dist, 0, 79, 0)
    optimise(dist, neighbour_lists(dist, 10), nn, 79, 0)
    assert tour_length(dist, tour) <= tour_length(dist, nn) + 1e-9
    assert seen and all(b <= a + 1e-9 for a, b in zip(seen, seen[1:], strict=False))


def test_dpx_child_keeps_the_common_edges_and_is_a_permutation() -> None:
    dist = euclidean_matrix(np.random.default_rng(5).uniform(0, 100, (60, 2)))
    nbr = neighbour_lists(dist, 8)
    a = np.random.default_rng(1).permutation(60).astype(np.int64)
    b = np.random.default_rng(2).permutation(60).astype(np.int64)
    optimise(dist, nbr, a, -1, -1)
    optimise(dist, nbr, b, -1, -1)
    child = dpx(dist, nbr, a, b, 0)
    assert sorted(child.tolist()) == list(range(60))

    def edges(t: np.ndarray) -> set[frozenset[int]]:
        return {frozenset((int(t[i]), int(t[(i + 1) % len(t)]))) for i in range(len(t))}

    assert edges(a) & edges(b) <= edges(child)


def test_pure_python_fallback_gives_the_same_tour() -> None:
    """Without numba (NUMBA_DISABLE_JIT=1 runs the kernels as Python) a seed gives the same tour."""
    import os
    import subprocess
    import sys

    code = ("import numpy as np\n"
            "from mission.ordering.memetic import solve_memetic, MemeticConfig\n"
            "from mission.ordering.tour import euclidean_matrix\n"
            "d = euclidean_matrix(np.random.default_rng(0).uniform(0, 100, (25, 2)))\n"
            "c = MemeticConfig(population=2, generations=1, init_kicks_per_node=1,\n"
            "                  child_kicks_per_node=1, best_kicks_per_node=1)\n"
            "print(solve_memetic(d, seed=1, fix_a=24, fix_b=0, config=c).tolist())\n")
    outs = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=120, check=True)
        outs.append(res.stdout.strip())
    assert outs[0] == outs[1] and outs[0].startswith("[0, ")


@given(n=st.integers(4, 8), seed=st.integers(0, 1000), fixed=st.booleans())
def test_tiny_instances_are_solved_exactly(n: int, seed: int, fixed: bool) -> None:
    import itertools

    dist = euclidean_matrix(np.random.default_rng(seed).uniform(0, 100, (n, 2)))
    if fixed:
        tour = solve_closed(dist, fix_a=n - 1, fix_b=0)
        best = min(tour_length(dist, np.array([0, *p, n - 1]))
                   for p in itertools.permutations(range(1, n - 1)))
    else:
        tour = solve_closed(dist)
        best = min(tour_length(dist, np.array([0, *p]))
                   for p in itertools.permutations(range(1, n)))
    assert tour_length(dist, tour) == pytest.approx(best)
