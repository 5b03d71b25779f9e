"""The flight report: what actually happened, from the telemetry the client received.

``DIR/flight/flight.json`` (outcome and reason, planned vs flown duration, tracking error
against the plan at the same time, tilt, speed and acceleration flown, minimum clearance as
flown against the exact obstacle geometry (prisms in a 3-D scenario), each POI's closest approach
as flown (in 3-D, to its sphere), photos, energy,
setpoint rate), ``trajectory.png`` (planned green, flown blue over the map, as the paper's
Fig. 5) and ``states.png`` (attitude, velocities, positions, planned vs flown, as its Fig. 7,
drawn by :mod:`mission.plots.states`). ``session.tlog`` is written by the link itself.
:func:`write_flight` returns the typed :class:`mission.fly.report.FlightReport`; the figures are
also returned as matplotlib Figures (:func:`trajectory_figure`, :func:`states_figure`).

Frames: telemetry is the vehicle's local NED; it is mapped back into the scenario's ENU frame
with the flight's offset (``record.offset_ned_m``) through :mod:`mission.core.frames`.
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.core.atomic import write_text_atomic
from mission.core.frames import ned_to_enu, yaw_ned_to_enu
from mission.core.geometry import clearance
from mission.core.prisms import prism_clearance
from mission.fly.missionfly import MissionRecord
from mission.fly.offboard import FlightRecord, Outcome
from mission.fly.report import FlightReport
from mission.mavlink.vocabulary import MavLandedState
from mission.scenario.model import Scenario, VehicleLimits
from mission.scenario.ranges import AIRFRAME_RADIUS_M
from mission.smooth.verify import densify

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from mission.fly.vehicle import Home
    from mission.timing.trajectory import Trajectory

log = logging.getLogger(__name__)
_FLOWN_COLOR = "#1f5fbf"
_PLANNED_COLOR = "#2ca02c"
STATES_RATE_HZ = 20.0  # the planned curves of states.png are sampled at this rate


def flown_track(record: FlightRecord) -> dict[str, np.ndarray]:
    """Telemetry in the scenario frame: ``t_s (N,)`` plan time (0 = first trajectory
    setpoint), ``pos_enu_m, vel_enu_m_s (N, 3)``; attitude ``att_t_s (M,)``, ``euler_rad (M, 3)``
    (roll, pitch, yaw ENU). A Mission-mode flight's heights are above the home PX4 flew each
    item from (:func:`_home_shift_ned_m`)."""
    arr = record.link.telemetry.arrays()
    t0 = record.t_stream_start_s or 0.0
    pos, att = arr["pos"], arr["att"]
    ned = pos[:, 1:4] - record.offset_ned_m
    if isinstance(record, MissionRecord):  # PX4 flies the items' heights above today's home
        ned[:, 2] -= _home_shift_ned_m(record, pos[:, 0])
    out = {"t_s": pos[:, 0] - t0,
           "pos_enu_m": ned_to_enu(ned).reshape(-1, 3),
           "vel_enu_m_s": ned_to_enu(pos[:, 4:7]).reshape(-1, 3),
           "att_t_s": att[:, 0] - t0,
           "euler_rad": np.column_stack([att[:, 1], att[:, 2],
                                         np.asarray(yaw_ned_to_enu(att[:, 3])).reshape(-1)])
           if len(att) else np.zeros((0, 3))}
    return out


def build_report(record: FlightRecord, scenario: Scenario, trajectory: Trajectory, *,
                 sim_facts: dict[str, Any] | None = None, wall_time_s: float | None = None,
                 mode: str = "offboard") -> dict[str, Any]:
    """The numbers of ``flight.json`` (JSON-safe: no NaN)."""
    tr = flown_track(record)
    dur = float(trajectory.duration_s)
    t0, t1 = record.t_stream_start_s, record.t_stream_end_s
    flown_s = (t1 - t0) if (t0 is not None and t1 is not None) else 0.0
    t, pos = tr["t_s"], tr["pos_enu_m"]
    horizon = flown_s if mode == "mission" else min(dur, flown_s)
    # tracking: the part streamed on the vehicle's time (after the takeoff wait)
    t_from = float(record.t_path_plan_s or 0.0) if mode != "mission" else 0.0
    during = (t >= t_from) & (t <= horizon + 1e-6) if t0 is not None else t < -1e9
    t_takeoff = record.t_takeoff_s
    t_first = (t_takeoff - t0) if (t_takeoff is not None and t0 is not None) else 0.0
    rep: dict[str, Any] = {
        "scenario": scenario.name, "mode": mode, "outcome": record.outcome.value,
        "reason": record.reason, "planned_duration_s": round(dur, 3),
        "flown_duration_s": round(float(flown_s), 3), "final_mode": record.final_mode,
        "phases": [{"t_s": round(tp, 3), "phase": p} for tp, p in record.phases],
        "telemetry_samples": int(len(t)),
        "takeoff_wait_s": _r(record.takeoff_wait_s, 3),
        "tracked_from_t_s": _r(t_from, 3),
        "touchdown_from_t_s": (_r(record.touchdown_from_t_s, 3)
                               if record.touchdown_from_t_s is not None else None),
    }
    if record.arm_attempts:
        rep["arm_attempts"] = [{"t_s": _r(ta, 2), "result": res, "text": txt}
                               for ta, res, txt in record.arm_attempts]
    if record.vehicle_setup:  # what went up before arming (mission.fly.sitesetup)
        rep["vehicle_setup"] = record.vehicle_setup
    tracking: dict[str, Any] = {"rmse_m": None, "max_m": None}
    if mode == "mission" and during.any():  # PX4 times the path itself: distance to it
        ref = np.asarray(trajectory.sample_many(np.arange(0.0, dur, 0.02)).pos_enu_m)
        err = np.array([np.min(np.linalg.norm(ref - p, axis=1)) for p in pos[during]])
        k = int(np.argmax(err))
        tracking = {"measure": "distance to the planned path (not time-synchronised)",
                    "rmse_m": _r(np.sqrt(np.mean(err ** 2)), 4), "max_m": _r(err[k], 4),
                    "max_at_t_s": _r(t[during][k], 2),
                    "max_at_m": [_r(x, 2) for x in pos[during][k]],
                    "samples": int(during.sum())}
    elif during.any():
        planned = np.asarray(trajectory.sample_many(t[during]).pos_enu_m, dtype=float)
        err = np.linalg.norm(pos[during] - planned, axis=1)
        k = int(np.argmax(err))
        tracking = {"rmse_m": _r(np.sqrt(np.mean(err ** 2)), 4), "max_m": _r(err[k], 4),
                    "max_at_t_s": _r(t[during][k], 2),
                    "max_at_m": [_r(x, 2) for x in pos[during][k]],
                    "samples": int(during.sum())}
        tracking.update(_lag(trajectory, t[during], pos[during]))
    rep["tracking"] = tracking
    # flown extremes while airborne on the plan (from the first setpoint on)
    fl = t >= t_first - 1e-6 if t0 is not None else np.zeros(len(t), bool)
    vel = tr["vel_enu_m_s"][fl]
    rep["max_speed_m_s"] = _r(np.max(np.linalg.norm(vel, axis=1)), 3) if len(vel) else 0.0
    rep["max_accel_m_s2"] = _max_accel(t[fl], vel)
    at = tr["att_t_s"] >= t_first - 1e-6 if t0 is not None else np.zeros(len(tr["att_t_s"]), bool)
    eul = tr["euler_rad"][at]
    tilt = np.degrees(np.arccos(np.clip(np.cos(eul[:, 0]) * np.cos(eul[:, 1]), -1, 1))) \
        if len(eul) else np.zeros(0)
    rep["max_tilt_deg"] = _r(tilt.max(), 2) if len(tilt) else 0.0
    rep["min_clearance"] = flown_clearance(scenario, pos[fl])
    rep["coverage"] = _coverage(scenario, pos[fl & (t <= horizon + 1e-6)])
    rep["landing"] = _landing(scenario, record, pos)
    rep["home"] = _home(scenario, record)
    facts = sim_facts or {}
    energy = record.link.telemetry.arrays()["energy"]
    rep["energy_used_j"] = facts.get("energy_used_j",
                                     _r(energy[-1, 1] - energy[0, 1], 1) if len(energy) > 1
                                     else None)
    rep["photos"] = facts.get("photos") if mode == "mission" else 0
    mission_facts = record.mission if isinstance(record, MissionRecord) else None
    if mode == "mission" and mission_facts and mission_facts["photos"]["source"] != "none":
        # photos as the vehicle reported them
        rep["photos"] = mission_facts["photos"]["count"]
    if mode == "mission" and mission_facts:
        rep["mission"] = mission_facts
    rep["setpoints"] = record.timing.summary()
    st = record.link.state
    rep["mission_items_reached"] = list(st.mission_reached)
    rep["status_texts"] = [{"t_s": _r(tt, 2), "severity": s, "text": x}
                           for tt, s, x in st.texts[-50:]]
    rep["link"] = {"messages_in": record.link.messages_in,
                   "messages_out": record.link.messages_out}
    if sim_facts is not None:
        rep["vehicle_after"] = sim_facts
    if wall_time_s is not None:
        rep["wall_time_s"] = _r(wall_time_s, 2)
    if rep["min_clearance"].get("collision") and record.outcome is Outcome.COMPLETED:
        rep["outcome"], rep["reason"] = Outcome.CRASHED.value, "flown track touched an obstacle"
    return rep


def write_flight(flight_dir: str | Path, record: FlightRecord, scenario: Scenario,
                 trajectory: Trajectory, *, figures: bool = True, **kw: Any) -> FlightReport:
    """Write ``flight.json`` and the figures into ``flight_dir``; return the report."""
    d = Path(flight_dir)
    d.mkdir(parents=True, exist_ok=True)
    rep = FlightReport.from_dict(build_report(record, scenario, trajectory, **kw))
    if figures:
        try:
            plot_trajectory(scenario, trajectory, record, d / "trajectory.png")
            plot_flight_states(trajectory, record, d / "states.png", scenario.name,
                               vehicle=scenario.vehicle)
        except (ValueError, RuntimeError, OSError) as e:  # the numbers matter more
            log.warning("flight figures not written: %s", e)
    write_text_atomic(d / "flight.json", rep.to_json())
    return rep


def trajectory_figure(scenario: Scenario, trajectory: Trajectory, record: FlightRecord
                      ) -> Figure:
    """The planned track (green) and the flown one (blue) over the map (``trajectory.png``)."""
    # lazy: matplotlib (about a second) only when a report is drawn, not with the CLI
    from matplotlib.lines import Line2D

    from mission.plots.figures import _base, _finish, _legend_handles

    tr = flown_track(record)
    t = np.arange(0.0, trajectory.duration_s, 0.05)
    planned = np.asarray(trajectory.sample_many(t).pos_enu_m)
    fig, ax = _base(scenario, f"planned vs flown ({record.outcome.value})")
    ax.plot(planned[:, 0], planned[:, 1], color=_PLANNED_COLOR, lw=2.2, zorder=4)
    fl = tr["pos_enu_m"][tr["t_s"] >= 0.0] if record.t_stream_start_s is not None else \
        tr["pos_enu_m"]
    if len(fl):
        ax.plot(fl[:, 0], fl[:, 1], color=_FLOWN_COLOR, lw=1.0, zorder=5)
    extra = [Line2D([], [], color=_PLANNED_COLOR, lw=2.2, label="planned"),
             Line2D([], [], color=_FLOWN_COLOR, lw=1.0, label="flown")]
    return _finish(fig, ax, _legend_handles(scenario, extra))


def plot_trajectory(scenario: Scenario, trajectory: Trajectory, record: FlightRecord,
                    path: Path) -> None:
    """Write :func:`trajectory_figure` to ``path`` (``trajectory.png``)."""
    from mission.plots.figures import png_bytes

    tmp = Path(path).with_name(f".tmp-{Path(path).name}")
    tmp.write_bytes(png_bytes(trajectory_figure(scenario, trajectory, record)))
    os.replace(tmp, path)


def states_figure(trajectory: Trajectory, record: FlightRecord, title: str = "", *,
                  vehicle: VehicleLimits | None = None) -> Figure | None:
    """Roll/pitch/yaw, velocities and positions, planned vs flown (the paper's Fig. 7;
    ``states.png``; :mod:`mission.plots.states`); None with fewer than two telemetry samples.
    The planned roll and pitch are the plan's own: its acceleration against the drag of
    ``vehicle`` (the scenario's limits; default ``VehicleLimits()``)."""
    from mission.plots.states import Flown
    from mission.plots.states import states_figure as draw

    tr = flown_track(record)
    t = tr["t_s"]
    if len(t) < 2 or len(tr["att_t_s"]) < 2:
        return None
    eul = np.column_stack([np.interp(t, tr["att_t_s"], np.unwrap(tr["euler_rad"][:, i]))
                           for i in range(3)])
    flown = Flown(t, tr["pos_enu_m"], tr["vel_enu_m_s"], eul)
    planned = trajectory.sample_many(
        np.arange(0.0, float(trajectory.duration_s) + 1e-9, 1.0 / STATES_RATE_HZ))
    k = (vehicle or VehicleLimits()).drag_per_mass_1_s  # the planner's drag: horizontal only
    return draw(flown, planned, title=title, drag_per_mass_1_s=(k, k, 0.0))


def plot_flight_states(trajectory: Trajectory, record: FlightRecord, path: Path, title: str,
                       *, vehicle: VehicleLimits | None = None) -> None:
    """Write :func:`states_figure` to ``path`` (``states.png``), if there is one."""
    from mission.plots.figures import png_bytes

    fig = states_figure(trajectory, record, title, vehicle=vehicle)
    if fig is not None:
        tmp = Path(path).with_name(f".tmp-{Path(path).name}")
        tmp.write_bytes(png_bytes(fig))
        os.replace(tmp, path)


def flown_clearance(scenario: Scenario, pos_enu_m: np.ndarray) -> dict[str, Any]:
    """``min_clearance`` of ``flight.json``: the least distance of the flown centre track (N, 3)
    ENU to the exact obstacles (densified to 5 cm), which obstacle and where; ``collision`` where
    it is below the airframe's radius (simlink's rule) or undefined (NaN: never "far away").

    In a 3-D scenario (``Scenario.is_3d``) the obstacles are prisms and ``at_m`` is [x, y, z];
    in the 2-D case the footprints, measured in the plane as before (``at_m`` [x, y]): the same
    distances, since an unbounded prism's distance does not depend on the height."""
    radius = AIRFRAME_RADIUS_M
    if len(pos_enu_m) == 0 or not scenario.obstacles:
        return {"distance_m": None, "obstacle": None, "collision": False,
                "airframe_radius_m": radius}
    xy = _track(scenario, pos_enu_m)
    c = (prism_clearance(scenario.obstacles, xy) if scenario.is_3d
         else clearance(scenario.obstacles, xy))
    k = int(np.argmin(c.distance_m))  # the first NaN if there is one
    d = float(c.distance_m[k])
    out = {"distance_m": _r(d, 3), "obstacle": scenario.obstacles[int(c.obstacle_index[k])].id,
           "at_m": [_r(x, 2) for x in xy[k]], "collision": not d >= radius,
           "airframe_radius_m": radius}
    if np.isnan(d):
        out["undefined"] = "distance is NaN (a degenerate obstacle): counted as a collision"
    return out


def _lag(trajectory: Trajectory, t: np.ndarray, pos: np.ndarray) -> dict[str, Any]:
    """How far the flown track lags the plan: the shift (0 to 0.6 s) that minimises the RMSE
    of ``pos(t)`` against ``plan(t - lag)``, and that RMSE: what ``--lead-s`` would buy."""
    best = (math.inf, 0.0)
    for lag in np.arange(0.0, 0.61, 0.02):
        ref = np.asarray(trajectory.sample_many(np.clip(t - lag, 0.0, None)).pos_enu_m)
        best = min(best, (float(np.sqrt(np.mean(np.sum((pos - ref) ** 2, axis=1)))), lag))
    return {"lag_s": _r(best[1], 2), "rmse_at_lag_m": _r(best[0], 4)}


def _landing(scenario: Scenario, record: FlightRecord, pos_enu_m: np.ndarray
             ) -> dict[str, Any]:
    """Where the vehicle touched down against the scenario end, and whether it reported itself
    landed (MAV_LANDED_STATE ON_GROUND) and disarmed. Touch-down: the first estimate after the
    final descent began (phase ``touchdown``, else the end of the stream) within 0.15 m of the
    lowest point and no longer descending (< 0.1 m/s); PX4 says ON_GROUND 1-2 s later, and in
    between its estimate of a vehicle standing on the ground drifts by decimetres (GPS): that
    later point is reported too."""
    st = record.link.state
    out: dict[str, Any] = {"landed_state": st.landed_state, "armed": bool(st.armed)}
    if not len(pos_enu_m):
        return out
    end = np.asarray(scenario.end_m, dtype=float)
    tel = record.link.telemetry.arrays()["pos"]
    t0 = record.t_stream_start_s or 0.0
    last = pos_enu_m[-1]
    landed = [tl for tl, ls in st.landed_changes if ls == MavLandedState.ON_GROUND]
    t_on = landed[-1] if landed and t0 < landed[-1] else None
    if t_on is not None and len(tel) == len(pos_enu_m):
        on = pos_enu_m[int(np.argmin(np.abs(tel[:, 0] - t_on)))]
        out["landed_at_t_s"] = _r(t_on - t0, 2)
        out["on_ground_at_m"] = [_r(x, 2) for x in on]
        out["on_ground_distance_to_end_m"] = _r(np.hypot(*(on[:2] - end)), 3)
        last = on
        t_desc = next((tp for tp, ph in record.phases if ph == "touchdown"),
                      record.t_stream_end_s)
        win = (tel[:, 0] > t_desc) & (tel[:, 0] <= t_on) if t_desc is not None else None
        if win is not None and win.any():
            low = float(tel[win, 3].max())  # NED z: the lowest point before ON_GROUND
            k = np.flatnonzero(win & (tel[:, 3] >= low - 0.15)
                               & (tel[:, 6] < 0.1))  # near the ground, no longer descending
            if len(k):
                last = pos_enu_m[k[0]]
                out["touchdown_at_t_s"] = _r(tel[k[0], 0] - t0, 2)
    out.update({"at_m": [_r(x, 2) for x in last],
                "distance_to_end_m": _r(np.hypot(*(last[:2] - end)), 3)})
    home = _start_home(record)
    if home is not None:  # where Return lands: the vehicle's own idea of the start
        out["distance_to_home_m"] = _r(np.hypot(*(last[:2] - _home_enu(record, home)[:2])), 3)
    return out


def _began_s(record: FlightRecord) -> float:
    """Flight-clock time the flight's stream began (-inf: it never did)."""
    return record.t_stream_start_s if record.t_stream_start_s is not None else -math.inf


def _start_home(record: FlightRecord) -> Home | None:
    """The vehicle's home when the flight began, else the first it reported (None: never)."""
    changes = record.link.state.home_changes
    before = [h for t, h in changes if t <= _began_s(record)]
    return before[-1] if before else (changes[0][1] if changes else record.link.state.home)


def _home_shift_ned_m(record: FlightRecord, t_s: np.ndarray) -> np.ndarray:
    """How far [m, NED down] the vehicle's home had moved since the flight began at each
    flight-clock time ``t_s``: PX4 corrects home's altitude in the air (against GNSS; 1-2 m
    steps on SITL) and flies a Mission item's height above the home of the moment, so its
    height above the scenario's ground is its height above that home. Moves to a new home
    (PX4 sets one where it lands) do not count."""
    start = _start_home(record)
    t_s = np.asarray(t_s)
    shift = np.zeros(len(t_s))
    if start is None:
        return shift
    began = _began_s(record)
    for t, h in record.link.state.home_changes:  # in time order: each holds from its arrival
        if (h.lat_deg, h.lon_deg) == (start.lat_deg, start.lon_deg):
            shift[t_s >= t] = h.local_ned_m[2] - start.local_ned_m[2] if t > began else 0.0
    return shift


def _home_enu(record: FlightRecord, home: Home) -> np.ndarray:
    """``home`` in the scenario frame (ENU, m)."""
    return ned_to_enu(np.asarray(home.local_ned_m, dtype=float) - record.offset_ned_m)


def _home(scenario: Scenario, record: FlightRecord) -> dict[str, Any] | None:
    """The vehicle's home when the flight began: how far from the scenario start the vehicle
    put it (its position estimate at arming; Return lands there), and how it moved home's
    altitude in the air (PX4's in-air correction against GNSS; items "above home" and the fence
    ceiling move with it): the number of changes, the largest step, and the range about the
    altitude at the start, until the vehicle landed or set a new home elsewhere (PX4 does where
    it lands)."""
    home = _start_home(record)
    if home is None:
        return None
    st = record.link.state
    t0 = _began_s(record)
    landed = [tl for tl, ls in st.landed_changes if ls == MavLandedState.ON_GROUND and tl > t0]
    t_end = landed[0] if landed else math.inf
    alts = [home.alt_amsl_m]
    for t, h in st.home_changes:
        if t <= t0 or t > t_end:
            continue
        if (h.lat_deg, h.lon_deg) != (home.lat_deg, home.lon_deg):
            break  # a new home, not a correction
        if h.alt_amsl_m != alts[-1]:
            alts.append(h.alt_amsl_m)
    a = np.asarray(alts, dtype=float)
    steps = np.abs(np.diff(a))
    start = np.asarray(scenario.start_m, dtype=float)[:2]
    return {"from_start_m": _r(np.hypot(*(_home_enu(record, home)[:2] - start)), 3),
            "alt_amsl_m": _r(home.alt_amsl_m, 3),
            "alt_changes_in_flight": len(steps),
            "largest_alt_step_m": _r(steps.max(), 3) if len(steps) else 0.0,
            "alt_range_m": [_r(a.min() - a[0], 3), _r(a.max() - a[0], 3)]}


def _track(scenario: Scenario, pos_enu_m: np.ndarray) -> np.ndarray:
    """The flown track densified to 5 cm: (N', 3) in a 3-D scenario, (N', 2) in the 2-D case."""
    dims = 3 if scenario.is_3d else 2
    p = np.asarray(pos_enu_m, dtype=float)[:, :dims]
    return densify(p, 0.05) if len(p) > 1 else p


def _coverage(scenario: Scenario, pos_enu_m: np.ndarray) -> dict[str, Any]:
    """Each POI's closest approach as flown: within its sphere (``poi_xyz_m``) in a 3-D
    scenario, its disc in the plane in the 2-D case (as before)."""
    ids, radii = scenario.poi_ids, np.asarray(scenario.poi_radii_m, dtype=float)
    poi = scenario.poi_xyz_m if scenario.is_3d else scenario.poi_xy_m
    per: dict[str, Any] = {}
    if len(pos_enu_m) == 0:
        return {"covered": 0, "total": len(ids), "all_covered": False, "pois": per}
    xy = _track(scenario, pos_enu_m)
    for pid, p, r in zip(ids, poi, radii, strict=True):
        d = np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])
        if len(p) > 2:
            d = np.hypot(d, xy[:, 2] - p[2])
        k = int(np.argmin(d))
        per[pid] = {"closest_m": _r(d[k], 3), "radius_m": _r(r, 3), "covered": bool(d[k] <= r),
                    "at_m": [_r(x, 2) for x in xy[k]]}
    n = sum(v["covered"] for v in per.values())
    return {"covered": n, "total": len(ids), "all_covered": n == len(ids), "pois": per}


def _max_accel(t: np.ndarray, vel: np.ndarray) -> float:
    if len(t) < 3:
        return 0.0
    keep = np.concatenate([[True], np.diff(t) > 1e-4])
    t, vel = t[keep], vel[keep]
    if len(t) < 3:
        return 0.0
    acc = np.gradient(vel, t, axis=0)
    return _r(np.max(np.linalg.norm(acc, axis=1)), 3)


def _r(x: Any, nd: int) -> float | None:
    v = float(x)
    return round(v, nd) if np.isfinite(v) else None
