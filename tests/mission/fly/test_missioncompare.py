"""Download-and-compare (``mission.fly.missioncompare``): PX4's normalisations, as measured on PX4
SITL (v1.18-dev, SIH) item by item, are accepted; anything else is still a mismatch."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from mission.fly.missioncompare import compare, px4_stored, same_item
from mission.mavlink.missionitem import MissionItem as M

LAT, LON = 225431452, 1140579486
NAN = math.nan

# (uploaded, what PX4 SITL handed back on download): measured with MISSION_REQUEST_INT
MEASURED = [
    (M(0, 3, 22, 15, 2, 3, -90, LAT, LON, 5), M(0, 6, 22, 0, 0, 0, 270, LAT, LON, 5)),
    (M(0, 3, 22, 0, 0, 0, 450, LAT, LON, 5), M(0, 6, 22, 0, 0, 0, 89.99998, LAT, LON, 5)),
    (M(0, 0, 22, 0, 0, 0, NAN, LAT, LON, 17), M(0, 5, 22, 0, 0, 0, NAN, LAT, LON, 17)),
    (M(0, 3, 16, 2.5, 0.7, 1.5, -45, LAT, LON, 5),
     M(0, 6, 16, 2.5, 0.699999988, 0, 315, LAT, LON, 5)),
    (M(0, 3, 16, 0, 0.7, 0, 360, LAT, LON, 5), M(0, 6, 16, 0, 0.7, 0, 0, LAT, LON, 5)),
    (M(0, 3, 16, NAN, NAN, NAN, NAN, LAT, LON, 5), M(0, 6, 16, NAN, NAN, 0, NAN, LAT, LON, 5)),
    (M(0, 3, 21, 5, 2, 3, 30, LAT, LON, 0), M(0, 6, 21, 0, 2, 0, 30, LAT, LON, 0)),
    (M(0, 3, 195, 1, 2, 3, 4, LAT, LON, 7), M(0, 6, 195, 0, 0, 0, 0, LAT, LON, 7)),
    (M(0, 3, 201, 3, 0, 0, 0, LAT, LON, 5), M(0, 6, 201, 0, 0, 0, 0, LAT, LON, 5)),
    (M(0, 2, 197, 1, 2, 3, 4, 5, 6, 7), M(0, 2, 197, 1, 2, 3, 4, 5, 6, 7)),
    (M(0, 2, 178, 1, 4.95, -1, 7, 8, 9, 10.5), M(0, 2, 178, 1, 4.949999809, -1, 7, 8, 9, 10.5)),
    (M(0, 2, 2000, 0, 0, 1, NAN, 0, 0, NAN), M(0, 2, 2000, 0, 0, 1, NAN, 0, 0, NAN)),
    (M(0, 2, 203, 0, 0, 0, 0, 1, 0, 0), M(0, 2, 203, 0, 0, 0, 0, 1, 0, 0)),
    (M(0, 2, 20, 1, 2, 3, 4, 5, 6, 7), M(0, 2, 20, 1, 2, 3, 4, 5, 6, 7)),
    (M(0, 3, 16, 0, 0, 0, NAN, LAT, LON, 5, autocontinue=2),
     M(0, 6, 16, 0, 0, 0, NAN, LAT, LON, 5, autocontinue=0)),
    (M(0, 0, 5001, 3, 2, 3, 4, LAT, LON, 9, mission_type=1),
     M(0, 5, 5001, 3, 0, 0, 0, LAT, LON, 9, autocontinue=0, mission_type=1)),
    (M(0, 3, 5002, 3, 0, 0, 0, LAT, LON, 0, mission_type=1),
     M(0, 5, 5002, 3, 0, 0, 0, LAT, LON, 0, autocontinue=0, mission_type=1)),
    (M(0, 0, 5001, 3.4, 0, 0, 0, LAT, LON, 0, mission_type=1),
     M(0, 5, 5001, 3, 0, 0, 0, LAT, LON, 0, autocontinue=0, mission_type=1)),
    (M(0, 0, 5003, 12.5, 2, 3, 4, LAT, LON, 6, mission_type=1),
     M(0, 5, 5003, 12.5, 0, 0, 0, LAT, LON, 6, autocontinue=0, mission_type=1)),
    (M(0, 3, 5100, 1, 2, 3, 4, LAT, LON, 5, mission_type=2),
     M(0, 6, 5100, 0, 0, 0, 0, LAT, LON, 5, mission_type=2)),
    (M(0, 0, 5100, 0, 0, 0, 0, LAT, LON, 20, mission_type=2),
     M(0, 5, 5100, 0, 0, 0, 0, LAT, LON, 20, mission_type=2)),
]


@pytest.mark.parametrize("up, down", MEASURED)
def test_px4_measured_round_trips_compare_equal(up, down):
    assert same_item(up, down)
    assert compare([up], [down], up.mission_type) == []


@pytest.mark.parametrize("up, down", MEASURED)
def test_a_changed_position_or_command_is_still_a_mismatch(up, down):
    for bad in (replace(down, x=down.x + 1), replace(down, y=down.y - 1),
                replace(down, command=down.command + 1)):
        assert not same_item(up, bad)
    if up.frame != 2:
        assert not same_item(up, replace(down, z=down.z + 0.5))


def test_frames_equivalent_only_within_their_pair():
    up = M(0, 3, 16, 0, 0.5, 0, NAN, LAT, LON, 5)
    assert same_item(up, replace(up, frame=6))
    assert not same_item(up, replace(up, frame=5))  # AMSL is not above-home
    assert not same_item(up, replace(up, frame=11))  # terrain is not above-home
    t = replace(up, frame=10)
    assert same_item(t, replace(t, frame=11))


def test_kept_params_must_survive():
    up = M(0, 3, 16, 2.0, 0.7, 0, NAN, LAT, LON, 5)
    assert not same_item(up, replace(px4_stored(up), frame=6, param2=0.0))  # radius lost
    assert not same_item(up, replace(px4_stored(up), frame=6, param1=0.0))  # hold lost
    assert not same_item(up, replace(px4_stored(up), frame=6, param4=90.0))  # yaw changed
    speed = M(0, 2, 178, 1, 4.95, -1, 0)
    assert not same_item(speed, replace(speed, param2=5.0))


def test_missing_and_extra_items_are_mismatches():
    a = M(0, 3, 16, 0, 0.5, 0, NAN, LAT, LON, 5)
    bad = compare([a, a], [replace(a, frame=6)], 0)
    assert [m.seq for m in bad] == [1] and bad[0].downloaded is None
    assert [m.seq for m in compare([a], [a, a], 0)] == [1]
