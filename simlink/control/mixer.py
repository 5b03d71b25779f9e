"""The quad-X mixer: collective thrust and body torques -> four rotor speeds, with saturation.

Allocation for PX4's quad-X layout (motor 1 front-right CCW, 2 rear-left CCW, 3 front-left CW,
4 rear-right CW), arm ``a = wheelbase / (2 sqrt 2)`` about x and y, ``k = k_M / k_F``::

    T   = f1 + f2 + f3 + f4
    t_x = a (-f1 + f2 + f3 - f4)
    t_y = a ( f1 - f2 + f3 - f4)
    t_z = k ( f1 + f2 - f3 - f4)

Saturation (as PX4 without airmode): the collective thrust is kept (clipped to what the rotors can
give), roll and pitch are scaled down only if they alone do not fit, and yaw gets whatever room
is left - yaw is given up first. Rotor speed = sqrt(f / k_F), clipped to [rpm_min, rpm_max].
"""

from __future__ import annotations

import math

from simlink.airframe.params import VehicleParams


class Mixer:
    """Maps (thrust N, torque N m FRD) to rotor-speed commands (rpm)."""

    def __init__(self, params: VehicleParams):
        self._kf = params.thrust_coeff_n_rpm2
        self._inv_a = 1.0 / params.arm_xy_m
        self._inv_k = params.thrust_coeff_n_rpm2 / params.moment_coeff_n_m_rpm2
        self._rpm_min = params.rpm_min
        self._rpm_max = params.rpm_max
        self._f_min = self._kf * params.rpm_min ** 2
        self._f_max = self._kf * params.rpm_max ** 2
        #: per axis (roll, pitch, yaw): True when the last call could not give all it was asked
        self.saturated = (False, False, False)

    def mix(self, thrust_n: float, tx: float, ty: float, tz: float
            ) -> tuple[float, float, float, float]:
        """Rotor-speed commands (4,) in rpm for thrust ``thrust_n`` and torque (tx, ty, tz)."""
        f_min, f_max = self._f_min, self._f_max
        base = min(max(0.25 * thrust_n, f_min), f_max)
        rx = 0.25 * tx * self._inv_a
        ry = 0.25 * ty * self._inv_a
        rz = 0.25 * tz * self._inv_k
        # roll/pitch contributions of each motor
        rp = (-rx + ry, rx - ry, rx + ry, -rx - ry)
        s_rp = _scale(base, rp, f_min, f_max)
        f1, f2, f3, f4 = (base + s_rp * rp[0], base + s_rp * rp[1], base + s_rp * rp[2],
                          base + s_rp * rp[3])
        # yaw: +rz on motors 1, 2 and -rz on 3, 4, scaled into the room left
        s_y = 1.0
        if rz > 0:
            room = min(f_max - max(f1, f2), min(f3, f4) - f_min)
            if rz > room:
                s_y = max(room, 0.0) / rz
        elif rz < 0:
            room = min(min(f1, f2) - f_min, f_max - max(f3, f4))
            if -rz > room:
                s_y = max(room, 0.0) / -rz
        self.saturated = (s_rp < 1.0, s_rp < 1.0, s_y < 1.0)
        y = s_y * rz
        inv_kf = 1.0 / self._kf
        lo, hi = self._rpm_min, self._rpm_max
        o1 = math.sqrt(max(f1 + y, 0.0) * inv_kf)
        o2 = math.sqrt(max(f2 + y, 0.0) * inv_kf)
        o3 = math.sqrt(max(f3 - y, 0.0) * inv_kf)
        o4 = math.sqrt(max(f4 - y, 0.0) * inv_kf)
        return (lo if o1 < lo else (hi if o1 > hi else o1),
                lo if o2 < lo else (hi if o2 > hi else o2),
                lo if o3 < lo else (hi if o3 > hi else o3),
                lo if o4 < lo else (hi if o4 > hi else o4))


def _scale(base: float, parts: tuple[float, ...], lo: float, hi: float) -> float:
    """Largest s in [0, 1] with lo <= base + s * part <= hi for every part."""
    s = 1.0
    for c in parts:
        if c > 0 and base + c > hi:
            s = min(s, (hi - base) / c)
        elif c < 0 and base + c < lo:
            s = min(s, (base - lo) / -c)
    return max(s, 0.0)
