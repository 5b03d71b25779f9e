"""Benchmark of the POI ordering solvers on TSPLIB instances and random instances.

Usage::

    python bench/order.py              # full table: TSPLIB in bench/data + random 200, 1000
    python bench/order.py --quick      # eil51, berlin52, kroa100 and random 200 only
    python bench/order.py --only pcb442 --seeds 3 --json

Closed tours with TSPLIB's EUC_2D rounding (each edge rounded to the nearest integer). For each
instance: the optimum (published; for random instances the best tour either solver found over
all seeds, marked "*"), then for the paper's GA (Algorithm 1, population 100, G_max 500) and the
default memetic solver the gap to the optimum in % (mean over seeds) and the wall time in s
(mean over seeds, after one warm-up run that compiles the kernels) and the process CPU time,
which a busy machine inflates less than the wall time.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from mission.ordering import MemeticConfig, PaperGaConfig, solve_closed, solve_paper_ga
from mission.ordering.tsplib import TsplibInstance, euc2d_matrix

DATA = Path(__file__).resolve().parent / "data"
TSPLIB = ("eil51", "berlin52", "st70", "eil76", "pr76", "kroa100", "ch130", "ch150", "tsp225",
          "pcb442", "pr2392")
QUICK = ("eil51", "berlin52", "kroa100")
RANDOM = (200, 1000)


def _closed_length(dist: np.ndarray, tour: np.ndarray) -> float:
    return float(dist[tour, np.roll(tour, -1)].sum())


def _run(dist: np.ndarray, solver: str, seed: int,
         ga: PaperGaConfig) -> tuple[float, float, float]:
    t0 = time.perf_counter()
    c0 = time.process_time()
    if solver == "memetic":
        tour = solve_closed(dist, seed=seed, config=MemeticConfig())
    else:
        tour = solve_paper_ga(dist, 0, 0, seed=seed, config=ga)[:-1]
    dt = time.perf_counter() - t0
    cpu = time.process_time() - c0
    n = dist.shape[0]
    if sorted(tour.tolist()) != list(range(n)):
        raise RuntimeError(f"{solver} returned an invalid tour")
    return _closed_length(dist, tour), dt, cpu


def _instances(args: argparse.Namespace) -> list[tuple[str, np.ndarray, float | None]]:
    optima = json.loads((DATA / "optima.json").read_text())
    names = args.only or (QUICK if args.quick else TSPLIB)
    out: list[tuple[str, np.ndarray, float | None]] = []
    for name in names:
        if name.startswith("random"):
            continue
        inst = TsplibInstance.from_file(DATA / f"{name}.tsp")
        out.append((name, inst.distance_matrix(), float(optima[name])))
    sizes = (200,) if args.quick else RANDOM
    if args.only:
        sizes = tuple(int(x[len("random"):]) for x in args.only if x.startswith("random"))
    for n in sizes:
        xy = np.random.default_rng(n).uniform(0.0, 10_000.0, (n, 2))
        out.append((f"random{n}", euc2d_matrix(xy), None))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="a small subset (about a minute)")
    ap.add_argument("--only", nargs="+", metavar="NAME",
                    help="instances, e.g. eil51 pcb442 random1000")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per solver (default 1)")
    ap.add_argument("--ga-population", type=int, default=100)
    ap.add_argument("--ga-generations", type=int, default=500)
    ap.add_argument("--ga-selection", choices=("truncation", "roulette"), default="truncation")
    ap.add_argument("--ga-mutation-rate", type=float, default=0.0)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON")
    args = ap.parse_args(argv)
    ga = PaperGaConfig(population=args.ga_population, generations=args.ga_generations,
                       selection=args.ga_selection, mutation_rate=args.ga_mutation_rate)
    warm = euc2d_matrix(np.random.default_rng(0).uniform(0, 100, (30, 2)))
    _run(warm, "memetic", 0, ga)  # compile (or load) the numba kernels outside the timing

    rows = []
    head = (f"{'instance':<11}{'n':>6}{'optimum':>10}  {'paper-ga gap %':>14}{'time s':>8}"
            f"{'cpu s':>7}  {'memetic gap %':>14}{'time s':>8}{'cpu s':>7}")
    if not args.json:
        print(head)
        print("-" * len(head))
    for name, dist, opt in _instances(args):
        res: dict[str, list[tuple[float, float, float]]] = {"paper-ga": [], "memetic": []}
        for solver in res:
            for seed in range(args.seeds):
                res[solver].append(_run(dist, solver, seed, ga))
        ref = opt if opt is not None else min(x[0] for r in res.values() for x in r)
        row = {"instance": name, "n": int(dist.shape[0]), "optimum": ref,
               "optimum_known": opt is not None}
        for solver, r in res.items():
            row[f"{solver}_gap_pct"] = float(np.mean([100.0 * (x[0] - ref) / ref for x in r]))
            row[f"{solver}_worst_gap_pct"] = float(max(100.0 * (x[0] - ref) / ref for x in r))
            row[f"{solver}_time_s"] = float(np.mean([x[1] for x in r]))
            row[f"{solver}_cpu_s"] = float(np.mean([x[2] for x in r]))
        rows.append(row)
        if not args.json:
            mark = "" if opt is not None else "*"
            print(f"{name:<11}{row['n']:>6}{ref:>9.0f}{mark:1}  "
                  f"{row['paper-ga_gap_pct']:>14.2f}{row['paper-ga_time_s']:>8.2f}"
                  f"{row['paper-ga_cpu_s']:>7.2f}  "
                  f"{row['memetic_gap_pct']:>14.2f}{row['memetic_time_s']:>8.2f}"
                  f"{row['memetic_cpu_s']:>7.2f}", flush=True)
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print("* random instance: the reference is the best tour of both solvers over all seeds")
        print(f"gap and time: mean over {args.seeds} seed(s); paper-ga: population "
              f"{ga.population}, G_max {ga.generations}, {ga.selection} selection, mutation "
              f"rate {ga.mutation_rate:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
