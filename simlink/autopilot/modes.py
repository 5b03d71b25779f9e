"""What each AUTO mode flies: Hold, Takeoff, Land and RTL as guidance behaviours.

A behaviour is created when its mode is entered and asked once per control tick for
:class:`Guidance`: a moving setpoint (:mod:`simlink.autopilot.motion`), the heading it wants,
the flight phase (for MAV_LANDED_STATE) and, when its job is done, the mode to go to next.
Behaviours read the vehicle through a :class:`VehicleView` snapshot and the shared
:class:`NavContext` (parameters, home, events); they never touch the simulation.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mission.core.frames import ned_to_enu
from mission.core.geodesy import GeoOrigin
from mission.mavlink.vocabulary import MissionState
from simlink.autopilot.camera import DistanceTrigger
from simlink.autopilot.events import CurrentChanged, Event, Photo
from simlink.autopilot.fence import Fence
from simlink.autopilot.mission_store import MissionStore
from simlink.autopilot.motion import Brake, Descent, Leg, Limits, MotionSample, leg_between
from simlink.autopilot.params_px4 import ParamStore
from simlink.autopilot.px4_modes import FlightMode

PHASE_GROUND = "ground"
PHASE_TAKEOFF = "takeoff"
PHASE_AIR = "air"
PHASE_LANDING = "landing"


@dataclass(frozen=True, eq=False)
class VehicleView:
    """The vehicle as the autopilot sees it at one tick (local NED, SI units)."""

    t_s: float
    pos_ned_m: NDArray[np.float64]
    vel_ned_m_s: NDArray[np.float64]
    yaw_ned_rad: float
    landed: bool
    armed: bool


@dataclass(frozen=True, eq=False)
class Guidance:
    """A behaviour's answer for one tick.

    ``motion`` None means "idle on the ground" (no flight setpoint). ``heading_ned_rad`` None
    keeps the current heading. ``next_mode`` asks the autopilot to switch, for ``reason``.
    """

    motion: MotionSample | None
    phase: str = PHASE_AIR
    heading_ned_rad: float | None = None
    next_mode: FlightMode | None = None
    reason: str = ""


@dataclass
class NavContext:
    """State shared by the autopilot and its behaviours."""

    params: ParamStore
    origin: GeoOrigin
    home_ned_m: NDArray[np.float64]
    missions: MissionStore
    emit: Callable[[Event], None]
    photo_count: int = 0
    mission_state: MissionState = MissionState.NOT_STARTED
    #: (mission_id, current_seq) when the mission completed: re-entering MISSION restarts it
    completed_at: tuple[int, int] | None = None
    reported_current: tuple[int, int] = (-1, -1)
    #: the navigator's cruising speed (DO_CHANGE_SPEED); None: MPC_XY_CRUISE
    cruise_xy_m_s: float | None = None
    camera: DistanceTrigger = field(default_factory=DistanceTrigger)
    #: the uploaded geofence's shapes PX4 keeps (:mod:`simlink.autopilot.fence`)
    fence: Fence = field(default_factory=Fence)
    _limits: Limits | None = field(default=None, repr=False)
    _limits_version: int = field(default=-1, repr=False)

    @property
    def limits(self) -> Limits:
        if self._limits is None or self._limits_version != self.params.version:
            self._limits = Limits.from_params(self.params)
            self._limits_version = self.params.version
        return self._limits

    @property
    def ground_z_ned_m(self) -> float:
        return float(self.home_ned_m[2])

    def height_m(self, pos_ned_m: NDArray[np.float64]) -> float:
        """Height above home (m)."""
        return self.ground_z_ned_m - float(pos_ned_m[2])

    def geodetic(self, pos_ned_m: NDArray[np.float64]) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_amsl_m) of a local NED point."""
        lat, lon, alt = self.origin.to_geodetic(ned_to_enu(np.asarray(pos_ned_m, dtype=float)))
        return float(lat), float(lon), float(alt)

    def take_photo(self, view: VehicleView, seq: int = -1) -> Photo:
        lat, lon, alt = self.geodetic(view.pos_ned_m)
        photo = Photo(self.photo_count, lat, lon, alt, self.height_m(view.pos_ned_m), view.t_s, seq)
        self.photo_count += 1
        self.emit(photo)
        return photo

    def note_current(self) -> None:
        """Emit CurrentChanged if the current mission item (or the mission) changed."""
        now = (self.missions.current_seq, self.missions.mission_id)
        if now != self.reported_current:
            self.reported_current = now
            n = self.missions.count()
            state = self.mission_state if n else MissionState.NO_MISSION
            self.emit(CurrentChanged(self.missions.current_seq, n, int(state)))


class Behaviour(abc.ABC):
    """Base class: ``update(view) -> Guidance``."""

    mode: FlightMode

    @abc.abstractmethod
    def update(self, view: VehicleView) -> Guidance:
        """The guidance for this control tick."""


def travel_heading(leg: Leg, min_length_m: float = 1.0) -> float | None:
    """Heading (NED rad) along a leg with at least ``min_length_m`` of horizontal travel."""
    dn, de = leg.end[0] - leg.start[0], leg.end[1] - leg.start[1]
    if math.hypot(dn, de) < min_length_m:
        return None
    return math.atan2(de, dn)


def _ground(view: VehicleView) -> Guidance:
    return Guidance(None, PHASE_GROUND)


class Hold(Behaviour):
    """AUTO.LOITER: brake to a stop (MPC_ACC_HOR) and hold that point; idle if landed.

    :meth:`reposition` (DO_REPOSITION) flies a straight jerk-limited leg to a new hold point
    (braking first if the setpoint is moving) and holds there, as PX4's loiter does.
    """

    mode = FlightMode.HOLD

    def __init__(self, ctx: NavContext, view: VehicleView):
        self.ctx = ctx
        self._brake: Brake | None = None
        self._leg: Leg | None = None
        self._pending: tuple[NDArray[np.float64], float | None] | None = None
        self._heading: float | None = None
        self._last: MotionSample | None = None
        if not view.landed:
            self._brake = Brake(view.pos_ned_m, view.vel_ned_m_s, view.t_s, ctx.limits)

    def reposition(self, view: VehicleView, target_ned_m: NDArray[np.float64],
                   speed_xy_m_s: float | None, heading_ned_rad: float | None) -> bool:
        """Fly to ``target_ned_m`` and hold there; False (nothing done) if on the ground."""
        if view.landed or not view.armed:
            return False
        last = self._last or MotionSample.still(view.pos_ned_m)
        target = np.asarray(target_ned_m, dtype=float).copy()
        self._heading = heading_ned_rad
        if float(np.linalg.norm(last.vel_ned_m_s)) > 0.05:
            self._brake = Brake(last.pos_ned_m, last.vel_ned_m_s, view.t_s, self.ctx.limits)
            self._pending = (target, speed_xy_m_s)
            self._leg = None
        else:
            self._start_leg(last.pos_ned_m, target, speed_xy_m_s, view.t_s)
        return True

    def _start_leg(self, start: NDArray[np.float64], target: NDArray[np.float64],
                   speed_xy_m_s: float | None, t_s: float) -> None:
        self._pending = None
        self._brake = None
        self._leg = leg_between(start, target, t_s, self.ctx.limits, speed_xy_m_s=speed_xy_m_s)
        if self._heading is None:
            self._heading = travel_heading(self._leg)

    def update(self, view: VehicleView) -> Guidance:
        if self._pending is not None and self._brake is not None and (
                view.t_s >= self._brake.t_end_s):
            self._start_leg(self._brake.stop_ned_m, *self._pending, view.t_s)
        if self._leg is not None:
            self._last = self._leg.sample(view.t_s)
            return Guidance(self._last, PHASE_AIR, self._heading)
        if self._brake is None:
            if view.landed or not view.armed:
                return _ground(view)
            self._brake = Brake(view.pos_ned_m, np.zeros(3), view.t_s, self.ctx.limits)
        self._last = self._brake.sample(view.t_s)
        return Guidance(self._last, PHASE_AIR, self._heading)


class Takeoff(Behaviour):
    """AUTO.TAKEOFF: climb vertically to ``height_m`` above home at MPC_TKO_SPEED, then Hold.

    Waits on the ground while disarmed (and while the motors spool up). From the ground the
    climb follows PX4's takeoff ramp over MPC_TKO_RAMP_T (:attr:`Limits.takeoff_delay_s` on
    the ground, then :attr:`Limits.takeoff_acc_m_s2`). Done when the climb setpoint has arrived
    and the vehicle is within NAV_MC_ALT_RAD of the target height.
    """

    mode = FlightMode.TAKEOFF

    def __init__(self, ctx: NavContext, view: VehicleView, height_m: float):
        self.ctx = ctx
        self.height_m = height_m
        self._leg: Leg | None = None
        self._brake: Brake | None = None

    def update(self, view: VehicleView) -> Guidance:
        if self._leg is None:
            if not view.armed:
                return _ground(view)
            moving = not view.landed and float(np.linalg.norm(view.vel_ned_m_s)) > 0.5
            if moving and self._brake is None:     # in the air: stop first, as Hold does
                self._brake = Brake(view.pos_ned_m, view.vel_ned_m_s, view.t_s, self.ctx.limits)
            if self._brake is not None and view.t_s < self._brake.t_end_s:
                return Guidance(self._brake.sample(view.t_s), PHASE_AIR)
            start = (self._brake.stop_ned_m if self._brake is not None
                     else view.pos_ned_m).copy()
            target = np.array([start[0], start[1], self.ctx.ground_z_ned_m - self.height_m])
            limits = self.ctx.limits
            ramp = view.landed       # PX4's takeoff ramp: from the ground only
            t0 = view.t_s + (limits.takeoff_delay_s if ramp else 0.0)
            self._leg = leg_between(start, target, t0, limits, speed_m_s=limits.takeoff_m_s,
                                    accel_m_s2=limits.takeoff_acc_m_s2 if ramp else None)
        sample = self._leg.sample(view.t_s)
        alt_err = abs(view.pos_ned_m[2] - self._leg.end[2])
        if self._leg.done(view.t_s) and alt_err <= self.ctx.params.get("NAV_MC_ALT_RAD"):
            return Guidance(sample, PHASE_AIR, next_mode=FlightMode.HOLD, reason="takeoff done")
        return Guidance(sample, PHASE_TAKEOFF)


class Land(Behaviour):
    """AUTO.LAND: brake horizontally, descend (MPC_LAND_ALT1/2, MPC_LAND_SPEED) until landed."""

    mode = FlightMode.LAND

    def __init__(self, ctx: NavContext, view: VehicleView,
                 at_ned_m: NDArray[np.float64] | None = None):
        """``at_ned_m``: land on this point (its north/east) instead of braking from the motion."""
        self.ctx = ctx
        if at_ned_m is None:
            self._brake = Brake(view.pos_ned_m, view.vel_ned_m_s * np.array([1.0, 1.0, 0.0]),
                                view.t_s, ctx.limits)
            start = view.pos_ned_m
        else:
            start = np.array([at_ned_m[0], at_ned_m[1], view.pos_ned_m[2]])
            self._brake = Brake(start, np.zeros(3), view.t_s, ctx.limits)
        self._descent = Descent(start, view.t_s, ctx.ground_z_ned_m, ctx.limits,
                                v_start_m_s=max(float(view.vel_ned_m_s[2]), 0.0))
        self.touched_down = view.landed

    def update(self, view: VehicleView) -> Guidance:
        if view.landed or self.touched_down:
            self.touched_down = True
            return _ground(view)
        h = self._brake.sample(view.t_s)
        v = self._descent.sample(view.t_s)
        pos = np.array([h.pos_ned_m[0], h.pos_ned_m[1], v.pos_ned_m[2]])
        vel = np.array([h.vel_ned_m_s[0], h.vel_ned_m_s[1], v.vel_ned_m_s[2]])
        acc = np.array([h.acc_ned_m_s2[0], h.acc_ned_m_s2[1], v.acc_ned_m_s2[2]])
        return Guidance(MotionSample(pos, vel, acc), PHASE_LANDING)


class Rtl(Behaviour):
    """AUTO.RTL: climb to RTL_RETURN_ALT, fly home, descend to RTL_DESCEND_ALT, land.

    No climb closer than RTL_MIN_DIST to home, and never a descent to reach the return height;
    hovers RTL_LAND_DELAY s before landing (-1: forever). The mode stays RTL while landing.
    """

    mode = FlightMode.RTL

    def __init__(self, ctx: NavContext, view: VehicleView):
        self.ctx = ctx
        self._stages: list[Callable[[NDArray[np.float64], float], Leg]] = []
        self._leg: Leg | None = None
        self._land: Land | None = None
        self._hover_until: float | None = None
        self._planned = False
        if not view.landed:
            self._plan(view)

    def _plan(self, view: VehicleView) -> None:
        ctx, p = self.ctx, self.ctx.params
        limits = ctx.limits
        home = ctx.home_ned_m
        pos = view.pos_ned_m
        height = ctx.height_m(pos)
        far = math.hypot(pos[0] - home[0], pos[1] - home[1]) > p.get("RTL_MIN_DIST")
        cruise_h = max(height, p.get("RTL_RETURN_ALT")) if far else height
        descend_h = min(cruise_h, p.get("RTL_DESCEND_ALT"))
        z_cruise = ctx.ground_z_ned_m - cruise_h
        z_desc = ctx.ground_z_ned_m - descend_h
        brake = Brake(pos, view.vel_ned_m_s, view.t_s, limits)
        self._leg = brake._leg
        self._stages = [
            lambda s, t: leg_between(s, [s[0], s[1], z_cruise], t, limits),
            lambda s, t: leg_between(s, [home[0], home[1], z_cruise], t, limits),
            lambda s, t: leg_between(s, [home[0], home[1], z_desc], t, limits),
        ]
        self._planned = True

    def update(self, view: VehicleView) -> Guidance:
        if not self._planned:
            if view.landed or not view.armed:
                return _ground(view)
            self._plan(view)
        if self._land is not None:
            g = self._land.update(view)
            return Guidance(g.motion, g.phase)
        if self._leg is None:  # planned legs always exist; keep type checkers calm
            return Guidance(MotionSample.still(view.pos_ned_m), PHASE_AIR)
        while self._leg.done(view.t_s) and self._stages:
            self._leg = self._stages.pop(0)(self._leg.end.copy(), self._leg.t_end_s)
        sample = self._leg.sample(view.t_s)
        if self._leg.done(view.t_s) and not self._stages:
            delay = self.ctx.params.get("RTL_LAND_DELAY")
            if self._hover_until is None:
                self._hover_until = view.t_s + (math.inf if delay < 0 else delay)
            if view.t_s >= self._hover_until:
                self._land = Land(self.ctx, view)
        return Guidance(sample, PHASE_AIR, heading_ned_rad=travel_heading(self._leg))
