"""Dynamics: hover from the physics, free fall, |q| = 1 and conserved energy under rotation,
RK4 convergence, ground contact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from simlink.airframe.dynamics import (
    Disturbance,
    VehicleState,
    constants,
    derivative,
    flat_derivative,
    ground_contact,
    rk4_flat,
    rk4_step,
)
from simlink.airframe.params import PAPER_QUAD, VehicleParams
from simlink.errors import ParameterError
from simlink.vehicle.sim import Simulation


def test_hover_rpm_balances_weight():
    h = PAPER_QUAD.hover_rpm
    st0 = VehicleState((0, 0, -5), motor_rpm=(h, h, h, h))
    d = derivative(st0, (h, h, h, h), PAPER_QUAD)
    assert np.allclose(d, 0.0, atol=1e-12)
    d2 = derivative(st0, (h, h, h, h), PAPER_QUAD, Disturbance(force_ned_n=(0, 0, 0.5)))
    assert d2[5] == pytest.approx(1.0)  # 0.5 N down on 0.5 kg


def test_hover_rpm_emerges_in_closed_loop(hover_sim):
    hover_sim.step(1500)
    rpm = hover_sim.state.motor_rpm
    assert np.allclose(rpm, 4480, rtol=0.005)
    assert abs(hover_sim.pos_ned_m[2] + 5.0) < 0.02


def test_free_fall_accelerates_at_g_until_drag():
    st0 = VehicleState((0, 0, -200))
    d = derivative(st0, (0, 0, 0, 0), PAPER_QUAD)
    assert d[5] == pytest.approx(9.81)
    sim = Simulation(initial_state=st0)  # disarmed: motors off
    sim.step(500)  # 1 s
    k = PAPER_QUAD.drag_z_n_s_m / PAPER_QUAD.mass_kg
    t = 1.0
    v_exact = 9.81 / k * (1 - math.exp(-k * t))
    z_exact = -200 + 9.81 / k * (t - (1 - math.exp(-k * t)) / k)
    assert sim.vel_ned_m_s[2] == pytest.approx(v_exact, rel=1e-9)
    assert sim.pos_ned_m[2] == pytest.approx(z_exact, rel=1e-9)
    assert sim.vel_ned_m_s[2] < 9.81 * t  # drag slows it
    assert np.allclose(sim.vel_ned_m_s[:2], 0.0)


_NO_DRAG = VehicleParams(drag_xy_n_s_m=0, drag_z_n_s_m=0, drag_angular_n_m_s_rad=0)


@given(st.tuples(*[st.floats(-6.0, 6.0)] * 3), st.tuples(*[st.floats(-1, 1)] * 4))
def test_torque_free_rotation_keeps_unit_quaternion_and_energy(omega, q):
    qn = math.sqrt(sum(x * x for x in q))
    if qn < 0.1:
        q = (1.0, 0.0, 0.0, 0.0)
    s = list(VehicleState((0, 0, -100), quat_wxyz=q, omega_body_rad_s=omega).to_flat())
    c = constants(_NO_DRAG)
    d = (0.0,) * 9
    j = np.array([_NO_DRAG.inertia_xx_kg_m2, _NO_DRAG.inertia_yy_kg_m2,
                  _NO_DRAG.inertia_zz_kg_m2])

    def energy_momentum(s):
        w = np.array(s[10:13])
        qw, qx, qy, qz = s[6:10]
        r = np.array([
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
            [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
            [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)]])
        return 0.5 * float(np.sum(j * w * w)), r @ (j * w)

    e0, l0 = energy_momentum(s)
    for _ in range(1000):  # 2 s at 500 Hz
        s = rk4_flat(s, (0, 0, 0, 0), c, d, 0.002)
        assert abs(math.sqrt(sum(x * x for x in s[6:10])) - 1.0) < 1e-12
    e1, l1 = energy_momentum(s)
    assert e1 == pytest.approx(e0, rel=1e-5, abs=1e-12)
    assert np.allclose(l1, l0, rtol=1e-5, atol=1e-10)


def test_rk4_is_fourth_order():
    h = PAPER_QUAD.hover_rpm
    st0 = VehicleState((0, 0, -10), (1, 2, 0), (0.95, 0.1, 0.2, 0.2), (1.0, -2.0, 0.5),
                       (h, 0.9 * h, 1.1 * h, h))
    cmd = (1.2 * h, 0.8 * h, h, 1.05 * h)
    c = constants(PAPER_QUAD)
    d = Disturbance((2, 1, 0), (0.1, 0, 0), (1e-4, 0, 0)).to_flat()

    def run(dt):
        s = st0.to_flat()
        for _ in range(round(0.1 / dt)):
            s = rk4_flat(s, cmd, c, d, dt)
        return np.array(s)

    ref = run(0.0001)
    e1 = np.max(np.abs(run(0.004) - ref)[:13])
    e2 = np.max(np.abs(run(0.002) - ref)[:13])
    assert e2 < e1 / 10  # ~16x for 4th order
    # the exact motor lag
    s = run(0.002)
    assert s[13] == pytest.approx(cmd[0] + (h - cmd[0]) * math.exp(-0.1 / 0.02), rel=1e-9)


def test_rk4_step_matches_flat_and_validates():
    st0 = VehicleState((0, 0, -3), omega_body_rad_s=(0.1, 0.2, 0.3))
    out = rk4_step(st0, (4000, 4000, 4000, 4000), PAPER_QUAD, dt_s=0.002)
    flat = rk4_flat(st0.to_flat(), (4000, 4000, 4000, 4000), constants(PAPER_QUAD),
                    (0.0,) * 9, 0.002)
    assert np.allclose(out.to_flat(), flat)
    with pytest.raises(ParameterError, match="motor_rpm_cmd"):
        rk4_step(st0, (1, 2, 3), PAPER_QUAD)
    with pytest.raises(ParameterError, match="dt_s"):
        rk4_step(st0, (1, 2, 3, 4), PAPER_QUAD, dt_s=0)
    with pytest.raises(ParameterError, match="pos_ned_m"):
        VehicleState((0, math.nan, 0))


def test_yaw_torque_sign_ccw_rotors_yaw_clockwise():
    # motors 1 and 2 (CCW) faster: body yaws clockwise seen from above = +r in FRD
    h = PAPER_QUAD.hover_rpm
    st0 = VehicleState((0, 0, -5), motor_rpm=(1.1 * h, 1.1 * h, 0.9 * h, 0.9 * h))
    d = flat_derivative(st0.to_flat(), tuple(st0.motor_rpm), constants(PAPER_QUAD), (0.0,) * 9)
    assert d[12] > 0 and abs(d[10]) < 1e-9 and abs(d[11]) < 1e-9
    # motor 1 (front right) faster: roll left (negative) and pitch up (positive)
    st1 = VehicleState((0, 0, -5), motor_rpm=(1.1 * h, h, h, h))
    d = flat_derivative(st1.to_flat(), tuple(st1.motor_rpm), constants(PAPER_QUAD), (0.0,) * 9)
    assert d[10] < 0 and d[11] > 0


def test_ground_contact_projection():
    s = list(VehicleState((1, 2, 0.01), (0.5, 0, 1.0), (0.99, 0.1, 0.05, 0.1),
                          (1, 1, 1)).to_flat())
    assert ground_contact(s)
    assert s[2] == 0 and s[3:6] == [0, 0, 0] and s[10:13] == [0, 0, 0]
    assert s[7] == 0 and s[8] == 0 and abs(math.hypot(s[6], s[9]) - 1) < 1e-12
    s2 = list(VehicleState((0, 0, -0.5)).to_flat())
    assert not ground_contact(s2)


def test_rests_on_ground_without_sinking_or_bouncing():
    sim = Simulation(initial_state=VehicleState((0, 0, -0.1)))
    zs = []
    for _ in range(1000):
        sim.step(1)
        zs.append(sim.pos_ned_m[2])
    assert max(zs) <= 0.0  # never below the ground (NED z > 0)
    first = next(i for i, z in enumerate(zs) if z == 0.0)
    assert all(z == 0.0 for z in zs[first:])  # no bounce
    assert sim.landed and sim.crashed is None
    assert np.allclose(sim.vel_ned_m_s, 0)
