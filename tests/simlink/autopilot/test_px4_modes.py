"""PX4 custom_mode encoding, base_mode flags and DO_SET_MODE decoding."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from simlink.autopilot.px4_modes import (
    MAV_MODE_FLAG_AUTO_ENABLED,
    MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
    MAV_MODE_FLAG_GUIDED_ENABLED,
    MAV_MODE_FLAG_MANUAL_INPUT_ENABLED,
    MAV_MODE_FLAG_SAFETY_ARMED,
    MAV_MODE_FLAG_STABILIZE_ENABLED,
    FlightMode,
    ModeError,
    base_mode,
    decode_do_set_mode,
)

# The table of the reference (PX4 px4_custom_mode.h): mode -> custom_mode.
PX4_TABLE = {
    FlightMode.MANUAL: 65536, FlightMode.ALTCTL: 131072, FlightMode.POSCTL: 196608,
    FlightMode.READY: 17039360, FlightMode.TAKEOFF: 33816576, FlightMode.HOLD: 50593792,
    FlightMode.MISSION: 67371008, FlightMode.RTL: 84148224, FlightMode.LAND: 100925440,
    FlightMode.ACRO: 327680, FlightMode.OFFBOARD: 393216, FlightMode.STABILIZED: 458752,
}


@pytest.mark.parametrize("mode,custom", sorted(PX4_TABLE.items(), key=lambda kv: kv[1]))
def test_custom_mode_matches_px4(mode: FlightMode, custom: int) -> None:
    assert mode.custom_mode == custom
    assert FlightMode.from_custom_mode(custom) is mode


@given(st.sampled_from(list(FlightMode)))
def test_custom_mode_round_trip(mode: FlightMode) -> None:
    assert FlightMode.from_custom_mode(mode.custom_mode) is mode
    assert FlightMode.from_main_sub(mode.main_mode, mode.sub_mode) is mode


def test_auto_with_sub_zero_is_mission_and_unknown_raises() -> None:
    assert FlightMode.from_main_sub(4, 0) is FlightMode.MISSION
    with pytest.raises(ModeError, match="main=4 sub=8"):
        FlightMode.from_main_sub(4, 8)
    with pytest.raises(ModeError, match="main=42"):
        FlightMode.from_custom_mode(42 << 16)
    with pytest.raises(ModeError, match="uint32"):
        FlightMode.from_custom_mode(-1)


def test_from_name_accepts_aliases() -> None:
    assert FlightMode.from_name("loiter") is FlightMode.HOLD
    assert FlightMode.from_name("Return") is FlightMode.RTL
    assert FlightMode.from_name("offboard") is FlightMode.OFFBOARD
    with pytest.raises(ModeError, match="'warp'"):
        FlightMode.from_name("warp")


def test_base_mode_flags_as_px4() -> None:
    assert base_mode(FlightMode.HOLD, armed=False) == (
        MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | MAV_MODE_FLAG_AUTO_ENABLED
        | MAV_MODE_FLAG_GUIDED_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED)
    assert base_mode(FlightMode.OFFBOARD, armed=True) & MAV_MODE_FLAG_SAFETY_ARMED
    assert not base_mode(FlightMode.MISSION, armed=False) & MAV_MODE_FLAG_SAFETY_ARMED
    assert base_mode(FlightMode.POSCTL, armed=False) & MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    for mode in FlightMode:
        assert base_mode(mode, armed=False) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


@pytest.mark.parametrize("params,mode", [
    ((129, 6, 0), FlightMode.OFFBOARD),        # MAVSDK offboard start, armed
    ((1, 4, 3), FlightMode.HOLD),              # MAVSDK hold, disarmed
    ((129, 4, 4), FlightMode.MISSION),         # MAVSDK start_mission
    ((129, 4, 5), FlightMode.RTL),             # MAVSDK return_to_launch
    ((1, 4, math.nan), FlightMode.MISSION),    # AUTO, sub NaN -> 0 -> MISSION
    ((1, 3, 0), FlightMode.POSCTL),
    ((MAV_MODE_FLAG_AUTO_ENABLED, math.nan, math.nan), FlightMode.MISSION),
    ((MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_GUIDED_ENABLED, 0, 0),
     FlightMode.POSCTL),
    ((MAV_MODE_FLAG_MANUAL_INPUT_ENABLED | MAV_MODE_FLAG_STABILIZE_ENABLED, 0, 0),
     FlightMode.STABILIZED),
    ((MAV_MODE_FLAG_MANUAL_INPUT_ENABLED, 0, 0), FlightMode.MANUAL),
])
def test_decode_do_set_mode(params: tuple[float, float, float], mode: FlightMode) -> None:
    assert decode_do_set_mode(*params) is mode


@pytest.mark.parametrize("params,match", [
    ((math.nan, 4, 3), "param1"),
    ((1, math.nan, 3), "param2"),
    ((1, 4, 9), "unsupported auto mode"),
    ((1, 4.5, 3), "integer"),
    ((1, 99, 0), "main=99"),
    ((0, 4, 3), "names no mode"),
    ((1, math.inf, 0), "finite"),
])
def test_decode_do_set_mode_rejects(params: tuple[float, float, float], match: str) -> None:
    with pytest.raises(ModeError, match=match):
        decode_do_set_mode(*params)


@given(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True),
       st.floats(allow_nan=True))
def test_decode_never_crashes_on_garbage(p1: float, p2: float, p3: float) -> None:
    try:
        mode = decode_do_set_mode(p1, p2, p3)
    except ModeError:
        return
    assert isinstance(mode, FlightMode)
