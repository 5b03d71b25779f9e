"""A scripted MAVLink session that asks a vehicle to fly missions it cannot fly.

The same script runs against simlink (``tests/integration/test_mission_safety.py``) and against
PX4 SITL (``tests/px4/test_px4_mission_safety.py``), so what simlink answers is compared with
what PX4 answers, measured, not assumed. Plain pymavlink, bounded in time everywhere.

Each step records the vehicle's observable answer: the MISSION_ACK of an upload, the
COMMAND_ACK of ARM / DO_SET_MODE / MISSION_START, the STATUSTEXTs that arrive meanwhile, and the
armed flag and PX4 mode of the heartbeat afterwards.
"""

from __future__ import annotations

import contextlib
import math
import socket
import time
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import common as mav

from mission.mavlink.vocabulary import FlightMode, MavCmd, MavFrame, MavMissionType, MavResult

PREARM_BIT = mav.MAV_SYS_STATUS_PREARM_CHECK
#: PX4 custom_mode of AUTO.MISSION (main mode 4 AUTO, sub mode 4 MISSION)
PX4_AUTO_MISSION = FlightMode.MISSION.custom_mode
#: latitude 214 deg: fits MISSION_ITEM_INT's int32 and PX4's protocol ACKs it (measured)
BAD_LAT_E7 = 2_140_000_000
ACCEPTED, TEMPORARILY_REJECTED, DENIED = (
    MavResult.ACCEPTED, MavResult.TEMPORARILY_REJECTED, MavResult.DENIED)
#: PX4's words for a vehicle without a valid mission (measured on PX4 SITL v1.18-dev)
PX4_MODE_NOT_AVAILABLE = "Switching to Mission is currently not available"
PX4_START_DENIED = "Mission start denied! No valid mission"


@dataclass(frozen=True)
class Answer:
    """What the vehicle answered to one command: COMMAND_ACK result (None: no ACK) and texts."""

    result: int | None
    texts: tuple[str, ...] = ()


@dataclass
class Outcome:
    """The observable answers of one scripted attempt to fly a mission."""

    upload: int | None = None
    upload_texts: tuple[str, ...] = ()
    arm: Answer | None = None
    set_mode: Answer | None = None
    start: Answer | None = None
    armed_after: bool | None = None
    custom_mode_after: int | None = None
    prearm_ok_after: bool | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def in_mission_mode(self) -> bool:
        return self.custom_mode_after == PX4_AUTO_MISSION


def no_valid_mission_mismatches(out: Outcome, *, armed: bool) -> list[str]:
    """How ``out`` differs from PX4's answers without a valid mission (empty: the same).

    Disarmed (:meth:`Session.try_without_mission`): DO_SET_MODE AUTO.MISSION accepted and the
    mode entered, ARM then TEMPORARILY_REJECTED (1). Armed in Hold (``try_bad_mission`` and
    :meth:`Session.try_armed_without_mission`): DO_SET_MODE ACKed (0) but the mode not entered,
    the STATUSTEXT "Switching to Mission is currently not available". Both: MISSION_START
    DENIED (2) with "Mission start denied! No valid mission".
    """
    bad = []
    if out.set_mode is None or out.set_mode.result != ACCEPTED:
        bad.append(f"DO_SET_MODE answered {out.set_mode}")
    if armed:
        if out.arm is None or out.arm.result != ACCEPTED:
            bad.append(f"ARM in Hold answered {out.arm}")
        if out.set_mode is not None and not any(PX4_MODE_NOT_AVAILABLE in t
                                                for t in out.set_mode.texts):
            bad.append(f"DO_SET_MODE said {out.set_mode.texts}, not {PX4_MODE_NOT_AVAILABLE!r}")
        if out.in_mission_mode:
            bad.append("the vehicle is in AUTO.MISSION")
    else:
        if out.arm is None or out.arm.result != TEMPORARILY_REJECTED:
            bad.append(f"ARM in AUTO.MISSION answered {out.arm}")
        if out.armed_after:
            bad.append("the vehicle armed")
    if out.start is None or out.start.result != DENIED or not any(
            PX4_START_DENIED in t for t in out.start.texts):
        bad.append(f"MISSION_START answered {out.start}")
    return bad


def during_upload_mismatches(out: Outcome) -> list[str]:
    """How ``out`` (:meth:`Session.try_during_upload`) differs from PX4's answers: ARM,
    DO_SET_MODE and MISSION_START accepted while the transfer is open, the upload then ACKed."""
    bad = []
    if out.extra.get("unanswered_seq") != 1:
        bad.append(f"the transfer did not stay open at item 1: {out.extra}")
    for name in ("arm", "set_mode", "start"):
        answer = getattr(out, name)
        if answer is None or answer.result != ACCEPTED:
            bad.append(f"{name} answered {answer}")
    if out.extra.get("upload_after") != ACCEPTED:
        bad.append(f"the upload ended with {out.extra.get('upload_after')}")
    return bad


def mission_items(lat_deg: float, lon_deg: float, *, bad: str | None = None,
                  north_m: float = 10.0) -> list[Any]:
    """takeoff 5 m → waypoint ``north_m`` north at 5 m → land there, as MISSION_ITEM_INT.

    ``bad``: ``"lat"`` puts the waypoint at latitude 214 deg, ``"alt"`` gives it a NaN altitude.
    """
    lat_e7, lon_e7 = int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7))
    wp_lat = lat_e7 + int(round(north_m / 111_320.0 * 1e7))
    wp_alt = 5.0
    if bad == "lat":
        wp_lat = BAD_LAT_E7
    elif bad == "alt":
        wp_alt = math.nan
    elif bad is not None:
        raise ValueError(f"bad = {bad!r}: must be None, 'lat' or 'alt'")
    rows = [(MavCmd.NAV_TAKEOFF, lat_e7, lon_e7, 5.0, (0.0, 0.0, 0.0, math.nan)),
            (MavCmd.NAV_WAYPOINT, wp_lat, lon_e7, wp_alt, (0.0, 1.0, 0.0, math.nan)),
            (MavCmd.NAV_LAND, wp_lat, lon_e7, 0.0, (0.0, 0.0, 0.0, math.nan))]
    return [(seq, *row) for seq, row in enumerate(rows)]


class Session:
    """A GCS on ``conn`` (a pymavlink connection whose target is set by its heartbeat)."""

    def __init__(self, conn: Any, *, time_scale: float = 1.0):
        """``time_scale``: the vehicle's simulation speed (PX4_SIM_SPEED_FACTOR, simlink
        --speed); waits for the vehicle's behaviour are given in its seconds."""
        self.conn = conn
        sock = getattr(getattr(conn, "port", None), "setsockopt", None)
        if sock is not None:   # PX4 at 5x real time floods the link: do not drop the ACKs
            with contextlib.suppress(OSError):
                sock(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 22)
        self.scale = max(float(time_scale), 1e-3)
        self.texts: list[str] = []
        self.last_hb: Any = None
        self.last_sys_status: Any = None
        self._next_hb = 0.0
        self._chunks: dict[int, str] = {}

    # -- plumbing -----------------------------------------------------------------------------
    def _recv(self, timeout_s: float) -> Any:
        now = time.monotonic()
        if now >= self._next_hb:
            self.conn.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            self._next_hb = now + 0.5
        m = self.conn.recv_match(blocking=True, timeout=max(timeout_s, 0.01))
        if m is None:
            return None
        kind = m.get_type()
        if kind == "STATUSTEXT":
            self._statustext(m)
        elif kind == "HEARTBEAT" and m.type != mav.MAV_TYPE_GCS:
            self.last_hb = m
        elif kind == "SYS_STATUS":
            self.last_sys_status = m
        return m

    def _statustext(self, m: Any) -> None:
        """Collect a STATUSTEXT; chunks of a long one (same ``id``) are joined first."""
        ident = getattr(m, "id", 0)
        if not ident:
            self.texts.append(m.text)
            return
        self._chunks[ident] = self._chunks.get(ident, "") + m.text
        if len(m.text) < 50:
            self.texts.append(self._chunks.pop(ident))

    def wait(self, pred, timeout_s: float) -> Any:
        """Receive until ``pred(msg)`` is truthy (returns msg) or ``timeout_s`` wall seconds."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self._recv(min(left, 0.2))
            if m is not None and pred(m):
                return m

    def drain(self, vehicle_s: float) -> None:
        """Keep receiving for ``vehicle_s`` seconds of the vehicle's time."""
        self.wait(lambda m: False, vehicle_s / self.scale)

    def observe(self, vehicle_s: float) -> dict[str, Any]:
        """Watch LOCAL_POSITION_NED for ``vehicle_s``: the farthest horizontal distance from
        where it started, the highest point, the last position and the texts meanwhile."""
        n = len(self.texts)
        first = None
        far = high = 0.0
        last = None
        t0_ms = None
        # bounded by the vehicle's clock (time_boot_ms): a CPU-starved simulation runs slower
        # than its nominal speed; the wall bound is only a guard
        deadline = time.monotonic() + 5.0 + 10.0 * vehicle_s / self.scale
        while time.monotonic() < deadline:
            m = self._recv(0.1)
            if m is None or m.get_type() != "LOCAL_POSITION_NED":
                continue
            if t0_ms is None:
                t0_ms = m.time_boot_ms
            elif m.time_boot_ms - t0_ms >= vehicle_s * 1000.0:
                break
            if first is None:
                first = (m.x, m.y, m.z)
            far = max(far, math.hypot(m.x - first[0], m.y - first[1]))
            high = max(high, first[2] - m.z)
            last = (m.x, m.y, m.z)
        return {"far_m": far, "climb_m": high, "last_ned_m": last,
                "texts": self._texts_since(n), "armed": self.armed,
                "custom_mode": None if self.last_hb is None else int(self.last_hb.custom_mode)}

    def _texts_since(self, n: int) -> tuple[str, ...]:
        return tuple(self.texts[n:])

    @property
    def prearm_ok(self) -> bool | None:
        s = self.last_sys_status
        if s is None:
            return None
        # PX4 sets the bit in ``health`` only, not in ``present``
        return bool(s.onboard_control_sensors_health & PREARM_BIT)

    @property
    def armed(self) -> bool | None:
        hb = self.last_hb
        return None if hb is None else bool(hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)

    # -- steps --------------------------------------------------------------------------------
    #: streams PX4's onboard link sends at high rates that this session never reads
    NOISY_STREAMS = (mav.MAVLINK_MSG_ID_HIGHRES_IMU, mav.MAVLINK_MSG_ID_ATTITUDE,
                     mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, mav.MAVLINK_MSG_ID_ODOMETRY,
                     mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mav.MAVLINK_MSG_ID_ALTITUDE,
                     mav.MAVLINK_MSG_ID_DISTANCE_SENSOR, mav.MAVLINK_MSG_ID_ATTITUDE_TARGET,
                     mav.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED,
                     mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mav.MAVLINK_MSG_ID_VFR_HUD,
                     mav.MAVLINK_MSG_ID_GPS_RAW_INT, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)

    def quiet_streams(self) -> None:
        """Switch off the streams this session does not read (SET_MESSAGE_INTERVAL -1): PX4 at
        5x real time sends ~2,000 messages/s on its onboard link, and a client parsing them all
        on a busy machine answers mission requests too late for PX4's transfer timeout."""
        for msg_id in self.NOISY_STREAMS:
            self.conn.mav.command_long_send(self.conn.target_system, self.conn.target_component,
                                            mav.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id, -1,
                                            0, 0, 0, 0, 0)
        self.drain(0.5)

    def wait_ready(self, timeout_s: float = 60.0) -> bool:
        """Wait for the vehicle's pre-arm checks to pass (SYS_STATUS PREARM_CHECK healthy)."""
        return self.wait(lambda m: m.get_type() == "SYS_STATUS" and self.prearm_ok,
                         timeout_s) is not None

    def command(self, cmd: int, *params: float, vehicle_s: float = 1.0) -> Answer:
        """COMMAND_LONG; the COMMAND_ACK's result and the STATUSTEXTs until ``vehicle_s`` after."""
        p = [*params, *[0.0] * (7 - len(params))]
        n = len(self.texts)
        ack = None
        for confirmation in range(3):     # retransmitted as MAVSDK does, 1 s apart
            self.conn.mav.command_long_send(self.conn.target_system,
                                            self.conn.target_component, cmd, confirmation, *p)
            ack = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, 1.0)
            if ack is not None:
                break
        self.drain(vehicle_s)
        return Answer(None if ack is None else int(ack.result), self._texts_since(n))

    def arm(self) -> Answer:
        return self.command(MavCmd.COMPONENT_ARM_DISARM, 1.0)

    def disarm(self, force: bool = True) -> Answer:
        return self.command(MavCmd.COMPONENT_ARM_DISARM, 0.0, 21196.0 if force else 0.0)

    def set_mode_mission(self) -> Answer:
        return self.command(MavCmd.DO_SET_MODE, *FlightMode.MISSION.do_set_mode_params())

    def start_mission(self) -> Answer:
        return self.command(MavCmd.MISSION_START, 0.0, 0.0)

    def _send_item(self, row: tuple) -> None:
        seq, cmd, lat_e7, lon_e7, alt, p = row
        self.conn.mav.mission_item_int_send(
            self.conn.target_system, self.conn.target_component, seq,
            MavFrame.GLOBAL_RELATIVE_ALT_INT, cmd, 0, 1, *p, lat_e7, lon_e7, alt, 0)

    def _is_request(self, m: Any) -> bool:
        return m.get_type() in ("MISSION_REQUEST_INT", "MISSION_REQUEST")

    def upload(self, rows: list[tuple], timeout_s: float = 10.0) -> int | None:
        """A whole mission upload; the vehicle's MISSION_ACK type (None: none in time)."""
        c = self.conn
        c.mav.mission_count_send(c.target_system, c.target_component, len(rows),
                                 MavMissionType.MISSION)
        return self.finish_upload(rows, timeout_s)

    def begin_upload(self, rows: list[tuple], answered: int = 1) -> int:
        """Start an upload and answer only the first ``answered`` requests: the transfer stays
        open. Returns the seq of the request left unanswered (-1: none came)."""
        c = self.conn
        c.mav.mission_count_send(c.target_system, c.target_component, len(rows),
                                 MavMissionType.MISSION)
        for _ in range(answered + 1):
            m = self.wait(self._is_request, 3.0)
            if m is None:
                return -1
            if m.seq >= answered:
                return int(m.seq)
            self._send_item(rows[m.seq])
        return -1

    def cancel_upload(self) -> None:
        c = self.conn
        c.mav.mission_ack_send(c.target_system, c.target_component,
                               mav.MAV_MISSION_OPERATION_CANCELLED, MavMissionType.MISSION)

    def snapshot(self, out: Outcome, vehicle_s: float = 2.0) -> Outcome:
        """Record armed flag, mode and pre-arm state after ``vehicle_s`` of the vehicle's time."""
        self.drain(vehicle_s)
        out.armed_after = self.armed
        out.custom_mode_after = None if self.last_hb is None else int(self.last_hb.custom_mode)
        out.prearm_ok_after = self.prearm_ok
        return out

    # -- whole attempts -----------------------------------------------------------------------
    def try_without_mission(self) -> Outcome:
        """Disarmed: DO_SET_MODE AUTO.MISSION, ARM, MISSION_START."""
        out = Outcome()
        out.set_mode = self.set_mode_mission()
        out.arm = self.arm()
        out.start = self.start_mission()
        return self.snapshot(out, 1.0)

    def try_armed_without_mission(self) -> Outcome:
        """Armed in Hold on the ground: DO_SET_MODE AUTO.MISSION, MISSION_START; disarmed after."""
        out = Outcome()
        out.arm = self.arm()
        out.set_mode = self.set_mode_mission()
        out.start = self.start_mission()
        self.snapshot(out, 0.5)
        self.disarm()
        return out

    def try_bad_mission(self, rows: list[tuple]) -> Outcome:
        """Upload ``rows``, then arm, DO_SET_MODE AUTO.MISSION and MISSION_START."""
        out = Outcome()
        n = len(self.texts)
        out.upload = self.upload(rows)
        self.drain(1.0)
        out.upload_texts = self._texts_since(n)
        out.arm = self.arm()
        out.set_mode = self.set_mode_mission()
        out.start = self.start_mission()
        return self.snapshot(out)

    def finish_upload(self, rows: list[tuple], timeout_s: float = 10.0) -> int | None:
        """Answer the open transfer's requests to the end; the MISSION_ACK type (None: none)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            m = self.wait(lambda m: self._is_request(m) or m.get_type() == "MISSION_ACK",
                          deadline - time.monotonic())
            if m is None:
                return None
            if m.get_type() == "MISSION_ACK":
                return int(m.type)
            if 0 <= m.seq < len(rows):
                self._send_item(rows[m.seq])
        return None

    def try_during_upload(self, rows: list[tuple]) -> Outcome:
        """With a transfer left open: arm, DO_SET_MODE AUTO.MISSION, MISSION_START (answers
        taken quickly, so the vehicle's transfer timeout has not struck), then finish the
        upload (``extra["upload_after"]``: its MISSION_ACK)."""
        out = Outcome()
        out.extra["unanswered_seq"] = self.begin_upload(rows)
        out.arm = self.command(MavCmd.COMPONENT_ARM_DISARM, 1.0, vehicle_s=0.1)
        out.set_mode = self.command(MavCmd.DO_SET_MODE, *FlightMode.MISSION.do_set_mode_params(),
                                    vehicle_s=0.1)
        out.start = self.command(MavCmd.MISSION_START, 0.0, 0.0, vehicle_s=0.1)
        out.armed_after = self.armed
        out.custom_mode_after = None if self.last_hb is None else int(self.last_hb.custom_mode)
        out.extra["upload_after"] = self.finish_upload(rows)
        return out
