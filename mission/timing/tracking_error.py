"""The tracking error a timed plan promises: how far the flown centre may lag its setpoint.

A plan within the vehicle's limits (acceleration ``max_accel_m_s2``, jerk ``max_jerk_m_s3``) is
flown through the position/attitude cascade of ``mission.timing.tilt_allowance.TrackingModel``;
its position error is largest at the sharpest acceleration changes such a plan contains, the same
two the tilt allowance takes: a step from 0 to ``a_max`` and a reversal from ``-a_max`` to
``+a_max``, both at ``j_max``. :func:`axis_error_m` is the peak position error of one axis of the
linearised cascade for those; :func:`tracking_tolerance_m` the 3-D bound (every axis at that
peak at once: ``sqrt(3)`` times it), with and without jerk feed-forward (in process, and over
MAVLink where ``SET_POSITION_TARGET_LOCAL_NED`` carries none), whichever is larger. A flown
clearance or coverage is judged against the planned one less this tolerance.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import numpy as np

from mission.scenario.model import VehicleLimits
from mission.timing.tilt_allowance import TrackingModel, flown_acceleration

#: after the last jerk piece the cascade is simulated this long (its loops have settled)
SETTLE_S = 2.5
DT_S = 5e-4


@functools.lru_cache(maxsize=32)
def axis_error_m(model: TrackingModel, jerk_m_s3: float, accel_m_s2: float) -> float:
    """Peak |flown - planned| position (m) of one axis of ``model`` for the step and the
    reversal to ``accel_m_s2`` at ``jerk_m_s3`` (both > 0; else 0), from rest."""
    if not (jerk_m_s3 > 0 and accel_m_s2 > 0):
        return 0.0
    ramp = accel_m_s2 / jerk_m_s3
    worst = 0.0
    for pieces in (((0.0, ramp, jerk_m_s3),),
                   ((0.0, ramp, -jerk_m_s3), (ramp + 1.5, 3.0 * ramp + 1.5, jerk_m_s3))):
        end = pieces[-1][1] + SETTLE_S
        t = np.arange(int(np.ceil(end / DT_S))) * DT_S
        jr = np.zeros(len(t))
        for t0, t1, j in pieces:
            jr[(t >= t0) & (t < t1)] = j
        _, vel = flown_acceleration(model, jr, DT_S)
        planned = np.cumsum(np.cumsum(np.cumsum(jr) * DT_S) * DT_S) * DT_S
        flown = np.cumsum(vel) * DT_S
        worst = max(worst, float(np.max(np.abs(flown - planned))))
    return worst


def tracking_tolerance_m(vehicle: VehicleLimits, model: TrackingModel | None = None) -> float:
    """The 3-D distance (m) a plan within ``vehicle``'s acceleration and jerk limits may be
    flown off its setpoint through ``model`` (default ``TrackingModel()``, simlink's cascade),
    with or without jerk feed-forward, whichever is worse."""
    m = model or TrackingModel()
    axis = max(axis_error_m(replace(m, jerk_feedforward=ff), float(vehicle.max_jerk_m_s3),
                            float(vehicle.max_accel_m_s2)) for ff in (False, True))
    return math.sqrt(3.0) * axis
