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
