"""mission.fly.missionfly's watch logic on its own: which item PX4 is flying to, and MISSION_START
retried while PX4 has not yet validated the upload (both measured on PX4 SITL, docs/px4.md)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from mission.fly.landingwatch import landing_time_s
from mission.fly.missionfly import (
    MISSION_START_WINDOW_S,
    MissionFlight,
    _current_item,
    stopping_distance_m,
)


@pytest.mark.parametrize("current, reached, expected", [
    (None, [], None),
    (None, [3], None),          # no MISSION_CURRENT yet: nothing to say
    (5, [], 5),
    (45, [44, 46], 47),         # PX4 reported 46 reached, MISSION_CURRENT still says 45
    (47, [44, 46], 47),
    (50, [44, 46], 50),         # MISSION_CURRENT newer than the last reached item
])
def test_the_current_item_follows_the_latest_reached_one(current, reached, expected):
    assert _current_item(current, reached) == expected


class _Clock:
    def __init__(self):
        self.t = 0.0

    def now_s(self):
        return self.t


def _flight(answers, armed=True):
    """A MissionFlight shell whose MISSION_START gets ``answers`` (True = accepted) in turn."""
    clock = _Clock()
    fl = MissionFlight.__new__(MissionFlight)
    fl.clock = clock
    fl.link = SimpleNamespace(state=SimpleNamespace(armed=armed, last_text="No valid mission"))
    sent = []

    def command_wait(cmd, params):
        sent.append(cmd)
        clock.t += 0.1
        return answers[len(sent) - 1] if len(sent) <= len(answers) else answers[-1]

    def wait(pred, timeout_s):
        clock.t += timeout_s
        return False

    fl._command_wait, fl._wait = command_wait, wait
    return fl, sent


def test_mission_start_is_retried_until_px4_accepts_it():
    fl, sent = _flight([False, False, True])
    assert fl._start_mission() is True
    assert sent == [300, 300, 300]


def test_mission_start_gives_up_after_its_window():
    fl, sent = _flight([False])
    assert fl._start_mission() is False
    assert fl.clock.t >= MISSION_START_WINDOW_S
    assert len(sent) == pytest.approx(MISSION_START_WINDOW_S / 0.6, abs=2)


def test_mission_start_is_not_retried_on_a_disarmed_vehicle():
    fl, sent = _flight([False], armed=False)
    assert fl._start_mission() is False
    assert sent == [300]


def _timed_flight(world, answers):
    """A MissionFlight shell on a simulated clock: ``world(t, state)`` updates what the vehicle
    has reported by time t; commands get ``answers`` in turn (the last one repeats)."""
    clock = _Clock()
    fl = MissionFlight.__new__(MissionFlight)
    fl.clock = clock
    st = SimpleNamespace(armed=False, last_text="", mission_total=None, mission_state=0)
    fl.link = SimpleNamespace(state=st, alive=lambda t, timeout: True)
    fl.cfg = SimpleNamespace(link_timeout_s=3.0)
    sent = []

    def command_wait(cmd, params):
        sent.append(cmd)
        clock.t += 0.05
        world(clock.t, st)
        return answers[min(len(sent), len(answers)) - 1]

    def wait(pred, timeout_s):
        end = clock.t + timeout_s
        while clock.t < end:
            world(clock.t, st)
            if pred():
                return True
            clock.t += 0.05
        return bool(pred())

    fl._command_wait, fl._wait = command_wait, wait
    return fl, sent


def test_a_start_refused_right_after_arming_is_retried_once_the_heartbeat_says_armed():
    # PX4 ACKs the arm command before its next HEARTBEAT says armed (1 Hz): the retry loop must
    # not take the stale "disarmed" for an auto-disarm (CI: refused once, never retried)
    def world(t, st):
        st.armed = t >= 0.4

    fl, sent = _timed_flight(world, [True, False, True])
    assert fl._arm() == ""
    assert fl._start_mission() is True
    assert sent == [400, 300, 300]


def test_arming_waits_for_the_vehicle_to_report_the_uploaded_mission_ready():
    # PX4 checks the mission once its fence is loaded (0.5 s at 5 x): MISSION_CURRENT then
    # reports the new total and MISSION_STATE_NOT_STARTED
    def world(t, st):
        if t >= 0.2:
            st.mission_total, st.mission_state = 12, 1  # the old state: no mission
        if t >= 0.7:
            st.mission_state = 2

    fl, _ = _timed_flight(world, [True])
    assert fl._wait_mission_accepted(12) is True
    assert 0.7 <= fl.clock.t < 1.0


def test_a_vehicle_that_reports_no_mission_state_is_not_waited_for():
    def world(t, st):
        st.mission_total, st.mission_state = 12, 0

    fl, _ = _timed_flight(world, [True])
    assert fl._wait_mission_accepted(12) is True
    assert fl.clock.t < 0.1


# ------------------------------------------------------------------ a waypoint passed, not taken
_WP_X_M, _PASS_Y_M, _PASS_SPEED_M_S = 20.0, 0.3, 3.5


def _pass_flight(track):
    """A MissionFlight shell watching items 0 (waypoint at the origin), 1 (waypoint 5 m above
    home at (_WP_X_M, 0) ENU) and 2 (NAV_LAND) on a simulated clock; ``track(t)`` gives the
    vehicle's ENU (x, y), speed and whether PX4 has now taken item 1. It lands at once after."""
    from mission.fly.vehicle import Home, ReportedState
    from mission.mavlink.missionitem import MissionItem
    from mission.mavlink.vocabulary import MavCmd, MavFrame

    clock = _Clock()
    st = ReportedState(armed=True, landed_state=2, mode="MISSION", mission_current=1,
                       home=Home(0.0, 0.0, 10.0, (0.0, 0.0, 0.0)))
    fl = MissionFlight.__new__(MissionFlight)
    fl.clock, fl.offset_ned_m = clock, np.zeros(3)
    fl.items = [MissionItem(k, MavFrame.GLOBAL_RELATIVE_ALT, cmd, z=5.0)
                for k, cmd in enumerate((MavCmd.NAV_WAYPOINT, MavCmd.NAV_WAYPOINT,
                                         MavCmd.NAV_LAND))]
    fl._wp_enu = {0: np.zeros(2), 1: np.array([_WP_X_M, 0.0])}
    fl.traj = SimpleNamespace(duration_s=30.0)
    fl.cfg = SimpleNamespace(link_timeout_s=3.0, command_timeout_s=1.0)
    taken_at = []

    def pump(t):
        (x, y), speed, taken = track(t)
        st.pos_ned_m, st.speed_m_s = (y, x, -6.2), speed  # 1.2 m above the item: refused
        if taken and not taken_at:
            taken_at.append(t)
            st.mission_reached.append(1)
        if taken_at and t > taken_at[0] + 1.0:
            st.mission_reached.append(2)
            st.armed, st.landed_state = False, 1

    def sleep_until(t):
        clock.t = t

    fl.clock.sleep_until = sleep_until
    fl.link = SimpleNamespace(state=st, alive=lambda t, timeout: True, pump=pump,
                              param_values={})
    held = []
    fl._report = lambda *a, **k: None
    fl._set_phase = lambda phase: held.append(phase)
    fl._command_wait = lambda cmd, params: True
    fl._wait = lambda pred, timeout_s: True
    pump(0.0)
    return fl, held


def _braked(t, t_pass, v, acc=3.0, jerk=4.0):
    """Distance past the closest point and speed of a jerk-limited stop from ``v`` begun at
    ``t_pass`` (deceleration ramped at ``jerk`` up to ``acc``), by 1 ms steps."""
    s, a, tau = 0.0, 0.0, t_pass
    while tau < t and v > 0.0:
        a = min(acc, a + jerk * 1e-3)
        v = max(0.0, v - a * 1e-3)
        s += v * 1e-3
        tau += 1e-3
    return s, v


def test_a_refused_waypoint_px4_brakes_past_and_comes_back_to_is_not_a_miss():
    # PX4 SITL (CI, substation item 45): home's altitude stepped 1 m just before the pass, so
    # PX4 refused the waypoint on height, braked from 3.47 m/s to a stop ~3 m past it (its own
    # stopping distance), drifted 0.5 m on while it yawed round (3.33 m away: the old fixed
    # 3 m rule held it there) and would have come back; the flight is good
    t_pass = _WP_X_M / _PASS_SPEED_M_S
    s_stop, _ = _braked(1e9, t_pass, _PASS_SPEED_M_S)
    t_stop = t_pass + 2.0

    def track(t):
        if t <= t_pass:
            return (_PASS_SPEED_M_S * t, _PASS_Y_M), _PASS_SPEED_M_S, False
        s, v = _braked(t, t_pass, _PASS_SPEED_M_S)
        if v > 0.0 or t < t_stop:
            return (_WP_X_M + s, _PASS_Y_M), v, False
        far = s_stop + min(0.5, 0.5 * (t - t_stop))  # yawing round, drifting on at 0.5 m/s
        if t < t_stop + 2.0:
            return (_WP_X_M + far, _PASS_Y_M), 0.5, False
        back = min(far, 1.0 * (t - t_stop - 2.0))  # back at 1 m/s: taken on arrival
        return (_WP_X_M + far - back, _PASS_Y_M), 1.0, back >= far

    fl, held = _pass_flight(track)
    assert np.hypot(s_stop + 0.5, _PASS_Y_M) > _PASS_Y_M + 3.0  # the old rule's hold
    outcome, reason = fl._watch_mission(3)
    assert outcome.value == "completed", reason
    assert "hold" not in held


def test_a_waypoint_px4_flies_on_past_is_held_once_beyond_its_stopping_distance():
    # PX4 flies on at speed with the waypoint still current (measured earlier on the substation,
    # through an obstacle): held as soon as it is farther than PX4 could need to stop + 1 m
    stop = stopping_distance_m(_PASS_SPEED_M_S, 3.0, 4.0)

    def track(t):
        return (_PASS_SPEED_M_S * t, _PASS_Y_M), _PASS_SPEED_M_S, False

    fl, held = _pass_flight(track)
    outcome, reason = fl._watch_mission(3)
    assert outcome.value == "aborted" and held[-1] == "hold"
    past = _PASS_SPEED_M_S * fl._t_end - _WP_X_M
    assert stop + 1.0 < past < stop + 1.0 + _PASS_SPEED_M_S * 0.1  # caught within 2 ticks
    assert "item 1 (NAV_WAYPOINT" in reason and "at 3.5 m/s" in reason, reason
    assert "1.20 m above its height" in reason, reason  # the height PX4 judged it on


def test_stopping_distance_is_px4s_jerk_limited_braking():
    # the closed form bounds a 1 ms integration of the same stop from above (a miss is called
    # only past it), tightly at the speeds that matter; and the measured case
    for v, slack in ((1.0, 0.2), (3.47, 0.05), (4.95, 0.05)):
        s, _ = _braked(1e9, 0.0, v)
        assert s <= stopping_distance_m(v, 3.0, 4.0) <= s * (1.0 + slack) + 0.05
    assert stopping_distance_m(3.47, 3.0, 4.0) == pytest.approx(3.3, abs=0.05)
    assert stopping_distance_m(0.0, 3.0, 4.0) == 0.0


# ------------------------------------------------------------------ a landing PX4 does not detect
_LAND_FROM_M = 5.0


def _landing_flight(landed, params=None, final="NAV_LAND", speed_m_s=0.7):
    """A MissionFlight shell on a simulated clock whose vehicle is at its final NAV_LAND (item
    1) from t = 0, _LAND_FROM_M above home, descending at ``speed_m_s`` to the ground and staying
    there armed until ``landed(t, sent)`` (``sent``: the (t, command) pairs sent so far) says
    PX4 has detected the landing; then it disarms. A NAV_LAND sent puts it in Land mode."""
    from mission.fly.vehicle import Home, ReportedState
    from mission.mavlink.missionitem import MissionItem
    from mission.mavlink.vocabulary import MavCmd, MavFrame

    clock = _Clock()
    rtl = final == "RTL"  # PX4 counts a final RETURN_TO_LAUNCH reached as RTL begins
    st = ReportedState(armed=True, landed_state=4, mode="RTL" if rtl else "MISSION",
                       mission_current=1, home=Home(0.0, 0.0, 10.0, (0.0, 0.0, 0.0)),
                       mission_reached=[0, 1] if rtl else [0])
    fl = MissionFlight.__new__(MissionFlight)
    fl.clock, fl.offset_ned_m = clock, np.zeros(3)
    last = MavCmd.NAV_RETURN_TO_LAUNCH if rtl else MavCmd.NAV_LAND
    fl.items = [MissionItem(0, MavFrame.GLOBAL_RELATIVE_ALT, MavCmd.NAV_WAYPOINT, z=5.0),
                MissionItem(1, MavFrame.GLOBAL_RELATIVE_ALT, last, z=0.0)]
    fl._wp_enu = {0: np.zeros(2)}
    fl.traj = SimpleNamespace(duration_s=30.0)
    fl.cfg = SimpleNamespace(link_timeout_s=3.0, command_timeout_s=1.0)
    sent, phases = [], []

    def pump(t):
        st.pos_ned_m, st.speed_m_s = (0.0, 0.0, -max(0.0, _LAND_FROM_M - speed_m_s * t)), 0.0
        if st.armed and landed(t, sent):
            st.mission_reached.append(1)
            st.armed, st.landed_state = False, 1

    def command_wait(cmd, params):
        sent.append((clock.t, cmd))
        if cmd == MavCmd.NAV_LAND:
            st.mode = "LAND"
        return True

    def sleep_until(t):
        clock.t = t

    fl.clock.sleep_until = sleep_until
    fl.link = SimpleNamespace(state=st, alive=lambda t, timeout: True, pump=pump,
                              param_values=dict(params or {}))
    fl._report = lambda *a, **k: None
    fl._set_phase = phases.append
    fl._command_wait = command_wait
    fl._wait = lambda pred, timeout_s: True
    pump(0.0)
    return fl, sent, phases


def test_a_landing_px4_never_detects_is_recommanded_once_then_reported_and_not_held():
    # PX4 SITL (CI, the substation's final NAV_LAND): on the ground with its height estimate
    # 1.5-2 m up, no "Landing detected" for 60 s; the old stall rule then switched it to Hold,
    # which climbs back to hover. Now: NAV_LAND re-sent once when overdue, then reported
    fl, sent, phases = _landing_flight(lambda t, sent: False)
    outcome, reason = fl._watch_mission(2)
    due = 2.0 * landing_time_s(_LAND_FROM_M)
    assert outcome.value == "aborted" and "landing not detected" in reason, reason
    assert [c for _, c in sent] == [21]  # NAV_LAND once; no DO_SET_MODE (Hold)
    assert due < sent[0][0] <= due + 0.1
    assert "hold" not in phases and phases[-1] == "landing not detected"
    # the second allowance is for a landing from the ground (the estimate says 0 m by then)
    assert fl._t_end == pytest.approx(sent[0][0] + 2.0 * landing_time_s(0.0), abs=0.1)
    assert "began 5.0 m above home" in reason and "re-sent at +28 s" in reason, reason
    assert "armed in LAND" in reason and "landed_state 4" in reason, reason


def test_a_landing_px4_detects_after_the_recommand_completes_the_flight():
    fl, sent, phases = _landing_flight(lambda t, sent: bool(sent) and t > sent[0][0] + 3.0)
    outcome, reason = fl._watch_mission(2)
    assert outcome.value == "completed", reason
    assert [c for _, c in sent] == [21]


def test_a_slow_landing_inside_its_allowance_is_left_alone():
    # 25 s from 5 m: slower than PX4's 14 s, within 2 x; and 35 s with the vehicle's own
    # MPC_LAND_SPEED of 0.35 m/s (reported by PARAM_VALUE; 20 s expected, 28 s by default)
    for after_s, params in ((25.0, None), (35.0, {"MPC_LAND_SPEED": 0.35})):
        fl, sent, phases = _landing_flight(lambda t, sent, a=after_s: t >= a, params)
        outcome, reason = fl._watch_mission(2)
        assert outcome.value == "completed", reason
        assert sent == [] and "hold" not in phases


def test_a_landing_still_descending_past_both_allowances_is_watched_until_it_lands():
    # 0.12 m/s (a slow MPC_LAND_SPEED not reported): overdue at 28 s, re-commanded 1.6 m up, due
    # again at 46 s while it came down 0.6 m over the last 10 s (the ground at 42 s): waited for
    fl, sent, phases = _landing_flight(lambda t, sent: t >= 48.0, speed_m_s=0.12)
    outcome, reason = fl._watch_mission(2)
    assert outcome.value == "completed", reason
    assert [c for _, c in sent] == [21]  # re-commanded once, never held
    assert "landing not detected" not in phases and "hold" not in phases


def test_rtls_final_landing_px4_never_detects_is_recommanded_once_then_reported():
    # small.json ends with RETURN_TO_LAUNCH: PX4 lands in RTL mode (landed_state LANDING); the
    # same landing watch, where only the mission's time budget (3 x its time + 60 s) was
    fl, sent, phases = _landing_flight(lambda t, sent: False, final="RTL")
    outcome, reason = fl._watch_mission(2)
    assert outcome.value == "aborted" and "landing not detected" in reason, reason
    assert [c for _, c in sent] == [21] and "hold" not in phases
    assert fl._t_end < 2.0 * landing_time_s(_LAND_FROM_M) + 2.0 * landing_time_s(0.0) + 0.2
