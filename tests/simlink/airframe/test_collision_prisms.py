"""Collision in 3-D: the vehicle sphere against obstacle prisms (a vehicle above a top is clear)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.core.geometry import Circle, Polygon
from mission.core.prisms import prism_signed_distance
from simlink.airframe.collision import CollisionChecker
from simlink.airframe.dynamics import VehicleState
from simlink.errors import ParameterError
from simlink.vehicle.sim import Simulation

# ENU: a 4 m box east of x = 20 spanning y in [-5, 5]; a 3 m tank at x = 10
BOX = Polygon("box", ((20.0, -5.0), (22.0, -5.0), (22.0, 5.0), (20.0, 5.0)), height_m=4.0)
TANK = Circle("tank", (10.0, 0.0), 1.0, height_m=3.0)


def test_a_vehicle_above_the_top_plus_its_radius_is_clear():
    cc = CollisionChecker((BOX, TANK), 0.25)
    # NED (north, east, down): over the box's middle (north 0, east 21)
    assert cc.obstacle_hit(0.0, 21.0, -4.3) is None
    assert cc.obstacle_hit(0.0, 21.0, -4.2).id == "box"  # 0.2 m over the top < 0.25
    assert cc.obstacle_hit(0.0, 21.0, -2.0).id == "box"
    assert cc.obstacle_hit(0.0, 10.0, -3.3) is None
    assert cc.obstacle_hit(0.0, 10.0, -3.2).id == "tank"
    # past the top edge diagonally: 0.2 m out and 0.1 m up is 0.224 m < 0.25
    assert cc.obstacle_hit(0.0, 19.8, -4.1).id == "box"
    assert cc.obstacle_hit(0.0, 19.8, -4.2) is None  # hypot(0.2, 0.2) = 0.283 m
    assert cc.obstacle_hit(0.0, 21.0).id == "box"  # default height: the ground


@given(st.floats(-10, 30), st.floats(-10, 10), st.floats(-1, 8))
def test_a_hit_is_a_prism_distance_below_the_radius(x_m, y_m, z_m):
    cc = CollisionChecker((BOX, TANK), 0.25)
    d = min(prism_signed_distance(o, [[x_m, y_m, z_m]])[0] for o in (BOX, TANK))
    hit = cc.obstacle_hit(y_m, x_m, -z_m)
    if d < 0.25 - 1e-9:
        assert hit is not None
    if d > 0.25 + 1e-9:
        assert hit is None


def test_nan_height_is_a_hit():
    cc = CollisionChecker((BOX,), 0.25)
    assert cc.obstacle_hit(0.0, 21.0, math.nan).id == "box"


def test_starting_above_a_low_box_is_fine_above_an_unbounded_one_refused():
    above = VehicleState((0.0, 21.0, -6.0))
    sim = Simulation(initial_state=above, obstacles=(BOX,))
    sim.step(200)  # falling freely for a moment: still 1.5 m over the top
    assert sim.crashed is None and sim.pos_ned_m[2] < -5.0
    with pytest.raises(ParameterError, match="starts inside obstacle 'box'"):
        Simulation(initial_state=above, obstacles=(dataclasses.replace(BOX, height_m=None),))


def test_falling_onto_a_low_box_is_a_crash_into_it():
    sim = Simulation(initial_state=VehicleState((0.0, 21.0, -6.0)), obstacles=(BOX,))
    sim.step(2000)
    assert sim.crashed is not None and sim.crashed.what == "obstacle box"
    assert -sim.crashed.pos_ned_m[2] == pytest.approx(4.25, abs=0.05)
    assert np.isfinite(sim.pos_ned_m).all()
