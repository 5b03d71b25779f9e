"""A multicopter landing watched from the ground: how long PX4 may take, and what to do when late.

PX4's land task (FlightTaskAuto ``_prepareLandSetpoints``) descends at MPC_LAND_SPEED below
MPC_LAND_ALT2 (faster above it) and at MPC_LAND_CRWL below MPC_LAND_ALT3 when a distance sensor
gives the height; its multicopter land detector then needs three hysteresis stages (ground
contact, maybe landed, landed) of 1/3 s each, 1 s each while a distance sensor is fitted but
not valid, and commander disarms COM_DISARM_LAND (2 s) after "Landing detected". So a landing
from ``h`` m takes about ``(h - ALT3) / LAND_SPEED + ALT3 / LAND_CRWL + 3 s + 2 s``: 14 s from
5 m with PX4's defaults (12 s to "Landing detected"); measured on PX4 SITL (SIH, x5), 59
landings from 5 m above the ground: 10.0-16.9 s to "Landing detected" (median 12.0 s), the
disarm 2 s later (a 60th was never detected: SIH's range finder, tests/px4/conftest.py).

A landing that takes more than :data:`OVERDUE_FACTOR` times that is overdue. The vehicle is then
re-commanded to land once (MAV_CMD_NAV_LAND, what QGroundControl's Land action sends: PX4 lands
where it is) and, still not down after the same time again, reported if its descent has stalled:
its height estimate (fed by the caller, :meth:`LandingWatch.observe`) came down less than
:data:`STALL_PROGRESS_M` over the last :data:`STALL_WINDOW_S` (each end the median of
:data:`STALL_MEDIAN_S` of samples, so PX4's centimetre noise at 30 Hz is no progress). A landing
that is merely slow (a low MPC_LAND_SPEED the vehicle did not report, a high start) is watched on
while it keeps descending, up to :data:`MAX_WATCH_FACTOR` times the first allowance, so the
watch always ends in bounded time; the report says which of the two ended it. It is never
switched to Hold: Hold makes PX4 stop descending and hold the height its estimate believes,
i.e. hover there (PX4 SITL, CI: the substation's final NAV_LAND sat on the ground with the
height estimate 1.5-2 m up and no "Landing detected" for 50 s, then the generic stall rule held
it).
"""

from __future__ import annotations

import enum
import logging
import statistics
from collections import deque
from dataclasses import dataclass, field

log = logging.getLogger(__name__)

PX4_LAND_SPEED_M_S = 0.7
"""PX4's MPC_LAND_SPEED default: the landing descent below MPC_LAND_ALT2."""
PX4_LAND_CRAWL_M_S = 0.3
"""PX4's MPC_LAND_CRWL default: the descent below MPC_LAND_ALT3 with a distance sensor."""
PX4_CRAWL_BELOW_M = 1.0
"""PX4's MPC_LAND_ALT3 default."""
DETECT_AND_DISARM_S = 5.0
"""PX4's land detector (three stages, at most 3 s) plus COM_DISARM_LAND (2 s)."""
OVERDUE_FACTOR = 2.0
"""A landing is overdue after this many times its expected duration (:func:`landing_time_s`)."""
STALL_WINDOW_S = 10.0
"""The span [s] over which an overdue landing must show progress in height to be waited for."""
STALL_PROGRESS_M = 0.3
"""The least descent [m] over :data:`STALL_WINDOW_S` that counts as still landing (0.03 m/s; PX4's
crawl is 0.3 m/s, its estimate's noise on the ground a few centimetres)."""
STALL_MEDIAN_S = 2.0
"""Each end of the window is the median height of this many seconds of samples."""
MAX_WATCH_FACTOR = 4.0
"""A landing that keeps descending is watched at most this many times its first allowance."""
LANDING_PARAMS = ("MPC_LAND_SPEED", "MPC_LAND_CRWL")
"""The vehicle parameters the expected duration uses (PX4's defaults when not reported)."""


def landing_time_s(height_m: float, land_speed_m_s: float = PX4_LAND_SPEED_M_S,
                   crawl_m_s: float = PX4_LAND_CRAWL_M_S) -> float:
    """How long a PX4 landing from ``height_m`` above the ground takes [s], to the disarm:
    the descent at ``land_speed_m_s`` down to MPC_LAND_ALT3, at ``crawl_m_s`` below it, then
    the land detector and COM_DISARM_LAND (:data:`DETECT_AND_DISARM_S`)."""
    h = max(0.0, float(height_m))
    crawl_h = min(h, PX4_CRAWL_BELOW_M)
    return (h - crawl_h) / land_speed_m_s + crawl_h / crawl_m_s + DETECT_AND_DISARM_S


class LandingStep(enum.Enum):
    """What the watcher should do now."""

    WAIT = "wait"
    RESEND = "re-command the landing"
    GIVE_UP = "report the landing as not detected"


@dataclass
class LandingWatch:
    """One landing, begun at ``began_s`` (flight clock) ``height_m`` above home.

    :meth:`step` says WAIT until the landing is overdue (:data:`OVERDUE_FACTOR` x
    :func:`landing_time_s`), RESEND once then (the caller re-commands it and calls
    :meth:`resent`, which starts a new allowance from the height then), and GIVE_UP when the
    re-commanded landing is overdue too and its descent has stalled (:meth:`stalled`, from the
    heights given to :meth:`observe`), or at the latest at :meth:`bound_s`. :attr:`ended` says
    which: "stalled" or "bound".
    """

    began_s: float
    height_m: float
    land_speed_m_s: float = PX4_LAND_SPEED_M_S
    crawl_m_s: float = PX4_LAND_CRAWL_M_S
    resent_s: float | None = None
    resent_height_m: float | None = None
    ended: str = ""
    _heights: deque[tuple[float, float]] = field(default_factory=deque, repr=False)

    def __post_init__(self) -> None:
        if not self.land_speed_m_s > 0:
            self.land_speed_m_s = PX4_LAND_SPEED_M_S
        if not self.crawl_m_s > 0:
            self.crawl_m_s = PX4_LAND_CRAWL_M_S

    def allowance_s(self, height_m: float) -> float:
        """How long [s] a landing from ``height_m`` may take before it is overdue."""
        return OVERDUE_FACTOR * landing_time_s(height_m, self.land_speed_m_s, self.crawl_m_s)

    def due_s(self) -> float:
        """Flight-clock time [s] at which the current attempt is overdue."""
        if self.resent_s is None:
            return self.began_s + self.allowance_s(self.height_m)
        return self.resent_s + self.allowance_s(self.resent_height_m or 0.0)

    def bound_s(self) -> float:
        """Flight-clock time [s] after which the watch gives up even on a landing still
        descending: :data:`MAX_WATCH_FACTOR` first allowances, and never before :meth:`due_s`."""
        return max(self.began_s + MAX_WATCH_FACTOR * self.allowance_s(self.height_m),
                   self.due_s())

    def observe(self, t_s: float, height_m: float | None) -> None:
        """The vehicle's height estimate [m above home] at flight-clock ``t_s`` (None: not
        known now); kept for :data:`STALL_WINDOW_S` and a little more."""
        if height_m is None:
            return
        self._heights.append((float(t_s), float(height_m)))
        keep_from = t_s - STALL_WINDOW_S - STALL_MEDIAN_S
        while self._heights and self._heights[0][0] < keep_from:
            self._heights.popleft()

    def descent_m(self, t_s: float) -> float | None:
        """How much lower [m] the vehicle is at ``t_s`` than :data:`STALL_WINDOW_S` before
        (median heights of :data:`STALL_MEDIAN_S` at each end); None without samples covering
        the window."""
        h = self._heights
        start = t_s - STALL_WINDOW_S
        if not h or h[0][0] > start - 0.5 * STALL_MEDIAN_S or h[-1][0] < t_s - STALL_MEDIAN_S:
            return None
        then = [z for tt, z in h if start - STALL_MEDIAN_S <= tt <= start]
        now = [z for tt, z in h if tt >= t_s - STALL_MEDIAN_S]
        if not then or not now:
            return None
        return statistics.median(then) - statistics.median(now)

    def stalled(self, t_s: float) -> bool:
        """Whether the descent has stalled at ``t_s``: less than :data:`STALL_PROGRESS_M` lower
        than :data:`STALL_WINDOW_S` before, or no heights to show it came down."""
        d = self.descent_m(t_s)
        return d is None or d < STALL_PROGRESS_M

    def step(self, t_s: float) -> LandingStep:
        """WAIT, RESEND (once) or GIVE_UP at flight-clock time ``t_s``."""
        if t_s <= self.due_s():
            return LandingStep.WAIT
        if self.resent_s is None:
            return LandingStep.RESEND
        if self.stalled(t_s):
            self.ended = "stalled"
            return LandingStep.GIVE_UP
        if t_s > self.bound_s():
            self.ended = "bound"
            return LandingStep.GIVE_UP
        return LandingStep.WAIT

    def resent(self, t_s: float, height_m: float | None) -> None:
        """The landing was re-commanded at ``t_s``, ``height_m`` above home (None: unknown,
        the first height is used)."""
        self.resent_s = t_s
        self.resent_height_m = max(0.0, self.height_m if height_m is None else height_m)
        log.warning("landing not detected %.0f s after it began %.1f m above home: "
                    "re-commanded (NAV_LAND), allowing %.0f s more", t_s - self.began_s,
                    self.height_m, self.allowance_s(self.resent_height_m))

    def reason(self, t_s: float, height_m: float | None, landed_state: int | None,
               mode: str | None) -> str:
        """The one-line report of a landing given up on at ``t_s``."""
        now = "height unknown" if height_m is None else f"now {height_m:.1f} m above home"
        if landed_state == 1:
            what = "PX4 reports it on the ground but it did not disarm"
        else:
            what = f"PX4 has not detected a landing (landed_state {landed_state})"
        again = ("" if self.resent_s is None else
                 f", NAV_LAND re-sent at +{self.resent_s - self.began_s:.0f} s")
        d = self.descent_m(t_s)
        came = ("no height to show progress" if d is None else
                f"{d:.2f} m lower than {STALL_WINDOW_S:g} s before")
        if self.ended == "bound":
            case = (f"still descending ({came}) but past the watch's bound of "
                    f"{self.bound_s() - self.began_s:.0f} s")
        else:
            case = f"the descent stalled ({came})"
        return (f"landing not detected: it began {self.height_m:.1f} m above home "
                f"{t_s - self.began_s:.0f} s ago (PX4 needs about "
                f"{landing_time_s(self.height_m, self.land_speed_m_s, self.crawl_m_s):.0f} s)"
                f"{again}; {case}; {now} (estimate), armed in {mode}: {what}. Left landing, not "
                "held (Hold would hover at the estimated height); check the vehicle and "
                "disarm it from the ground station")


__all__ = ["LANDING_PARAMS", "MAX_WATCH_FACTOR", "STALL_PROGRESS_M", "STALL_WINDOW_S",
           "LandingStep", "LandingWatch", "landing_time_s"]
