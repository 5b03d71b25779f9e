"""The paper's GA (Algorithm 1): RepairPath as written, fixed ends, determinism, options."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.ordering import OrderingError, PaperGaConfig, repair_path, solve_paper_ga
from mission.ordering.tour import euclidean_matrix, path_length


def _literal_repair(path: list[int], n: int) -> list[int]:
    """Algorithm 1's RepairPath transcribed line by line (genes 0..n-1)."""
    rpath = list(path)
    for i in range(len(path)):
        if rpath.count(rpath[i]) > 1:
            unused = [g for g in range(n) if g not in rpath]
            rpath[i] = unused[0]
    return rpath


@given(st.integers(1, 40).flatmap(
    lambda n: st.tuples(st.just(n), st.lists(st.integers(0, n - 1), min_size=n, max_size=n))))
def test_repair_path_is_a_permutation_and_matches_the_literal_algorithm(case) -> None:
    n, genes = case
    out = repair_path(np.array(genes, dtype=np.int64), n)
    assert sorted(out.tolist()) == list(range(n))
    assert out.tolist() == _literal_repair(genes, n)


def test_repair_path_replaces_the_first_copy_with_the_smallest_unused_gene() -> None:
    # one-point crossover child [2, 0 | 0, 1]: gene 3 is missing, 0 is duplicated
    assert repair_path(np.array([2, 0, 0, 1]), 4).tolist() == [2, 3, 0, 1]


@given(n=st.integers(0, 25), seed=st.integers(0, 1000), closed=st.booleans(),
       selection=st.sampled_from(["truncation", "roulette"]),
       mutation=st.sampled_from([0.0, 0.3]))
def test_route_is_a_permutation_with_fixed_ends(n: int, seed: int, closed: bool,
                                                selection: str, mutation: float) -> None:
    m = n + 1 if closed else n + 2
    dist = euclidean_matrix(np.random.default_rng(seed).uniform(0, 50, (m, 2)))
    end = 0 if closed else m - 1
    cfg = PaperGaConfig(population=10, generations=5, selection=selection,
                        mutation_rate=mutation)
    route = solve_paper_ga(dist, 0, end, seed=seed, config=cfg)
    assert route[0] == 0 and route[-1] == end
    assert sorted(route[1:-1].tolist()) == list(range(1, n + 1))


def test_deterministic_per_seed_and_never_worse_than_generation_zero() -> None:
    dist = euclidean_matrix(np.random.default_rng(0).uniform(0, 100, (32, 2)))
    cfg = PaperGaConfig(population=20, generations=40)
    a = solve_paper_ga(dist, 0, 31, seed=4, config=cfg)
    b = solve_paper_ga(dist, 0, 31, seed=4, config=cfg)
    assert np.array_equal(a, b)
    # the best of the initial random population is kept (elitism of Algorithm 1)
    rng = np.random.default_rng(4)
    first = [np.concatenate([[0], 1 + rng.permutation(30), [31]]) for _ in range(20)]
    assert path_length(dist, a) <= min(path_length(dist, p) for p in first) + 1e-9


def test_progress_is_reported() -> None:
    dist = euclidean_matrix(np.random.default_rng(0).uniform(0, 100, (12, 2)))
    seen: list[tuple[float, float]] = []
    solve_paper_ga(dist, 0, 11, config=PaperGaConfig(population=6, generations=10),
                   progress=lambda f, best_length_m: seen.append((f, best_length_m)))
    assert seen and seen[-1][0] == 1.0
    assert all(b2 <= b1 for (_, b1), (_, b2) in zip(seen, seen[1:], strict=False))


@pytest.mark.parametrize("kw, field", [({"population": 1}, "ga_population"),
                                       ({"generations": 0}, "ga_generations"),
                                       ({"selection": "tournament"}, "ga_selection"),
                                       ({"mutation_rate": 1.5}, "ga_mutation_rate")])
def test_bad_options_name_the_field(kw: dict, field: str) -> None:
    with pytest.raises(OrderingError, match=field):
        PaperGaConfig(**kw)
