"""Fly the plan in PX4 Mission mode: upload the ``.plan``, arm, MISSION_START, watch.

The same pre-flight checks as the offboard streamer (:class:`mission.fly.offboard.OffboardFlight`),
then the mission, geofence and rally items of the plan's ``.plan`` (:mod:`mission.export.qgcplan`)
go up with the project's uploader (:class:`mission.fly.mission_client.MissionClient`: checked,
uploaded, downloaded and compared; :mod:`mission.fly.sitesetup`, which OFFBOARD shares for the
fence and rally points), the vehicle is armed (retried while PX4 refuses, e.g. "heading
estimate not stable" for about 15 s after boot, up to :data:`ARM_WINDOW_S`) and started
(MAV_CMD_MISSION_START), and the flight is watched: heartbeat (link loss), mode (leaving Mission
mode while airborne = the pilot or a failsafe: stop, report; RTL after the mission's own final
RETURN_TO_LAUNCH is the plan), MISSION_ITEM_REACHED progress, until the vehicle has landed and
disarmed. A mission that ends hovering is landed with NAV_LAND; a landing PX4 does not confirm
in time is re-commanded once, then reported, never held (:mod:`mission.fly.landingwatch`).
Ctrl-C switches to Hold.

Progress: PX4 runs an item's DO commands in the same step as the waypoint before them and
reports only the latest reached seq per update (small.json: 9 distinct MISSION_ITEM_REACHED
seqs for 22 items), so "items done" is the highest reached seq + 1 (items run in order; our
plans have no DO_JUMP). Photos are what the vehicle reports (:mod:`mission.fly.camerafeed`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import socket
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.core.frames import ned_to_enu
from mission.fly.camerafeed import PhotoLog
from mission.fly.landingwatch import LANDING_PARAMS, LandingStep, LandingWatch
from mission.fly.missioncheck import command_name
from mission.fly.offboard import (
    FlightError,
    FlightRecord,
    FlyConfig,
    OffboardFlight,
    Outcome,
    Progress,
)
from mission.fly.sitesetup import ALL_TYPES, SiteSetup
from mission.fly.vehicle import MODE_HOLD, MODE_LAND, MODE_MISSION, VehicleLink
from mission.mavlink.vocabulary import (
    FlightMode,
    MavCmd,
    MavFrame,
    MavLandedState,
    MissionState,
)
from mission.scenario.model import Scenario

if TYPE_CHECKING:
    from pymavlink.mavutil import mavfile

    from mission.mavlink.flightclock import Clock
    from mission.mavlink.missionitem import MissionItem
    from mission.pipeline.result import PlanResult
    from mission.timing.trajectory import Trajectory

log = logging.getLogger(__name__)
RECEIVE_BUFFER_BYTES = 4 * 1024 * 1024
ARM_WINDOW_S = 40.0
"""How long (flight clock) arming is retried while the vehicle refuses it."""
MISSION_START_WINDOW_S = 5.0
"""PX4's navigator checks an uploaded mission on its own schedule and its commander refuses
MISSION_START until then ("Mission start denied! No valid mission": small.json on PX4 SITL x5,
armed 1.6 s after connecting, once in 9 flights): retried this long (flight clock)."""
MISSION_CHECK_WINDOW_S = 5.0
"""How long (flight clock) to wait for the vehicle to report an uploaded mission ready."""
ARMED_REPORT_S = 3.0
"""How long (flight clock) after an accepted arm command the HEARTBEAT may take to say so."""
MISSED_NEAR_M, MISSED_AWAY_M = 3.0, 3.0
"""A waypoint is missed when the vehicle came within MISSED_NEAR_M of it, then got farther away
than PX4 needs to stop from the speed it passed at (:func:`stopping_distance_m`) plus
MISSED_MARGIN_M, and at least MISSED_AWAY_M, while it is still the current item (PX4 flies on,
the mission does not advance: measured on the substation, through an obstacle)."""
MISSED_MARGIN_M = 1.0
PX4_ACC_HOR_M_S2, PX4_JERK_AUTO_M_S3 = 3.0, 4.0
"""PX4's MPC_ACC_HOR and MPC_JERK_AUTO defaults: its braking in Mission mode when the vehicle
reads no other value (:meth:`MissionFlight._braking`)."""
STALL_MIN_S = 60.0
"""A mission whose current item does not change for max(this, half the planned flight time)
(flight clock) has stalled: Hold and report it."""
_OK_WHILE_FLYING = (MODE_MISSION, MODE_LAND, "TAKEOFF")
_ABOVE_HOME = (MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT)
_BRAKING_PARAMS = ("MPC_ACC_HOR", "MPC_JERK_AUTO")


@dataclass(frozen=True)
class MissionRecord(FlightRecord):
    """A :class:`FlightRecord` plus ``mission``: items done, waypoints, photos reported."""

    mission: dict[str, Any] = field(default_factory=dict)


class MissionFlight(OffboardFlight):
    """Fly ``plan_result.qgc_plan`` in Mission mode (see the module docstring).

    ``trajectory`` is only the reference the report compares against (and the time budget).
    """

    def __init__(self, link: VehicleLink, scenario: Scenario, trajectory: Trajectory,
                 plan_result: PlanResult, clock: Clock, config: FlyConfig | None = None,
                 progress: Progress | None = None):
        super().__init__(link, scenario, trajectory, clock, config, progress)
        if plan_result is None or getattr(plan_result, "qgc_plan", None) is None:
            raise FlightError("--mode mission needs the .plan export (mission.export.qgcplan), "
                                "which this build does not have")
        self.plan_doc = plan_result.qgc_plan
        self.items = self.plan_doc.mission_items()
        self.setup = SiteSetup(self.plan_doc, ALL_TYPES)
        self.photos = PhotoLog()
        self._wp_enu: dict[int, np.ndarray] = {}

    def run(self) -> MissionRecord:
        """Fly (see :meth:`OffboardFlight.run`); the record adds the mission's progress."""
        if getattr(self.link.conn, "message_hooks", None) is not None:
            self.photos.attach(self.link.conn)
        enlarge_receive_buffer(self.link.conn)
        rec = super().run()
        return MissionRecord(**{f.name: getattr(rec, f.name) for f in fields(FlightRecord)},
                             mission=self.mission_summary())

    def mission_summary(self) -> dict[str, Any]:
        """Items and waypoints done, distinct reached seqs, photos (count, source, per POI)."""
        reached = sorted(set(self.link.state.mission_reached))
        done = reached[-1] + 1 if reached else 0
        wps = [k for k, it in enumerate(self.items) if it.command == MavCmd.NAV_WAYPOINT]
        return {"items": len(self.items), "items_done": done,
                "reached_seqs": reached,
                "waypoints": len(wps), "waypoints_done": sum(k < done for k in wps),
                "photo_items": sum(it.command == MavCmd.IMAGE_START_CAPTURE for it in self.items),
                "photos": self.photos.summary(self.scenario)}

    def _fly(self) -> tuple[Outcome, str]:
        items = self.items
        self.photos.target_system = self.link.target_system
        why = self._upload_plan()  # the mission, geofence and rally items (SiteSetup)
        if why is not None:
            return why
        self._wait_mission_accepted(len(items))
        self._set_phase("arm")
        refusal = self._arm()
        if refusal:
            return Outcome.ABORTED, refusal
        if not self._start_mission():
            return Outcome.ABORTED, f"MISSION_START refused ({self.link.state.last_text})"
        if not self._wait(lambda: self.link.state.mode == MODE_MISSION, 3.0):
            return Outcome.ABORTED, f"vehicle not in Mission mode (mode {self.link.state.mode})"
        self._set_phase("mission")
        # read back while the mission runs (:meth:`_braking`, :meth:`_landing_watch`)
        for name in (*_BRAKING_PARAMS, *LANDING_PARAMS):
            self.link.conn.mav.param_request_read_send(
                self.link.target_system, self.link.target_component, name.encode(), -1)
        return self._watch_mission(len(items))

    def _wait_mission_accepted(self, n_items: int) -> bool:
        """Wait up to :data:`MISSION_CHECK_WINDOW_S` (flight clock) until MISSION_CURRENT
        reports the new mission (its ``total``) as ready to start (MISSION_STATE_NOT_STARTED).
        PX4's navigator checks an uploaded mission only once the fence it depends on is loaded
        (0.5 s after the upload on PX4 SITL at 5 x), and its commander refuses MISSION_START
        until then. A vehicle that does not report ``mission_state`` is not waited for."""
        st = self.link.state

        def ready() -> bool:
            return st.mission_total == n_items and st.mission_state == MissionState.NOT_STARTED

        ok = self._wait(lambda: ready() or st.mission_state == 0 and st.mission_total is not None,
                        MISSION_CHECK_WINDOW_S)
        if not ready():
            log.info("mission not reported ready (MISSION_CURRENT total %s, state %s); going on",
                     st.mission_total, st.mission_state)
        return ok

    def _start_mission(self) -> bool:
        """MISSION_START, retried every 0.5 s for :data:`MISSION_START_WINDOW_S` while PX4
        refuses it and the vehicle stays armed; True once accepted."""
        end = self.clock.now_s() + MISSION_START_WINDOW_S
        while True:
            if self._command_wait(MavCmd.MISSION_START, (0, 0)):
                return True
            if self.clock.now_s() >= end or not self.link.state.armed:
                return False
            log.info("MISSION_START refused (%s); retrying", self.link.state.last_text)
            self._wait(lambda: False, 0.5)

    def _arm(self) -> str:
        """Arm, retried every second while refused, for :data:`ARM_WINDOW_S`; "" when armed,
        else the reason (PX4's last STATUSTEXT)."""
        end = self.clock.now_s() + ARM_WINDOW_S
        tries = 0
        while True:
            tries += 1
            if self._command_wait(MavCmd.COMPONENT_ARM_DISARM, (1,)):
                if tries > 1:
                    log.info("armed after %d attempts", tries)
                # the ACK comes before the HEARTBEAT that says armed; MISSION_START's retries
                # stop on a disarmed vehicle, so they must not read the stale one
                self._wait(lambda: self.link.state.armed, ARMED_REPORT_S)
                return ""
            t = self.clock.now_s()
            if t >= end or not self.link.alive(t, self.cfg.link_timeout_s):
                return (f"arming refused ({tries} attempts over {ARM_WINDOW_S:g} s): "
                        f"{self.link.state.last_text or 'no reason given'}")
            log.info("arming refused (%s); retrying", self.link.state.last_text)
            self._wait(lambda: False, 1.0)

    def _watch_mission(self, n_items: int) -> tuple[Outcome, str]:
        st = self.link.state
        t0 = self.clock.now_s()
        self._t0 = t0
        self.link.t_stream_start_s = t0
        # the smooth trajectory's time, or the plan's straight legs at its own speeds (slow legs
        # into POI waypoints), whichever is longer
        budget_s = 3.0 * max(float(self.traj.duration_s), plan_flight_time_s(self.items)) + 60.0
        landing_sent = False
        stall_s = max(STALL_MIN_S, 0.5 * float(self.traj.duration_s))
        cur_seq, cur_since = st.mission_current, t0
        closest = _Pass()
        landing: LandingWatch | None = None
        t = t0
        while True:
            self._report(t, t - t0)
            if not self.link.alive(t, self.cfg.link_timeout_s):
                self._t_end = t
                return Outcome.ABORTED, (
                    f"link lost: no heartbeat for {t - st.last_heartbeat_s:.1f} s at "
                    f"t = {t - t0:.1f} s in Mission mode; the vehicle's failsafe takes over")
            if st.crash_text:
                self._t_end = t
                return Outcome.CRASHED, st.crash_text
            done = bool(st.mission_reached) and max(st.mission_reached) >= n_items - 1
            if not st.armed and (st.landed_state in (None, 1)):
                self._t_end = t
                n_done = max(st.mission_reached) + 1 if st.mission_reached else 0
                if done:
                    return Outcome.COMPLETED, (f"mission flown: {n_items} of {n_items} "
                                               "mission items reached; landed and disarmed")
                return Outcome.ABORTED, (f"disarmed after {n_done} of {n_items} "
                                         "mission items")
            final_rtl = done and self.items[-1].command == MavCmd.NAV_RETURN_TO_LAUNCH
            if st.armed and st.mode not in _OK_WHILE_FLYING and not landing_sent and not (
                    final_rtl and st.mode == "RTL"):
                if done and st.mode == MODE_HOLD:  # the mission ended hovering: land it
                    self._command_wait(MavCmd.NAV_LAND, ())
                    landing_sent = True
                else:
                    self._t_end = t
                    return Outcome.ABORTED, (f"vehicle left Mission mode for {st.mode} at "
                                             f"t = {t - t0:.1f} s (pilot or failsafe); not "
                                             "fighting it")
            seq = _current_item(st.mission_current, st.mission_reached)
            if seq != cur_seq:
                cur_seq, cur_since, closest = seq, t, _Pass()
            landing = self._landing_watch(landing, cur_seq, t)
            if landing is not None:  # PX4 keeps NAV_LAND current until it has landed
                why = self._watch_landing(landing, t)
                if why:
                    self._t_end = t
                    return Outcome.ABORTED, why
            elif st.armed and not done and cur_seq is not None and t - cur_since > stall_s:
                self._t_end = t
                return Outcome.ABORTED, self._stalled(cur_seq, t - cur_since)
            d = self._distance_to_waypoint(cur_seq)
            if d is not None and st.armed and not done:
                if d < closest.distance_m:
                    closest = _Pass(d, st.speed_m_s or 0.0, self._height_over(cur_seq))
                away = max(MISSED_AWAY_M, stopping_distance_m(closest.speed_m_s,
                                                              *self._braking())
                           + MISSED_MARGIN_M)
                if closest.distance_m < MISSED_NEAR_M and d > closest.distance_m + away:
                    self._t_end = t
                    return Outcome.ABORTED, self._stalled(
                        cur_seq, t - cur_since, f"came within {closest.distance_m:.2f} m"
                        f"{closest.height_note()} at {closest.speed_m_s:.1f} m/s, now {d:.2f} m "
                        f"away (PX4 stops within {away - MISSED_MARGIN_M:.1f} m) and still "
                        "its current item")
            if t - t0 > budget_s:
                self._t_end = t
                return Outcome.ABORTED, f"mission not finished after {budget_s:.0f} s"
            self.clock.sleep_until(t + 0.05)
            t = self.clock.now_s()
            self.link.pump(t)

    def _distance_to_waypoint(self, seq: int | None) -> float | None:
        """Horizontal distance [m] from the vehicle to mission item ``seq`` if it is a
        NAV_WAYPOINT and a position is known, else None."""
        pos = self.link.state.pos_ned_m
        if seq is None or pos is None or not 0 <= seq < len(self.items) \
                or self.items[seq].command != MavCmd.NAV_WAYPOINT:
            return None
        if seq not in self._wp_enu:
            it = self.items[seq]
            self._wp_enu[seq] = np.asarray(self.scenario.origin.to_enu(it.x * 1e-7, it.y * 1e-7),
                                           dtype=float)[:2]
        here = ned_to_enu(np.asarray(pos, dtype=float) - self.offset_ned_m)[:2]
        return float(np.hypot(*(here - self._wp_enu[seq])))

    def _landing_watch(self, watch: LandingWatch | None, seq: int | None,
                       t: float) -> LandingWatch | None:
        """The landing being watched at ``t``: the vehicle armed with NAV_LAND its current item,
        in Land mode, or reporting MAV_LANDED_STATE_LANDING (PX4: its land setpoint, also in
        RTL's final descent), begun now if it was not already; else None."""
        st = self.link.state
        is_land = seq is not None and 0 <= seq < len(self.items) \
            and self.items[seq].command == MavCmd.NAV_LAND
        if not st.armed or not (is_land or st.mode == MODE_LAND
                                or st.landed_state == MavLandedState.LANDING):
            return None
        if watch is None:
            pv = self.link.param_values
            watch = LandingWatch(t, max(0.0, self._height_above_home() or 0.0),
                                 pv.get("MPC_LAND_SPEED", 0.0), pv.get("MPC_LAND_CRWL", 0.0))
            log.info("landing from %.1f m above home: overdue after %.0f s", watch.height_m,
                     watch.due_s() - t)
        return watch

    def _watch_landing(self, watch: LandingWatch, t: float) -> str:
        """Re-command an overdue landing once (NAV_LAND); "" or, when it is overdue again and
        its descent has stalled (or it outlasted the watch's bound), the reason to stop watching
        (the vehicle is left landing, never held)."""
        watch.observe(t, self._height_above_home())
        step = watch.step(t)
        if step is LandingStep.RESEND:
            self._command_wait(MavCmd.NAV_LAND, ())
            watch.resent(t, self._height_above_home())
        elif step is LandingStep.GIVE_UP:
            self._set_phase("landing not detected")
            st = self.link.state
            return watch.reason(t, self._height_above_home(), st.landed_state, st.mode)
        return ""

    def _height_above_home(self) -> float | None:
        """The vehicle's height [m] above its current home (PX4's estimates), None: unknown."""
        st = self.link.state
        if st.pos_ned_m is None or st.home is None:
            return None
        return float(st.home.local_ned_m[2] - st.pos_ned_m[2])

    def _height_over(self, seq: int) -> float | None:
        """How far [m] the vehicle is above item ``seq``'s height (frame 3: above the vehicle's
        current home, which PX4 moves in flight), or None when unknown."""
        it = self.items[seq]
        above = self._height_above_home()
        if above is None or it.frame not in _ABOVE_HOME:
            return None
        return above - it.z

    def _braking(self) -> tuple[float, float]:
        """The vehicle's MPC_ACC_HOR and MPC_JERK_AUTO when it has reported them (PARAM_VALUE,
        asked for at the start of the mission), else PX4's defaults."""
        pv = self.link.param_values
        acc = pv.get("MPC_ACC_HOR", PX4_ACC_HOR_M_S2)
        jerk = pv.get("MPC_JERK_AUTO", PX4_JERK_AUTO_M_S3)
        return (acc if acc > 0 else PX4_ACC_HOR_M_S2, jerk if jerk > 0 else PX4_JERK_AUTO_M_S3)

    def _stalled(self, seq: int, for_s: float, how: str = "") -> str:
        """Hold the vehicle that stopped advancing; the reason names the item."""
        it = self.items[seq] if 0 <= seq < len(self.items) else None
        radius = it is not None and it.command == MavCmd.NAV_WAYPOINT
        what = (f"item {seq} ({command_name(it.command)}"
                + (f", acceptance radius {it.param2:g} m" if radius else "")
                + ")") if it is not None else f"item {seq}"
        self._set_phase("hold")
        self._command_wait(MavCmd.DO_SET_MODE, FlightMode.HOLD.do_set_mode_params())
        held = self._wait(lambda: self.link.state.mode == MODE_HOLD, self.cfg.command_timeout_s)
        why = how or f"no progress for {for_s:.0f} s"
        mode = "vehicle in Hold" if held else f"Hold not confirmed, mode {self.link.state.mode}"
        return (f"mission stalled at {what}: {why} ({mode}); PX4 counts a waypoint reached "
                "only within its acceptance radius")

    def tracking_error_m(self, tau: float) -> float | None:
        """Not time-synchronised in Mission mode (PX4 times the path): no tracking abort."""
        return None


@dataclass(frozen=True)
class _Pass:
    """The vehicle's closest approach [m] to the current waypoint so far, its speed [m/s]
    there, and how far above the waypoint's height it was (None: unknown)."""

    distance_m: float = math.inf
    speed_m_s: float = 0.0
    height_over_m: float | None = None

    def height_note(self) -> str:
        h = self.height_over_m
        if h is None:
            return ""
        return f" horizontally, {abs(h):.2f} m {'above' if h >= 0 else 'below'} its height,"


def stopping_distance_m(speed_m_s: float, acc_m_s2: float, jerk_m_s3: float) -> float:
    """How far [m] a jerk-limited stop from ``speed_m_s`` runs (deceleration ramped up at
    ``jerk_m_s3`` to ``acc_m_s2``): v^2 / 2a + v a / 2j, as PX4 brakes when a waypoint it was
    flying through is not accepted (from 3.47 m/s with its defaults 3.3 m; measured on SITL:
    stopped 2.6-2.9 m past the closest point)."""
    v = max(0.0, float(speed_m_s))
    return v * v / (2.0 * acc_m_s2) + v * acc_m_s2 / (2.0 * jerk_m_s3)


def _current_item(current: int | None, reached: list[int]) -> int | None:
    """The item the vehicle is flying to: MISSION_CURRENT, or the one after the latest
    MISSION_ITEM_REACHED when that is newer (PX4 sends ITEM_REACHED at once but MISSION_CURRENT
    at 1 Hz: measured on PX4 SITL, the current item lagged the reached one by 0.94 s, and at
    2.5 m/s the vehicle was 3.2 m past a waypoint PX4 had already accepted)."""
    if current is None or not reached:
        return current
    return max(current, max(reached) + 1)


def enlarge_receive_buffer(conn: mavfile, size: int = RECEIVE_BUFFER_BYTES) -> int:
    """Ask for a ``size``-byte UDP receive buffer on ``conn``'s socket; returns what the
    kernel granted (0 without a socket). PX4 SITL at speed factor 5 sends ~2,500 messages/s on
    its API link; the default buffer (212 kB, ~250 small datagrams) overflowed whenever this
    process was starved for ~0.1 s on a busy machine: 4.6 % of PX4's packets lost in one
    small.json flight, among them a CAMERA_TRIGGER / CAMERA_IMAGE_CAPTURED pair."""
    sock = getattr(conn, "port", None)
    if not isinstance(sock, socket.socket) or sock.type != socket.SOCK_DGRAM:
        return 0
    with contextlib.suppress(OSError):
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, int(size))
    granted = sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
    log.debug("UDP receive buffer %d bytes", granted)
    return int(granted)


__all__ = ["ARM_WINDOW_S", "MissionFlight", "MissionRecord"]


def plan_flight_time_s(items: Sequence[MissionItem]) -> float:
    """Straight-leg flight time [s] of a mission's NAV_WAYPOINTs at its DO_CHANGE_SPEED ground
    speeds (from its first waypoint on; flat-earth distances, fine for a site's extent)."""
    speed, t, prev = math.inf, 0.0, None
    for it in items:
        if it.command == MavCmd.DO_CHANGE_SPEED and it.param2 > 0:
            speed = float(it.param2)
        elif it.command == MavCmd.NAV_WAYPOINT:
            lat, lon = it.x * 1e-7, it.y * 1e-7
            if prev is not None and math.isfinite(speed):
                dn = math.radians(lat - prev[0]) * 6_371_000.0
                de = math.radians(lon - prev[1]) * 6_371_000.0 * math.cos(math.radians(lat))
                t += math.hypot(dn, de) / speed
            prev = (lat, lon)
    return t
