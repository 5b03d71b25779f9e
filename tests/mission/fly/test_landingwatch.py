"""mission.fly.landingwatch: how long a PX4 landing takes, and the watcher's one re-command."""

from __future__ import annotations

import pytest

from mission.fly.landingwatch import LandingStep, LandingWatch, landing_time_s


def test_landing_time_is_the_descent_at_px4s_speeds_plus_detection_and_disarm():
    # 4 m at MPC_LAND_SPEED 0.7, the last 1 m (MPC_LAND_ALT3) at MPC_LAND_CRWL 0.3, then 3 s
    # land detector + 2 s COM_DISARM_LAND
    assert landing_time_s(5.0) == pytest.approx(4.0 / 0.7 + 1.0 / 0.3 + 5.0)
    assert landing_time_s(0.5) == pytest.approx(0.5 / 0.3 + 5.0)
    assert landing_time_s(-1.0) == landing_time_s(0.0) == 5.0  # an estimate below home
    assert landing_time_s(5.0, 0.35) > landing_time_s(5.0)


def test_the_allowance_covers_every_landing_measured_on_px4_sitl():
    # 59 landings from 5 m above the ground (PX4 SITL, SIH, x5): "Landing detected" 10.0-16.9 s
    # after the land command, disarmed 2 s later; the CI stall is far outside it
    w = LandingWatch(0.0, 5.0)
    assert w.allowance_s(5.0) > 16.9 + 2.0
    assert w.allowance_s(5.0) < 60.0  # the generic stall rule's time


def test_an_overdue_landing_is_recommanded_once_then_given_up():
    w = LandingWatch(100.0, 5.0)
    due = 100.0 + w.allowance_s(5.0)
    assert w.step(due - 0.1) is LandingStep.WAIT
    assert w.step(due + 0.1) is LandingStep.RESEND
    w.resent(due + 0.1, 0.2)
    again = due + 0.1 + w.allowance_s(0.2)
    assert w.due_s() == pytest.approx(again)
    assert w.step(again - 0.1) is LandingStep.WAIT
    assert w.step(again + 0.1) is LandingStep.GIVE_UP


def test_unreported_or_nonsense_land_speeds_fall_back_to_px4s_defaults():
    default = LandingWatch(0.0, 5.0).due_s()
    assert LandingWatch(0.0, 5.0, 0.0, -1.0).due_s() == pytest.approx(default)


def test_the_reason_says_what_px4_reported_and_that_the_vehicle_was_not_held():
    w = LandingWatch(10.0, 5.0)
    w.resent(40.0, None)
    r = w.reason(60.0, 1.8, 4, "LAND")
    assert r.startswith("landing not detected: it began 5.0 m above home 50 s ago")
    assert "NAV_LAND re-sent at +30 s" in r and "now 1.8 m above home" in r
    assert "landed_state 4" in r and "not held" in r
    assert "on the ground but it did not disarm" in w.reason(60.0, 0.0, 1, "LAND")
