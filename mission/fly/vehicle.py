"""The client's view of one PX4 vehicle over MAVLink: its state, recorded telemetry and tlog.

:class:`VehicleLink` wraps a pymavlink connection. ``pump(now_s)`` drains every message waiting
(never blocks), updates :class:`ReportedState` (heartbeat, mode, armed, landed state, position
estimate, attitude, home, battery, acks, status texts, mission progress), records the telemetry
the flight report needs, writes every message seen into a tlog (pymavlink's format: 8-byte
big-endian microseconds since the Unix epoch + the raw packet) and sends our own GCS heartbeat
at 1 Hz. Waiting is done with the caller's flight clock, so the same code runs against a real
vehicle (wall clock) and a lockstep simulator.

Message fields follow the MAVLink common set (mavlink.io/en/messages/common.html); every id,
command and PX4 mode comes from :mod:`mission.mavlink.vocabulary`.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mission.core.errors import LinkError
from mission.mavlink.link import open_link
from mission.mavlink.tlog import TlogWriter
from mission.mavlink.vocabulary import (
    MAVLINK_MSG_ID,
    FlightMode,
    MavAutopilot,
    MavCmd,
    MavComponent,
    MavModeFlag,
    MavType,
    px4_mode_name,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike
    from pymavlink.dialects.v20.common import MAVLink_message
    from pymavlink.mavutil import mavfile

    from mission.mavlink.flightclock import Clock

log = logging.getLogger(__name__)

MODE_OFFBOARD, MODE_HOLD, MODE_LAND, MODE_MISSION = (
    FlightMode.OFFBOARD.name, FlightMode.HOLD.name, FlightMode.LAND.name, FlightMode.MISSION.name)
HOME_INTERVAL_S = 0.5
"""HOME_POSITION's interval during a flight [s] (:meth:`VehicleLink.stream_home`)."""
# What the flight client does not read, so asks the vehicle not to stream on its link.
_UNREAD_STREAMS = tuple(MAVLINK_MSG_ID[name] for name in (
    "HIGHRES_IMU", "ATTITUDE_QUATERNION", "ODOMETRY", "GLOBAL_POSITION_INT",
    "SERVO_OUTPUT_RAW", "VFR_HUD", "ATTITUDE_TARGET", "POSITION_TARGET_GLOBAL_INT",
    "GPS_RAW_INT", "POSITION_TARGET_LOCAL_NED", "TIMESYNC"))
DIAGNOSTIC_INTERVAL_S = 0.5
"""Unread but kept for the session log at this interval: DISTANCE_SENSOR (the range finder's
reading) and ALTITUDE (``bottom_clearance``: PX4's distance to the ground), what PX4's land
detector decides on (a landing it did not detect on SITL was undiagnosable without them)."""
_DIAGNOSTIC_STREAMS = tuple(MAVLINK_MSG_ID[name] for name in ("DISTANCE_SENSOR", "ALTITUDE"))


@dataclass(frozen=True)
class Home:
    """HOME_POSITION: geodetic (deg, deg, m AMSL) and in the vehicle's local NED frame (m)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    local_ned_m: tuple[float, float, float]


@dataclass
class ReportedState:
    """The latest known state (None = not reported yet); times are flight-clock seconds."""

    last_heartbeat_s: float = -math.inf
    vehicle_type: int | None = None
    autopilot: int | None = None
    mode: str = "UNKNOWN"
    armed: bool = False
    landed_state: int | None = None
    pos_ned_m: tuple[float, float, float] | None = None
    pos_t_s: float | None = None  # flight-clock time of that estimate (vehicle time mapped)
    speed_m_s: float | None = None  # |velocity| of that estimate
    home: Home | None = None
    #: (flight-clock s, home) of every HOME_POSITION that differs from the one before: PX4's
    #: commander moves home's altitude in flight (its in-air home correction against GNSS, the
    #: first 120 s after takeoff; items "above home" move with it) and sets a new home where
    #: the vehicle lands
    home_changes: list[tuple[float, Home]] = field(default_factory=list)
    battery_remaining_pct: float | None = None
    battery_time_remaining_s: float | None = None
    energy_consumed_j: float | None = None
    last_text: str = ""
    crash_text: str = ""
    mission_reached: list[int] = field(default_factory=list)
    mission_current: int | None = None
    #: MISSION_CURRENT's total and mission_state (MISSION_STATE: 1 no mission, 2 not started,
    #: 3 active, 4 paused, 5 complete; 0 = the vehicle does not say)
    mission_total: int | None = None
    mission_state: int = 0
    texts: list[tuple[float, int, str]] = field(default_factory=list)
    mode_changes: list[tuple[float, str]] = field(default_factory=list)
    landed_changes: list[tuple[float, int]] = field(default_factory=list)  # MAV_LANDED_STATE


@dataclass
class RecordedTelemetry:
    """Recorded telemetry rows (flight-clock seconds, vehicle NED)."""

    pos: list[tuple[float, ...]] = field(default_factory=list)  # t, n, e, d, vn, ve, vd
    att: list[tuple[float, ...]] = field(default_factory=list)  # t, roll, pitch, yaw_ned
    energy: list[tuple[float, float]] = field(default_factory=list)  # t, consumed J

    def arrays(self) -> dict[str, np.ndarray]:
        """``pos (N, 7)``, ``att (M, 4)``, ``energy (K, 2)`` as float arrays."""
        return {"pos": np.asarray(self.pos, dtype=float).reshape(-1, 7),
                "att": np.asarray(self.att, dtype=float).reshape(-1, 4),
                "energy": np.asarray(self.energy, dtype=float).reshape(-1, 2)}


def open_connection(url: str, source_system: int = 255,
                    source_component: int = MavComponent.MISSIONPLANNER) -> mavfile:
    """A pymavlink connection to ``url`` (MAVLink 2, common dialect) via
    :mod:`mission.mavlink.link`,
    without waiting: :meth:`VehicleLink.wait_ready` waits on the flight clock instead."""
    return open_link(url, source_system=source_system, source_component=source_component,
                     heartbeat_timeout_s=None)


class VehicleLink:
    """One vehicle behind a pymavlink connection: system ``target_system`` (None: the first
    autopilot that sends a heartbeat), component ``target_component``."""

    def __init__(self, conn: mavfile, *, target_system: int | None = None,
                 target_component: int = MavComponent.AUTOPILOT1, tlog: TlogWriter | None = None,
                 unix_at_zero_s: float | None = None, clock: Clock | None = None):
        self.conn = conn
        self.clock = clock  # flight clock for messages read by others (mission uploads)
        self._observe = getattr(clock, "observe", None)  # a clock following the vehicle
        hooks = getattr(conn, "message_hooks", None)
        self._hooked = hooks is not None
        if hooks is not None:  # every message pymavlink parses, whoever reads it
            hooks.append(lambda _conn, msg: self._handle(msg, self._hook_now()))
        self.target_system, self.target_component = target_system, target_component
        self.tlog = tlog
        self.state = ReportedState()
        self.telemetry = RecordedTelemetry()
        self.t_stream_start_s: float | None = None
        self._unix0 = time.time() if unix_at_zero_s is None else unix_at_zero_s
        self._clock_offset_s: float | None = None  # flight clock - vehicle boot clock
        self._acks: dict[int, int] = {}
        self.param_values: dict[str, float] = {}
        self._text_chunks: dict[int, str] = {}  # PARAM_VALUE echoes (wire float)
        self._last_gcs_hb_s = -math.inf
        self.messages_in = 0
        self.messages_out = 0
        self._now_s = 0.0

    # ------------------------------------------------------------------ sending
    def _sent(self, msg: MAVLink_message, now_s: float) -> None:
        self.messages_out += 1
        if self.tlog is not None:
            buf = msg.get_msgbuf() if hasattr(msg, "get_msgbuf") else None
            if buf:
                self.tlog.write(buf, self._unix0 + now_s)

    def _send(self, msg: MAVLink_message, now_s: float) -> None:
        self.conn.mav.send(msg)
        self._sent(msg, now_s)

    def send_setpoint(self, now_s: float, frame: int, type_mask: int, pos_ned_m: ArrayLike,
                      vel_ned_m_s: ArrayLike, acc_ned_m_s2: ArrayLike, yaw_ned_rad: float,
                      yaw_rate_ned_rad_s: float) -> None:
        """SET_POSITION_TARGET_LOCAL_NED to the vehicle (NED metres, m/s, m/s², rad)."""
        p, v, a = (tuple(float(x) for x in vec) for vec in (pos_ned_m, vel_ned_m_s,
                                                            acc_ned_m_s2))
        msg = self.conn.mav.set_position_target_local_ned_encode(
            int(now_s * 1000) & 0xFFFFFFFF, self.target_system, self.target_component, frame,
            type_mask, *p, *v, *a, float(yaw_ned_rad), float(yaw_rate_ned_rad_s))
        self._send(msg, now_s)

    def command(self, cmd: int, params: tuple, now_s: float | None = None) -> None:
        """COMMAND_LONG ``cmd`` with ``params`` (unused ones NaN, as MAVSDK sends to PX4)."""
        p = [float(x) for x in params] + [math.nan] * (7 - len(params))
        self._acks.pop(cmd, None)
        msg = self.conn.mav.command_long_encode(self.target_system, self.target_component, cmd,
                                                0, *p)
        self._send(msg, self._now_s if now_s is None else now_s)

    def ack(self, cmd: int) -> int | None:
        """MAV_RESULT of the last COMMAND_ACK for ``cmd`` since it was sent, or None."""
        return self._acks.get(cmd)

    def trim_streams(self, now_s: float) -> None:
        """Ask the vehicle to stop streaming, on this link, what the flight client does not
        read (MAV_CMD_SET_MESSAGE_INTERVAL, interval -1). PX4's onboard link sends ~480
        messages per vehicle second; at 5 x real time parsing them all starves the setpoint
        loop. ATTITUDE drops from 100 to 50 Hz, DISTANCE_SENSOR and ALTITUDE from 10 to 2 Hz
        (:data:`DIAGNOSTIC_INTERVAL_S`). Lasts until the vehicle reboots; only that link is
        affected."""
        for msg_id in _UNREAD_STREAMS:
            self.set_message_interval(msg_id, None, now_s)
        for msg_id in _DIAGNOSTIC_STREAMS:  # 10 Hz on PX4's onboard link: 2 Hz is enough
            self.set_message_interval(msg_id, DIAGNOSTIC_INTERVAL_S, now_s)
        # ATTITUDE (tilt in the report) at 50 Hz
        self.set_message_interval(MAVLINK_MSG_ID["ATTITUDE"], 0.02, now_s)

    def stream_home(self, now_s: float, interval_s: float = HOME_INTERVAL_S) -> None:
        """Ask for HOME_POSITION every ``interval_s``: PX4 streams it at 0.5 Hz, too slow to
        see its in-air home-altitude steps (1-2 m on SITL) when a waypoint above home is
        refused on height."""
        self.set_message_interval(MAVLINK_MSG_ID["HOME_POSITION"], interval_s, now_s)

    def set_message_interval(self, msg_id: int, interval_s: float | None, now_s: float) -> None:
        """MAV_CMD_SET_MESSAGE_INTERVAL: message ``msg_id`` every ``interval_s`` [s] on this
        link, or not at all (None)."""
        interval_us = -1 if interval_s is None else round(interval_s * 1e6)
        self.command(MavCmd.SET_MESSAGE_INTERVAL, (msg_id, interval_us), now_s)

    def request_message(self, msg_id: int, now_s: float) -> None:
        self.command(MavCmd.REQUEST_MESSAGE, (msg_id,), now_s)

    # ------------------------------------------------------------------ receiving
    def pump(self, now_s: float) -> int:
        """Handle every message waiting now; send our heartbeat when due. Returns the count."""
        self._now_s = now_s
        if now_s - self._last_gcs_hb_s >= 1.0:
            self._last_gcs_hb_s = now_s
            self._send(self.conn.mav.heartbeat_encode(MavType.GCS, MavAutopilot.INVALID, 0, 0, 0),
                       now_s)
        n = 0
        while n < 10000:
            try:
                msg = self.conn.recv_match(blocking=False)
            except (OSError, ConnectionError) as e:
                log.debug("receive failed: %s", e)
                break
            if msg is None:
                break
            n += 1
            if not self._hooked:
                self._handle(msg, now_s)
        self.messages_in += n
        return n

    def _handle(self, msg: MAVLink_message, now_s: float) -> None:
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            return
        if self.tlog is not None:
            self.tlog.write(msg.get_msgbuf(), self._unix0 + now_s)
        if self.target_system is None and mtype == "HEARTBEAT" and \
                msg.autopilot != MavAutopilot.INVALID and msg.type != MavType.GCS and \
                msg.get_srcComponent() == self.target_component:
            self.target_system = msg.get_srcSystem()
            log.info("vehicle: system %d", self.target_system)
        if msg.get_srcSystem() != self.target_system:
            return
        st = self.state
        if self._observe is not None and msg.get_srcComponent() == self.target_component:
            boot_ms = getattr(msg, "time_boot_ms", None)
            if boot_ms:  # the vehicle's own clock (mission.mavlink.flightclock.VehicleClock)
                self._observe(boot_ms / 1000.0)
        if mtype == "HEARTBEAT":
            if msg.get_srcComponent() != self.target_component or \
                    msg.autopilot == MavAutopilot.INVALID:
                return
            st.last_heartbeat_s = now_s
            st.vehicle_type, st.autopilot = int(msg.type), int(msg.autopilot)
            custom = bool(msg.base_mode & MavModeFlag.CUSTOM_MODE_ENABLED)
            mode = px4_mode_name(int(msg.custom_mode)) if custom else "UNKNOWN"
            if mode != st.mode:
                st.mode_changes.append((now_s, mode))
                log.info("vehicle mode %s -> %s", st.mode, mode)
            st.mode, st.armed = mode, bool(msg.base_mode & MavModeFlag.SAFETY_ARMED)
        elif mtype == "LOCAL_POSITION_NED":
            t = self._vehicle_time(msg.time_boot_ms / 1000.0, now_s)
            st.pos_ned_m, st.pos_t_s = (msg.x, msg.y, msg.z), t
            st.speed_m_s = math.sqrt(msg.vx ** 2 + msg.vy ** 2 + msg.vz ** 2)
            self.telemetry.pos.append((t, msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz))
        elif mtype == "ATTITUDE":
            t = self._vehicle_time(msg.time_boot_ms / 1000.0, now_s)
            self.telemetry.att.append((t, msg.roll, msg.pitch, msg.yaw))
        elif mtype == "EXTENDED_SYS_STATE":
            if st.landed_state != int(msg.landed_state):
                st.landed_changes.append((now_s, int(msg.landed_state)))
            st.landed_state = int(msg.landed_state)
        elif mtype == "HOME_POSITION":
            home = Home(msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0,
                        (float(msg.x), float(msg.y), float(msg.z)))
            if home != st.home:
                st.home_changes.append((now_s, home))
            st.home = home
        elif mtype == "SYS_STATUS":
            if msg.battery_remaining >= 0:
                st.battery_remaining_pct = float(msg.battery_remaining)
        elif mtype == "BATTERY_STATUS":
            if msg.battery_remaining >= 0:
                st.battery_remaining_pct = float(msg.battery_remaining)
            if getattr(msg, "time_remaining", 0) > 0:
                st.battery_time_remaining_s = float(msg.time_remaining)
            if msg.energy_consumed >= 0:
                st.energy_consumed_j = msg.energy_consumed * 100.0
                self.telemetry.energy.append((now_s, st.energy_consumed_j))
        elif mtype == "COMMAND_ACK":
            self._acks[int(msg.command)] = int(msg.result)
        elif mtype == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
            text = self._chunked_text(msg, text)
            if text is None:
                return
            st.texts.append((now_s, int(msg.severity), text))
            st.last_text = text
            log.info("vehicle: %s", text)
            if text.lower().startswith("crash"):
                st.crash_text = text
        elif mtype == "PARAM_VALUE":
            pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            self.param_values[pid.rstrip("\x00")] = float(msg.param_value)
        elif mtype == "MISSION_ITEM_REACHED":
            st.mission_reached.append(int(msg.seq))
        elif mtype == "MISSION_CURRENT":
            st.mission_current = int(msg.seq)
            st.mission_total = int(msg.total)
            st.mission_state = int(getattr(msg, "mission_state", 0) or 0)

    def _chunked_text(self, msg: MAVLink_message, text: str) -> str | None:
        """STATUSTEXT longer than 50 characters comes in chunks sharing a nonzero ``id``
        (MAVLink 2; PX4 splits its long arming messages): None until the last chunk (shorter
        than 50), then the whole text."""
        sid = int(getattr(msg, "id", 0) or 0)
        if not sid:
            return text
        whole = self._text_chunks.pop(sid, "") + text.rstrip("\x00")
        if len(text.rstrip("\x00")) >= 50 and len(whole) < 50 * 8:
            self._text_chunks[sid] = whole
            return None
        return whole

    def _hook_now(self) -> float:
        return float(self.clock.now_s()) if self.clock is not None else self._now_s

    def _vehicle_time(self, boot_s: float, now_s: float) -> float:
        """Map the vehicle's boot time to the flight clock (least observed latency)."""
        off = now_s - boot_s
        if self._clock_offset_s is None or off < self._clock_offset_s:
            self._clock_offset_s = off
        return boot_s + self._clock_offset_s

    # ------------------------------------------------------------------ waiting
    def alive(self, now_s: float, timeout_s: float) -> bool:
        return now_s - self.state.last_heartbeat_s <= timeout_s

    def wait_ready(self, clock: Clock, timeout_s: float) -> None:
        """Until the autopilot's heartbeat, a position estimate and a landed state arrived."""
        t = clock.now_s()
        end = t + timeout_s
        st = self.state
        while t < end:
            self.pump(t)
            if st.autopilot is not None and st.pos_ned_m is not None \
                    and st.landed_state is not None:
                return
            clock.sleep_until(t + 0.05)
            t = clock.now_s()
        if st.autopilot is None:
            raise LinkError(f"no autopilot heartbeat within {timeout_s:g} s: is the vehicle "
                            "(or simlink serve) running and sending to this address?")
        if st.pos_ned_m is None:
            raise LinkError(f"no position estimate (LOCAL_POSITION_NED) within {timeout_s:g} s")
        st.landed_state = st.landed_state if st.landed_state is not None else 0

    def wait_home(self, clock: Clock, timeout_s: float) -> Home:
        """HOME_POSITION (requested with REQUEST_MESSAGE every second until it arrives)."""
        t = clock.now_s()
        end, last_req = t + timeout_s, -math.inf
        while self.state.home is None and t < end:
            if t - last_req >= 1.0:
                self.request_message(MAVLINK_MSG_ID["HOME_POSITION"], t)
                last_req = t
            clock.sleep_until(t + 0.05)
            t = clock.now_s()
            self.pump(t)
        if self.state.home is None:
            raise LinkError(f"no HOME_POSITION within {timeout_s:g} s: the vehicle has no home "
                            "(GPS fix?)")
        return self.state.home
