"""COMMAND_LONG / COMMAND_INT → the autopilot → COMMAND_ACK, as PX4's receiver and commander.

Addressing (PX4 ``mavlink_receiver.cpp``): a command is taken when ``target_system`` is ours and
``target_component`` is ours or 0; REQUEST_AUTOPILOT_CAPABILITIES (520) and
REQUEST_PROTOCOL_VERSION (519) also accept target system 0. Commands from our own ids are
ignored. The ACK goes back to the sender's (sysid, compid). Unused params arrive as NaN from
MAVSDK (its PX4 convention): nothing here calls ``int()`` on a parameter without checking it.

Messages a command asks for (REQUEST_MESSAGE 512, 520, GET_HOME_POSITION 410, ...) are sent
first, then the ACK, as PX4 does. Unknown commands → MAV_RESULT_UNSUPPORTED.

NAV_TAKEOFF param7 is an AMSL altitude in PX4. Many pymavlink scripts put a height above home
there instead; simlink takes a param7 below home's AMSL altitude as such a height
(:func:`simlink.autopilot.takeoff_height_from_param7`).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2

from mission.mavlink.vocabulary import MavResult, decode_custom_mode
from simlink.autopilot import ARM_FORCE_MAGIC, takeoff_height_from_param7
from simlink.autopilot.events import CommandOutcome
from simlink.autopilot.px4_modes import ModeError, decode_do_set_mode
from simlink.mavlink.heartbeat import statustext
from simlink.mavlink.routing import Outbox, finite_or, int_or

log = logging.getLogger(__name__)

M = mavlink2
_ANY_TARGET = (M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, M.MAV_CMD_REQUEST_PROTOCOL_VERSION)

# AUTOPILOT_VERSION.capabilities PX4 advertises (MISSION_INT is what MAVSDK requires; FTP is
# answered by simlink.mavlink.ftp; PX4's SET_ATTITUDE_TARGET and FLIGHT_TERMINATION are not).
CAPABILITIES = (M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE | M.MAV_PROTOCOL_CAPABILITY_FTP
                | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
#: Reported as PX4 v1.15.0 release (major << 24 | minor << 16 | patch << 8 | 255).
FLIGHT_SW_VERSION = (1 << 24) | (15 << 16) | (0 << 8) | 255


@dataclass(frozen=True)
class Command:
    """A decoded COMMAND_LONG or COMMAND_INT (params 5/6 as floats; ``x``/``y`` for INT)."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    source: tuple[int, int]
    is_int: bool
    frame: int = 0

    @classmethod
    def from_message(cls, msg: mavlink2.MAVLink_message) -> Command:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() == "COMMAND_INT":
            p = (msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                 msg.z)
            return cls(int(msg.command), tuple(float(v) for v in p), src, True, int(msg.frame))
        p = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        return cls(int(msg.command), tuple(float(v) for v in p), src, False)


def autopilot_version() -> mavlink2.MAVLink_message:
    """AUTOPILOT_VERSION with PX4's capability bits and a stable fake uid."""
    return M.MAVLink_autopilot_version_message(
        CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x0011,
        0x534D4C4E4B000001, [0] * 18)


class CommandHandler:
    """Executes commands on the autopilot and answers them.

    Parameters
    ----------
    autopilot
        The :class:`simlink.autopilot.Autopilot` (arm, disarm, set_mode, takeoff, land, rtl,
        start_mission, missions).
    build_message : callable
        ``build_message(msg_id) -> message | None``: a telemetry message now (REQUEST_MESSAGE).
    set_interval, get_interval : callable
        This link's stream scheduler (SET/GET_MESSAGE_INTERVAL).
    home_alt_amsl_m : callable
        Home's AMSL altitude now (to read NAV_TAKEOFF param7).
    """

    def __init__(self, autopilot, build_message: Callable[[int], object | None],
                 set_interval: Callable[[int, float], bool], get_interval: Callable[[int], int],
                 home_alt_amsl_m: Callable[[], float], sysid: int = 1, compid: int = 1):
        self.ap = autopilot
        self.build_message = build_message
        self.set_interval = set_interval
        self.get_interval = get_interval
        self.home_alt_amsl_m = home_alt_amsl_m
        self.sysid = sysid
        self.compid = compid
        self.counts: dict[int, int] = {}

    def handle(self, msg: mavlink2.MAVLink_message, out: Outbox, t_s: float) -> bool:
        """Handle COMMAND_LONG / COMMAND_INT / SET_MODE; True if ``msg`` was one of them."""
        kind = msg.get_type()
        if kind == "SET_MODE":
            if msg.target_system == self.sysid:
                main, sub = decode_custom_mode(msg.custom_mode)
                outcome = self._set_mode(float(msg.base_mode), float(main), float(sub))
                self._report_rejection(M.MAV_CMD_DO_SET_MODE, outcome, out)
            return True
        if kind not in ("COMMAND_LONG", "COMMAND_INT"):
            return False
        if (msg.get_srcSystem(), msg.get_srcComponent()) == (self.sysid, self.compid):
            return True
        cmd = int(msg.command)
        ts, tc = msg.target_system, msg.target_component
        if cmd in _ANY_TARGET:
            if ts not in (0, self.sysid):
                return True
        elif ts != self.sysid or tc not in (0, self.compid):
            return True
        command = Command.from_message(msg)
        self.counts[cmd] = self.counts.get(cmd, 0) + 1
        try:
            outcome = self._execute(command, out, t_s)
        except Exception as e:  # noqa: BLE001 - a bad command must never stop the vehicle
            log.exception("command %d raised %s", cmd, type(e).__name__)
            outcome = CommandOutcome(MavResult.FAILED, f"command {cmd} failed: {e}")
        self._report_rejection(cmd, outcome, out)
        out.reply(M.MAVLink_command_ack_message(cmd, int(outcome.result), 0, 0,
                                                command.source[0], command.source[1]))
        return True

    def _report_rejection(self, cmd: int, outcome: CommandOutcome, out: Outbox) -> None:
        if outcome.result not in (MavResult.ACCEPTED, MavResult.UNSUPPORTED) and outcome.text:
            log.info("command %d: %s (%s)", cmd, outcome.text, MavResult(outcome.result).name)
            for m in statustext(outcome.text, M.MAV_SEVERITY_CRITICAL):
                out.broadcast(m)

    # ------------------------------------------------------------------ dispatch
    def _execute(self, c: Command, out: Outbox, t_s: float) -> CommandOutcome:
        p = c.params
        cmd = c.command
        if cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            force = int_or(p[1], 0) == ARM_FORCE_MAGIC
            arm = finite_or(p[0], math.nan)
            if arm == 1.0:
                return self.ap.arm(force=force)
            if arm == 0.0:
                return self.ap.disarm(force=force)
            return CommandOutcome(MavResult.DENIED, f"arm/disarm param1 = {arm}: must be 0 or 1")
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            return self.ap.takeoff(takeoff_height_from_param7(p[6], self.home_alt_amsl_m()))
        if cmd == M.MAV_CMD_NAV_LAND:
            return self.ap.land()
        if cmd == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self.ap.rtl()
        if cmd == M.MAV_CMD_DO_SET_MODE:
            return self._set_mode(p[0], p[1], p[2])
        if cmd == M.MAV_CMD_DO_REPOSITION:
            return self._reposition(c)
        if cmd == M.MAV_CMD_DO_CHANGE_SPEED:
            if c.is_int:       # PX4 (measured): COMMAND_INT DO_CHANGE_SPEED, frame 2 → 9
                return CommandOutcome(MavResult.COMMAND_UNSUPPORTED_MAV_FRAME, "")
            return self.ap.change_speed(p[0], finite_or(p[1], -1.0))
        if cmd == M.MAV_CMD_MISSION_START:
            first = finite_or(p[0], -1.0)
            return self.ap.start_mission(int(first) if first >= 0 else None)
        if cmd == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            return self._set_current(p[0], out)
        if cmd == M.MAV_CMD_REQUEST_MESSAGE:
            return self._send_requested(int_or(p[0], -1), out)
        if cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            out.reply(autopilot_version())
            return CommandOutcome.ok()
        if cmd == M.MAV_CMD_GET_HOME_POSITION:
            return self._send_requested(M.MAVLINK_MSG_ID_HOME_POSITION, out)
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id = int_or(p[0], -1)
            if not 0 <= msg_id <= 0xFFFFFF or not self.set_interval(
                    msg_id, finite_or(p[1], math.nan)):
                return CommandOutcome(MavResult.FAILED, "")
            return CommandOutcome.ok()
        if cmd == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            msg_id = int_or(p[0], -1)
            if not 0 <= msg_id <= 0xFFFF:
                return CommandOutcome(MavResult.DENIED, "")
            out.reply(M.MAVLink_message_interval_message(msg_id, self.get_interval(msg_id)))
            return CommandOutcome.ok()
        # REQUEST_PROTOCOL_VERSION (519) too: pymavlink's common dialect has no PROTOCOL_VERSION.
        log.debug("command %d unsupported", cmd)
        return CommandOutcome(MavResult.UNSUPPORTED, "")

    def _reposition(self, c: Command) -> CommandOutcome:
        """DO_REPOSITION: COMMAND_LONG lat/lon in degrees; COMMAND_INT only in GLOBAL_INT (5),
        other frames COMMAND_UNSUPPORTED_MAV_FRAME (PX4, measured); x = y = 0 or INT32_MAX there
        means "keep the current position"."""
        p = c.params
        lat, lon = p[4], p[5]
        if c.is_int:
            if c.frame != M.MAV_FRAME_GLOBAL_INT:
                return CommandOutcome(MavResult.COMMAND_UNSUPPORTED_MAV_FRAME, "")
            if (lat == 0 and lon == 0) or 2**31 - 1 in (lat, lon):
                lat = lon = math.nan
            else:
                lat, lon = lat * 1e-7, lon * 1e-7
        flags = int_or(p[1], 0)
        return self.ap.reposition(lat, lon, p[6], speed_m_s=finite_or(p[0], -1.0),
                                  yaw_deg=p[3], change_mode=bool(flags & 1))

    def _set_mode(self, base: float, main: float, sub: float) -> CommandOutcome:
        try:
            mode = decode_do_set_mode(base, main, sub)
        except ModeError as e:
            return CommandOutcome(MavResult.DENIED, str(e))
        return self.ap.set_mode(mode)

    def _set_current(self, seq: float, out: Outbox) -> CommandOutcome:
        outcome = self.ap.set_mission_current(int_or(seq, -1))
        if not outcome.accepted:
            return outcome
        msg = self.build_message(M.MAVLINK_MSG_ID_MISSION_CURRENT)
        if msg is not None:
            out.broadcast(msg)
        return CommandOutcome.ok()

    def _send_requested(self, msg_id: int, out: Outbox) -> CommandOutcome:
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            out.reply(autopilot_version())
            return CommandOutcome.ok()
        msg = self.build_message(msg_id) if msg_id >= 0 else None
        if msg is None:
            return CommandOutcome(MavResult.DENIED, "")
        out.reply(msg)
        return CommandOutcome.ok()
