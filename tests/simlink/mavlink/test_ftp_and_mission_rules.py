"""MAVLink FTP answers and PX4's mission upload rules / download frames (fast, no network);
each expectation is PX4 SITL v1.18-dev's measured answer (docs/simlink-mavlink.md)."""

from __future__ import annotations

import math
import struct

import pytest

from mission.mavlink.missionitem import MissionItem
from simlink.mavlink import ftp
from simlink.mavlink.mission_rules import stored_item, upload_result


def _req(opcode: int, seq: int = 7, session: int = 3, data: bytes = b"") -> bytes:
    return struct.pack("<HBBBBBBI", seq, session, opcode, len(data), 0, 0, 0, 0) + data


@pytest.mark.parametrize("opcode, data, op, error", [
    (0, b"", 128, None), (2, b"", 128, None),                       # None, ResetSessions
    (4, b"@PARAM/param.pck\0", 129, 10), (14, b"/x\0", 129, 10),   # FileNotFound
    (1, b"", 129, 4), (5, b"", 129, 4),                             # InvalidSession
    (99, b"", 129, 7),                                              # UnknownCommand
    (3, b"/\0", 129, 6),                                            # empty directory: EOF
])
def test_ftp_replies_as_px4(opcode, data, op, error):
    reply = ftp.reply_payload(_req(opcode, data=data))
    assert len(reply) == ftp.PAYLOAD_LEN
    seq, session, rop, size, req = struct.unpack("<HBBBB", reply[:6])
    assert (seq, session, rop, req) == (8, 3, op, opcode)
    assert reply[12:12 + size] == (b"" if error is None else bytes([error]))


def test_ftp_never_answers_a_reply_or_a_short_payload():
    assert ftp.reply_payload(_req(128)) is None and ftp.reply_payload(_req(129)) is None
    assert ftp.reply_payload(b"\x01\x02") is None


def _item(frame: int, command: int, z: float = 5.0, param1: float | None = None) -> MissionItem:
    if param1 is None:     # a fence polygon vertex needs its vertex count
        param1 = 4.0 if command in (5001, 5002) else 0.0
    return MissionItem(1, frame, command, param1, 0.0, 0.0, math.nan, 473977000, 85456000, z)


@pytest.mark.parametrize("frame, command, mtype, result", [
    (3, 16, 0, None), (0, 16, 0, None), (6, 16, 0, None), (5, 22, 0, None),
    (10, 16, 0, 2), (11, 16, 0, 2), (1, 16, 0, 2),                 # UNSUPPORTED_FRAME
    (2, 93, 0, None), (3, 93, 0, 3), (3, 178, 0, 3), (2, 178, 0, None),
    (2, 115, 0, 3),                                                 # CONDITION_YAW
    (3, 195, 0, None), (2, 1000, 0, None), (2, 205, 0, None), (2, 530, 0, None),
    (3, 5001, 1, None), (0, 5001, 1, None), (10, 5001, 1, 2),
    (3, 5100, 2, None), (10, 5100, 2, 2),
])
def test_upload_rules_as_px4(frame, command, mtype, result):
    assert upload_result(_item(frame, command), mtype) == result


@pytest.mark.parametrize("command, count, result", [
    (5001, 3.0, None), (5002, 12.0, None), (5001, 2.0, 1), (5002, 0.0, 1),
    (5001, math.nan, 1), (5001, math.inf, 1),
    (5003, -5.0, None), (5004, math.nan, None),       # a circle's radius is not checked
])
def test_fence_vertex_counts_below_three_are_refused_as_px4(command, count, result):
    """PX4 (measured): MAV_MISSION_ERROR for a polygon of 2 or 0 vertices, or a NaN count."""
    assert upload_result(_item(0, command, param1=count), 1) == result


@pytest.mark.parametrize("frame, command, mtype, stored", [
    (3, 16, 0, 6), (0, 16, 0, 5), (6, 16, 0, 6), (5, 16, 0, 5), (2, 93, 0, 2),
    (3, 5001, 1, 5), (0, 5001, 1, 5), (3, 5100, 2, 6), (0, 5100, 2, 5),
])
def test_stored_frames_as_px4(frame, command, mtype, stored):
    assert stored_item(_item(frame, command), mtype).frame == stored
