"""The timing check: a written ``trajectory.csv`` judged against the vehicle limits and the path.

Everything is computed from the file's rows, not from the planner's objects: speed, acceleration
and jerk norms by finite differences of the position, velocity and acceleration columns (and the
columns themselves), the yaw rate from the unwrapped yaw column, the deviation of every row from
the geometric path (the dense reference polyline: takeoff, path, landing), and the clearance of
every row from the obstacles (their prisms in 3-D: a row above a low obstacle's top is clear of
it). Limits hold within ``tolerance`` (1 % by default).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from mission.core.prisms import prism_clearance
from mission.scenario.model import Scenario
from mission.timing.trajectory import Trajectory

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimingCheck:
    """Achieved maxima from the CSV and what failed (empty ``failures`` means ``ok``)."""

    max_speed_m_s: float
    max_accel_m_s2: float
    max_jerk_m_s3: float
    max_yaw_rate_rad_s: float
    max_climb_m_s: float
    max_descent_m_s: float
    max_deviation_m: float
    min_clearance_m: float
    duration_s: float
    failures: tuple[str, ...]

    @property
    def ok(self) -> bool:
        return not self.failures


def check_trajectory_csv(csv_path: str | Path, scenario: Scenario,
                         reference_enu_m: NDArray[np.float64], *, tolerance: float = 0.01,
                         max_deviation_m: float = 0.01) -> TimingCheck:
    """Check ``csv_path`` against ``scenario.vehicle`` and the reference polyline (M, 3) ENU m.

    The reference should be dense (spacing well below ``max_deviation_m``); the deviation of a
    row is its distance to the nearest reference segment.
    """
    traj = Trajectory.from_csv(csv_path)
    t, p, v, a = traj.t_s, traj.pos_enu_m, traj.vel_enu_m_s, traj.acc_enu_m_s2
    dt = np.diff(t)[:, None]
    speed = max(_max_norm(v), _max_norm(np.diff(p, axis=0) / dt))
    # positions alone must also agree: a jump in position that the velocity column does not
    # show (an arc-length inversion error) appears here as an acceleration spike
    v_mid = np.diff(p, axis=0) / dt
    t_mid = 0.5 * (t[1:] + t[:-1])
    a_pos = np.diff(v_mid, axis=0) / np.diff(t_mid)[:, None] if len(t) > 2 else np.zeros((0, 3))
    accel = max(_max_norm(a), _max_norm(np.diff(v, axis=0) / dt), _max_norm(a_pos))
    jerk = _max_norm(np.diff(a, axis=0) / dt)
    yaw_rate = max(float(np.max(np.abs(traj.yaw_rate_rad_s))),
                   float(np.max(np.abs(np.diff(traj.yaw_unwrapped_rad) / dt[:, 0]))))
    vz = np.concatenate([v[:, 2], np.diff(p[:, 2]) / dt[:, 0]])
    dev = _deviation(p, np.asarray(reference_enu_m, dtype=float))
    clear = (float(np.min(prism_clearance(scenario.obstacles, p).distance_m))
             if scenario.obstacles else float("inf"))
    lim = scenario.vehicle
    k = 1.0 + tolerance
    fails = []
    for what, got, limit, unit in (
            ("|v|", speed, lim.max_speed_m_s, "m/s"), ("|a|", accel, lim.max_accel_m_s2, "m/s^2"),
            ("|j|", jerk, lim.max_jerk_m_s3, "m/s^3"),
            ("|yaw rate|", yaw_rate, lim.max_yaw_rate_rad_s, "rad/s"),
            ("climb rate", float(np.max(vz)), lim.max_climb_rate_m_s, "m/s"),
            ("descent rate", float(-np.min(vz)), lim.max_descent_rate_m_s, "m/s")):
        if got > k * limit:
            fails.append(f"{what} = {got:.4f} {unit} exceeds the limit {limit:g} {unit} "
                         f"by more than {100 * tolerance:g} %")
    if dev > max_deviation_m:
        fails.append(f"deviation from the path = {dev:.4f} m > {max_deviation_m:g} m")
    if not clear >= lim.safety_distance_m:  # NaN (an undefined distance) fails
        fails.append(f"clearance = {clear:.3f} m < safety distance {lim.safety_distance_m:g} m")
    return TimingCheck(speed, accel, jerk, yaw_rate, float(np.max(vz)), float(-np.min(vz)), dev,
                       clear, traj.duration_s, tuple(fails))


def _max_norm(x: NDArray[np.float64]) -> float:
    return float(np.max(np.linalg.norm(x, axis=1))) if len(x) else 0.0


_REF_STEP_M = 0.05
"""The reference polyline is subdivided to this spacing before the nearest-vertex search: the
segment that is nearest a point is then always one next to its nearest vertex (with a sparse
reference, e.g. the two-point takeoff leg beside a path that climbs, it was not, and a row
2.5 cm from the path read as 2.49 m off)."""


def _densified(ref: NDArray[np.float64], step_m: float) -> NDArray[np.float64]:
    """``ref`` (M, 3) with every segment longer than ``step_m`` split evenly (same polyline)."""
    seg = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    n = np.maximum(1, np.ceil(seg / step_m).astype(int))
    if np.all(n == 1):
        return ref
    parts = [ref[i] + np.outer(np.arange(k) / k, ref[i + 1] - ref[i]) for i, k in enumerate(n)]
    return np.vstack([*parts, ref[-1:]])


def _deviation(p: NDArray[np.float64], ref: NDArray[np.float64]) -> float:
    """Largest distance (m) from points (N, 3) to the polyline ``ref`` (M, 3)."""
    keep = np.concatenate([[True], np.linalg.norm(np.diff(ref, axis=0), axis=1) > 1e-12])
    ref = _densified(ref[keep], _REF_STEP_M)
    if len(ref) < 2:
        return float(np.max(np.linalg.norm(p - ref[0], axis=1)))
    tree = cKDTree(ref)
    _, idx = tree.query(p)
    best = np.full(len(p), np.inf)
    for shift in (-1, 0):  # the two segments at the nearest reference point
        i0 = np.clip(idx + shift, 0, len(ref) - 2)
        a, b = ref[i0], ref[i0 + 1]
        ab = b - a
        w = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(
            np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + w[:, None] * ab), axis=1))
    return float(np.max(best))
