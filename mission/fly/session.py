"""One flight session: plan a scenario, fly it over MAVLink, write and return its report.

:func:`fly` is the library face of ``mission fly`` (which calls the same functions): it plans
the scenario (``mission.pipeline.run``), writes the plan's outputs into ``out``, connects to a
vehicle (``connect=URL``, e.g. ``udpin:127.0.0.1:14540`` for PX4 SITL; by default simlink in
this process, in lockstep with the setpoint stream), flies the trajectory in OFFBOARD
(:mod:`mission.fly.offboard`) or the uploaded ``.plan`` in Mission mode
(:mod:`mission.fly.missionfly`), writes ``out/flight/`` (:mod:`mission.fly.flyreport`) and
returns the :class:`mission.fly.report.FlightReport`.

Without ``connect`` the vehicle is simlink's in-process harness (``simlink.harness.inprocess``):
mission's one use of simlink, imported only then, so that flying a real vehicle never loads the
simulator. ``speed=None`` runs it in lockstep (as fast as the CPU allows, deterministic);
``speed=N`` in a thread N times faster than real time.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.core.atomic import check_replaceable
from mission.core.errors import LinkError, MissionError, ScenarioError
from mission.fly.flighttypes import FlightUpdate
from mission.fly.flyreport import write_flight
from mission.fly.missionfly import MissionFlight
from mission.fly.offboard import FlightRecord, FlyConfig, OffboardFlight, Outcome, VehicleClock
from mission.fly.report import FlightReport
from mission.fly.sitesetup import ALL_TYPES, SAFETY_TYPES, SiteSetup
from mission.fly.vehicle import TlogWriter, VehicleLink, open_connection
from mission.fly.vehicleparams import ParamRefusedError, read_params
from mission.mavlink.link import parse_url
from mission.mavlink.vocabulary import MavLandedState
from mission.pipeline.result import PlanResult, ProgressFn
from mission.pipeline.run import DEFAULT_RATE_HZ, plan, write_outputs
from mission.plots.figurejobs import FigureWorker
from mission.scenario.model import Scenario

if TYPE_CHECKING:
    from mission.fly.vehicleparams import Param
    from mission.mavlink.flightclock import Clock
    from simlink.harness.inprocess import SimVehicle

log = logging.getLogger(__name__)
DEFAULT_URL = "udpin:127.0.0.1:14540"
MODES = ("offboard", "mission")
FENCE_CHECK_DT_S = 0.05
"""The plan is checked against its own fence at this spacing [s] (0.25 m at 5 m/s)."""

FlightProgress = Callable[[FlightUpdate], None]
"""Called with each progress update of a flight (:class:`~mission.fly.flighttypes.FlightUpdate`:
``phase``, ``t_s``, ``duration_s``, ``mode``, ``armed``, ``pos_ned_m``, ``offset_ned_m``,
``tracking_error_m``)."""


def fly(scenario: Scenario | str | Path, out: str | Path, *, connect: str | None = None,
        speed: float | None = None, mode: str = "offboard", yaw: str = "travel",
        rate_hz: float = 50.0, home_tolerance_m: float = 3.0, tracking_limit_m: float = 2.0,
        battery_endurance_s: float = 1200.0, lead_s: float = 0.0, drag_ff: str = "auto",
        tracking_allowance_m: float | str = "auto", tilt_allowance_deg: float | str = "auto",
        vehicle_params: str | Path | None = None, site_params: bool = True,
        progress: ProgressFn | None = None, on_flight: FlightProgress | None = None
        ) -> FlightReport:
    """Plan ``scenario`` and fly it; return the flight report (also in ``out/flight/``).

    Parameters
    ----------
    scenario : a Scenario, or the path of a scenario JSON file.
    out : the output directory: the plan's files, and ``flight/`` (flight.json,
        trajectory.png, states.png, session.tlog).
    connect : pymavlink URL of the vehicle; None flies simlink in this process.
    speed : simulation speed x real time (simlink: None = lockstep; with ``connect``, a SITL
        vehicle's speed factor, default 1).
    mode : "offboard" (stream the trajectory) or "mission" (fly the uploaded .plan).
    yaw, rate_hz, home_tolerance_m, tracking_limit_m, battery_endurance_s, lead_s, drag_ff,
    tracking_allowance_m, tilt_allowance_deg, vehicle_params : as the ``mission fly`` options of
        the same names (the allowances: ``"auto"`` plans for PX4 with ``connect``, as given for
        simlink; :func:`planned_scenario`).
    site_params : set the plan's ``mission.params`` (the fence ceiling GF_MAX_VER_DIST and
        RTL_RETURN_ALT, :mod:`mission.export.siteparams`) before arming, in either mode
        (``mission fly --no-params``: False); the plan's geofence and rally points go up in
        either mode too (:mod:`mission.fly.sitesetup`).
    progress : planning progress (``StageEvent``s); on_flight : flight progress updates.

    Raises
    ------
    ScenarioError : a bad scenario or argument (before anything is planned or written).
    PlanningError : no verified plan; LinkError : the vehicle did not answer.
    """
    sim = connect is None
    params = check_target(connect=connect, speed=speed, mode=mode, sim=sim,
                          vehicle_params=vehicle_params)
    sc = scenario if isinstance(scenario, Scenario) else Scenario.from_file(scenario)
    config = fly_config(sc, sim=sim, speed=speed, rate_hz=rate_hz,
                        home_tolerance_m=home_tolerance_m, tracking_limit_m=tracking_limit_m,
                        battery_endurance_s=battery_endurance_s, lead_s=lead_s, drag_ff=drag_ff)
    planned = planned_scenario(sc, sim=sim, tracking_allowance_m=tracking_allowance_m,
                               tilt_allowance_deg=tilt_allowance_deg)
    result = plan_for_flight(planned, out, yaw=yaw, progress=progress)
    _record, report = fly_plan(sc, result, out, config, connect=connect, speed=speed,
                               mode=mode, vehicle_params=params, site_params=site_params,
                               on_flight=on_flight)
    return report


def check_target(*, connect: str | None, speed: float | None, mode: str, sim: bool,
                 vehicle_params: str | Path | None = None) -> list[Param]:
    """Check where and how to fly before anything is planned; return the parameters to upload
    (read from ``vehicle_params``, a QGroundControl .params file)."""
    if speed is not None and not (0.05 <= speed <= 1000):
        # slower than 1/20 real time looks like a stalled simulator (no step within 5 s)
        raise ScenarioError.at("", "--speed", speed, "must be in [0.05, 1000]")
    if mode not in MODES:
        raise ScenarioError.at("", "--mode", mode, f"must be one of {', '.join(MODES)}")
    if not sim:
        parse_url(connect or DEFAULT_URL)  # a bad URL fails before anything is planned
    return read_params(vehicle_params) if vehicle_params else []


def fly_config(scenario: Scenario, *, sim: bool, speed: float | None, rate_hz: float = 50.0,
               home_tolerance_m: float = 3.0, tracking_limit_m: float = 2.0,
               battery_endurance_s: float = 1200.0, lead_s: float = 0.0,
               drag_ff: str = "auto") -> FlyConfig:
    """The flight's settings. ``drag_ff``: add the scenario's ``vehicle.drag_per_mass_1_s`` x
    velocity to the acceleration feed-forward; ``auto`` is on for a real autopilot (PX4's
    position controller has no drag model), off for simlink (its controller adds its own,
    ``simlink/control/gains.py``)."""
    on = drag_ff == "on" or (drag_ff == "auto" and not sim)
    return FlyConfig(rate_hz=rate_hz, home_tolerance_m=home_tolerance_m,
                     tracking_limit_m=tracking_limit_m,
                     full_battery_endurance_s=battery_endurance_s, lead_s=lead_s,
                     drag_ff_1_s=float(scenario.vehicle.drag_per_mass_1_s) if on else 0.0,
                     trim_streams=not sim and (speed or 1.0) > 1.0)


def plan_for_flight(planned: Scenario, out: str | Path, *, yaw: str = "travel",
                    progress: ProgressFn | None = None) -> PlanResult:
    """Plan ``planned`` (the scenario with the vehicle's allowances, :func:`planned_scenario`)
    and write its outputs into ``out``, the figures drawn in a second process while the stages
    run."""
    out = Path(out)
    check_replaceable(out, "report.json")  # before planning, not after
    with FigureWorker(DEFAULT_RATE_HZ) as figures:
        result = plan(planned, yaw=yaw, progress=progress, stages=figures)
        if result.trajectory is None:
            raise MissionError("this build has no timing stage: nothing to fly")
        try:
            write_outputs(result, out, figures=True, figure_worker=figures)
        except OSError as e:
            raise MissionError(f"--out {str(out)!r}: cannot write the outputs: {e}") from e
    return result


def fly_plan(scenario: Scenario, result: PlanResult, out: str | Path, config: FlyConfig, *,
             connect: str | None = None, speed: float | None = None, mode: str = "offboard",
             vehicle_params: Sequence[Param] = (), site_params: bool = True,
             on_flight: FlightProgress | None = None) -> tuple[FlightRecord, FlightReport]:
    """Fly the planned ``result`` (of ``scenario``, which the flight is judged against) and
    write ``out/flight/``; return the client's record and the report. On any error nothing
    half-written stays in a ``flight/`` this call created. Before arming, in either mode, the
    plan's site parameters (``site_params``: the fence ceiling and RTL_RETURN_ALT, as in
    ``mission.params``) are set before ``vehicle_params`` (which may override them), and the
    plan's geofence and rally items are uploaded and verified (:mod:`mission.fly.sitesetup`)."""
    out = Path(out)
    traj = result.trajectory
    # before arming, in either mode: the plan's fence ceiling and return height
    # (mission.params, unless --no-params), then --vehicle-params; its geofence and rally
    # points (and in Mission mode its mission); a plan outside that fence is refused here
    setup = SiteSetup(getattr(result, "qgc_plan", None),
                      ALL_TYPES if mode == "mission" else SAFETY_TYPES,
                      _site_params(result) if site_params else [], list(vehicle_params))
    t_check = np.append(np.arange(0.0, float(traj.duration_s), FENCE_CHECK_DT_S),
                        float(traj.duration_s))
    setup.check_inside(scenario.origin, t_check, traj.sample_many(t_check).pos_enu_m)
    sim = _sim_vehicle(scenario, speed) if connect is None else None
    url = sim.url if sim else connect
    clock = sim.clock if sim else VehicleClock(speed or 1.0)
    progress = _chain(sim.observe if sim else None, on_flight)
    flight_dir = out / "flight"
    fresh_dir = not flight_dir.exists()
    flight_dir.mkdir(parents=True, exist_ok=True)
    tlog = TlogWriter(flight_dir / "session.tlog")
    conn = None
    t_wall = time.perf_counter()
    try:
        conn = open_connection(url)
        link = VehicleLink(conn, tlog=tlog, clock=clock)
        if mode == "mission":
            flight = MissionFlight(link, scenario, traj, result, clock, config, progress)
        else:
            flight = OffboardFlight(link, scenario, traj, clock, config, progress)
        flight.setup = setup
        record = flight.run()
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
        tlog.close(keep=False)
        if fresh_dir:
            with contextlib.suppress(OSError):
                flight_dir.rmdir()  # nothing half-written stays behind
        if isinstance(e, LinkError) and sim is None and not isinstance(e, ParamRefusedError):
            raise LinkError(f"{e} ({url}; no vehicle? --sim flies the built-in simulator)"
                            ) from e
        raise
    finally:
        if conn is not None:
            conn.close()
        if sim is not None:
            sim.close()
    tlog.close()
    report = write_flight(flight_dir, record, scenario, traj, sim_facts=facts,
                          wall_time_s=time.perf_counter() - t_wall, mode=mode)
    return record, report


def _site_params(result: PlanResult) -> list[Param]:
    """GF_MAX_VER_DIST and RTL_RETURN_ALT of the planned result (what ``mission.params`` holds)."""
    from mission.export.siteparams import site_params

    return site_params(result.scenario, result.path_enu_m).params()


def observe_vehicle(link: VehicleLink, clock: Clock, record: FlightRecord, config: FlyConfig
                    ) -> dict[str, Any]:
    """What the vehicle did afterwards, from its own messages. After an abort that handed the
    vehicle to its failsafe (it left OFFBOARD, or the stream stopped) watch it, bounded, until
    it reports itself landed and disarmed; never after Ctrl-C (Hold waits for the pilot)."""
    st = link.state
    failsafe = record.outcome is Outcome.ABORTED and "left OFFBOARD" in record.reason
    t = clock.now_s()
    end = t + config.land_timeout_s + 30.0
    while failsafe and t < end and (st.armed or st.landed_state not in (
            MavLandedState.UNDEFINED, None, MavLandedState.ON_GROUND)):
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
            "landed": st.landed_state == MavLandedState.ON_GROUND, "landed_state": st.landed_state,
            "failsafes": fs, "crash": st.crash_text or None,
            "source": "the vehicle's own messages (HEARTBEAT, EXTENDED_SYS_STATE, STATUSTEXT)"}


PX4_TRACKING_ALLOWANCE_M = 0.5
"""``tracking_allowance_m="auto"`` on a real autopilot [m]: PX4 SITL (SIH, paper airframe) flew
up to 0.65 m off the straight legs in Mission mode and 1.0-1.6 m max off the timed trajectory in
OFFBOARD where the plan kept 1.07-1.2 m; planned 0.5 m wider, the substation's flown clearance
was >= 1.2 m in Mission mode (target: safety 1 m - 0.3 m), docs/px4.md."""

PX4_TILT_ALLOWANCE_DEG = 3.0
"""``tilt_allowance_deg="auto"`` on a real autopilot [deg]: PX4 SITL (SIH, paper airframe, 2
flights each) flew the substation planned for 17 deg at 19.7-21.3 deg, for 15 at 20.0-20.1, for
14 at 18.2-18.7, for 12 at 14.8-15.0 (small: 18.3-21.6 at 17, 17.7-18.8 at 14): its feedback on
0.4-0.5 m of tracking error adds 3-5 deg to what the plan asks; 14 deg costs +5-6 % flight
time (docs/px4.md)."""

MIN_PLANNED_TILT_DEG = 5.0
"""Least tilt budget a tilt allowance may leave [deg]."""

COVERAGE_MARGIN_MAX = 0.6
"""Most ``planner.coverage_margin`` an allowance raises it to (aim within 40 % of a radius)."""


def planned_scenario(scenario: Scenario, *, sim: bool,
                     tracking_allowance_m: float | str = "auto",
                     tilt_allowance_deg: float | str = "auto") -> Scenario:
    """The scenario to plan for this vehicle: ``scenario`` with the tracking and tilt
    allowances (``"auto"``: PX4's measured values for a real autopilot, 0 for simlink, which
    tracks within 0.07 m). A bad allowance is a ScenarioError naming the option."""
    tracking = _allowance_value("--tracking-allowance-m", tracking_allowance_m,
                                0.0 if sim else PX4_TRACKING_ALLOWANCE_M, "a number in [0, 5]")
    tilt = _allowance_value("--tilt-allowance-deg", tilt_allowance_deg,
                            0.0 if sim else PX4_TILT_ALLOWANCE_DEG, "a number >= 0")
    return with_tilt_allowance(with_allowance(scenario, tracking), tilt)


def _allowance_value(option: str, value: float | str, auto: float, expected: str) -> float:
    if value == "auto":
        return auto
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ScenarioError.at("", option, value, f"must be {expected} or 'auto'") from None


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


def _chain(*fns: FlightProgress | None) -> FlightProgress | None:
    live = [f for f in fns if f is not None]
    if not live:
        return None

    def progress(info: FlightUpdate) -> None:
        for f in live:
            f(info)
    return progress


def _sim_vehicle(scenario: Scenario, speed: float | None) -> SimVehicle:
    """simlink in this process (imported only here: a real vehicle never loads simlink)."""
    from simlink.harness import inprocess

    return inprocess.SimVehicle(scenario, speed)
