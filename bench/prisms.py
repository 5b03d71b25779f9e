"""Benchmark of the exact 3-D clearance (``mission.core.prisms``) against the 2-D one it extends.

On the bundled substation's verified smooth path (planned once, densified to 5 cm as
verification does) it times, in the same run, median of ``--repeat``:

- ``clearance`` (2-D footprints, the reference) on the path's (N, 2) samples;
- ``prism_clearance`` on the same path at ``altitude_m`` (N, 3), obstacles unbounded (the 2-D
  case: must give the same numbers) and with heights on every obstacle (``--heights``: the
  substation's footprints as 2-15 m prisms from a fixed seed; the bundled file's own heights
  belong to the planner's issue);
- ``verify_path`` as the planner calls it: the 2-D scenario with the (N, 2) path (the reference)
  and the heights scenario with the (N, 3) path;

and prints each CPU time (``time.process_time``: fairer than wall time on the shared machine) with
its ratio to the reference of its group.

Usage::

    .venv/bin/python bench/prisms.py
    .venv/bin/python bench/prisms.py --repeat 7 --scenario missions/large.json
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _median_s(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    from mission.core.geometry import clearance
    from mission.core.prisms import prism_clearance
    from mission.pipeline.run import plan
    from mission.scenario.model import Scenario
    from mission.smooth.verify import densify, verify_path

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "missions" / "substation.json"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)

    flat = Scenario.from_file(args.scenario)
    t0 = time.perf_counter()
    result = plan(flat)
    plan_s = time.perf_counter() - t0
    _, xy = result.smooth.sample(0.05)
    rng = np.random.default_rng(16)
    tall = dataclasses.replace(flat, obstacles=tuple(
        dataclasses.replace(o, height_m=round(float(rng.uniform(2.0, 15.0)), 2))
        for o in flat.obstacles))
    pts2 = densify(xy, 0.05)
    pts3 = np.column_stack([pts2, np.full(len(pts2), flat.altitude_m)])
    path3 = np.column_stack([xy, np.full(len(xy), flat.altitude_m)])

    same = prism_clearance(flat.obstacles, pts3).distance_m
    assert np.array_equal(same, clearance(flat.obstacles, pts2).distance_m)

    rows = [
        ("clearance", "2-D footprints (N, 2)", lambda: clearance(flat.obstacles, pts2)),
        ("clearance", "prisms, unbounded (N, 3)", lambda: prism_clearance(flat.obstacles, pts3)),
        ("clearance", "prisms, 2-15 m (N, 3)", lambda: prism_clearance(tall.obstacles, pts3)),
        ("verify_path", "2-D scenario, (N, 2) path", lambda: verify_path(flat, xy)),
        ("verify_path", "heights, (N, 3) path", lambda: verify_path(tall, path3)),
    ]
    print(f"{Path(args.scenario).name}: {len(flat.obstacles)} obstacles, {len(pts2):,} samples "
          f"at 5 cm ({result.verification.path_length_m:.0f} m path; planned in {plan_s:.1f} s); "
          f"median of {args.repeat}")
    print(f"{'function':<12} {'case':<28} {'CPU [ms]':>10} {'ratio':>7}")
    ref: dict[str, float] = {}
    for group, case, fn in rows:
        fn()  # warm
        t = _median_s(fn, args.repeat)
        ref.setdefault(group, t)
        print(f"{group:<12} {case:<28} {1e3 * t:>10.1f} {t / ref[group]:>7.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
