"""``mission fly SCENARIO --sim --out DIR``: plan, fly over MAVLink, report what happened.

Plans the scenario (``mission.pipeline.run``), writes the plan's outputs into DIR, connects to a
vehicle (``--connect URL``, default ``udpin:127.0.0.1:14540``, PX4 SITL's API link; or ``--sim``:
the built-in simlink vehicle on a free loopback port), flies the trajectory in OFFBOARD
(:mod:`mission.fly.offboard`) or the uploaded ``.plan`` in Mission mode
(:mod:`mission.fly.missionfly`), and writes ``DIR/flight/`` (:mod:`mission.fly.flyreport`).
The work is :mod:`mission.fly.session` (``mission.fly()`` in Python); this module adds the
terminal: the stage line, the live flight line and the summary.

``--sim`` runs simlink in this process: by default in lockstep with the setpoint stream (each
setpoint is sent, then the simulator advances exactly to the next deadline: as fast as the CPU
allows, deterministic, and the stream stays in simulation time); ``--speed N`` instead runs it
in a thread on a real-time clock N times faster than the wall clock, and the streamer follows the
simulator's own time (so the stream stays in simulation time when the CPU cannot keep up).
"""

from __future__ import annotations

import argparse
import logging
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np

from mission.cli.main import main as cli_main
from mission.cli.terminal import LiveLine, StageLine
from mission.core.frames import ned_to_enu
from mission.fly import session
from mission.fly.flighttypes import FlightUpdate
from mission.fly.offboard import FlightRecord, Outcome
from mission.fly.session import (
    PX4_TILT_ALLOWANCE_DEG,
    PX4_TRACKING_ALLOWANCE_M,
    observe_vehicle,
    with_allowance,
    with_tilt_allowance,
)
from mission.scenario.model import Scenario

if TYPE_CHECKING:
    from mission.timing.trajectory import Trajectory

log = logging.getLogger(__name__)
DEFAULT_URL = session.DEFAULT_URL


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "fly", help="plan and fly a mission over MAVLink (--sim: on the built-in simulator)",
        description="Plan SCENARIO, fly it on a PX4 vehicle over MAVLink and write the flight "
                    "report into DIR/flight (flight.json, trajectory.png, states.png, "
                    "session.tlog). --sim flies the built-in simlink vehicle.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--sim", action="store_true",
                       help="fly the built-in simulator (simlink) on a free loopback port")
    where.add_argument("--connect", metavar="URL", default=None,
                       help=f"pymavlink URL of the vehicle (default {DEFAULT_URL})")
    p.add_argument("--speed", type=float, default=None, metavar="N",
                   help="simulation speed x real time: --sim default lockstep (as fast as "
                        "possible); with --connect, a SITL vehicle's speed factor (default 1)")
    p.add_argument("--rate-hz", type=float, default=50.0, metavar="HZ",
                   help="offboard setpoint rate (default 50, >= 20)")
    p.add_argument("--mode", choices=("offboard", "mission"), default="offboard",
                   help="stream OFFBOARD setpoints (default) or fly the uploaded .plan in "
                        "Mission mode")
    p.add_argument("--yaw", choices=("travel", "poi"), default="travel",
                   help="heading of the plan (default travel)")
    p.add_argument("--home-tolerance-m", type=float, default=3.0, metavar="M",
                   help="refuse to arm if home is farther than this from the scenario start "
                        "(default 3)")
    p.add_argument("--tracking-limit-m", type=float, default=2.0, metavar="M",
                   help="switch to Hold when the vehicle is this far off the plan (default 2)")
    p.add_argument("--battery-endurance-s", type=float, default=1200.0, metavar="S",
                   help="flight time of a full pack, for the pre-flight battery check against "
                        "the reported charge (default 1200)")
    p.add_argument("--lead-s", type=float, default=0.0, metavar="S",
                   help="send each setpoint this far ahead of the vehicle's time, for the "
                        "position loop's lag (default 0; docs/px4.md has PX4's measured value)")
    p.add_argument("--drag-ff", choices=("auto", "on", "off"), default="auto",
                   help="add the scenario's drag allowance (vehicle.drag_per_mass_1_s x velocity)"
                        " to the acceleration feed-forward; auto: on with --connect (PX4 does not "
                        "model drag), off with --sim (simlink's controller does)")
    p.add_argument("--tracking-allowance-m", default="auto", metavar="M",
                   help="plan with vehicle.safety_distance_m + M: the vehicle's measured "
                        "tracking error, so the clearance as flown keeps the safety distance "
                        f"(auto: {PX4_TRACKING_ALLOWANCE_M:g} with --connect, measured on PX4 "
                        "SIH, docs/px4.md; 0 with --sim)")
    p.add_argument("--tilt-allowance-deg", default="auto", metavar="DEG",
                   help="plan with vehicle.max_tilt_deg - DEG: the tilt the vehicle's own "
                        "feedback adds to the plan's (auto: "
                        f"{PX4_TILT_ALLOWANCE_DEG:g} with --connect, measured on PX4 SIH, "
                        "docs/px4.md; 0 with --sim)")
    p.add_argument("--vehicle-params", metavar="FILE", default=None,
                   help="upload these autopilot parameters (QGroundControl .params file, e.g. "
                        "vehicles/px4-sih-paper-quad.params) before arming")
    p.add_argument("--no-params", action="store_true",
                   help="do not set the plan's mission.params (the fence ceiling "
                        "GF_MAX_VER_DIST and RTL_RETURN_ALT) before arming; without it they "
                        "are set in either mode, before --vehicle-params (which may override "
                        "them), and the plan's geofence and rally points go up all the same")
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------- terminal output
class _Progress:
    """One live line on a terminal: phase, time flown / planned, POIs covered, off-path."""

    def __init__(self, scenario: Scenario, trajectory: Trajectory, stream: TextIO):
        self.line = LiveLine(stream)
        # POIs as the flight report counts them: spheres in a 3-D scenario, discs in 2-D
        self.poi_xy = np.asarray(scenario.poi_xyz_m if scenario.is_3d else scenario.poi_xy_m,
                                 dtype=float)
        self.radii = np.asarray(scenario.poi_radii_m, dtype=float)
        self.covered = np.zeros(len(self.poi_xy), dtype=bool)
        t = np.arange(0.0, trajectory.duration_s, 0.1)
        self.path_enu = np.asarray(trajectory.sample_many(t).pos_enu_m, dtype=float)

    def __call__(self, info: FlightUpdate) -> None:
        pos = info.pos_ned_m
        off_path = math.nan
        if pos is not None:
            enu = ned_to_enu(np.asarray(pos) - info.offset_ned_m)
            if info.phase in ("fly", "mission"):
                d = np.linalg.norm(self.poi_xy - enu[:self.poi_xy.shape[1]], axis=1)
                self.covered |= d <= self.radii
            off_path = float(np.min(np.linalg.norm(self.path_enu - enu, axis=1)))
        if not self.line.enabled:
            return
        self.line.show(
            f"[{info.phase:>9}] {info.t_s:6.1f}/{info.duration_s:.1f} s  "
            f"POIs {int(self.covered.sum())}/{len(self.covered)}  "
            f"off path {off_path:5.2f} m  {info.mode}{' armed' if info.armed else ''}")

    def done(self) -> None:
        self.line.finish()


# ---------------------------------------------------------------------- the command
def run(args: argparse.Namespace) -> int:
    """The command: plan, fly, report (:mod:`mission.fly.session`, whose :func:`fly` is the
    same in Python). With ``--sim`` the vehicle is ``simlink.harness.inprocess.SimVehicle``
    (whose ``during_flight`` sees every progress update)."""
    vehicle_params = session.check_target(
        connect=args.connect, speed=args.speed, mode=args.mode, sim=args.sim,
        vehicle_params=getattr(args, "vehicle_params", None))  # before planning
    if not getattr(args, "verbose", False):  # the live line and the summary say it instead
        logging.getLogger().setLevel(logging.WARNING)
    say = _say(args.quiet)
    scenario = Scenario.from_file(args.scenario)
    config = session.fly_config(
        scenario, sim=args.sim, speed=args.speed, rate_hz=args.rate_hz,
        home_tolerance_m=args.home_tolerance_m, tracking_limit_m=args.tracking_limit_m,
        battery_endurance_s=args.battery_endurance_s, lead_s=getattr(args, "lead_s", 0.0),
        drag_ff=getattr(args, "drag_ff", "auto"))
    planned = session.planned_scenario(  # bad allowances fail before planning
        scenario, sim=args.sim,
        tracking_allowance_m=getattr(args, "tracking_allowance_m", 0.0),
        tilt_allowance_deg=getattr(args, "tilt_allowance_deg", 0.0))
    out = Path(args.out)
    t_plan = time.perf_counter()
    live = StageLine(sys.stderr, enabled=not args.quiet)
    try:
        result = session.plan_for_flight(planned, out, yaw=args.yaw, progress=live)
    finally:
        live.clear()
    traj = result.trajectory
    say(f"{scenario.name}: {len(scenario.pois)} POIs, {len(scenario.obstacles)} obstacles -> "
        f"verified plan of {traj.duration_s:.1f} s in {time.perf_counter() - t_plan:.1f} s "
        f"(files in {out})")
    if planned is not scenario:  # the allowances for the vehicle
        say(f"  planned for safety distance {planned.vehicle.safety_distance_m:g} m and tilt "
            f"{planned.vehicle.max_tilt_deg:g} deg (scenario: "
            f"{scenario.vehicle.safety_distance_m:g} m, {scenario.vehicle.max_tilt_deg:g} deg; "
            "--tracking-allowance-m, --tilt-allowance-deg)")

    connect = None if args.sim else (args.connect or session.DEFAULT_URL)
    where = ("built-in simulator, " + ("lockstep" if args.speed is None else
                                       f"x{args.speed:g} real time")) if args.sim else connect
    say(f"flying {args.mode} on {where}" + ("" if args.sim else " (Ctrl-C: Hold)"))
    progress = _Progress(scenario, traj, sys.stderr)
    try:
        record, report = session.fly_plan(scenario, result, out, config, connect=connect,
                                          speed=args.speed, mode=args.mode,
                                          vehicle_params=vehicle_params,
                                          site_params=not getattr(args, "no_params", False),
                                          on_flight=progress)
    finally:
        progress.done()
    say(summary(report.to_dict(), out / "flight"))
    return 0 if record.outcome is Outcome.COMPLETED else 1


def _say(quiet: bool) -> Callable[[str], None]:
    def say(text: str) -> None:
        if not quiet:
            print(text, flush=True)
    return say


def summary(rep: dict[str, Any], flight_dir: Path) -> str:
    """The terminal summary of a flight report."""
    cov = rep.get("coverage", {})
    lines = [f"mission fly: {rep['scenario']} - {rep['outcome'].upper()}: {rep['reason']}",
             f"  flown {rep['flown_duration_s']:.1f} s of {rep['planned_duration_s']:.1f} s "
             f"planned; POIs covered {cov.get('covered', 0)}/{cov.get('total', 0)} as flown"]
    tr = rep.get("tracking") or {}
    what = "distance to the planned path" if rep.get("mode") == "mission" else "tracking"
    if tr.get("rmse_m") is not None:
        lines.append(f"  {what}: RMSE {tr['rmse_m']:.3f} m, max {tr['max_m']:.3f} m at "
                     f"t = {tr['max_at_t_s']:.1f} s; max tilt {rep['max_tilt_deg']:.1f} deg, "
                     f"max speed {rep['max_speed_m_s']:.2f} m/s")
    cl = rep.get("min_clearance") or {}
    if cl.get("distance_m") is not None:
        lines.append(f"  min clearance as flown {cl['distance_m']:.2f} m (obstacle "
                     f"{cl['obstacle']}); collision: {'YES' if cl['collision'] else 'no'}")
    if rep.get("mode") == "mission":
        m = rep.get("mission") or {}
        done = (f"{m['items_done']} of {m['items']}" if m else
                str(len(rep.get("mission_items_reached", []))))
        lines.append(f"  mission items reached {done}, photos {rep.get('photos')}"
                     + (f" ({m['photos']['source']})" if m else ""))
    vs = rep.get("vehicle_setup") or {}
    if vs:
        params = ", ".join(f"{k} {v:g}" for k, v in vs.get("params", {}).items()) or "none"
        up = ", ".join(f"{n} {t}" for t, n in vs.get("uploaded", {}).items())
        lines.append(f"  set before arming: parameters {params}"
                     + (f"; uploaded {up} items (verified)" if up else ""))
    sp = rep.get("setpoints") or {}
    if sp.get("achieved_rate_hz"):
        lines.append(f"  setpoints {sp['achieved_rate_hz']:.1f} Hz, jitter "
                     f"{sp['jitter_std_s'] * 1e3:.2f} ms, skipped {sp['skipped']}")
    if rep.get("vehicle_after"):
        va = rep["vehicle_after"]
        fs = "; ".join(f"{f['reason']} -> {f['action']}" for f in va.get("failsafes", []))
        lines.append(f"  vehicle afterwards: {va['final_mode']}, "
                     f"{'armed' if va['armed'] else 'disarmed'}"
                     + (f"; failsafe: {fs}" if fs else ""))
    lines.append(f"  report {flight_dir / 'flight.json'} (+ trajectory.png, states.png, "
                 "session.tlog)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - convenience
    return cli_main(["fly", *(argv or [])])


_ = FlightRecord  # re-exported for type hints in tests
__all__ = ["PX4_TILT_ALLOWANCE_DEG", "PX4_TRACKING_ALLOWANCE_M", "observe_vehicle", "register",
           "run", "summary", "with_allowance", "with_tilt_allowance"]
