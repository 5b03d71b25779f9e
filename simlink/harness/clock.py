"""The server's injected simulation clocks: real time scaled by a speed factor, or lockstep.

Both are :class:`mission.mavlink.flightclock.Clock` s (``now_s``, ``sleep_until``). The server
loop asks two more questions (:class:`ServerClock`): how many wall seconds remain until a given
simulation time (``wall_s_until``), which it uses as a ``select`` timeout, and to fall back when
physics cannot keep up (``slip``). Nothing in the simulation logic sleeps; with
:class:`LockstepClock` the caller advances time explicitly and every wait is zero, so tests run
as fast as the CPU allows and are deterministic.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from typing import Protocol

from mission.mavlink.flightclock import Clock
from simlink.errors import ParameterError

log = logging.getLogger(__name__)


class ServerClock(Clock, Protocol):
    """What the server loop needs from a clock (simulation seconds since start)."""

    def wall_s_until(self, t_s: float) -> float: ...

    def slip(self, behind_s: float) -> None: ...


class RealTimeClock:
    """Simulation time = wall time since start × ``speed``.

    Parameters
    ----------
    speed : float
        Simulation seconds per wall second (> 0). Every rate and timeout expressed in simulation
        time therefore runs ``speed`` times faster on the wall clock.
    monotonic : callable, optional
        Wall-clock source in seconds (injected for tests); default ``time.monotonic``.
    """

    def __init__(self, speed: float = 1.0, monotonic: Callable[[], float] = time.monotonic):
        if not (speed > 0 and speed < 1e6):
            raise ParameterError(f"speed = {speed!r}: must be > 0 (simulation s per wall s)")
        self.speed = float(speed)
        self._monotonic = monotonic
        self._t0_wall_s = monotonic()
        self._offset_s = 0.0

    def now_s(self) -> float:
        """Current simulation time in seconds."""
        return (self._monotonic() - self._t0_wall_s) * self.speed - self._offset_s

    def wall_s_until(self, t_s: float) -> float:
        """Wall seconds until simulation time ``t_s`` (0 if already past)."""
        return max(0.0, (t_s - self.now_s()) / self.speed)

    def sleep_until(self, t_s: float) -> None:
        """Sleep on the wall clock until simulation time ``t_s``."""
        dt = self.wall_s_until(t_s)
        if dt > 0:
            time.sleep(dt)

    def slip(self, behind_s: float) -> None:
        """Let the clock fall back by ``behind_s`` simulation seconds.

        Called by the server when physics cannot keep up: simulation time then slows down
        instead of the loop trying to catch up in one burst (which would stall the network).
        """
        if behind_s > 0:
            self._offset_s += behind_s
            log.debug("clock slipped %.3f s (physics behind real time x %.3g)", behind_s,
                      self.speed)


class LockstepClock:
    """A clock that moves only when told to: ``advance(dt_s)`` or ``set(t_s)``.

    ``wall_s_until`` is always 0, so a server driven by it runs as fast as possible.
    """

    def __init__(self, t0_s: float = 0.0):
        self._t_s = float(t0_s)

    def now_s(self) -> float:
        return self._t_s

    def wall_s_until(self, t_s: float) -> float:
        return 0.0

    def advance(self, dt_s: float) -> None:
        """Move simulation time forward by ``dt_s`` >= 0 seconds."""
        if not dt_s >= 0:
            raise ParameterError(f"dt_s = {dt_s!r}: must be >= 0")
        self._t_s += dt_s

    def set(self, t_s: float) -> None:
        """Jump to simulation time ``t_s`` (never backwards)."""
        self._t_s = max(self._t_s, float(t_s))

    def sleep_until(self, t_s: float) -> None:
        """Nothing waits in lockstep: time jumps to ``t_s`` (as :meth:`set`)."""
        self.set(t_s)

    def slip(self, behind_s: float) -> None:
        """Lockstep never slips: the caller decides how far time goes."""
