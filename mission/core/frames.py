"""The one place where the world frame (local ENU) meets MAVLink's local NED.

ENU: x east, y north, z up; yaw_enu_rad 0 = east, counter-clockwise positive.
NED: x north, y east, z down; yaw_ned_rad 0 = north, clockwise positive.
Every conversion between the two in smoothcover calls a function of this module.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def enu_to_ned(vec_enu: ArrayLike) -> NDArray[np.float64]:
    """Position, velocity or acceleration (..., 3) from ENU to NED. Its own inverse."""
    v = np.asarray(vec_enu, dtype=float)
    return np.stack([v[..., 1], v[..., 0], -v[..., 2]], axis=-1)


def ned_to_enu(vec_ned: ArrayLike) -> NDArray[np.float64]:
    """Position, velocity or acceleration (..., 3) from NED to ENU."""
    return enu_to_ned(vec_ned)


def yaw_enu_to_ned(yaw_enu_rad: ArrayLike) -> NDArray[np.float64] | float:
    """Heading from ENU (0 = east, CCW) to NED (0 = north, CW), wrapped to (-pi, pi]."""
    return wrap_pi(np.pi / 2 - np.asarray(yaw_enu_rad, dtype=float))


def yaw_ned_to_enu(yaw_ned_rad: ArrayLike) -> NDArray[np.float64] | float:
    """Heading from NED to ENU, wrapped to (-pi, pi]."""
    return wrap_pi(np.pi / 2 - np.asarray(yaw_ned_rad, dtype=float))


def yaw_rate_enu_to_ned(yaw_rate_enu_rad_s: ArrayLike) -> NDArray[np.float64] | float:
    """Yaw rate from ENU (CCW positive) to NED (CW positive)."""
    return -np.asarray(yaw_rate_enu_rad_s, dtype=float)


def yaw_rate_ned_to_enu(yaw_rate_ned_rad_s: ArrayLike) -> NDArray[np.float64] | float:
    """Yaw rate from NED to ENU."""
    return -np.asarray(yaw_rate_ned_rad_s, dtype=float)


def wrap_pi(angle_rad: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to (-pi, pi]."""
    a = np.asarray(angle_rad, dtype=float)
    w = np.pi - np.mod(np.pi - a, 2 * np.pi)
    return float(w) if w.ndim == 0 else w
