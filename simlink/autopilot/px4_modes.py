"""PX4 flight modes as MAVLink carries them: ``custom_mode`` main/sub encoding, ``base_mode`` flags.

PX4 packs its mode into HEARTBEAT.custom_mode as the union ``{uint16 reserved; uint8 main_mode;
uint8 sub_mode}``, i.e. ``custom_mode = (main << 16) | (sub << 24)`` (PX4
``src/modules/commander/px4_custom_mode.h``; MAVSDK ``core/px4_custom_mode.hpp``). DO_SET_MODE
(176) carries ``param1 = base_mode`` and, when the CUSTOM_MODE_ENABLED flag is set, ``param2 =
main`` and ``param3 = sub`` (PX4 ``Commander.cpp``). Only the encoding lives here; which mode
changes are allowed is the autopilot's business (:mod:`simlink.autopilot`).
"""

from __future__ import annotations

import enum
import math

from simlink.errors import SimlinkError

# MAV_MODE_FLAG bits (MAVLink common).
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_TEST_ENABLED = 2
MAV_MODE_FLAG_AUTO_ENABLED = 4
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_STABILIZE_ENABLED = 16
MAV_MODE_FLAG_HIL_ENABLED = 32
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = 64
MAV_MODE_FLAG_SAFETY_ARMED = 128

# PX4 main modes.
MAIN_MANUAL = 1
MAIN_ALTCTL = 2
MAIN_POSCTL = 3
MAIN_AUTO = 4
MAIN_ACRO = 5
MAIN_OFFBOARD = 6
MAIN_STABILIZED = 7

# PX4 AUTO sub modes.
SUB_AUTO_READY = 1
SUB_AUTO_TAKEOFF = 2
SUB_AUTO_LOITER = 3
SUB_AUTO_MISSION = 4
SUB_AUTO_RTL = 5
SUB_AUTO_LAND = 6


class ModeError(SimlinkError, ValueError):
    """A mode number or DO_SET_MODE request that PX4 would not recognise (names the values)."""


class FlightMode(enum.Enum):
    """The PX4 flight modes simlink knows; the value is ``(main_mode, sub_mode)``.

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
        return (self.main_mode << 16) | (self.sub_mode << 24)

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
        return cls.from_main_sub((custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF)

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


def base_mode(mode: FlightMode, armed: bool) -> int:
    """HEARTBEAT.base_mode as PX4 fills it (``streams/HEARTBEAT.hpp``).

    CUSTOM_MODE_ENABLED always; SAFETY_ARMED when armed; AUTO | GUIDED | STABILIZE in AUTO modes
    and OFFBOARD; MANUAL_INPUT | STABILIZE in POSCTL / ALTCTL / STABILIZED; MANUAL_INPUT in MANUAL
    and ACRO.
    """
    flags = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        flags |= MAV_MODE_FLAG_SAFETY_ARMED
    if mode.is_auto or mode is FlightMode.OFFBOARD:
        flags |= (MAV_MODE_FLAG_AUTO_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED
                  | MAV_MODE_FLAG_STABILIZE_ENABLED)
    elif mode in (FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.STABILIZED):
        flags |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED
    else:
        flags |= MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    return flags


def _as_int(name: str, value: float) -> int:
    """A float command parameter as an int; NaN and infinities are rejected with a ModeError."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ModeError(f"DO_SET_MODE {name} = {value!r}: must be a number") from None
    if not math.isfinite(number):
        raise ModeError(f"DO_SET_MODE {name} = {number}: must be finite")
    if number != int(number) or not 0 <= number <= 255:
        raise ModeError(f"DO_SET_MODE {name} = {number:g}: must be an integer 0..255")
    return int(number)


def decode_do_set_mode(param1: float, param2: float = math.nan, param3: float = math.nan
                       ) -> FlightMode:
    """The mode a DO_SET_MODE (176) command (or SET_MODE message) asks for, as PX4 reads it.

    Parameters
    ----------
    param1 : float
        base_mode. With CUSTOM_MODE_ENABLED (1) set, ``param2`` / ``param3`` are PX4's main and
        sub mode (sub NaN counts as 0). Without it PX4 maps the base flags: AUTO → MISSION,
        MANUAL_INPUT + GUIDED → POSCTL, MANUAL_INPUT + STABILIZE → STABILIZED, MANUAL_INPUT →
        MANUAL.
    param2, param3 : float
        Main and sub mode (float command params; NaN where unused).

    Raises
    ------
    ModeError
        For NaN / non-integer mode numbers and modes PX4 (or simlink) does not have.
    """
    base = _as_int("param1 (base_mode)", param1)
    if base & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        main = _as_int("param2 (main mode)", param2)
        sub = 0 if isinstance(param3, float) and math.isnan(param3) else _as_int(
            "param3 (sub mode)", param3)
        if main == MAIN_AUTO and sub not in (0, *(m.sub_mode for m in FlightMode if m.is_auto)):
            raise ModeError(f"DO_SET_MODE param3 (sub mode) = {sub}: unsupported auto mode")
        return FlightMode.from_main_sub(main, sub)
    if base & MAV_MODE_FLAG_AUTO_ENABLED:
        return FlightMode.MISSION
    if base & MAV_MODE_FLAG_MANUAL_INPUT_ENABLED:
        if base & MAV_MODE_FLAG_GUIDED_ENABLED:
            return FlightMode.POSCTL
        if base & MAV_MODE_FLAG_STABILIZE_ENABLED:
            return FlightMode.STABILIZED
        return FlightMode.MANUAL
    raise ModeError(f"DO_SET_MODE param1 (base_mode) = {base}: names no mode "
                    "(set CUSTOM_MODE_ENABLED and give PX4 main/sub modes)")
