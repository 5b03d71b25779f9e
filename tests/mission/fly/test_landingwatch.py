"""mission.fly.landingwatch: how long a PX4 landing takes, the watcher's one re-command, and
when it gives up: a stalled descent (synthetic 30 Hz height histories with centimetre noise),
or a slow one that outlasts the watch's bound."""

from __future__ import annotations

import numpy as np
import pytest

from mission.fly.landingwatch import (
    MAX_WATCH_FACTOR,
    STALL_PROGRESS_M,
    STALL_WINDOW_S,
    LandingStep,
    LandingWatch,
    landing_time_s,
)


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


# ------------------------------------------------------------------ a slow landing vs a stalled one
RATE_HZ = 30.0  # PX4's LOCAL_POSITION_NED on the API link
NOISE_M = 0.02  # its height estimate's centimetre noise (seeded: the histories are fixed)


def _watched(height_at, until_s: float, start_m: float = 5.0, seed: int = 1):
    """Feed a watch begun at t = 0 from ``start_m`` the heights ``height_at(t)`` + noise at
    30 Hz, re-commanding when told; (the steps, the watch) up to GIVE_UP or ``until_s``."""
    rng = np.random.default_rng(seed)
    w = LandingWatch(0.0, start_m)
    steps = []
    for k in range(int(until_s * RATE_HZ) + 1):
        t = k / RATE_HZ
        h = height_at(t) + rng.normal(0.0, NOISE_M)
        w.observe(t, h)
        step = w.step(t)
        if step is not LandingStep.WAIT:
            steps.append((t, step))
        if step is LandingStep.RESEND:
            w.resent(t, h)
        if step is LandingStep.GIVE_UP:
            break
    return steps, w


def test_a_steady_slow_descent_is_waited_for_past_both_allowances():
    # 30 m at 0.15 m/s (a slow MPC_LAND_SPEED the vehicle did not report): 200 s to the ground,
    # where the default speeds expect 54 s and allow 2 x that, then 2 x again from the height
    # at the re-command
    steps, w = _watched(lambda t: max(0.0, 30.0 - 0.15 * t), 190.0, start_m=30.0)
    assert [s for _t, s in steps] == [LandingStep.RESEND]  # re-commanded once, never given up
    assert w.due_s() < 190.0 < w.bound_s()  # the waiting is past the second allowance
    assert w.descent_m(190.0) == pytest.approx(1.5, abs=0.05)  # 0.15 m/s over 10 s


def test_a_descent_stalled_on_the_ground_estimate_15_m_up_is_given_up():
    # the CI case: down to an estimate 1.5 m above home at 0.7 m/s, then flat (on the ground)
    steps, w = _watched(lambda t: max(1.5, 5.0 - 0.7 * t), 200.0)
    (t_resend, first), (t_end, last) = steps
    assert first is LandingStep.RESEND and last is LandingStep.GIVE_UP
    assert t_end == pytest.approx(w.due_s(), abs=0.1)  # at the second allowance's end
    assert w.ended == "stalled" and abs(w.descent_m(t_end)) < STALL_PROGRESS_M
    r = w.reason(t_end, 1.5, 4, "LAND")
    assert "the descent stalled (0.0" in r or "the descent stalled (-0.0" in r, r
    assert f"lower than {STALL_WINDOW_S:g} s before" in r and "now 1.5 m above home" in r


def test_noise_alone_is_no_progress():
    steps, w = _watched(lambda t: 2.0, 200.0, start_m=2.0, seed=7)
    assert [s for _t, s in steps] == [LandingStep.RESEND, LandingStep.GIVE_UP]
    assert w.ended == "stalled" and steps[-1][0] == pytest.approx(w.due_s(), abs=0.1)


def test_a_landing_still_descending_ends_at_the_watchs_bound():
    # 0.05 m/s from 30 m: 600 s; still coming down at the bound, reported as such
    steps, w = _watched(lambda t: max(0.0, 30.0 - 0.05 * t), 700.0, start_m=30.0)
    t_end, last = steps[-1]
    assert last is LandingStep.GIVE_UP and w.ended == "bound"
    assert t_end == pytest.approx(MAX_WATCH_FACTOR * w.allowance_s(30.0), abs=0.1)
    r = w.reason(t_end, 30.0 - 0.05 * t_end, 4, "LAND")
    assert w.descent_m(t_end) == pytest.approx(0.5, abs=0.05)  # 0.05 m/s over 10 s
    assert f"still descending ({w.descent_m(t_end):.2f} m lower than 10 s before) but past " \
        "the watch's bound of 398 s" in r, r


def test_a_height_unknown_over_the_window_shows_no_progress():
    w = LandingWatch(0.0, 5.0)
    w.observe(0.0, 5.0)
    w.observe(1.0, None)  # ignored
    assert w.descent_m(30.0) is None and w.stalled(30.0)
