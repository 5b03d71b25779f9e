"""What a flight is configured with and what it produced, and the plan's landmarks.

:class:`FlyConfig` (the streamer's settings, validated), :class:`Outcome`,
:class:`SetpointTiming` (send times against deadlines), :class:`FlightRecord` (outcome, reason,
times, the link's telemetry: what :mod:`mission.fly.flyreport` turns into ``flight.json``), the
errors, and where the plan's takeoff leg ends and its final descent begins. The streamer itself
is :mod:`mission.fly.offboard`.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.core.errors import MissionError

if TYPE_CHECKING:
    from mission.fly.vehicle import VehicleLink
    from mission.timing.trajectory import Trajectory


class FlightError(MissionError, RuntimeError):
    """The vehicle refused or the flight could not start (names the check and the value)."""


class FlyConfigError(MissionError, ValueError):
    """A flight setting is out of range (names the field and value)."""


class PreflightError(FlightError):
    """A pre-flight check failed; nothing was armed or moved."""


class Outcome(enum.Enum):
    """How a flight ended; the value reads as the report's ``outcome``."""

    COMPLETED = "completed"
    ABORTED = "aborted"
    CRASHED = "crashed"
    REFUSED = "refused"


@dataclass(frozen=True)
class FlyConfig:
    """Streamer settings (seconds are flight-clock seconds)."""

    rate_hz: float = 50.0
    prestream_s: float = 1.2
    home_tolerance_m: float = 3.0
    battery_margin: float = 0.5  # the battery must last the plan x (1 + margin)
    battery_reserve_pct: float = 20.0
    full_battery_endurance_s: float = 1200.0  # used only if no time_remaining is reported
    tracking_limit_m: float = 2.0
    link_timeout_s: float = 3.0
    connect_timeout_s: float = 30.0
    command_timeout_s: float = 3.0
    land_timeout_s: float = 60.0
    arm_timeout_s: float = 30.0  # retry a refused OFFBOARD switch / arming this long
    arm_retry_s: float = 1.0
    takeoff_timeout_s: float = 30.0  # airborne and at the takeoff point within this
    takeoff_tolerance_m: float = 0.3  # "at the takeoff point": position error and speed (m/s)
    lead_s: float = 0.0  # send the plan this far ahead of the vehicle's time
    acc_lead_s: float = 0.0  # the acceleration feed-forward this much further ahead
    drag_ff_1_s: float = 0.0  # add k v_h to the acceleration feed-forward (PX4: no drag model)
    swing_comp_s2: tuple[float, float] = (0.0, 0.0)  # (lateral, along) position shift k x a
    touchdown_speed_m_s: float = 0.3  # final descent onto the end point
    touchdown_height_m: float = 0.5  # from this height above the end on
    touchdown_timeout_s: float = 15.0
    trim_streams: bool = False  # stop the vehicle's unread streams (SITL faster than real time)

    def __post_init__(self) -> None:
        if not (isinstance(self.rate_hz, int | float) and 20.0 <= self.rate_hz <= 250.0):
            raise FlyConfigError(f"rate_hz = {self.rate_hz!r}: must be in [20, 250] "
                                "(PX4 needs offboard setpoints at >= 20 Hz here)")
        for name in ("home_tolerance_m", "tracking_limit_m", "link_timeout_s",
                     "full_battery_endurance_s", "arm_timeout_s", "takeoff_timeout_s",
                     "takeoff_tolerance_m"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v > 0 and math.isfinite(v)):
                raise FlyConfigError(f"{name} = {v!r}: must be a finite number > 0")
        if not (isinstance(self.drag_ff_1_s, int | float) and 0.0 <= self.drag_ff_1_s <= 2.0):
            raise FlyConfigError(f"drag_ff_1_s = {self.drag_ff_1_s!r}: must be in [0, 2] 1/s")
        sc = self.swing_comp_s2
        if not (isinstance(sc, tuple) and len(sc) == 2
                and all(isinstance(k, int | float) and 0.0 <= k <= 1.0 for k in sc)):
            raise FlyConfigError(f"swing_comp_s2 = {sc!r}: must be (lateral, along), each in "
                                 "[0, 1] s^2")
        for name in ("lead_s", "acc_lead_s"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and 0.0 <= v <= 1.0):
                raise FlyConfigError(f"{name} = {v!r}: must be in [0, 1] s")


@dataclass
class SetpointTiming:
    """Send times of the trajectory setpoints (flight clock, s) against their deadlines."""

    sent_t_s: list[float] = field(default_factory=list)
    deadline_t_s: list[float] = field(default_factory=list)
    skipped: int = 0
    breaks: list[int] = field(default_factory=list)  # index after a pause (takeoff wait)

    def summary(self) -> dict[str, float | int]:
        n = len(self.sent_t_s)
        if n < 2:
            return {"count": n, "skipped": self.skipped}
        sent = np.asarray(self.sent_t_s)
        lag = sent - np.asarray(self.deadline_t_s)
        dt = np.diff(sent)
        keep = np.ones(len(dt), bool)
        keep[[k - 1 for k in self.breaks if 0 < k < n]] = False
        dt = dt[keep] if keep.any() else dt
        return {"count": n, "skipped": self.skipped,
                "achieved_rate_hz": round(float(len(dt) / dt.sum()), 3),
                "interval_mean_s": round(float(dt.mean()), 6),
                "jitter_std_s": round(float(dt.std()), 6),
                "lag_max_s": round(float(lag.max()), 6)}


@dataclass(frozen=True)
class FlightRecord:
    """What a flight produced: outcome, reason, timing, and the link's recorded telemetry."""

    outcome: Outcome
    reason: str
    planned_duration_s: float
    t_stream_start_s: float | None  # flight-clock time of trajectory setpoint 0
    t_stream_end_s: float | None
    timing: SetpointTiming
    link: VehicleLink
    offset_ned_m: np.ndarray  # vehicle local NED = enu_to_ned(plan ENU) + offset
    phases: list[tuple[float, str]]
    final_mode: str = ""
    t_path_plan_s: float = 0.0  # plan time from which the stream ran on the vehicle's time
    t_takeoff_s: float | None = None  # flight-clock time of the first takeoff setpoint
    takeoff_wait_s: float = 0.0  # held at the takeoff point until airborne (not in the plan)
    arm_attempts: list[tuple[float, int | None, str]] = field(default_factory=list)
    touchdown_from_t_s: float | None = None  # plan time from which it touched down slowly
    # what was set and uploaded before arming (mission.fly.sitesetup.SiteSetup.to_dict)
    vehicle_setup: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class FlightUpdate:
    """One progress update of a flight (about 4 a second, and at each change of phase).

    ``phase`` is the flight's phase ("connect", "preflight", "prestream", "offboard", "arm",
    "takeoff", "fly", "mission", "touchdown", "hold", ...); ``t_s`` plan time (0 until the
    stream starts), ``duration_s`` the plan's; ``mode`` the vehicle's flight mode name,
    ``armed``; ``pos_ned_m`` its latest position estimate (vehicle local NED, None before one
    arrives), ``offset_ned_m (3,)`` the plan-to-vehicle offset (vehicle NED =
    ``enu_to_ned(plan ENU) + offset``); ``tracking_error_m`` the distance to the plan at its own
    time (None without an estimate).
    """

    phase: str
    t_s: float
    duration_s: float
    mode: str
    armed: bool
    pos_ned_m: tuple[float, float, float] | None
    offset_ned_m: np.ndarray
    tracking_error_m: float | None


Progress = Callable[[FlightUpdate], None]
"""Called with each :class:`FlightUpdate` of a flight; may raise KeyboardInterrupt (Ctrl-C)."""


def takeoff_end_s(traj: Trajectory) -> float:
    """Plan time at which the takeoff leg ends: the timing stage's first phase boundary when it
    names a takeoff, else the first time the plan moves horizontally (a trajectory.csv)."""
    names, ends = tuple(getattr(traj, "phase_names", ())), tuple(getattr(traj, "phase_end_s", ()))
    if names and ends and names[0] == "takeoff":
        return float(ends[0])
    t = np.arange(0.0, float(traj.duration_s), 0.02)
    v = np.asarray(traj.sample_many(t).vel_enu_m_s)
    moving = np.flatnonzero(np.hypot(v[:, 0], v[:, 1]) > 0.05)
    return float(t[moving[0]]) if len(moving) else 0.0


def touchdown_start_s(traj: Trajectory, height_m: float) -> float:
    """Plan time from which the landing leg is within ``height_m`` above the end point."""
    t = np.arange(0.0, float(traj.duration_s), 0.02)
    z = np.asarray(traj.sample_many(t).pos_enu_m)[:, 2]
    z_end = float(np.asarray(traj.sample(float(traj.duration_s)).pos_enu_m)[2])
    above = np.flatnonzero(z > z_end + height_m)
    return float(t[above[-1]]) if len(above) else float(traj.duration_s)


def texts_joined(texts: list[tuple[float, int, str]], last: int = 3) -> str:
    """The vehicle's status texts joined (the last ``last``), tabs and blanks stripped."""
    out: list[str] = []
    for _t, _sev, x in texts:
        x = x.strip()
        if x and x not in out:
            out.append(x)
    return "; ".join(out[-last:])


__all__ = ["FlightError", "FlightRecord", "FlightUpdate", "FlyConfig", "FlyConfigError",
           "Outcome", "PreflightError", "Progress", "SetpointTiming", "takeoff_end_s",
           "texts_joined", "touchdown_start_s"]
