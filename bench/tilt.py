"""Benchmark of the tilt budget by default: the flown tilt on random sites, default settings.

For random sites (``mission.scenario.sitegen.random_site``, seeds 0..N-1, default vehicle settings:
no ``max_tilt_deg`` set, so the default 20 deg) it runs ``mission fly SITE --sim`` (plan, then the
50 Hz offboard stream over MAVLink to simlink, lockstep) and flies the same ``trajectory.csv`` in
process (``simlink fly-trajectory``'s path: ``simlink.vehicle.flight. fly_trajectory``, which also
feeds the plan's jerk forward). Per site it prints the plan's duration and its own tilt, the max
tilt flown both ways, and the flight-time cost of the tracking allowance: the same smooth path timed
(1) as planned, (2) with the 20 deg budget but no allowance (``TimingConfig(tracking=None)``) and
(3) with the old default budget of 45 deg.

Usage::

    .venv/bin/python bench/tilt.py                  # 20 sites of 10 POIs
    .venv/bin/python bench/tilt.py --sites 5 --pois 6 --json out.json

Calm air. Runs several minutes (each site is planned once and flown twice).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
LIMIT_DEG = 20.0


def plan_tilt_deg(traj: Any, drag_1_s: float, g: float = 9.81) -> float:
    """The largest tilt (deg) the plan asks for: ``atan(|a_h + k v_h| / (g + a_z))``."""
    smp = traj.sample_many(np.arange(0.0, traj.duration_s, 0.004))
    a, v = np.asarray(smp.acc_enu_m_s2), np.asarray(smp.vel_enu_m_s)
    h = np.hypot(a[:, 0] + drag_1_s * v[:, 0], a[:, 1] + drag_1_s * v[:, 1])
    return float(np.degrees(np.max(np.arctan2(h, g + a[:, 2]))))


def measure(seed: int, n_pois: int, workdir: Path) -> dict[str, Any]:
    import logging

    from mission.cli.main import main as mission_main
    from mission.scenario.model import Scenario
    from mission.scenario.sitegen import random_site
    from mission.timing.config import TimingConfig
    from mission.timing.jerk_limited import time_flight
    from mission.timing.trajectory import Trajectory
    from simlink.vehicle.flight import fly_trajectory
    from simlink.vehicle.sim import Simulation

    site = random_site(n_pois, seed=seed, name=f"tilt{seed}")
    f = workdir / f"site{seed}.json"
    f.write_text(json.dumps(site), encoding="utf-8")
    out = workdir / f"out{seed}"
    rc = mission_main(["fly", str(f), "--sim", "--out", str(out), "--quiet"])
    logging.getLogger().setLevel(logging.WARNING)
    flown = json.loads((out / "flight" / "flight.json").read_text())
    sc = Scenario.from_file(f)
    traj = Trajectory.from_csv(out / "trajectory.csv")
    r = fly_trajectory(Simulation.from_scenario(sc), traj)
    # the flight-time cost: the same smooth path, re-timed without the allowance and at 45 deg
    from mission.pipeline.run import plan

    res = plan(sc)
    t_plan = res.trajectory.duration_s
    t_free = time_flight(sc, res.smooth, config=TimingConfig(tracking=None)).summary.duration_s
    sc45 = replace(sc, vehicle=replace(sc.vehicle, max_tilt_deg=45.0))
    t_45 = time_flight(sc45, res.smooth).summary.duration_s
    return {"seed": seed, "n_pois": n_pois, "rc": rc, "duration_s": round(t_plan, 2),
            "plan_tilt_deg": round(plan_tilt_deg(traj, sc.vehicle.drag_per_mass_1_s), 2),
            "inprocess_tilt_deg": round(r.max_tilt_deg, 2), "inprocess_outcome": r.outcome.name,
            "mavlink_tilt_deg": round(float(flown["max_tilt_deg"]), 2),
            "mavlink_outcome": flown.get("outcome"), "rmse_m": flown["tracking"]["rmse_m"],
            "no_allowance_s": round(t_free, 2), "tilt45_s": round(t_45, 2)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sites", type=int, default=20, help="number of random sites (seeds 0..)")
    ap.add_argument("--pois", type=int, default=10, help="POIs per site")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for seed in range(args.sites):
            r = measure(seed, args.pois, Path(d))
            rows.append(r)
            print(f"site {seed:>2}: T={r['duration_s']:>6.1f} s  plan tilt "
                  f"{r['plan_tilt_deg']:5.2f}  flown in process {r['inprocess_tilt_deg']:5.2f} "
                  f"({r['inprocess_outcome']})  over MAVLink {r['mavlink_tilt_deg']:5.2f} "
                  f"({r['mavlink_outcome']}, RMSE {r['rmse_m']:.3f} m)  time cost vs no "
                  f"allowance {r['duration_s'] / r['no_allowance_s'] - 1:+.1%}, vs 45 deg "
                  f"{r['duration_s'] / r['tilt45_s'] - 1:+.1%}", flush=True)
    ip = [r["inprocess_tilt_deg"] for r in rows]
    mv = [r["mavlink_tilt_deg"] for r in rows]
    cost_a = [r["duration_s"] / r["no_allowance_s"] - 1 for r in rows]
    cost_45 = [r["duration_s"] / r["tilt45_s"] - 1 for r in rows]
    print(f"{len(rows)} sites: max tilt flown in process {max(ip):.2f} deg (margin "
          f"{LIMIT_DEG - max(ip):.2f}), over MAVLink {max(mv):.2f} deg (margin "
          f"{LIMIT_DEG - max(mv):.2f}); all <= {LIMIT_DEG:g}: "
          f"{max(ip) <= LIMIT_DEG and max(mv) <= LIMIT_DEG}; flight time vs no allowance "
          f"median {np.median(cost_a):+.1%} (max {max(cost_a):+.1%}), vs 45 deg median "
          f"{np.median(cost_45):+.1%} (max {max(cost_45):+.1%}); failures "
          f"{sum(r['rc'] != 0 or r['inprocess_outcome'] != 'COMPLETED' for r in rows)}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
