"""Collision: the vehicle sphere against ENU obstacles (converted to NED) and the ground."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from mission.core.geometry import Circle, Polygon
from simlink.airframe.collision import CollisionChecker, Crash
from simlink.airframe.dynamics import VehicleState
from simlink.errors import ParameterError
from simlink.vehicle.sim import Simulation

# ENU: a pole at x = 10 east, y = 0; a wall east of x = 20, spanning y in [-5, 5]
POLE = Circle("pole", (10.0, 0.0), 1.0)
WALL = Polygon("wall", ((20.0, -5.0), (22.0, -5.0), (22.0, 5.0), (20.0, 5.0)))


def test_obstacles_are_converted_to_ned():
    cc = CollisionChecker((POLE, WALL), 0.25)
    # NED (north, east): the pole is 10 m east = (0, 10)
    assert cc.obstacle_hit(0.0, 10.0).id == "pole"
    assert cc.obstacle_hit(0.0, 8.8).id == "pole"  # 1.2 m from centre < 1 + 0.25
    assert cc.obstacle_hit(0.0, 8.7) is None
    assert cc.obstacle_hit(10.0, 0.0) is None  # 10 m north: nothing there
    assert cc.obstacle_hit(3.0, 19.8).id == "wall"
    assert cc.obstacle_hit(3.0, 19.7) is None
    assert cc.obstacle_hit(6.0, 21.0) is None  # north of the wall's end... 6 > 5 + 0.25


def test_touchdown_judgement():
    cc = CollisionChecker((), 0.25)
    assert cc.touchdown_problem((0, 0, 0.5), 0.05) is None
    assert "descending" in cc.touchdown_problem((0, 0, 3.0), 0.0)
    assert "sliding" in cc.touchdown_problem((3.0, 0, 0.5), 0.0)
    assert "tilted" in cc.touchdown_problem((0, 0, 0.5), math.radians(50))


def test_hard_fall_is_a_ground_crash_and_freezes():
    sim = Simulation(initial_state=VehicleState((0, 0, -10)))
    sim.step(1500)
    crash = sim.crashed
    assert isinstance(crash, Crash)
    assert "ground" in crash.what and "descending" in crash.what
    assert crash.t_s == pytest.approx(math.sqrt(2 * 10 / 9.81), abs=0.1)
    assert crash.pos_ned_m[2] == 0.0
    assert not sim.armed and not sim.arm()
    p = sim.pos_ned_m.copy()
    sim.step(100)
    assert np.array_equal(sim.pos_ned_m, p)
    assert "crashed into the ground" in str(crash)


def test_gentle_drop_is_a_landing():
    sim = Simulation(initial_state=VehicleState((0, 0, -0.1)))
    sim.step(500)
    assert sim.crashed is None and sim.landed


def test_start_inside_an_obstacle_is_refused():
    with pytest.raises(ParameterError, match="pole"):
        Simulation(start_ned_m=(0.0, 10.0, 0.0), obstacles=(POLE,))


@given(st.floats(-30, 30), st.floats(-30, 30))
def test_ned_plane_obstacles_keep_the_signed_distance(x_m, y_m):
    cc = CollisionChecker((POLE, WALL), 0.25)
    for enu, ned in zip((POLE, WALL), cc.obstacles_ned, strict=True):
        d_enu = enu.signed_distance(np.array([[x_m, y_m]]))[0]
        d_ned = ned.signed_distance(np.array([[y_m, x_m]]))[0]  # (north, east) = (y, x)
        assert d_ned == pytest.approx(d_enu, abs=1e-9)
        hit = cc.obstacle_hit(y_m, x_m)
        if d_enu < 0.25 - 1e-9:
            assert hit is not None


class _NanPolygon(Polygon):
    """A polygon whose distance is NaN everywhere (as a repeated vertex used to make it)."""

    def signed_distance(self, pts_m):
        return np.full(len(pts_m), np.nan)


@pytest.mark.parametrize("obstacle", [
    _NanPolygon("nan", ((20.0, -5.0), (22.0, -5.0), (22.0, 5.0), (20.0, 5.0))),
    Polygon("nan-vertex", ((20.0, -5.0), (22.0, -5.0), (math.nan, 5.0), (20.0, 5.0))),
    Circle("nan-centre", (math.nan, 0.0), 1.0),
], ids=["nan-distance", "nan-vertex", "nan-centre"])
def test_a_nan_distance_is_a_hit_never_far_away(obstacle):
    cc = CollisionChecker((obstacle,), 0.25)
    # inside its box (north 0, east 21) and, for a non-finite box, anywhere
    assert cc.obstacle_hit(0.0, 21.0).id == obstacle.id
    if not np.isfinite(obstacle.bbox_m()).all():
        assert cc.obstacle_hit(-50.0, -50.0).id == obstacle.id
    with pytest.raises(ParameterError, match="starts inside obstacle"):
        Simulation(start_ned_m=(0.0, 21.0, 0.0), obstacles=(obstacle,))


def test_collision_sphere_is_the_planners_airframe_radius():
    from mission.scenario.ranges import AIRFRAME_RADIUS_M
    from simlink.airframe.params import VehicleParams

    assert VehicleParams().collision_radius_m == AIRFRAME_RADIUS_M
