"""The whole PX4-like multicopter cascade in one object, run once per control tick.

position P -> velocity PID -> acceleration (+ feed-forward) -> thrust vector and attitude (tilt
limit) -> quaternion attitude P -> body-rate PID -> mixer -> rotor speeds. Every stage runs at the
control rate (default 250 Hz, PX4's attitude rate). State (integrators, heading setpoint) lives
here; the vehicle state comes in as the dynamics' flat tuple (NED, see
``simlink.airframe.dynamics``).
"""

from __future__ import annotations

import math

from mission.core.attitude import thrust_to_attitude
from simlink.airframe.params import PAPER_QUAD, VehicleParams
from simlink.control.attitude import AttitudeControl, RateControl
from simlink.control.gains import DEFAULT_GAINS, Gains
from simlink.control.mixer import Mixer
from simlink.control.position import PositionControl
from simlink.control.setpoint import Setpoint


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
        jerk = sp.jerk_ned_m_s3
        if jerk is not None and self.gains.jerk_ff > 0:
            rate_sp = self._add_jerk_ff(q, (tn, te, td), jerk, yaw_rate_ff, rate_sp)
        self.rate_sp_rad_s = rate_sp
        tx, ty, tz = self.rate.update((s[10], s[11], s[12]), rate_sp, dt_s, self.mixer.saturated)
        thrust_n = self._mass * math.sqrt(tn * tn + te * te + td * td)
        return self.mixer.mix(thrust_n, tx, ty, tz)

    def _add_jerk_ff(self, q: tuple[float, float, float, float], t: tuple[float, float, float],
                     jerk: tuple[float, float, float], yaw_rate: float,
                     rate_sp: tuple[float, float, float]) -> tuple[float, float, float]:
        """Body-rate feed-forward turning the thrust axis as the setpoint jerk turns it.

        The desired body z is ``b = -t / |t|`` (t the specific thrust vector), so
        ``db/dt = -(j - t_hat (t_hat . j)) / |t|`` for the jerk j; the body rates that turn the
        current body z that way are ``(p, q) = (-v_y, v_x)`` with ``v = R^T db/dt``.
        """
        tn, te, td = t
        n = math.sqrt(tn * tn + te * te + td * td)
        if n < 1e-6:
            return rate_sp
        jn, je, jd = (0.0 if x != x else x for x in jerk)
        jm = math.sqrt(jn * jn + je * je + jd * jd)
        if jm > self.gains.jerk_ff_max_m_s3:
            c = self.gains.jerk_ff_max_m_s3 / jm
            jn, je, jd = jn * c, je * c, jd * c
        ux, uy, uz = tn / n, te / n, td / n
        along = ux * jn + uy * je + uz * jd
        k = -self.gains.jerk_ff / n
        bx, by, bz = k * (jn - ux * along), k * (je - uy * along), k * (jd - uz * along)
        # the yaw-rate feed-forward already swings a tilted thrust axis about the vertical:
        # r e_z x b with b = -t_hat; feed forward only the rest
        bx -= yaw_rate * uy
        by += yaw_rate * ux
        w, x, y, z = q
        # v = R^T b_dot: rows of R^T are the columns of R
        vx = (1 - 2 * (y * y + z * z)) * bx + 2 * (x * y + w * z) * by + 2 * (x * z - w * y) * bz
        vy = 2 * (x * y - w * z) * bx + (1 - 2 * (x * x + z * z)) * by + 2 * (y * z + w * x) * bz
        m = self.gains.rate_max_rp_rad_s
        p, q_ = rate_sp[0] - vy, rate_sp[1] + vx
        return (-m if p < -m else (m if p > m else p), -m if q_ < -m else (m if q_ > m else q_),
                rate_sp[2])
