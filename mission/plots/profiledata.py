"""The timed trajectory's profile as plain arrays: |v|, |a|, |j| and |yaw rate| over time.

What ``profile.png`` shows (``mission.plots.figures_timing``), sampled without matplotlib, so the
planning process can hand it to the figure worker (``mission.plots.figurejobs``) as picklable data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mission.timing.trajectory import Trajectory


def profile_series(traj: Trajectory, rate_hz: float = 100.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(t_s, |v| m/s, |a| m/s^2, |j| m/s^3, |yaw rate| rad/s)`` each (N,), jerk by finite
    differences of the acceleration (at interval midpoints, interpolated back)."""
    t = np.arange(0.0, traj.duration_s, 1.0 / rate_hz)
    t = np.append(t, traj.duration_s) if traj.duration_s - t[-1] > 1e-9 else t
    smp = traj.sample_many(t)
    speed = np.linalg.norm(smp.vel_enu_m_s, axis=1)
    acc = np.linalg.norm(smp.acc_enu_m_s2, axis=1)
    jm = np.linalg.norm(np.diff(smp.acc_enu_m_s2, axis=0), axis=1) / np.diff(t)
    jerk = np.interp(t, 0.5 * (t[:-1] + t[1:]), jm) if len(jm) else np.zeros_like(t)
    return t, speed, acc, jerk, np.abs(smp.yaw_rate_enu_rad_s)


@dataclass(frozen=True)
class ProfileData:
    """What ``profile.png`` shows, sampled from a trajectory (plain arrays: it pickles, so the
    figure worker process can draw it)."""

    t_s: np.ndarray
    speed_m_s: np.ndarray
    accel_m_s2: np.ndarray
    jerk_m_s3: np.ndarray
    yaw_rate_rad_s: np.ndarray
    phase_end_s: tuple[float, ...]
    phase_names: tuple[str, ...]
    duration_s: float

    @classmethod
    def of(cls, traj: Trajectory) -> ProfileData:
        t, v, a, j, yr = profile_series(traj)
        return cls(t, v, a, j, yr, tuple(float(e) for e in traj.phase_end_s),
                   tuple(traj.phase_names or ()), float(traj.duration_s))
