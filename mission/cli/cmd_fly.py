"""``mission fly SCENARIO --sim --out DIR``: plan, fly over MAVLink, report what happened.

Plans the scenario (``mission.pipeline.run``), writes the plan's outputs into DIR, connects to a
vehicle (``--connect URL``, default ``udpin:127.0.0.1:14540``, PX4 SITL's API link; or ``--sim``:
the built-in simlink vehicle on a free loopback port), flies the trajectory in OFFBOARD
(:mod:`mission.fly.offboard`) or the uploaded ``.plan`` in Mission mode
(:mod:`mission.fly.missionfly`), and writes ``DIR/flight/`` (:mod:`mission.fly.flyreport`).

``--sim`` runs simlink in this process: by default in lockstep with the setpoint stream (each
setpoint is sent, then the simulator advances exactly to the next deadline: as fast as the CPU
allows, deterministic, and the stream stays in simulation time); ``--speed N`` instead runs it
in a thread on a real-time clock N times faster than the wall clock, and the streamer follows the
simulator's own time (so the stream stays in simulation time when the CPU cannot keep up).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from mission.cli.cmd_plan import StageLine
from mission.cli.main import main as cli_main
from mission.cli.terminal import LiveLine
from mission.core.atomic import check_replaceable
from mission.core.errors import LinkError, MissionError, ScenarioError
from mission.core.frames import ned_to_enu
from mission.fly.flyreport import write_flight
from mission.fly.missionfly import MissionFlight
from mission.fly.offboard import FlightRecord, FlyConfig, OffboardFlight, Outcome, VehicleClock
from mission.fly.vehicle import VehicleLink, open_connection
from mission.fly.vehicleparams import read_params
from mission.mavlink.link import parse_url
from mission.mavlink.tlog import TlogWriter
from mission.pipeline.run import DEFAULT_RATE_HZ, plan, write_outputs
from mission.plots.figurejobs import FigureWorker
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)
DEFAULT_URL = "udpin:127.0.0.1:14540"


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
    p.add_argument("--quiet", action="store_true", help="print nothing on success")
    p.set_defaults(func=run)


# ---------------------------------------------------------------------- terminal output
class _Progress:
    """One live line on a terminal: phase, time flown / planned, POIs covered, off-path."""

    def __init__(self, scenario: Scenario, trajectory: Any, stream: TextIO,
                 observer: Any = None):
        self.line, self.observer = LiveLine(stream), observer
        self.poi_xy = np.asarray(scenario.poi_xy_m, dtype=float).reshape(-1, 2)
        self.radii = np.asarray(scenario.poi_radii_m, dtype=float)
        self.covered = np.zeros(len(self.poi_xy), dtype=bool)
        t = np.arange(0.0, trajectory.duration_s, 0.1)
        self.path_enu = np.asarray(trajectory.sample_many(t).pos_enu_m, dtype=float)

    def __call__(self, info: dict[str, Any]) -> None:
        if self.observer is not None:
            self.observer(info)
        pos = info.get("pos_ned_m")
        off_path = math.nan
        if pos is not None:
            enu = ned_to_enu(np.asarray(pos) - info["offset_ned_m"])
            if info["phase"] in ("fly", "mission"):
                d = np.hypot(*(self.poi_xy - enu[:2]).T)
                self.covered |= d <= self.radii
            off_path = float(np.min(np.linalg.norm(self.path_enu - enu, axis=1)))
        if not self.line.enabled:
            return
        self.line.show(
            f"[{info['phase']:>9}] {info['t_s']:6.1f}/{info['duration_s']:.1f} s  "
            f"POIs {int(self.covered.sum())}/{len(self.covered)}  "
            f"off path {off_path:5.2f} m  {info['mode']}{' armed' if info['armed'] else ''}")

    def done(self) -> None:
        self.line.finish()


# ---------------------------------------------------------------------- the command
def run(args: argparse.Namespace) -> int:
    """The command: plan, fly, report. With ``--sim`` the vehicle is
    ``simlink.harness.inprocess.SimVehicle`` (whose ``during_flight`` sees every progress
    update)."""

    if args.speed is not None and not (0.05 <= args.speed <= 1000):
        # slower than 1/20 real time looks like a stalled simulator (no step within 5 s)
        raise ScenarioError.at("", "--speed", args.speed, "must be in [0.05, 1000]")
    if not args.sim:
        parse_url(args.connect or DEFAULT_URL)  # a bad URL fails before anything is planned
    vehicle_params = []
    if getattr(args, "vehicle_params", None):
        vehicle_params = read_params(args.vehicle_params)  # a bad file fails before planning
    if not getattr(args, "verbose", False):  # the live line and the summary say it instead
        logging.getLogger().setLevel(logging.WARNING)
    say = _say(args.quiet)
    scenario = Scenario.from_file(args.scenario)
    # bad allowances fail before planning
    planned = with_tilt_allowance(with_allowance(scenario, _allowance(args)),
                                  _tilt_allowance(args))
    config = FlyConfig(rate_hz=args.rate_hz, home_tolerance_m=args.home_tolerance_m,
                       tracking_limit_m=args.tracking_limit_m,
                       full_battery_endurance_s=args.battery_endurance_s,
                       lead_s=getattr(args, "lead_s", 0.0),
                       drag_ff_1_s=_drag_ff(args, scenario),
                       trim_streams=not args.sim and (args.speed or 1.0) > 1.0)
    out = Path(args.out)
    check_replaceable(out, "report.json")  # before planning, not after
    t_plan = time.perf_counter()
    live = StageLine(sys.stderr, enabled=not args.quiet)
    try:
        with FigureWorker(DEFAULT_RATE_HZ) as figures:  # drawn while the stages run
            result = plan(planned, yaw=args.yaw, progress=live, stages=figures)
            if result.trajectory is None:
                raise MissionError("this build has no timing stage: nothing to fly")
            try:
                write_outputs(result, out, figures=True, figure_worker=figures)
            except OSError as e:
                raise MissionError(f"--out {str(out)!r}: cannot write the outputs: {e}") from e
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

    sim = _sim_vehicle(scenario, args.speed) if args.sim else None
    url = sim.url if sim else (args.connect or DEFAULT_URL)
    where = ("built-in simulator, " + ("lockstep" if args.speed is None else
                                       f"x{args.speed:g} real time")) if sim else url
    say(f"flying {args.mode} on {where}" + ("" if sim else " (Ctrl-C: Hold)"))
    clock = sim.clock if sim else VehicleClock(args.speed or 1.0)
    progress = _Progress(scenario, traj, sys.stderr, sim.observe if sim else None)
    flight_dir = out / "flight"
    fresh_dir = not flight_dir.exists()
    flight_dir.mkdir(parents=True, exist_ok=True)
    tlog = TlogWriter(flight_dir / "session.tlog")
    conn = None
    t_wall = time.perf_counter()
    try:
        conn = open_connection(url)
        link = VehicleLink(conn, tlog=tlog, clock=clock)
        if args.mode == "mission":
            flight = MissionFlight(link, scenario, traj, result, clock, config, progress)
        else:
            flight = OffboardFlight(link, scenario, traj, clock, config, progress)
        flight.vehicle_params = vehicle_params  # uploaded before arming, in either mode
        record = flight.run()
        progress.done()
        facts = None
        if sim is None:
            facts = observe_vehicle(link, clock, record, config)
        else:
            if record.outcome is Outcome.ABORTED and record.reason.startswith("link lost"):
                sim.settle()  # watch the vehicle's own failsafe play out
            facts = sim.facts()
            if facts["crash"] is not None and record.outcome is not Outcome.CRASHED:
                record = replace(record, outcome=Outcome.CRASHED,
                                 reason=f"crash: {facts['crash']['what']}")
    except BaseException as e:
        progress.done()
        tlog.close(keep=False)
        if fresh_dir:
            with contextlib.suppress(OSError):
                flight_dir.rmdir()  # nothing half-written stays behind
        if isinstance(e, LinkError) and sim is None:
            raise LinkError(f"{e} ({url}; no vehicle? --sim flies the built-in simulator)"
                            ) from e
        raise
    finally:
        if conn is not None:
            conn.close()
        if sim is not None:
            sim.close()
    tlog.close()
    report = write_flight(out / "flight", record, scenario, traj, sim_facts=facts,
                          wall_time_s=time.perf_counter() - t_wall, mode=args.mode)
    say(summary(report, flight_dir))
    return 0 if record.outcome is Outcome.COMPLETED else 1


def observe_vehicle(link: VehicleLink, clock: Any, record: FlightRecord, config: FlyConfig
                    ) -> dict[str, Any]:
    """What the vehicle did afterwards, from its own messages. After an abort that handed the
    vehicle to its failsafe (it left OFFBOARD, or the stream stopped) watch it, bounded, until
    it reports itself landed and disarmed; never after Ctrl-C (Hold waits for the pilot)."""
    st = link.state
    failsafe = record.outcome is Outcome.ABORTED and "left OFFBOARD" in record.reason
    t = clock.now_s()
    end = t + config.land_timeout_s + 30.0
    while failsafe and t < end and (st.armed or st.landed_state not in (0, None, 1)):
        if not link.alive(t, config.link_timeout_s):
            break
        clock.sleep_until(t + 0.2)
        t = clock.now_s()
        link.pump(t)
    modes = list(st.mode_changes)
    fs = []
    for tt, _sev, text in st.texts:
        if "failsafe" in text.lower() or "signal lost" in text.lower():
            after = next((m for tm, m in modes if tm >= tt - 0.5), st.mode)
            fs.append({"reason": text.strip(), "action": after, "t_s": round(tt, 2)})
    return {"final_mode": st.mode, "armed": bool(st.armed),
            "landed": st.landed_state == 1, "landed_state": st.landed_state,
            "failsafes": fs, "crash": st.crash_text or None,
            "source": "the vehicle's own messages (HEARTBEAT, EXTENDED_SYS_STATE, STATUSTEXT)"}


PX4_TRACKING_ALLOWANCE_M = 0.5
"""``--tracking-allowance-m auto`` on a real autopilot [m]: PX4 SITL (SIH, paper airframe) flew
up to 0.65 m off the straight legs in Mission mode and 1.0-1.6 m max off the timed trajectory in
OFFBOARD where the plan kept 1.07-1.2 m; planned 0.5 m wider, the substation's flown clearance
was >= 1.2 m in Mission mode (target: safety 1 m - 0.3 m), docs/px4.md."""

PX4_TILT_ALLOWANCE_DEG = 3.0
"""``--tilt-allowance-deg auto`` on a real autopilot [deg]: PX4 SITL (SIH, paper airframe, 2
flights each) flew the substation planned for 17 deg at 19.7-21.3 deg, for 15 at 20.0-20.1, for
14 at 18.2-18.7, for 12 at 14.8-15.0 (small: 18.3-21.6 at 17, 17.7-18.8 at 14): its feedback on
0.4-0.5 m of tracking error adds 3-5 deg to what the plan asks; 14 deg costs +5-6 % flight
time (docs/px4.md)."""

MIN_PLANNED_TILT_DEG = 5.0
"""Least tilt budget a tilt allowance may leave [deg]."""

COVERAGE_MARGIN_MAX = 0.6
"""Most ``planner.coverage_margin`` an allowance raises it to (aim within 40 % of a radius)."""


def with_allowance(scenario: Scenario, allowance_m: float) -> Scenario:
    """The scenario to plan: ``vehicle.safety_distance_m`` + ``allowance_m``, the tracking
    error measured for the vehicle (docs/px4.md), so that the clearance *as flown* keeps the
    scenario's own safety distance; and each POI aimed at ``allowance_m`` deeper inside its disc
    (``planner.coverage_margin`` + allowance / the smallest ``radius_m``, at most
    ``COVERAGE_MARGIN_MAX``), so a track off by the allowance still passes - and a Mission-mode
    photo is still taken - inside it (PX4 SITL, substation, allowance 0.5 m without this: one
    photo 3.06 m from a 3 m POI planned at 2.4 m). The flight is reported against the scenario
    as given."""
    if not (isinstance(allowance_m, int | float) and 0.0 <= allowance_m <= 5.0
            and math.isfinite(allowance_m)):
        raise ScenarioError.at("", "--tracking-allowance-m", allowance_m, "must be in [0, 5]")
    if allowance_m == 0.0:
        return scenario
    v, pl = scenario.vehicle, scenario.planner
    r_min = min((p.radius_m for p in scenario.pois), default=math.inf)
    margin = min(COVERAGE_MARGIN_MAX, max(pl.coverage_margin,
                                          pl.coverage_margin + float(allowance_m) / r_min))
    return replace(scenario,
                   vehicle=replace(v, safety_distance_m=v.safety_distance_m + float(allowance_m)),
                   planner=replace(pl, coverage_margin=margin))


def with_tilt_allowance(scenario: Scenario, allowance_deg: float) -> Scenario:
    """The scenario to plan: ``vehicle.max_tilt_deg`` - ``allowance_deg``, the tilt the
    vehicle's own feedback adds to the plan's (docs/px4.md), so that the tilt *as flown* stays
    within the scenario's. ScenarioError if that leaves less than ``MIN_PLANNED_TILT_DEG``."""
    if not (isinstance(allowance_deg, int | float) and math.isfinite(allowance_deg)
            and allowance_deg >= 0.0):
        raise ScenarioError.at("", "--tilt-allowance-deg", allowance_deg, "must be >= 0")
    if allowance_deg == 0.0:
        return scenario
    v = scenario.vehicle
    planned = v.max_tilt_deg - float(allowance_deg)
    if planned < MIN_PLANNED_TILT_DEG:
        raise ScenarioError.at("", "--tilt-allowance-deg", allowance_deg,
                               f"leaves {planned:g} deg of vehicle.max_tilt_deg = "
                               f"{v.max_tilt_deg:g}; at least {MIN_PLANNED_TILT_DEG:g} needed")
    return replace(scenario, vehicle=replace(v, max_tilt_deg=planned))


def _tilt_allowance(args: argparse.Namespace) -> float:
    """``--tilt-allowance-deg`` [deg]: a number, or ``auto`` = :data:`PX4_TILT_ALLOWANCE_DEG`
    with ``--connect``, 0 with ``--sim``."""
    value = getattr(args, "tilt_allowance_deg", 0.0)
    if value == "auto":
        return 0.0 if args.sim else PX4_TILT_ALLOWANCE_DEG
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ScenarioError.at("", "--tilt-allowance-deg", value,
                               "must be a number >= 0 or 'auto'") from None


def _allowance(args: argparse.Namespace) -> float:
    """``--tracking-allowance-m`` [m]: a number, or ``auto`` = :data:`PX4_TRACKING_ALLOWANCE_M`
    for a real autopilot (``--connect``), 0 for ``--sim`` (simlink tracks within 0.07 m)."""
    value = getattr(args, "tracking_allowance_m", 0.0)
    if value == "auto":
        return 0.0 if args.sim else PX4_TRACKING_ALLOWANCE_M
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ScenarioError.at("", "--tracking-allowance-m", value,
                               "must be a number in [0, 5] or 'auto'") from None


def _drag_ff(args: argparse.Namespace, scenario: Scenario) -> float:
    """The drag feed-forward (1/s): the scenario's ``vehicle.drag_per_mass_1_s`` when on.
    ``auto``: on for a real autopilot (PX4's position controller has no drag model), off for
    ``--sim`` (simlink's controller adds its own, ``simlink/control/gains.py``)."""
    mode = getattr(args, "drag_ff", "auto")
    on = mode == "on" or (mode == "auto" and not args.sim)
    return float(scenario.vehicle.drag_per_mass_1_s) if on else 0.0


def _say(quiet: bool) -> Any:
    def say(text: str) -> None:
        if not quiet:
            print(text, flush=True)
    return say


def _sim_vehicle(scenario: Scenario, speed: float | None) -> Any:
    """``--sim``: simlink in this process (mission's one use of simlink, imported only here so
    that flying a real vehicle never loads the simulator)."""
    from simlink.harness import inprocess

    return inprocess.SimVehicle(scenario, speed)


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
