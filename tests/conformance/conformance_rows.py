"""The conformance rows: one observable behaviour each, how simlink's value is compared with
PX4's, and the reason for every known difference.

:func:`flatten` turns the nested observations of :func:`conformance_targets.observe` into
``{row name: value}``; :func:`compare` says whether two values of a row are "the same" within
the row's stated tolerance; :func:`rows` pairs a simlink and a PX4 observation.

Tolerances (stated in ``docs/conformance.md`` too):

- durations (``*_s``): ``max(0.5 s, 20 %)`` of PX4's value, in the vehicle's time;
- altitudes and distances (``*_m``): 1.0 m;
- stream rates (``*.rate_hz.*``): ``max(0.2 Hz, 15 %)``; a stream is either sent or not;
- parameters: the same type, and the value within 1e-4 (relative);
- everything else (ACK results, modes, frames, sequences, sets): exactly equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: rows that are observations only, listed but not compared (they cannot be "the same")
INFO_ONLY = ("ground.param_count", "ground.params.MAV_SYS_ID", "api.total_hz", "gcs.total_hz",
             "api.messages", "gcs.messages", "flight.flight_texts", "qgc_mission.texts",
             "ground.autopilot_capabilities", "api.extra_messages", "gcs.extra_messages")

#: durations with a wider tolerance (s): PX4's estimator settles in 12-16 s (measured, two runs)
WIDE_S = {"ground.time_to_armable_s": 5.0}

#: why a row differs, for the rows where simlink is known to differ (prefix match)
KNOWN_DIFFERENCES: dict[str, str] = {
    "ground.param_count": "simlink serves the ~35 parameters its own autopilot uses; PX4 has "
                          "hundreds (most configure hardware, estimators and drivers simlink "
                          "does not have)",
    "ground.params.": "parameter not served by simlink, or a different default (simlink "
                      "keeps the parameters its autopilot reads; the defaults are being "
                      "aligned with PX4's in issue 13)",
    "ground.params.MAV_SYS_ID": "PX4 SITL sets MAV_SYS_ID = 1 + instance; simlink 1 "
                                "(ServeConfig.sysid)",
    "api.rates_hz.ESTIMATOR_STATUS": "simlink has no estimator (it reports the true state)",
    "api.rates_hz.HIGHRES_IMU": "simlink has no IMU model",
    "api.rates_hz.ODOMETRY": "simlink does not stream ODOMETRY",
    "api.rates_hz.SYSTEM_TIME": "simlink does not stream SYSTEM_TIME",
    "api.rates_hz.TIMESYNC": "PX4 starts TIMESYNC itself; simlink only answers it",
    "api.rates_hz.ATTITUDE": "PX4 SITL's onboard link sends ATTITUDE at 100 Hz",
    "gcs.rates_hz.": "PX4 SITL's rc.mavlink raises some GCS-link streams above the NORMAL "
                    "profile (ATTITUDE, positions at 50 Hz); simlink uses the NORMAL profile",
    "flight.liftoff_after_takeoff_s": "PX4 spools up (COM_SPOOLUP_TIME) and ramps the takeoff "
                                      "(MPC_TKO_RAMP_T); simlink lifts off at once (issue 13: "
                                      "spool-up / land detector)",
    "flight.climb_0p3_to_4p5_s": "PX4's takeoff ramp (MPC_TKO_RAMP_T 3 s) makes the first "
                                 "metres slower",
    "flight.mission_download_frames": "PX4 returns items in the _INT frames (3 → 6); "
                                      "simlink returns what it was given (issue 13)",
    "flight.reposition": "DO_REPOSITION unsupported in simlink (issue 13)",
    "flight.modes_reposition": "DO_REPOSITION unsupported in simlink (issue 13)",
    "flight.change_speed_ack": "DO_CHANGE_SPEED unsupported in simlink (issue 13)",
    "flight.offboard_loss": "PX4 SITL's COM_OF_LOSS_T default is 5 s (simlink: 1 s) and "
                            "without RC PX4 returns (RTL); simlink holds",
    "flight.land_detect_s": "PX4's land detector needs ~several seconds of no motion "
                            "(issue 13: land detector timing)",
    "flight.landed_states_rtl": "simlink does not report MAV_LANDED_STATE_LANDING",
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
        return "max(0.2 Hz, 15 %)"
    if name in WIDE_S:
        return f"{WIDE_S[name]:g} s"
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
        return abs(sim - px4) <= max(0.2, 0.15 * abs(px4))
    if ".params." in name:
        if sim is None or px4 is None:
            return sim is None and px4 is None
        return sim[0] == px4[0] and math.isclose(float(sim[1]), float(px4[1]), rel_tol=1e-4,
                                                 abs_tol=1e-6)
    if _num(sim) and _num(px4):
        if name in WIDE_S:
            return abs(sim - px4) <= WIDE_S[name]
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
