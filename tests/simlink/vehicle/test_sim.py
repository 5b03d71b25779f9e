"""Simulation: the interface of docs/interfaces.md, arming, landed detection, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mission.scenario.model import Scenario
from simlink.airframe.params import PAPER_QUAD
from simlink.airframe.wind import WindConfig
from simlink.control import Setpoint
from simlink.errors import ParameterError
from simlink.vehicle.sim import Simulation, VehicleState


def test_interface_attributes():
    sim = Simulation(start_ned_m=(1.0, 2.0, 0.0), yaw_ned_rad=0.5)
    assert sim.t_s == 0.0
    st = sim.state
    assert isinstance(st, VehicleState)
    assert np.allclose(st.pos_ned_m, (1, 2, 0))
    assert sim.euler_rad[2] == pytest.approx(0.5)
    assert sim.landed and not sim.armed and sim.crashed is None
    assert sim.motor_power_w == 0.0
    sim.step(10)
    assert sim.t_s == pytest.approx(10 / 500)
    assert np.allclose(sim.acc_ned_m_s2, 0)


def test_disarmed_motors_stop_and_armed_idles():
    sim = Simulation()
    sim.arm()
    sim.step(250)
    assert np.allclose(sim.state.motor_rpm, PAPER_QUAD.rpm_min, rtol=1e-3)  # idle, no setpoint
    assert sim.landed  # idle thrust does not lift it
    sim.set_setpoint(Setpoint.position(0, 0, -2))
    sim.step(1500)
    assert not sim.landed
    assert sim.pos_ned_m[2] == pytest.approx(-2, abs=0.05)
    assert sim.motor_power_w == pytest.approx(PAPER_QUAD.hover_power_w, rel=0.02)
    sim.disarm()
    sim.step(250)  # 0.5 s = 25 motor time constants
    assert np.all(sim.state.motor_rpm < 1.0)
    assert sim.crashed is None or "ground" in sim.crashed.what


def test_takeoff_and_land_landed_detection():
    sim = Simulation()
    sim.arm()
    sim.set_setpoint(Setpoint.position(0, 0, -3))
    sim.step(1500)
    assert not sim.landed
    sim.set_setpoint(Setpoint(pos_ned_m=(0, 0, math.nan), vel_ned_m_s=(math.nan, math.nan, 0.5)))
    for _ in range(5000):
        sim.step(2)
        if sim.landed:
            break
    assert sim.landed and sim.crashed is None
    assert sim.pos_ned_m[2] == 0.0


def test_from_scenario_starts_landed_at_start(tmp_path):
    sc = Scenario.from_file("missions/substation.json")
    sim = Simulation.from_scenario(sc)
    x, y = sc.start_m
    assert np.allclose(sim.pos_ned_m, (y, x, 0.0))
    assert sim.landed
    assert len(sim.collision.obstacles_ned) == len(sc.obstacles)


def test_wind_pushes_a_disarmed_vehicle_only_in_the_air():
    sim = Simulation(wind=WindConfig.from_speed(3.0))
    sim.step(500)
    assert np.allclose(sim.pos_ned_m, 0)  # resting on the ground


def test_validation():
    with pytest.raises(ParameterError, match="physics_hz"):
        Simulation(physics_hz=100)
    with pytest.raises(ParameterError, match="control_hz"):
        Simulation(control_hz=0)
    with pytest.raises(ParameterError, match="start_ned_m"):
        Simulation(start_ned_m=(0, 0, 1.0))
    with pytest.raises(ParameterError, match="setpoint"):
        Simulation().set_setpoint((0, 0, -1))  # type: ignore[arg-type]


def test_physics_rate_is_configurable():
    sim = Simulation(physics_hz=1000, control_hz=250)
    assert sim.dt_s == 0.001 and sim.control_dt_s == pytest.approx(0.004)
    sim.arm()
    sim.set_setpoint(Setpoint.position(0, 0, -2))
    sim.step(3000)
    assert sim.pos_ned_m[2] == pytest.approx(-2, abs=0.05)
