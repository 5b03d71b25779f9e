"""The attitude that produces a specific thrust with a heading (a multicopter's flatness).

The thrust axis (body -z) points along the specific thrust vector and the heading fixes the rest:
PX4's ``ControlMath::bodyzToAttitude``. simlink's position controller turns its thrust setpoint
into an attitude setpoint with it, and the states figure (:mod:`mission.plots.states`) turns a
plan's acceleration into its roll and pitch. NED; quaternions ``(w, x, y, z)``, body FRD -> NED.
"""

from __future__ import annotations

import math


def thrust_to_attitude(tn: float, te: float, td: float, yaw_ned_rad: float
                       ) -> tuple[float, float, float, float]:
    """The attitude quaternion (w, x, y, z), body FRD -> NED, whose -z axis points along the
    specific thrust vector (tn, te, td) with heading ``yaw_ned_rad`` (PX4 ``bodyzToAttitude``)."""
    n = math.sqrt(tn * tn + te * te + td * td)
    if n < 1e-9:
        zx, zy, zz = 0.0, 0.0, 1.0
    else:
        zx, zy, zz = -tn / n, -te / n, -td / n
    yx, yy = -math.sin(yaw_ned_rad), math.cos(yaw_ned_rad)
    # body_x = y_c x body_z
    xx, xy, xz = yy * zz, -yx * zz, yx * zy - yy * zx
    if zz < 0:
        xx, xy, xz = -xx, -xy, -xz
    xn = math.sqrt(xx * xx + xy * xy + xz * xz)
    if xn < 1e-9:
        xx, xy, xz = 0.0, 0.0, 1.0  # thrust horizontal: any x will do
        xn = 1.0
    xx, xy, xz = xx / xn, xy / xn, xz / xn
    # body_y = body_z x body_x
    bx, by, bz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
    return dcm_to_quat(xx, bx, zx, xy, by, zy, xz, bz, zz)


def dcm_to_quat(r00: float, r01: float, r02: float, r10: float, r11: float, r12: float,
                r20: float, r21: float, r22: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of a rotation matrix given row by row (Shepperd's method)."""
    tr = r00 + r11 + r22
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    if q[0] < 0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q
