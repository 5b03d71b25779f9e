"""``simlink fly-trajectory TRAJECTORY.csv --scenario S --log flight.csv``: fly it in closed loop.

Flies a ``trajectory.csv`` (as ``mission plan`` writes it) on the simulated quadrotor without
MAVLink, faster than real time, against the scenario's obstacles, optionally in wind with gusts.
Writes the flight log CSV, the outcome JSON beside it and, with ``--figure``, the states figure.
Exit code 0 only for a completed flight; 1 when it crashed or timed out; 2 for bad input.
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
from pathlib import Path

from mission.core.frames import enu_to_ned, yaw_enu_to_ned
from mission.scenario.model import Scenario
from mission.timing.trajectory import Trajectory
from simlink.airframe.wind import WindConfig
from simlink.vehicle.flight import TrajectoryOutcome, fly_trajectory
from simlink.vehicle.flightlog import write_flight_log
from simlink.vehicle.sim import Simulation

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "fly-trajectory", help="fly a trajectory.csv in closed loop (no MAVLink), log it",
        description="Fly TRAJECTORY (trajectory.csv from 'mission plan') on the simulated "
                    "quadrotor faster than real time, against the scenario's obstacles. Exit 0 "
                    "only for a completed flight, 1 for a crash or timeout, 2 for bad input.")
    p.add_argument("trajectory", metavar="TRAJECTORY", help="trajectory CSV (ENU)")
    p.add_argument("--scenario", metavar="S",
                   help="scenario JSON: obstacles and start (default: no obstacles, start at "
                        "the trajectory's first point)")
    p.add_argument("--log", metavar="CSV", help="flight log CSV to write (outcome JSON beside)")
    p.add_argument("--figure", metavar="PNG", help="states figure (planned blue, flown red)")
    p.add_argument("--wind-m-s", type=_nonneg, default=0.0, metavar="V",
                   help="steady wind speed (default 0)")
    p.add_argument("--wind-from-deg", type=_finite, default=270.0, metavar="DEG",
                   help="where the wind blows from, 0 = north, clockwise (default 270, west)")
    p.add_argument("--gusts", action="store_true", help="add seeded Dryden-like gusts")
    p.add_argument("--seed", type=int, default=0, help="gust seed (default 0)")
    p.add_argument("--physics-hz", type=_finite, default=500.0, metavar="HZ",
                   help="RK4 step rate, >= 250 (default 500)")
    p.add_argument("--settle-timeout-s", type=_nonneg, default=15.0, metavar="S",
                   help="time allowed after the trajectory's end to land or settle (default 15)")
    p.set_defaults(func=run)


def _finite(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(x):
        raise argparse.ArgumentTypeError(f"{text!r}: must be finite")
    return x


def _nonneg(text: str) -> float:
    x = _finite(text)
    if x < 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 0")
    return x


def run(args: argparse.Namespace) -> int:
    traj = Trajectory.from_csv(args.trajectory)
    wind = None
    if args.wind_m_s > 0 or args.gusts:
        wind = WindConfig.from_speed(args.wind_m_s, args.wind_from_deg, gusts=args.gusts)
    kw = {"wind": wind, "physics_hz": args.physics_hz, "seed": args.seed}
    first = traj.sample(0.0)
    yaw0 = float(yaw_enu_to_ned(first.yaw_enu_rad))
    if args.scenario:
        scenario = Scenario.from_file(args.scenario)
        sim = Simulation.from_scenario(scenario, yaw_ned_rad=yaw0, **kw)
    else:
        p = first.pos_enu_m
        start = enu_to_ned([p[0], p[1], min(p[2], 0.0)])
        sim = Simulation(start_ned_m=tuple(float(v) for v in start), yaw_ned_rad=yaw0, **kw)
    result = fly_trajectory(sim, traj, settle_timeout_s=args.settle_timeout_s)
    try:
        if args.log:
            write_flight_log(args.log, result)
        if args.figure:
            from simlink.plots.figures import plot_states  # lazy: matplotlib only if asked

            plot_states(result.log, result.planned, args.figure,
                        title=Path(args.trajectory).name)
    except OSError as e:
        print(f"simlink: error: cannot write {e.filename or 'output'}: {e.strerror or e}",
              file=sys.stderr)
        return 2
    d = result.to_dict()
    print(f"{result.outcome.name}: {result.message}")
    print(f"  flight {d['flight_time_s']:.1f} s, position error rmse {d['pos_rmse_m']:.3f} m, "
          f"max {d['pos_max_err_m']:.3f} m, max tilt {d['max_tilt_deg']:.1f} deg, "
          f"end {d['landing_error_m']:.2f} m from target, {d['realtime_factor']:.0f}x real time")
    return 0 if result.outcome is TrajectoryOutcome.COMPLETED else 1
