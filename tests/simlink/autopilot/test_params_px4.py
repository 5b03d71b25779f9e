"""PX4 parameter store: names, types, defaults, bounds, bytewise encoding."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from simlink.autopilot.params_px4 import (
    MAV_PARAM_TYPE_INT32,
    MAV_PARAM_TYPE_REAL32,
    PX4_PARAMS,
    ParamStore,
    UnknownParameterError,
    decode_bytewise,
    encode_bytewise,
    sitl_overrides,
)
from simlink.errors import ParameterError


def test_px4_defaults_and_types() -> None:
    p = ParamStore()
    # PX4 SITL's (v1.18-dev, SIH quadrotor X), as docs/conformance.md measures them
    expected = {"MIS_TAKEOFF_ALT": 2.5, "RTL_RETURN_ALT": 30.0, "RTL_DESCEND_ALT": 10.0,
                "NAV_ACC_RAD": 2.0, "NAV_MC_ALT_RAD": 0.8, "COM_OF_LOSS_T": 1.0,
                "MPC_YAWRAUTO_MAX": 60.0, "COM_SPOOLUP_TIME": 1.0, "MPC_TKO_RAMP_T": 3.0,
                "GF_ACTION": 2, "GF_MAX_HOR_DIST": 0.0, "COM_RC_IN_MODE": 1,
                "SYS_AUTOSTART": 10040,
                "COM_OBL_RC_ACT": 0, "COM_DISARM_LAND": 2.0, "COM_DISARM_PRFLT": 10.0,
                "MPC_XY_VEL_MAX": 12.0, "MPC_Z_VEL_MAX_UP": 3.0, "MPC_Z_VEL_MAX_DN": 1.5,
                "MPC_TKO_SPEED": 1.5, "MPC_LAND_SPEED": 0.7, "MAV_SYS_ID": 1, "MAV_COMP_ID": 1}
    for name, value in expected.items():
        assert p.get(name) == value, name
    assert "MAV_SIGN_CFG" not in p                  # PX4 SITL has no signing parameter
    assert p.param_type("MIS_TAKEOFF_ALT") == MAV_PARAM_TYPE_REAL32   # MAVSDK insists
    assert p.param_type("COM_OBL_RC_ACT") == MAV_PARAM_TYPE_INT32
    assert isinstance(p.get("MAV_SYS_ID"), int)


def test_sitl_speed_factor_scales_the_offboard_loss_timeout() -> None:
    """PX4 SITL's rcS: COM_OF_LOSS_T = PX4_SIM_SPEED_FACTOR x 1 s."""
    assert sitl_overrides(1.0) == {}
    assert ParamStore(sitl_overrides(5.0)).get("COM_OF_LOSS_T") == 5.0


def test_names_sorted_unique_and_indexed() -> None:
    p = ParamStore()
    names = p.names()
    assert names == sorted(names) and len(set(names)) == len(names) == len(PX4_PARAMS)
    assert all(len(n) <= 16 for n in names)          # MAVLink param_id limit
    assert p.index(names[3]) == 3
    for spec in PX4_PARAMS:
        assert spec.min_value <= spec.default <= spec.max_value, spec.name


def test_set_validates_and_bumps_version() -> None:
    p = ParamStore()
    v0 = p.version
    assert p.set("MIS_TAKEOFF_ALT", 10) == 10.0
    assert p.version == v0 + 1
    p.set("MIS_TAKEOFF_ALT", 10)
    assert p.version == v0 + 1                       # unchanged value: no bump
    with pytest.raises(ParameterError, match=r"MIS_TAKEOFF_ALT = 500: must be within \[0, 80\]"):
        p.set("MIS_TAKEOFF_ALT", 500)
    with pytest.raises(ValueError, match="integer"):
        p.set("COM_OBL_RC_ACT", 1.5)
    with pytest.raises(ValueError, match="finite"):
        p.set("NAV_ACC_RAD", math.nan)
    with pytest.raises(KeyError):
        p.set("NO_SUCH_PARAM", 1)
    with pytest.raises(UnknownParameterError, match="'NOPE': unknown"):
        p.get("NOPE")
    assert p.get("MIS_TAKEOFF_ALT") == 10.0
    assert p.reset("MIS_TAKEOFF_ALT") == 2.5


def test_overrides_at_construction() -> None:
    p = ParamStore({"RTL_RETURN_ALT": 15, "COM_OBL_RC_ACT": 4})
    assert p.get("RTL_RETURN_ALT") == 15.0 and p.get("COM_OBL_RC_ACT") == 4
    with pytest.raises(ParameterError, match="RTL_RETURN_ALT"):
        ParamStore({"RTL_RETURN_ALT": -1})


# int32 bit patterns of signalling NaNs do not survive a Python float (any MAVLink library)
@given(st.integers(min_value=-(2**22), max_value=0x7F800000))
def test_int32_bytewise_round_trip(value: int) -> None:
    wire = encode_bytewise(value, MAV_PARAM_TYPE_INT32)
    assert decode_bytewise(wire, MAV_PARAM_TYPE_INT32) == value


def test_store_serves_the_parameter_protocol() -> None:
    from simlink.mavlink.param_server import ParamServer

    server = ParamServer(ParamStore())
    msg = server.value_message("COM_OBL_RC_ACT")
    assert msg.param_type == MAV_PARAM_TYPE_INT32
    assert decode_bytewise(msg.param_value, MAV_PARAM_TYPE_INT32) == 0
    assert msg.param_count == len(PX4_PARAMS)
