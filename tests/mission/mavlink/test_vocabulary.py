"""The shared MAVLink/PX4 vocabulary: pymavlink's numbers under our names, PX4 mode encoding."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as m2

from mission.mavlink.vocabulary import (
    MAVLINK_MSG_ID,
    FlightMode,
    MavCmd,
    MavComponent,
    MavFrame,
    MavLandedState,
    MavMissionResult,
    MavParamType,
    MavResult,
    MavState,
    MissionState,
    ModeError,
    PositionTargetTypemask,
    decode_custom_mode,
    encode_custom_mode,
    mav_mission_result_name,
    mav_result_name,
    px4_mode_name,
)


@pytest.mark.parametrize("enum_cls,prefix", [
    (MavCmd, "MAV_CMD_"), (MavFrame, "MAV_FRAME_"), (MavResult, "MAV_RESULT_"),
    (MavMissionResult, "MAV_MISSION_"), (MavComponent, "MAV_COMP_ID_"),
    (MavLandedState, "MAV_LANDED_STATE_"), (MavState, "MAV_STATE_"),
    (MissionState, "MISSION_STATE_"), (PositionTargetTypemask, "POSITION_TARGET_TYPEMASK_"),
    (MavParamType, "MAV_PARAM_TYPE_")])
def test_every_member_is_pymavlinks_number(enum_cls, prefix) -> None:
    assert len(enum_cls) > 3
    for member in enum_cls:
        if enum_cls is MavResult and member.name in NEWER_THAN_PYMAVLINK:
            assert not hasattr(m2, prefix + member.name) or \
                getattr(m2, prefix + member.name) == member
            continue
        assert int(member) == getattr(m2, prefix + member.name)


NEWER_THAN_PYMAVLINK = {"CANCELLED": 6, "COMMAND_UNSUPPORTED_MAV_FRAME": 9}  # mavlink.io MAV_RESULT


def test_mav_result_has_what_pymavlink_lacks() -> None:
    for name, value in NEWER_THAN_PYMAVLINK.items():
        assert MavResult[name] == value
    assert mav_result_name(9) == "COMMAND_UNSUPPORTED_MAV_FRAME"


def test_numbers_the_client_and_simlink_use() -> None:
    assert (MavCmd.DO_SET_MODE, MavCmd.NAV_LAND, MavCmd.COMPONENT_ARM_DISARM) == (176, 21, 400)
    assert (MavCmd.MISSION_START, MavCmd.SET_MESSAGE_INTERVAL) == (300, 511)
    assert MavFrame.LOCAL_NED == 1 and MavComponent.AUTOPILOT1 == 1
    assert MAVLINK_MSG_ID["HOME_POSITION"] == 242 and MAVLINK_MSG_ID["ATTITUDE"] == 30
    assert mav_result_name(2) == "DENIED" and mav_result_name(99) == "MAV_RESULT 99"
    assert mav_mission_result_name(4) == "MAV_MISSION_NO_SPACE"
    assert mav_mission_result_name(99) == "MAV_MISSION_RESULT 99"


def test_do_set_mode_params_as_mavsdk_sends_them() -> None:
    assert FlightMode.OFFBOARD.do_set_mode_params() == (1, 6, 0)
    assert FlightMode.HOLD.do_set_mode_params() == (1, 4, 3)
    assert FlightMode.MISSION.do_set_mode_params(armed=True) == (129, 4, 4)


@given(st.integers(0, 255), st.integers(0, 255))
def test_custom_mode_encoding_round_trip(main: int, sub: int) -> None:
    assert decode_custom_mode(encode_custom_mode(main, sub)) == (main, sub)


def test_mode_names_cover_modes_simlink_does_not_fly() -> None:
    assert px4_mode_name(FlightMode.HOLD.custom_mode) == "HOLD"
    assert px4_mode_name(encode_custom_mode(4, 8)) == "FOLLOW"
    assert px4_mode_name(encode_custom_mode(3, 1)) == "ORBIT"
    assert px4_mode_name(encode_custom_mode(1, 5)) == "MANUAL"  # sub falls back to main
    assert px4_mode_name(encode_custom_mode(4, 7)) == "MODE(4,7)"
    with pytest.raises(ModeError, match="main=4 sub=8"):
        FlightMode.from_main_sub(4, 8)  # named, but not a mode simlink implements


def test_the_table_holds_the_installed_pymavlinks_numbers():
    """commonenums (what the vocabulary is built from) against pymavlink itself: the same names
    and values; a newer pymavlink may add members, never change one. Generated from this very
    version, the file is what the generator writes (else: python -m mission.mavlink.enumgen)."""
    from mission.mavlink import commonenums, enumgen

    version, enums, ids = enumgen.from_pymavlink()
    for enum_name, members in commonenums.ENUMS.items():
        assert members.items() <= enums[enum_name].items(), enum_name
    assert commonenums.MESSAGE_IDS.items() <= ids.items()
    assert {n for n, _ in enumgen.PREFIXES} == set(commonenums.ENUMS)
    if version == commonenums.PYMAVLINK:
        assert enumgen.TABLE.read_text() == enumgen.module_text()


def test_planning_does_not_import_pymavlink(tmp_path):
    """The plan command's whole run, .plan and .params written, without pymavlink's dialect
    (~30 ms at every start); the numbers it writes are the table's."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    out_dir = str(tmp_path / "o")
    probe = ("import sys; from mission.cli.main import main; "
             f"rc = main(['plan', 'missions/small.json', '--no-figures', '--out', {out_dir!r}]); "
             "print(rc, sorted(m for m in sys.modules if m.startswith('pymavlink')))")
    out = subprocess.run([sys.executable, "-c", probe], cwd=root, check=True, capture_output=True,
                         text=True, timeout=300).stdout.strip().splitlines()[-1]
    assert out == "0 []"
    items = json.loads((tmp_path / "o" / "mission.plan").read_text())["mission"]["items"]
    assert {it["command"] for it in items} >= {m2.MAV_CMD_NAV_TAKEOFF, m2.MAV_CMD_NAV_WAYPOINT}
