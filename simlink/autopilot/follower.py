"""Flying through a chain of waypoints without stopping at each: the mission's path follower.

The setpoint runs along the polyline of the current waypoint and the ones after it; its speed is
the largest from which every corner speed ahead (:func:`~simlink.autopilot.motion.corner_speed_m_s`)
and a stop at the chain's last point can still be met under the MPC_* acceleration and jerk
limits. Braking follows ruckig's exact time-optimal profile from the current speed and
acceleration; speeding up a jerk-aware tracker. Local NED metres, simulation seconds.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from ruckig import InputParameter, Result, Ruckig, RuckigError, Trajectory

from simlink.autopilot.motion import Limits, MotionSample, corner_speed_m_s


def _speed_before(distance_m: float, v_next_m_s: float, accel_m_s2: float,
                  jerk_m_s3: float) -> float:
    """Closed-form, conservative :func:`simlink.autopilot.motion.max_speed_to_stop_m_s`.

    Uses the distance formula of the large-change regime (duration dv/a + a/j) everywhere; for
    small changes it overestimates the distance (AM-GM), so the speed returned is never too high.
    """
    if distance_m <= 0:
        return v_next_m_s
    a, j, vn = accel_m_s2, jerk_m_s3, v_next_m_s
    qa, qb, qc = 1.0 / a, a / j + 2.0 * vn / a, 2.0 * vn * a / j - 2.0 * distance_m
    disc = qb * qb - 4.0 * qa * qc
    x = (-qb + math.sqrt(max(disc, 0.0))) / (2.0 * qa)
    return vn + max(x, 0.0)


class PathFollower:
    """A setpoint that runs along a chain of waypoints without stopping at each one.

    The path speed tracks the largest speed from which every upcoming corner speed (and a stop
    at the chain's last point) can still be met under the acceleration and jerk limits (planned
    at 60 % of them, so the tracking lag does not overshoot), through a jerk-limited
    acceleration; at a waypoint the setpoint turns
    instantly, which :func:`corner_speed_m_s` keeps small. PX4's multicopter auto mode does the
    same job with its jerk-limited trajectory generator.

    Parameters
    ----------
    start_ned_m : array_like, shape (3,)
        Where the setpoint starts (at rest).
    t0_s : float
    limits : Limits
    corner_dv_m_s : float
        The largest instant velocity change accepted at a corner.
    """

    GAIN_1_S = 3.0
    MARGIN = 0.6

    def __init__(self, start_ned_m: ArrayLike, t0_s: float, limits: Limits,
                 corner_dv_m_s: float = 0.3):
        self.a_pt = np.array(start_ned_m, dtype=float)
        self.chain: list[NDArray[np.float64]] = []
        self.limits = limits
        self.speed_xy_m_s: float | None = None
        self.corner_dv_m_s = corner_dv_m_s
        self._chain_key: tuple | None = None
        self._segs: list[tuple[NDArray[np.float64], float, float, float]] | None = None
        self._corners: list[float] | None = None
        self._brake = (1.0, 1.0)
        self._binding: tuple[float, float] | None = None
        self._otg = Ruckig(1)
        self.s_m = 0.0
        self.v_m_s = 0.0
        self.a_m_s2 = 0.0
        self._t = float(t0_s)

    @property
    def target_ned_m(self) -> NDArray[np.float64]:
        return self.chain[0] if self.chain else self.a_pt

    def set_chain(self, points: list[NDArray[np.float64]], speed_xy_m_s: float | None) -> None:
        """The current waypoint first, then the ones flown through after it (a stop at the last)."""
        key = (len(points), speed_xy_m_s, self.limits,
               tuple(points[0]) if points else None, tuple(points[-1]) if points else None)
        if key != self._chain_key:
            self._chain_key = key
            self._segs = None
        self.chain = [np.asarray(p, dtype=float) for p in points]
        self.speed_xy_m_s = speed_xy_m_s

    def _segments(self) -> list[tuple[NDArray[np.float64], float, float, float]]:
        if self._segs is None:
            self._segs = self._compute_segments()
            self._corners = None
        return self._segs

    def _compute_segments(self) -> list[tuple[NDArray[np.float64], float, float, float]]:
        pts = [self.a_pt, *self.chain]
        out = []
        for p, q in zip(pts[:-1], pts[1:], strict=True):
            d = q - p
            n = float(np.linalg.norm(d))
            unit = d / n if n > 1e-9 else np.zeros(3)
            speed, acc = self.limits.along(unit if n > 1e-9 else np.array([1.0, 0, 0]),
                                           self.speed_xy_m_s)
            out.append((unit, n, speed, acc))
        return out

    def _v_wanted(self, segs: list[tuple[NDArray[np.float64], float, float, float]]) -> float:
        if self._corners is None:
            corners = [corner_speed_m_s(segs[i][0], segs[i + 1][0],
                                        min(segs[i][2], segs[i + 1][2]), self.corner_dv_m_s)
                       for i in range(len(segs) - 1)]
            self._corners = [*corners, 0.0]
            self._brake = (min(sg[3] for sg in segs) * self.MARGIN,
                           self.limits.jerk_m_s3 * self.MARGIN)
        acc, jerk = self._brake
        v = segs[0][2]
        dist = segs[0][1] - self.s_m
        self._binding = None
        for i, corner in enumerate(self._corners):
            if corner < v:
                allowed = _speed_before(dist, corner, acc, jerk)
                if allowed < v:
                    v = allowed
                    self._binding = (dist, corner)
            if i + 1 < len(segs):
                dist += segs[i + 1][1]
        return v

    def update(self, t_s: float, can_pass: bool) -> tuple[MotionSample, bool, bool]:
        """Advance to ``t_s``.

        ``can_pass``: the vehicle is at the current waypoint, so the setpoint may run on into the
        next segment. Returns ``(sample, passed, arrived)``: ``passed`` when it ran through the
        waypoint this call (the chain then starts at the next one), ``arrived`` when it stopped at
        the waypoint (it waits there, at rest).
        """
        dt = max(t_s - self._t, 0.0)
        self._t = max(t_s, self._t)
        passed = arrived = False
        if not self.chain:
            return MotionSample.still(self.a_pt), False, True
        segs = self._segments()
        unit, length, _, acc_max = segs[0]
        exact = False
        if dt > 0:
            v_want = self._v_wanted(segs)
            # braking for a corner or the final stop follows the exact time-optimal profile
            # (ruckig, from the current speed and acceleration); the rest is the tracker
            exact = (self._binding is not None and self.v_m_s > self._binding[1] + 0.05
                     and self._brake_to(self._binding, segs[0][2], acc_max, dt))
        if dt > 0 and not exact:
            jerk = self.limits.jerk_m_s3
            # the speed reached once the acceleration is ramped to zero at the jerk limit
            v_pred = self.v_m_s + self.a_m_s2 * abs(self.a_m_s2) / (2.0 * jerk)
            a_cmd = float(np.clip(self.GAIN_1_S * (v_want - v_pred), -acc_max, acc_max))
            da = jerk * dt
            self.a_m_s2 += float(np.clip(a_cmd - self.a_m_s2, -da, da))
            v_new = self.v_m_s + self.a_m_s2 * dt
            if v_new < 0.0:
                v_new, self.a_m_s2 = 0.0, max(self.a_m_s2, 0.0)
            self.s_m += 0.5 * (self.v_m_s + v_new) * dt
            self.v_m_s = v_new
        if self.s_m >= length:
            if can_pass and len(self.chain) >= 2:
                self.s_m -= length
                self.a_pt = self.chain.pop(0)
                segs = segs[1:]
                self._segs, self._chain_key = None, None
                unit, length = segs[0][0], segs[0][1]
                self.s_m = min(self.s_m, length)
                passed = True
            else:
                self.s_m, self.v_m_s, self.a_m_s2 = length, 0.0, 0.0
                arrived = True
        pos = self.a_pt + unit * self.s_m
        return MotionSample(pos, unit * self.v_m_s, unit * self.a_m_s2), passed, arrived



    def _brake_to(self, binding: tuple[float, float], cruise_m_s: float, acc_max: float,
                  dt: float) -> bool:
        """Advance by ``dt`` on the time-optimal jerk-limited profile that arrives ``dist`` ahead
        at the corner speed (ruckig, from the current speed and acceleration). False if ruckig
        has no profile (the caller then uses the tracker)."""
        dist, v_target = binding
        if dist <= 1e-3:
            self.s_m += max(dist, 0.0)
            self.v_m_s, self.a_m_s2 = v_target, 0.0
            return True
        m = 0.8
        inp = InputParameter(1)
        inp.current_position = [0.0]
        inp.current_velocity = [self.v_m_s]
        inp.current_acceleration = [self.a_m_s2]
        inp.target_position = [dist]
        inp.target_velocity = [v_target]
        inp.target_acceleration = [0.0]
        inp.max_velocity = [max(cruise_m_s, self.v_m_s, v_target) + 1e-6]
        # the braking limit stays fixed: widening it to a (positive) current acceleration
        # plans a stop the next tick cannot follow, and the setpoint reaches the corner fast
        inp.max_acceleration = [max(acc_max * m, self.a_m_s2) + 1e-6]
        inp.min_acceleration = [min(-acc_max * m, self.a_m_s2) - 1e-6]
        inp.max_jerk = [self.limits.jerk_m_s3]
        traj = Trajectory(1)
        try:
            result = self._otg.calculate(inp, traj)
        except RuckigError:
            return False
        if result not in (Result.Working, Result.Finished):
            return False
        if dt >= float(traj.duration) - 1e-9:
            self.s_m += dist
            self.v_m_s, self.a_m_s2 = v_target, 0.0
            return True
        p, v, a = traj.at_time(dt)
        if p[0] < 0.0 or v[0] < 0.0:   # a profile that backs up: let the tracker do it
            return False
        self.s_m += float(p[0])
        self.v_m_s = float(v[0])
        self.a_m_s2 = float(a[0])
        return True
