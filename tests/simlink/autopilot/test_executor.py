"""AUTO.MISSION on the real Simulation: the items our .plan export writes, flown to the end."""

from __future__ import annotations

import math

import numpy as np
import pytest
from autopilot_harness import ORIGIN, Flight, enu, item_at
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.core.frames import enu_to_ned
from mission.mavlink.vocabulary import MavResult, MavSeverity, MissionState
from simlink.autopilot import (
    CurrentChanged,
    FlightMode,
    ItemReached,
    ModeChanged,
    Photo,
    StatusText,
)

WP1, ROI, WP2, WP3 = (12.0, 0.0, 5.0), (12.0, 12.0, 0.0), (24.0, 6.0, 6.0), (24.0, 20.0, 6.0)


def inspection_mission() -> list:
    """takeoff → speed → wp → ROI → photo → wp → ROI none → wp (hold 1 s) → land."""
    return [
        item_at(0, 22, (0.0, 0.0, 5.0)),
        item_at(1, 178, param1=1.0, param2=3.0),
        item_at(2, 16, WP1, param2=0.5),
        item_at(3, 195, ROI),
        item_at(4, 2000, param3=1.0),
        item_at(5, 16, WP2, param2=0.5),
        item_at(6, 2000, param3=1.0),
        item_at(7, 197),
        item_at(8, 16, WP3, param1=1.0, param2=0.5),
        item_at(9, 21, (24.0, 24.0, 0.0)),
    ]


def fly(items, params=None, timeout_s: float = 120.0, until=None) -> Flight:
    f = Flight(params)
    f.ap.missions.set_items(0, items)
    assert f.ap.set_mode(FlightMode.MISSION).accepted
    assert f.ap.arm().accepted
    f.track_err_m = 0.0
    f.heading_at_photo = []
    done = until or (lambda: not f.ap.armed)
    while not done():
        f.tick()
        sp = f.ap.position_target
        if sp is not None and sp.pos_ned_m is not None and not f.ap.landed:
            f.track_err_m = max(f.track_err_m, float(np.linalg.norm(
                np.asarray(sp.pos_ned_m) - f.sim.pos_ned_m)))
        assert f.t_s < timeout_s, f"mission not done at t = {f.t_s:.1f} s"
    return f


@pytest.fixture(scope="module")
def inspection() -> Flight:
    return fly(inspection_mission())


def test_mission_flies_to_the_end_and_disarms(inspection: Flight) -> None:
    f = inspection
    assert [e.seq for e in f.of(ItemReached)] == list(range(10))
    current = [e.seq for e in f.of(CurrentChanged)]
    assert current == sorted(current) and current[-1] == 9
    assert f.ap.mission_state == MissionState.COMPLETE and f.ap.mission_finished
    assert not f.ap.armed and f.ap.landed and f.sim.crashed is None
    np.testing.assert_allclose(enu(f.sim.pos_ned_m)[:2], (24.0, 24.0), atol=0.3)
    # it ended landed on its NAV_LAND: PX4 says so and stays in Mission mode
    assert any(isinstance(e, StatusText) and e.text == "Mission finished, landed"
               for e in f.events)
    assert f.ap.mode is FlightMode.MISSION
    # MISSION_CURRENT's mission_state: active while flying, complete at the end
    states = [e.state for e in f.of(CurrentChanged)]
    assert MissionState.ACTIVE in states


def test_mission_is_smooth_not_a_position_step(inspection: Flight) -> None:
    f = inspection
    assert f.track_err_m < 0.5        # the setpoint moves with the vehicle, never far ahead
    assert f.max_speed_m_s < 3.0 * 1.1    # DO_CHANGE_SPEED 3 m/s honoured
    assert f.max_tilt_rad < math.radians(25)


def test_photos_logged_with_position_and_time(inspection: Flight) -> None:
    photos = inspection.of(Photo)
    assert [p.index for p in photos] == [0, 1] and [p.seq for p in photos] == [4, 6]
    for photo, wp in zip(photos, (WP1, WP2), strict=True):
        pos = ORIGIN.to_enu(photo.lat_deg, photo.lon_deg, photo.alt_amsl_m)
        assert np.linalg.norm(pos[:2] - np.array(wp[:2])) < 0.6     # acceptance radius 0.5
        assert photo.rel_alt_m == pytest.approx(wp[2], abs=0.3)
        assert photo.alt_amsl_m == pytest.approx(ORIGIN.alt_amsl_m + wp[2], abs=0.3)
    assert 0 < photos[0].t_s < photos[1].t_s


def test_roi_points_the_nose_at_the_roi() -> None:
    f = Flight()
    f.ap.missions.set_items(0, inspection_mission())
    f.ap.start_mission()
    f.run_until(lambda: any(p.index == 1 for p in f.of(Photo)), 80)
    # at WP2 (second photo) the nose has turned to the ROI while flying WP1 -> WP2
    d = enu_to_ned(np.array(ROI)) - f.sim.pos_ned_m
    bearing = math.atan2(d[1], d[0])
    err = math.remainder(f.sim.euler_rad[2] - bearing, 2 * math.pi)
    assert abs(err) < math.radians(8)


def test_hold_time_at_a_waypoint() -> None:
    items = [item_at(0, 22, (0, 0, 4.0)), item_at(1, 16, (6.0, 0.0, 4.0), param1=3.0,
                                                  param2=0.3), item_at(2, 16, (6.0, 6.0, 4.0))]
    f = Flight()
    f.ap.missions.set_items(0, items)
    f.ap.start_mission()
    t_arrive = f.run_until(lambda: f.ap.missions.current_seq == 1 and np.linalg.norm(
        enu(f.sim.pos_ned_m)[:2] - (6.0, 0.0)) < 0.3, 40)
    t_next = f.run_until(lambda: f.ap.missions.current_seq == 2, 20)
    assert t_next - t_arrive >= 3.0
    f.run_until(lambda: f.ap.mission_finished, 30)
    f.run(3.0)
    # ends on a waypoint: PX4 switches to Hold there ("Mission finished, loitering")
    assert f.ap.mode is FlightMode.HOLD and f.ap.armed
    assert f.ap.mission_state == MissionState.COMPLETE
    assert any(isinstance(e, StatusText) and e.text == "Mission finished, loitering"
               for e in f.events)
    np.testing.assert_allclose(enu(f.sim.pos_ned_m), (6.0, 6.0, 4.0), atol=0.15)


def test_mission_without_takeoff_item_climbs_first() -> None:
    f = fly([item_at(0, 16, (8.0, 0.0, 1.0), param2=0.5), item_at(1, 21, (8.0, 0.0, 0.0))],
            params={"MIS_TAKEOFF_ALT": 3.0}, timeout_s=60)
    reached = [e.seq for e in f.of(ItemReached)]
    assert reached == [0, 1]
    assert f.sim.crashed is None


def test_rtl_item_returns_home() -> None:
    f = fly([item_at(0, 22, (0, 0, 4.0)), item_at(1, 16, (10.0, 5.0, 4.0), param2=0.5),
             item_at(2, 20)], params={"RTL_RETURN_ALT": 6.0}, timeout_s=90)
    assert f.ap.mode is FlightMode.RTL
    assert [(e.new, e.reason) for e in f.of(ModeChanged)][-1] == (FlightMode.RTL,
                                                                   "mission RTL item")
    np.testing.assert_allclose(f.sim.pos_ned_m[:2], (0.0, 0.0), atol=0.3)


def test_unsupported_item_stops_with_statustext() -> None:
    items = [item_at(0, 22, (0, 0, 3.0)), item_at(1, 31000), item_at(2, 16, (5.0, 0, 3.0))]
    f = Flight()
    f.ap.missions.set_items(0, items)
    f.ap.start_mission()
    f.run_until(lambda: f.ap.mode is FlightMode.HOLD, 30)
    errors = [e for e in f.of(StatusText) if e.severity == MavSeverity.ERROR]
    assert errors and "command 31000 unsupported" in errors[0].text
    assert f.ap.mission_state == MissionState.PAUSED
    assert [e.seq for e in f.of(ItemReached)] == [0]
    f.run(2.0)
    assert -f.sim.pos_ned_m[2] == pytest.approx(3.0, abs=0.2)      # holding, not falling


def test_unsupported_frame_stops_too() -> None:
    f = Flight()
    f.ap.missions.set_items(0, [item_at(0, 22, (0, 0, 3.0)),
                                item_at(1, 16, (5.0, 0.0, 3.0), frame=1)])
    f.ap.start_mission()
    f.run_until(lambda: f.ap.mode is FlightMode.HOLD and f.ap.mission_state ==
                MissionState.PAUSED, 30)
    assert any("frame 1" in e.text for e in f.of(StatusText))


def test_set_current_jumps_and_start_mission_from_seq() -> None:
    items = [item_at(0, 22, (0, 0, 3.0)), item_at(1, 16, (30.0, 0, 3.0)),
             item_at(2, 16, (0.0, 6.0, 3.0), param2=0.5), item_at(3, 21, (0.0, 6.0, 0.0))]
    f = Flight()
    f.ap.missions.set_items(0, items)
    assert f.ap.start_mission(7).result == MavResult.DENIED
    assert f.ap.start_mission(0).accepted and f.ap.armed
    f.run_until(lambda: f.ap.missions.current_seq == 1, 20)
    f.run(1.0)
    assert f.ap.set_mission_current(2).accepted                  # skip the far waypoint
    assert f.ap.set_mission_current(9).result == MavResult.DENIED
    f.run_until(lambda: not f.ap.armed, 60)
    assert max(enu(f.sim.pos_ned_m)[0], 0.0) < 1.0
    reached = [e.seq for e in f.of(ItemReached)]
    assert 1 not in reached and reached[-2:] == [2, 3]
    # a finished mission restarts from the beginning
    assert f.ap.start_mission().accepted
    f.tick()
    assert f.ap.missions.current_seq == 0


def test_dense_waypoints_are_flown_through_without_stopping() -> None:
    angles = np.linspace(0.0, 2 * math.pi, 41)
    pts = [(12.0 + 8.0 * math.cos(a), 8.0 * math.sin(a), 5.0) for a in angles]
    items = [item_at(0, 22, (0, 0, 5.0)), item_at(1, 178, param1=1.0, param2=3.0)]
    items += [item_at(i + 2, 16, p, param2=0.5) for i, p in enumerate(pts)]
    f = Flight()
    f.ap.missions.set_items(0, items)
    f.ap.start_mission()
    f.run_until(lambda: f.ap.missions.current_seq >= 4, 40)
    slow = 0
    t0 = f.t_s
    while not f.ap.mission_finished:
        f.tick()
        if np.linalg.norm(f.sim.vel_ned_m_s) < 1.5 and f.ap.missions.current_seq < len(items) - 3:
            slow += 1
        assert f.t_s < 120
    circle_s = f.t_s - t0
    assert slow == 0                                           # no stop-and-go on the circle
    assert circle_s < 2 * math.pi * 8.0 / 3.0 * 1.3            # near the 3 m/s mission speed
    assert f.max_tilt_rad < math.radians(25)


def check_random_mission(waypoints, speed: float, radius: float) -> None:
    """takeoff → speed → waypoints (acceptance ``radius``, 0 → NAV_ACC_RAD 2 m) → land at the last:
    every item reached in order, no crash, the setpoint never far ahead, landed on the point."""
    items = [item_at(0, 22, (0.0, 0.0, 3.0)), item_at(1, 178, param1=1.0, param2=speed)]
    items += [item_at(i + 2, 16, w, param2=radius) for i, w in enumerate(waypoints)]
    items.append(item_at(len(items), 21, (*waypoints[-1][:2], 0.0)))
    f = fly(items, params={"NAV_ACC_RAD": 2.0}, timeout_s=400)
    assert [e.seq for e in f.of(ItemReached)] == list(range(len(items)))
    assert f.sim.crashed is None and f.ap.landed
    assert f.track_err_m < 0.6
    np.testing.assert_allclose(enu(f.sim.pos_ned_m)[:2], waypoints[-1][:2], atol=0.3)


@settings(max_examples=5, deadline=None)
@given(st.lists(st.tuples(st.floats(-25, 25), st.floats(-25, 25), st.floats(2.0, 8.0)),
                min_size=1, max_size=6),
       st.floats(1.0, 6.0), st.sampled_from([0.0, 0.5, 2.0]))
def test_random_missions_complete_in_order(waypoints, speed, radius) -> None:
    check_random_mission(waypoints, speed, radius)


# Found by randomised runs of the property above (issue 12). Before the fix: (a) the vehicle,
# still overshooting the last waypoint when it entered the 2 m acceptance radius, landed where
# it was, 1.70 m from the LAND item (the setpoint jumped back to the vehicle, 0.62 m error);
# (b) braking for a sharp corner was planned with the acceleration limit widened to the current
# (positive) acceleration, so the next tick could not follow it and the setpoint ran into the
# corner at 1.7 m/s instead of 0.27 (0.76 m tracking error).
@pytest.mark.parametrize("waypoints, speed, radius", [
    pytest.param([(-8.804390224792304, 8.471760311056627, 5.690049921434338)],
                 5.6788661873493185, 0.0, id="lands-on-the-last-waypoint"),
    pytest.param([(4.777688823744903, 11.633952881516791, 5.7694523485239175),
                  (12.140947560025623, -10.290186184122046, 4.226761853207019),
                  (-11.73301125563121, -6.370150326638068, 3.599773010944075),
                  (16.70691614501267, -17.608603611152063, 3.2473398787506143)],
                 5.571112944887038, 0.0, id="brakes-for-a-sharp-corner-in-time"),
])
def test_fast_missions_found_by_exploration(waypoints, speed, radius) -> None:
    check_random_mission(waypoints, speed, radius)


def test_home_is_where_the_vehicle_armed() -> None:
    f = Flight(params={"RTL_RETURN_ALT": 5.0}, start_ned_m=(6.0, -4.0, 0.0))
    f.ap.missions.set_items(0, [item_at(0, 22, (0, 0, 3.0)),
                                item_at(1, 16, (10.0, 10.0, 3.0), param2=0.5),
                                item_at(2, 20)])
    f.ap.start_mission()
    np.testing.assert_allclose(f.ap.home_ned_m, (6.0, -4.0, 0.0))
    lat, lon, alt = f.ap.home_geodetic()
    np.testing.assert_allclose(ORIGIN.to_enu(lat, lon, alt), (-4.0, 6.0, 0.0), atol=1e-6)
    f.run_until(lambda: not f.ap.armed, 90)
    np.testing.assert_allclose(f.sim.pos_ned_m[:2], (6.0, -4.0), atol=0.3)   # RTL to home
