"""What the autopilot tells the outside world: MAVLink enum values and the events queue's items.

The autopilot appends events as things happen; the MAVLink face drains them once per loop and
turns them into STATUSTEXT, MISSION_ITEM_REACHED, MISSION_CURRENT, CAMERA_IMAGE_CAPTURED and log
lines. Enum values are MAVLink common's (``MAV_RESULT``, ``MAV_LANDED_STATE``, ``MAV_STATE``,
``MAV_SEVERITY``, ``MISSION_STATE``), spelled as on the wire.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from simlink.autopilot.px4_modes import FlightMode


class MavResult(enum.IntEnum):
    """MAV_RESULT, the COMMAND_ACK result."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6
    COMMAND_LONG_ONLY = 7
    COMMAND_INT_ONLY = 8
    COMMAND_UNSUPPORTED_MAV_FRAME = 9


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE (EXTENDED_SYS_STATE.landed_state)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class MavState(enum.IntEnum):
    """MAV_STATE (HEARTBEAT.system_status)."""

    UNINIT = 0
    BOOT = 1
    CALIBRATING = 2
    STANDBY = 3
    ACTIVE = 4
    CRITICAL = 5
    EMERGENCY = 6
    POWEROFF = 7
    FLIGHT_TERMINATION = 8


class Severity(enum.IntEnum):
    """MAV_SEVERITY (STATUSTEXT.severity)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class MissionState(enum.IntEnum):
    """MISSION_STATE (MISSION_CURRENT.mission_state)."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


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

    severity: Severity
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
