"""SET_POSITION_TARGET_LOCAL_NED decoding (type masks, frames) and the proof-of-life monitor."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from simlink.autopilot.offboard import (
    MAV_FRAME_BODY_NED,
    MAV_FRAME_LOCAL_NED,
    OffboardSetpointError,
    ProofOfLife,
    setpoint_from_type_mask,
)

POS = (1.0, 2.0, -3.0)
VEL = (0.5, -0.5, 0.1)
ACC = (0.2, 0.0, -0.1)


@pytest.mark.parametrize("mask,kind,yaw,yaw_rate", [
    (2552, "pos", True, False),            # MAVSDK set_position_ned
    (2503, "vel", True, False),            # MAVSDK set_velocity_ned
    (3135, "acc", False, False),           # acceleration only
    (2496, "pos+vel", True, False),
    (2048, "pos+vel+acc", True, False),
    (1479, "vel", False, True),            # velocity + yaw rate
    (0, "pos+vel+acc", True, True),
])
def test_supported_masks(mask: int, kind: str, yaw: bool, yaw_rate: bool) -> None:
    sp = setpoint_from_type_mask(mask, MAV_FRAME_LOCAL_NED, POS, VEL, ACC, 0.3, 0.1)
    assert sp.kind == kind
    assert (sp.yaw_ned_rad is not None) == yaw
    assert (sp.yaw_rate_ned_rad_s is not None) == yaw_rate
    if sp.pos_ned_m is not None:
        np.testing.assert_allclose(sp.pos_ned_m, POS)


def test_partially_ignored_vector_keeps_nan() -> None:
    mask = 4 | 8 | 16 | 64 | 128 | 256 | 1024 | 2048   # x, y position and vz given
    sp = setpoint_from_type_mask(mask, MAV_FRAME_LOCAL_NED, POS, VEL, ACC)
    assert sp.kind == "pos+vel" and sp.acc_ned_m_s2 is None
    assert math.isnan(sp.pos_ned_m[2]) and math.isnan(sp.vel_ned_m_s[0])
    np.testing.assert_allclose(sp.pos_ned_m[:2], POS[:2])
    assert sp.vel_ned_m_s[2] == VEL[2]


def test_body_frame_rotates_velocity_by_yaw_and_ignores_position() -> None:
    sp = setpoint_from_type_mask(0b110000000000 | 0b111000000, MAV_FRAME_BODY_NED, POS,
                                 (1.0, 0.0, 0.2), ACC, vehicle_yaw_ned_rad=math.pi / 2)
    assert sp.pos_ned_m is None
    np.testing.assert_allclose(sp.vel_ned_m_s, [0.0, 1.0, 0.2], atol=1e-12)  # forward = east


def test_body_frame_acceleration_turned_by_attitude() -> None:
    half = math.pi / 4  # yaw 90 deg
    sp = setpoint_from_type_mask(3135, MAV_FRAME_BODY_NED, acc_m_s2=(1.0, 0.0, 0.0),
                                 vehicle_quat_wxyz=(math.cos(half), 0, 0, math.sin(half)))
    np.testing.assert_allclose(sp.acc_ned_m_s2, [0.0, 1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("mask,frame,match", [
    (2552, 7, "coordinate_frame = 7"),
    (4095 ^ 0b1000000000, MAV_FRAME_LOCAL_NED, "no position"),       # everything ignored
    (3135 ^ 512 ^ 512 | 512, MAV_FRAME_LOCAL_NED, "force"),
    (2552, MAV_FRAME_BODY_NED, "no position"),                       # body: position dropped
])
def test_rejected(mask: int, frame: int, match: str) -> None:
    with pytest.raises(OffboardSetpointError, match=match):
        setpoint_from_type_mask(mask, frame, POS, VEL, ACC)


def test_absurd_values_rejected() -> None:
    with pytest.raises(ValueError, match="velocity"):
        setpoint_from_type_mask(2503, 1, vel_m_s=(1e9, 0, 0))
    with pytest.raises(ValueError, match="position"):
        setpoint_from_type_mask(2552, 1, pos_m=(math.inf, 0, 0))
    with pytest.raises(ValueError, match="yaw_rate"):
        setpoint_from_type_mask(1479, 1, vel_m_s=(0, 0, 0), yaw_rate_rad_s=math.inf)


floats = st.floats(allow_nan=True, allow_infinity=True, width=32)


@given(st.integers(0, 0xFFFF), st.sampled_from([1, 8, 0, 7, 9]),
       st.tuples(floats, floats, floats), st.tuples(floats, floats, floats),
       st.tuples(floats, floats, floats), floats, floats)
def test_ignore_bits_are_honoured_and_garbage_never_crashes(mask, frame, pos, vel, acc, yaw,
                                                            rate) -> None:
    try:
        sp = setpoint_from_type_mask(mask, frame, pos, vel, acc, yaw, rate)
    except OffboardSetpointError:
        return
    for vec, bits in ((sp.pos_ned_m, (1, 2, 4)), (sp.vel_ned_m_s, (8, 16, 32))):
        if vec is not None and frame == MAV_FRAME_LOCAL_NED:
            for value, bit in zip(vec, bits, strict=True):
                if mask & bit:
                    assert math.isnan(value)
    if mask & 1024:
        assert sp.yaw_ned_rad is None
    elif sp.yaw_ned_rad is not None:
        assert -math.pi <= sp.yaw_ned_rad <= math.pi


def test_proof_of_life_needs_more_than_2_hz() -> None:
    pol = ProofOfLife()
    assert not pol.alive(0.0)
    sp = setpoint_from_type_mask(2552, 1, POS)
    pol.feed(sp, 1.0)
    assert pol.alive(1.0) and pol.alive(1.49)
    assert not pol.alive(1.5)
    assert pol.age_s(3.0) == pytest.approx(2.0)
