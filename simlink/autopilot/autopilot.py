"""The autopilot state machine: PX4's arming rules, flight modes, offboard and failsafes.

Pure logic over a :class:`~simlink.vehicle.sim.Simulation`: no sockets, no MAVLink encoding, no
clock. The MAVLink face calls the command methods (each returns a
:class:`~simlink.autopilot.events.CommandOutcome` with a MAV_RESULT), feeds offboard setpoints,
calls :meth:`Autopilot.update` once per control tick with the simulation time, and drains the
events. Behaviour follows PX4's commander and navigator (see ``docs/simlink-autopilot.md``); the
checks of every tick (land detector, crash, offboard loss, geofence, auto-disarm) are its base
class :class:`~simlink.autopilot.supervision.Supervision`:

- arm: only landed (unless forced with 21196), not crashed, in an armable mode (MISSION needs a
  valid mission, :mod:`~simlink.autopilot.feasibility`; OFFBOARD a live setpoint stream); arming
  sets home. Disarm: only landed unless forced.
  Auto-disarm COM_DISARM_LAND s after landing, COM_DISARM_PRFLT s after arming without takeoff.
- spool-up and land detector: for COM_SPOOLUP_TIME s after arming the motors idle whatever the
  mode asks (PX4 spools the motors up before any takeoff); the land detector calls a landing
  :data:`LAND_DETECT_S` after ground contact (PX4 SITL measured 1.4-7.1 s). Landed and
  disarmed after a commanded Land or RTL, the mode goes back to the one chosen before it (PX4's
  user intention: not a failsafe's mode), as PX4 reports it.
- modes: MANUAL / ALTCTL / POSCTL / STABILIZED / ACRO need stick input, which simlink has not:
  rejected. OFFBOARD only while setpoints arrive at > 2 Hz. LAND is always allowed. MISSION
  without a valid mission: entered while disarmed, ACKed but not entered while armed (as PX4).
- offboard loss: no setpoint for COM_OF_LOSS_T (armed) → the action of
  :func:`~simlink.autopilot.failsafe.offboard_loss_action` (by default Return), at once
  (COM_FAIL_ACT_T's delay is for a pilot who could take over). Measured on PX4 SITL v1.18-dev.
- geofence: armed and in the air, outside the uploaded fence's shapes
  (:mod:`~simlink.autopilot.fence`, loaded when a fence arrives) or GF_MAX_HOR_DIST /
  GF_MAX_VER_DIST → GF_ACTION (:mod:`~simlink.autopilot.failsafe`), once per breach; on the
  ground outside the fence, arming is refused. Crash → disarm, MAV_STATE EMERGENCY.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from mission.core.frames import enu_to_ned, ned_to_enu
from mission.core.geodesy import GeoOrigin
from mission.mavlink.vocabulary import (
    MavLandedState,
    MavResult,
    MavSeverity,
    MavState,
    MissionState,
)
from simlink.autopilot.events import (
    ArmedChanged,
    CommandOutcome,
    Event,
    ModeChanged,
    StatusText,
)
from simlink.autopilot.executor import MissionExecutor
from simlink.autopilot.failsafe import geofence_action_set
from simlink.autopilot.feasibility import MODE_NOT_AVAILABLE, START_DENIED, mission_problem
from simlink.autopilot.fence import load_fence
from simlink.autopilot.mission_store import (
    MAV_MISSION_TYPE_FENCE,
    MissionStore,
    MissionStoreError,
)
from simlink.autopilot.modes import (
    PHASE_AIR,
    PHASE_GROUND,
    PHASE_LANDING,
    PHASE_TAKEOFF,
    Behaviour,
    Guidance,
    Hold,
    Land,
    NavContext,
    Rtl,
    Takeoff,
    VehicleView,
)
from simlink.autopilot.motion import YawSlew
from simlink.autopilot.offboard import OffboardSetpoint, ProofOfLife
from simlink.autopilot.params_px4 import ParamStore
from simlink.autopilot.px4_modes import FlightMode, ModeError, decode_do_set_mode
from simlink.autopilot.supervision import Supervision
from simlink.control import Setpoint

log = logging.getLogger(__name__)

ARM_FORCE_MAGIC = 21196


def takeoff_height_from_param7(param7: float, home_alt_amsl_m: float) -> float | None:
    """Height above home for NAV_TAKEOFF's param7.

    PX4 reads param7 as AMSL; many pymavlink scripts put a height above home there instead.
    NaN → None (use MIS_TAKEOFF_ALT); a value at or above the home altitude is AMSL; a positive
    value below it would be underground as AMSL, so it is taken as a height above home.
    """
    if param7 is None or not math.isfinite(param7):
        return None
    if param7 >= home_alt_amsl_m:
        return param7 - home_alt_amsl_m
    return param7


class Autopilot(Supervision):
    """A PX4-like autopilot flying one :class:`~simlink.vehicle.sim.Simulation`.

    Parameters
    ----------
    sim : Simulation
        The vehicle (the caller steps it; the autopilot only arms, disarms and sets setpoints).
    home : GeoOrigin
        Geodetic origin of the local NED frame (the scenario origin; ground at its altitude).
    params : ParamStore, optional
        PX4 parameters (read live: a PARAM_SET takes effect at the next tick).
    missions : MissionStore, optional

    Attributes
    ----------
    mode : FlightMode
        Starts in HOLD (landed: idle).
    home_ned_m : ndarray (3,)
        Home position, local NED (the start position; reset at each arming on the ground).
    position_target : Setpoint | None
        The setpoint given to the controller at the last tick (for POSITION_TARGET_LOCAL_NED).
    """

    def __init__(self, sim, home: GeoOrigin, params: ParamStore | None = None,  # noqa: ANN001
                 missions: MissionStore | None = None):
        self.sim = sim
        self.origin = home
        self.params = params if params is not None else ParamStore()
        self.missions = missions if missions is not None else MissionStore()
        self._events: list[Event] = []
        self._t_s = float(sim.t_s)
        self.ctx = NavContext(self.params, home, np.array(sim.pos_ned_m, dtype=float),
                              self.missions, self._events.append)
        self.ctx.reported_current = (self.missions.current_seq, self.missions.mission_id)
        self._seen_mission_id = self.missions.mission_id
        self._seen_fence_id = -1          # the stored fence is loaded at the first tick
        self._problem: tuple[tuple[int, float, int], str | None] = ((-1, 0.0, -1), None)
        self.offboard = ProofOfLife()
        self.mode = FlightMode.HOLD
        self.position_target: Setpoint | None = None
        self._landed = bool(sim.landed)
        self._landed_since: float | None = self._t_s if sim.landed else None
        self._took_off = False
        self._armed_t_s: float | None = None
        self._phase = PHASE_GROUND
        self._failsafe: str | None = None
        self._fence_breached = False
        self._user_mode = FlightMode.HOLD
        #: the mode a commanded Land / RTL returns to once landed and disarmed (PX4, measured)
        self._after_landing: FlightMode | None = None
        self._crash_handled = False
        self._yaw = YawSlew(sim.euler_rad[2], self._t_s, self.ctx.limits.yaw_rate_rad_s)
        self._behaviour: Behaviour = Hold(self.ctx, self._view())

    # -- views --------------------------------------------------------------------------------
    @property
    def home(self) -> GeoOrigin:
        return self.origin

    @property
    def home_ned_m(self) -> np.ndarray:
        return self.ctx.home_ned_m

    def home_geodetic(self) -> tuple[float, float, float]:
        """Home as (lat_deg, lon_deg, alt_amsl_m), for HOME_POSITION."""
        return self.ctx.geodetic(self.ctx.home_ned_m)

    @property
    def armed(self) -> bool:
        return bool(self.sim.armed)

    @property
    def landed(self) -> bool:
        """The autopilot's land detector (the simulator's ground contact, debounced)."""
        return self._landed

    @property
    def landed_state(self) -> MavLandedState:
        if self._phase == PHASE_TAKEOFF and self.armed:
            return MavLandedState.TAKEOFF
        if self._phase == PHASE_LANDING and not self._landed:
            return MavLandedState.LANDING
        return MavLandedState.ON_GROUND if self._landed else MavLandedState.IN_AIR

    @property
    def system_status(self) -> MavState:
        if self.sim.crashed is not None:
            return MavState.EMERGENCY
        if not self.armed:
            return MavState.STANDBY
        return MavState.CRITICAL if self._failsafe else MavState.ACTIVE

    @property
    def failsafe(self) -> str | None:
        """The active failsafe's reason, or None."""
        return self._failsafe

    @property
    def prearm_ok(self) -> bool:
        return self.sim.crashed is None and not self.outside_fence

    @property
    def outside_fence(self) -> bool:
        """The vehicle is outside the uploaded fence and GF_ACTION is not 0: PX4's health check
        fails ("Geofence: approaching or outside geofence") and it refuses to arm (measured)."""
        return (bool(self.ctx.fence) and geofence_action_set(self.params)
                and not self.ctx.fence.allows(ned_to_enu(self.sim.pos_ned_m)))

    @property
    def mission_state(self) -> MissionState:
        if not self.missions.count():
            return MissionState.NO_MISSION
        return self.ctx.mission_state

    @property
    def mission_problem(self) -> str | None:
        """Why the stored mission cannot be flown (:mod:`~simlink.autopilot.feasibility`), or
        None; an empty mission is "no mission" (``mission_state``), not a problem."""
        key = (self.missions.mission_id, self.params.get("GF_MAX_VER_DIST"), self._seen_fence_id)
        if self._problem[0] != key:
            self._problem = (key, mission_problem(self.missions.items(), key[1], self.ctx.fence,
                                                  self.origin))
        return self._problem[1]

    @property
    def mission_valid(self) -> bool:
        """A mission is stored and can be flown (PX4: "valid mission")."""
        return self.missions.count() > 0 and self.mission_problem is None

    @property
    def mission_finished(self) -> bool:
        return self.mission_state == MissionState.COMPLETE

    def drain_events(self) -> list[Event]:
        """Events since the last call, oldest first."""
        out = list(self._events)
        self._events.clear()
        return out

    @property
    def spooling_up(self) -> bool:
        """Armed on the ground less than COM_SPOOLUP_TIME ago: the motors spin up, no takeoff."""
        return (self.armed and self._landed and self._armed_t_s is not None
                and self._t_s - self._armed_t_s < self.params.get("COM_SPOOLUP_TIME"))

    def _view(self) -> VehicleView:
        """The vehicle for the behaviours; while spooling up it counts as not armed yet (the
        behaviours wait on the ground, as PX4's takeoff waits for the spool-up)."""
        sim = self.sim
        return VehicleView(self._t_s, np.array(sim.pos_ned_m, dtype=float),
                           np.array(sim.vel_ned_m_s, dtype=float), float(sim.euler_rad[2]),
                           self._landed, bool(sim.armed) and not self.spooling_up)

    def _say(self, severity: MavSeverity, text: str) -> None:
        """Queue a STATUSTEXT; a text over 50 characters goes out whole, in chunks, as PX4
        sends "Geofence invalid, doesn't contain current vehicle position" (58)."""
        self._events.append(StatusText(severity, text))

    def _reject(self, text: str, result: MavResult = MavResult.TEMPORARILY_REJECTED
                ) -> CommandOutcome:
        """A refused command: the reason travels in the outcome (the MAVLink face turns it into the
        STATUSTEXT next to the COMMAND_ACK, so it is not queued here as well)."""
        log.info("rejected: %s", text)
        return CommandOutcome(result, text)

    # -- mode switching -----------------------------------------------------------------------
    def _enter(self, mode: FlightMode, reason: str, *, takeoff_m: float | None = None,
               restart: bool = False) -> None:
        if reason == "command":
            self._failsafe = None
            if mode in (FlightMode.LAND, FlightMode.RTL):
                self._after_landing = (self._user_mode if self._user_mode not in (
                    FlightMode.LAND, FlightMode.RTL) else None)
        if reason != "failsafe":      # PX4's user intention: every mode but a failsafe's
            self._user_mode = mode
        if mode == self.mode and not restart and takeoff_m is None:
            return
        view = self._view()
        if mode is FlightMode.TAKEOFF:
            height = self.params.get("MIS_TAKEOFF_ALT") if takeoff_m is None else takeoff_m
            self._behaviour = Takeoff(self.ctx, view, height)
        elif mode is FlightMode.LAND:
            self._behaviour = Land(self.ctx, view)
        elif mode is FlightMode.RTL:
            self._behaviour = Rtl(self.ctx, view)
        elif mode is FlightMode.MISSION:
            self._behaviour = MissionExecutor(self.ctx, view)
        elif mode is FlightMode.OFFBOARD:
            self._behaviour = Hold(self.ctx, view)   # stand-by if the stream stops this tick
        else:
            self._behaviour = Hold(self.ctx, view)
        self._yaw = YawSlew(view.yaw_ned_rad, self._t_s, self.ctx.limits.yaw_rate_rad_s)
        if mode != self.mode:
            self.ctx.cruise_xy_m_s = None      # the cruising speed is per mode activation
            log.info("mode %s -> %s (%s)", self.mode.name, mode.name, reason)
            self._events.append(ModeChanged(self.mode, mode, reason))
            self.mode = mode

    def set_mode(self, mode: FlightMode) -> CommandOutcome:
        """DO_SET_MODE semantics: ACCEPTED, or TEMPORARILY_REJECTED with the reason."""
        if mode.needs_manual_control:
            return self._reject(f"{mode.label} mode not possible: no manual control")
        if mode is FlightMode.READY:
            return self._reject("Ready is not a selectable mode")
        if mode is FlightMode.OFFBOARD and not self.offboard.alive(self._t_s):
            return self._reject("Offboard not possible: no setpoint stream")
        if mode is FlightMode.MISSION and not self.mission_valid and self.armed:
            # PX4 (measured): armed, the command is ACKed, the mode stays, a STATUSTEXT says
            # why; disarmed, the mode is entered and arming is refused
            log.info("Mission mode refused: %s", self.mission_problem or "no mission")
            self._events.append(StatusText(MavSeverity.CRITICAL, MODE_NOT_AVAILABLE))
            return CommandOutcome.ok(MODE_NOT_AVAILABLE)
        self._enter(mode, "command")
        return CommandOutcome.ok()

    def do_set_mode(self, param1: float, param2: float = math.nan, param3: float = math.nan
                    ) -> CommandOutcome:
        """DO_SET_MODE (176) from its raw float params (NaN-safe)."""
        try:
            mode = decode_do_set_mode(param1, param2, param3)
        except ModeError as e:
            return self._reject(f"Unsupported mode: {e}")
        return self.set_mode(mode)

    # -- arming -------------------------------------------------------------------------------
    def arm(self, force: bool = False) -> CommandOutcome:
        """Arm (COMPONENT_ARM_DISARM param1 = 1; ``force`` = param2 21196 skips the checks)."""
        if self.armed:
            return CommandOutcome.ok("already armed")
        if self.sim.crashed is not None:
            return self._reject("Arming denied: vehicle crashed")
        if not force:
            if not self._landed:
                return self._reject("Arming denied: not landed")
            if self.mode is FlightMode.MISSION and not self.mission_valid:
                return self._reject("Arming denied: no valid mission")
            if self.mode is FlightMode.OFFBOARD and not self.offboard.alive(self._t_s):
                return self._reject("Arming denied: no offboard signal")
            if self.outside_fence:
                return self._reject("Arming denied: Resolve system health failures first")
        if not self.sim.arm():
            return self._reject("Arming denied: vehicle refuses", MavResult.FAILED)
        if self._landed:
            self.ctx.home_ned_m = np.array(self.sim.pos_ned_m, dtype=float)
        self._armed_t_s = self._t_s
        self._took_off = not self._landed
        self._events.append(ArmedChanged(True, "forced" if force else "command"))
        self._say(MavSeverity.INFO, "Armed by external command")
        return CommandOutcome.ok()

    def disarm(self, force: bool = False) -> CommandOutcome:
        """Disarm; refused in the air unless forced (the vehicle then falls)."""
        if not self.armed:
            return CommandOutcome.ok("already disarmed")
        if not force and not self._landed:
            return self._reject("Disarming denied: not landed")
        self._do_disarm("forced" if force else "command")
        return CommandOutcome.ok()

    def arm_disarm(self, param1: float, param2: float = math.nan) -> CommandOutcome:
        """COMPONENT_ARM_DISARM (400) from its raw float params (NaN-safe)."""
        force = math.isfinite(param2) and round(param2) == ARM_FORCE_MAGIC
        if param1 == 1.0:
            return self.arm(force)
        if param1 == 0.0:
            return self.disarm(force)
        return self._reject(f"Arm/disarm param1 = {param1}: must be 0 or 1", MavResult.DENIED)

    def _do_disarm(self, reason: str) -> None:
        self.sim.disarm()
        self.sim.set_setpoint(None)
        self.position_target = None
        self._armed_t_s = None
        self._events.append(ArmedChanged(False, reason))
        self._say(MavSeverity.INFO, f"Disarmed ({reason})")
        log.info("disarmed: %s", reason)

    # -- navigation commands ------------------------------------------------------------------
    def takeoff(self, alt_m: float | None = None) -> CommandOutcome:
        """NAV_TAKEOFF: climb to ``alt_m`` above home (None: MIS_TAKEOFF_ALT), then Hold.

        Accepted while disarmed too: the climb starts once armed (see
        :func:`takeoff_height_from_param7` for the MAVLink param7).
        """
        if alt_m is not None and not (math.isfinite(alt_m) and 0 < alt_m <= 1000):
            return self._reject(f"Takeoff denied: altitude {alt_m} m invalid", MavResult.DENIED)
        if self.sim.crashed is not None:
            return self._reject("Takeoff denied: vehicle crashed")
        height = self.params.get("MIS_TAKEOFF_ALT") if alt_m is None else float(alt_m)
        self._enter(FlightMode.TAKEOFF, "command", takeoff_m=height)
        return CommandOutcome.ok()

    def land(self) -> CommandOutcome:
        """NAV_LAND: AUTO.LAND, always allowed."""
        self._enter(FlightMode.LAND, "command")
        return CommandOutcome.ok()

    def rtl(self) -> CommandOutcome:
        """NAV_RETURN_TO_LAUNCH: AUTO.RTL."""
        self._enter(FlightMode.RTL, "command")
        return CommandOutcome.ok()

    def hold(self) -> CommandOutcome:
        return self.set_mode(FlightMode.HOLD)

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float, *,
                   speed_m_s: float = math.nan, yaw_deg: float = math.nan,
                   change_mode: bool = True) -> CommandOutcome:
        """DO_REPOSITION (192): hold at a new point, as PX4 (measured on SITL v1.18-dev).

        ``change_mode`` (param2 bit MAV_DO_REPOSITION_FLAGS_CHANGE_MODE) switches to Hold and
        ACCEPTS; without it PX4 answers UNSUPPORTED, and still moves the hold point when
        already in Hold. NaN latitude/longitude keep the current north/east, a NaN altitude the
        current altitude; ``speed_m_s`` > 0 is this leg's horizontal speed (else the cruising
        speed: DO_CHANGE_SPEED's, or MPC_XY_CRUISE); ``yaw_deg`` NaN: face the direction of
        travel. On the ground (disarmed or landed) only the mode changes.
        """
        for name, v, lim in (("latitude", lat_deg, 90.0), ("longitude", lon_deg, 180.0)):
            if math.isfinite(v) and abs(v) > lim:
                return self._reject(f"Reposition denied: {name} {v} deg out of range",
                                    MavResult.DENIED)
        if math.isinf(alt_amsl_m):
            return self._reject(f"Reposition denied: altitude {alt_amsl_m}", MavResult.DENIED)
        if self.sim.crashed is not None:
            return self._reject("Reposition denied: vehicle crashed")
        result = MavResult.ACCEPTED
        if change_mode:
            self._enter(FlightMode.HOLD, "command")
        elif self.mode is not FlightMode.HOLD:
            return CommandOutcome(MavResult.UNSUPPORTED, "")
        else:
            result = MavResult.UNSUPPORTED
        view = self._view()
        target = np.array(view.pos_ned_m, dtype=float)
        if math.isfinite(lat_deg) and math.isfinite(lon_deg):
            target[:2] = enu_to_ned(self.ctx.origin.to_enu(lat_deg, lon_deg))[:2]
        if math.isfinite(alt_amsl_m):
            target[2] = self.ctx.origin.alt_amsl_m - alt_amsl_m
        speed = min(speed_m_s, self.ctx.limits.xy_max_m_s) if speed_m_s > 0 else (
            self.ctx.cruise_xy_m_s)
        heading = math.radians(yaw_deg) if math.isfinite(yaw_deg) else None
        behaviour = self._behaviour
        if isinstance(behaviour, Hold) and behaviour.reposition(view, target, speed, heading):
            log.info("reposition to NED (%.1f, %.1f, %.1f) at %s m/s", *target,
                     "cruise" if speed is None else f"{speed:.1f}")
        return CommandOutcome(result, "")

    def change_speed(self, speed_type: float, speed_m_s: float) -> CommandOutcome:
        """DO_CHANGE_SPEED (178) as a command: the navigator's cruising speed, as PX4.

        PX4 reads only param2 (it does not tell ground from air or climb speed): > 0 sets the
        cruising speed (capped at MPC_XY_VEL_MAX) used by missions and repositions, anything
        else restores MPC_XY_CRUISE. Always ACCEPTED (measured). It lasts until the next mode
        change.
        """
        del speed_type  # PX4 ignores it too
        self.ctx.cruise_xy_m_s = (min(float(speed_m_s), self.ctx.limits.xy_max_m_s)
                                  if speed_m_s > 0 else None)
        log.info("cruising speed %s", self.ctx.cruise_xy_m_s or "default")
        return CommandOutcome.ok()

    def start_mission(self, seq: int | None = None) -> CommandOutcome:
        """MISSION_START (300): from item ``seq`` (None: current), switch to MISSION and arm."""
        n = self.missions.count()
        if not self.mission_valid:
            log.info("mission start refused: %s", self.mission_problem or "no mission")
            return self._reject(START_DENIED, MavResult.DENIED)
        if seq is not None:
            if not 0 <= seq < n:
                return self._reject(f"Mission start denied: item {seq} of {n}", MavResult.DENIED)
            self.missions.set_current(seq)
            if self.ctx.mission_state == MissionState.COMPLETE:
                self.ctx.mission_state = MissionState.NOT_STARTED
            self.ctx.note_current()
        self._enter(FlightMode.MISSION, "command", restart=True)
        if not self.armed:
            outcome = self.arm()
            if not outcome.accepted:
                return outcome
        return CommandOutcome.ok()

    def set_mission_current(self, seq: int) -> CommandOutcome:
        """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT (224)."""
        try:
            self.missions.set_current(int(seq))
        except (MissionStoreError, ValueError, OverflowError) as e:
            return self._reject(f"Set current denied: {e}", MavResult.DENIED)
        if self.ctx.mission_state == MissionState.COMPLETE:
            self.ctx.mission_state = MissionState.NOT_STARTED
        self.ctx.note_current()
        return CommandOutcome.ok()

    def offboard_setpoint(self, sp: OffboardSetpoint, t_s: float) -> None:
        """A valid decoded SET_POSITION_TARGET_LOCAL_NED arrived at ``t_s`` (proof of life)."""
        t = float(t_s)
        if not math.isfinite(t):
            t = self._t_s
        self._t_s = max(self._t_s, t)
        self.offboard.feed(sp, t)

    # -- the tick -----------------------------------------------------------------------------
    def update(self, t_s: float) -> None:
        """One control tick at simulation time ``t_s``: failsafes, guidance, setpoint."""
        self._t_s = max(self._t_s, float(t_s))
        t = self._t_s
        # the mission's feasibility is checked when it arrives and again when a new fence does
        # (PX4, measured: a fence upload without the stored mission's takeoff point says
        # "Geofence violation for waypoint 1")
        check = False
        if self.missions.fence_id != self._seen_fence_id:
            self._load_fence()
            check = self.missions.count() > 0
        if self.missions.mission_id != self._seen_mission_id:
            self._seen_mission_id = self.missions.mission_id
            self.ctx.mission_state = MissionState.NOT_STARTED
            self.ctx.completed_at = None
            check = True
        problem = self.mission_problem if check else None
        if problem is not None:   # said once, when the new mission (or fence) arrives
            log.warning("mission rejected: %s", problem)
            # PX4's geofence text comes alone (measured: "Geofence violation for waypoint 3")
            self._events.append(StatusText(
                MavSeverity.CRITICAL, problem if problem.startswith("Geofence violation")
                else f"Mission rejected: {problem}"))
        self._detect_land(t)
        if self.sim.crashed is not None:
            self._on_crash()
            return
        self._check_offboard(t)
        self._check_geofence(t)
        view = self._view()
        if self.spooling_up:
            self._phase = PHASE_GROUND
            self._send(None)
        elif self.mode is FlightMode.OFFBOARD and self.offboard.last is not None:
            self._fly_offboard(self.offboard.last, view)
        else:
            guidance = self._behaviour.update(view)
            self._phase = guidance.phase
            self._fly(guidance, view)
            if guidance.next_mode is not None and guidance.next_mode != self.mode:
                self._enter(guidance.next_mode, guidance.reason or "behaviour")
        self._auto_disarm(t)
        self.ctx.note_current()

    def _load_fence(self) -> None:
        """Take the stored fence items as PX4 does when a fence arrives: the shapes without home
        (or, flying with GF_ACTION set, without the vehicle) are dropped, each with its text."""
        self._seen_fence_id = self.missions.fence_id
        pos = ned_to_enu(self.sim.pos_ned_m)
        flying = self.armed and not self._landed and geofence_action_set(self.params)
        self.ctx.fence, texts = load_fence(self.missions.items(MAV_MISSION_TYPE_FENCE),
                                           self.origin, ned_to_enu(self.ctx.home_ned_m),
                                           pos if flying else None)
        for text in texts:
            self._say(MavSeverity.CRITICAL, text)

    # -- setpoints ----------------------------------------------------------------------------
    def _send(self, sp: Setpoint | None) -> None:
        if not self.armed:
            self.position_target = None
            return
        self.position_target = sp
        self.sim.set_setpoint(sp)

    def _fly(self, g: Guidance, view: VehicleView) -> None:
        if g.motion is None or not view.armed:
            self._yaw = YawSlew(view.yaw_ned_rad, view.t_s, self.ctx.limits.yaw_rate_rad_s)
            self._send(None)
            return
        self._yaw.rate_rad_s = self.ctx.limits.yaw_rate_rad_s
        yaw, yaw_rate = self._yaw.update(view.t_s, g.heading_ned_rad)
        m = g.motion
        self._send(Setpoint(pos_ned_m=tuple(m.pos_ned_m), vel_ned_m_s=tuple(m.vel_ned_m_s),
                            acc_ned_m_s2=tuple(m.acc_ned_m_s2), yaw_ned_rad=yaw,
                            yaw_rate_ned_rad_s=yaw_rate))

    def _fly_offboard(self, sp: OffboardSetpoint, view: VehicleView) -> None:
        self._phase = PHASE_GROUND if view.landed else PHASE_AIR

        def vec(v: np.ndarray | None) -> tuple[float, float, float] | None:
            return None if v is None else (float(v[0]), float(v[1]), float(v[2]))

        self._yaw = YawSlew(sp.yaw_ned_rad if sp.yaw_ned_rad is not None else view.yaw_ned_rad,
                            view.t_s, self.ctx.limits.yaw_rate_rad_s)
        self._send(Setpoint(pos_ned_m=vec(sp.pos_ned_m), vel_ned_m_s=vec(sp.vel_ned_m_s),
                            acc_ned_m_s2=vec(sp.acc_ned_m_s2), yaw_ned_rad=sp.yaw_ned_rad,
                            yaw_rate_ned_rad_s=sp.yaw_rate_ned_rad_s))
