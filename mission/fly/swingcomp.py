"""Swing pre-compensation: shift the offboard position setpoint into the turn.

Measured on PX4 SITL (SIH, paper airframe, drag feed-forward on; docs/px4.md): the flown track
lags the plan in proportion to the plan's acceleration, not its time - cross-track error
= -0.24 s^2 x lateral acceleration (the vehicle swings outside every turn), along-track error
= -0.11 s^2 x tangential acceleration. The position setpoint is moved by ``+k x a`` (lateral
and along-track parts of the plan's horizontal acceleration, each with its own ``k``), so the
position loop pulls the vehicle in by what it would otherwise lose; the velocity feed-forward
gets the shift's rate of change (a central difference over ``DIFF_S``), so the velocity loop
does not fight the moved position (without it: 2 of 4 substation flights overshot past the 2 m
tracking limit where the plan's acceleration turns fast); the acceleration feed-forward stays
the plan's. The tracking error is still measured against the
plan itself (:mod:`mission.fly.flyreport`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from mission.timing.trajectory import TrajectorySample

DIFF_S = 0.02
"""Half-width [s] of the central difference that gives the shift's rate of change."""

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


def swing_shift(sample: Callable[[float], TrajectorySample], t_s: float, duration_s: float,
                k_lateral_s2: float, k_along_s2: float
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Position shift (3,) ENU [m] and its rate (3,) ENU [m/s] at plan time ``t_s``.

    ``sample(t)`` returns the plan's sample at ``t`` (``vel_enu_m_s``, ``acc_enu_m_s2``);
    times are clamped to [0, ``duration_s``]."""
    def at(t: float) -> NDArray[np.float64]:
        smp = sample(min(max(t, 0.0), duration_s))
        return swing_offset_enu_m(smp.vel_enu_m_s, smp.acc_enu_m_s2, k_lateral_s2, k_along_s2)

    lo, hi = max(t_s - DIFF_S, 0.0), min(t_s + DIFF_S, duration_s)
    rate = (at(hi) - at(lo)) / (hi - lo) if hi > lo else np.zeros(3)
    return at(t_s), rate
