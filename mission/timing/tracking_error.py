"""The tracking error a timed plan promises: how far the flown centre may lag its setpoint.

A plan within the vehicle's limits (speed ``max_speed_m_s``, acceleration ``max_accel_m_s2``,
jerk ``max_jerk_m_s3``) is flown through the position/attitude cascade of
``mission.timing.tilt_allowance.TrackingModel`` (setpoints held at its setpoint rate); its position
error is largest at the sharpest acceleration changes such a plan contains, the two the tilt
allowance takes, here kept within the speed limit: a speed-up from rest to cruise (0 to ``a_max``
and back to 0) and a reversal at cruise speed (``-a_max`` to ``+a_max``: an S-turn's lateral
axis, from ``-v_max`` to ``+v_max``), at the jerk and speed limits and at half and a quarter of
each (a shorter hold between the ramps can be worse: their transients add up).
:func:`axis_error_m` is the peak position error of one axis of the linearised cascade over those;
:func:`tracking_tolerance_m` the 3-D bound (every axis at that peak at once: ``sqrt(3)`` times it),
with and without jerk feed-forward (in process, and over MAVLink where
``SET_POSITION_TARGET_LOCAL_NED`` carries none), whichever is larger. A flown clearance or coverage
is judged against the planned one less this tolerance. A model, not a proof: the tests and
``bench/sites3d.py`` compare it with flights.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from mission.scenario.model import VehicleLimits
from mission.timing.tilt_allowance import TrackingModel, flown_acceleration

#: after the last jerk piece the cascade is simulated this long (its loops have settled)
SETTLE_S = 2.5
DT_S = 5e-4
#: the jerks and cruise speeds tried, as fractions of the limits
JERK_FRACTIONS = (1.0, 0.5, 0.25)
SPEED_FRACTIONS = (1.0, 0.5, 0.25)


def _pieces(jerk: float, accel: float, speed: float) -> tuple[tuple[tuple[float, ...], ...], ...]:
    """The two jerk profiles ``((t0, t1, j), ...)`` from rest, within ``speed``."""
    a = min(accel, math.sqrt(speed * jerk))  # a ramp up and down that does not pass the speed
    r = a / jerk
    hold = max(0.0, speed / a - r)  # at a: 0 -> speed over ramp + hold + ramp
    up = ((0.0, r, jerk), (r + hold, 2 * r + hold, -jerk))
    # reversal: to -a, hold to -speed, -a -> +a, hold to +speed less the last ramp, back to 0
    t = r + hold
    rev = ((0.0, r, -jerk), (t, t + 2 * r, jerk), (t + 2 * r + hold, t + 3 * r + hold, -jerk))
    return up, rev


def _response_error(model: TrackingModel, pieces: tuple[tuple[float, ...], ...]) -> float:
    end = pieces[-1][1] + SETTLE_S
    t = np.arange(int(np.ceil(end / DT_S))) * DT_S
    jr: NDArray[np.float64] = np.zeros(len(t))
    for t0, t1, j in pieces:
        jr[(t >= t0) & (t < t1)] = j
    _, vel = flown_acceleration(model, jr, DT_S)
    planned = np.cumsum(np.cumsum(np.cumsum(jr) * DT_S) * DT_S) * DT_S
    flown = np.cumsum(vel) * DT_S
    return float(np.max(np.abs(flown - planned)))


@functools.lru_cache(maxsize=32)
def axis_error_m(model: TrackingModel, jerk_m_s3: float, accel_m_s2: float,
                 speed_m_s: float) -> float:
    """Peak |flown - planned| position (m) of one axis of ``model`` for the speed-up and the
    reversal at ``accel_m_s2`` within ``speed_m_s`` times each of ``SPEED_FRACTIONS``, at
    ``jerk_m_s3`` times each of ``JERK_FRACTIONS`` (all > 0; else 0), from rest."""
    if not (jerk_m_s3 > 0 and accel_m_s2 > 0 and speed_m_s > 0):
        return 0.0
    return max(_response_error(model, p) for f in JERK_FRACTIONS for g in SPEED_FRACTIONS
               for p in _pieces(f * jerk_m_s3, accel_m_s2, g * speed_m_s))


def tracking_tolerance_m(vehicle: VehicleLimits, model: TrackingModel | None = None) -> float:
    """The 3-D distance (m) a plan within ``vehicle``'s speed, acceleration and jerk limits may
    be flown off its setpoint through ``model`` (default ``TrackingModel()``, simlink's cascade),
    with or without jerk feed-forward, whichever is worse."""
    m = model or TrackingModel()
    axis = max(axis_error_m(replace(m, jerk_feedforward=ff), float(vehicle.max_jerk_m_s3),
                            float(vehicle.max_accel_m_s2), float(vehicle.max_speed_m_s))
               for ff in (False, True))
    return math.sqrt(3.0) * axis
