"""The Mission-mode watch budget follows the plan's own speeds (slow legs into POI waypoints)."""

from __future__ import annotations

import math

import pytest

from mission.fly.missionfly import plan_flight_time_s
from mission.mavlink.missionitem import MissionItem

LAT0, LON0 = 22.5, 114.0
M_PER_DEG = 6_371_000.0 * math.pi / 180


def _wp(seq: int, north_m: float) -> MissionItem:
    return MissionItem(seq, 6, 16, x=round((LAT0 + north_m / M_PER_DEG) * 1e7),
                       y=round(LON0 * 1e7), z=5.0)


def _speed(seq: int, v: float) -> MissionItem:
    return MissionItem(seq, 2, 178, 1.0, v, -1.0)


def test_legs_are_timed_at_the_speed_in_force():
    items = [_speed(0, 2.0), _wp(1, 0.0), _wp(2, 100.0), _speed(3, 0.5), _wp(4, 110.0),
             _speed(5, 5.0), _wp(6, 160.0)]
    assert plan_flight_time_s(items) == pytest.approx(100 / 2 + 10 / 0.5 + 50 / 5, rel=1e-3)


def test_no_speed_item_or_one_waypoint_gives_zero():
    assert plan_flight_time_s([_wp(0, 0.0), _wp(1, 50.0)]) == 0.0
    assert plan_flight_time_s([_speed(0, 1.0), _wp(1, 0.0)]) == 0.0
