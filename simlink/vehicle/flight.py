"""Fly a timed trajectory in closed loop, without MAVLink, as fast as the CPU allows.

``fly_trajectory(sim, trajectory)`` arms the vehicle, feeds the trajectory's position, velocity,
acceleration and yaw to the controller at the control rate (the way an offboard client streams
SET_POSITION_TARGET_LOCAL_NED: converted from ENU to NED once, with ``mission.core.frames``), then
at the end lands (a trajectory that ends on the ground: descend at ``land_speed_m_s`` until the
vehicle is landed, then disarm) or holds the last point until settled. The result says how it went
(:class:`TrajectoryOutcome`), how well it tracked, and carries the whole log at the control rate.

A flight that touches an obstacle or hits the ground hard is CRASHED, never COMPLETED.
"""

from __future__ import annotations

import enum
import logging
import math
import time
from array import array
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import maximum_filter1d

from mission.core.frames import (
    enu_to_ned,
    ned_to_enu,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
    yaw_rate_enu_to_ned,
)
from mission.timing.trajectory import TrajectorySamples
from simlink.airframe.collision import Crash
from simlink.airframe.dynamics import STATE_SIZE
from simlink.airframe.params import VehicleParams
from simlink.control import Setpoint
from simlink.errors import ParameterError
from simlink.vehicle.sim import Simulation

if TYPE_CHECKING:
    from mission.timing.trajectory import Trajectory

log = logging.getLogger(__name__)

#: a trajectory whose last point is this low (ENU z, m) ends with a landing
GROUND_END_M = 0.15
#: settled at a hover end: within this distance (m) and below this speed (m/s)
SETTLE_POS_M = 0.2
SETTLE_SPEED_M_S = 0.2


class TrajectoryOutcome(enum.Enum):
    """How a flight ended; the values read as reasons."""

    COMPLETED = "completed: flew the whole trajectory and landed or settled at its end"
    CRASHED = "crashed: the vehicle touched an obstacle or hit the ground"
    TIMEOUT = "timeout: the vehicle did not land or settle at the end in time"
    INVALID = "invalid: a flight metric is not a finite number (the state diverged)"


@dataclass(frozen=True)
class Planned(TrajectorySamples):
    """Setpoints at the control ticks, ENU: the fields of
    ``mission.timing.trajectory.TrajectorySamples`` (``t_s (N,)``, ``pos_enu_m, vel_enu_m_s,
    acc_enu_m_s2 (N, 3)``, ``yaw_enu_rad (N,)``,
    ``yaw_rate_enu_rad_s (N,)``) on a uniform grid at the control rate."""

    @classmethod
    def from_trajectory(cls, trajectory: Trajectory | TrajectorySamples, rate_hz: float
                        ) -> Planned:
        """Sample a ``mission.timing.trajectory.Trajectory`` (anything with ``duration_s`` and
        ``sample_many``) or interpolate a ``TrajectorySamples``-like table at ``rate_hz``."""
        if hasattr(trajectory, "sample_many"):
            dur = float(trajectory.duration_s)
            t = np.arange(0.0, dur + 1e-9, 1.0 / rate_hz)
            smp = trajectory.sample_many(t)
            return cls(t, np.asarray(smp.pos_enu_m), np.asarray(smp.vel_enu_m_s),
                       np.asarray(smp.acc_enu_m_s2), np.asarray(smp.yaw_enu_rad),
                       np.asarray(smp.yaw_rate_enu_rad_s))
        t0 = np.asarray(trajectory.t_s, dtype=float)
        if t0.ndim != 1 or len(t0) < 2 or not np.all(np.diff(t0) > 0):
            raise ParameterError("trajectory.t_s: must hold >= 2 strictly increasing times")
        t = np.arange(0.0, t0[-1] - t0[0] + 1e-9, 1.0 / rate_hz)
        tq = t + t0[0]

        def interp(a: ArrayLike) -> NDArray[np.float64]:
            a = np.asarray(a, dtype=float)
            if a.ndim == 1:
                return np.interp(tq, t0, a)
            return np.column_stack([np.interp(tq, t0, a[:, i]) for i in range(a.shape[1])])

        yaw = np.unwrap(np.asarray(trajectory.yaw_enu_rad, dtype=float))
        return cls(t, interp(trajectory.pos_enu_m), interp(trajectory.vel_enu_m_s),
                   interp(trajectory.acc_enu_m_s2), interp(yaw),
                   interp(trajectory.yaw_rate_enu_rad_s))

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])


@dataclass(frozen=True)
class TrajectoryLog:
    """The flight at the control rate, ENU (roll and pitch aerospace: right wing down and nose
    up positive; yaw ENU, 0 = east, CCW; body rates FRD).

    ``t_s (N,)``; ``pos_enu_m, vel_enu_m_s, euler_rad (roll, pitch, yaw_enu), rates_body_rad_s,
    sp_pos_enu_m (N, 3)``; ``motor_rpm (N, 4)``; ``sp_valid (N,)`` False where no setpoint from
    the trajectory applied (after its end).
    """

    t_s: NDArray[np.float64]
    pos_enu_m: NDArray[np.float64]
    vel_enu_m_s: NDArray[np.float64]
    euler_rad: NDArray[np.float64]
    rates_body_rad_s: NDArray[np.float64]
    motor_rpm: NDArray[np.float64]
    sp_pos_enu_m: NDArray[np.float64]
    sp_valid: NDArray[np.bool_]


@dataclass(frozen=True)
class FlightResult:
    """The outcome of :func:`fly_trajectory`.

    Tracking numbers are over the trajectory's duration (3-D distance between the vehicle and
    the setpoint of the same instant); ``landing_error_m`` is the horizontal distance between
    where the vehicle ended and the trajectory's last point.
    """

    outcome: TrajectoryOutcome
    crash: Crash | None
    flight_time_s: float
    trajectory_duration_s: float
    pos_rmse_m: float
    pos_max_err_m: float
    max_tilt_deg: float
    landing_error_m: float
    wall_time_s: float
    log: TrajectoryLog
    planned: Planned

    @property
    def ok(self) -> bool:
        return self.outcome is TrajectoryOutcome.COMPLETED

    @property
    def realtime_factor(self) -> float:
        return self.flight_time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    @property
    def message(self) -> str:
        text = self.outcome.value
        if self.crash is not None:
            text += f" ({self.crash})"
        return text

    def to_dict(self) -> dict[str, Any]:
        """The summary as JSON-ready data (the outcome file beside the log)."""
        crash = None
        if self.crash is not None:
            crash = {"t_s": round(self.crash.t_s, 4), "what": self.crash.what,
                     "pos_enu_m": [round(float(x), 3) for x in ned_to_enu(self.crash.pos_ned_m)]}
        return {"outcome": self.outcome.name, "reason": self.message, "crash": crash,
                "flight_time_s": round(self.flight_time_s, 3),
                "trajectory_duration_s": round(self.trajectory_duration_s, 3),
                "pos_rmse_m": round(self.pos_rmse_m, 4),
                "pos_max_err_m": round(self.pos_max_err_m, 4),
                "max_tilt_deg": round(self.max_tilt_deg, 2),
                "landing_error_m": round(self.landing_error_m, 4),
                "wall_time_s": round(self.wall_time_s, 3),
                "realtime_factor": round(self.realtime_factor, 1)}


def fly_trajectory(sim: Simulation, trajectory: Trajectory | TrajectorySamples, *,
                   settle_timeout_s: float = 15.0,
                   land_speed_m_s: float = 0.5, max_start_offset_m: float = 2.0) -> FlightResult:
    """Fly ``trajectory`` (ENU, t from 0) on ``sim`` in closed loop and report how it went.

    Parameters
    ----------
    sim : the simulation, landed (or hovering) near the trajectory's start.
    trajectory : a ``mission.timing.trajectory.Trajectory`` or a ``TrajectorySamples``-like table.
    settle_timeout_s : after the trajectory's end, how long to wait for landing / settling.
    land_speed_m_s : descent speed of the final landing.
    max_start_offset_m : refuse a trajectory that starts farther than this from the vehicle.
    """
    if not (math.isfinite(settle_timeout_s) and settle_timeout_s >= 0):
        raise ParameterError(f"settle_timeout_s = {settle_timeout_s!r}: must be >= 0")
    if not (math.isfinite(land_speed_m_s) and land_speed_m_s > 0):
        raise ParameterError(f"land_speed_m_s = {land_speed_m_s!r}: must be > 0")
    rate_hz = 1.0 / sim.control_dt_s
    plan = Planned.from_trajectory(trajectory, rate_hz)
    pos_ned = enu_to_ned(plan.pos_enu_m)
    start_enu = ned_to_enu(sim.pos_ned_m)
    off = float(np.linalg.norm(plan.pos_enu_m[0] - start_enu))
    if off > max_start_offset_m:
        raise ParameterError(
            f"trajectory start ENU ({plan.pos_enu_m[0][0]:.2f}, {plan.pos_enu_m[0][1]:.2f}, "
            f"{plan.pos_enu_m[0][2]:.2f}) m is {off:.2f} m from the vehicle at "
            f"({start_enu[0]:.2f}, {start_enu[1]:.2f}, {start_enu[2]:.2f}) m: must be within "
            f"{max_start_offset_m} m")
    vel_ned = enu_to_ned(plan.vel_enu_m_s)
    acc_ned = enu_to_ned(plan.acc_enu_m_s2)
    yaw_ned = np.atleast_1d(yaw_enu_to_ned(plan.yaw_enu_rad))
    rate_ned = np.atleast_1d(yaw_rate_enu_to_ned(plan.yaw_rate_enu_rad_s))
    n = len(plan.t_s)
    jerk_ned = (np.gradient(acc_ned, plan.t_s, axis=0) if n > 1 else np.zeros_like(acc_ned))
    # rows as plain lists; each tick's Setpoint is built when it is flown (no N objects kept)
    cols = [a.tolist() for a in (pos_ned, vel_ned, acc_ned, jerk_ned)]
    yaws, rates = yaw_ned.tolist(), rate_ned.tolist()

    def setpoint(k: int) -> Setpoint:
        return Setpoint(cols[0][k], cols[1][k], cols[2][k], yaws[k], rates[k], cols[3][k])

    div = round(sim.control_dt_s / sim.dt_s)
    wall0 = time.perf_counter()
    t0 = sim.t_s
    rows = array("d")  # the flat states, 17 per tick (8 bytes a value)
    sp_rows = array("l")
    sim.arm()
    outcome = None
    for k in range(n):
        rows.extend(sim.flat_state)
        sp_rows.append(k)
        sim.set_setpoint(setpoint(k))
        sim.step(div)
        if sim.crashed is not None:
            outcome = TrajectoryOutcome.CRASHED
            break
    if outcome is None:
        end_ned = pos_ned[-1]
        landing = plan.pos_enu_m[-1][2] <= GROUND_END_M
        final = setpoint(n - 1)
        if landing:
            final = Setpoint((end_ned[0], end_ned[1], math.nan),
                             (math.nan, math.nan, land_speed_m_s), None, float(yaw_ned[-1]), None)
        sim.set_setpoint(final)
        deadline = sim.t_s + settle_timeout_s
        outcome = TrajectoryOutcome.TIMEOUT
        while sim.t_s < deadline - 1e-9:
            rows.extend(sim.flat_state)
            sp_rows.append(-1)
            sim.step(div)
            if sim.crashed is not None:
                outcome = TrajectoryOutcome.CRASHED
                break
            s = sim.flat_state
            if landing:
                if sim.landed:
                    sim.disarm()
                    outcome = TrajectoryOutcome.COMPLETED
                    break
            else:
                err = math.dist(s[0:3], end_ned)
                if err < SETTLE_POS_M and math.hypot(*s[3:6]) < SETTLE_SPEED_M_S:
                    outcome = TrajectoryOutcome.COMPLETED
                    break
    rows.extend(sim.flat_state)  # the final state (where it landed, settled or crashed)
    sp_rows.append(-1)
    wall = time.perf_counter() - wall0
    flight_log = _build_log(rows, sp_rows, t0, sim.control_dt_s, plan)
    return _result(outcome, sim, plan, flight_log, sim.t_s - t0, wall)


def tilt_over_plan_deg(r: FlightResult, params: VehicleParams, window_s: float = 1.0) -> float:
    """How much more the vehicle tilted than the plan asked for nearby, in degrees.

    The largest difference, over the trajectory's duration, between the flown tilt and the
    planned tilt (differential flatness with ``params``' drag in still air) maximised over
    +-``window_s``. Unlike ``max_tilt_deg`` it does not depend on what the plan demands, so a
    glitch in the plan does not hide (or get blamed on) what the controller adds.
    """
    fl, pl = r.log, r.planned
    n = min(len(pl.t_s), int(np.count_nonzero(fl.sp_valid)))
    if n < 2:
        return math.nan
    k = np.array([params.drag_xy_n_s_m, params.drag_xy_n_s_m, params.drag_z_n_s_m]) \
        / params.mass_kg
    a = pl.acc_enu_m_s2[:n] + k * pl.vel_enu_m_s[:n]
    plan = np.degrees(np.arctan2(np.hypot(a[:, 0], a[:, 1]), params.gravity_m_s2 + a[:, 2]))
    w = max(1, round(2 * window_s / (pl.t_s[1] - pl.t_s[0])))
    plan_max = maximum_filter1d(plan, size=w)
    e = fl.euler_rad[:n]
    flown = np.degrees(np.arccos(np.clip(np.cos(e[:, 0]) * np.cos(e[:, 1]), -1, 1)))
    return float(np.max(flown - plan_max))


def _build_log(rows: array, sp_rows: array, t0: float, dt: float,
               plan: Planned) -> TrajectoryLog:
    a = np.frombuffer(rows, dtype=np.float64).reshape(-1, STATE_SIZE)
    t = np.arange(len(a)) * dt
    pos = ned_to_enu(a[:, 0:3])
    vel = ned_to_enu(a[:, 3:6])
    qw, qx, qy, qz = a[:, 6], a[:, 7], a[:, 8], a[:, 9]
    roll = np.arctan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    pitch = np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1))
    yaw_ned = np.arctan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    euler = np.column_stack([roll, pitch, np.atleast_1d(yaw_ned_to_enu(yaw_ned))])
    idx = np.array(sp_rows, dtype=np.int64)
    valid = idx >= 0
    sp = np.where(valid[:, None], plan.pos_enu_m[np.clip(idx, 0, None)], plan.pos_enu_m[-1])
    return TrajectoryLog(t, pos, vel, euler, a[:, 10:13].copy(), a[:, 13:17].copy(), sp, valid)


def _result(outcome: TrajectoryOutcome, sim: Simulation, plan: Planned, fl: TrajectoryLog,
            flight_s: float, wall_s: float) -> FlightResult:
    err = np.linalg.norm(fl.pos_enu_m - fl.sp_pos_enu_m, axis=1)[fl.sp_valid]
    rmse = float(np.sqrt(np.mean(err ** 2))) if len(err) else math.nan
    emax = float(np.max(err)) if len(err) else math.nan
    tilt = np.degrees(np.arccos(np.clip(np.cos(fl.euler_rad[:, 0]) * np.cos(fl.euler_rad[:, 1]),
                                        -1, 1)))
    land = float(np.hypot(*(fl.pos_enu_m[-1, :2] - plan.pos_enu_m[-1, :2])))
    metrics = (rmse, emax, float(np.max(tilt)), land)
    if outcome is TrajectoryOutcome.COMPLETED and not all(math.isfinite(m) for m in metrics):
        outcome = TrajectoryOutcome.INVALID  # never a success with a NaN metric
    res = FlightResult(outcome, sim.crashed, flight_s, plan.duration_s, rmse, emax,
                       float(np.max(tilt)), land, wall_s, fl, plan)
    log.info("%s; rmse %.3f m, max %.3f m, tilt %.1f deg, end %.2f m, %.0fx real time",
             res.message, rmse, emax, res.max_tilt_deg, land, res.realtime_factor)
    return res
