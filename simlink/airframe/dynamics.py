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

from simlink.airframe.params import VehicleParams
from simlink.errors import ParameterError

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


def _wrench(w1: float, w2: float, w3: float, w4: float, kf: float, ak: float, km: float
            ) -> tuple[float, float, float, float]:
    """Collective thrust (N) and rotor torques (N m, FRD) at rotor speeds w1..w4 (rpm)."""
    s1, s2, s3, s4 = w1 * w1, w2 * w2, w3 * w3, w4 * w4
    return (kf * (s1 + s2 + s3 + s4), ak * (-s1 + s2 + s3 - s4), ak * (s1 - s2 + s3 - s4),
            km * (s1 + s2 - s3 - s4))


def _rigid(vn: float, ve: float, vd: float, qw: float, qx: float, qy: float, qz: float,
           p: float, q: float, r: float, wr: tuple[float, float, float, float],
           c: tuple[float, ...], d: tuple[float, ...]) -> tuple[float, ...]:
    """Derivatives of velocity, quaternion and body rates (10) under wrench ``wr``."""
    m_inv, jx, jy, jz, _kf, _km, _a, _ti, cxy, cz, cang, g = c
    thrust, tx, ty, tz = wr
    bzn = 2.0 * (qx * qz + qw * qy)
    bze = 2.0 * (qy * qz - qw * qx)
    bzd = 1.0 - 2.0 * (qx * qx + qy * qy)
    return ((-thrust * bzn - cxy * (vn - d[0]) + d[3]) * m_inv,
            (-thrust * bze - cxy * (ve - d[1]) + d[4]) * m_inv,
            (-thrust * bzd - cz * (vd - d[2]) + d[5]) * m_inv + g,
            0.5 * (-qx * p - qy * q - qz * r),
            0.5 * (qw * p + qy * r - qz * q),
            0.5 * (qw * q - qx * r + qz * p),
            0.5 * (qw * r + qx * q - qy * p),
            (tx + d[6] - cang * p - (jz - jy) * q * r) / jx,
            (ty + d[7] - cang * q - (jx - jz) * r * p) / jy,
            (tz + d[8] - cang * r - (jy - jx) * p * q) / jz)


def rk4_flat(s: FlatState, cmd: tuple[float, float, float, float], c: tuple[float, ...],
             d: tuple[float, ...], dt_s: float) -> list[float]:
    """One classical RK4 step of ``dt_s`` with the command and disturbance held; the quaternion
    is renormalised afterwards. Ground contact is not applied here.

    The motor lag is linear with the command held, so the rotor speeds at the RK4 stage times
    are taken from its exact solution; the rigid body is integrated by RK4 under the
    corresponding wrenches. This equals RK4 on :func:`flat_derivative` up to the integration
    error and costs a third less.
    """
    pn, pe, pd, vn, ve, vd, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4 = s
    kf, km, ak, tau_inv = c[4], c[5], c[6] * c[4], c[7]
    c1, c2, c3, c4 = cmd
    eh = math.exp(-0.5 * dt_s * tau_inv)
    ef = eh * eh
    wr0 = _wrench(w1, w2, w3, w4, kf, ak, km)
    wrh = _wrench(c1 + (w1 - c1) * eh, c2 + (w2 - c2) * eh, c3 + (w3 - c3) * eh,
                  c4 + (w4 - c4) * eh, kf, ak, km)
    e1, e2, e3, e4 = c1 + (w1 - c1) * ef, c2 + (w2 - c2) * ef, c3 + (w3 - c3) * ef, \
        c4 + (w4 - c4) * ef
    wrf = _wrench(e1, e2, e3, e4, kf, ak, km)
    h = 0.5 * dt_s
    k1 = _rigid(vn, ve, vd, qw, qx, qy, qz, p, q, r, wr0, c, d)
    v2n, v2e, v2d = vn + h * k1[0], ve + h * k1[1], vd + h * k1[2]
    k2 = _rigid(v2n, v2e, v2d, qw + h * k1[3], qx + h * k1[4], qy + h * k1[5], qz + h * k1[6],
                p + h * k1[7], q + h * k1[8], r + h * k1[9], wrh, c, d)
    v3n, v3e, v3d = vn + h * k2[0], ve + h * k2[1], vd + h * k2[2]
    k3 = _rigid(v3n, v3e, v3d, qw + h * k2[3], qx + h * k2[4], qy + h * k2[5], qz + h * k2[6],
                p + h * k2[7], q + h * k2[8], r + h * k2[9], wrh, c, d)
    v4n, v4e, v4d = vn + dt_s * k3[0], ve + dt_s * k3[1], vd + dt_s * k3[2]
    k4 = _rigid(v4n, v4e, v4d, qw + dt_s * k3[3], qx + dt_s * k3[4], qy + dt_s * k3[5],
                qz + dt_s * k3[6], p + dt_s * k3[7], q + dt_s * k3[8], r + dt_s * k3[9],
                wrf, c, d)
    h6 = dt_s / 6.0
    nqw = qw + h6 * (k1[3] + 2.0 * (k2[3] + k3[3]) + k4[3])
    nqx = qx + h6 * (k1[4] + 2.0 * (k2[4] + k3[4]) + k4[4])
    nqy = qy + h6 * (k1[5] + 2.0 * (k2[5] + k3[5]) + k4[5])
    nqz = qz + h6 * (k1[6] + 2.0 * (k2[6] + k3[6]) + k4[6])
    n = 1.0 / math.sqrt(nqw * nqw + nqx * nqx + nqy * nqy + nqz * nqz)
    return [pn + h6 * (vn + 2.0 * (v2n + v3n) + v4n),
            pe + h6 * (ve + 2.0 * (v2e + v3e) + v4e),
            pd + h6 * (vd + 2.0 * (v2d + v3d) + v4d),
            vn + h6 * (k1[0] + 2.0 * (k2[0] + k3[0]) + k4[0]),
            ve + h6 * (k1[1] + 2.0 * (k2[1] + k3[1]) + k4[1]),
            vd + h6 * (k1[2] + 2.0 * (k2[2] + k3[2]) + k4[2]),
            nqw * n, nqx * n, nqy * n, nqz * n,
            p + h6 * (k1[7] + 2.0 * (k2[7] + k3[7]) + k4[7]),
            q + h6 * (k1[8] + 2.0 * (k2[8] + k3[8]) + k4[8]),
            r + h6 * (k1[9] + 2.0 * (k2[9] + k3[9]) + k4[9]),
            e1, e2, e3, e4]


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
