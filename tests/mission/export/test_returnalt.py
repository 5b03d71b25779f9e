"""RTL_RETURN_ALT over the return fan: clears the tallest obstacle under Return's straight lines
home, ignores those off them, names walls and tops the ceiling does not leave room for."""

from __future__ import annotations

import math

import numpy as np
import pytest
from sites3d import low_box

from mission.core.geometry import Circle, Polygon, segment_samples
from mission.export.returnalt import (
    CEILING_MARGIN_M,
    RETURN_MARGIN_M,
    fan_distance,
    return_altitude,
)

# a straight path at 5 m along y = 20 from the start (5, 20) over the box (x 25..35) and on
ACROSS = np.column_stack([np.linspace(5.0, 55.0, 501), np.full(501, 20.0), np.full(501, 5.0)])


def test_return_clears_the_tallest_top_under_its_lines_by_the_safety_distance():
    sc = low_box(12.0)
    ret = return_altitude(sc, ACROSS, ceiling_m=20.0)
    need = 12.0 + sc.vehicle.safety_distance_m + RETURN_MARGIN_M
    assert need <= ret.rtl_return_alt_m < need + 0.1
    assert ret.overflown == ("box",) and ret.safe and ret.problem() == ""


def test_an_obstacle_off_every_line_home_does_not_count():
    sc = low_box(12.0)
    before_box = ACROSS[ACROSS[:, 0] < 20.0]  # Return from here never passes the box
    ret = return_altitude(sc, before_box, ceiling_m=20.0)
    assert ret.overflown == () and ret.rtl_return_alt_m == sc.altitude_m


def test_a_wall_under_the_lines_is_blocked_with_the_part_of_the_path():
    ret = return_altitude(low_box(None), ACROSS, ceiling_m=20.0)
    assert not ret.safe and ret.walls == ("box",)
    b = ret.blocked[0]
    # from x >= 25 - safety (1 m) - half the fan spacing the line home meets the box
    assert b.s_m[0] == pytest.approx(25.0 - 1.0 - 0.5 - 5.0, abs=1.0)
    assert b.s_m[1] == pytest.approx(50.0, abs=0.01)
    assert "box (has no height_m" in ret.problem()


def test_a_top_the_ceiling_leaves_no_room_for_is_blocked_and_the_height_stays_below_it():
    sc = low_box(18.5)  # needs 20.5 m; the ceiling 20 m allows 19
    ret = return_altitude(sc, ACROSS, ceiling_m=20.0)
    assert not ret.safe and ret.blocked[0].top_m == 18.5 and ret.walls == ()
    assert ret.rtl_return_alt_m <= 20.0 - CEILING_MARGIN_M
    assert "ceiling" in ret.problem()


@pytest.mark.parametrize("obstacle", [
    Circle("c", (10.0, 5.0), 2.0),
    Polygon("p", ((5.0, -5.0), (12.0, -4.0), (9.0, 3.0), (6.0, 0.0))),  # not convex
])
def test_fan_distance_is_the_brute_force_distance_of_each_segment(obstacle):
    rng = np.random.default_rng(3)
    home = np.array([0.0, 0.0])
    pts = rng.uniform(-20.0, 20.0, (200, 2))
    got = fan_distance(obstacle, pts, home)
    brute = np.array([max(0.0, float(obstacle.signed_distance(
        segment_samples(p, home, 0.002)).min())) for p in pts])
    assert np.max(np.abs(got - brute)) < 2e-3  # the brute force's sampling
    assert math.isclose(float(got.min()), 0.0)  # some segments cross it


def test_the_bearing_filter_finds_what_checking_every_line_finds():
    from mission.export.returnalt import FAN_SPACING_M
    from mission.scenario.model import Scenario
    from mission.scenario.sitegen import random_site

    sc = Scenario.from_dict(random_site(40, seed=5, heights=True), "r.json")
    rng = np.random.default_rng(2)
    b = sc.bounds
    pts = np.column_stack([rng.uniform(b.x_min_m, b.x_max_m, 300),
                           rng.uniform(b.y_min_m, b.y_max_m, 300), np.full(300, 5.0)])
    pts = pts[np.argsort(pts[:, 0])]
    ret = return_altitude(sc, pts, ceiling_m=sc.max_altitude_m)
    home = np.asarray(sc.start_m, dtype=float)
    reach = sc.vehicle.safety_distance_m + 0.5 * FAN_SPACING_M
    # every sample kept (the points are far more than FAN_SPACING_M apart)
    brute = tuple(o.id for o in sc.obstacles
                  if (fan_distance(o, pts[:, :2], home) < reach).any())
    assert ret.overflown == brute and len(brute) > 5
