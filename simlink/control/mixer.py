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

from simlink.params import VehicleParams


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
        f_rp = tuple(base + s_rp * c for c in rp)
        yaw = (rz, rz, -rz, -rz)
        s_y = 1.0
        for f, c in zip(f_rp, yaw, strict=True):
            if c > 0 and f + c > f_max:
                s_y = min(s_y, max(f_max - f, 0.0) / c)
            elif c < 0 and f + c < f_min:
                s_y = min(s_y, max(f - f_min, 0.0) / -c)
        self.saturated = (s_rp < 1.0, s_rp < 1.0, s_y < 1.0)
        kf = self._kf
        lo, hi = self._rpm_min, self._rpm_max
        out = []
        for f, c in zip(f_rp, yaw, strict=True):
            rpm = math.sqrt(max(f + s_y * c, 0.0) / kf)
            out.append(min(max(rpm, lo), hi))
        return out[0], out[1], out[2], out[3]


def _scale(base: float, parts: tuple[float, ...], lo: float, hi: float) -> float:
    """Largest s in [0, 1] with lo <= base + s * part <= hi for every part."""
    s = 1.0
    for c in parts:
        if c > 0 and base + c > hi:
            s = min(s, (hi - base) / c)
        elif c < 0 and base + c < lo:
            s = min(s, (base - lo) / -c)
    return max(s, 0.0)
