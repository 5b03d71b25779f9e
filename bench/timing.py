"""Benchmark of the timing stage (``mission.timing.jerk_limited.time_flight``) alone.

For the bundled scenarios and random sites (``mission.scenario.sitegen.random_site``, fixed seeds)
it builds the smooth path (a greedy nearest-neighbour order on geodesic legs, then
``mission.smooth.optimize.optimize_path``; not timed), then times the flight and judges the written
``trajectory.csv`` with ``mission.timing.timecheck``. Per scenario and yaw mode it prints:

- flight duration, its lower bound (time-optimal under |v| and |a| only, jerk ignored) and the
  ratio, also for the coverage path alone (no takeoff/landing);
- achieved |v|, |a|, |j|, |yaw rate| from the CSV by finite differences, against the limits;
- the largest deviation of the CSV rows from the geometric path and the least clearance;
- the largest curvature of the coverage path (1/m; a near-cusp shows as 1e2-1e4);
- the timing stage's compute time (wall and CPU: measure on a loaded machine by the CPU) and
  its number of pieces (ruckig segments for the chain, stop-to-stop pieces for TOPP).

Usage::

    .venv/bin/python bench/timing.py                       # bundled + random 10/20/40
    .venv/bin/python bench/timing.py --random 10 30 --no-bundled --yaw travel
    .venv/bin/python bench/timing.py --json out.json

Compute times: wall-clock and CPU (``time.process_time``); on a shared machine read the CPU.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SEED = 2026


def jerk_peaks_per_s(csv: Path) -> float:
    """Local maxima of the jerk norm above 1 m/s^3 per second of flight, from the CSV's
    acceleration columns by finite differences (the issue-15 smoothness measure)."""
    from mission.timing.trajectory import Trajectory

    tr = Trajectory.from_csv(csv)
    j = np.linalg.norm(np.diff(tr.acc_enu_m_s2, axis=0), axis=1) / np.diff(tr.t_s)
    peak = (j[1:-1] > j[:-2]) & (j[1:-1] >= j[2:]) & (j[1:-1] > 1.0)
    return float(np.sum(peak) / tr.duration_s)


def measure(sc: Any, label: str, yaw_modes: list[str], methods: tuple[str, ...] = ("chain",)
            ) -> list[dict[str, Any]]:
    from mission.core.errors import PlanningError
    from mission.ordering.greedy import nearest_neighbour_route
    from mission.smooth.optimize import optimize_path
    from mission.timing.config import TimingConfig
    from mission.timing.jerk_limited import time_flight
    from mission.timing.timecheck import check_trajectory_csv
    from mission.world.prismfield import distance_field

    smooth = optimize_path(sc, distance_field(sc), nearest_neighbour_route(sc))
    rows = []
    lim = sc.vehicle
    for yaw, method in [(y, m) for y in yaw_modes for m in methods]:
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            flight = time_flight(sc, smooth, yaw=yaw, config=TimingConfig(method=method))
        except PlanningError as e:
            print(f"{label:<12} {yaw:<6} {method:<5} PlanningError: {e}", flush=True)
            continue
        compute, cpu = time.perf_counter() - t0, time.process_time() - c0
        with tempfile.TemporaryDirectory() as d:
            csv = Path(d) / "trajectory.csv"
            flight.trajectory.to_csv(csv, 50.0)
            ref = np.vstack([leg.path.sample(0.005)[1] for leg in flight.legs])
            chk = check_trajectory_csv(csv, sc, ref)
            peaks = jerk_peaks_per_s(csv)
        s = flight.summary
        kappa_max, kappa_at = max_curvature(flight)
        rows.append({
            "label": label, "yaw": yaw, "method": method, "jerk_peaks_per_s": round(peaks, 3),
            "n_pois": len(sc.pois),
            "path_length_m": round(flight.legs[1].path.length_m if len(flight.legs) > 1
                                   else flight.legs[0].path.length_m, 1),
            "duration_s": round(s.duration_s, 2), "lower_bound_s": round(s.lower_bound_s, 2),
            "ratio": round(s.ratio, 4), "path_ratio": round(s.path_ratio, 4),
            "max_speed_m_s": round(chk.max_speed_m_s, 3), "limit_speed_m_s": lim.max_speed_m_s,
            "max_accel_m_s2": round(chk.max_accel_m_s2, 3), "limit_accel_m_s2": lim.max_accel_m_s2,
            "max_jerk_m_s3": round(chk.max_jerk_m_s3, 3), "limit_jerk_m_s3": lim.max_jerk_m_s3,
            "max_yaw_rate_deg_s": round(float(np.degrees(chk.max_yaw_rate_rad_s)), 2),
            "limit_yaw_rate_deg_s": round(float(np.degrees(lim.max_yaw_rate_rad_s)), 2),
            "max_deviation_mm": round(1000 * chk.max_deviation_m, 3),
            "min_clearance_m": round(chk.min_clearance_m, 3),
            "checks_ok": chk.ok, "failures": list(chk.failures),
            "compute_s": round(compute, 3), "cpu_s": round(cpu, 3), "n_segments": s.n_segments,
            "max_curvature_1_m": round(kappa_max, 2), "max_curvature_s_m": round(kappa_at, 1),
        })
        print(_line(rows[-1]), flush=True)
    return rows


def max_curvature(flight: Any, spacing_m: float = 0.01, end_m: float = 0.5
                  ) -> tuple[float, float]:
    """Largest curvature (1/m) of the coverage path on a ``spacing_m`` grid, and where (s, m);
    the first and last ``end_m`` are left out (the spline starts and ends at rest, where the
    arc-length derivatives are ill-conditioned)."""
    leg = next(leg for leg in flight.legs if leg.name == "path")
    path = leg.path
    s = np.arange(min(end_m, path.length_m / 2), max(path.length_m - end_m, path.length_m / 2),
                  spacing_m)
    if len(s) == 0:
        return 0.0, 0.0
    kappa = path.curvature(s)
    k = int(np.argmax(kappa))
    return float(kappa[k]), float(s[k])


def _line(r: dict[str, Any]) -> str:
    return (f"{r['label']:<12} {r['yaw']:<6} {r['method']:<5} L={r['path_length_m']:>7.1f} m  "
            f"peaks/s={r['jerk_peaks_per_s']:.2f}  "
            f"T={r['duration_s']:>7.1f} s  LB={r['lower_bound_s']:>7.1f} s  "
            f"ratio={r['ratio']:.3f} (path {r['path_ratio']:.3f})  "
            f"|v|={r['max_speed_m_s']:.2f}/{r['limit_speed_m_s']:g} "
            f"|a|={r['max_accel_m_s2']:.2f}/{r['limit_accel_m_s2']:g} "
            f"|j|={r['max_jerk_m_s3']:.2f}/{r['limit_jerk_m_s3']:g} "
            f"yaw={r['max_yaw_rate_deg_s']:.1f}/{r['limit_yaw_rate_deg_s']:g} deg/s  "
            f"dev={r['max_deviation_mm']:.2f} mm  clr={r['min_clearance_m']:.2f} m  "
            f"kappa<={r['max_curvature_1_m']:.1f}/m  "
            f"ok={r['checks_ok']}  {r['compute_s']:.2f} s ({r['cpu_s']:.2f} s CPU)  "
            f"{r['n_segments']} seg")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, nargs="*", default=[10, 20, 40],
                    help="POI counts of the random sites (seed 2026 + index)")
    ap.add_argument("--no-bundled", action="store_true", help="skip missions/*.json")
    ap.add_argument("--yaw", choices=("travel", "poi", "both"), default="both")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    ap.add_argument("--methods", nargs="+", default=["chain", "topp"], choices=("chain", "topp"),
                    help="time parameterisations to compare on the same paths")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from mission.scenario.model import Scenario
    from mission.scenario.sitegen import random_site

    yaw_modes = ["travel", "poi"] if args.yaw == "both" else [args.yaw]
    cases: list[tuple[str, Any]] = []
    if not args.no_bundled:
        for f in sorted((ROOT / "missions").glob("*.json")):
            cases.append((f.stem, Scenario.from_file(f)))
    for i, n in enumerate(args.random):
        name = f"random{n}"
        cases.append((name, Scenario.from_dict(random_site(n, seed=SEED + i), source=name)))
    rows: list[dict[str, Any]] = []
    for label, sc in cases:
        rows += measure(sc, label, yaw_modes, tuple(args.methods))
    for method in args.methods:
        mine = [r for r in rows if r["method"] == method]
        if not mine:
            continue
        ratios = [r["ratio"] for r in mine]
        peaks = [r["jerk_peaks_per_s"] for r in mine]
        print(f"{method}: ratio to the lower bound min {min(ratios):.3f}, median "
              f"{np.median(ratios):.3f}, max {max(ratios):.3f}; jerk peaks/s median "
              f"{np.median(peaks):.2f}, max {max(peaks):.2f}; all checks ok: "
              f"{all(r['checks_ok'] for r in mine)} ({len(mine)} rows)")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
