"""What the autopilot watches every tick: the land detector, crash, offboard loss, geofence,
auto-disarm (PX4's commander: its land detector, failsafe checks and auto-disarm).

:class:`Supervision` is a part of :class:`~simlink.autopilot.autopilot.Autopilot` (a base
class; it keeps no state of its own): :meth:`Autopilot.update` calls ``_detect_land``,
``_on_crash``, ``_check_offboard``, ``_check_geofence`` and ``_auto_disarm`` once per control
tick, before and after guidance. The actions themselves (which mode a failsafe flies) are
:mod:`simlink.autopilot.failsafe`'s; the mode switch and the disarm are the autopilot's
(``_enter``, ``_do_disarm``, ``_say``).
"""

from __future__ import annotations

import abc
import logging
from typing import TYPE_CHECKING

from mission.core.frames import ned_to_enu
from mission.mavlink.vocabulary import MavSeverity
from simlink.autopilot.events import ArmedChanged, Event, Failsafe
from simlink.autopilot.failsafe import (
    ACTION_MODE,
    geofence_action,
    geofence_action_set,
    geofence_breach,
    offboard_loss_action,
)
from simlink.autopilot.fence import BREACH_TEXT
from simlink.autopilot.modes import PHASE_TAKEOFF, NavContext
from simlink.autopilot.offboard import ProofOfLife
from simlink.autopilot.params_px4 import ParamStore
from simlink.autopilot.px4_modes import FlightMode

if TYPE_CHECKING:
    from simlink.control import Setpoint
    from simlink.vehicle.sim import Simulation

log = logging.getLogger(__name__)

#: the simulator's "landed" must hold this long before the autopilot calls it a landing: PX4's
#: land detector (ground contact, maybe landed, landed, each with its hysteresis, while the
#: thrust winds down) took 1.4-7.1 s after the end of the descent on PX4 SITL (5 runs)
LAND_DETECT_S = 2.0


class Supervision(abc.ABC):
    """The per-tick checks of :class:`~simlink.autopilot.autopilot.Autopilot` (its base class).

    They read and set the autopilot's state named below and act through its ``_enter``,
    ``_do_disarm`` and ``_say``, which the autopilot implements (abstract here).
    """

    sim: Simulation
    params: ParamStore
    ctx: NavContext
    offboard: ProofOfLife
    mode: FlightMode
    position_target: Setpoint | None
    _events: list[Event]
    _t_s: float
    _landed: bool
    _landed_since: float | None
    _took_off: bool
    _armed_t_s: float | None
    _phase: str
    _failsafe: str | None
    _fence_breached: bool
    _after_landing: FlightMode | None
    _crash_handled: bool

    @property
    @abc.abstractmethod
    def armed(self) -> bool:
        ...

    @abc.abstractmethod
    def _enter(self, mode: FlightMode, reason: str) -> None:
        ...

    @abc.abstractmethod
    def _do_disarm(self, reason: str) -> None:
        ...

    @abc.abstractmethod
    def _say(self, severity: MavSeverity, text: str) -> None:
        ...

    def _detect_land(self, t: float) -> None:
        if self.sim.landed:
            if self._landed_since is None:
                self._landed_since = t
            if not self._landed and t - self._landed_since >= LAND_DETECT_S:
                self._landed = True
                log.info("landed at t = %.2f s", t)
        else:
            self._landed_since = None
            if self._landed:
                log.info("in air at t = %.2f s", t)
            self._landed = False
            if self.armed:
                self._took_off = True

    def _on_crash(self) -> None:
        if self._crash_handled:
            return
        self._crash_handled = True
        crash = self.sim.crashed
        what = getattr(crash, "what", "crash")
        self._failsafe = f"crash: {what}"
        self._events.append(Failsafe(f"crash: {what}", "motors off", self._t_s))
        self._say(MavSeverity.EMERGENCY, f"Crash detected: {what}")
        if self.sim.armed:
            self._do_disarm("crash")
        else:
            self._events.append(ArmedChanged(False, "crash"))
        self.position_target = None

    def _check_offboard(self, t: float) -> None:
        # PX4's failsafes act on an armed vehicle only: a client that stops streaming after the
        # disarm at touchdown triggers nothing
        if (self.mode is FlightMode.OFFBOARD and self.armed
                and self.offboard.age_s(t) > self.params.get("COM_OF_LOSS_T")):
            self._offboard_lost(t)

    def _offboard_lost(self, t: float) -> None:
        name = offboard_loss_action(self.params)
        log.warning("offboard lost at t = %.2f s: %s", t, name)
        self._failsafe_action("offboard signal lost", name, t,
                              f"Failsafe: offboard lost, {name}")

    def _failsafe_action(self, reason: str, name: str, t: float, text: str) -> None:
        """Act on a failsafe: Hold / Return / Land, or motors off (Terminate, Disarm)."""
        self._failsafe = reason
        self._events.append(Failsafe(reason, name, t))
        self._say(MavSeverity.CRITICAL, text)
        mode = ACTION_MODE.get(name)
        if mode is None:
            self._enter(FlightMode.HOLD, "failsafe")
            if self.armed:
                self._do_disarm("failsafe " + name.lower())
        else:
            self._enter(mode, "failsafe")

    def _geofence_text(self) -> str | None:
        """PX4's text for the geofence the vehicle is outside, or None: the uploaded fence's
        shapes first (PX4's violation reasons: fence, then altitude, then distance)."""
        if self.ctx.fence and not self.ctx.fence.allows(ned_to_enu(self.sim.pos_ned_m)):
            return BREACH_TEXT
        what = geofence_breach(self.params, self.sim.pos_ned_m, self.ctx.home_ned_m)
        return None if what is None else f"Geofence: exceeding {what}"

    def _check_geofence(self, t: float) -> None:
        """The uploaded fence, GF_MAX_HOR_DIST / GF_MAX_VER_DIST about home, armed and in the
        air: GF_ACTION once per breach (back inside, or disarmed, re-arms it)."""
        text = (self._geofence_text() if self.armed and not self._landed
                and geofence_action_set(self.params) else None)
        if text is None or self._fence_breached:
            self._fence_breached = text is not None
            return
        self._fence_breached = True
        name = geofence_action(self.params)
        log.warning("geofence breached at t = %.2f s: %s (%s)", t, text, name or "warning")
        self._say(MavSeverity.CRITICAL, text)
        if name is not None:
            self._failsafe_action("geofence: " + text.removeprefix("Geofence: "), name, t,
                                  "Failsafe activated")

    def _auto_disarm(self, t: float) -> None:
        if not self.armed or not self._landed or self._landed_since is None:
            return
        if self._took_off:
            delay = self.params.get("COM_DISARM_LAND")
            since = max(self._landed_since + LAND_DETECT_S, self._armed_t_s or 0.0)
            if delay > 0 and t - since >= delay:
                self._took_off = False
                self._do_disarm("auto-disarm after landing")
                # landed and disarmed after a commanded Land / RTL, PX4 reports the mode the user
                # had chosen before it (measured: Hold after an RTL from Hold, Offboard after a
                # Land from a geofence Hold entered in Offboard)
                back = self._after_landing
                if self.mode in (FlightMode.LAND, FlightMode.RTL) and back is not None:
                    self._after_landing = None
                    self._enter(back, "landed")
        else:
            delay = self.params.get("COM_DISARM_PRFLT")
            busy = self._phase == PHASE_TAKEOFF
            if delay > 0 and self._armed_t_s is not None and not busy \
                    and t - self._armed_t_s >= delay:
                self._do_disarm("auto-disarm: no takeoff")
