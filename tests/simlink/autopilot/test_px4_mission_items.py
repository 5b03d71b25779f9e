"""Mission items PX4 executes that simlink used to stop at (issue 13): NAV_DELAY, LOITER_TIME,
DO_JUMP, the camera distance trigger, and the camera / gimbal commands passed over."""

from __future__ import annotations

import numpy as np
from autopilot_harness import ORIGIN, Flight, item_at

from simlink.autopilot.events import ItemReached, Photo
from simlink.autopilot.px4_modes import FlightMode


def _fly(items, params=None, timeout_s=120.0) -> Flight:
    f = Flight(params)
    f.ap.missions.set_items(0, tuple(items))
    assert f.ap.start_mission().accepted
    f.run_until(lambda: f.ap.mission_finished, timeout_s)
    return f


def _reached_at(f: Flight, seq: int) -> list[float]:
    return [t for t, e in f.timed if isinstance(e, ItemReached) and e.seq == seq]


def _timed(f: Flight):
    """Record (t, event) pairs while flying (wraps Flight.tick)."""
    f.timed = []
    tick = f.tick

    def timed_tick():
        n = len(f.events)
        tick()
        f.timed.extend((f.t_s, e) for e in f.events[n:])
    f.tick = timed_tick
    return f


def test_nav_delay_waits_in_place_then_goes_on():
    items = [item_at(0, 22, (0, 0, 5)), item_at(1, 16, (10, 0, 5)), item_at(2, 93, param1=4.0),
             item_at(3, 16, (10, 10, 5))]
    f = _timed(Flight())
    f.ap.missions.set_items(0, tuple(items))
    assert f.ap.start_mission().accepted
    f.run_until(lambda: f.ap.mission_finished, 90.0)
    (t1,), (t2,) = _reached_at(f, 1), _reached_at(f, 2)
    assert 3.9 <= t2 - t1 <= 4.3                        # the delay, at the waypoint
    assert f.ap.mode is FlightMode.HOLD                 # finished in the air: Hold, as PX4
    assert np.linalg.norm(f.sim.pos_ned_m[:2] - [10.0, 10.0]) < 1.0


def test_loiter_time_holds_at_its_point_for_param1():
    items = [item_at(0, 22, (0, 0, 5)), item_at(1, 19, (12, 0, 5), param1=3.0),
             item_at(2, 16, (12, 8, 5))]
    f = _timed(Flight({"NAV_ACC_RAD": 2.0}))
    f.ap.missions.set_items(0, tuple(items))
    assert f.ap.start_mission().accepted
    positions = []
    f.run_until(lambda: (positions.append((f.t_s, f.sim.pos_ned_m.copy()))
                         or f.ap.mission_finished), 90.0)
    (t1,) = _reached_at(f, 1)
    during = [p for t, p in positions if t1 - 2.5 <= t <= t1 - 0.2]
    assert during and all(np.linalg.norm(p[:2] - [0.0, 12.0]) < 1.0 for p in during)


def test_do_jump_repeats_param2_times_then_continues():
    items = [item_at(0, 22, (0, 0, 4)), item_at(1, 16, (6, 0, 4)), item_at(2, 16, (6, 6, 4)),
             item_at(3, 177, param1=1, param2=2), item_at(4, 16, (0, 6, 4))]
    f = _timed(Flight())
    f.ap.missions.set_items(0, tuple(items))
    assert f.ap.start_mission().accepted
    f.run_until(lambda: f.ap.mission_finished, 150.0)
    assert len(_reached_at(f, 1)) == 3 and len(_reached_at(f, 2)) == 3   # once + 2 jumps
    assert len(_reached_at(f, 4)) == 1
    assert np.linalg.norm(f.sim.pos_ned_m[:2] - [6.0, 0.0]) < 1.0


def test_camera_distance_trigger_photographs_every_param1_metres():
    items = [item_at(0, 22, (0, 0, 5)), item_at(1, 206, param1=5.0, param3=1.0),
             item_at(2, 16, (20, 0, 5)), item_at(3, 206, param1=0.0),
             item_at(4, 16, (20, 10, 5))]
    f = _fly(items)
    photos = f.of(Photo)
    # one at once (param3 = 1), then every 5 m of the 20 m leg (the waypoint is reached, and
    # the trigger switched off, just before the 20 m mark); none on the last leg
    east = [float(ORIGIN.to_enu(p.lat_deg, p.lon_deg)[0]) for p in photos]
    assert len(photos) == 4 and photos[0].seq == 1
    assert np.allclose(np.diff(east), 5.0, atol=0.2), east


def test_camera_and_gimbal_items_are_passed_over_as_px4():
    items = [item_at(0, 22, (0, 0, 4)), item_at(1, 530, param2=0.0),
             item_at(2, 1000, param1=-45.0), item_at(3, 205, param1=-45.0),
             item_at(4, 214, param1=2000.0), item_at(5, 16, (5, 0, 4))]
    f = _fly(items)
    assert [e.seq for e in f.of(ItemReached)] == [0, 1, 2, 3, 4, 5]
    assert f.ap.mode is FlightMode.HOLD and not f.of(Photo)     # finished hovering: Hold
