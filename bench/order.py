"""Benchmark of the POI ordering solvers on TSPLIB instances and random instances.

Usage::

    python bench/order.py              # full table: TSPLIB in bench/data + random 200, 1000
    python bench/order.py --quick      # eil51, berlin52, kroa100 and random 200 only
    python bench/order.py --only pcb442 --seeds 3 --json
    python bench/order.py --small      # small instances: the numpy 3-opt solver vs the memetic
    python bench/order.py --small --seeds 100 --no-twins --sizes 22 30 40   # a wider sweep

Closed tours with TSPLIB's EUC_2D rounding (each edge rounded to the nearest integer). For each
instance: the optimum (published; for random instances the best tour either solver found over
all seeds, marked "*"), then for the paper's GA (Algorithm 1, population 100, G_max 500) and the
default memetic solver the gap to the optimum in % (mean over seeds) and the wall time in s
(mean over seeds, after one warm-up run that compiles the kernels) and the process CPU time,
which a busy machine inflates less than the wall time.

``--small``: sizes 9..THREEOPT_MAX_NODES (and two above), where ``solve_closed`` runs
``mission.ordering.threeopt`` instead of the memetic solver. Per size, ``--seeds`` instances of
each kind of ``mission.ordering.instances`` (uniform, clustered, grid-geodesic; open paths and
closed tours alternately), each solved interleaved by the 3-opt solver, the compiled memetic
kernels (loaded before the table) and, on the first instance of a size, their Python twins (what
a cold numba cache runs): median CPU per solve, and how often the 3-opt tour is longer or shorter
than the memetic's (rtol 1e-12). The first lines measure, in fresh processes of the same run, what
running compiled costs before the first tour: Python + numpy, and numba's import with the
kernels loaded from the cache.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from mission.ordering import MemeticConfig, PaperGaConfig, memetic, solve_closed, solve_paper_ga
from mission.ordering.instances import KINDS
from mission.ordering.threeopt import THREEOPT_MAX_NODES, solve_threeopt
from mission.ordering.tour import tour_length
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


SMALL_SIZES = (9, 12, 16, 20, 22, 26, 30)


def _child_cpu_s(code: str) -> float:
    """CPU seconds (user + system) of a fresh ``python -c code`` with this checkout first."""
    import os
    import resource
    import subprocess

    root = str(Path(__file__).resolve().parent.parent)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([root, os.environ.get("PYTHONPATH", "")]))
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                         text=True, timeout=600).stdout.strip()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out == "uncached":
        return float("nan")
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


_LOAD_KERNELS = ("import numpy\n"
                 "from mission.ordering._jit import load_cached\n"
                 "from mission.ordering.kernelhost import _probe_calls\n"
                 "print('ok' if all(load_cached(k, *a) for k, a in _probe_calls()) "
                 "else 'uncached')\n")


def _memetic(dist: np.ndarray, seed: int, ends: dict[str, int], compiled: bool) -> np.ndarray:
    """``solve_memetic`` with the compiled kernels or (``compiled=False``) their Python twins."""
    saved = memetic.use_compiled
    if not compiled:
        memetic.use_compiled = lambda n, calls, ahead=None: False
    try:
        return memetic.solve_memetic(dist, seed=seed, **ends)
    finally:
        memetic.use_compiled = saved


def _cpu(fn, *args, **kwargs) -> tuple[np.ndarray, float]:
    c0 = time.process_time()
    out = fn(*args, **kwargs)
    return out, time.process_time() - c0


def small_table(sizes: tuple[int, ...], seeds: int, twins: bool, as_json: bool) -> int:
    """The ``--small`` table (see the module docstring)."""
    starts = [_child_cpu_s("import numpy") for _ in range(3)]
    loads = [_child_cpu_s(_LOAD_KERNELS) for _ in range(3)]
    start_s, load_s = float(np.median(starts)), float(np.median(loads))
    _memetic(KINDS["uniform"](30, 0), 0, {}, True)   # load (or compile) the kernels here first
    rows = []
    if not as_json:
        print(f"fresh process, median of 3: python + numpy {start_s:.3f} s CPU; + numba import "
              f"and the cached kernels {load_s:.3f} s (numba's share {load_s - start_s:.3f} s)")
        print(f"solve_closed runs the 3-opt solver for 9..{THREEOPT_MAX_NODES} nodes "
              "(* : above, the memetic)")
        head = (f"{'n':>4} {'inst':>5}  {'3-opt ms':>9} {'memetic ms':>11} {'twins ms':>9}  "
                f"{'memetic/3opt':>12} {'twins/3opt':>10} {'numba/3opt':>10}  "
                f"{'longer':>6} {'shorter':>7} {'mean len ratio':>14}")
        print(head)
        print("-" * len(head))
    for n in sizes:
        mine, comp, py, ratio = [], [], [], []
        longer = shorter = 0
        for s in range(seeds):
            for k, make in enumerate(KINDS.values()):
                seed = 1000 * n + 10 * s + k
                dist = make(n, seed)
                ends = {"fix_a": n - 1, "fix_b": 0} if (s + k) % 2 == 0 else {}
                t_mine, c_mine = _cpu(solve_threeopt, dist, seed=seed, **ends)
                t_comp, c_comp = _cpu(_memetic, dist, seed, ends, True)
                if twins and not py:
                    t_py, c_py = _cpu(_memetic, dist, seed, ends, False)
                    if t_py.tolist() != t_comp.tolist():
                        raise RuntimeError(f"n={n}: the twins and the kernels disagree")
                    py.append(c_py)
                mine.append(c_mine)
                comp.append(c_comp)
                a, b = tour_length(dist, t_mine), tour_length(dist, t_comp)
                longer += a > b * (1 + 1e-12)
                shorter += a < b * (1 - 1e-12)
                ratio.append(a / b)
        row = {"n": n, "instances": len(mine), "threeopt_cpu_s": float(np.median(mine)),
               "memetic_cpu_s": float(np.median(comp)),
               "twins_cpu_s": float(np.median(py)) if py else None,
               "longer": int(longer), "shorter": int(shorter),
               "mean_length_ratio": float(np.mean(ratio)),
               "python_numpy_start_cpu_s": start_s, "numba_load_cpu_s": load_s}
        rows.append(row)
        if not as_json:
            m = row["threeopt_cpu_s"]
            tw = f"{1e3 * row['twins_cpu_s']:9.1f}" if py else f"{'-':>9}"
            twr = f"{row['twins_cpu_s'] / m:10.1f}" if py else f"{'-':>10}"
            mark = "*" if n > THREEOPT_MAX_NODES else " "
            print(f"{n:>3}{mark} {len(mine):>5}  {1e3 * m:9.1f} {1e3 * row['memetic_cpu_s']:11.1f}"
                  f" {tw}  {row['memetic_cpu_s'] / m:12.2f} {twr} "
                  f"{(load_s - start_s) / m:10.1f}  {longer:>6} {shorter:>7} "
                  f"{row['mean_length_ratio']:14.6f}", flush=True)
    if as_json:
        print(json.dumps(rows, indent=1))
    else:
        print("CPU: median per solve, this process (memetic: kernels already loaded); numba/3opt: "
              "numba's import and cache load over one 3-opt solve; longer/shorter: 3-opt tours "
              "vs the memetic's (rtol 1e-12); length ratio 3-opt/memetic")
    return 0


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
    ap.add_argument("--small", action="store_true",
                    help="small instances: the numpy 3-opt solver against the memetic")
    ap.add_argument("--sizes", type=int, nargs="+", metavar="N",
                    help=f"--small: sizes (default {' '.join(map(str, SMALL_SIZES))} and "
                         "two above the threshold)")
    ap.add_argument("--no-twins", action="store_true",
                    help="--small: skip the memetic's Python twins (the slow column)")
    args = ap.parse_args(argv)
    if args.small:
        sizes = tuple(args.sizes or (*SMALL_SIZES, THREEOPT_MAX_NODES + 5,
                                     THREEOPT_MAX_NODES + 10))
        return small_table(sizes, args.seeds, not args.no_twins, args.json)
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
