"""How PX4's commander reads a mode request: DO_SET_MODE (176) / SET_MODE to a :class:`FlightMode`.

The mode vocabulary itself (``custom_mode`` main/sub encoding, ``base_mode`` flags, the
:class:`FlightMode` enum) is :mod:`mission.mavlink.vocabulary`, shared with the flight client;
it is re-exported here for the autopilot. DO_SET_MODE carries ``param1 = base_mode`` and, when the
CUSTOM_MODE_ENABLED flag is set, ``param2 = main`` and ``param3 = sub`` (PX4 ``Commander.cpp``).
Which mode changes are allowed is the autopilot's business (:mod:`simlink.autopilot`).
"""

from __future__ import annotations

import math

from mission.mavlink.vocabulary import (  # noqa: F401 - re-exported for the autopilot
    MAIN_ACRO,
    MAIN_ALTCTL,
    MAIN_AUTO,
    MAIN_MANUAL,
    MAIN_OFFBOARD,
    MAIN_POSCTL,
    MAIN_STABILIZED,
    SUB_AUTO_LAND,
    SUB_AUTO_LOITER,
    SUB_AUTO_MISSION,
    SUB_AUTO_READY,
    SUB_AUTO_RTL,
    SUB_AUTO_TAKEOFF,
    FlightMode,
    MavModeFlag,
    ModeError,
    base_mode,
)

# MAV_MODE_FLAG bits under the names PX4's sources use (pymavlink's values).
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = int(MavModeFlag.CUSTOM_MODE_ENABLED)
MAV_MODE_FLAG_TEST_ENABLED = int(MavModeFlag.TEST_ENABLED)
MAV_MODE_FLAG_AUTO_ENABLED = int(MavModeFlag.AUTO_ENABLED)
MAV_MODE_FLAG_GUIDED_ENABLED = int(MavModeFlag.GUIDED_ENABLED)
MAV_MODE_FLAG_STABILIZE_ENABLED = int(MavModeFlag.STABILIZE_ENABLED)
MAV_MODE_FLAG_HIL_ENABLED = int(MavModeFlag.HIL_ENABLED)
MAV_MODE_FLAG_MANUAL_INPUT_ENABLED = int(MavModeFlag.MANUAL_INPUT_ENABLED)
MAV_MODE_FLAG_SAFETY_ARMED = int(MavModeFlag.SAFETY_ARMED)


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
