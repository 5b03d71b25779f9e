"""``mission order SCENARIO``: the POI visiting order, its length, cost (eq. 2) and run time.

Prints the order (POI ids), the tour length in metres, the paper's cost and the time taken;
``--json`` prints one object instead (``order``, ``tour_length_m``, ``cost``, ``time_s``,
``solver``, ``metric``, ``seed``, ...). On a terminal a live line on stderr shows progress.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from typing import Any

from mission.cli.terminal import LiveLine
from mission.ordering import METRICS, SOLVERS, order_pois
from mission.scenario.model import Scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "order", help="order the POIs (the route's front end)",
        description="Find the order in which to visit SCENARIO's POIs: from start, every POI "
                    "once, to end (or back to start). Prints the order, the tour length (m), "
                    "the cost C = sum d (E_f + T_f) and the time taken.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file")
    p.add_argument("--solver", choices=SOLVERS, default=None,
                   help="memetic (default; GA + 2-opt/Or-opt local search) or paper-ga "
                        "(the paper's Algorithm 1); default: planner.solver")
    p.add_argument("--metric", choices=METRICS, default=None,
                   help="distances: euclidean (straight lines) or geodesic (around obstacles); "
                        "default: planner.metric, 'auto' = geodesic when there are obstacles")
    p.add_argument("--seed", type=_seed, default=None, metavar="N",
                   help="random seed (default: planner.seed)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _seed(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 0")
    return v


class _OrderProgress:
    """``ordering 42 %  best 392.9 m`` on the live line."""

    def __init__(self, line: LiveLine):
        self.line = line

    def __call__(self, fraction: float, best_length_m: float | None = None, **_: Any) -> None:
        text = f"ordering {100 * fraction:3.0f} %"
        if best_length_m is not None:
            text += f"  best {best_length_m:.1f} m"
        self.line.show(text)


def run(args: argparse.Namespace) -> int:
    scenario = Scenario.from_file(args.scenario)
    if args.seed is not None:
        scenario = dataclasses.replace(
            scenario, planner=dataclasses.replace(scenario.planner, seed=args.seed))
    live = LiveLine(sys.stderr)
    try:
        result = order_pois(scenario, solver=args.solver, metric=args.metric,
                            progress=_OrderProgress(live))
    finally:
        live.clear()
    pc = scenario.planner
    if args.json:
        out = {"scenario": scenario.name, "n_pois": len(scenario.pois),
               "closed": scenario.closed, "order": list(result.order_ids),
               "tour_length_m": result.tour_length_m, "cost": result.cost,
               "time_s": round(result.time_s, 4), "solver": result.solver,
               "metric": result.metric, "seed": pc.seed,
               "energy_factor": pc.energy_factor, "time_factor": pc.time_factor}
        print(json.dumps(out))
        return 0
    back = "back to start" if scenario.closed else "to end"
    print(f"{scenario.name}: {len(scenario.pois)} POIs, start -> POIs -> {back}; "
          f"solver {result.solver}, {result.metric} distances, seed {pc.seed}")
    print("order: " + " ".join(result.order_ids))
    print(f"tour length: {result.tour_length_m:.1f} m")
    print(f"cost: {result.cost:.1f} (E_f {pc.energy_factor:g}, T_f {pc.time_factor:g})")
    print(f"time: {result.time_s:.3f} s")
    return 0
