"""OFFBOARD setpoints: SET_POSITION_TARGET_LOCAL_NED semantics, and the proof-of-life monitor.

:func:`setpoint_from_type_mask` turns the decoded fields of one SET_POSITION_TARGET_LOCAL_NED
(84) into an :class:`OffboardSetpoint` the way PX4's ``mavlink_receiver.cpp`` does (≥ v1.14):
every field whose ignore bit is set becomes "not requested"; frame LOCAL_NED (1) is taken as is;
BODY_NED (8) ignores position, turns the velocity by the current yaw (horizontal part) and the
acceleration by the full attitude; any other frame, FORCE_SET with acceleration, or a message
that requests none of position / velocity / acceleration is rejected. The MAVLink face calls it
and hands the result to ``Autopilot.offboard_setpoint``; a valid setpoint is OFFBOARD's proof of
life even when it is not flown yet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from mission.core.frames import wrap_pi
from mission.mavlink.vocabulary import MavFrame, PositionTargetTypemask
from simlink.errors import SimlinkError

MAV_FRAME_LOCAL_NED = int(MavFrame.LOCAL_NED)
MAV_FRAME_BODY_NED = int(MavFrame.BODY_NED)
_MASK = PositionTargetTypemask  # POSITION_TARGET_TYPEMASK bits: set = ignore

#: Sanity bounds: a value beyond these is a corrupt packet, not a setpoint.
MAX_ABS_POS_M = 1.0e6
MAX_ABS_VEL_M_S = 100.0
MAX_ABS_ACC_M_S2 = 100.0
MAX_ABS_YAW_RATE_RAD_S = 50.0


class OffboardSetpointError(SimlinkError, ValueError):
    """A SET_POSITION_TARGET_LOCAL_NED that PX4 would drop (the message says why)."""


@dataclass(frozen=True, eq=False)
class OffboardSetpoint:
    """One decoded offboard setpoint in local NED. ``None`` = not requested.

    Vectors are (3,) float arrays (m, m/s, m/s²); a NaN component inside a requested vector is
    left to the controller, as PX4 does. ``yaw_ned_rad`` is the heading (0 = north, CW).
    """

    pos_ned_m: NDArray[np.float64] | None = None
    vel_ned_m_s: NDArray[np.float64] | None = None
    acc_ned_m_s2: NDArray[np.float64] | None = None
    yaw_ned_rad: float | None = None
    yaw_rate_ned_rad_s: float | None = None
    type_mask: int = 0
    coordinate_frame: int = MAV_FRAME_LOCAL_NED

    @property
    def kind(self) -> str:
        """"pos", "vel", "acc", "pos+vel", "pos+vel+acc", ... (what it controls)."""
        parts = [n for n, v in (("pos", self.pos_ned_m), ("vel", self.vel_ned_m_s),
                                ("acc", self.acc_ned_m_s2)) if v is not None]
        return "+".join(parts)


def _vector(values: Sequence[float], mask: int, bits: tuple[int, int, int]
            ) -> NDArray[np.float64] | None:
    v = np.array([math.nan if mask & b else float(x) for x, b in zip(values, bits, strict=True)])
    return None if np.all(np.isnan(v)) else v


def _check(name: str, v: NDArray[np.float64] | None, bound: float) -> None:
    if v is None:
        return
    finite = v[~np.isnan(v)]
    if np.any(np.isinf(finite)) or np.any(np.abs(finite) > bound):
        raise OffboardSetpointError(f"SET_POSITION_TARGET_LOCAL_NED {name} = {v.tolist()}: "
                                    f"must be finite and within ±{bound:g}")


def _rot_body_to_ned(quat_wxyz: Sequence[float]) -> NDArray[np.float64]:
    w, x, y, z = (float(c) for c in quat_wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def setpoint_from_type_mask(type_mask: int, coordinate_frame: int,
                            pos_m: Sequence[float] = (0.0, 0.0, 0.0),
                            vel_m_s: Sequence[float] = (0.0, 0.0, 0.0),
                            acc_m_s2: Sequence[float] = (0.0, 0.0, 0.0),
                            yaw_rad: float = 0.0, yaw_rate_rad_s: float = 0.0, *,
                            vehicle_yaw_ned_rad: float = 0.0,
                            vehicle_quat_wxyz: Sequence[float] | None = None) -> OffboardSetpoint:
    """Decode one SET_POSITION_TARGET_LOCAL_NED as PX4 does.

    Parameters
    ----------
    type_mask : int
        POSITION_TARGET_TYPEMASK (bit set = ignore that field). E.g. 2552 position + yaw,
        2503 velocity + yaw, 3135 acceleration, 2496 position + velocity, 2048 everything + yaw.
    coordinate_frame : int
        MAV_FRAME_LOCAL_NED (1) or MAV_FRAME_BODY_NED (8).
    pos_m, vel_m_s, acc_m_s2 : sequence of 3 floats
        The message's ``x y z``, ``vx vy vz``, ``afx afy afz`` in ``coordinate_frame``.
    yaw_rad, yaw_rate_rad_s : float
        The message's ``yaw`` (NED heading) and ``yaw_rate``.
    vehicle_yaw_ned_rad : float
        The vehicle's current heading, to turn BODY_NED velocities into NED.
    vehicle_quat_wxyz : sequence of 4 floats, optional
        The vehicle's attitude (body → NED) to turn BODY_NED accelerations; default: level at
        ``vehicle_yaw_ned_rad``.

    Raises
    ------
    OffboardSetpointError
        Unsupported frame, acceleration as force, nothing requested, or absurd values.
    """
    mask = int(type_mask)
    frame = int(coordinate_frame)
    if frame not in (MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_NED):
        raise OffboardSetpointError(f"SET_POSITION_TARGET_LOCAL_NED coordinate_frame = {frame}: "
                                    "unsupported (use 1 LOCAL_NED or 8 BODY_NED)")
    pos = _vector(pos_m, mask, (_MASK.X_IGNORE, _MASK.Y_IGNORE, _MASK.Z_IGNORE))
    vel = _vector(vel_m_s, mask, (_MASK.VX_IGNORE, _MASK.VY_IGNORE, _MASK.VZ_IGNORE))
    acc = _vector(acc_m_s2, mask, (_MASK.AX_IGNORE, _MASK.AY_IGNORE, _MASK.AZ_IGNORE))
    if acc is not None and mask & _MASK.FORCE_SET:
        raise OffboardSetpointError(f"SET_POSITION_TARGET_LOCAL_NED type_mask = {mask}: "
                                    "force setpoints (FORCE_SET 512) not supported")
    _check("position", pos, MAX_ABS_POS_M)
    _check("velocity", vel, MAX_ABS_VEL_M_S)
    _check("acceleration", acc, MAX_ABS_ACC_M_S2)
    if frame == MAV_FRAME_BODY_NED:
        pos = None
        if vel is not None:
            c, s = math.cos(vehicle_yaw_ned_rad), math.sin(vehicle_yaw_ned_rad)
            vel = np.array([c * vel[0] - s * vel[1], s * vel[0] + c * vel[1], vel[2]])
        if acc is not None:
            if vehicle_quat_wxyz is None:
                half = vehicle_yaw_ned_rad / 2
                vehicle_quat_wxyz = (math.cos(half), 0.0, 0.0, math.sin(half))
            acc = _rot_body_to_ned(vehicle_quat_wxyz) @ acc
    if pos is None and vel is None and acc is None:
        raise OffboardSetpointError(f"SET_POSITION_TARGET_LOCAL_NED type_mask = {mask}, "
                                    f"frame {frame}: no position, velocity or acceleration")
    yaw = None if mask & _MASK.YAW_IGNORE else float(yaw_rad)
    yaw_rate = None if mask & _MASK.YAW_RATE_IGNORE else float(yaw_rate_rad_s)
    if yaw is not None:
        yaw = None if math.isnan(yaw) else yaw
        if yaw is not None and math.isinf(yaw):
            raise OffboardSetpointError(f"SET_POSITION_TARGET_LOCAL_NED yaw = {yaw}: "
                                        "must be finite")
        yaw = None if yaw is None else float(wrap_pi(yaw))
    if yaw_rate is not None:
        yaw_rate = None if math.isnan(yaw_rate) else yaw_rate
        if yaw_rate is not None and not abs(yaw_rate) <= MAX_ABS_YAW_RATE_RAD_S:
            raise OffboardSetpointError(f"SET_POSITION_TARGET_LOCAL_NED yaw_rate = {yaw_rate}: "
                                        f"must be within ±{MAX_ABS_YAW_RATE_RAD_S:g} rad/s")
    return OffboardSetpoint(pos, vel, acc, yaw, yaw_rate, mask, frame)


class ProofOfLife:
    """Tracks the offboard setpoint stream: fresh (> 2 Hz) or lost (older than COM_OF_LOSS_T).

    Parameters
    ----------
    fresh_s : float
        A stream counts as alive while its last setpoint is younger than this (0.5 s ↔ 2 Hz).
    """

    def __init__(self, fresh_s: float = 0.5):
        self.fresh_s = fresh_s
        self.last_t_s: float | None = None
        self.last: OffboardSetpoint | None = None
        self.count = 0

    def feed(self, sp: OffboardSetpoint, t_s: float) -> None:
        self.last = sp
        self.last_t_s = t_s if self.last_t_s is None else max(self.last_t_s, t_s)
        self.count += 1

    def age_s(self, t_s: float) -> float:
        return math.inf if self.last_t_s is None else max(t_s - self.last_t_s, 0.0)

    def alive(self, t_s: float) -> bool:
        """True while setpoints arrive at more than 2 Hz (the last one is fresh)."""
        return self.age_s(t_s) < self.fresh_s
