"""A minimal stand-in for simlink.autopilot.Autopilot: enough to test the MAVLink face alone.

It keeps the interface of docs/interfaces.md (mode, arm/disarm, set_mode, takeoff, land, rtl,
start_mission, offboard_setpoint, missions, params, update, drain_events, landed_state,
system_status) with trivial behaviour, so protocol tests do not depend on the autopilot's flight
logic. Flights are tested against the real autopilot in tests/integration.
"""

from __future__ import annotations

from mission.mavlink.vocabulary import MavResult, MavSeverity
from simlink.autopilot.events import CommandOutcome, StatusText
from simlink.autopilot.mission_store import MissionStore
from simlink.autopilot.params_px4 import ParamStore
from simlink.autopilot.px4_modes import FlightMode
from simlink.control import Setpoint


class FakeAutopilot:
    def __init__(self, sim):
        self.sim = sim
        self.mode = FlightMode.HOLD
        self.missions = MissionStore()
        self.params = ParamStore()
        self.events = []
        self.calls = []
        self.setpoints = []
        self.landed_state = 1
        self.system_status = 3

    def _ok(self, name, *args):
        self.calls.append((name, *args))
        return CommandOutcome.ok()

    def arm(self, force=False):
        self.calls.append(("arm", force))
        if not self.sim.landed and not force:
            return CommandOutcome(MavResult.TEMPORARILY_REJECTED, "Arming denied: in air")
        self.sim.arm()
        return CommandOutcome.ok()

    def disarm(self, force=False):
        self.calls.append(("disarm", force))
        if not self.sim.landed and not force:
            return CommandOutcome(MavResult.TEMPORARILY_REJECTED,
                                  "Disarming denied: not landed")
        self.sim.disarm()
        return CommandOutcome.ok()

    def set_mode(self, mode):
        self.calls.append(("set_mode", mode))
        if mode is FlightMode.OFFBOARD and not self.setpoints:
            return CommandOutcome(MavResult.TEMPORARILY_REJECTED, "Switching to Offboard "
                                  "denied: no setpoints")
        self.mode = mode
        return CommandOutcome.ok()

    def takeoff(self, height_m):
        self.calls.append(("takeoff", height_m))
        self.mode = FlightMode.TAKEOFF
        p = self.sim.pos_ned_m
        self.sim.set_setpoint(Setpoint(pos_ned_m=(p[0], p[1], -(height_m or 2.5))))
        return CommandOutcome.ok()

    def land(self):
        self.mode = FlightMode.LAND
        return self._ok("land")

    def rtl(self):
        self.mode = FlightMode.RTL
        return self._ok("rtl")

    def reposition(self, lat_deg, lon_deg, alt_amsl_m, *, speed_m_s, yaw_deg, change_mode):
        self.calls.append(("reposition", lat_deg, lon_deg, alt_amsl_m, speed_m_s, yaw_deg,
                           change_mode))
        return CommandOutcome(MavResult.ACCEPTED if change_mode else MavResult.UNSUPPORTED, "")

    def change_speed(self, speed_type, speed_m_s):
        return self._ok("change_speed", speed_type, speed_m_s)

    def start_mission(self, seq=None):
        if not self.missions.items(0):
            return CommandOutcome(MavResult.DENIED, "Mission rejected: no mission")
        self.mode = FlightMode.MISSION
        return self._ok("start_mission", seq)

    def set_mission_current(self, seq):
        try:
            self.missions.set_current(seq)
        except ValueError as e:
            return CommandOutcome(MavResult.DENIED, str(e))
        return CommandOutcome.ok()

    def offboard_setpoint(self, sp, t_s):
        self.setpoints.append((t_s, sp))
        if self.mode is FlightMode.OFFBOARD and sp.pos_ned_m is not None:
            self.sim.set_setpoint(Setpoint(pos_ned_m=tuple(sp.pos_ned_m)))

    def update(self, t_s):
        self.landed_state = 1 if self.sim.landed else 2
        self.system_status = 4 if self.sim.armed else 3

    def say(self, text):
        self.events.append(StatusText(MavSeverity.INFO, text))

    def drain_events(self):
        ev, self.events = self.events, []
        return ev
