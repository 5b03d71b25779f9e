"""The default ordering solver: a memetic algorithm (a GA whose every child gets local search).

Population of ``population`` locally optimal tours: each starts as a nearest-neighbour tour from
a random node and is improved by 2-opt + Or-opt and an iterated local search (ILS, double-bridge
kicks; ``local_search``). Each generation recombines two random parents with the
distance-preserving crossover (``crossover.dpx``), improves the child the same way, and lets it
replace the worst member when it is shorter and not a copy of a member's length. The best tour
so far is also refined by ILS in between, so the search never stalls on a converged population.
Up to ``EXACT_MAX_NODES`` nodes the optimum is found by enumeration instead.

``solve_closed`` is the ordering's entry point and picks by size: enumeration up to
``EXACT_MAX_NODES`` = 8 nodes, iterated 3-opt in plain numpy (``mission.ordering.threeopt``: no
numba, ~0.03 s for 22 nodes) up to ``THREEOPT_MAX_NODES``, the memetic solver
(:func:`solve_memetic`, numba kernels) above.

The work is a fixed number of kicks per node (``MemeticConfig``), not a time budget, so the
result is a pure function of the distances and the seed. ``time_limit_s`` is a safety stop
(when it triggers, the result still is a valid tour but depends on the machine's speed).
"""

from __future__ import annotations

import itertools
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mission.core.errors import PlanningError
from mission.ordering._jit import python_twins, rand_below, rng_state, use_compiled, warn_if_slow
from mission.ordering.crossover import dpx, nearest_neighbour_tour
from mission.ordering.local_search import iterated_local_search, neighbour_lists, optimise
from mission.ordering.threeopt import THREEOPT_MAX_NODES, solve_threeopt
from mission.ordering.tour import ProgressLog, check_matrix, tour_length

log = logging.getLogger(__name__)

EXACT_MAX_NODES = 8
"""Up to this many nodes the optimal tour is found by enumeration ((n - 1)! <= 5040 tours)."""

Progress = Callable[..., None]
"""Called as ``progress(fraction_done, best_length_m=...)`` between generations."""


@dataclass(frozen=True)
class MemeticConfig:
    """Knobs of the memetic solver (defaults are the measured ones of docs/ordering.md)."""

    population: int = 6
    generations: int = 12
    init_kicks_per_node: float = 8.0
    child_kicks_per_node: float = 8.0
    best_kicks_per_node: float = 8.0
    neighbours: int = 10
    kick_segment_max: int = 30
    max_total_kicks: int = 150_000
    time_limit_s: float | None = None


def solve_closed(dist: np.ndarray, *, seed: int = 0, fix_a: int = -1, fix_b: int = -1,
                 config: MemeticConfig | None = None,
                 progress: Progress | None = None) -> np.ndarray:
    """A short closed tour over all nodes of ``dist``: the ordering's solver for any size.

    Up to ``EXACT_MAX_NODES`` nodes the optimum (enumeration), up to ``THREEOPT_MAX_NODES``
    ``mission.ordering.threeopt.solve_threeopt`` (plain numpy; ``config`` is not used), above
    that :func:`solve_memetic`. Parameters and result are :func:`solve_memetic`'s.
    """
    n = int(dist.shape[0])
    if n <= EXACT_MAX_NODES or n > THREEOPT_MAX_NODES:
        return solve_memetic(dist, seed=seed, fix_a=fix_a, fix_b=fix_b, config=config,
                             progress=progress)
    dist = check_matrix(dist)
    tour = _normalise(solve_threeopt(dist, seed=seed, fix_a=fix_a, fix_b=fix_b), fix_a, fix_b)
    if progress is not None:
        progress(1.0, best_length_m=tour_length(dist, tour))
    return tour


def solve_memetic(dist: np.ndarray, *, seed: int = 0, fix_a: int = -1, fix_b: int = -1,
                  config: MemeticConfig | None = None,
                  progress: Progress | None = None) -> np.ndarray:
    """A short closed tour over all nodes of ``dist`` by the memetic algorithm (enumeration up
    to ``EXACT_MAX_NODES`` nodes), at any size (``solve_closed`` uses it above
    ``THREEOPT_MAX_NODES``; benches and tests call it below).

    Parameters
    ----------
    dist : (n, n) float64 symmetric non-negative distances (any unit; metres in a scenario).
    seed : random seed; the tour is a pure function of ``dist``, ``seed`` and ``config``
        (unless ``config.time_limit_s`` cuts the run short).
    fix_a, fix_b : an edge every returned tour contains (the open path's end -> start), or -1.
    config : the budget; ``MemeticConfig()`` by default.
    progress : optional callback, called as ``progress(fraction_done, best_length_m=...)``.

    Returns
    -------
    (n,) int64 node indices, a permutation; with a fixed edge it starts at ``fix_b`` and ends at
    ``fix_a``, else it starts at node 0.
    """
    cfg = config or MemeticConfig()
    n = int(dist.shape[0])
    if n <= 3:
        tour = np.arange(n, dtype=np.int64)
        return _normalise(tour, fix_a, fix_b)
    dist = check_matrix(dist)
    if n <= EXACT_MAX_NODES:
        return _exact(dist, fix_a, fix_b)
    warn_if_slow()
    t0 = time.perf_counter()
    nbr = neighbour_lists(dist, cfg.neighbours)
    rng = rng_state(seed)
    kernels = (rand_below, nearest_neighbour_tour, optimise, iterated_local_search, dpx)
    probe = np.arange(n, dtype=np.int64)
    if use_compiled(n, [(rand_below, (rng, n)), (nearest_neighbour_tour, (dist, 0, fix_a, fix_b)),
                        (optimise, (dist, nbr, probe, fix_a, fix_b)),
                        (iterated_local_search, (dist, nbr, probe, fix_a, fix_b, 1, 1, rng)),
                        (dpx, (dist, nbr, probe, probe, 0))], _compile_ahead):
        rand, nn_tour, opt, ils, cross = kernels
    else:  # the same kernels as plain Python, on lists (mission.ordering._jit)
        rand, nn_tour, opt, ils, cross = python_twins(*kernels)
        dist, nbr, rng = dist.tolist(), nbr.tolist(), [int(rng[0])]
    seg = int(cfg.kick_segment_max)
    pop_size = max(1, int(cfg.population))
    planned = n * (pop_size * cfg.init_kicks_per_node
                   + cfg.generations * (cfg.child_kicks_per_node + cfg.best_kicks_per_node))
    scale = min(1.0, cfg.max_total_kicks / planned) if planned > 0 else 1.0
    k_init = max(1, int(cfg.init_kicks_per_node * n * scale))
    k_child = max(1, int(cfg.child_kicks_per_node * n * scale))
    k_best = max(1, int(cfg.best_kicks_per_node * n * scale))
    total = pop_size + 2 * int(cfg.generations)
    done = 0
    ticker = ProgressLog(log, f"memetic ({n} nodes)", progress)

    def out_of_time() -> bool:
        return cfg.time_limit_s is not None and time.perf_counter() - t0 > cfg.time_limit_s

    pop: list[np.ndarray] = []
    lengths: list[float] = []
    for _ in range(pop_size):
        tour = nn_tour(dist, rand(rng, n), fix_a, fix_b)
        opt(dist, nbr, tour, fix_a, fix_b)
        length = ils(dist, nbr, tour, fix_a, fix_b, k_init, seg, rng)
        pop.append(tour)
        lengths.append(length)
        done += 1
        ticker(done / total, min(lengths))
        if out_of_time():
            break
    for gen in range(int(cfg.generations)):
        if out_of_time() or len(pop) < 2:
            break
        i = rand(rng, len(pop))
        j = rand(rng, len(pop) - 1)
        j = j + 1 if j >= i else j
        child = cross(dist, nbr, pop[i], pop[j], rand(rng, n))
        opt(dist, nbr, child, fix_a, fix_b)
        c_len = ils(dist, nbr, child, fix_a, fix_b, k_child, seg, rng)
        worst = int(np.argmax(lengths))
        if c_len < lengths[worst] and all(abs(c_len - x) > 1e-9 for x in lengths):
            pop[worst], lengths[worst] = child, c_len
        b = int(np.argmin(lengths))
        lengths[b] = ils(dist, nbr, pop[b], fix_a, fix_b, k_best, seg, rng)
        done += 2
        ticker(done / total, min(lengths))
        log.debug("memetic gen %d: best %.6g worst %.6g", gen, min(lengths), max(lengths))
    best = pop[int(np.argmin(lengths))]
    log.debug("memetic: n=%d best %.6g in %.3f s", n, min(lengths), time.perf_counter() - t0)
    return _normalise(best, fix_a, fix_b)


def _compile_ahead() -> None:
    # imported here: ``python -m mission.ordering.warmup`` must not find itself imported already
    from mission.ordering.warmup import start_warmup

    start_warmup()


def _exact(dist: np.ndarray, fix_a: int, fix_b: int) -> np.ndarray:
    """The optimal tour by enumeration (n <= EXACT_MAX_NODES; first minimum in lexicographic
    order, so deterministic)."""
    n = dist.shape[0]
    if fix_a >= 0:
        rest = [v for v in range(n) if v not in (fix_a, fix_b)]
        perms = np.array(list(itertools.permutations(rest)), dtype=np.int64).reshape(-1, n - 2)
        col = np.ones((len(perms), 1), dtype=np.int64)
        routes = np.hstack([col * fix_b, perms, col * fix_a])
    else:
        perms = np.array(list(itertools.permutations(range(1, n))), dtype=np.int64)
        routes = np.hstack([np.zeros((len(perms), 1), dtype=np.int64), perms])
    lengths = dist[routes, np.roll(routes, -1, axis=1)].sum(axis=1)
    return _normalise(routes[int(np.argmin(lengths))], fix_a, fix_b)


def _normalise(tour: np.ndarray, fix_a: int, fix_b: int) -> np.ndarray:
    """Rotate (and mirror) so that the tour starts at fix_b and ends at fix_a, or starts at 0."""
    tour = np.asarray(tour, dtype=np.int64)
    n = len(tour)
    if n == 0:
        return tour
    if fix_a < 0:
        k = int(np.flatnonzero(tour == 0)[0])
        return np.roll(tour, -k)
    k = int(np.flatnonzero(tour == fix_b)[0])
    t = np.roll(tour, -k)
    if n > 1 and t[-1] != fix_a:
        t = np.concatenate([t[:1], t[1:][::-1]])
    if n > 1 and t[-1] != fix_a:
        raise PlanningError(f"memetic: the fixed edge ({fix_a}, {fix_b}) was lost (a bug)")
    return t
