"""Attitude and body-rate control: quaternion attitude P -> body-rate PID -> torque.

The attitude law is PX4's ``AttitudeControl`` (Brescianini, Hehn, D'Andrea, "Nonlinear Quadrocopter
Attitude Control", ETH 2013): the reduced attitude (thrust direction) is corrected at full gain and
the heading with the lower yaw gain, by splitting the setpoint into the shortest tilt rotation and
a yaw rotation weighted by ``yaw_w = K_yaw / K_roll_pitch``. The error quaternion's vector part
times the gains gives the body-rate setpoint, plus the yaw-rate feed-forward rotated into the body
frame. The rate PID (PX4 ``RateControl``) produces an angular acceleration which is turned into a
torque with the inertia plus gyroscopic compensation. Quaternions are ``(w, x, y, z)``, body FRD
to NED; plain floats for speed.
"""

from __future__ import annotations

import math

from simlink.airframe.params import VehicleParams
from simlink.control.gains import Gains

Quat = tuple[float, float, float, float]


def quat_mul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def quat_conj(a: Quat) -> Quat:
    return (a[0], -a[1], -a[2], -a[3])


def quat_dcm_z(q: Quat) -> tuple[float, float, float]:
    """Third column of the rotation matrix: body z in the world frame."""
    w, x, y, z = q
    return (2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y))


def quat_between(u: tuple[float, float, float], v: tuple[float, float, float]) -> Quat:
    """Shortest rotation taking unit vector u to unit vector v."""
    cx, cy, cz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
    d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    if cx * cx + cy * cy + cz * cz < 1e-12 and d < 0:
        # opposite: rotate by pi about any axis orthogonal to u
        ax, ay, az = (0.0, -u[2], u[1]) if abs(u[0]) < 0.9 else (-u[2], 0.0, u[0])
        n = math.sqrt(ax * ax + ay * ay + az * az)
        return (0.0, ax / n, ay / n, az / n)
    w = d + math.sqrt(d * d + cx * cx + cy * cy + cz * cz)
    n = math.sqrt(w * w + cx * cx + cy * cy + cz * cz)
    return (w / n, cx / n, cy / n, cz / n)


class AttitudeControl:
    """Quaternion attitude P; :meth:`update` returns the body-rate setpoint (rad/s, FRD)."""

    def __init__(self, gains: Gains):
        rp = 0.5 * (gains.att_p_roll_1_s + gains.att_p_pitch_1_s)
        self._k = (gains.att_p_roll_1_s, gains.att_p_pitch_1_s, rp)
        self._yaw_w = min(max(gains.att_p_yaw_1_s / rp, 0.0), 1.0)
        self._rmax = (gains.rate_max_rp_rad_s, gains.rate_max_rp_rad_s, gains.rate_max_yaw_rad_s)

    def update(self, q: Quat, qd: Quat, yaw_rate_ned_rad_s: float = 0.0
               ) -> tuple[float, float, float]:
        """Body-rate setpoint steering attitude ``q`` to ``qd`` (both body -> NED)."""
        w, x, y, z = q
        dw, dx, dy, dz = qd
        # current and desired thrust axes (third columns of the rotation matrices)
        ex, ey, ez = 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y)
        fx, fy, fz = (2.0 * (dx * dz + dw * dy), 2.0 * (dy * dz - dw * dx),
                      1.0 - 2.0 * (dx * dx + dy * dy))
        red = quat_between((ex, ey, ez), (fx, fy, fz))
        red = qd if abs(red[1]) > 1 - 1e-5 or abs(red[2]) > 1 - 1e-5 else quat_mul(red, q)
        mix = quat_mul(quat_conj(red), qd)
        if mix[0] < 0:
            mix = (-mix[0], -mix[1], -mix[2], -mix[3])
        mw = mix[0] if mix[0] < 1.0 else 1.0
        mz = -1.0 if mix[3] < -1.0 else (1.0 if mix[3] > 1.0 else mix[3])
        yw = self._yaw_w
        qd2 = quat_mul(red, (math.cos(yw * math.acos(mw)), 0.0, 0.0, math.sin(yw * math.asin(mz))))
        # qe = q^-1 * qd2, vector part only
        aw, ax, ay, az = qd2
        qw_e = w * aw + x * ax + y * ay + z * az
        qx_e = w * ax - x * aw - y * az + z * ay
        qy_e = w * ay + x * az - y * aw - z * ax
        qz_e = w * az - x * ay + y * ax - z * aw
        sgn = 2.0 if qw_e >= 0 else -2.0
        k = self._k
        # yaw-rate feed-forward: the world z axis seen in the body frame (third row of R)
        gx, gy, gz = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
        r = yaw_rate_ned_rad_s
        o0 = sgn * qx_e * k[0] + gx * r
        o1 = sgn * qy_e * k[1] + gy * r
        o2 = sgn * qz_e * k[2] + gz * r
        m0, m1, m2 = self._rmax
        return (-m0 if o0 < -m0 else (m0 if o0 > m0 else o0),
                -m1 if o1 < -m1 else (m1 if o1 > m1 else o1),
                -m2 if o2 < -m2 else (m2 if o2 > m2 else o2))


class RateControl:
    """Body-rate PID with saturation-aware integrators; :meth:`update` returns torque (N m)."""

    def __init__(self, params: VehicleParams, gains: Gains):
        g = gains
        self._kp = (g.rate_p_rp_1_s, g.rate_p_rp_1_s, g.rate_p_yaw_1_s)
        self._ki = (g.rate_i_rp_1_s2, g.rate_i_rp_1_s2, g.rate_i_yaw_1_s2)
        self._kd = (g.rate_d_rp, g.rate_d_rp, g.rate_d_yaw)
        self._lim = g.rate_int_lim_rad_s2
        self._j = (params.inertia_xx_kg_m2, params.inertia_yy_kg_m2, params.inertia_zz_kg_m2)
        self.reset()

    def reset(self) -> None:
        self.integral = [0.0, 0.0, 0.0]
        self._prev: tuple[float, float, float] | None = None

    def update(self, rate: tuple[float, ...], rate_sp: tuple[float, float, float], dt_s: float,
               saturated: tuple[bool, bool, bool] = (False, False, False)
               ) -> tuple[float, float, float]:
        """Torque (3,) body FRD, N m, from measured body ``rate`` and ``rate_sp`` (rad/s).

        ``saturated`` (from the mixer's last output) freezes the integrator of that axis.
        """
        p, q, r = rate[0], rate[1], rate[2]
        prev = self._prev
        self._prev = (p, q, r)
        alpha = [0.0, 0.0, 0.0]
        meas = (p, q, r)
        for i in range(3):
            e = rate_sp[i] - meas[i]
            d = 0.0 if prev is None or dt_s <= 0 else (meas[i] - prev[i]) / dt_s
            alpha[i] = self._kp[i] * e + self.integral[i] - self._kd[i] * d
            if not saturated[i]:
                x = self.integral[i] + self._ki[i] * e * dt_s
                self.integral[i] = min(max(x, -self._lim), self._lim)
        jx, jy, jz = self._j
        return (jx * alpha[0] + (jz - jy) * q * r,
                jy * alpha[1] + (jx - jz) * r * p,
                jz * alpha[2] + (jy - jx) * p * q)
