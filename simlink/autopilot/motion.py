"""Smooth moving setpoints for the AUTO modes: straight legs, braking, landing descent, yaw slew.

PX4's auto modes never hand the position controller a far-away step; they feed it a setpoint that
moves along the leg with velocity (and acceleration) feed-forward, within the speed and
acceleration limits of the ``MPC_*`` parameters. These primitives do the same with trapezoidal
speed profiles (constant acceleration, cruise, constant deceleration). All positions are local
NED metres, shape (3,); times are simulation seconds. The landing descent and the yaw slew are
integrated step by step (``sample`` must be called with non-decreasing times).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

from mission.core.frames import wrap_pi
from simlink.autopilot.params_px4 import ParamStore

_EPS_M = 1e-6
#: PX4's MPC_Z_VEL_P_ACC default (m/s² per m/s): its takeoff ramp starts from the upward speed
#: limit -g / MPC_Z_VEL_P_ACC, the one that asks for zero thrust
PX4_Z_VEL_P_ACC = 4.0
GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class MotionSample:
    """A setpoint to track: local NED position (m), velocity (m/s), acceleration (m/s²), (3,)."""

    pos_ned_m: NDArray[np.float64]
    vel_ned_m_s: NDArray[np.float64]
    acc_ned_m_s2: NDArray[np.float64]

    @classmethod
    def still(cls, pos_ned_m: ArrayLike) -> MotionSample:
        return cls(np.array(pos_ned_m, dtype=float), np.zeros(3), np.zeros(3))


@dataclass(frozen=True)
class Limits:
    """Speed / acceleration limits of the auto modes, read from the PX4 parameters."""

    xy_cruise_m_s: float
    xy_max_m_s: float
    z_up_m_s: float
    z_down_m_s: float
    acc_hor_m_s2: float
    acc_up_m_s2: float
    acc_down_m_s2: float
    takeoff_m_s: float
    land_m_s: float
    land_alt1_m: float
    land_alt2_m: float
    yaw_rate_rad_s: float
    jerk_m_s3: float = 4.0
    #: MPC_TKO_RAMP_T: a takeoff from the ground reaches the climb speed over this time
    takeoff_ramp_s: float = 0.0

    @classmethod
    def from_params(cls, p: ParamStore) -> Limits:
        return cls(
            xy_cruise_m_s=min(p.get("MPC_XY_CRUISE"), p.get("MPC_XY_VEL_MAX")),
            xy_max_m_s=p.get("MPC_XY_VEL_MAX"), z_up_m_s=p.get("MPC_Z_VEL_MAX_UP"),
            z_down_m_s=p.get("MPC_Z_VEL_MAX_DN"), acc_hor_m_s2=p.get("MPC_ACC_HOR"),
            acc_up_m_s2=p.get("MPC_ACC_UP_MAX"), acc_down_m_s2=p.get("MPC_ACC_DOWN_MAX"),
            takeoff_m_s=min(p.get("MPC_TKO_SPEED"), p.get("MPC_Z_VEL_MAX_UP")),
            land_m_s=min(p.get("MPC_LAND_SPEED"), p.get("MPC_Z_VEL_MAX_DN")),
            land_alt1_m=p.get("MPC_LAND_ALT1"), land_alt2_m=p.get("MPC_LAND_ALT2"),
            yaw_rate_rad_s=math.radians(p.get("MPC_YAWRAUTO_MAX")),
            jerk_m_s3=p.get("MPC_JERK_AUTO"), takeoff_ramp_s=p.get("MPC_TKO_RAMP_T"))

    @property
    def takeoff_acc_m_s2(self) -> float | None:
        """The climb acceleration of a takeoff from the ground (PX4's takeoff ramp: the upward
        speed limit grows linearly from -g / MPC_Z_VEL_P_ACC to MPC_TKO_SPEED over
        MPC_TKO_RAMP_T), None when the ramp is off."""
        if self.takeoff_ramp_s <= 0:
            return None
        v_init = GRAVITY_M_S2 / PX4_Z_VEL_P_ACC
        return min(self.acc_up_m_s2, (self.takeoff_m_s + v_init) / self.takeoff_ramp_s)

    @property
    def takeoff_delay_s(self) -> float:
        """How long PX4's takeoff ramp keeps the upward speed limit below zero (the vehicle
        stays on the ground): MPC_TKO_RAMP_T x (g / MPC_Z_VEL_P_ACC) / (that + MPC_TKO_SPEED),
        1.86 s with PX4's defaults."""
        if self.takeoff_ramp_s <= 0:
            return 0.0
        v_init = GRAVITY_M_S2 / PX4_Z_VEL_P_ACC
        return self.takeoff_ramp_s * v_init / (v_init + self.takeoff_m_s)

    def along(self, direction: NDArray[np.float64], speed_xy_m_s: float | None = None
              ) -> tuple[float, float]:
        """(speed m/s, acceleration m/s²) allowed along unit vector ``direction`` (NED).

        The horizontal part is held to ``speed_xy_m_s`` (default: cruise) and MPC_ACC_HOR, the
        vertical part to the climb / descent limits.
        """
        vxy = self.xy_cruise_m_s if speed_xy_m_s is None else min(speed_xy_m_s, self.xy_max_m_s)
        h = math.hypot(direction[0], direction[1])
        d = direction[2]
        speed, acc = math.inf, math.inf
        if h > 1e-9:
            speed, acc = vxy / h, self.acc_hor_m_s2 / h
        if abs(d) > 1e-9:
            vz, az = (self.z_down_m_s, self.acc_down_m_s2) if d > 0 else (
                self.z_up_m_s, self.acc_up_m_s2)
            speed, acc = min(speed, vz / abs(d)), min(acc, az / abs(d))
        return (speed if math.isfinite(speed) else vxy), (acc if math.isfinite(acc) else 1.0)


class Leg:
    """A straight segment flown with a jerk-limited speed profile (ruckig, 1 DoF along the leg).

    Parameters
    ----------
    start_ned_m, end_ned_m : array_like, shape (3,)
        Local NED endpoints.
    t0_s : float
        Time at which the leg starts.
    speed_m_s, accel_m_s2, jerk_m_s3 : float
        Limits along the leg (> 0). ``jerk_m_s3 = inf`` gives a trapezoidal profile.
    v_start_m_s, v_end_m_s : float
        Speed along the leg at its start and end (the end speed is lowered to what the length
        allows; the achieved one is :attr:`v_end_m_s`). Acceleration is 0 at both ends.
    """

    def __init__(self, start_ned_m: ArrayLike, end_ned_m: ArrayLike, t0_s: float,
                 speed_m_s: float, accel_m_s2: float, v_start_m_s: float = 0.0,
                 v_end_m_s: float = 0.0, jerk_m_s3: float = math.inf):
        self.start = np.array(start_ned_m, dtype=float)
        self.end = np.array(end_ned_m, dtype=float)
        self.t0_s = float(t0_s)
        delta = self.end - self.start
        self.length_m = float(np.linalg.norm(delta))
        self.direction = delta / self.length_m if self.length_m > _EPS_M else np.zeros(3)
        a = max(float(accel_m_s2), 1e-3)
        vmax = max(float(speed_m_s), 1e-3)
        v0 = min(max(v_start_m_s, 0.0), vmax)
        v1 = min(max(v_end_m_s, 0.0), vmax)
        length = self.length_m
        j = float(jerk_m_s3) if math.isfinite(jerk_m_s3) and jerk_m_s3 > 0 else math.inf
        v1 = reachable_speed_m_s(length, v0, v1, a, j)   # cannot speed up / brake harder
        self.v_end_m_s = v1
        self._traj: Trajectory | None = None
        if length <= _EPS_M:
            self.duration_s = 0.0
            return
        if math.isfinite(jerk_m_s3) and jerk_m_s3 > 0:
            self._traj = _ruckig_profile(length, v0, v1, vmax, a, float(jerk_m_s3))
        if self._traj is not None:
            self.duration_s = float(self._traj.duration)
            return
        vp = max(min(vmax, math.sqrt((2 * a * length + v0 * v0 + v1 * v1) / 2)), v0, v1)
        self._a, self._v0, self._vp = a, v0, vp
        self._s1 = (vp * vp - v0 * v0) / (2 * a)
        self._s3 = (vp * vp - v1 * v1) / (2 * a)
        self._s2 = max(length - self._s1 - self._s3, 0.0)
        self._t1 = (vp - v0) / a
        self._t2 = self._s2 / vp if vp > 0 else 0.0
        self._t3 = (vp - v1) / a
        self.duration_s = self._t1 + self._t2 + self._t3

    @property
    def t_end_s(self) -> float:
        return self.t0_s + self.duration_s

    def done(self, t_s: float) -> bool:
        return t_s >= self.t_end_s

    def _profile(self, tau: float) -> tuple[float, float, float]:
        if self._traj is not None:
            tau = min(max(tau, 0.0), self.duration_s)
            p, v, acc = self._traj.at_time(tau)
            return float(p[0]), float(v[0]), float(acc[0])
        a, v0, vp = self._a, self._v0, self._vp
        if tau <= 0:
            return 0.0, v0, 0.0
        if tau < self._t1:
            return v0 * tau + 0.5 * a * tau * tau, v0 + a * tau, a
        tau -= self._t1
        if tau < self._t2:
            return self._s1 + vp * tau, vp, 0.0
        tau -= self._t2
        if tau < self._t3:
            return self._s1 + self._s2 + vp * tau - 0.5 * a * tau * tau, vp - a * tau, -a
        return self.length_m, self.v_end_m_s, 0.0

    def sample(self, t_s: float) -> MotionSample:
        """The setpoint at ``t_s`` (the end point, moving at the end speed, once done)."""
        if self.duration_s <= 0 or t_s >= self.t_end_s:
            return MotionSample(self.end.copy(), self.direction * self.v_end_m_s, np.zeros(3))
        s, v, acc = self._profile(t_s - self.t0_s)
        s = min(max(s, 0.0), self.length_m)
        v = max(v, 0.0)
        return MotionSample(self.start + self.direction * s, self.direction * v,
                            self.direction * acc)


def _ruckig_profile(length_m: float, v0: float, v1: float, vmax: float, amax: float,
                    jmax: float) -> Trajectory | None:
    """Time-optimal jerk-limited 1-DoF profile from (0, v0, 0) to (length, v1, 0); None on error."""
    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.current_velocity = [v0]
    inp.current_acceleration = [0.0]
    inp.target_position = [length_m]
    inp.target_velocity = [v1]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [max(vmax, v0, v1) * (1 + 1e-6) + 1e-9]
    inp.max_acceleration = [amax]
    inp.max_jerk = [jmax]
    traj = Trajectory(1)
    try:
        result = Ruckig(1).calculate(inp, traj)
    except RuckigError:  # degenerate input (sub-millimetre legs): use the trapezoid
        return None
    if result not in (Result.Working, Result.Finished):
        return None
    return traj


def speed_change_distance_m(v0_m_s: float, v1_m_s: float, accel_m_s2: float,
                            jerk_m_s3: float) -> float:
    """Distance a jerk-limited change of speed from v0 to v1 (zero acceleration at both ends)
    covers: the profile is symmetric, so it is the mean speed times the duration."""
    dv = abs(v1_m_s - v0_m_s)
    a, j = accel_m_s2, jerk_m_s3
    if not math.isfinite(j):
        duration = dv / a
    elif dv >= a * a / j:
        duration = dv / a + a / j
    else:
        duration = 2.0 * math.sqrt(dv / j)
    return 0.5 * (max(v0_m_s, 0.0) + max(v1_m_s, 0.0)) * duration


def stop_distance_m(speed_m_s: float, accel_m_s2: float, jerk_m_s3: float) -> float:
    """Distance a jerk-limited stop from ``speed_m_s`` (zero acceleration at start) takes."""
    return speed_change_distance_m(speed_m_s, 0.0, accel_m_s2, jerk_m_s3)


def reachable_speed_m_s(distance_m: float, v0_m_s: float, v_wanted_m_s: float,
                        accel_m_s2: float, jerk_m_s3: float) -> float:
    """The speed closest to ``v_wanted_m_s`` that a change from ``v0_m_s`` reaches within
    ``distance_m`` (bisection on :func:`speed_change_distance_m`)."""
    if speed_change_distance_m(v0_m_s, v_wanted_m_s, accel_m_s2, jerk_m_s3) <= distance_m:
        return v_wanted_m_s
    lo, hi = v0_m_s, v_wanted_m_s     # lo feasible (no change), hi not
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if speed_change_distance_m(v0_m_s, mid, accel_m_s2, jerk_m_s3) <= distance_m:
            lo = mid
        else:
            hi = mid
    return lo


def max_speed_to_stop_m_s(distance_m: float, accel_m_s2: float, jerk_m_s3: float,
                          v_next_m_s: float = 0.0) -> float:
    """Largest speed from which the speed can drop to ``v_next_m_s`` within ``distance_m``."""
    lo, hi = v_next_m_s, v_next_m_s + 100.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if speed_change_distance_m(mid, v_next_m_s, accel_m_s2, jerk_m_s3) <= distance_m:
            lo = mid
        else:
            hi = mid
    return lo


def leg_between(start_ned_m: ArrayLike, end_ned_m: ArrayLike, t0_s: float, limits: Limits, *,
                speed_xy_m_s: float | None = None, speed_m_s: float | None = None,
                v_start_m_s: float = 0.0, v_end_m_s: float = 0.0,
                accel_m_s2: float | None = None) -> Leg:
    """A :class:`Leg` whose speed, acceleration and jerk respect ``limits`` along its direction.

    ``speed_m_s`` caps the speed along the leg further (takeoff climb speed, for example),
    ``accel_m_s2`` its acceleration (the takeoff ramp).
    """
    start = np.asarray(start_ned_m, dtype=float)
    end = np.asarray(end_ned_m, dtype=float)
    delta = end - start
    n = float(np.linalg.norm(delta))
    direction = delta / n if n > _EPS_M else np.array([1.0, 0.0, 0.0])
    speed, acc = limits.along(direction, speed_xy_m_s)
    if speed_m_s is not None:
        speed = min(speed, speed_m_s)
    if accel_m_s2 is not None:
        acc = min(acc, accel_m_s2)
    return Leg(start, end, t0_s, speed, acc, v_start_m_s, v_end_m_s, limits.jerk_m_s3)


class Brake:
    """Stop from a velocity at constant deceleration along it, then hold where it stopped.

    Parameters
    ----------
    pos_ned_m, vel_ned_m_s : array_like, shape (3,)
        Where the vehicle is and how fast it moves when braking starts.
    t0_s : float
    limits : Limits
    """

    def __init__(self, pos_ned_m: ArrayLike, vel_ned_m_s: ArrayLike, t0_s: float,
                 limits: Limits):
        p = np.array(pos_ned_m, dtype=float)
        v = np.array(vel_ned_m_s, dtype=float)
        speed = float(np.linalg.norm(v))
        if speed < 1e-3:
            self._leg = Leg(p, p, t0_s, 1.0, 1.0)
        else:
            direction = v / speed
            _, acc = limits.along(direction)
            stop = p + direction * stop_distance_m(speed, acc, limits.jerk_m_s3)
            self._leg = Leg(p, stop, t0_s, speed, acc, v_start_m_s=speed,
                            jerk_m_s3=limits.jerk_m_s3)
        self.stop_ned_m = self._leg.end

    @property
    def t_end_s(self) -> float:
        """When the vehicle is stopped."""
        return self._leg.t_end_s

    def sample(self, t_s: float) -> MotionSample:
        return self._leg.sample(t_s)


#: how far below the ground the landing descent's position setpoint may go
BELOW_GROUND_M = 0.3


class Descent:
    """Vertical landing descent above a fixed horizontal point, PX4 style.

    Above ``MPC_LAND_ALT1`` the setpoint descends at the max descent speed, below
    ``MPC_LAND_ALT2`` at ``MPC_LAND_SPEED``, linearly in between; speed changes are limited by
    ``MPC_ACC_DOWN_MAX``. The setpoint keeps descending until the autopilot detects the
    touchdown, at most :data:`BELOW_GROUND_M` below the ground (the land detector takes seconds:
    the velocity feed-forward keeps pressing down, the position stays near the ground).

    Parameters
    ----------
    pos_ned_m : array_like, shape (3,)
        Start of the descent; its north/east are held.
    ground_z_ned_m : float
        Local NED z of the ground (heights are measured from it).
    """

    def __init__(self, pos_ned_m: ArrayLike, t0_s: float, ground_z_ned_m: float,
                 limits: Limits, v_start_m_s: float = 0.0):
        self._pos = np.array(pos_ned_m, dtype=float)
        self._t = float(t0_s)
        self._v = max(float(v_start_m_s), 0.0)
        self._acc = 0.0
        self._ground = float(ground_z_ned_m)
        self._limits = limits

    def target_speed_m_s(self, height_m: float) -> float:
        lim = self._limits
        hi, lo = max(lim.land_alt1_m, lim.land_alt2_m), lim.land_alt2_m
        if height_m <= lo:
            return lim.land_m_s
        if height_m >= hi:
            return max(lim.z_down_m_s, lim.land_m_s)
        f = (height_m - lo) / (hi - lo)
        return lim.land_m_s + f * (max(lim.z_down_m_s, lim.land_m_s) - lim.land_m_s)

    def sample(self, t_s: float) -> MotionSample:
        dt = max(t_s - self._t, 0.0)
        if dt > 0:
            height = self._ground - self._pos[2]
            target = self.target_speed_m_s(height)
            dv = float(np.clip(target - self._v, -self._limits.acc_down_m_s2 * dt,
                               self._limits.acc_down_m_s2 * dt))
            self._pos[2] = min(self._pos[2] + (self._v + 0.5 * dv) * dt,
                               self._ground + BELOW_GROUND_M)
            self._v += dv
            self._acc = dv / dt
            self._t = t_s
        return MotionSample(self._pos.copy(), np.array([0.0, 0.0, self._v]),
                            np.array([0.0, 0.0, self._acc]))


class YawSlew:
    """Turn the yaw setpoint towards a wanted heading at no more than the auto yaw rate.

    ``update(t_s, wanted)`` returns ``(yaw_ned_rad, yaw_rate_ned_rad_s)``: the setpoint and its
    rate feed-forward; ``wanted = None`` keeps the current setpoint.
    """

    def __init__(self, yaw_ned_rad: float, t0_s: float, rate_rad_s: float):
        self.yaw_ned_rad = float(wrap_pi(yaw_ned_rad))
        self._t = float(t0_s)
        self.rate_rad_s = float(rate_rad_s)

    def update(self, t_s: float, wanted_ned_rad: float | None) -> tuple[float, float]:
        dt = max(t_s - self._t, 0.0)
        self._t = max(t_s, self._t)
        if wanted_ned_rad is None or not math.isfinite(wanted_ned_rad):
            return self.yaw_ned_rad, 0.0
        err = float(wrap_pi(wanted_ned_rad - self.yaw_ned_rad))
        step = self.rate_rad_s * dt
        if abs(err) <= step:
            self.yaw_ned_rad = float(wrap_pi(wanted_ned_rad))
            return self.yaw_ned_rad, 0.0
        self.yaw_ned_rad = float(wrap_pi(self.yaw_ned_rad + math.copysign(step, err)))
        return self.yaw_ned_rad, math.copysign(self.rate_rad_s, err)


def corner_speed_m_s(dir_in: NDArray[np.float64], dir_out: NDArray[np.float64],
                     cruise_m_s: float, dv_max_m_s: float) -> float:
    """Speed to carry through a waypoint between two legs.

    The setpoint velocity turns instantly at the waypoint; keeping that jump ``2 v sin(θ/2)``
    below ``dv_max_m_s`` bounds the kink the controller sees. Straight on → cruise; reversing → 0.
    """
    cos_t = float(np.clip(np.dot(dir_in, dir_out), -1.0, 1.0))
    half_sin = math.sqrt(max((1.0 - cos_t) / 2.0, 0.0))
    if half_sin < 1e-9:
        return cruise_m_s
    return min(cruise_m_s, dv_max_m_s / (2.0 * half_sin))
