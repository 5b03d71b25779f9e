"""Rigid-body quadrotor dynamics: a pure state derivative and a fixed-step RK4 integrator.

Frames: inertial NED (x north, y east, z down) about the scenario origin, ground at z = 0; body
FRD (x forward, y right, z down); attitude a unit quaternion ``(w, x, y, z)`` rotating body to NED.
Model (the paper's eqs. 5-6 plus the parts it omits):

- rotor i: thrust ``k_F rpm_i^2`` along -z_body, reaction torque ``+-k_M rpm_i^2`` about z_body
  (CCW rotors 1, 2 push the body clockwise seen from above: +yaw in FRD);
- translational: ``m dv/dt = R(q) (0, 0, -T) - c (v - v_wind) + F_d + m g e_z``, linear drag with
  separate horizontal and vertical coefficients against the air-relative velocity;
- rotational: ``J dw/dt = tau - w x J w - c_w w + tau_d``;
- motors: first-order lag ``d rpm/dt = (rpm_cmd - rpm) / T_m``.

No clock, no I/O: :func:`derivative` and :func:`rk4_step` are functions of their arguments only.
The hot loop uses the flat-tuple forms (:func:`flat_derivative`, :func:`rk4_flat`) in plain Python
floats, since numpy calls on 3-vectors cost more than the arithmetic. Ground contact is a
projection applied after each step (:func:`ground_contact`), not a stiff spring: the vehicle
rests on the ground with no sinking and no bouncing.

State layout of the flat form (17 floats): ``pn pe pd vn ve vd qw qx qy qz p q r w1 w2 w3 w4``
(m, m/s, -, rad/s in FRD, rpm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from simlink.errors import ParameterError
from simlink.params import VehicleParams

STATE_SIZE = 17

FlatState = tuple[float, ...]


def _vec(value: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    a = np.array(value, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ParameterError(f"{name} = {value!r}: must have {n} elements")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"{name} = {value!r}: must be finite")
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class VehicleState:
    """The vehicle's state.

    Attributes
    ----------
    pos_ned_m : (3,) position of the centre of mass, NED, metres (ground at z = 0).
    vel_ned_m_s : (3,) velocity, NED, m/s.
    quat_wxyz : (4,) unit quaternion rotating body FRD to NED.
    omega_body_rad_s : (3,) body rates p, q, r about FRD axes, rad/s.
    motor_rpm : (4,) rotor speeds, rpm (PX4 quad-X motor order).
    """

    pos_ned_m: NDArray[np.float64]
    vel_ned_m_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    quat_wxyz: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0, 0, 0]))
    omega_body_rad_s: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    motor_rpm: NDArray[np.float64] = field(default_factory=lambda: np.zeros(4))

    def __post_init__(self) -> None:
        object.__setattr__(self, "pos_ned_m", _vec(self.pos_ned_m, 3, "pos_ned_m"))
        object.__setattr__(self, "vel_ned_m_s", _vec(self.vel_ned_m_s, 3, "vel_ned_m_s"))
        q = _vec(self.quat_wxyz, 4, "quat_wxyz")
        norm = float(np.linalg.norm(q))
        if norm < 1e-9:
            raise ParameterError(f"quat_wxyz = {self.quat_wxyz!r}: must be non-zero")
        q = q / norm
        q.setflags(write=False)
        object.__setattr__(self, "quat_wxyz", q)
        object.__setattr__(self, "omega_body_rad_s",
                           _vec(self.omega_body_rad_s, 3, "omega_body_rad_s"))
        object.__setattr__(self, "motor_rpm", _vec(self.motor_rpm, 4, "motor_rpm"))

    @classmethod
    def at_rest(cls, pos_ned_m: ArrayLike, yaw_ned_rad: float = 0.0) -> VehicleState:
        """Level, still, motors stopped, heading ``yaw_ned_rad`` (0 = north, clockwise)."""
        h = 0.5 * float(yaw_ned_rad)
        return cls(pos_ned_m, quat_wxyz=(math.cos(h), 0.0, 0.0, math.sin(h)))

    def to_flat(self) -> FlatState:
        """The 17-float tuple of the module docstring."""
        return tuple(float(x) for x in np.concatenate(
            [self.pos_ned_m, self.vel_ned_m_s, self.quat_wxyz, self.omega_body_rad_s,
             self.motor_rpm]))

    @classmethod
    def from_flat(cls, s: ArrayLike) -> VehicleState:
        a = np.asarray(s, dtype=float)
        if a.shape != (STATE_SIZE,):
            raise ParameterError(f"flat state shape {a.shape}: must be ({STATE_SIZE},)")
        return cls(a[0:3], a[3:6], a[6:10], a[10:13], a[13:17])


@dataclass(frozen=True)
class Disturbance:
    """What the air and the world do to the vehicle besides gravity.

    Attributes
    ----------
    wind_ned_m_s : (3,) air velocity, NED, m/s (drag acts on the velocity relative to it).
    force_ned_n : (3,) extra force on the centre of mass, NED, newtons.
    torque_body_n_m : (3,) extra torque tau_d, body FRD, N m.
    """

    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    force_ned_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_body_n_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_flat(self) -> tuple[float, ...]:
        """9 floats: wind (3), force (3), torque (3)."""
        return tuple(float(x) for x in (*self.wind_ned_m_s, *self.force_ned_n,
                                        *self.torque_body_n_m))


NO_DISTURBANCE = Disturbance()
_ZERO_DIST = NO_DISTURBANCE.to_flat()


def constants(params: VehicleParams) -> tuple[float, ...]:
    """The parameters the flat derivative needs, precomputed once per simulation."""
    p = params
    return (1.0 / p.mass_kg, p.inertia_xx_kg_m2, p.inertia_yy_kg_m2, p.inertia_zz_kg_m2,
            p.thrust_coeff_n_rpm2, p.moment_coeff_n_m_rpm2, p.arm_xy_m,
            1.0 / p.motor_time_constant_s, p.drag_xy_n_s_m, p.drag_z_n_s_m,
            p.drag_angular_n_m_s_rad, p.gravity_m_s2)


def flat_derivative(s: FlatState, cmd: tuple[float, float, float, float],
                    c: tuple[float, ...], d: tuple[float, ...]) -> list[float]:
    """d(state)/dt for the flat state ``s`` (17), motor commands ``cmd`` (4, rpm), constants
    ``c`` (from :func:`constants`) and disturbance ``d`` (9, :meth:`Disturbance.to_flat`)."""
    _pn, _pe, _pd, vn, ve, vd, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4 = s
    m_inv, jx, jy, jz, kf, km, a, tau_inv, cxy, cz, cang, g = c
    wn, we, wd, fn, fe, fd, txd, tyd, tzd = d
    s1 = w1 * w1
    s2 = w2 * w2
    s3 = w3 * w3
    s4 = w4 * w4
    thrust = kf * (s1 + s2 + s3 + s4)
    ak = a * kf
    tx = ak * (-s1 + s2 + s3 - s4) + txd - cang * p
    ty = ak * (s1 - s2 + s3 - s4) + tyd - cang * q
    tz = km * (s1 + s2 - s3 - s4) + tzd - cang * r
    # third column of R(q): the body z axis expressed in NED
    bzn = 2.0 * (qx * qz + qw * qy)
    bze = 2.0 * (qy * qz - qw * qx)
    bzd = 1.0 - 2.0 * (qx * qx + qy * qy)
    return [vn, ve, vd,
            (-thrust * bzn - cxy * (vn - wn) + fn) * m_inv,
            (-thrust * bze - cxy * (ve - we) + fe) * m_inv,
            (-thrust * bzd - cz * (vd - wd) + fd) * m_inv + g,
            0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q - qx * r + qz * p),
            0.5 * (qw * r + qx * q - qy * p),
            (tx - (jz - jy) * q * r) / jx,
            (ty - (jx - jz) * r * p) / jy,
            (tz - (jy - jx) * p * q) / jz,
            (cmd[0] - w1) * tau_inv, (cmd[1] - w2) * tau_inv,
            (cmd[2] - w3) * tau_inv, (cmd[3] - w4) * tau_inv]


def rk4_flat(s: FlatState, cmd: tuple[float, float, float, float], c: tuple[float, ...],
             d: tuple[float, ...], dt_s: float) -> list[float]:
    """One classical RK4 step of ``dt_s`` with the command and disturbance held; the quaternion
    is renormalised afterwards. Ground contact is not applied here."""
    f = flat_derivative
    h2 = 0.5 * dt_s
    k1 = f(s, cmd, c, d)
    k2 = f([x + h2 * k for x, k in zip(s, k1, strict=True)], cmd, c, d)
    k3 = f([x + h2 * k for x, k in zip(s, k2, strict=True)], cmd, c, d)
    k4 = f([x + dt_s * k for x, k in zip(s, k3, strict=True)], cmd, c, d)
    h6 = dt_s / 6.0
    out = [x + h6 * (a + 2.0 * (b + e) + g)
           for x, a, b, e, g in zip(s, k1, k2, k3, k4, strict=True)]
    qw, qx, qy, qz = out[6], out[7], out[8], out[9]
    n = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    out[6] = qw * n
    out[7] = qx * n
    out[8] = qy * n
    out[9] = qz * n
    return out


def ground_contact(s: list[float]) -> bool:
    """Project a state that went below the ground (NED z > 0) back onto it, in place.

    The vehicle comes to rest: z = 0, velocity and body rates zero, attitude levelled with the
    heading kept; rotor speeds untouched. Returns True when contact was made (the caller judges
    whether the touchdown was a landing or a crash *before* calling this).
    """
    if s[2] < 0.0:
        return False
    s[2] = 0.0
    s[3] = s[4] = s[5] = 0.0
    s[10] = s[11] = s[12] = 0.0
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    s[6] = math.cos(0.5 * yaw)
    s[7] = s[8] = 0.0
    s[9] = math.sin(0.5 * yaw)
    return True


def euler_flat(s: FlatState) -> tuple[float, float, float]:
    """(roll, pitch, yaw_ned) in radians, ZYX convention, from a flat state."""
    qw, qx, qy, qz = s[6], s[7], s[8], s[9]
    roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    sp = 2.0 * (qw * qy - qz * qx)
    pitch = math.asin(1.0 if sp > 1.0 else (-1.0 if sp < -1.0 else sp))
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return roll, pitch, yaw


def tilt_flat(s: FlatState) -> float:
    """Angle between body z and NED down, radians."""
    bzd = 1.0 - 2.0 * (s[7] * s[7] + s[8] * s[8])
    return math.acos(1.0 if bzd > 1.0 else (-1.0 if bzd < -1.0 else bzd))


def derivative(state: VehicleState, motor_rpm_cmd: ArrayLike, params: VehicleParams,
               disturbance: Disturbance = NO_DISTURBANCE) -> NDArray[np.float64]:
    """The state derivative (17,) in the flat layout of the module docstring.

    Parameters
    ----------
    state : the current state.
    motor_rpm_cmd : (4,) commanded rotor speeds, rpm (the motors follow with their lag).
    params : the airframe.
    disturbance : wind, extra force and torque.
    """
    cmd = _vec(motor_rpm_cmd, 4, "motor_rpm_cmd")
    return np.array(flat_derivative(state.to_flat(), tuple(cmd), constants(params),
                                    disturbance.to_flat()))


def rk4_step(state: VehicleState, motor_rpm_cmd: ArrayLike, params: VehicleParams,
             disturbance: Disturbance = NO_DISTURBANCE, dt_s: float = 0.002) -> VehicleState:
    """The state after one RK4 step of ``dt_s`` seconds (no ground contact)."""
    cmd = _vec(motor_rpm_cmd, 4, "motor_rpm_cmd")
    if not (math.isfinite(dt_s) and dt_s > 0):
        raise ParameterError(f"dt_s = {dt_s!r}: must be > 0")
    return VehicleState.from_flat(rk4_flat(state.to_flat(), tuple(cmd), constants(params),
                                           disturbance.to_flat(), dt_s))
