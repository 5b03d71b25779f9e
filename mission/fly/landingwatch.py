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
where it is) and, still not down after the same time again, reported. It is never switched to
Hold: Hold makes PX4 stop descending and hold the height its estimate believes, i.e. hover
there (PX4 SITL, CI: the substation's final NAV_LAND sat on the ground with the height estimate
1.5-2 m up and no "Landing detected" for 50 s, then the generic stall rule held it).
"""

from __future__ import annotations

import enum
import logging
from dataclasses import dataclass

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
    re-commanded landing is overdue too.
    """

    began_s: float
    height_m: float
    land_speed_m_s: float = PX4_LAND_SPEED_M_S
    crawl_m_s: float = PX4_LAND_CRAWL_M_S
    resent_s: float | None = None
    resent_height_m: float | None = None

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

    def step(self, t_s: float) -> LandingStep:
        """WAIT, RESEND (once) or GIVE_UP at flight-clock time ``t_s``."""
        if t_s <= self.due_s():
            return LandingStep.WAIT
        return LandingStep.RESEND if self.resent_s is None else LandingStep.GIVE_UP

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
        return (f"landing not detected: it began {self.height_m:.1f} m above home "
                f"{t_s - self.began_s:.0f} s ago (PX4 needs about "
                f"{landing_time_s(self.height_m, self.land_speed_m_s, self.crawl_m_s):.0f} s)"
                f"{again}; {now} (estimate), armed in {mode}: {what}. Left landing, not "
                "held (Hold would hover at the estimated height); check the vehicle and "
                "disarm it from the ground station")


__all__ = ["LANDING_PARAMS", "LandingStep", "LandingWatch", "landing_time_s"]
