"""Synthetic timed trajectories (ENU) for tests, benchmarks and demos of the flight stack.

Built as ``mission.timing.trajectory.Trajectory`` tables (``build_table``) from closed-form curves,
so position, velocity and acceleration are exact:

- :func:`hops`: rest-to-rest minimum-jerk segments through waypoints
  (``s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5``);
- :func:`takeoff_circle_land`: take off, fly a horizontal circle whose angular speed ramps up and
  down with a minimum-jerk profile, land where it started.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from mission.timing.trajectory import Trajectory, build_table
from simlink.errors import ParameterError

_RATE_HZ = 100.0


def _min_jerk(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtau, d2s/dtau2 of the rest-to-rest minimum-jerk profile."""
    t = np.clip(tau, 0.0, 1.0)
    s = t ** 3 * (10 - 15 * t + 6 * t ** 2)
    ds = 30 * t ** 2 * (1 - t) ** 2
    dds = 60 * t * (1 - t) * (1 - 2 * t)
    return s, ds, dds


def hops(waypoints_enu_m: ArrayLike, durations_s: ArrayLike, yaw_enu_rad: float = 0.0
         ) -> Trajectory:
    """Rest-to-rest minimum-jerk segments through ``waypoints_enu_m (K, 3)``, segment i taking
    ``durations_s[i]`` (K - 1 of them), at a constant heading."""
    wp = np.asarray(waypoints_enu_m, dtype=float)
    dur = np.asarray(durations_s, dtype=float).reshape(-1)
    if wp.ndim != 2 or wp.shape[1] != 3 or len(wp) < 2:
        raise ParameterError(f"waypoints_enu_m shape {wp.shape}: must be (K >= 2, 3)")
    if dur.shape != (len(wp) - 1,) or not np.all(dur > 0):
        raise ParameterError(f"durations_s = {dur.tolist()}: need {len(wp) - 1} values > 0")
    ts, ps, vs, acs = [], [], [], []
    t_start = 0.0
    for i, T in enumerate(dur):
        n = max(2, int(math.ceil(T * _RATE_HZ)) + 1)
        tau = np.linspace(0.0, 1.0, n)
        if i > 0:
            tau = tau[1:]
        s, ds, dds = _min_jerk(tau)
        d = wp[i + 1] - wp[i]
        ts.append(t_start + tau * T)
        ps.append(wp[i] + s[:, None] * d)
        vs.append(ds[:, None] * d / T)
        acs.append(dds[:, None] * d / T ** 2)
        t_start += T
    t = np.concatenate(ts)
    return build_table(t, np.concatenate(ps), np.concatenate(vs), np.concatenate(acs),
                       np.full(len(t), yaw_enu_rad), np.zeros(len(t)))


def takeoff_circle_land(start_enu_m: ArrayLike = (0.0, 0.0, 0.0), *, altitude_m: float = 5.0,
                        radius_m: float = 6.0, speed_m_s: float = 4.0, laps: float = 1.0,
                        ramp_s: float = 3.0, climb_s: float = 4.0, yaw: str = "fixed"
                        ) -> Trajectory:
    """Take off from ``start_enu_m`` to ``altitude_m``, fly ``laps`` of a circle of ``radius_m``
    (centre east of the start) at up to ``speed_m_s``, land at the start.

    ``yaw``: "fixed" (heading east throughout) or "travel" (along the direction of flight).
    """
    if radius_m <= 0 or speed_m_s <= 0 or laps <= 0 or ramp_s <= 0 or climb_s <= 0:
        raise ParameterError("takeoff_circle_land: radius, speed, laps, ramp and climb must be > 0")
    p0 = np.asarray(start_enu_m, dtype=float)
    w = speed_m_s / radius_m
    theta_total = 2 * math.pi * laps
    # angle covered by the two ramps: each ramp covers w * ramp_s / 2
    cruise = (theta_total - w * ramp_s) / w
    if cruise < 0:
        raise ParameterError("takeoff_circle_land: the circle is too short for its ramps")
    t_circle = 2 * ramp_s + cruise
    n = int(math.ceil(t_circle * _RATE_HZ)) + 1
    t = np.linspace(0.0, t_circle, n)
    # angular speed profile: ramp up, cruise, ramp down
    up, dup, _ = _min_jerk(t / ramp_s)
    dn, ddn, _ = _min_jerk((t - ramp_s - cruise) / ramp_s)
    thd = w * (up - dn)
    thdd = w * (dup - ddn) / ramp_s
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (thd[1:] + thd[:-1]) * np.diff(t))])
    theta *= theta_total / theta[-1]
    phi = theta + math.pi  # start on the circle's west point, the centre east of the start
    c = p0[:2] + np.array([radius_m, 0.0])
    cx, sx = np.cos(phi), np.sin(phi)
    pos = np.column_stack([c[0] + radius_m * cx, c[1] + radius_m * sx,
                           np.full(n, p0[2] + altitude_m)])
    vel = np.column_stack([-radius_m * thd * sx, radius_m * thd * cx, np.zeros(n)])
    acc = np.column_stack([-radius_m * thdd * sx - radius_m * thd ** 2 * cx,
                           radius_m * thdd * cx - radius_m * thd ** 2 * sx, np.zeros(n)])
    top = p0 + np.array([0.0, 0.0, altitude_m])
    climb = hops([p0, top], [climb_s])
    land = hops([top, p0], [climb_s + 1.0])
    parts_t = [climb.t_s, climb.t_s[-1] + t[1:], climb.t_s[-1] + t_circle + land.t_s[1:]]
    tt = np.concatenate(parts_t)
    pp = np.concatenate([climb.pos_enu_m, pos[1:], land.pos_enu_m[1:]])
    vv = np.concatenate([climb.vel_enu_m_s, vel[1:], land.vel_enu_m_s[1:]])
    aa = np.concatenate([climb.acc_enu_m_s2, acc[1:], land.acc_enu_m_s2[1:]])
    if yaw == "travel":
        heading = np.concatenate([np.full(len(climb.t_s), math.pi / 2), phi[1:] + math.pi / 2,
                                  np.full(len(land.t_s) - 1, phi[-1] + math.pi / 2)])
        rate = np.concatenate([np.zeros(len(climb.t_s)), thd[1:], np.zeros(len(land.t_s) - 1)])
    elif yaw == "fixed":
        heading = np.zeros(len(tt))
        rate = np.zeros(len(tt))
    else:
        raise ParameterError(f"yaw = {yaw!r}: must be 'fixed' or 'travel'")
    return build_table(tt, pp, vv, aa, heading, rate)
