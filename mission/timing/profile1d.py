"""A 1-DoF jerk-limited motion ``s(t)``: piecewise constant jerk, built from ruckig profiles.

The timing stage plans the motion along the arc length ``s`` as a chain of ruckig 1-DoF offline
trajectories (``ruckig.Ruckig.calculate`` with ``InputParameter`` / ``Trajectory``). Each ruckig
profile is seven constant-jerk phases; this module stores the phases of the whole chain as flat
arrays so that ``s, ds/dt, d2s/dt2, d3s/dt3`` can be evaluated at many times at once.

Intermediate waypoints (``InputParameter.intermediate_positions``) are never set: in the
community build of ruckig they are computed by a remote cloud service.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
import ruckig
from numpy.typing import ArrayLike, NDArray

from mission.core.errors import PlanningError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Profile1D:
    """Constant-jerk phases: phase ``k`` starts at ``t0_s[k]`` in state (``p0``, ``v0``, ``a0``)
    and has jerk ``j[k]``; the motion ends at ``duration_s``. Units: m, m/s, m/s^2, m/s^3."""

    t0_s: NDArray[np.float64]
    p0: NDArray[np.float64]
    v0: NDArray[np.float64]
    a0: NDArray[np.float64]
    j: NDArray[np.float64]
    duration_s: float

    def evaluate(self, t_s: ArrayLike, n: int = 4) -> tuple[NDArray[np.float64], ...]:
        """``(s, sd, sdd, sddd)`` each (N,) at times ``t_s`` (N,), clipped to [0, duration_s];
        the first ``n`` of them."""
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), 0.0, self.duration_s)
        k = np.clip(np.searchsorted(self.t0_s, t, side="right") - 1, 0, len(self.t0_s) - 1)
        dt = t - self.t0_s[k]
        j, a, v, p = self.j[k], self.a0[k], self.v0[k], self.p0[k]
        s = p + v * dt + a * dt**2 / 2 + j * dt**3 / 6
        sd = v + a * dt + j * dt**2 / 2
        sdd = a + j * dt
        return (s, sd, sdd, j.copy())[:n]

    @staticmethod
    def concatenate(parts: list[Profile1D]) -> Profile1D:
        """Chain profiles in time (each part's clock restarts at 0)."""
        t0, off = [], 0.0
        for p in parts:
            t0.append(p.t0_s + off)
            off += p.duration_s
        return Profile1D(np.concatenate(t0), np.concatenate([p.p0 for p in parts]),
                         np.concatenate([p.v0 for p in parts]),
                         np.concatenate([p.a0 for p in parts]),
                         np.concatenate([p.j for p in parts]), off)


@dataclass(frozen=True)
class WarpedProfile:
    """``part`` on a slowing clock: ``s(t) = part.s(phi(t))`` with ``phi' = 1 - delta t / T``
    (``T = part.duration_s / (1 - delta / 2)`` the new duration, ``phi(T)`` the part's end),
    so it still starts and ends at rest with zero acceleration. Its jerk
    ``part.j(phi) phi'^3 + 3 part.a(phi) phi' phi''`` (``phi'' = -delta / T``, no third derivative)
    falls strictly through every constant-jerk phase instead of staying flat: one local maximum
    of ``|j|`` a pulse, where a flat top sampled with rounding noise had many. It never exceeds
    the part's jerk (``|a| <= j t`` along a rest-to-rest profile makes the extra term smaller
    than ``j (1 - phi'^3)``), nor its speed; it costs ``delta / 2`` of the duration."""

    part: Profile1D
    delta: float

    @property
    def duration_s(self) -> float:
        return self.part.duration_s / (1.0 - 0.5 * self.delta)

    def evaluate(self, t_s: ArrayLike, n: int = 4) -> tuple[NDArray[np.float64], ...]:
        """``(s, sd, sdd, sddd)`` each (N,) at times ``t_s`` (N,), clipped to the duration;
        the first ``n`` of them."""
        big_t = self.duration_s
        t = np.clip(np.atleast_1d(np.asarray(t_s, dtype=float)), 0.0, big_t)
        c = self.delta / big_t
        phi = t - 0.5 * c * t * t
        d1, d2 = 1.0 - c * t, -c
        s, sd, sdd, sddd = self.part.evaluate(phi)
        return (s, sd * d1, sdd * d1 * d1 + sd * d2,
                sddd * d1**3 + 3.0 * sdd * d1 * d2)[:n]


def ruckig_segment(p0: float, v0: float, p1: float, v1: float, *, max_velocity: float,
                   max_acceleration: float, max_jerk: float) -> Profile1D:
    """The time-optimal 1-DoF motion from (``p0``, ``v0``, a = 0) to (``p1``, ``v1``, a = 0).

    Velocity is kept in [0, ``max_velocity``] (no reversing along the path). Raises
    ``PlanningError`` when ruckig finds no trajectory.
    """
    inp = ruckig.InputParameter(1)
    inp.current_position = [p0]
    inp.current_velocity = [v0]
    inp.current_acceleration = [0.0]
    inp.target_position = [p1]
    inp.target_velocity = [v1]
    inp.target_acceleration = [0.0]
    inp.max_velocity = [max_velocity]
    inp.min_velocity = [0.0]
    inp.max_acceleration = [max_acceleration]
    inp.max_jerk = [max_jerk]
    otg = ruckig.Ruckig(1)
    traj = ruckig.Trajectory(1)
    try:
        result = otg.calculate(inp, traj)
    except Exception as e:  # ruckig.RuckigError on invalid input: a dump of every input
        first = (str(e).strip().splitlines() or [type(e).__name__])[0].rstrip(" :'")
        raise PlanningError(f"ruckig rejected segment s {p0:.6g} -> {p1:.6g} m "
                            f"(v {v0:.4g} -> {v1:.4g} m/s, limits v {max_velocity:.4g}, "
                            f"a {max_acceleration:.4g}, j {max_jerk:.4g}): {first}") from e
    if result not in (ruckig.Result.Working, ruckig.Result.Finished):
        raise PlanningError(f"ruckig found no profile for s {p0:.3f} -> {p1:.3f} m "
                            f"(v {v0:.3f} -> {v1:.3f} m/s, limits v {max_velocity:.3f}, "
                            f"a {max_acceleration:.3f}, j {max_jerk:.3f}): {result}")
    prof = traj.profiles[0][0]
    if prof.brake.duration > 0 or prof.accel.duration > 0:
        raise PlanningError("ruckig used a braking pre-profile; the segment start violates "
                            "its limits")
    dur = np.asarray(prof.t, dtype=float)
    keep = dur > 0
    t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    out = Profile1D(t0[keep], np.asarray(prof.p[:7])[keep], np.asarray(prof.v[:7])[keep],
                    np.asarray(prof.a[:7])[keep], np.asarray(prof.j)[keep],
                    float(traj.duration))
    if len(out.t0_s) == 0:  # zero-length segment
        out = Profile1D(np.zeros(1), np.array([p0]), np.array([v0]), np.zeros(1), np.zeros(1),
                        0.0)
    return out


def min_distance_m(v0: float, v1: float, a_max: float, j_max: float) -> float:
    """Least distance (m) to change speed from ``v0`` to ``v1`` with zero acceleration at both
    ends under ``a_max`` / ``j_max`` (the jerk-limited profile is point-symmetric in time)."""
    dv = abs(v1 - v0)
    if dv <= 0.0:
        return 0.0
    t = dv / a_max + a_max / j_max if dv >= a_max**2 / j_max else 2.0 * math.sqrt(dv / j_max)
    return 0.5 * (v0 + v1) * t


def max_reachable_m_s(v0: float, dist_m: float, a_max: float, j_max: float,
                      v_cap: float) -> float:
    """The highest speed (<= ``v_cap``) reachable from ``v0`` within ``dist_m`` (a = 0 at ends).

    Closed form, the inverse of ``min_distance_m``: with ``dv = v1 - v0``, a profile that reaches
    ``a_max`` covers ``(2 v0 + dv) / 2 (dv / a + a / j)`` (a quadratic in ``dv``); one that does
    not covers ``(2 v0 + dv) sqrt(dv / j)``, a cubic in ``x = sqrt(dv)`` solved by Cardano.
    """
    if dist_m <= 0.0 or v_cap <= v0:
        return min(v0, v_cap)
    a, j = a_max, j_max
    if min_distance_m(v0, v_cap, a, j) <= dist_m:
        return v_cap
    dv_knee = a * a / j
    if min_distance_m(v0, v0 + dv_knee, a, j) <= dist_m:
        # dv^2 / a + dv (a / j + 2 v0 / a) + 2 v0 a / j - 2 L = 0
        qa, qb, qc = 1.0 / a, a / j + 2.0 * v0 / a, 2.0 * v0 * a / j - 2.0 * dist_m
        dv = (-qb + math.sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
    else:
        # x^3 + 2 v0 x - L sqrt(j) = 0, one real root (p > 0)
        p, q = 2.0 * v0, dist_m * math.sqrt(j)
        r = math.sqrt(q * q / 4.0 + p**3 / 27.0)
        x = math.cbrt(q / 2.0 + r) + math.cbrt(q / 2.0 - r)
        for _ in range(2):  # Newton polish (Cardano cancels for tiny roots)
            x = max(x - (x**3 + p * x - q) / (3.0 * x * x + p), 0.0)
        dv = x * x
    v1 = min(v_cap, v0 + max(dv, 0.0))
    if min_distance_m(v0, v1, a, j) <= dist_m:
        return v1
    lo, hi = v0, v1  # rounding: bisect the last bit
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if min_distance_m(v0, mid, a, j) <= dist_m else (lo, mid)
    return lo
