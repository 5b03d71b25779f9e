"""The tracking allowance of the tilt budget: how far the flown tilt overshoots the planned one.

A multicopter's thrust direction lags its setpoint (attitude P, body-rate loop, motor lag), so
while the planned acceleration ramps up the vehicle falls behind; the position and velocity
loops then ask for more than the plan to catch up, and when the ramp ends the flown horizontal
specific force overshoots the plan's plateau. The overshoot grows with the jerk of the ramp.
The timing stage therefore plans the tilt circle ``|a_h + k v_h| <= g tan(max_tilt) - D``
with ``D`` the largest overshoot of the linearised cascade (one horizontal axis; small-angle
attitude, level flight) to the sharpest acceleration changes a plan contains at the vehicle's
jerk limit:

- a step: ``a_ref`` from 0 to the budget at ``j_max`` (accelerating out of a stop or into a
  curve), and
- a reversal: from minus the budget to plus the budget at ``j_max`` (an S-turn),

with the setpoints sampled and held at the setpoint rate (``mission fly`` streams at 50 Hz)
and, over MAVLink, no jerk feed-forward (``SET_POSITION_TARGET_LOCAL_NED`` carries none; PX4's
position controller has none). The model's defaults are simlink's cascade
(``simlink/control/gains.py``, ``simlink/airframe/params.py``; a test keeps them equal); for another
vehicle give its own gains (PX4: ``MPC_XY_P``, ``MPC_XY_VEL_P_ACC``, ``MPC_XY_VEL_I_ACC``,
``MC_ROLL_P``, the rate loop's bandwidth and the motor time constant). docs/tilt.md has the
derivation and the measurement.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class TrackingModel:
    """The linearised position/attitude cascade a plan is flown through (one horizontal axis).

    Gains as in PX4's cascade: ``v_sp = v_ff + pos_p (p_sp - p)``, ``a_sp = a_ff + vel_p (v_sp
    - v) + vel_i int(v_sp - v)``, tilt setpoint ``atan(a_sp / g)``, body rate ``att_p (tilt_sp
    - tilt)`` (+ the setpoint's jerk turned into a tilt rate when ``jerk_feedforward``), angular
    acceleration ``rate_p (rate_sp - rate)`` through a first-order motor lag.
    """

    pos_p_1_s: float = 1.8
    vel_p_1_s: float = 5.0
    vel_i_1_s2: float = 2.0
    att_p_1_s: float = 10.0
    rate_p_1_s: float = 35.0
    motor_time_constant_s: float = 0.02
    control_rate_hz: float = 250.0
    setpoint_rate_hz: float = 50.0     # the offboard stream (mission fly --rate-hz)
    jerk_feedforward: bool = False     # False: over MAVLink (the worse of the two paths)
    gravity_m_s2: float = 9.81


def tilt_overshoot_m_s2(model: TrackingModel, jerk_m_s3: float, accel_m_s2: float) -> float:
    """The allowance ``D`` (m/s^2): the largest overshoot of the flown horizontal specific
    force over the planned one, for an acceleration step to ``accel_m_s2`` and a reversal
    from ``-accel_m_s2`` to ``accel_m_s2``, both at ``jerk_m_s3``."""
    if jerk_m_s3 <= 0.0 or accel_m_s2 <= 0.0:
        return 0.0
    return _overshoot(model, round(float(jerk_m_s3), 9), round(float(accel_m_s2), 9))


#: a ramp longer than this is simulated for this long: the loops have settled to the ramp's
#: steady lag by then (position-loop time constant 1 / 1.8 s), so the overshoot at its end is
#: the same, and a slow vehicle (0.1 m/s^3) does not cost minutes of simulation
MAX_RAMP_S = 2.0


@functools.lru_cache(maxsize=64)
def _overshoot(model: TrackingModel, jerk: float, accel: float) -> float:
    ramp = min(accel / jerk, MAX_RAMP_S)
    plateau = jerk * ramp
    cases = (
        ((0.0, ramp, jerk),),                                        # step 0 -> accel
        ((0.0, ramp, -jerk), (ramp + 1.5, 3.0 * ramp + 1.5, jerk)),  # -accel -> +accel
    )
    return max(_response_peak(model, pieces, plateau) for pieces in cases)


def _response_peak(model: TrackingModel, pieces: tuple[tuple[float, float, float], ...],
                   plateau: float, dt_s: float = 5e-4, settle_s: float = 2.5) -> float:
    """Peak of the flown acceleration above ``plateau`` for the reference whose jerk is
    ``j`` on each ``(t0, t1, j)`` of ``pieces`` (0 elsewhere), from rest."""
    end = pieces[-1][1] + settle_s
    t = np.arange(int(np.ceil(end / dt_s))) * dt_s
    jr = np.zeros(len(t))
    for t0, t1, j in pieces:
        jr[(t >= t0) & (t < t1)] = j
    acc, _ = flown_acceleration(model, jr, dt_s)
    return max(float(np.max(acc)) - plateau, 0.0)


def flown_acceleration(model: TrackingModel, jerk_m_s3: NDArray[np.float64], dt_s: float
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The flown horizontal acceleration and velocity (each (N,), m/s^2 and m/s) of one axis
    for the reference jerk ``jerk_m_s3`` (N,) sampled every ``dt_s`` from rest (its
    acceleration, velocity and position by integration), through ``model``."""
    m = model
    jr = np.asarray(jerk_m_s3, dtype=float)
    ar = np.cumsum(jr) * dt_s
    vr = np.cumsum(ar) * dt_s
    pr = np.cumsum(vr) * dt_s
    g = m.gravity_m_s2
    k_sp = max(1, int(round(1.0 / (m.setpoint_rate_hz * dt_s))))
    k_c = max(1, int(round(1.0 / (m.control_rate_hz * dt_s))))
    dt_c = k_c * dt_s
    p = v = tilt = rate = ang_acc = integ = torque_cmd = 0.0
    hold = (0.0, 0.0, 0.0, 0.0)
    acc_out, vel_out = [0.0] * len(jr), [0.0] * len(jr)
    # (floats, not numpy scalars: the same numbers, several times faster)
    prl, vrl, arl, jrl = pr.tolist(), vr.tolist(), ar.tolist(), jr.tolist()
    for k in range(len(jr)):
        if k % k_sp == 0:
            hold = (prl[k], vrl[k], arl[k], jrl[k])
        if k % k_c == 0:
            v_sp = hold[1] + m.pos_p_1_s * (hold[0] - p)
            a_sp = hold[2] + m.vel_p_1_s * (v_sp - v) + integ
            integ += m.vel_i_1_s2 * (v_sp - v) * dt_c
            rate_sp = m.att_p_1_s * (math.atan(a_sp / g) - tilt)
            if m.jerk_feedforward:
                rate_sp += (hold[3] / g) / (1.0 + (hold[2] / g) ** 2)
            torque_cmd = m.rate_p_1_s * (rate_sp - rate)
        ang_acc += dt_s * (torque_cmd - ang_acc) / m.motor_time_constant_s
        rate += dt_s * ang_acc
        tilt += dt_s * rate
        acc = g * math.tan(tilt)
        v += dt_s * acc
        p += dt_s * v
        acc_out[k], vel_out[k] = acc, v
    return np.array(acc_out), np.array(vel_out)
