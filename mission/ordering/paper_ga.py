"""The paper's genetic algorithm for the POI order (Algorithm 1), kept faithful for comparison.

Section III-A, Algorithm 1: a population of ``population`` random permutations of the POIs (start
and end fixed outside the chromosome); for ``generations`` generations every individual's cost
(eq. 2) is evaluated, the best route so far kept, and ``PopulationEvoFunc`` builds the next
population: the top 50 % by cost survive, then pairs (i, j), i != j, drawn at random from the
survivors give two children by one-point crossover, each repaired by ``RepairPath``, until the
population is full again. Algorithm 1 has no mutation and selects uniformly among the top half.

Documented options (``PlannerConfig``):

- ``ga_selection = "roulette"``: parents are drawn from the whole population with the roulette
  wheel of eq. 3, P_i = sum_{j<=i} (1/C_j) / sum_j (1/C_j); the top half still survives.
- ``ga_mutation_rate = r > 0``: each child is mutated with probability r, by a swap of two genes
  or an inversion of a random stretch (equally likely).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mission.ordering._jit import jit
from mission.ordering.tour import OrderingError, ProgressLog, check_matrix

log = logging.getLogger(__name__)

SELECTIONS = ("truncation", "roulette")


@dataclass(frozen=True)
class PaperGaConfig:
    """Algorithm 1's inputs size(P) and G_max, and the two documented options."""

    population: int = 100
    generations: int = 500
    selection: str = "truncation"
    mutation_rate: float = 0.0

    def __post_init__(self) -> None:
        if self.population < 2:
            raise OrderingError(f"planner.ga_population = {self.population}: must be >= 2")
        if self.generations < 1:
            raise OrderingError(f"planner.ga_generations = {self.generations}: must be >= 1")
        if self.selection not in SELECTIONS:
            raise OrderingError(f"planner.ga_selection = {self.selection!r}: must be one of "
                                f"{', '.join(SELECTIONS)}")
        if not 0.0 <= self.mutation_rate <= 1.0:
            raise OrderingError(f"planner.ga_mutation_rate = {self.mutation_rate}: must be in "
                                "[0, 1]")


@jit
def repair_path(path: np.ndarray, n: int) -> np.ndarray:
    """``RepairPath`` exactly as Algorithm 1 writes it, on genes 0..n-1 (the paper's 2..N+1).

    Scanning i = 1..size(path): if the gene at i occurs more than once in the (partly repaired)
    path, it is replaced by the smallest gene not in the path. So the *first* copy of a
    duplicate is replaced and the later copy kept. Counts make it O(n) instead of O(n^2); the
    result is the same as the literal loop.

    Parameters
    ----------
    path : (n,) int64 genes in 0..n-1, possibly with duplicates.
    n : number of genes (the paper's N - 2).

    Returns
    -------
    (n,) int64 permutation of 0..n-1 (a new array).
    """
    out = path.copy()
    count = np.zeros(n, dtype=np.int64)
    for g in out:
        count[g] += 1
    unused = 0  # smallest gene with count 0; genes never become unused again
    while unused < n and count[unused] > 0:
        unused += 1
    for i in range(out.shape[0]):
        g = out[i]
        if count[g] > 1:
            count[g] -= 1
            out[i] = unused
            count[unused] += 1
            while unused < n and count[unused] > 0:
                unused += 1
    return out


def solve_paper_ga(dist: np.ndarray, start: int, end: int, *, seed: int = 0,
                   config: PaperGaConfig | None = None,
                   progress: Callable[..., None] | None = None) -> np.ndarray:
    """Algorithm 1 on ``dist``: the best route [start, ..., end] over all nodes.

    Parameters
    ----------
    dist : (n, n) float64 distances.
    start, end : fixed first and last node; ``end == start`` for a closed tour (the route then
        returns to ``start``).
    seed : seed of the numpy generator (the result is a pure function of the inputs).
    config : population, G_max and the options.
    progress : optional callback, called as ``progress(fraction_done, best_length_m=...)``.

    Returns
    -------
    (k,) int64 node indices: ``start``, every other node once, then ``end`` (k = n, or n + 1
    for a closed tour, whose last entry repeats ``start``).
    """
    cfg = config or PaperGaConfig()
    dist = check_matrix(dist)
    n = dist.shape[0]
    inner = np.array([v for v in range(n) if v != start and v != end], dtype=np.int64)
    m = len(inner)
    if m <= 1:
        return np.concatenate([[start], inner, [end]]).astype(np.int64)
    rng = np.random.default_rng(seed)
    pop = np.array([rng.permutation(m) for _ in range(cfg.population)], dtype=np.int64)
    t0 = time.perf_counter()

    def costs(p: np.ndarray) -> np.ndarray:
        nodes = inner[p]
        return (dist[start, nodes[:, 0]] + dist[nodes[:, -1], end]
                + np.sum(dist[nodes[:, :-1], nodes[:, 1:]], axis=1))

    best = pop[0].copy()
    best_cost = float(costs(pop[:1])[0])
    step = max(1, cfg.generations // 100)
    ticker = ProgressLog(log, f"paper-ga ({m} genes)", progress)
    for gen in range(cfg.generations):
        c = costs(pop)
        idx = int(np.argmin(c))
        if c[idx] < best_cost:
            best_cost = float(c[idx])
            best = pop[idx].copy()
        pop = _evolve(pop, c, m, rng, cfg)
        if gen % step == 0 or gen == cfg.generations - 1:
            ticker((gen + 1) / cfg.generations, best_cost)
    log.debug("paper-ga: %d genes, %d x %d, best %.6g in %.3f s", m, cfg.population,
              cfg.generations, best_cost, time.perf_counter() - t0)
    return np.concatenate([[start], inner[best], [end]]).astype(np.int64)


def _evolve(pop: np.ndarray, c: np.ndarray, m: int, rng: np.random.Generator,
            cfg: PaperGaConfig) -> np.ndarray:
    """``PopulationEvoFunc``: top 50 % survive; crossover + RepairPath fill the rest."""
    size = pop.shape[0]
    n_sel = max(2, size // 2)
    ranked = np.argsort(c, kind="stable")
    selected = pop[ranked[:n_sel]]
    out = [row for row in selected]
    pool = pop if cfg.selection == "roulette" else selected
    inv = 1.0 / np.maximum(c, 1e-300)
    cum = np.cumsum(inv / inv.sum())  # eq. 3 (used by "roulette")
    while len(out) < size:
        if cfg.selection == "roulette":
            i, j = (int(min(np.searchsorted(cum, rng.random(), side="right"), size - 1))
                    for _ in range(2))
        else:
            i, j = (int(v) for v in rng.integers(0, n_sel, size=2))
        if i == j:
            continue
        cut = int(rng.integers(1, m))  # Prt_c: both parts non-empty
        for a, b in ((i, j), (j, i)):
            child = repair_path(np.concatenate([pool[a, :cut], pool[b, cut:]]), m)
            if cfg.mutation_rate > 0.0 and rng.random() < cfg.mutation_rate:
                _mutate(child, rng)
            out.append(child)
    return np.array(out[:size], dtype=np.int64)


def _mutate(child: np.ndarray, rng: np.random.Generator) -> None:
    """Swap two genes or invert a random stretch (in place)."""
    a, b = sorted(int(v) for v in rng.choice(len(child), size=2, replace=False))
    if rng.random() < 0.5:
        child[a], child[b] = child[b], child[a]
    else:
        child[a:b + 1] = child[a:b + 1][::-1].copy()
