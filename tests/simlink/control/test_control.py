"""The control cascade: step responses within the documented bounds, setpoint combinations as
PX4 offboard takes them, mixer saturation (thrust kept, yaw given up first), gains validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.core.attitude import thrust_to_attitude
from simlink.airframe.params import PAPER_QUAD
from simlink.control import DEFAULT_GAINS, Gains, Setpoint
from simlink.control.attitude import AttitudeControl, quat_mul
from simlink.control.mixer import Mixer
from simlink.errors import ParameterError

DT = 0.004  # two physics steps: one control tick


def _step_response(hovering, axis: int, step_m: float, ticks: int = 1000):
    sim = hovering()
    p0 = sim.pos_ned_m.copy()
    target = p0.copy()
    target[axis] += step_m
    sim.set_setpoint(Setpoint.position(*target, 0.0))
    x = []
    for _ in range(ticks):
        sim.step(2)
        x.append((sim.pos_ned_m[axis] - p0[axis]) / step_m)
    x = np.array(x)
    t = np.arange(1, ticks + 1) * DT
    outside = np.nonzero(np.abs(x - 1) > 0.05)[0]
    settle = t[outside[-1] + 1] if len(outside) else 0.0
    return float(x.max() - 1.0), float(settle), float(x[-1])


@pytest.mark.parametrize(("axis", "step"), [(0, 1.0), (1, -2.0), (2, -1.0), (2, 1.0)])
def test_position_step_response_within_documented_bounds(make_hovering, axis, step):
    # documented in docs/simlink-dynamics.md: overshoot <= 5 %, 5 % settling <= 1.5 s
    overshoot, settle, final = _step_response(make_hovering, axis, step)
    assert overshoot <= 0.05
    assert settle <= 1.5
    assert abs(final - 1.0) < 0.01


def test_yaw_step_and_velocity_step(make_hovering):
    hovering = make_hovering
    sim = hovering()
    sim.set_setpoint(Setpoint.position(0, 0, -5, 1.0))
    ys = []
    for _ in range(500):
        sim.step(2)
        ys.append(sim.euler_rad[2])
    assert max(ys) <= 1.05 and abs(ys[-1] - 1.0) < 0.01  # settles within 2 s, <= 5 % over
    sim = hovering()
    sim.set_setpoint(Setpoint.velocity(2.0, 0.0, 0.0, 0.0))
    vs = []
    for _ in range(1250):  # 5 s
        sim.step(2)
        vs.append(sim.vel_ned_m_s[0])
    assert max(vs) <= 2.0 * 1.2  # <= 20 % overshoot (the integrator)
    assert abs(vs[-1] - 2.0) < 0.05
    assert abs(sim.pos_ned_m[2] + 5.0) < 0.05  # height held while moving


def test_mixed_axes_velocity_xy_position_z_and_nan_fields(make_hovering):
    hovering = make_hovering
    sim = hovering()
    sim.set_setpoint(Setpoint(pos_ned_m=(math.nan, math.nan, -7.0),
                              vel_ned_m_s=(0.0, 1.0, math.nan), yaw_ned_rad=0.0))
    sim.step(2500)
    assert sim.vel_ned_m_s[1] == pytest.approx(1.0, abs=0.05)
    assert sim.pos_ned_m[2] == pytest.approx(-7.0, abs=0.05)


def test_acceleration_only_setpoint(make_hovering):
    hovering = make_hovering
    sim = hovering()
    sim.set_setpoint(Setpoint(acc_ned_m_s2=(1.0, 0.0, 0.0), yaw_ned_rad=0.0))
    v0 = sim.vel_ned_m_s[0]
    sim.step(500)  # 1 s
    # 1 m/s^2 commanded; drag takes a little, no velocity feedback on x
    assert 0.7 < sim.vel_ned_m_s[0] - v0 < 1.1


def test_yaw_rate_only_is_integrated(make_hovering):
    hovering = make_hovering
    sim = hovering()
    sim.set_setpoint(Setpoint(pos_ned_m=(0, 0, -5), yaw_rate_ned_rad_s=0.5))
    sim.step(1000)  # 2 s
    assert sim.euler_rad[2] == pytest.approx(1.0, abs=0.1)
    sim.set_setpoint(Setpoint.position(0, 0, -5))  # neither: hold the heading
    y = sim.euler_rad[2]
    sim.step(500)
    assert abs(sim.euler_rad[2] - y) < 0.1


def test_setpoint_validation():
    with pytest.raises(ParameterError, match="pos_ned_m"):
        Setpoint(pos_ned_m=(1, 2))
    with pytest.raises(ParameterError, match="vel_ned_m_s"):
        Setpoint(vel_ned_m_s=(1, math.inf, 0))
    with pytest.raises(ParameterError, match="yaw_ned_rad"):
        Setpoint(yaw_ned_rad="north")
    assert Setpoint(yaw_ned_rad=math.nan).yaw_ned_rad is None


def test_mixer_hover_and_saturation_keeps_thrust_gives_up_yaw():
    m = Mixer(PAPER_QUAD)
    kf = PAPER_QUAD.thrust_coeff_n_rpm2
    w = m.mix(PAPER_QUAD.weight_n, 0, 0, 0)
    assert np.allclose(w, PAPER_QUAD.hover_rpm)
    # a yaw demand far beyond authority plus a modest roll: thrust and roll kept, yaw clipped
    thrust = 1.6 * PAPER_QUAD.weight_n
    w = m.mix(thrust, 0.02, 0.0, 0.5)
    f = kf * np.array(w) ** 2
    a, k = PAPER_QUAD.arm_xy_m, PAPER_QUAD.moment_coeff_n_m_rpm2 / kf
    assert f.sum() == pytest.approx(thrust, rel=1e-6)
    assert a * (-f[0] + f[1] + f[2] - f[3]) == pytest.approx(0.02, rel=1e-6)
    tz = k * (f[0] + f[1] - f[2] - f[3])
    assert 0 < tz < 0.5
    assert m.saturated == (False, False, True)
    assert np.all(np.array(w) <= PAPER_QUAD.rpm_max + 1e-9)
    # roll alone too large: scaled, thrust still kept
    w = m.mix(PAPER_QUAD.weight_n, 5.0, 0.0, 0.0)
    f = kf * np.array(w) ** 2
    assert f.sum() == pytest.approx(PAPER_QUAD.weight_n, rel=1e-6)
    assert m.saturated[0]


def test_thrust_to_attitude_points_body_z_against_thrust():
    for tn, te, td, yaw in [(1, 0, -9.81, 0.0), (0, -2, -9, 1.0), (3, 3, -8, -2.5)]:
        qw, qx, qy, qz = thrust_to_attitude(tn, te, td, yaw)
        bz = (2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy))
        n = math.sqrt(tn * tn + te * te + td * td)
        assert np.allclose(bz, (-tn / n, -te / n, -td / n), atol=1e-12)
        # heading: body x projected on the ground points along yaw
        bx = (1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy + qw * qz))
        assert math.atan2(bx[1], bx[0]) == pytest.approx(yaw, abs=1e-9)


def test_attitude_control_rates_point_at_error():
    att = AttitudeControl(DEFAULT_GAINS)
    q = (1.0, 0.0, 0.0, 0.0)
    roll = (math.cos(0.05), math.sin(0.05), 0.0, 0.0)  # 0.1 rad roll
    p, q_, r = att.update(q, roll)
    assert p == pytest.approx(DEFAULT_GAINS.att_p_roll_1_s * 0.1, rel=0.01)
    assert abs(q_) < 1e-9 and abs(r) < 1e-9
    yaw = (math.cos(0.5), 0.0, 0.0, math.sin(0.5))  # 1 rad yaw: lower gain
    _, _, r = att.update(q, yaw)
    assert 0 < r < DEFAULT_GAINS.att_p_roll_1_s * 1.0
    big = quat_mul(roll, yaw)
    rates = att.update(q, big)
    assert all(abs(x) <= DEFAULT_GAINS.rate_max_rp_rad_s + 1e-9 for x in rates)


@pytest.mark.parametrize(("field", "value"), [("pos_p_xy_1_s", -1.0), ("tilt_max_rad", 2.0),
                                              ("rate_p_rp_1_s", math.nan),
                                              ("thrust_max_frac", 1.5)])
def test_bad_gains_name_the_field(field, value):
    with pytest.raises(ParameterError, match=f"Gains.{field}"):
        Gains(**{field: value})


_KF = PAPER_QUAD.thrust_coeff_n_rpm2
_A = PAPER_QUAD.arm_xy_m
_K = PAPER_QUAD.moment_coeff_n_m_rpm2 / _KF


def _wrench(rpm):
    f = _KF * np.array(rpm) ** 2
    return (f.sum(), _A * (-f[0] + f[1] + f[2] - f[3]), _A * (f[0] - f[1] + f[2] - f[3]),
            _K * (f[0] + f[1] - f[2] - f[3]))


@given(st.floats(0.3, 1.7), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_mixer_property_exact_when_feasible_else_thrust_kept_yaw_first(tw, rx, ry, rz):
    m = Mixer(PAPER_QUAD)
    thrust = tw * PAPER_QUAD.weight_n
    tx, ty, tz = 0.3 * rx, 0.3 * ry, 0.05 * rz  # up to well beyond authority
    rpm = m.mix(thrust, tx, ty, tz)
    assert all(PAPER_QUAD.rpm_min - 1e-9 <= w <= PAPER_QUAD.rpm_max + 1e-9 for w in rpm)
    got = _wrench(rpm)
    assert got[0] == pytest.approx(thrust, rel=1e-6)  # thrust is always kept
    if not any(m.saturated):
        assert got[1:] == pytest.approx((tx, ty, tz), abs=1e-9)
    elif not m.saturated[0]:
        # only yaw given up: roll and pitch exact, yaw reduced in the same direction
        assert got[1:3] == pytest.approx((tx, ty), abs=1e-9)
        assert 0 <= got[3] * np.sign(tz) <= abs(tz) + 1e-12
    else:
        # roll/pitch scaled together: same direction, smaller; yaw got at most what was left
        s = got[1] / tx if abs(tx) > 1e-9 else got[2] / ty
        assert 0 <= s < 1 + 1e-9
        assert got[1] == pytest.approx(s * tx, abs=1e-9)
        assert got[2] == pytest.approx(s * ty, abs=1e-9)


def test_large_step_saturates_without_windup_or_overshoot(make_hovering):
    # 40 m away: velocity and tilt limits saturate for seconds; the square-root law brakes in
    # time and the anti-windup keeps the integrators within their bound
    sim = make_hovering()
    sim.set_setpoint(Setpoint.position(40.0, 0.0, -5.0, 0.0))
    xs, ints, tilts = [], [], []
    for _ in range(3000):  # 12 s
        sim.step(2)
        xs.append(sim.pos_ned_m[0])
        ints.append(max(abs(x) for x in sim.controller.position.integral))
        tilts.append(sim.tilt_rad)
    assert max(xs) <= 40.0 * 1.02
    assert abs(xs[-1] - 40.0) < 0.1
    assert max(ints) <= DEFAULT_GAINS.vel_int_lim_m_s2 + 1e-9
    assert max(tilts) <= DEFAULT_GAINS.tilt_max_rad + math.radians(3)
