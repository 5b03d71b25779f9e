"""The MAVLink and PX4 vocabulary both packages speak: enums from pymavlink, PX4 flight modes.

MAVLink numbers are never typed by hand: :class:`MavCmd`, :class:`MavFrame`, :class:`MavResult`,
:class:`MavMissionResult`, :class:`MavMissionType`, :class:`MavComponent`, :class:`MavType`,
:class:`MavAutopilot`, :class:`MavModeFlag`, :class:`MavLandedState`, :class:`MavSeverity`,
:class:`MavState`, :class:`MissionState`, :class:`MavParamType` and
:class:`PositionTargetTypemask` are
``IntEnum`` s built at import from pymavlink's generated ``common`` dialect (the message
definitions of mavlink.io/en/messages/common.html), with the enum's prefix dropped from each name
(``MavCmd.NAV_WAYPOINT`` is ``MAV_CMD_NAV_WAYPOINT`` = 16, ``MavComponent.AUTOPILOT1`` is
``MAV_COMP_ID_AUTOPILOT1`` = 1). Being ``IntEnum`` s they go on the wire as they are and compare
equal to the integers pymavlink decodes. The numbers are read from
:mod:`mission.mavlink.commonenums`, a table :mod:`mission.mavlink.enumgen` writes from pymavlink
(and the tests check against the installed one), so that planning does not import pymavlink's
dialect.

PX4 packs its mode into HEARTBEAT.custom_mode as the union ``{uint16 reserved; uint8 main_mode;
uint8 sub_mode}``, i.e. ``custom_mode = (main << 16) | (sub << 24)`` (PX4
``src/modules/commander/px4_custom_mode.h``; MAVSDK ``core/px4_custom_mode.hpp``). DO_SET_MODE
(176) carries ``param1 = base_mode`` and, with CUSTOM_MODE_ENABLED set, ``param2 = main`` and
``param3 = sub`` (:meth:`FlightMode.do_set_mode_params`). :class:`FlightMode` is the set of
modes simlink implements (the ones a mission flight uses and more); :func:`px4_mode_name` names
any heartbeat's mode, including the few PX4 modes simlink does not fly.
"""

from __future__ import annotations

import enum

from mission.core.errors import MissionError
from mission.mavlink.commonenums import ENUMS, MESSAGE_IDS


def _from_pymavlink(enum_name: str, newer: dict[str, int] | None = None) -> type[enum.IntEnum]:
    """An IntEnum of pymavlink's ``enums[enum_name]`` (``*_ENUM_END`` left out, names without
    the prefix ``mission.mavlink.enumgen.PREFIXES`` gives); ``newer`` adds the members a later
    common.xml has and the installed pymavlink lacks (each only if pymavlink has neither its
    name nor its value)."""
    members = dict(ENUMS[enum_name])
    for name, value in (newer or {}).items():
        if name not in members and value not in members.values():
            members[name] = value
    cls = enum.IntEnum(enum_name.title().replace("_", ""), members)  # type: ignore[misc]
    cls.__module__ = __name__
    cls.__doc__ = f"MAVLink ``{enum_name}`` (pymavlink's generated enum, its prefix dropped)."
    return cls


MavCmd = _from_pymavlink("MAV_CMD")
MavFrame = _from_pymavlink("MAV_FRAME")
MavResult = _from_pymavlink("MAV_RESULT", newer={
    # common.xml (mavlink.io MAV_RESULT) has them, pymavlink 2.4.50's generated dialect not yet;
    # PX4 answers COMMAND_UNSUPPORTED_MAV_FRAME to a COMMAND_INT in a frame it does not take.
    "CANCELLED": 6, "COMMAND_UNSUPPORTED_MAV_FRAME": 9})
MavMissionResult = _from_pymavlink("MAV_MISSION_RESULT")
MavMissionType = _from_pymavlink("MAV_MISSION_TYPE")
MavComponent = _from_pymavlink("MAV_COMPONENT")
MavType = _from_pymavlink("MAV_TYPE")
MavAutopilot = _from_pymavlink("MAV_AUTOPILOT")
MavModeFlag = _from_pymavlink("MAV_MODE_FLAG")
MavLandedState = _from_pymavlink("MAV_LANDED_STATE")
MavSeverity = _from_pymavlink("MAV_SEVERITY")
MavParamType = _from_pymavlink("MAV_PARAM_TYPE")
MavState = _from_pymavlink("MAV_STATE")
MissionState = _from_pymavlink("MISSION_STATE")
PositionTargetTypemask = _from_pymavlink("POSITION_TARGET_TYPEMASK")

MAVLINK_MSG_ID = dict(MESSAGE_IDS)
"""Message id by message name (``MAVLINK_MSG_ID["HOME_POSITION"] == 242``), from pymavlink."""


def mav_result_name(code: int) -> str:
    """``MAV_RESULT`` name without prefix (``"DENIED"``), or ``"MAV_RESULT <code>"``."""
    try:
        return MavResult(int(code)).name
    except ValueError:
        return f"MAV_RESULT {code}"


def mav_mission_result_name(code: int) -> str:
    """``MAV_MISSION_RESULT`` full name (``"MAV_MISSION_NO_SPACE"``), or
    ``"MAV_MISSION_RESULT <code>"``."""
    try:
        return "MAV_MISSION_" + MavMissionResult(int(code)).name
    except ValueError:
        return f"MAV_MISSION_RESULT {code}"


# ---------------------------------------------------------------------- PX4 flight modes
# PX4 main modes (px4_custom_mode.h PX4_CUSTOM_MAIN_MODE_*).
MAIN_MANUAL = 1
MAIN_ALTCTL = 2
MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_ACRO = 5
MAIN_OFFBOARD = 6
MAIN_STABILIZED = 7

# PX4 AUTO sub modes (PX4_CUSTOM_SUB_MODE_AUTO_*).
SUB_AUTO_READY = 1
SUB_AUTO_TAKEOFF = 2
SUB_AUTO_LOITER = 3
SUB_AUTO_MISSION = 4
SUB_AUTO_RTL = 5
SUB_AUTO_LAND = 6
SUB_AUTO_FOLLOW_TARGET = 8
SUB_AUTO_PRECLAND = 9
SUB_POSCTL_ORBIT = 1  # a POSCTL sub mode


class ModeError(MissionError, ValueError):
    """A mode number, name or DO_SET_MODE request that PX4 would not recognise (names the
    values)."""


class FlightMode(enum.Enum):
    """The PX4 flight modes simlink implements; the value is ``(main_mode, sub_mode)``.

    ``HOLD`` is PX4's AUTO.LOITER. MAVSDK names: MANUAL, ALTCTL, POSCTL, READY, TAKEOFF, HOLD,
    MISSION, RETURN_TO_LAUNCH, LAND, OFFBOARD, STABILIZED, ACRO.
    """

    MANUAL = (MAIN_MANUAL, 0)
    ALTCTL = (MAIN_ALTCTL, 0)
    POSCTL = (MAIN_POSCTL, 0)
    READY = (MAIN_AUTO, SUB_AUTO_READY)
    TAKEOFF = (MAIN_AUTO, SUB_AUTO_TAKEOFF)
    HOLD = (MAIN_AUTO, SUB_AUTO_LOITER)
    MISSION = (MAIN_AUTO, SUB_AUTO_MISSION)
    RTL = (MAIN_AUTO, SUB_AUTO_RTL)
    LAND = (MAIN_AUTO, SUB_AUTO_LAND)
    ACRO = (MAIN_ACRO, 0)
    OFFBOARD = (MAIN_OFFBOARD, 0)
    STABILIZED = (MAIN_STABILIZED, 0)

    @property
    def main_mode(self) -> int:
        return self.value[0]

    @property
    def sub_mode(self) -> int:
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode: ``(main << 16) | (sub << 24)``."""
        return encode_custom_mode(self.main_mode, self.sub_mode)

    @property
    def is_auto(self) -> bool:
        return self.main_mode == MAIN_AUTO

    @property
    def needs_manual_control(self) -> bool:
        """True for the stick-input modes (MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED)."""
        return self.main_mode in (MAIN_MANUAL, MAIN_ALTCTL, MAIN_POSCTL, MAIN_ACRO, MAIN_STABILIZED)

    @property
    def label(self) -> str:
        """The name QGroundControl shows ("Hold", "Mission", "Offboard", ...)."""
        return _LABELS[self]

    def do_set_mode_params(self, armed: bool = False) -> tuple[int, int, int]:
        """MAV_CMD_DO_SET_MODE ``(param1, param2, param3)`` = ``(base_mode, main, sub)`` with
        CUSTOM_MODE_ENABLED (and SAFETY_ARMED if ``armed``), as MAVSDK sends them to PX4."""
        base = MavModeFlag.CUSTOM_MODE_ENABLED | (MavModeFlag.SAFETY_ARMED if armed else 0)
        return int(base), self.main_mode, self.sub_mode

    @classmethod
    def from_main_sub(cls, main_mode: int, sub_mode: int) -> FlightMode:
        """The mode for a PX4 ``(main, sub)`` pair. AUTO with sub 0 means MISSION (as PX4).

        Raises
        ------
        ModeError
            If the pair is not a mode simlink implements.
        """
        if main_mode == MAIN_AUTO and sub_mode == 0:
            return cls.MISSION
        if main_mode != MAIN_AUTO:
            sub_mode = 0 if main_mode != MAIN_POSCTL else sub_mode
        try:
            return cls((main_mode, sub_mode))
        except ValueError:
            raise ModeError(f"PX4 mode main={main_mode} sub={sub_mode}: unsupported "
                            f"(known: {', '.join(m.name for m in cls)})") from None

    @classmethod
    def from_custom_mode(cls, custom_mode: int) -> FlightMode:
        """Decode HEARTBEAT.custom_mode (the inverse of :attr:`custom_mode`)."""
        custom_mode = int(custom_mode)
        if not 0 <= custom_mode <= 0xFFFFFFFF:
            raise ModeError(f"custom_mode = {custom_mode}: must be a uint32")
        return cls.from_main_sub(*decode_custom_mode(custom_mode))

    @classmethod
    def from_name(cls, name: str) -> FlightMode:
        """Look a mode up by enum name or by label, case-insensitively ("hold", "LOITER", "RTL")."""
        key = name.strip().upper().replace(" ", "_")
        aliases = {"LOITER": "HOLD", "AUTO.LOITER": "HOLD", "RETURN_TO_LAUNCH": "RTL",
                   "RETURN": "RTL", "POSITION": "POSCTL", "ALTITUDE": "ALTCTL",
                   "AUTO.MISSION": "MISSION", "AUTO.RTL": "RTL", "AUTO.LAND": "LAND",
                   "AUTO.TAKEOFF": "TAKEOFF", "AUTO.READY": "READY"}
        key = aliases.get(key, key)
        try:
            return cls[key]
        except KeyError:
            raise ModeError(f"flight mode {name!r}: unknown (known: "
                            f"{', '.join(m.name for m in cls)})") from None


_LABELS = {
    FlightMode.MANUAL: "Manual", FlightMode.ALTCTL: "Altitude", FlightMode.POSCTL: "Position",
    FlightMode.READY: "Ready", FlightMode.TAKEOFF: "Takeoff", FlightMode.HOLD: "Hold",
    FlightMode.MISSION: "Mission", FlightMode.RTL: "Return", FlightMode.LAND: "Land",
    FlightMode.ACRO: "Acro", FlightMode.OFFBOARD: "Offboard", FlightMode.STABILIZED: "Stabilized",
}

# PX4 modes a vehicle may report that simlink does not fly: named, never decoded to FlightMode.
_OTHER_PX4_MODES = {(MAIN_AUTO, SUB_AUTO_FOLLOW_TARGET): "FOLLOW",
                    (MAIN_AUTO, SUB_AUTO_PRECLAND): "PRECLAND",
                    (MAIN_POSCTL, SUB_POSCTL_ORBIT): "ORBIT"}
_MODE_NAMES = {**{m.value: m.name for m in FlightMode}, **_OTHER_PX4_MODES}


def encode_custom_mode(main_mode: int, sub_mode: int) -> int:
    """HEARTBEAT.custom_mode for PX4's ``(main, sub)``: ``(main << 16) | (sub << 24)``."""
    return (int(main_mode) << 16) | (int(sub_mode) << 24)


def decode_custom_mode(custom_mode: int) -> tuple[int, int]:
    """PX4's ``(main, sub)`` from HEARTBEAT.custom_mode (the inverse of
    :func:`encode_custom_mode`)."""
    return (int(custom_mode) >> 16) & 0xFF, (int(custom_mode) >> 24) & 0xFF


def px4_mode_name(custom_mode: int) -> str:
    """PX4's mode name for a heartbeat ``custom_mode``: the :class:`FlightMode` name (or FOLLOW,
    PRECLAND, ORBIT); a sub mode PX4 does not name falls back to its main mode's name
    (``(1, 5)`` is MANUAL); ``"MODE(main,sub)"`` if neither is known."""
    main, sub = decode_custom_mode(custom_mode)
    return _MODE_NAMES.get((main, sub), _MODE_NAMES.get((main, 0), f"MODE({main},{sub})"))


def base_mode(mode: FlightMode, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 fills it (``streams/HEARTBEAT.hpp``).

    CUSTOM_MODE_ENABLED always; SAFETY_ARMED when armed; AUTO | GUIDED | STABILIZE in AUTO modes
    and OFFBOARD; MANUAL_INPUT | STABILIZE in POSCTL / ALTCTL / STABILIZED; MANUAL_INPUT in MANUAL
    and ACRO.
    """
    f = MavModeFlag
    flags = int(f.CUSTOM_MODE_ENABLED)
    if armed:
        flags |= f.SAFETY_ARMED
    if mode.is_auto or mode is FlightMode.OFFBOARD:
        flags |= f.AUTO_ENABLED | f.GUIDED_ENABLED | f.STABILIZE_ENABLED
    elif mode in (FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.STABILIZED):
        flags |= f.MANUAL_INPUT_ENABLED | f.STABILIZE_ENABLED
    else:
        flags |= f.MANUAL_INPUT_ENABLED
    return int(flags)


__all__ = [
    "MAVLINK_MSG_ID", "FlightMode", "MavAutopilot", "MavCmd", "MavComponent", "MavFrame",
    "MavLandedState", "MavMissionResult", "MavMissionType", "MavModeFlag", "MavParamType",
    "MavResult", "MavSeverity", "MavState", "MavType", "MissionState", "ModeError",
    "PositionTargetTypemask", "base_mode", "decode_custom_mode", "encode_custom_mode",
    "mav_mission_result_name", "mav_result_name", "px4_mode_name",
]
