"""Swing pre-compensation: shift the offboard position setpoint into the turn.

Measured on PX4 SITL (SIH, paper airframe, drag feed-forward on; docs/px4.md): the flown track
lags the plan in proportion to the plan's acceleration, not its time - cross-track error
= -0.24 s^2 x lateral acceleration (the vehicle swings outside every turn), along-track error
= -0.11 s^2 x tangential acceleration. The position setpoint is moved by ``+k x a`` (lateral
and along-track parts of the plan's horizontal acceleration, each with its own ``k``), so the
position loop pulls the vehicle in by what it would otherwise lose; the velocity and
acceleration feed-forward stay the plan's. The tracking error is still measured against the
plan itself (:mod:`mission.flyreport`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

MIN_SPEED_M_S = 0.3
"""Below this horizontal speed there is no direction of travel: the whole horizontal
acceleration counts as along-track."""


def swing_offset_enu_m(vel_enu_m_s: ArrayLike, acc_enu_m_s2: ArrayLike, k_lateral_s2: float,
                       k_along_s2: float) -> NDArray[np.float64]:
    """The position-setpoint shift (3,) ENU [m] for one plan sample.

    Parameters
    ----------
    vel_enu_m_s : (3,) the plan's velocity, ENU [m/s].
    acc_enu_m_s2 : (3,) the plan's acceleration, ENU [m/s^2].
    k_lateral_s2, k_along_s2 : gains [s^2] on the horizontal acceleration across and along the
        direction of travel.

    Returns
    -------
    (3,) ENU [m]; the vertical part is 0.
    """
    v = np.asarray(vel_enu_m_s, dtype=float)[:2]
    a = np.asarray(acc_enu_m_s2, dtype=float)[:2]
    speed = float(np.hypot(*v))
    if speed < MIN_SPEED_M_S:
        along, lateral = a, np.zeros(2)
    else:
        u = v / speed
        along = (a @ u) * u
        lateral = a - along
    d = k_lateral_s2 * lateral + k_along_s2 * along
    return np.array([d[0], d[1], 0.0])
