"""The vehicle's clock: rate and current vehicle time from timestamped messages (no sockets,
no sleeping: observations carry their own receipt time)."""

from __future__ import annotations

import numpy as np
import pytest

from mission.mavlink.flightclock import VehicleClock


def _feed(clock: VehicleClock, rate: float, wall_s: float, seed: int = 0,
          boot0: float = 30.0, m0: float = 1000.0) -> float:
    """Messages stamped at vehicle time, received 0.1-5 ms (wall) later; returns the last
    receipt time."""
    rng = np.random.default_rng(seed)
    m = m0
    for k in range(int(wall_s * 400)):  # 400 messages per wall second
        m_sent = m0 + k / 400.0
        m = m_sent + rng.uniform(1e-4, 5e-3)
        clock.observe(boot0 + rate * (m_sent - m0), mono_s=m)
    return m


@pytest.mark.parametrize("rate", [1.0, 4.87, 9.6])
def test_rate_and_time_follow_the_vehicle_not_the_nominal_speed(rate):
    clock = VehicleClock(speed=5.0)
    m = _feed(clock, rate, 6.0)
    assert clock.rate == pytest.approx(rate, rel=0.01)
    boot_true = 30.0 + rate * (m + 0.01 - 1000.0)
    est = clock._now_at(m + 0.01) - clock._c  # 10 ms (wall) after the last message
    assert est == pytest.approx(boot_true, abs=0.02 * rate)


def test_switching_to_the_vehicle_clock_does_not_jump():
    clock = VehicleClock(speed=5.0)
    before = clock._now_at(clock._m0 + 2.0)  # nominal: 10 s after start
    clock.observe(500.0, mono_s=clock._m0 + 2.0)  # the vehicle has been up 500 s
    assert clock._now_at(clock._m0 + 2.0) == pytest.approx(before, abs=1e-9)
    assert clock.vehicle_boot_s() is not None


def test_a_vehicle_reboot_restarts_the_fit():
    clock = VehicleClock(speed=1.0)
    m = _feed(clock, 1.0, 2.0, boot0=100.0)
    t_before = clock._now_at(m)
    clock.observe(0.5, mono_s=m + 0.01)  # boot time went back: a new boot
    assert clock._now_at(m + 0.01) == pytest.approx(t_before + 0.01, abs=0.02)
