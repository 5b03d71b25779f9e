"""MAVLink mission protocol, vehicle side, for mission, fence and rally plans.

Upload (MISSION_COUNT → MISSION_REQUEST_INT per item → MISSION_ACK), download (MISSION_REQUEST_LIST
→ MISSION_COUNT → MISSION_ITEM_INT per request → the client's MISSION_ACK), clear
(MISSION_CLEAR_ALL → MISSION_ACK) and set current (MISSION_SET_CURRENT → MISSION_CURRENT), as the
MAVLink devguide ``services/mission.md`` describes and PX4's ``mavlink_mission.cpp`` implements:

- one transfer at a time; a MISSION_COUNT from another transfer → MISSION_ACK ERROR ("busy"),
  a repeated COUNT before the first item restarts the upload;
- the expected item is re-requested every 250 ms and the transfer aborts after 5 s without input
  (simulation time: ``--speed`` scales both);
- an item with an unexpected seq is ignored; a repeated last item is re-acknowledged; requests
  are answered in the variant they arrive in (REQUEST → MISSION_ITEM, REQUEST_INT → ITEM_INT);
- legacy float MISSION_ITEMs in frames 0 / 3 / 10 are read as the INT frames 5 / 6 / 11 with
  lat/lon × 1e7;
- each item passes PX4's upload rules and is stored in PX4's frames
  (:mod:`simlink.mavlink.mission_rules`: 0 → 5, 3 → 6; terrain frames, DO items outside frame 2
  and unknown commands refused with PX4's MISSION_ACK result, the stored plan kept).

Items are validated and stored by the autopilot's mission store (``set_items`` raises a
ValueError for a plan it cannot hold), so this module knows the protocol only.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

from pymavlink.dialects.v20 import common as mavlink2

from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavFrame, MavMissionType
from simlink.mavlink.mission_rules import stored_item, upload_result
from simlink.mavlink.routing import MAV_COMP_ID_MISSIONPLANNER, Outbox, addressed_to

log = logging.getLogger(__name__)

RETRY_S = 0.25
TIMEOUT_S = 5.0
MAX_ITEMS = 2000
MISSION_TYPE_MISSION = MavMissionType.MISSION
MISSION_TYPE_ALL = MavMissionType.ALL
_TYPES = (0, 1, 2)
_FLOAT_TO_INT_FRAME = {int(a): int(b) for a, b in (
    (MavFrame.GLOBAL, MavFrame.GLOBAL_INT),
    (MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT),
    (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT))}
_GLOBAL_FRAMES = tuple(_FLOAT_TO_INT_FRAME)

ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
ERROR = mavlink2.MAV_MISSION_ERROR
NO_SPACE = mavlink2.MAV_MISSION_NO_SPACE
INVALID_SEQUENCE = mavlink2.MAV_MISSION_INVALID_SEQUENCE
UNSUPPORTED = mavlink2.MAV_MISSION_UNSUPPORTED
OPERATION_CANCELLED = mavlink2.MAV_MISSION_OPERATION_CANCELLED


class MissionPlans(Protocol):
    """What the mission server needs from the autopilot's mission store
    (:class:`simlink.autopilot.mission_store.MissionStore` fits)."""

    current_seq: int

    def items(self, mission_type: int) -> tuple[MissionItem, ...]: ...

    def set_items(self, mission_type: int, items: tuple[MissionItem, ...]) -> None:
        """Validate and store a whole plan; ValueError if it cannot be stored."""

    def clear(self, mission_type: int) -> None: ...

    def set_current(self, seq: int) -> None:
        """Make ``seq`` the current mission item; ValueError if out of range."""


@dataclass
class _Transfer:
    direction: str  # "up" | "down"
    mission_type: int
    count: int
    out: Outbox
    partner: tuple[int, int]
    last_input_s: float
    last_request_s: float = -math.inf
    expected: int = 0
    int_mode: bool = True
    received: list[MissionItem] = field(default_factory=list)


def item_from_message(msg: mavlink2.MAVLink_message) -> MissionItem:
    """A :class:`MissionItem` from MISSION_ITEM_INT or legacy MISSION_ITEM."""
    frame = int(msg.frame)
    x, y = msg.x, msg.y
    if msg.get_type() == "MISSION_ITEM":
        if frame in _GLOBAL_FRAMES:
            x = int(round(x * 1e7)) if math.isfinite(x) else 0
            y = int(round(y * 1e7)) if math.isfinite(y) else 0
            frame = _FLOAT_TO_INT_FRAME[frame]
        else:
            x = int(round(x * 1e4)) if math.isfinite(x) else 0
            y = int(round(y * 1e4)) if math.isfinite(y) else 0
    return MissionItem(
        seq=int(msg.seq), frame=frame, command=int(msg.command), param1=float(msg.param1),
        param2=float(msg.param2), param3=float(msg.param3), param4=float(msg.param4),
        x=int(x), y=int(y), z=float(msg.z), current=int(msg.current),
        autocontinue=int(msg.autocontinue), mission_type=int(getattr(msg, "mission_type", 0)))


def item_message(item: MissionItem, target: tuple[int, int], current: bool, int_mode: bool
                 ) -> mavlink2.MAVLink_message:
    """MISSION_ITEM_INT (or MISSION_ITEM for a float-mode client) carrying ``item``."""
    if int_mode:
        return mavlink2.MAVLink_mission_item_int_message(
            target[0], target[1], item.seq, item.frame, item.command, int(current),
            item.autocontinue, item.param1, item.param2, item.param3, item.param4,
            item.x, item.y, item.z, item.mission_type)
    inv = {v: k for k, v in _FLOAT_TO_INT_FRAME.items()}
    frame = inv.get(item.frame, item.frame)
    scale = 1e-7 if item.frame in inv else 1e-4
    return mavlink2.MAVLink_mission_item_message(
        target[0], target[1], item.seq, frame, item.command, int(current), item.autocontinue,
        item.param1, item.param2, item.param3, item.param4, item.x * scale, item.y * scale,
        item.z, item.mission_type)


class MissionServer:
    """The vehicle side of the mission protocol over a :class:`MissionPlans` store."""

    def __init__(self, plans: MissionPlans, sysid: int = 1, compid: int = 1, *,
                 retry_s: float = RETRY_S, timeout_s: float = TIMEOUT_S,
                 set_current: Callable[[int], object] | None = None):
        """``set_current(seq)``: the autopilot's own setter (it also resets the mission
        state); it returns an outcome with ``accepted`` or raises ValueError. Default: the
        store's."""
        self.plans = plans
        self._set_current = set_current
        self.sysid = sysid
        self.compid = compid
        self.retry_s = retry_s
        self.timeout_s = timeout_s
        self.transfer: _Transfer | None = None
        self._last_upload: tuple[tuple[int, int], int, int, int] | None = None
        self.uploads_completed = 0

    # ---------------------------------------------------------------- dispatch
    def handle(self, msg: mavlink2.MAVLink_message, out: Outbox, t_s: float) -> bool:
        """Handle ``msg`` if it belongs to the mission protocol; True if it did."""
        kind = msg.get_type()
        handler = _HANDLERS.get(kind)
        if handler is None:
            return False
        if not addressed_to(msg, self.sysid, self.compid,
                            extra_compids=(MAV_COMP_ID_MISSIONPLANNER,)):
            return True
        mtype = int(getattr(msg, "mission_type", 0))
        if kind != "MISSION_CLEAR_ALL" and mtype not in _TYPES:
            out.reply(self._ack(msg, UNSUPPORTED, mtype))
            return True
        handler(self, msg, out, t_s)
        return True

    def poll(self, t_s: float) -> None:
        """Timers: re-request the expected item, abort a silent transfer."""
        tr = self.transfer
        if tr is None:
            return
        if t_s - tr.last_input_s > self.timeout_s:
            log.warning("mission transfer (%s, type %d) timed out at item %d/%d",
                        tr.direction, tr.mission_type, tr.expected, tr.count)
            if tr.direction == "up":
                tr.out.reply(mavlink2.MAVLink_mission_ack_message(
                    tr.partner[0], tr.partner[1], OPERATION_CANCELLED, tr.mission_type))
            self.transfer = None
            return
        if tr.direction == "up" and t_s - tr.last_request_s >= self.retry_s:
            self._request(tr, t_s)

    @property
    def busy(self) -> bool:
        return self.transfer is not None

    # ---------------------------------------------------------------- upload
    def _on_count(self, msg, out: Outbox, t_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        count = int(msg.count)
        tr = self.transfer
        if tr is not None:
            restart = (tr.direction == "up" and tr.partner == partner and tr.expected == 0)
            stale_download = tr.direction == "down" and tr.partner == partner
            if not (restart or stale_download):
                log.info("MISSION_COUNT while busy (%s transfer): rejected", tr.direction)
                out.reply(self._ack(msg, ERROR, mtype))
                return
            self.transfer = None
        if count == 0:
            self.plans.clear(mtype)
            out.reply(self._ack(msg, ACCEPTED, mtype))
            return
        if count > MAX_ITEMS:
            out.reply(self._ack(msg, NO_SPACE, mtype))
            return
        self.transfer = _Transfer("up", mtype, count, out, partner, last_input_s=t_s)
        self._request(self.transfer, t_s)

    def _request(self, tr: _Transfer, t_s: float) -> None:
        tr.last_request_s = t_s
        cls = (mavlink2.MAVLink_mission_request_int_message if tr.int_mode
               else mavlink2.MAVLink_mission_request_message)
        tr.out.reply(cls(tr.partner[0], tr.partner[1], tr.expected, tr.mission_type))

    def _on_item(self, msg, out: Outbox, t_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        seq = int(msg.seq)
        tr = self.transfer
        if tr is None or tr.direction != "up" or tr.partner != partner:
            last = self._last_upload
            if (last is not None and last[0] == partner and seq == last[1] - 1
                    and int(msg.mission_type) == last[2]):
                out.reply(mavlink2.MAVLink_mission_ack_message(
                    partner[0], partner[1], last[3], last[2]))
            return
        if int(msg.mission_type) != tr.mission_type or seq != tr.expected:
            log.debug("mission item seq %d (type %d) ignored, expecting %d", seq,
                      msg.mission_type, tr.expected)
            return
        tr.int_mode = msg.get_type() == "MISSION_ITEM_INT"
        try:
            item = item_from_message(msg)
        except (ValueError, OverflowError):
            self._finish_upload(tr, mavlink2.MAV_MISSION_INVALID)
            return
        refused = upload_result(item, tr.mission_type)
        if refused is not None:
            log.info("mission item %d (command %d, frame %d) refused: result %d", seq,
                     item.command, item.frame, refused)
            self._finish_upload(tr, refused)
            return
        tr.received.append(replace(stored_item(item, tr.mission_type),
                                   mission_type=tr.mission_type))
        tr.expected += 1
        tr.last_input_s = t_s
        if tr.expected < tr.count:
            self._request(tr, t_s)
            return
        try:
            self.plans.set_items(tr.mission_type, tuple(tr.received))
            result = ACCEPTED
        except ValueError as e:
            log.info("mission store rejected the plan: %s", e)
            result = NO_SPACE if "capacity" in str(e) else mavlink2.MAV_MISSION_INVALID
        except Exception as e:  # noqa: BLE001 - a store bug must not kill the link
            log.error("mission store failed: %s: %s", type(e).__name__, e)
            result = ERROR
        self._finish_upload(tr, result)

    def _finish_upload(self, tr: _Transfer, result: int) -> None:
        tr.out.reply(mavlink2.MAVLink_mission_ack_message(
            tr.partner[0], tr.partner[1], result, tr.mission_type))
        self._last_upload = (tr.partner, tr.count, tr.mission_type, result)
        self.transfer = None
        if result == ACCEPTED:
            self.uploads_completed += 1
            log.info("mission upload (type %d): %d items accepted", tr.mission_type, tr.count)
        else:
            log.info("mission upload (type %d) rejected: result %d", tr.mission_type, result)

    # ---------------------------------------------------------------- download
    def _on_request_list(self, msg, out: Outbox, t_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        tr = self.transfer
        if tr is not None and not (tr.direction == "down" and tr.partner == partner):
            out.reply(self._ack(msg, ERROR, mtype))
            return
        items = self.plans.items(mtype)
        out.reply(mavlink2.MAVLink_mission_count_message(partner[0], partner[1], len(items),
                                                         mtype))
        self.transfer = (_Transfer("down", mtype, len(items), out, partner, last_input_s=t_s)
                         if items else None)

    def _on_request(self, msg, out: Outbox, t_s: float) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = int(msg.mission_type)
        seq = int(msg.seq)
        tr = self.transfer
        if tr is None or tr.direction != "down" or tr.partner != partner:
            if tr is None and mtype in _TYPES:  # PX4 answers a stray request without a list
                items = self.plans.items(mtype)
                if 0 <= seq < len(items):
                    self._send_item(items[seq], mtype, partner, out,
                                    msg.get_type() == "MISSION_REQUEST_INT")
                    return
            out.reply(self._ack(msg, ERROR, mtype))
            return
        items = self.plans.items(mtype)
        if mtype != tr.mission_type or not 0 <= seq < len(items):
            out.reply(self._ack(msg, INVALID_SEQUENCE, mtype))
            self.transfer = None
            return
        tr.last_input_s = t_s
        tr.expected = seq + 1
        self._send_item(items[seq], mtype, partner, out, msg.get_type() == "MISSION_REQUEST_INT")

    def _send_item(self, item: MissionItem, mtype: int, partner: tuple[int, int], out: Outbox,
                   int_mode: bool) -> None:
        current = mtype == MISSION_TYPE_MISSION and item.seq == self.plans.current_seq
        out.reply(item_message(item, partner, current, int_mode))

    def _on_ack(self, msg, out: Outbox, t_s: float) -> None:
        tr = self.transfer
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if tr is not None and tr.partner == partner:
            if tr.direction == "up":
                log.info("mission upload cancelled by the client (ack %d)", msg.type)
            self.transfer = None

    # ---------------------------------------------------------------- clear / current
    def _on_clear(self, msg, out: Outbox, t_s: float) -> None:
        mtype = int(getattr(msg, "mission_type", 0))
        if mtype not in (*_TYPES, MISSION_TYPE_ALL):
            out.reply(self._ack(msg, UNSUPPORTED, mtype))
            return
        if self.transfer is not None:
            out.reply(self._ack(msg, ERROR, mtype))
            return
        for t in (_TYPES if mtype == MISSION_TYPE_ALL else (mtype,)):
            self.plans.clear(t)
        out.reply(self._ack(msg, ACCEPTED, mtype))

    def _on_set_current(self, msg, out: Outbox, t_s: float) -> None:
        if self.transfer is not None:
            log.info("MISSION_SET_CURRENT ignored: transfer in progress")
            return
        try:
            if self._set_current is not None:
                outcome = self._set_current(int(msg.seq))
                if not getattr(outcome, "accepted", True):
                    raise ValueError(getattr(outcome, "text", "rejected"))
            else:
                self.plans.set_current(int(msg.seq))
        except ValueError as e:
            log.info("MISSION_SET_CURRENT: %s", e)
            out.reply(self._ack(msg, ERROR, MISSION_TYPE_MISSION))
            return
        out.broadcast(self.current_message())

    def current_message(self) -> mavlink2.MAVLink_message:
        """MISSION_CURRENT for the mission plan (seq, total)."""
        n = len(self.plans.items(MISSION_TYPE_MISSION))
        return mavlink2.MAVLink_mission_current_message(int(self.plans.current_seq), n, 0, 0)

    def _ack(self, msg, result: int, mtype: int) -> mavlink2.MAVLink_message:
        return mavlink2.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(),
                                                    result, mtype if 0 <= mtype < 256 else 0)


_HANDLERS = {
    "MISSION_COUNT": MissionServer._on_count,
    "MISSION_ITEM_INT": MissionServer._on_item,
    "MISSION_ITEM": MissionServer._on_item,
    "MISSION_REQUEST_LIST": MissionServer._on_request_list,
    "MISSION_REQUEST_INT": MissionServer._on_request,
    "MISSION_REQUEST": MissionServer._on_request,
    "MISSION_ACK": MissionServer._on_ack,
    "MISSION_CLEAR_ALL": MissionServer._on_clear,
    "MISSION_SET_CURRENT": MissionServer._on_set_current,
}
