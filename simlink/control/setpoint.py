"""A flight-controller setpoint as PX4 offboard accepts it (SET_POSITION_TARGET_LOCAL_NED).

Any of position, velocity and acceleration may be given, each a NED 3-vector; a NaN element
leaves that axis to the next field down, exactly like an ignored field of the MAVLink type mask:

- position given on an axis: position control, velocity and acceleration on that axis are
  feed-forward;
- else velocity given: velocity control, acceleration feed-forward;
- else acceleration given: the acceleration is commanded directly;
- nothing on an axis: that axis brakes to zero velocity.

Heading: ``yaw_ned_rad`` (0 = north, clockwise) and/or ``yaw_rate_ned_rad_s``; with only a rate the
heading setpoint is integrated from it; with neither the heading is held.

``jerk_ned_m_s3`` is not in MAVLink: a timed trajectory flown in-process
(``simlink.vehicle.flight``) may give it, and the controller then feeds the thrust direction's rate
of turn forward to the body rates (differential flatness), which removes most of the attitude loop's
lag.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simlink.errors import ParameterError

Vec3 = tuple[float, float, float]


def _vec3(value: object, name: str) -> Vec3 | None:
    if value is None:
        return None
    try:
        a, b, c = (float(x) for x in value)  # type: ignore[union-attr]
    except (TypeError, ValueError) as e:
        raise ParameterError(f"Setpoint.{name} = {value!r}: must be 3 numbers (NaN = unset)"
                             ) from e
    out = (a, b, c)
    if any(math.isinf(x) for x in out):
        raise ParameterError(f"Setpoint.{name} = {value!r}: must be finite or NaN")
    return out


def _scalar(value: object, name: str) -> float | None:
    if value is None:
        return None
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError) as e:
        raise ParameterError(f"Setpoint.{name} = {value!r}: must be a number") from e
    if math.isinf(x):
        raise ParameterError(f"Setpoint.{name} = {value!r}: must be finite")
    return None if math.isnan(x) else x


@dataclass(frozen=True)
class Setpoint:
    """Offboard setpoint, NED: metres, m/s, m/s^2, radians, rad/s. ``None`` = not given."""

    pos_ned_m: Vec3 | None = None
    vel_ned_m_s: Vec3 | None = None
    acc_ned_m_s2: Vec3 | None = None
    yaw_ned_rad: float | None = None
    yaw_rate_ned_rad_s: float | None = None
    jerk_ned_m_s3: Vec3 | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_ned_m", _vec3(self.pos_ned_m, "pos_ned_m"))
        object.__setattr__(self, "vel_ned_m_s", _vec3(self.vel_ned_m_s, "vel_ned_m_s"))
        object.__setattr__(self, "acc_ned_m_s2", _vec3(self.acc_ned_m_s2, "acc_ned_m_s2"))
        object.__setattr__(self, "jerk_ned_m_s3", _vec3(self.jerk_ned_m_s3, "jerk_ned_m_s3"))
        object.__setattr__(self, "yaw_ned_rad", _scalar(self.yaw_ned_rad, "yaw_ned_rad"))
        object.__setattr__(self, "yaw_rate_ned_rad_s",
                           _scalar(self.yaw_rate_ned_rad_s, "yaw_rate_ned_rad_s"))

    @classmethod
    def position(cls, north_m: float, east_m: float, down_m: float,
                 yaw_ned_rad: float | None = None) -> Setpoint:
        """Hold a position (the PX4 ``PositionNedYaw`` of MAVSDK)."""
        return cls(pos_ned_m=(north_m, east_m, down_m), yaw_ned_rad=yaw_ned_rad)

    @classmethod
    def velocity(cls, north_m_s: float, east_m_s: float, down_m_s: float,
                 yaw_ned_rad: float | None = None) -> Setpoint:
        """Fly a velocity (``VelocityNedYaw``)."""
        return cls(vel_ned_m_s=(north_m_s, east_m_s, down_m_s), yaw_ned_rad=yaw_ned_rad)
