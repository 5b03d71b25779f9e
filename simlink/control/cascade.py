"""The whole PX4-like multicopter cascade in one object, run once per control tick.

position P -> velocity PID -> acceleration (+ feed-forward) -> thrust vector and attitude (tilt
limit) -> quaternion attitude P -> body-rate PID -> mixer -> rotor speeds. Every stage runs at the
control rate (default 250 Hz, PX4's attitude rate). State (integrators, heading setpoint) lives
here; the vehicle state comes in as the dynamics' flat tuple (NED, see ``simlink.dynamics``).
"""

from __future__ import annotations

import math

from simlink.control.attitude import AttitudeControl, RateControl
from simlink.control.gains import DEFAULT_GAINS, Gains
from simlink.control.mixer import Mixer
from simlink.control.position import PositionControl, thrust_to_attitude
from simlink.control.setpoint import Setpoint
from simlink.params import PAPER_QUAD, VehicleParams


def _wrap(a: float) -> float:
    return math.pi - (math.pi - a) % (2.0 * math.pi)


class Controller:
    """The flight controller.

    Parameters
    ----------
    params : the airframe (the controller knows its mass, inertia and rotor constants).
    gains : the cascade gains.
    """

    def __init__(self, params: VehicleParams = PAPER_QUAD, gains: Gains = DEFAULT_GAINS):
        self.params = params
        self.gains = gains
        self.position = PositionControl(params, gains)
        self.attitude = AttitudeControl(gains)
        self.rate = RateControl(params, gains)
        self.mixer = Mixer(params)
        self._mass = params.mass_kg
        self.yaw_sp_ned_rad = 0.0
        self.thrust_sp_ned = (0.0, 0.0, -params.gravity_m_s2)
        self.att_sp_wxyz = (1.0, 0.0, 0.0, 0.0)
        self.rate_sp_rad_s = (0.0, 0.0, 0.0)

    def reset(self, yaw_ned_rad: float) -> None:
        """Zero all integrators and hold heading ``yaw_ned_rad`` (at arming, while landed)."""
        self.position.reset()
        self.rate.reset()
        self.yaw_sp_ned_rad = yaw_ned_rad

    def update(self, s: tuple[float, ...] | list[float], sp: Setpoint, dt_s: float
               ) -> tuple[float, float, float, float]:
        """Rotor-speed commands (rpm, 4) for flat state ``s`` and setpoint ``sp``."""
        if sp.yaw_ned_rad is not None:
            self.yaw_sp_ned_rad = sp.yaw_ned_rad
        elif sp.yaw_rate_ned_rad_s is not None:
            self.yaw_sp_ned_rad = _wrap(self.yaw_sp_ned_rad + sp.yaw_rate_ned_rad_s * dt_s)
        yaw_rate_ff = sp.yaw_rate_ned_rad_s or 0.0
        tn, te, td = self.position.update((s[0], s[1], s[2]), (s[3], s[4], s[5]), sp, dt_s)
        self.thrust_sp_ned = (tn, te, td)
        qd = thrust_to_attitude(tn, te, td, self.yaw_sp_ned_rad)
        self.att_sp_wxyz = qd
        q = (s[6], s[7], s[8], s[9])
        rate_sp = self.attitude.update(q, qd, yaw_rate_ff)
        self.rate_sp_rad_s = rate_sp
        tx, ty, tz = self.rate.update((s[10], s[11], s[12]), rate_sp, dt_s, self.mixer.saturated)
        thrust_n = self._mass * math.sqrt(tn * tn + te * te + td * td)
        return self.mixer.mix(thrust_n, tx, ty, tz)
