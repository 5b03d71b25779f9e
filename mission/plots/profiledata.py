"""The timed trajectory's profile as plain arrays: |v|, v_z, |a|, |j| and |yaw rate| over time,
and the panels ``profile.png`` draws from them, each with its limits.

What ``profile.png`` shows (``mission.plots.figures_timing``), sampled without matplotlib, so the
planning process can hand it to the figure worker (``mission.plots.figurejobs``) as picklable data.
The vertical velocity has limits of its own (issue 16): ``vehicle.max_climb_rate_m_s`` above,
``-vehicle.max_descent_rate_m_s`` below, on a 3-D path and on the takeoff and landing legs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mission.scenario.model import VehicleLimits
from mission.timing.trajectory import Trajectory


def profile_series(traj: Trajectory, rate_hz: float = 100.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                              np.ndarray]:
    """``(t_s, |v| m/s, v_z m/s, |a| m/s^2, |j| m/s^3, |yaw rate| rad/s)`` each (N,); v_z is
    the signed vertical velocity (ENU: up > 0); jerk by finite differences of the acceleration
    (at interval midpoints, interpolated back)."""
    t = np.arange(0.0, traj.duration_s, 1.0 / rate_hz)
    t = np.append(t, traj.duration_s) if traj.duration_s - t[-1] > 1e-9 else t
    smp = traj.sample_many(t)
    vel = np.asarray(smp.vel_enu_m_s, dtype=float)
    speed = np.linalg.norm(vel, axis=1)
    acc = np.linalg.norm(smp.acc_enu_m_s2, axis=1)
    jm = np.linalg.norm(np.diff(smp.acc_enu_m_s2, axis=0), axis=1) / np.diff(t)
    jerk = np.interp(t, 0.5 * (t[:-1] + t[1:]), jm) if len(jm) else np.zeros_like(t)
    return t, speed, vel[:, 2].copy(), acc, jerk, np.abs(smp.yaw_rate_enu_rad_s)


@dataclass(frozen=True)
class ProfileData:
    """What ``profile.png`` shows, sampled from a trajectory (plain arrays: it pickles, so the
    figure worker process can draw it)."""

    t_s: np.ndarray
    speed_m_s: np.ndarray
    vz_m_s: np.ndarray
    accel_m_s2: np.ndarray
    jerk_m_s3: np.ndarray
    yaw_rate_rad_s: np.ndarray
    phase_end_s: tuple[float, ...]
    phase_names: tuple[str, ...]
    duration_s: float

    @classmethod
    def of(cls, traj: Trajectory) -> ProfileData:
        t, v, vz, a, j, yr = profile_series(traj)
        return cls(t, v, vz, a, j, yr, tuple(float(e) for e in traj.phase_end_s),
                   tuple(traj.phase_names or ()), float(traj.duration_s))


@dataclass(frozen=True)
class Panel:
    """One row of ``profile.png``: ``key``, axis ``label``, the series ``y`` (N,) against
    ``ProfileData.t_s``, its ``upper`` limit and ``lower`` limit (None: the axis starts at 0, a
    norm), in the same unit as ``y``."""

    key: str
    label: str
    y: np.ndarray
    upper: float
    lower: float | None
    color: str

    def within(self, tolerance: float = 0.01) -> bool:
        """Whether ``y`` keeps its limits (each widened by ``tolerance`` of itself)."""
        ok = bool(np.all(self.y <= self.upper * (1.0 + tolerance)))
        if self.lower is not None:
            ok &= bool(np.all(self.y >= self.lower * (1.0 + tolerance)))
        return ok


def profile_panels(d: ProfileData, limits: VehicleLimits) -> tuple[Panel, ...]:
    """The panels of ``profile.png``, top to bottom: |v|, v_z (climb and descent rates), |a|,
    |j|, |yaw rate| (deg/s, as a person reads it)."""
    return (
        Panel("speed", "|v| [m/s]", d.speed_m_s, limits.max_speed_m_s, None, "tab:blue"),
        Panel("vz", "v_z [m/s]", d.vz_m_s, limits.max_climb_rate_m_s,
              -limits.max_descent_rate_m_s, "tab:cyan"),
        Panel("accel", "|a| [m/s²]", d.accel_m_s2, limits.max_accel_m_s2, None, "tab:orange"),
        Panel("jerk", "|j| [m/s³]", d.jerk_m_s3, limits.max_jerk_m_s3, None, "tab:green"),
        Panel("yaw_rate", "|yaw rate| [°/s]", np.degrees(d.yaw_rate_rad_s),
              math.degrees(limits.max_yaw_rate_rad_s), None, "tab:purple"),
    )
