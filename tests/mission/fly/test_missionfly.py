"""mission.fly.missionfly's watch logic on its own: which item PX4 is flying to, and MISSION_START
retried while PX4 has not yet validated the upload (both measured on PX4 SITL, docs/px4.md)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from mission.fly.missionfly import MISSION_START_WINDOW_S, MissionFlight, _current_item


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
