"""The conformance sessions' ground station: a pymavlink :class:`Session` that keeps the
vehicle's clock and what a client can observe.

:class:`Recorder` extends the mission-safety :class:`Session` with the vehicle time (the
``time_boot_ms`` of the messages the vehicle sends: a vehicle at 5x real time, or slowed by a
busy CPU, measures the same), a mode / landed-state log, the local position, mission progress,
per-type message counts, parameter reads and writes, COMMAND_INT and mission upload / download;
:func:`param_value` and :func:`ftp` read a PARAM_VALUE and make one MAVLink FTP request. The
sessions that use it are :mod:`conformance_session`'s. Every wait is bounded in wall time.
"""

from __future__ import annotations

import math
import struct
import sys
import time
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mav

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "integration"))
from mission_safety_session import Session  # noqa: E402

from mission.mavlink.vocabulary import (  # noqa: E402
    MavFrame,
    MavMissionResult,
    MavMissionType,
    MavParamType,
)
from simlink.autopilot.px4_modes import FlightMode  # noqa: E402

#: the names the report gives a PARAM_VALUE's type (64-bit integers are not sent by PX4)
PARAM_TYPES = {int(t): t.name for t in MavParamType if t.name not in ("UINT64", "INT64")}



def mode_label(custom_mode: int) -> str:
    """QGroundControl's name for a PX4 ``custom_mode`` (hex when unknown)."""
    try:
        return FlightMode.from_custom_mode(int(custom_mode)).label
    except (ValueError, KeyError):
        return f"0x{int(custom_mode):08x}"


class Recorder(Session):
    """A :class:`Session` that also keeps the vehicle clock, a mode/landed-state log, the
    local position, mission progress and per-type message counts."""

    #: like :class:`Session`'s, but EXTENDED_SYS_STATE (the landed state) stays on
    NOISY_STREAMS = tuple(i for i in Session.NOISY_STREAMS
                          if i != mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)

    def __init__(self, conn: Any, *, time_scale: float = 1.0):
        super().__init__(conn, time_scale=time_scale)
        self.vt_ms = 0.0
        self.counts: dict[str, int] = {}
        self.modes: list[tuple[float, str, bool]] = []
        self.landed: list[tuple[float, int]] = []
        self.pos: tuple[float, float, float, float] | None = None   # vt_s, x, y, z (NED)
        self.trace: list[tuple[float, float, float, float]] = []
        self.current: list[tuple[float, int, int | None]] = []
        self.reached: list[tuple[float, int]] = []
        self.home_amsl_m: float | None = None
        self.home_z_m = 0.0   # HOME_POSITION.z: home's down in the local frame
        self.home_vt_s = -1.0   # when the last HOME_POSITION came
        self.global_pos: Any = None
        self.last: dict[str, Any] = {}
        self.timed_texts: list[tuple[float, str]] = []

    def _statustext(self, m: Any) -> None:
        n = len(self.texts)
        super()._statustext(m)
        self.timed_texts.extend((self.vt_s, t) for t in self.texts[n:])

    @property
    def vt_s(self) -> float:
        return self.vt_ms / 1000.0

    def _recv(self, timeout_s: float) -> Any:
        m = super()._recv(timeout_s)
        if m is None:
            return None
        kind = m.get_type()
        if kind == "BAD_DATA":
            return m
        if (m.get_srcSystem() != self.conn.target_system or m.get_srcComponent() != 1):
            return m   # ours, another vehicle's (PX4s share 14550) or another component's
        self.counts[kind] = self.counts.get(kind, 0) + 1
        self.last[kind] = m
        tb = getattr(m, "time_boot_ms", None)
        if isinstance(tb, int) and tb > self.vt_ms:
            self.vt_ms = float(tb)
        if kind == "HEARTBEAT" and m.type != mav.MAV_TYPE_GCS:
            entry = (mode_label(m.custom_mode), bool(m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED))
            if not self.modes or self.modes[-1][1:] != entry:
                self.modes.append((self.vt_s, *entry))
        elif kind == "EXTENDED_SYS_STATE":
            if not self.landed or self.landed[-1][1] != m.landed_state:
                self.landed.append((self.vt_s, int(m.landed_state)))
        elif kind == "LOCAL_POSITION_NED":
            self.pos = (m.time_boot_ms / 1000.0, m.x, m.y, m.z)
            self.trace.append(self.pos)
        elif kind == "MISSION_CURRENT":
            state = getattr(m, "mission_state", None)
            if not self.current or self.current[-1][1:] != (m.seq, state):
                self.current.append((self.vt_s, int(m.seq), state))
        elif kind == "MISSION_ITEM_REACHED":
            self.reached.append((self.vt_s, int(m.seq)))
        elif kind == "HOME_POSITION":
            self.home_amsl_m = m.altitude / 1000.0
            self.home_z_m = float(m.z)
            self.home_vt_s = self.vt_s
        elif kind == "GLOBAL_POSITION_INT":
            self.global_pos = m
        return m

    # -- waits in vehicle time ------------------------------------------------------------------
    def until(self, pred, vehicle_s: float) -> bool:
        """Receive until ``pred()`` (no argument) is true or ``vehicle_s`` of vehicle time
        passed (wall guard: 5 s + 10x the nominal); whether ``pred`` became true."""
        t0 = self.vt_s
        deadline = time.monotonic() + 5.0 + 10.0 * vehicle_s / self.scale
        while time.monotonic() < deadline:
            if pred():
                return True
            self._recv(0.05)
            if self.vt_s - t0 >= vehicle_s and self.vt_ms > 0:
                return bool(pred())
        return bool(pred())

    def hold(self, vehicle_s: float) -> None:
        self.until(lambda: False, vehicle_s)

    @property
    def alt_m(self) -> float:
        return -self.pos[3] if self.pos else math.nan

    @property
    def mode(self) -> str | None:
        return self.modes[-1][1] if self.modes else None

    def modes_since(self, t_s: float) -> list[str]:
        out: list[str] = []
        for t, label, armed in self.modes:
            if t >= t_s:
                tag = f"{label}{'' if armed else ' (disarmed)'}"
                if not out or out[-1] != tag:
                    out.append(tag)
        return out

    # -- telemetry ------------------------------------------------------------------------------
    def rates(self, vehicle_s: float) -> dict[str, float]:
        """Messages per vehicle second of each type over ``vehicle_s``."""
        self.hold(0.2)
        c0, t0 = dict(self.counts), self.vt_s
        self.hold(vehicle_s)
        dt = max(self.vt_s - t0, 1e-3)
        return {k: round((n - c0.get(k, 0)) / dt, 2) for k, n in sorted(self.counts.items())
                if n - c0.get(k, 0) > 0}

    # -- parameters -----------------------------------------------------------------------------
    def read_param(self, name: str, timeout_s: float = 1.0) -> Any:
        """PARAM_REQUEST_READ, retried as QGroundControl does (3 tries: a busy machine slows a
        PX4 running at 5x real time)."""
        c = self.conn
        for _ in range(3):
            c.mav.param_request_read_send(c.target_system, c.target_component,
                                          name.encode(), -1)
            m = self.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name,
                          timeout_s)
            if m is not None:
                return m
        return None

    def set_param(self, name: str, value: float, ptype: int) -> Any:
        c = self.conn
        c.mav.param_set_send(c.target_system, c.target_component, name.encode(), value, ptype)
        return self.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == name, 2.0)

    def command_int(self, cmd: int, *p: float, frame: int = MavFrame.GLOBAL,
                    x: int = 0, y: int = 0, z: float = 0.0) -> int | None:
        """COMMAND_INT (how MAVSDK sends DO_REPOSITION); the ACK result or None."""
        c = self.conn
        q = [*p, *[0.0] * (4 - len(p))]
        for _ in range(3):
            c.mav.command_int_send(c.target_system, c.target_component, frame, cmd, 0, 0,
                                   *q, x, y, z)
            ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, 1.0)
            if ack is not None:
                return int(ack.result)
        return None

    # -- mission --------------------------------------------------------------------------------
    def upload_items(self, items: list[tuple],
                     mission_type: int = MavMissionType.MISSION) -> int | None:
        """Upload ``(frame, cmd, p1..p4, lat_e7, lon_e7, alt)`` rows as a plan of
        ``mission_type`` (mission, fence, rally); MISSION_ACK type. A
        transfer that times out or ends in MAV_MISSION_ERROR (1: the vehicle's own transfer
        timeout, seen on PX4 at 5x real time on a busy machine) is tried once more, as a
        ground station would."""
        result = self._upload_once(items, mission_type)
        if result in (None, MavMissionResult.ERROR):
            result = self._upload_once(items, mission_type)
        return result

    def _upload_once(self, items: list[tuple], mission_type: int) -> int | None:
        c = self.conn
        c.mav.mission_count_send(c.target_system, c.target_component, len(items), mission_type)
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline:
            m = self.wait(lambda m: self._is_request(m) or m.get_type() == "MISSION_ACK",
                          deadline - time.monotonic())
            if m is None:
                return None
            if m.get_type() == "MISSION_ACK":
                return int(m.type)
            if 0 <= m.seq < len(items):
                frame, cmd, p1, p2, p3, p4, lat, lon, alt = items[m.seq]
                c.mav.mission_item_int_send(c.target_system, c.target_component, m.seq, frame,
                                            cmd, 1 if m.seq == 0 else 0, 1, p1, p2, p3, p4,
                                            lat, lon, alt, mission_type)
        return None

    def download_items(self) -> list[tuple[int, int]] | None:
        """Download the mission: ``(frame, command)`` per item, None when it does not answer."""
        c = self.conn
        c.mav.mission_request_list_send(c.target_system, c.target_component, MavMissionType.MISSION)
        cnt = self.wait(lambda m: m.get_type() == "MISSION_COUNT", 3.0)
        if cnt is None:
            return None
        out = []
        for seq in range(cnt.count):
            item = None
            for _ in range(3):
                c.mav.mission_request_int_send(c.target_system, c.target_component, seq,
                                               MavMissionType.MISSION)
                item = self.wait(lambda m, s=seq: m.get_type() == "MISSION_ITEM_INT"
                                 and m.seq == s, 1.0)
                if item is not None:
                    break
            if item is None:
                return None
            out.append((int(item.frame), int(item.command)))
        c.mav.mission_ack_send(c.target_system, c.target_component, MavMissionResult.ACCEPTED,
                               MavMissionType.MISSION)
        return out


def param_value(m: Any) -> float | int:
    """A PARAM_VALUE's value: integer types are sent bytewise in the float (PX4's
    MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), reals rounded to 4 decimals."""
    if m.param_type in (MavParamType.UINT32, MavParamType.INT32):
        fmt = "<I" if m.param_type == MavParamType.UINT32 else "<i"
        return struct.unpack(fmt, struct.pack("<f", m.param_value))[0]
    return round(float(m.param_value), 4)


def ftp(r: Recorder, opcode: int, path: bytes = b"", timeout_s: float = 1.0) -> list | None:
    """One MAVLink FTP request; ``[opcode, req_opcode, nak error or None]`` of the answer
    (128 ACK, 129 NAK) or None when none comes in ``timeout_s`` wall seconds."""
    c = r.conn
    r.ftp_seq = getattr(r, "ftp_seq", 0) + 10
    payload = bytearray(251)
    payload[0:2] = r.ftp_seq.to_bytes(2, "little")
    payload[3] = opcode
    payload[4] = len(path)
    payload[12:12 + len(path)] = path
    for _ in range(2):
        c.mav.file_transfer_protocol_send(0, c.target_system, c.target_component,
                                          list(payload))
        m = r.wait(lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL"
                   and bytes(m.payload)[5] == opcode, timeout_s)
        if m is not None:
            p = bytes(m.payload)
            return [p[3], p[5], p[12] if p[3] == 129 else None]
    return None


def e7(deg: float) -> int:
    """Degrees as MAVLink's degE7 integer."""
    return int(round(deg * 1e7))


def offset_e7(lat_deg: float, lon_deg: float, north_m: float, east_m: float) -> tuple[int, int]:
    """(lat, lon) degE7 of the point ``north_m``, ``east_m`` from (``lat_deg``, ``lon_deg``)."""
    return (e7(lat_deg + north_m / 111_320.0),
            e7(lon_deg + east_m / (111_320.0 * math.cos(math.radians(lat_deg)))))
