"""The MAVLink mission protocol, ground-station side: upload, download, clear, start.

Follows the MAVLink devguide ``services/mission.md``: upload MISSION_COUNT -> the vehicle's
MISSION_REQUEST_INT (or legacy MISSION_REQUEST) per item -> MISSION_ITEM_INT -> MISSION_ACK;
download MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT per item -> MISSION_ITEM_INT
-> our MISSION_ACK; clear MISSION_CLEAR_ALL -> MISSION_ACK; for ``mission_type`` 0 (mission),
1 (fence) and 2 (rally). Timeouts and retries from the spec's numbers (1.5 s per step, 5
retries, 250 ms for items): a step without progress fails after ``(retries + 1) * timeout_s``
(9 s), and within it the pending message (MISSION_COUNT, the last uploaded item, MISSION_REQUEST_
LIST, an item request, MISSION_CLEAR_ALL) is re-sent every ``item_timeout_s`` (0.25 s), so heavy
packet loss slows a transfer instead of failing it.
Errors are :class:`~mission.core.errors.LinkError` naming the step or item and the
MAV_MISSION_RESULT. The connection is any ``mavutil`` connection
(``mission.mavlink.link.open_link``), so the same client talks to PX4, to simlink or to a test
responder. Every timeout runs on the injected :class:`~mission.mavlink.flightclock.Clock`
(default the wall clock); command, frame and result numbers come from
:mod:`mission.mavlink.vocabulary`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

from mission.core.errors import LinkError
from mission.fly.missioncheck import check_items, check_plan
from mission.fly.missioncompare import Mismatch, compare  # noqa: F401 - re-exported
from mission.mavlink.flightclock import Clock, WallClock
from mission.mavlink.link import send_heartbeat
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import (
    MavCmd,
    MavComponent,
    MavFrame,
    MavMissionResult,
    MavMissionType,
    MavResult,
    mav_mission_result_name,
    mav_result_name,
)

if TYPE_CHECKING:
    from pymavlink.dialects.v20.common import MAVLink, MAVLink_message
    from pymavlink.mavutil import mavfile

log = logging.getLogger(__name__)

TIMEOUT_S = 1.5
ITEM_TIMEOUT_S = 0.25
RETRIES = 5
TYPE_NAMES = {int(t): t.name.lower() for t in MavMissionType if t != MavMissionType.ALL}
MAV_MISSION_NO_SPACE = MavMissionResult.NO_SPACE
MAV_MISSION_OPERATION_CANCELLED = MavMissionResult.OPERATION_CANCELLED

# Global frames of MISSION_ITEM(_INT); the legacy float item has no *_INT frame.
_GLOBAL_FRAMES = frozenset((MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_INT,
                            MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT,
                            MavFrame.GLOBAL_TERRAIN_ALT_INT))
_LEGACY_FRAME = {MavFrame.GLOBAL_INT: MavFrame.GLOBAL,
                 MavFrame.GLOBAL_RELATIVE_ALT_INT: MavFrame.GLOBAL_RELATIVE_ALT,
                 MavFrame.GLOBAL_TERRAIN_ALT_INT: MavFrame.GLOBAL_TERRAIN_ALT}


def result_name(code: int) -> str:
    """MAV_MISSION_RESULT name for ``code``."""
    return mav_mission_result_name(code)


class MissionClient:
    """Mission protocol client over a ``mavutil`` connection.

    Parameters
    ----------
    conn : a connection with ``target_system`` set (``open_link`` waits for the heartbeat).
    target_system, target_component : the vehicle (default: from ``conn``; component 1).
    timeout_s, item_timeout_s, retries : the protocol timers (spec defaults), in ``clock``
        seconds.
    clock : every timeout and the 1 Hz GCS heartbeat run on it (default the wall clock).
    """

    def __init__(self, conn: mavfile, target_system: int | None = None,
                 target_component: int = MavComponent.AUTOPILOT1,
                 *, timeout_s: float = TIMEOUT_S, item_timeout_s: float = ITEM_TIMEOUT_S,
                 retries: int = RETRIES, clock: Clock | None = None):
        self.conn = conn
        self.target_system = int(target_system if target_system is not None
                                 else getattr(conn, "target_system", 1) or 1)
        self.target_component = int(target_component)
        if not (timeout_s > 0 and item_timeout_s > 0 and retries >= 0):
            raise LinkError(f"timeout_s = {timeout_s}, item_timeout_s = {item_timeout_s}, "
                            f"retries = {retries}: timeouts must be > 0, retries >= 0")
        self.timeout_s = float(timeout_s)
        self.item_timeout_s = float(item_timeout_s)
        self.retries = int(retries)
        self.clock: Clock = clock if clock is not None else WallClock()
        self._last_hb = -math.inf

    # ------------------------------------------------------------------ plumbing
    @property
    def _mav(self) -> MAVLink:
        return self.conn.mav

    def _recv(self, types: Sequence[str], timeout_s: float, mission_type: int | None = None
              ) -> MAVLink_message | None:
        """The next message of ``types`` from the vehicle (and of ``mission_type``), or None."""
        deadline = self.clock.now_s() + timeout_s
        while True:
            now = self.clock.now_s()
            if now - self._last_hb >= 1.0:
                send_heartbeat(self.conn)
                self._last_hb = now
            left = deadline - now
            if left <= 0:
                return None
            msg = self.conn.recv_match(type=list(types), blocking=True, timeout=min(left, 0.1))
            if msg is None or msg.get_srcSystem() != self.target_system:
                continue
            if (mission_type is not None and hasattr(msg, "mission_type")
                    and int(msg.mission_type) != mission_type):
                continue
            if hasattr(msg, "target_system") and msg.target_system not in (
                    0, self.conn.mav.srcSystem):
                continue
            return msg

    def _what(self, mission_type: int) -> str:
        return f"{TYPE_NAMES.get(mission_type, mission_type)} (mission_type {mission_type})"

    # ------------------------------------------------------------------ upload
    def upload(self, items: Sequence[MissionItem], mission_type: int = MavMissionType.MISSION, *,
               check: bool = True) -> None:
        """Upload ``items`` (seq 0..n-1) as the plan of ``mission_type``.

        Every item is checked first (:func:`mission.fly.missioncheck.check_items`; ``check=False``
        skips that, for tests of the cancel path). Once MISSION_COUNT is out, any failure of
        ours (a timeout, an item that cannot be packed, Ctrl-C) cancels the vehicle's transfer
        with MISSION_ACK(MAV_MISSION_OPERATION_CANCELLED) before the error propagates.

        Raises
        ------
        MissionItemError : an item that must not be sent (nothing was sent).
        LinkError : the vehicle rejected the plan (names the item last requested and the
            MAV_MISSION_RESULT), or stopped answering (names what we were waiting for).
        """
        items = [replace(it, seq=k, mission_type=mission_type) for k, it in enumerate(items)]
        if check:
            check_items(items, mission_type)
        try:
            self._upload(items, mission_type)
        except MissionNackError:
            raise
        except BaseException:
            self.cancel(mission_type)
            raise

    def _upload(self, items: list[MissionItem], mission_type: int) -> None:
        what = self._what(mission_type)
        n = len(items)
        ts, tc = self.target_system, self.target_component
        requested: int | None = None
        budget_s = (self.retries + 1) * self.timeout_s
        progress_t = self.clock.now_s()
        log.info("uploading %d %s items", n, TYPE_NAMES.get(mission_type, mission_type))
        self._mav.mission_count_send(ts, tc, n, mission_type)
        while True:
            msg = self._recv(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"),
                             self.item_timeout_s, mission_type)
            if msg is None:
                if self.clock.now_s() - progress_t >= budget_s:
                    step = (f"MISSION_REQUEST for item 0 after MISSION_COUNT ({n})"
                            if requested is None else
                            f"the next request or MISSION_ACK after item {requested}")
                    raise LinkError(f"{what} upload: timeout: no answer waiting for {step} "
                                    f"within {budget_s:g} s ({self.retries} retries of "
                                    f"{self.timeout_s:g} s)")
                if requested is None:
                    self._mav.mission_count_send(ts, tc, n, mission_type)
                else:
                    self._send_item(items[requested], msg_int=True)
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type == MavMissionResult.ACCEPTED:
                    if n and requested != n - 1:
                        continue  # an ACK of an older transfer: keep waiting
                    log.info("%s upload accepted (%d items)", what, n)
                    return
                where = ("MISSION_COUNT" if requested is None else
                         f"item {requested} ({_describe(items[requested])})")
                raise MissionNackError(f"{what} upload rejected at {where}: "
                                       f"{result_name(msg.type)} ({msg.type})", mission_type,
                                       int(msg.type))
            seq = int(msg.seq)
            if not 0 <= seq < n:
                raise LinkError(f"{what} upload: the vehicle requested item {seq}, "
                                f"but there are only {n}")
            if requested is None or seq > requested:
                progress_t = self.clock.now_s()
            requested = seq
            self._send_item(items[seq], msg_int=msg.get_type() == "MISSION_REQUEST_INT")

    def cancel(self, mission_type: int = MavMissionType.MISSION) -> None:
        """MISSION_ACK(MAV_MISSION_OPERATION_CANCELLED): end the vehicle's transfer of
        ``mission_type`` (an upload or a download in progress); best effort, never raises."""
        try:
            self._mav.mission_ack_send(self.target_system, self.target_component,
                                       MAV_MISSION_OPERATION_CANCELLED, mission_type)
            log.info("%s transfer cancelled (MISSION_ACK OPERATION_CANCELLED)",
                     self._what(mission_type))
        except Exception as e:  # noqa: BLE001 - the original error matters more
            log.warning("could not cancel the %s transfer: %s", self._what(mission_type), e)

    def _send_item(self, it: MissionItem, *, msg_int: bool) -> None:
        ts, tc = self.target_system, self.target_component
        if msg_int:
            self._mav.mission_item_int_send(ts, tc, it.seq, it.frame, it.command, it.current,
                                            it.autocontinue, it.param1, it.param2, it.param3,
                                            it.param4, it.x, it.y, it.z, it.mission_type)
        else:  # legacy float item: degrees for the global frames
            glob = it.frame in _GLOBAL_FRAMES
            sc = 1e-7 if glob else 1e-4
            frame = int(_LEGACY_FRAME.get(it.frame, it.frame))
            self._mav.mission_item_send(ts, tc, it.seq, frame, it.command, it.current,
                                        it.autocontinue, it.param1, it.param2, it.param3,
                                        it.param4, it.x * sc, it.y * sc, it.z, it.mission_type)

    # ------------------------------------------------------------------ download
    def download(self, mission_type: int = MavMissionType.MISSION) -> list[MissionItem]:
        """Download the plan of ``mission_type``; LinkError on a timeout or a NACK.

        A failure of ours half-way (timeout, Ctrl-C) cancels the vehicle's transfer."""
        try:
            return self._download(mission_type)
        except MissionNackError:
            raise
        except BaseException:
            self.cancel(mission_type)
            raise

    def _download(self, mission_type: int) -> list[MissionItem]:
        what = self._what(mission_type)
        ts, tc = self.target_system, self.target_component
        budget_s = (self.retries + 1) * self.timeout_s
        t0 = self.clock.now_s()
        count_msg = None
        while count_msg is None and self.clock.now_s() - t0 < budget_s:
            self._mav.mission_request_list_send(ts, tc, mission_type)
            count_msg = self._recv(("MISSION_COUNT", "MISSION_ACK"), self.item_timeout_s,
                                   mission_type)
            if count_msg is not None and count_msg.get_type() == "MISSION_ACK" and \
                    count_msg.type == MavMissionResult.ACCEPTED:
                count_msg = None  # a late ACK of our upload (PX4 re-acks a repeated item)
        if count_msg is None:
            raise LinkError(f"{what} download: timeout: no MISSION_COUNT after "
                            f"MISSION_REQUEST_LIST within {budget_s:g} s ({self.retries} "
                            f"retries of {self.timeout_s:g} s)")
        if count_msg.get_type() == "MISSION_ACK":
            raise MissionNackError(f"{what} download rejected at MISSION_REQUEST_LIST: "
                                   f"{result_name(count_msg.type)} ({count_msg.type})",
                                   mission_type, int(count_msg.type))
        n = int(count_msg.count)
        out: list[MissionItem] = []
        for seq in range(n):
            got = None
            t0 = self.clock.now_s()
            while got is None and self.clock.now_s() - t0 < budget_s:
                self._mav.mission_request_int_send(ts, tc, seq, mission_type)
                deadline = self.clock.now_s() + self.item_timeout_s
                while got is None and self.clock.now_s() < deadline:
                    msg = self._recv(("MISSION_ITEM_INT", "MISSION_ACK"),
                                     deadline - self.clock.now_s(), mission_type)
                    if msg is None:
                        break
                    if msg.get_type() == "MISSION_ACK":
                        if msg.type == MavMissionResult.ACCEPTED:
                            continue  # a late ACK of an upload, not an answer to this
                        raise MissionNackError(f"{what} download rejected at item {seq}: "
                                               f"{result_name(msg.type)} ({msg.type})",
                                               mission_type, int(msg.type))
                    if int(msg.seq) == seq:
                        got = msg
            if got is None:
                raise LinkError(f"{what} download: timeout: no MISSION_ITEM_INT for item {seq} "
                                f"of {n} within {budget_s:g} s (re-requested every "
                                f"{self.item_timeout_s:g} s)")
            out.append(_item_from_int(got, mission_type))
        self._mav.mission_ack_send(ts, tc, MavMissionResult.ACCEPTED, mission_type)
        log.info("%s download: %d items", what, n)
        return out

    # ------------------------------------------------------------------ clear / compare
    def clear(self, mission_type: int = MavMissionType.MISSION) -> None:
        """MISSION_CLEAR_ALL for ``mission_type`` (255: all); LinkError on NACK or timeout."""
        what = self._what(mission_type)
        ts, tc = self.target_system, self.target_component
        budget_s = (self.retries + 1) * self.timeout_s
        t0 = self.clock.now_s()
        while self.clock.now_s() - t0 < budget_s:
            self._mav.mission_clear_all_send(ts, tc, mission_type)
            msg = self._recv(("MISSION_ACK",), self.item_timeout_s, mission_type)
            if msg is None:
                continue
            if msg.type != MavMissionResult.ACCEPTED:
                raise LinkError(f"{what} clear rejected: {result_name(msg.type)} ({msg.type})")
            return
        raise LinkError(f"{what} clear: timeout: no MISSION_ACK after MISSION_CLEAR_ALL "
                        f"within {budget_s:g} s")

    def upload_and_verify(self, plans: dict[int, Sequence[MissionItem]]) -> None:
        """Upload each mission_type's items, download them back, compare item by item.

        Raises
        ------
        LinkError : on a protocol failure, or naming the first items that differ.
        """
        check_plan(plans)  # every type before anything is sent
        for mtype in sorted(plans):
            self.upload(plans[mtype], mtype, check=False)
        for mtype in sorted(plans):
            bad = compare(plans[mtype], self.download(mtype), mtype)
            if bad:
                raise LinkError(f"{self._what(mtype)}: the downloaded plan differs from the "
                                f"upload in {len(bad)} items; first: {bad[0]}")

    # ------------------------------------------------------------------ commands
    def command(self, command: int, params: Sequence[float] = (), *, what: str = "") -> int:
        """COMMAND_LONG with retries (confirmation counts up); returns MAV_RESULT or raises."""
        p = [float(v) for v in params] + [0.0] * (7 - len(params))
        name = what or f"command {command}"
        for confirmation in range(self.retries + 1):
            self._mav.command_long_send(self.target_system, self.target_component, command,
                                        confirmation, *p)
            deadline = self.clock.now_s() + self.timeout_s
            while self.clock.now_s() < deadline:
                ack = self._recv(("COMMAND_ACK",), deadline - self.clock.now_s())
                if ack is None or ack.command != command:
                    continue
                if ack.result == MavResult.IN_PROGRESS:
                    deadline = self.clock.now_s() + self.timeout_s
                    continue
                if ack.result != MavResult.ACCEPTED:
                    raise LinkError(f"{name} rejected: MAV_RESULT_"
                                    f"{mav_result_name(ack.result)}")
                return int(ack.result)
        raise LinkError(f"{name}: timeout: no COMMAND_ACK ({self.retries} retries of "
                        f"{self.timeout_s:g} s)")

    def start_mission(self, *, arm: bool = True, first: int = 0, last: int = 0) -> None:
        """Arm (unless ``arm`` is False) and send MAV_CMD_MISSION_START(first, last)."""
        if arm:
            self.command(MavCmd.COMPONENT_ARM_DISARM, (1.0,),
                         what=f"arm (MAV_CMD {int(MavCmd.COMPONENT_ARM_DISARM)})")
        self.command(MavCmd.MISSION_START, (float(first), float(last)),
                     what=f"MAV_CMD_MISSION_START ({int(MavCmd.MISSION_START)})")
        log.info("mission started")


class MissionNackError(LinkError):
    """The vehicle refused (a MISSION_ACK with an error): it closed the transfer itself, so
    there is nothing of ours to cancel. ``mission_type`` and ``result`` (MAV_MISSION_RESULT)."""

    def __init__(self, message: str, mission_type: int = MavMissionType.MISSION,
                 result: int = MavMissionResult.ERROR):
        super().__init__(message)
        self.mission_type = int(mission_type)
        self.result = int(result)


def _item_from_int(msg: MAVLink_message, mission_type: int) -> MissionItem:
    return MissionItem(seq=int(msg.seq), frame=int(msg.frame), command=int(msg.command),
                       param1=float(msg.param1), param2=float(msg.param2),
                       param3=float(msg.param3), param4=float(msg.param4), x=int(msg.x),
                       y=int(msg.y), z=float(msg.z), current=int(msg.current),
                       autocontinue=int(msg.autocontinue), mission_type=mission_type)


def _describe(it: MissionItem) -> str:
    pos = "" if it.frame == MavFrame.MISSION else (f" at {it.x * 1e-7:.7f}, {it.y * 1e-7:.7f}, "
                                     f"{it.z:g} m")
    return f"command {it.command}, frame {it.frame}{pos}"
