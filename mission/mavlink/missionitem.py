"""One MAVLink mission item, as MISSION_ITEM_INT carries it (shared by `.plan`, uploader, simlink).

Positional items carry ``x = lat_e7``, ``y = lon_e7`` (int degrees * 1e7) and ``z`` metres in
``frame``;
``mission_type`` 0 = mission, 1 = fence, 2 = rally (MAV_MISSION_TYPE).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mission.mavlink.vocabulary import MavCmd

_COMMANDS = frozenset(int(c) for c in MavCmd)


@dataclass(frozen=True)
class MissionItem:
    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    current: int = 0
    autocontinue: int = 1
    mission_type: int = 0

    def same_as(self, other: MissionItem, tol: float = 1e-4) -> bool:
        """Item-by-item comparison after a round trip (float32 on the wire; NaN == NaN)."""
        ints = ("seq", "frame", "command", "x", "y", "autocontinue", "mission_type")
        if any(getattr(self, k) != getattr(other, k) for k in ints):
            return False
        for k in ("param1", "param2", "param3", "param4", "z"):
            a, b = getattr(self, k), getattr(other, k)
            if math.isnan(a) and math.isnan(b):
                continue
            if not math.isclose(a, b, rel_tol=1e-6, abs_tol=tol):
                return False
        return True


def command_name(command: int) -> str:
    """``NAV_WAYPOINT`` for 16 (MAV_CMD name without its prefix), else ``command N``."""
    if isinstance(command, int) and int(command) in _COMMANDS:
        return MavCmd(int(command)).name
    return f"command {command}"
