"""The uploader's guard: every mission item is checked before the first packet goes out.

A vehicle's mission protocol is no validator: PX4 ACKs a waypoint at latitude 95 deg, at
``x = 2**31 - 1`` and with a NaN altitude (measured on PX4 SITL), and a value that cannot be
packed (latitude 1e10 deg, altitude 1e40 m, frame 1000, 66,000 items) would otherwise fail
half-way through a transfer. :func:`check_plan` raises :class:`MissionItemError` naming the item
and the field, so the CLI prints one line and exits 2 before anything is sent:

- the count fits MISSION_COUNT (uint16: at most 65,535 items per mission type);
- ``frame`` is a MAV_FRAME and ``command`` a MAV_CMD of the MAVLink common set (uint8 /
  uint16); fence items carry a fence command (5000-5004) and sit in a global frame;
- ``current`` and ``autocontinue`` are 0 or 1 (PX4 keeps one bit: 2 would become 0);
- params 1-4 are float32 values or NaN (MAVLink's "unset"); never infinite, never beyond
  float32's range;
- in a global frame (0, 3, 5, 6, 10, 11) ``x`` / ``y`` are latitude / longitude * 1e7 in
  [-90, 90] / [-180, 180] deg and ``z`` is a finite altitude; elsewhere ``x`` / ``y`` fit int32
  and ``z`` is a float32 value or NaN.

``where`` maps ``(mission_type, seq)`` to the caller's name for the item (``mission.upload``
uses the ``.plan`` field path, e.g. ``mission.items[3]``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

from mission.core.errors import MissionError
from mission.fly.missioncompare import (
    FENCE_CIRCLE_COMMANDS,
    FENCE_POLYGON_COMMANDS,
    GLOBAL_FRAMES,
    TYPE_NAMES,
)
from mission.mavlink.missionitem import MissionItem, command_name
from mission.mavlink.vocabulary import MavCmd, MavFrame, MavMissionType

MAX_ITEMS = 65535  # MISSION_COUNT.count is a uint16
FLOAT32_MAX = 3.4028234663852886e38
INT32 = (-(2 ** 31), 2 ** 31 - 1)
FENCE_COMMANDS = frozenset({MavCmd.NAV_FENCE_RETURN_POINT, *FENCE_POLYGON_COMMANDS,
                            *FENCE_CIRCLE_COMMANDS})
LAT_E7, LON_E7 = 900_000_000, 1_800_000_000
_FRAMES = frozenset(int(f) for f in MavFrame)
_COMMANDS = frozenset(int(c) for c in MavCmd)

Where = Callable[[int, int], str]


class MissionItemError(MissionError, ValueError):
    """A mission item cannot or must not be uploaded; the message names the item and field."""


def _default_where(mission_type: int, seq: int) -> str:
    return f"{TYPE_NAMES.get(mission_type, f'mission_type {mission_type}')} item {seq}"


def check_plan(plans: Mapping[int, Sequence[MissionItem]], where: Where | None = None) -> None:
    """Check every item of ``{mission_type: items}``; MissionItemError on the first bad one."""
    for mtype, items in plans.items():
        check_items(items, mtype, where)


def check_items(items: Sequence[MissionItem], mission_type: int = MavMissionType.MISSION,
                where: Where | None = None) -> None:
    """Check ``items`` of ``mission_type`` (see the module docstring)."""
    name = where or _default_where
    what = TYPE_NAMES.get(mission_type)
    if what is None:
        raise MissionItemError(f"mission_type = {mission_type!r}: must be 0 (mission), "
                               "1 (fence) or 2 (rally)")
    if len(items) > MAX_ITEMS:
        raise MissionItemError(f"{what}: {len(items)} items: MISSION_COUNT holds at most "
                               f"{MAX_ITEMS}")
    for seq, it in enumerate(items):
        problem = _item_problem(it, mission_type)
        if problem:
            field, value, text = problem
            label = command_name(it.command) if isinstance(it.command, int) else ""
            raise MissionItemError(f"{name(mission_type, seq)}"
                                   f"{f' ({label})' if label else ''}: {field} = "
                                   f"{_show(value)}: {text}")


def _item_problem(it: MissionItem, mission_type: int) -> tuple[str, object, str] | None:
    for key, table, kind in (("frame", _FRAMES, "MAV_FRAME"), ("command", _COMMANDS, "MAV_CMD")):
        v = getattr(it, key)
        if isinstance(v, bool) or not isinstance(v, int):
            return key, v, "must be an integer"
        if v not in table:
            return key, v, f"not a {kind} of the MAVLink common set"
    for key in ("current", "autocontinue"):
        v = getattr(it, key)
        if isinstance(v, bool) or v not in (0, 1):
            return key, v, "must be 0 or 1"
    if mission_type == MavMissionType.FENCE:
        if it.command not in FENCE_COMMANDS:
            return "command", it.command, "a fence item needs a fence command (5000-5004)"
        if it.frame not in GLOBAL_FRAMES:
            return "frame", it.frame, "a fence item needs a global frame (0, 3, 5, 6)"
    for k in (1, 2, 3, 4):
        v = getattr(it, f"param{k}")
        bad = _float32_problem(v, nan_ok=True)
        if bad:
            return f"param{k}", v, bad
    if it.frame in GLOBAL_FRAMES:
        for key, lim, label in (("x", LAT_E7, "latitude"), ("y", LON_E7, "longitude")):
            v = getattr(it, key)
            if isinstance(v, bool) or not isinstance(v, int):
                return key, v, f"{label} * 1e7 must be an integer"
            if not -lim <= v <= lim:
                return (key, v, f"{label} {v * 1e-7:.7g} deg outside "
                        f"[-{lim // 10_000_000}, {lim // 10_000_000}]")
        bad = _float32_problem(it.z, nan_ok=False)
        if bad:
            return "z", it.z, f"altitude {bad}"
    else:
        for key in ("x", "y"):
            v = getattr(it, key)
            if isinstance(v, bool) or not isinstance(v, int) or not INT32[0] <= v <= INT32[1]:
                return key, v, "must be an int32"
        bad = _float32_problem(it.z, nan_ok=True)
        if bad:
            return "z", it.z, bad
    return None


def _float32_problem(v: object, *, nan_ok: bool) -> str:
    if isinstance(v, bool) or not isinstance(v, int | float):
        return "must be a number"
    f = float(v)
    if math.isnan(f):
        return "" if nan_ok else "must be finite (not NaN)"
    if math.isinf(f):
        return "must be finite"
    if abs(f) > FLOAT32_MAX:
        return f"beyond float32 range (|v| <= {FLOAT32_MAX:.4g})"
    return ""


def _show(v: object) -> str:
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


__all__ = ["MissionItemError", "check_items", "check_plan", "command_name", "MAX_ITEMS"]
