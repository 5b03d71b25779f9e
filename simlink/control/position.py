"""Position and velocity control: position P -> velocity PID -> acceleration -> thrust vector.

Follows PX4's ``PositionControl`` (src/modules/mc_pos_control): the position error times a gain
plus the velocity feed-forward gives the velocity setpoint (limited; far from the setpoint the
gain gives way to a square-root law ``v = sqrt(2 a_brake (d - d_lin / 2))``, ArduPilot's
``sqrt_controller``, so a large position step does not overshoot), a PID on the velocity error
plus the acceleration feed-forward gives the acceleration setpoint, and the thrust vector that
produces it is limited with vertical priority (thrust magnitude, then tilt). The velocity
integrators use PX4's anti-reset-windup: the integrated error is corrected by what the limits
cut off, so saturation does not wind them up. All vectors NED, plain floats for speed.
"""

from __future__ import annotations

import math

from simlink.airframe.params import VehicleParams
from simlink.control.gains import Gains
from simlink.control.setpoint import Setpoint

_NAN = float("nan")


class PositionControl:
    """Stateful position/velocity loop; :meth:`update` returns the specific thrust vector.

    Parameters
    ----------
    params : the airframe (mass, gravity and thrust range set the limits).
    gains : the cascade gains.
    """

    def __init__(self, params: VehicleParams, gains: Gains):
        g = gains
        self._kp = (g.pos_p_xy_1_s, g.pos_p_xy_1_s, g.pos_p_z_1_s)
        self._kv = (g.vel_p_xy_1_s, g.vel_p_xy_1_s, g.vel_p_z_1_s)
        self._ki = (g.vel_i_xy_1_s2, g.vel_i_xy_1_s2, g.vel_i_z_1_s2)
        self._kd = (g.vel_d_xy, g.vel_d_xy, g.vel_d_z)
        self._drag = (g.drag_ff_xy_1_s, g.drag_ff_xy_1_s, g.drag_ff_z_1_s)
        self._int_lim = g.vel_int_lim_m_s2
        self._vmax_xy = g.vel_max_xy_m_s
        self._vmax_up = g.vel_max_up_m_s
        self._vmax_dn = g.vel_max_down_m_s
        self._tan_tilt = math.tan(g.tilt_max_rad)
        self._brake_xy = g.pos_brake_xy_m_s2
        self._brake_z = g.pos_brake_z_m_s2
        # where the square-root law takes over from the linear P (same speed and slope there)
        self._lin_xy = g.pos_brake_xy_m_s2 / g.pos_p_xy_1_s ** 2
        self._lin_z = g.pos_brake_z_m_s2 / g.pos_p_z_1_s ** 2
        self._g = params.gravity_m_s2
        self._t_max = g.thrust_max_frac * params.max_thrust_n / params.mass_kg
        self._t_min = g.thrust_min_frac * params.max_thrust_n / params.mass_kg
        self.reset()

    def reset(self) -> None:
        """Zero the integrators (on the ground, at arming)."""
        self.integral = [0.0, 0.0, 0.0]
        self._v_prev: tuple[float, float, float] | None = None

    def update(self, pos: tuple[float, ...], vel: tuple[float, ...], sp: Setpoint,
               dt_s: float) -> tuple[float, float, float]:
        """One control step.

        Parameters
        ----------
        pos, vel : (3,) NED position (m) and velocity (m/s) of the vehicle.
        sp : the setpoint.
        dt_s : time since the last step.

        Returns
        -------
        (3,) limited specific thrust vector, NED, m/s^2 (hover: (0, 0, -g)).
        """
        psp = sp.pos_ned_m or _UNSET
        vff = sp.vel_ned_m_s or _UNSET
        aff = sp.acc_ned_m_s2 or _UNSET
        kp, kv, ki = self._kp, self._kv, self._ki
        # velocity setpoint per axis (NaN: not velocity-controlled)
        v0 = _vsp(psp[0], vff[0], pos[0], kp[0])
        v1 = _vsp(psp[1], vff[1], pos[1], kp[1])
        v2 = _vsp(psp[2], vff[2], pos[2], kp[2])
        if psp[0] == psp[0] and psp[1] == psp[1]:
            # far from the setpoint: a square-root law, so the vehicle can still brake in time
            en, ee = psp[0] - pos[0], psp[1] - pos[1]
            dist = math.hypot(en, ee)
            if dist > self._lin_xy:
                k = math.sqrt(2.0 * self._brake_xy * (dist - 0.5 * self._lin_xy)) / dist
                v0 += (k - kp[0]) * en
                v1 += (k - kp[1]) * ee
        if psp[2] == psp[2]:
            ed = psp[2] - pos[2]
            if abs(ed) > self._lin_z:
                k = math.sqrt(2.0 * self._brake_z * (abs(ed) - 0.5 * self._lin_z)) / abs(ed)
                v2 += (k - kp[2]) * ed
        if v0 == v0 and v1 == v1:
            h = math.hypot(v0, v1)
            if h > self._vmax_xy:
                k = self._vmax_xy / h
                v0 *= k
                v1 *= k
        if v2 == v2:
            v2 = -self._vmax_up if v2 < -self._vmax_up else (
                self._vmax_dn if v2 > self._vmax_dn else v2)
        vp = self._v_prev
        if vp is None or dt_s <= 0:
            dv = (0.0, 0.0, 0.0)
        else:
            dv = ((vel[0] - vp[0]) / dt_s, (vel[1] - vp[1]) / dt_s, (vel[2] - vp[2]) / dt_s)
        self._v_prev = (vel[0], vel[1], vel[2])
        integ = self.integral
        vsp = (v0, v1, v2)
        acc = [0.0, 0.0, 0.0]
        for i in range(3):
            v = vsp[i]
            a = aff[i]
            if v == v:
                acc[i] = (kv[i] * (v - vel[i]) + integ[i] - self._kd[i] * dv[i]
                          + (a if a == a else 0.0) + self._drag[i] * v)
            elif a == a:
                acc[i] = a
            else:
                acc[i] = -kv[i] * vel[i]
        # thrust vector with vertical priority
        tn, te, td = acc[0], acc[1], acc[2] - self._g
        td = -self._t_max if td < -self._t_max else (-self._t_min if td > -self._t_min else td)
        h = math.hypot(tn, te)
        h_max = -td * self._tan_tilt
        room = self._t_max * self._t_max - td * td
        if h_max * h_max > room:
            h_max = math.sqrt(room) if room > 0 else 0.0
        if h > h_max:
            k = h_max / h
            tn *= k
            te *= k
        produced = (tn, te, td + self._g)
        lim = self._int_lim
        for i in range(3):
            v = vsp[i]
            if v == v:
                # PX4 ARW: integrate the error corrected by what the limits removed
                e = v - vel[i] + (produced[i] - acc[i]) / kv[i]
                x = integ[i] + ki[i] * e * dt_s
                integ[i] = -lim if x < -lim else (lim if x > lim else x)
        return tn, te, td


_UNSET = (_NAN, _NAN, _NAN)


def _vsp(p_sp: float, v_ff: float, p: float, kp: float) -> float:
    """Velocity setpoint of one axis: position P plus feed-forward, or the velocity, or NaN."""
    if p_sp == p_sp:
        return kp * (p_sp - p) + (v_ff if v_ff == v_ff else 0.0)
    return v_ff
