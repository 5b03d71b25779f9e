"""The conformance rows: one observable behaviour each, how simlink's value is compared with
PX4's, and the reason for every known difference.

:func:`flatten` turns the nested observations of :func:`conformance_targets.observe` into
``{row name: value}``; :func:`compare` says whether two values of a row are "the same" within
the row's stated tolerance; :func:`rows` pairs a simlink and a PX4 observation.

Tolerances (stated in ``docs/conformance.md`` too):

- durations (``*_s``): ``max(0.5 s, 20 %)`` of PX4's value, in the vehicle's time; those
  that vary from run to run on PX4 itself (:data:`PX4_RANGES`): inside PX4's measured range;
- altitudes and distances (``*_m``): 1.0 m;
- stream rates (``*.rates_hz.*``): ``max(0.3 Hz, 15 %)`` (a 1 Hz stream counted over 4 s
  reads 0.75-1.25); a stream is sent by both or by neither;
- parameters: the same type, and the value within 1e-4 (relative);
- everything else (ACK results, modes, frames, sequences, sets): exactly equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: rows that are observations only, listed but not compared (they cannot be "the same", or PX4
#: itself answers differently from run to run: its first ARM after boot is refused or not)
INFO_ONLY = (
    "ground.param_count", "ground.params.MAV_SYS_ID", "api.total_hz", "gcs.total_hz",
    "api.messages", "gcs.messages", "flight.flight_texts", "qgc_mission.texts",
    "qgc_mission.reached_seqs", "qgc_mission.current_seqs", "ground.autopilot_capabilities",
    "api.extra_messages", "gcs.extra_messages", "at_speed.attitude_hz",
    "arming.first_refusal_texts", "arming.first_arm_refusal",
    "arming.prearm_bit_while_refused", "geofence.breach_texts", "geofence.stopped_dist_from_home_m",
    # PX4 landed within the session's bound in some runs and not in others (2026-12-18): after
    # the Land command it re-applies the geofence Hold in some runs (still outside the fence;
    # modes [Land, Hold], measured 2026-12-20), in others it lands ([Land, Offboard (disarmed)])
    "geofence.landed_after", "geofence.modes_land",
    # where the uploaded fence's breach was said and where the vehicle stopped (m past the
    # edge): PX4 said it 0.1-1.0 m past, overshot to 3.3-5.6 m and came back to 0.4-1.6 m (its
    # Hold repositions inside its braking point; 5 runs, 2026-12-21); simlink says it at the
    # edge and holds where it brakes to a stop (2.7-3.7 m past)
    "fence.text_past_edge_m", "fence.max_past_edge_m", "fence.stopped_past_edge_m",
)

#: durations that vary from run to run on PX4 itself: "the same" means inside PX4's range
#: measured over four runs on 2026-12-17 (speed factor 5), min-max widened by about a third each
#: way after a fifth run's land detector took 1.4 s against 2.2-7.1 s before; the flight's three
#: re-measured in 20 runs on 2026-12-21 with SIH's range finder off, as the PX4 tier runs it
#: (mission.fly.px4_sitl.SIH_NO_RANGE_FINDER; "with it": the ranges before)
PX4_RANGES: dict[str, tuple[float, float]] = {
    "arming.time_to_armable_s": (2.0, 9.0),           # measured 3.8-5.1 s
    "flight.liftoff_after_takeoff_s": (1.5, 5.5),     # 3.6-4.53 s (2.23-3.86 with it)
    "flight.climb_0p3_to_4p5_s": (2.5, 7.5),          # 2.9-4.87 s (3.38-6.86 with it)
    "flight.land_detect_s": (0.5, 9.0),               # 0.86-4.42 s (1.4-7.1 with it)
    "flight.auto_disarm_after_landed_s": (1.2, 3.5),  # 1.9-2.57 s (COM_DISARM_LAND 2 s)
    "flight.offboard_loss_failsafe_s": (4.5, 6.5),    # 5.04-5.82 s (COM_OF_LOSS_T 5 s at x5)
    "qgc_mission.duration_s": (45.0, 90.0),           # 54.9-73.8 s
    "flight.rtl_max_height_m": (10.5, 13.5),          # 11.1-12.8 m (RTL_RETURN_ALT 12 m)
    "flight.rtl_final_dist_m": (0.0, 2.0),            # 0.3-1.2 m from where it armed
}

_NO_FILES = ("simlink has no file system: ListDirectory answers EOF (an empty directory) where "
             "PX4 lists its own files; every client falls back to the parameter and mission "
             "protocols at once (PX4 too answers FileNotFound for @PARAM/param.pck)")

#: why a row differs, for the rows where simlink is known to differ (prefix match)
KNOWN_DIFFERENCES: dict[str, str] = {
    "ground.param_count": "simlink serves the ~50 parameters its autopilot uses or clients "
                          "read; PX4 has hundreds (most configure hardware, estimators and "
                          "drivers simlink does not have)",
    "ground.params.": "parameter not served by simlink, or a different default",
    "ground.params.MAV_SYS_ID": "PX4 SITL sets MAV_SYS_ID = 1 + instance; simlink 1 "
                                "(ServeConfig.sysid)",
    "api.rates_hz.ESTIMATOR_STATUS": "simlink has no estimator (it reports the true state) and "
                                     "sends ESTIMATOR_STATUS on request only (SET_MESSAGE_"
                                     "INTERVAL 230): on by default at 1 Hz it made the seeded "
                                     "10 % loss MAVSDK upload of tests/integration/"
                                     "test_mavsdk_faults.py time out in 2 of 4 runs",
    "api.rates_hz.HIGHRES_IMU": "simlink has no IMU model",
    "api.rates_hz.ODOMETRY": "simlink does not stream ODOMETRY (MAVSDK's odometry(); its "
                             "position_velocity_ned() uses LOCAL_POSITION_NED, which both send)",
    "api.rates_hz.SYSTEM_TIME": "simlink does not stream SYSTEM_TIME",
    "api.rates_hz.TIMESYNC": "PX4 starts TIMESYNC itself; simlink only answers it",
    "at_speed.attitude_hz": "simlink's 50 Hz streams fall short when it runs faster than real "
                            "time on a busy CPU (its rates rows are measured at speed 1)",
    "api.rates_hz.LOCAL_POSITION_NED": "simlink's 30/50 Hz streams fall short of nominal on a "
                                       "busy CPU even at speed 1 (measured 23-30 Hz)",
    "api.rates_hz.GLOBAL_POSITION_INT": "PX4 50 Hz; simlink's 50 Hz stream falls short on a "
                                        "busy CPU (measured 25-47.5 Hz)",
    "api.rates_hz.ATTITUDE_QUATERNION": "PX4 50 Hz; simlink's 50 Hz stream falls short on a "
                                        "busy CPU (measured 25-47.5 Hz)",
    "api.rates_hz.ATTITUDE": "PX4 SITL's onboard link sends ATTITUDE at 100 Hz; simlink at its "
                             "50 Hz control rate",
    "api.rates_hz.GPS_RAW_INT": "PX4 sends GPS_RAW_INT per new fix of SIH's simulated GPS "
                                "(measured ~8 Hz); simlink at the 10 Hz stream rate",
    "gcs.rates_hz.": "PX4 SITL's startup adds 50 Hz streams to its GCS link (ATTITUDE, "
                     "ATTITUDE_QUATERNION, LOCAL_POSITION_NED, GLOBAL_POSITION_INT: "
                     "px4-rc.mavlink, for simulator displays); a vehicle's GCS link runs PX4's "
                     "NORMAL profile, which simlink keeps (and spares the CPU)",
    "flight.liftoff_after_takeoff_s": "PX4 spools up (COM_SPOOLUP_TIME 1 s) and ramps the climb "
                                      "(MPC_TKO_RAMP_T 3 s); simlink does both, the row is "
                                      "outside PX4's run-to-run range",
    "flight.climb_0p3_to_4p5_s": "PX4's takeoff ramp (MPC_TKO_RAMP_T 3 s) makes the first "
                                 "metres slower; simlink ramps the same way",
    "flight.offboard_loss": "PX4 SITL: COM_OF_LOSS_T = speed factor x 1 s (its rcS), then "
                            "without manual control NAV_RCL_ACT (Return); simlink serve does "
                            "both",
    "flight.land_detect_s": "PX4's land detector confirms the landing 0.9-4.4 s after the "
                            "descent ends; simlink's after 2 s of ground contact",
    "flight.landed_states_rtl": "simlink does not report MAV_LANDED_STATE_LANDING",
    "arming.": "PX4 refuses to arm until its estimator settles (\"heading estimate not "
               "stable\", 4-5 s of its time after boot here); simlink has no estimator and "
               "arms at once (deliberate: tests and benchmarks start flying immediately)",
    "geofence.stopped_dist_from_home_m": "where the vehicle stops after the breach: PX4 "
                                         "22-28 m, simlink's Hold brakes from the fence",
    "ground.ftp_list_dir": _NO_FILES,
}


@dataclass(frozen=True)
class Row:
    """One behaviour: its name, simlink's and PX4's values, whether they are the same."""

    name: str
    simlink: Any
    px4: Any
    same: bool | None            # None: informational, not compared
    reason: str = ""


def flatten(obs: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}}`` → ``{"a.b": 1}``; lists and ``params`` entries stay values."""
    out: dict[str, Any] = {}
    for k, v in obs.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and k not in ("heartbeat",):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def tolerance(name: str) -> str:
    """The tolerance of row ``name`` in words."""
    leaf = name.rsplit(".", 1)[-1]
    if ".rates_hz." in name or leaf.endswith("_hz"):
        return "max(0.3 Hz, 15 %)"
    if name in PX4_RANGES:
        lo, hi = PX4_RANGES[name]
        return f"in PX4's range {lo:g}-{hi:g} {'m' if name.endswith('_m') else 's'}"
    if ".params." in name:
        return "type equal, value 1e-4 rel"
    if leaf.endswith("_s"):
        return "max(0.5 s, 20 %)"
    if leaf.endswith("_m"):
        return "1.0 m"
    return "equal"


def _num(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def compare(name: str, sim: Any, px4: Any) -> bool:
    """Whether simlink's ``sim`` and PX4's ``px4`` value of row ``name`` are the same."""
    leaf = name.rsplit(".", 1)[-1]
    if (".rates_hz." in name or leaf.endswith("_hz")) and _num(sim) and _num(px4):
        if (sim == 0) != (px4 == 0):
            return False
        return abs(sim - px4) <= max(0.3, 0.15 * abs(px4))
    if ".params." in name:
        if sim is None or px4 is None:
            return sim is None and px4 is None
        return sim[0] == px4[0] and math.isclose(float(sim[1]), float(px4[1]), rel_tol=1e-4,
                                                 abs_tol=1e-6)
    if name in PX4_RANGES:
        lo, hi = PX4_RANGES[name]
        return _num(sim) and lo <= sim <= hi
    if _num(sim) and _num(px4):
        if leaf.endswith("_s"):
            return abs(sim - px4) <= max(0.5, 0.2 * abs(px4))
        if leaf.endswith("_m"):
            return abs(sim - px4) <= 1.0
        return sim == px4
    return _norm(sim) == _norm(px4)


def _norm(v: Any) -> Any:
    if isinstance(v, tuple):
        return [_norm(x) for x in v]
    if isinstance(v, list):
        return [_norm(x) for x in v]
    return v


def reason(name: str) -> str:
    best = ""
    for prefix in KNOWN_DIFFERENCES:
        if name.startswith(prefix) and len(prefix) > len(best):
            best = prefix
    return KNOWN_DIFFERENCES.get(best, "")


def _with_message_sets(flat: dict[str, Any], other: dict[str, Any]) -> None:
    for link in ("api", "gcs"):
        mine, theirs = flat.get(f"{link}.messages"), other.get(f"{link}.messages")
        if isinstance(mine, list) and isinstance(theirs, list):
            flat[f"{link}.extra_messages"] = sorted(set(mine) - set(theirs))


def rows(sim_obs: dict[str, Any], px4_obs: dict[str, Any]) -> list[Row]:
    """Every row of both observations, in PX4's order (rows only one side has included)."""
    sim, px4 = flatten(sim_obs), flatten(px4_obs)
    _with_message_sets(sim, px4)
    _with_message_sets(px4, sim)
    names = list(px4) + [n for n in sim if n not in px4]
    out = []
    for n in names:
        s, p = sim.get(n), px4.get(n)
        if n in INFO_ONLY or n.startswith("gcs.") and "gcs.heartbeat" not in px4:
            out.append(Row(n, s, p, None, reason(n)))
            continue
        same = compare(n, s, p)
        out.append(Row(n, s, p, same, "" if same else reason(n)))
    return out
