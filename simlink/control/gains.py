"""The flight controller's gains and limits, as documented data.

Like PX4's multicopter parameters (``MPC_*``, ``MC_*``), but in physical units: the position gain
turns metres of error into m/s, the velocity PID turns m/s into m/s^2, the attitude gain turns
radians into rad/s, and the rate PID turns rad/s into rad/s^2 (multiplied by the inertia in the
controller, so the gains do not depend on the airframe's size). Tuned for the paper's quadrotor
(``simlink.airframe.params.PAPER_QUAD``, motor lag 0.02 s, control at 250 Hz); the step-response
test in ``tests/simlink/control/test_control.py`` documents what they give.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from simlink.errors import ParameterError


@dataclass(frozen=True)
class Gains:
    """Cascade gains (PX4 parameter in brackets where there is one)."""

    pos_p_xy_1_s: float = 1.8  # MPC_XY_P
    pos_p_z_1_s: float = 1.8  # MPC_Z_P
    #: deceleration the position loop plans for far from its setpoint (square-root law beyond
    #: brake / P^2 = 1.2 m horizontally, 0.6 m vertically)
    pos_brake_xy_m_s2: float = 4.0
    pos_brake_z_m_s2: float = 2.0
    vel_p_xy_1_s: float = 5.0  # MPC_XY_VEL_P_ACC
    vel_i_xy_1_s2: float = 2.0  # MPC_XY_VEL_I_ACC
    vel_d_xy: float = 0.0  # MPC_XY_VEL_D_ACC (on the measured acceleration)
    vel_p_z_1_s: float = 6.0  # MPC_Z_VEL_P_ACC
    vel_i_z_1_s2: float = 3.0  # MPC_Z_VEL_I_ACC
    vel_d_z: float = 0.0  # MPC_Z_VEL_D_ACC
    vel_int_lim_m_s2: float = 4.0  # bound on each velocity integrator's acceleration
    vel_max_xy_m_s: float = 12.0  # MPC_XY_VEL_MAX
    vel_max_up_m_s: float = 3.0  # MPC_Z_VEL_MAX_UP
    vel_max_down_m_s: float = 2.0  # MPC_Z_VEL_MAX_DN
    tilt_max_rad: float = math.radians(35.0)  # MPC_TILTMAX_AIR
    thrust_max_frac: float = 0.95  # MPC_THR_MAX, fraction of the airframe's max thrust
    thrust_min_frac: float = 0.08  # MPC_THR_MIN
    #: expected linear drag per m/s of the velocity setpoint, fed forward as acceleration
    #: (the airframe's drag / mass; 0 disables it).
    drag_ff_xy_1_s: float = 0.16
    drag_ff_z_1_s: float = 0.20
    #: weight of the body-rate feed-forward from the setpoint's jerk (``Setpoint.jerk_ned_m_s3``,
    #: given by in-process trajectory flights only; 0 disables it)
    jerk_ff: float = 1.0
    #: the jerk fed forward is clipped to this magnitude (a trajectory glitch must not whip
    #: the attitude around)
    jerk_ff_max_m_s3: float = 20.0
    att_p_roll_1_s: float = 10.0  # MC_ROLL_P
    att_p_pitch_1_s: float = 10.0  # MC_PITCH_P
    att_p_yaw_1_s: float = 3.0  # MC_YAW_P (its ratio to roll/pitch is PX4's yaw weight)
    rate_max_rp_rad_s: float = math.radians(220.0)  # MC_ROLLRATE_MAX, MC_PITCHRATE_MAX
    rate_max_yaw_rad_s: float = math.radians(200.0)  # MC_YAWRATE_MAX
    rate_p_rp_1_s: float = 35.0  # MC_ROLLRATE_P (as angular acceleration per rad/s)
    rate_i_rp_1_s2: float = 30.0  # MC_ROLLRATE_I
    rate_d_rp: float = 0.0  # MC_ROLLRATE_D
    rate_p_yaw_1_s: float = 10.0  # MC_YAWRATE_P
    rate_i_yaw_1_s2: float = 5.0  # MC_YAWRATE_I
    rate_d_yaw: float = 0.0  # MC_YAWRATE_D
    rate_int_lim_rad_s2: float = 20.0  # MC_RR_INT_LIM, as angular acceleration

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ParameterError(f"Gains.{f.name} = {value!r}: must be a number")
            if not math.isfinite(value) or value < 0:
                raise ParameterError(f"Gains.{f.name} = {value!r}: must be finite and >= 0")
        if not 0 < self.tilt_max_rad < math.pi / 2:
            raise ParameterError(f"Gains.tilt_max_rad = {self.tilt_max_rad!r}: must be in "
                                 "(0, pi/2)")
        if not 0 < self.thrust_max_frac <= 1:
            raise ParameterError(f"Gains.thrust_max_frac = {self.thrust_max_frac!r}: must be "
                                 "in (0, 1]")
        if not self.thrust_min_frac < self.thrust_max_frac:
            raise ParameterError(f"Gains.thrust_min_frac = {self.thrust_min_frac!r}: must be "
                                 "below thrust_max_frac")
        for name in ("pos_p_xy_1_s", "pos_p_z_1_s", "pos_brake_xy_m_s2", "pos_brake_z_m_s2",
                     "vel_p_xy_1_s", "vel_p_z_1_s",
                     "att_p_roll_1_s", "att_p_pitch_1_s", "rate_p_rp_1_s", "rate_p_yaw_1_s"):
            if getattr(self, name) <= 0:
                raise ParameterError(f"Gains.{name} = {getattr(self, name)!r}: must be > 0")


DEFAULT_GAINS = Gains()
