"""Injected clocks: real time × speed (with slip), and lockstep."""

from __future__ import annotations

import pytest

from simlink.errors import ParameterError
from simlink.harness.clock import LockstepClock, RealTimeClock


class _Wall:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_real_time_scaled_by_speed():
    w = _Wall()
    c = RealTimeClock(4.0, monotonic=w)
    assert c.now_s() == 0.0
    w.t += 1.5
    assert c.now_s() == pytest.approx(6.0)
    assert c.wall_s_until(10.0) == pytest.approx(1.0)
    assert c.wall_s_until(2.0) == 0.0
    c.slip(2.0)
    assert c.now_s() == pytest.approx(4.0)


@pytest.mark.parametrize("speed", [0, -1, float("nan"), float("inf")])
def test_bad_speed(speed):
    with pytest.raises(ParameterError, match="speed"):
        RealTimeClock(speed)


def test_lockstep_moves_only_when_told():
    c = LockstepClock()
    assert c.now_s() == 0.0 and c.wall_s_until(5.0) == 0.0
    c.advance(0.25)
    c.set(0.1)  # never backwards
    assert c.now_s() == 0.25
    c.set(2.0)
    assert c.now_s() == 2.0
    with pytest.raises(ParameterError):
        c.advance(-1)


def test_server_clocks_are_client_clocks():
    c = LockstepClock()
    c.sleep_until(1.5)  # lockstep: sleeping is jumping
    assert c.now_s() == 1.5
    c.sleep_until(1.0)  # never backwards
    assert c.now_s() == 1.5
    w = _Wall()
    r = RealTimeClock(2.0, monotonic=w)
    w.t += 1.0
    r.sleep_until(1.0)  # already past: returns at once
    assert r.now_s() == pytest.approx(2.0)
