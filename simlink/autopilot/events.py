"""What the autopilot tells the outside world: the events queue's items, a command's outcome.

The autopilot appends events as things happen; the MAVLink face drains them once per loop and
turns them into STATUSTEXT, MISSION_ITEM_REACHED, MISSION_CURRENT, CAMERA_IMAGE_CAPTURED and log
lines. Their enums (``MavResult``, ``MavSeverity``, ...) are :mod:`mission.mavlink.vocabulary`'s.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.mavlink.vocabulary import MavResult, MavSeverity
from simlink.autopilot.px4_modes import FlightMode


@dataclass(frozen=True)
class CommandOutcome:
    """The answer to a command: a MAV_RESULT and a human-readable reason (empty if accepted)."""

    result: MavResult
    text: str = ""

    @property
    def accepted(self) -> bool:
        return self.result == MavResult.ACCEPTED

    @classmethod
    def ok(cls, text: str = "") -> CommandOutcome:
        return cls(MavResult.ACCEPTED, text)


@dataclass(frozen=True)
class StatusText:
    """Send a STATUSTEXT (text at most 50 characters fits one message)."""

    severity: MavSeverity
    text: str


@dataclass(frozen=True)
class ItemReached:
    """Send MISSION_ITEM_REACHED(seq)."""

    seq: int


@dataclass(frozen=True)
class CurrentChanged:
    """The current mission item changed: send MISSION_CURRENT(seq, total, mission_state)."""

    seq: int
    total: int
    state: int = 0    # MISSION_STATE (0: unknown)


@dataclass(frozen=True)
class Photo:
    """IMAGE_START_CAPTURE was executed: one photo, where and when.

    ``index`` counts photos from 0 in this run; ``alt_amsl_m`` is AMSL, ``rel_alt_m`` above home;
    ``seq`` is the mission item that took it (-1 outside a mission).
    """

    index: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    rel_alt_m: float
    t_s: float
    seq: int = -1


@dataclass(frozen=True)
class ModeChanged:
    """The flight mode changed (``reason`` says why: "command", "takeoff done", "failsafe", ...)."""

    old: FlightMode
    new: FlightMode
    reason: str = "command"


@dataclass(frozen=True)
class ArmedChanged:
    """The vehicle armed or disarmed (``reason``: "command", "auto-disarm after landing", ...)."""

    armed: bool
    reason: str = "command"


@dataclass(frozen=True)
class Failsafe:
    """A failsafe fired: ``reason`` (what went wrong) and ``action`` (what the autopilot does)."""

    reason: str
    action: str
    t_s: float = 0.0


Event = StatusText | ItemReached | CurrentChanged | Photo | ModeChanged | ArmedChanged | Failsafe
