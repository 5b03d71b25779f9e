"""AUTO.MISSION: fly the stored mission item by item, as PX4's navigator does for a multicopter.

Supported items (what smoothcover's ``.plan`` export writes): NAV_TAKEOFF 22, NAV_WAYPOINT 16
(param1 hold s, param2 acceptance radius m, 0 → NAV_ACC_RAD; param4 yaw deg, NaN = free),
DO_SET_ROI_LOCATION 195 / DO_SET_ROI_NONE 197 (yaw towards the ROI), IMAGE_START_CAPTURE 2000 (a
:class:`~simlink.autopilot.events.Photo`), IMAGE_STOP_CAPTURE 2001 (no-op), DO_CHANGE_SPEED 178,
NAV_LAND 21 and NAV_RETURN_TO_LAUNCH 20 (switches to RTL), NAV_LOITER_TIME 19 (a waypoint with a
hold), NAV_DELAY 93, DO_JUMP 177, DO_SET_CAM_TRIGG_DIST 206 (:mod:`simlink.autopilot.camera`),
and the camera / gimbal / mount items PX4's navigator passes over (``PASS_OVER_COMMANDS``).
Positions in the global frames
0/3/5/6/10/11 (terrain frames as relative: the ground is flat). Anything else stops the mission
with a STATUSTEXT and switches to Hold; so does a mission that cannot be flown at all
(:mod:`simlink.autopilot.feasibility`: the autopilot refuses to start one, this catches one
uploaded in flight).

Motion: legs between waypoints with velocity feed-forward at the mission speed
(:mod:`simlink.autopilot.motion`), carrying a corner speed through a waypoint when the next item
is another waypoint. A waypoint counts as reached when its leg's setpoint has arrived and the
vehicle is within the acceptance radius horizontally and NAV_MC_ALT_RAD vertically (until then
the setpoint waits at the waypoint). Every item, DO items included, gets a MISSION_ITEM_REACHED,
so MAVSDK's progress reaches n/n. On the ground, a mission without a first takeoff item climbs
vertically to max(first item height, MIS_TAKEOFF_ALT) first.
"""

from __future__ import annotations

import logging
import math

import numpy as np
from numpy.typing import NDArray

from mission.core.frames import enu_to_ned
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavCmd, MavFrame, MavSeverity, MissionState
from simlink.autopilot.events import ItemReached, StatusText
from simlink.autopilot.feasibility import mission_problem
from simlink.autopilot.follower import PathFollower
from simlink.autopilot.modes import (
    PHASE_AIR,
    PHASE_GROUND,
    PHASE_LANDING,
    PHASE_TAKEOFF,
    Behaviour,
    Guidance,
    Land,
    NavContext,
    VehicleView,
)
from simlink.autopilot.motion import Brake, Leg, MotionSample, leg_between
from simlink.autopilot.px4_modes import FlightMode
from simlink.errors import SimlinkError

log = logging.getLogger(__name__)

MAV_CMD_NAV_WAYPOINT = int(MavCmd.NAV_WAYPOINT)
MAV_CMD_NAV_LOITER_TIME = int(MavCmd.NAV_LOITER_TIME)
MAV_CMD_NAV_DELAY = int(MavCmd.NAV_DELAY)
MAV_CMD_DO_JUMP = int(MavCmd.DO_JUMP)
MAV_CMD_NAV_RETURN_TO_LAUNCH = int(MavCmd.NAV_RETURN_TO_LAUNCH)
MAV_CMD_NAV_LAND = int(MavCmd.NAV_LAND)
MAV_CMD_NAV_TAKEOFF = int(MavCmd.NAV_TAKEOFF)
MAV_CMD_DO_CHANGE_SPEED = int(MavCmd.DO_CHANGE_SPEED)
MAV_CMD_DO_SET_ROI_LOCATION = int(MavCmd.DO_SET_ROI_LOCATION)
MAV_CMD_DO_SET_ROI_NONE = int(MavCmd.DO_SET_ROI_NONE)
MAV_CMD_IMAGE_START_CAPTURE = int(MavCmd.IMAGE_START_CAPTURE)
MAV_CMD_IMAGE_STOP_CAPTURE = int(MavCmd.IMAGE_STOP_CAPTURE)
MAV_CMD_DO_SET_CAM_TRIGG_DIST = int(MavCmd.DO_SET_CAM_TRIGG_DIST)
#: passed over at once, as PX4's navigator does (it forwards them to the camera / gimbal, which
#: simlink does not simulate).
PASS_OVER_COMMANDS = frozenset(int(c) for c in (
    MavCmd.DO_LAND_START, MavCmd.DO_DIGICAM_CONTROL, MavCmd.DO_MOUNT_CONFIGURE,
    MavCmd.DO_MOUNT_CONTROL, MavCmd.DO_SET_CAM_TRIGG_INTERVAL, MavCmd.SET_CAMERA_MODE,
    MavCmd.SET_CAMERA_ZOOM, MavCmd.SET_CAMERA_FOCUS, MavCmd.DO_GIMBAL_MANAGER_PITCHYAW,
    MavCmd.DO_GIMBAL_MANAGER_CONFIGURE, MavCmd.DO_TRIGGER_CONTROL, MavCmd.VIDEO_START_CAPTURE,
    MavCmd.VIDEO_STOP_CAPTURE))

NAV_COMMANDS = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_LAND,
                          MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_DELAY})
DO_COMMANDS = frozenset({MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_DO_SET_ROI_LOCATION,
                         MAV_CMD_DO_SET_ROI_NONE, MAV_CMD_IMAGE_START_CAPTURE,
                         MAV_CMD_IMAGE_STOP_CAPTURE, MAV_CMD_DO_SET_CAM_TRIGG_DIST,
                         MAV_CMD_DO_JUMP}) | PASS_OVER_COMMANDS
SUPPORTED_COMMANDS = NAV_COMMANDS | DO_COMMANDS
#: items flown like a waypoint (a position to reach, then a hold time in param1)
WAYPOINT_LIKE = frozenset({MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_TIME})

FRAMES_AMSL = frozenset(int(f) for f in (MavFrame.GLOBAL, MavFrame.GLOBAL_INT))
FRAMES_RELATIVE = frozenset(int(f) for f in (  # terrain frames as relative: the ground is flat
    MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT, MavFrame.GLOBAL_TERRAIN_ALT,
    MavFrame.GLOBAL_TERRAIN_ALT_INT))

#: Entering MISSION faster than this (m/s), the vehicle brakes to a stop before the first item.
BRAKE_FIRST_M_S = 0.5
#: The largest instant change of the setpoint velocity accepted at a waypoint corner.
CORNER_DV_M_S = 0.5
#: How far (waypoints, metres) the pass-through speed looks ahead; it can stop at the last one.
LOOKAHEAD = 64
LOOKAHEAD_M = 40.0


class UnsupportedItemError(SimlinkError, ValueError):
    """The current mission item cannot be flown (the message becomes the STATUSTEXT)."""


def item_position_ned(ctx: NavContext, item: MissionItem, view: VehicleView
                      ) -> NDArray[np.float64]:
    """Local NED position (3,) of a positional mission item.

    lat = lon = 0 means "here" (the vehicle's north/east); a NaN altitude keeps the current one.

    Raises
    ------
    UnsupportedItemError
        If the item's frame is not a global frame.
    """
    if item.frame in FRAMES_AMSL:
        z = ctx.origin.alt_amsl_m - item.z
    elif item.frame in FRAMES_RELATIVE:
        z = ctx.ground_z_ned_m - item.z
    else:
        raise UnsupportedItemError(f"item {item.seq}: frame {item.frame} unsupported")
    if not math.isfinite(z):
        z = float(view.pos_ned_m[2])
    if item.x == 0 and item.y == 0:
        north, east = float(view.pos_ned_m[0]), float(view.pos_ned_m[1])
    else:
        ned = enu_to_ned(ctx.origin.to_enu(item.x * 1e-7, item.y * 1e-7))
        north, east = float(ned[0]), float(ned[1])
    return np.array([north, east, z])


class MissionExecutor(Behaviour):
    """Flies ``ctx.missions`` from its current item; one instance per entry into MISSION mode."""

    mode = FlightMode.MISSION

    def __init__(self, ctx: NavContext, view: VehicleView):
        self.ctx = ctx
        store = ctx.missions
        if ctx.mission_state == MissionState.COMPLETE and store.count():
            if ctx.completed_at == (store.mission_id, store.current_seq):
                store.set_current(0)
                ctx.note_current()
            ctx.mission_state = MissionState.NOT_STARTED
        self.roi_ned_m: NDArray[np.float64] | None = None
        self._last = MotionSample.still(view.pos_ned_m)
        # entered while moving (from Offboard, say): brake first, as Hold does
        self._brake: Brake | None = None
        if not view.landed and float(np.linalg.norm(view.vel_ned_m_s)) > BRAKE_FIRST_M_S:
            self._brake = Brake(view.pos_ned_m, view.vel_ned_m_s, view.t_s, ctx.limits)
        self._load(view)

    # -- state --------------------------------------------------------------------------------
    @property
    def cruise_xy_m_s(self) -> float | None:
        """The navigator's cruising speed (DO_CHANGE_SPEED item or command), None: default."""
        return self.ctx.cruise_xy_m_s

    def _load(self, view: VehicleView) -> None:
        self._jumps: dict[int, int] = {}      # DO_JUMP seq -> jumps done
        store = self.ctx.missions
        self.items = store.items()
        self.mission_id = store.mission_id
        self._problem = mission_problem(self.items, self.ctx.params.get("GF_MAX_VER_DIST"),
                                        self.ctx.fence, self.ctx.origin)
        self.seq = store.current_seq
        self._reset_item(view, carry=False)

    def _reset_item(self, view: VehicleView, carry: bool) -> None:
        """Forget the item being flown; ``carry`` keeps the path follower running through."""
        self._leg: Leg | None = None          # takeoff climb / land approach
        self._item_started = False
        self._hold_until: float | None = None
        self._land: Land | None = None
        self._climbing = False
        self._provisional = False
        if not carry:
            self._follower: PathFollower | None = None
            if not view.landed:
                self._last = MotionSample(self._last.pos_ned_m, np.zeros(3), np.zeros(3))

    @property
    def finished(self) -> bool:
        return self.ctx.mission_state == MissionState.COMPLETE

    # -- the tick -----------------------------------------------------------------------------
    def update(self, view: VehicleView) -> Guidance:
        store = self.ctx.missions
        if store.mission_id != self.mission_id:
            log.info("mission changed in flight: restarting at item %d", store.current_seq)
            self._last = MotionSample.still(view.pos_ned_m)
            self._load(view)
        elif store.current_seq != self.seq and not self.finished:
            log.info("current item set to %d", store.current_seq)
            self.seq = store.current_seq
            self._last = MotionSample.still(self._last.pos_ned_m)
            self._reset_item(view, carry=False)
        if not self.items:
            self.ctx.mission_state = MissionState.NO_MISSION
            if not view.armed:        # PX4 (measured): disarmed, the mode stays
                return Guidance(None, PHASE_GROUND)
            return self._idle(view, FlightMode.HOLD, "no mission")
        if self.finished:
            return self._idle(view)
        if not view.armed:
            return Guidance(None, PHASE_GROUND)
        if self._problem is not None:     # e.g. a new, infeasible mission uploaded in flight
            return self._stop(view, self._problem)
        self.ctx.mission_state = MissionState.ACTIVE
        if self._brake is not None:
            sample = self._brake.sample(view.t_s)
            if view.t_s < self._brake.t_end_s:
                self._last = sample
                return Guidance(sample, PHASE_AIR)
            self._brake = None
            self._last = MotionSample.still(sample.pos_ned_m)
        self._view_for_reset = view
        if self.ctx.camera.due(view.pos_ned_m):
            self.ctx.take_photo(view, self.seq)
        for _ in range(len(self.items) + 1):
            item = self.items[self.seq]
            try:
                if item.command in DO_COMMANDS:
                    self._do_item(item, view)
                    guidance = None
                elif item.command in NAV_COMMANDS:
                    guidance = self._nav_item(item, view)
                else:
                    raise UnsupportedItemError(
                        f"item {item.seq}: command {item.command} unsupported")
            except UnsupportedItemError as e:
                return self._stop(view, str(e))
            if guidance is not None:
                self._last = guidance.motion if guidance.motion is not None else self._last
                return guidance
            self.ctx.emit(ItemReached(self.seq))
            if item.command == MAV_CMD_DO_JUMP and self._jump(item):
                continue
            if item.command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
                self._complete(view, "Mission finished, returning")
                return Guidance(self._last, PHASE_AIR, next_mode=FlightMode.RTL,
                                reason="mission RTL item")
            if self.seq + 1 >= len(self.items):
                return self._complete(view)
            carry = self._follower is not None
            self.seq += 1
            store.set_current(self.seq)
            self.ctx.note_current()
            self._reset_item(view, carry=carry)
        return self._idle(view)

    def _jump(self, item: MissionItem) -> bool:
        """DO_JUMP: go to item param1, param2 times in all (PX4); False when the jumps are done."""
        target, repeat = item.param1, item.param2
        if not (math.isfinite(target) and 0 <= int(target) < len(self.items)):
            raise UnsupportedItemError(f"item {item.seq}: DO_JUMP to {target} out of range")
        done = self._jumps.get(item.seq, 0)
        if not (math.isfinite(repeat) and done < int(repeat)):
            return False
        self._jumps[item.seq] = done + 1
        log.info("item %d: jump %d/%d to item %d", item.seq, done + 1, int(repeat), int(target))
        self.seq = int(target)
        self.ctx.missions.set_current(self.seq)
        self.ctx.note_current()
        self._reset_item(self._view_for_reset, carry=False)
        return True

    def _complete(self, view: VehicleView, text: str | None = None) -> Guidance:
        """The last item is done: MISSION_STATE complete; in the air PX4 switches to Hold
        ("Mission finished, loitering"), landed it stays in Mission ("..., landed")."""
        self.ctx.mission_state = MissionState.COMPLETE
        self.ctx.completed_at = (self.ctx.missions.mission_id, self.ctx.missions.current_seq)
        airborne = view.armed and not view.landed and self._land is None
        if text is None:
            text = "Mission finished, loitering" if airborne else "Mission finished, landed"
        self.ctx.emit(StatusText(MavSeverity.INFO, text))
        log.info("mission complete")
        if airborne and text.endswith("loitering"):
            return self._idle(view, FlightMode.HOLD, "mission finished")
        return self._idle(view)

    def _idle(self, view: VehicleView, next_mode: FlightMode | None = None, reason: str = ""
              ) -> Guidance:
        if view.landed or not view.armed or self._land is not None:
            return Guidance(None, PHASE_GROUND, next_mode=next_mode, reason=reason)
        self._last = MotionSample.still(self._last.pos_ned_m)
        return Guidance(self._last, PHASE_AIR, next_mode=next_mode, reason=reason)

    def _stop(self, view: VehicleView, why: str) -> Guidance:
        log.warning("mission stopped: %s", why)
        self.ctx.mission_state = MissionState.PAUSED
        self.ctx.emit(StatusText(MavSeverity.ERROR, f"Mission stopped: {why}"[:50]))
        return self._idle(view, FlightMode.HOLD, f"mission stopped: {why}")

    # -- items --------------------------------------------------------------------------------
    def _do_item(self, item: MissionItem, view: VehicleView) -> None:
        cmd = item.command
        if cmd == MAV_CMD_DO_CHANGE_SPEED:
            # PX4's mission_block: param2 > 0 sets the cruising speed, else the default; it
            # reads no speed type (param1)
            speed = item.param2
            self.ctx.cruise_xy_m_s = (min(speed, self.ctx.limits.xy_max_m_s)
                                      if math.isfinite(speed) and speed > 0 else None)
            log.info("mission speed %s m/s", self.cruise_xy_m_s or "default")
        elif cmd == MAV_CMD_DO_SET_ROI_LOCATION:
            self.roi_ned_m = item_position_ned(self.ctx, item, view)
        elif cmd == MAV_CMD_DO_SET_ROI_NONE:
            self.roi_ned_m = None
        elif cmd == MAV_CMD_IMAGE_START_CAPTURE:
            photo = self.ctx.take_photo(view, item.seq)
            log.info("photo %d at item %d", photo.index, item.seq)
        elif cmd == MAV_CMD_DO_SET_CAM_TRIGG_DIST:
            self.ctx.camera.configure(item.param1, view.pos_ned_m)
            if item.param3 == 1:
                self.ctx.take_photo(view, item.seq)
        elif cmd in PASS_OVER_COMMANDS:
            log.info("item %d: command %d passed over (no camera / gimbal simulated)", item.seq,
                     cmd)

    def _heading(self, item: MissionItem, view: VehicleView, seg_from: NDArray[np.float64],
                 seg_to: NDArray[np.float64]) -> float | None:
        """Waypoint yaw (param4) if given, else towards the ROI, else along the segment."""
        if item.command == MAV_CMD_NAV_WAYPOINT and math.isfinite(item.param4):
            return math.radians(item.param4)
        if self.roi_ned_m is not None:
            d = self.roi_ned_m[:2] - view.pos_ned_m[:2]
            if math.hypot(d[0], d[1]) > 0.5:
                return math.atan2(d[1], d[0])
            return None
        d = seg_to - seg_from
        horizontal = math.hypot(d[0], d[1])
        if horizontal < 0.1 or horizontal < 0.3 * abs(d[2]):
            return None
        return math.atan2(d[1], d[0])

    def _waypoints_ahead(self, view: VehicleView) -> list[NDArray[np.float64]]:
        """Positions of the waypoints flown through after this one (up to LOOKAHEAD).

        The chain stops at a hold time, a speed change or any other navigation item; the
        vehicle must be able to stop at its last point.
        """
        out: list[NDArray[np.float64]] = []
        prev = self.target_ned_m
        dist = 0.0
        for item in self.items[self.seq + 1:]:
            if len(out) >= LOOKAHEAD or dist >= LOOKAHEAD_M:
                break
            if item.command in DO_COMMANDS:
                if item.command == MAV_CMD_DO_CHANGE_SPEED:
                    break
                continue
            if item.command != MAV_CMD_NAV_WAYPOINT:
                break
            try:
                point = item_position_ned(self.ctx, item, view)
            except UnsupportedItemError:
                break
            out.append(point)
            dist += float(np.linalg.norm(point - prev))
            prev = point
            if item.param1 > 0 or math.isfinite(item.param4):
                break
        return out

    def _start_nav(self, item: MissionItem, view: VehicleView) -> None:
        ctx = self.ctx
        limits = ctx.limits
        start = self._last.pos_ned_m.copy() if not view.landed else view.pos_ned_m.copy()
        cmd = item.command
        target = item_position_ned(ctx, item, view)
        ramp = limits.takeoff_acc_m_s2 if view.landed else None   # PX4's takeoff ramp
        t_climb = view.t_s + (limits.takeoff_delay_s if view.landed else 0.0)
        if cmd == MAV_CMD_NAV_TAKEOFF:
            target[:2] = start[:2]
            self._leg = leg_between(start, target, t_climb, limits,
                                    speed_m_s=limits.takeoff_m_s, accel_m_s2=ramp)
            self._climbing = True
        elif cmd == MAV_CMD_NAV_LAND:
            target[2] = start[2]
            if math.hypot(*(target[:2] - start[:2])) > 0.5:
                self._follower = PathFollower(start, view.t_s, limits, CORNER_DV_M_S)
                self._follower.set_chain([target], self.cruise_xy_m_s)
            else:
                self._follower = None
        elif cmd in WAYPOINT_LIKE:
            if view.landed:
                height = max(ctx.height_m(target), ctx.params.get("MIS_TAKEOFF_ALT"))
                climb_to = np.array([start[0], start[1], ctx.ground_z_ned_m - height])
                self._leg = leg_between(start, climb_to, t_climb, limits,
                                        speed_m_s=limits.takeoff_m_s, accel_m_s2=ramp)
                self._climbing = True
                self._follower = None
            elif self._follower is None or not np.allclose(self._follower.target_ned_m,
                                                           target, atol=1e-6):
                self._follower = PathFollower(start, view.t_s, limits, CORNER_DV_M_S)
        self.target_ned_m = target
        self._item_started = True

    def _chain(self, item: MissionItem, view: VehicleView) -> list[NDArray[np.float64]]:
        if item.param1 > 0 or math.isfinite(item.param4):
            return [self.target_ned_m]
        return [self.target_ned_m, *self._waypoints_ahead(view)]

    def _nav_item(self, item: MissionItem, view: VehicleView) -> Guidance | None:
        """Guidance while the item is being flown; None once it is reached."""
        if item.command == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return None
        if item.command == MAV_CMD_NAV_DELAY:
            return self._delay(item, view)
        if not self._item_started:
            self._start_nav(item, view)
        if self._land is not None:
            g = self._land.update(view)
            if self._land.touched_down:
                return None
            return Guidance(g.motion, PHASE_LANDING)
        if self._leg is not None:                            # vertical climb first
            sample = self._leg.sample(view.t_s)
            if not self._leg.done(view.t_s):
                return Guidance(sample, PHASE_TAKEOFF)
            if item.command == MAV_CMD_NAV_TAKEOFF:
                if not self._within(item, view):
                    return Guidance(sample, PHASE_TAKEOFF)
                self._last = MotionSample.still(self.target_ned_m)
                return None
            self._leg = None
            self._climbing = False
            self._last = MotionSample.still(sample.pos_ned_m)
            self._follower = PathFollower(sample.pos_ned_m, view.t_s, self.ctx.limits,
                                          CORNER_DV_M_S)
        follower = self._follower
        if follower is None:          # the land point is where the setpoint is: descend onto it
            return self._begin_land(view, self.target_ned_m)
        chain = self._chain(item, view) if item.command == MAV_CMD_NAV_WAYPOINT else [
            self.target_ned_m]
        within = self._within(item, view)
        if self._provisional:
            # the setpoint already ran on past this waypoint; it counts once the lagging
            # vehicle is within the acceptance radius (or clearly past it: no dead end)
            follower.set_chain(chain[1:], self.cruise_xy_m_s)
            sample, _, _ = follower.update(view.t_s, False)
            self._last = sample
            heading = self._heading(item, view, follower.a_pt, follower.target_ned_m)
            gone = float(np.linalg.norm(view.pos_ned_m - self.target_ned_m)) > (
                3.0 * self._radius(item) + 1.0)
            if within or gone:
                if gone:
                    log.info("item %d: passed outside the acceptance radius", item.seq)
                return None
            return Guidance(sample, PHASE_AIR, heading)
        follower.set_chain(chain, self.cruise_xy_m_s)
        sample, passed, arrived = follower.update(view.t_s, len(chain) >= 2)
        self._last = sample
        seg_from, seg_to = follower.a_pt, follower.target_ned_m
        heading = self._heading(item, view, seg_from, seg_to)
        if passed:
            if within:
                return None                                  # reached in passing
            self._provisional = True
            return Guidance(sample, PHASE_AIR, heading)
        if not arrived:
            return Guidance(sample, PHASE_AIR, heading)
        if item.command == MAV_CMD_NAV_LAND:
            return self._begin_land(view, self.target_ned_m)
        if not within:
            return Guidance(sample, PHASE_AIR, heading)      # wait at the waypoint
        if item.param1 > 0:
            if self._hold_until is None:
                self._hold_until = view.t_s + item.param1
            if view.t_s < self._hold_until:
                return Guidance(sample, PHASE_AIR, heading)
        self._follower = PathFollower(self.target_ned_m, view.t_s, self.ctx.limits,
                                      CORNER_DV_M_S)
        return None

    def _delay(self, item: MissionItem, view: VehicleView) -> Guidance | None:
        """NAV_DELAY: wait param1 s where the setpoint is (PX4: -1 = a time of day, here 0)."""
        if self._hold_until is None:
            wait = item.param1 if math.isfinite(item.param1) and item.param1 > 0 else 0.0
            self._hold_until = view.t_s + wait
            self._last = MotionSample.still(self._last.pos_ned_m)
            self._follower = None
        if view.t_s < self._hold_until:
            if view.landed:
                return Guidance(None, PHASE_GROUND)
            return Guidance(self._last, PHASE_AIR)
        return None

    def _begin_land(self, view: VehicleView, at_ned_m: NDArray[np.float64] | None = None
                    ) -> Guidance:
        self._land = Land(self.ctx, view, at_ned_m)
        g = self._land.update(view)
        return Guidance(g.motion, PHASE_LANDING)

    def _within(self, item: MissionItem, view: VehicleView) -> bool:
        p = self.ctx.params
        d = view.pos_ned_m - self.target_ned_m
        if item.command == MAV_CMD_NAV_TAKEOFF:
            return abs(d[2]) <= p.get("NAV_MC_ALT_RAD")
        return math.hypot(d[0], d[1]) <= self._radius(item) and abs(d[2]) <= p.get(
            "NAV_MC_ALT_RAD")

    def _radius(self, item: MissionItem) -> float:
        """Acceptance radius: param2, or NAV_ACC_RAD when it is 0 / NaN (LOITER_TIME: always)."""
        if item.command == MAV_CMD_NAV_WAYPOINT and math.isfinite(item.param2) and item.param2 > 0:
            return float(item.param2)
        return float(self.ctx.params.get("NAV_ACC_RAD"))
