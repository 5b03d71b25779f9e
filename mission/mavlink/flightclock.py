"""The one clock protocol, and the client's clocks: the wall clock and the vehicle's own clock.

A :class:`Clock` has ``now_s()`` (seconds, monotonic, continuous) and ``sleep_until(t_s)``. Every
client component takes one: the streamer schedules every setpoint on it, the link maps every
telemetry timestamp onto it (so the tracking error in the report compares position and plan at
the same *vehicle* time) and the mission protocol client times its retries on it. The
implementations: :class:`WallClock` and :class:`VehicleClock` here; simlink's in-process
simulator clocks (``simlink.harness.inprocess.LockstepSimClock`` / ``FollowSimClock``, the
simulator's own time) and its server clocks (``simlink.harness.clock``, which add what the
server loop needs).

:class:`WallClock` is monotonic wall time x ``speed``: right for a real vehicle (``speed`` 1).
A SITL vehicle running faster than real time (PX4's ``PX4_SIM_SPEED_FACTOR``) does not run at
exactly that factor: speed factor 5 measured 4.87 x on a loaded machine, so wall time x 5 drifts
against PX4 by 0.13 s every vehicle second and the setpoints run ahead of the vehicle.
:class:`VehicleClock` instead follows the vehicle's own time: every message PX4 stamps with
``time_boot_ms`` (ATTITUDE, LOCAL_POSITION_NED, SYSTEM_TIME, ...) is an observation
``(wall time of receipt, vehicle boot time)``. The rate (vehicle seconds per wall second) is a
least-squares fit over the last seconds of observations, and the current vehicle time is the
upper envelope of the recent observations extrapolated at that rate (a message is stamped before
it is sent, so the one delayed least gives the latest time). Before the first observation the
clock runs at the nominal ``speed``; at the first one it switches over without a jump (the flight
clock is the vehicle's boot time plus a constant).
"""

from __future__ import annotations

import collections
import logging
import time
from typing import Protocol

import numpy as np

log = logging.getLogger(__name__)


class Clock(Protocol):
    """Time for every client component: ``now_s`` (seconds, monotonic) and ``sleep_until`` a
    deadline in the same seconds."""

    def now_s(self) -> float: ...

    def sleep_until(self, t_s: float) -> None: ...


FlightClock = Clock
"""The name :mod:`mission.fly.offboard` still imports; the same protocol."""


class WallClock:
    """Monotonic wall time scaled by ``speed`` (a simulator running ``speed`` times real time)."""

    def __init__(self, speed: float = 1.0):
        self.speed = float(speed)
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        return (time.monotonic() - self._t0) * self.speed

    def sleep_until(self, t_s: float) -> None:
        dt = (t_s - self.now_s()) / self.speed
        if dt > 0:
            time.sleep(dt)


class VehicleClock:
    """A :class:`Clock` following the vehicle's boot time (see the module docstring).

    Parameters
    ----------
    speed : float
        The nominal rate (vehicle seconds per wall second) until enough observations arrived;
        the fit is clamped to [speed / 50, speed x 50] (a real vehicle is 1 x whatever
        ``--speed`` said).
    fit_window_s : float
        Wall seconds of observations the rate is fitted over.
    """

    _MIN_SPACING_S = 0.02  # store at most 50 observations per wall second
    _ENVELOPE = 12  # recent observations the current time is extrapolated from

    def __init__(self, speed: float = 1.0, fit_window_s: float = 5.0):
        self.nominal = float(speed)
        self.rate = float(speed)
        self._m0 = time.monotonic()
        self._obs: collections.deque[tuple[float, float]] = collections.deque(
            maxlen=int(fit_window_s / self._MIN_SPACING_S))
        self._recent: collections.deque[tuple[float, float]] = collections.deque(
            maxlen=self._ENVELOPE)
        self._c: float | None = None  # flight clock = boot time + _c
        self._last = 0.0
        self._since_fit = 0
        self.observations = 0

    # ------------------------------------------------------------------ feeding
    def observe(self, boot_s: float, mono_s: float | None = None) -> None:
        """A message stamped ``boot_s`` (vehicle boot time, s) arrived (now, or at ``mono_s``)."""
        m = time.monotonic() if mono_s is None else mono_s
        if self._c is None:
            self._c = self._now_at(m) - boot_s
            log.info("flight clock follows the vehicle: boot time %.3f s", boot_s)
        self.observations += 1
        self._recent.append((m, boot_s))
        if self._obs and m - self._obs[-1][0] < self._MIN_SPACING_S:
            if boot_s > self._obs[-1][1]:  # keep the newest stamp within the slot
                self._obs[-1] = (self._obs[-1][0], boot_s)
            return
        if self._obs and boot_s + 1.0 < self._obs[-1][1]:  # the vehicle rebooted
            log.warning("vehicle time went back from %.3f to %.3f s", self._obs[-1][1], boot_s)
            self._c = self._now_at(m) - boot_s
            self._obs.clear()
            self._recent.clear()
            self._recent.append((m, boot_s))
        self._obs.append((m, boot_s))
        self._since_fit += 1
        if self._since_fit >= 25 and len(self._obs) >= 25:
            self._fit()

    def _fit(self) -> None:
        self._since_fit = 0
        a = np.asarray(self._obs)
        span = a[-1, 0] - a[0, 0]
        if span < 0.5:
            return
        slope = float(np.polyfit(a[:, 0] - a[0, 0], a[:, 1], 1)[0])
        self.rate = min(max(slope, self.nominal / 50.0), self.nominal * 50.0)

    # ------------------------------------------------------------------ reading
    def _now_at(self, m: float) -> float:
        if self._c is None or not self._recent:
            return (m - self._m0) * self.nominal
        r = self.rate
        boot = max(b + r * (m - mi) for mi, b in self._recent)
        return boot + self._c

    def now_s(self) -> float:
        t = self._now_at(time.monotonic())
        if t < self._last:  # a refit may pull the estimate back a little: never backwards
            return self._last
        self._last = t
        return t

    def vehicle_boot_s(self) -> float | None:
        """The vehicle's boot time now (s), or None before the first observation."""
        return None if self._c is None else self.now_s() - self._c

    def sleep_until(self, t_s: float) -> None:
        while True:
            dt = (t_s - self.now_s()) / self.rate
            if dt <= 0:
                return
            time.sleep(min(dt, 0.05))


__all__ = ["Clock", "FlightClock", "VehicleClock", "WallClock"]
