"""Who a message is for, and where replies go: the small contract every protocol server shares.

PX4's receiver accepts a targeted message when ``target_system`` is its own system id and
``target_component`` is its own component id or 0 (MAV_COMP_ID_ALL); the mission manager also
accepts 190 (MAV_COMP_ID_MISSIONPLANNER). Everything else is silently ignored.
"""

from __future__ import annotations

import math
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink2

from mission.mavlink.vocabulary import MavComponent

MAV_COMP_ID_ALL = int(MavComponent.ALL)
MAV_COMP_ID_MISSIONPLANNER = int(MavComponent.MISSIONPLANNER)


class Outbox(Protocol):
    """Where a protocol server puts its answers."""

    def reply(self, msg: mavlink2.MAVLink_message) -> None:
        """Send on the link the request came from."""

    def broadcast(self, msg: mavlink2.MAVLink_message) -> None:
        """Send on every link (state changes every client should see)."""


class ListOutbox:
    """An :class:`Outbox` that collects messages (tests, and the server's per-link staging)."""

    def __init__(self) -> None:
        self.replies: list[mavlink2.MAVLink_message] = []
        self.broadcasts: list[mavlink2.MAVLink_message] = []

    def reply(self, msg: mavlink2.MAVLink_message) -> None:
        self.replies.append(msg)

    def broadcast(self, msg: mavlink2.MAVLink_message) -> None:
        self.broadcasts.append(msg)

    @property
    def all(self) -> list[mavlink2.MAVLink_message]:
        return self.replies + self.broadcasts

    def of_type(self, name: str) -> list[mavlink2.MAVLink_message]:
        return [m for m in self.all if m.get_type() == name]

    def clear(self) -> None:
        self.replies.clear()
        self.broadcasts.clear()


def addressed_to(msg: mavlink2.MAVLink_message, sysid: int, compid: int,
                 *, extra_compids: tuple[int, ...] = ()) -> bool:
    """True if ``msg`` targets (sysid, compid or 0 or one of ``extra_compids``)."""
    ts = getattr(msg, "target_system", None)
    tc = getattr(msg, "target_component", None)
    if ts is None:
        return True
    if ts != sysid:
        return False
    return tc is None or tc in (compid, MAV_COMP_ID_ALL, *extra_compids)


def finite_or(value: float, default: float) -> float:
    """``value`` if it is a finite float, else ``default`` (NaN/inf in unused params)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    return v if math.isfinite(v) else default


def int_or(value: float, default: int) -> int:
    """``round(value)`` if finite and in int32 range, else ``default`` (never ``int(NaN)``)."""
    v = finite_or(value, math.nan)
    if math.isnan(v) or abs(v) > 2**31:
        return default
    return int(round(v))
