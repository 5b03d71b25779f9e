"""Any sequence of commands, raw parameters and setpoints: the autopilot never raises, stays
consistent with the vehicle, and keeps its PX4 invariants (hypothesis state machine)."""

from __future__ import annotations

import math

import numpy as np
from autopilot_harness import Flight, item_at
from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from mission.mavlink.vocabulary import MavLandedState, MavState
from simlink.autopilot import (
    CommandOutcome,
    Event,
    FlightMode,
    OffboardSetpointError,
    setpoint_from_type_mask,
)
from simlink.autopilot.mission_store import MissionStoreError

raw = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from(
    [0.0, 1.0, 3.0, 4.0, 6.0, 129.0, 21196.0, math.nan]))
coord = st.floats(-60, 60)


class AutopilotMachine(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.f = Flight({"RTL_RETURN_ALT": 8.0, "COM_DISARM_PRFLT": 4.0})
        self.f.ap.missions.set_items(0, [item_at(0, 22, (0, 0, 3.0)),
                                         item_at(1, 16, (6.0, 3.0, 4.0), param2=0.5),
                                         item_at(2, 2000), item_at(3, 21, (6.0, 3.0, 0.0))])

    @rule(seconds=st.floats(0.02, 1.5))
    def fly(self, seconds: float) -> None:
        self.f.run(seconds)
        ap, sim = self.f.ap, self.f.sim
        sp = ap.position_target
        if sp is not None and sp.pos_ned_m is not None and ap.mode is not FlightMode.OFFBOARD:
            # auto modes never command a far-away step
            assert np.linalg.norm(np.asarray(sp.pos_ned_m) - sim.pos_ned_m) < 3.0
        if not ap.armed:
            assert sp is None                      # nothing is flown while disarmed

    @rule(p1=raw, p2=raw)
    def arm_disarm(self, p1: float, p2: float) -> None:
        assert isinstance(self.f.ap.arm_disarm(p1, p2), CommandOutcome)

    @rule(p1=raw, p2=raw, p3=raw)
    def do_set_mode(self, p1: float, p2: float, p3: float) -> None:
        out = self.f.ap.do_set_mode(p1, p2, p3)
        assert isinstance(out, CommandOutcome)

    @rule(cmd=st.sampled_from(["land", "rtl", "hold"]))
    def simple(self, cmd: str) -> None:
        assert getattr(self.f.ap, cmd)().result is not None

    @rule(height=st.one_of(st.none(), st.floats(-5, 20), st.just(math.nan)))
    def takeoff(self, height: float | None) -> None:
        self.f.ap.takeoff(height)

    @rule(seq=st.one_of(st.none(), st.integers(-3, 6)))
    def start_mission(self, seq: int | None) -> None:
        self.f.ap.start_mission(seq)

    @rule(seq=st.integers(-2, 6))
    def set_current(self, seq: int) -> None:
        self.f.ap.set_mission_current(seq)

    @rule(n=st.integers(0, 3))
    def upload(self, n: int) -> None:
        try:
            self.f.ap.missions.set_items(0, [item_at(i, 16, (3.0 * i, 0.0, 3.0)) for i in range(n)])
        except MissionStoreError:
            raise AssertionError("valid plan refused") from None

    @rule(mask=st.sampled_from([2552, 2503, 3135, 2496, 2048, 1479, 0, 4095, 511]),
          frame=st.sampled_from([1, 8, 7]), x=coord, y=coord, z=st.floats(-20, 0),
          seconds=st.floats(0.0, 2.0))
    def offboard(self, mask: int, frame: int, x: float, y: float, z: float,
                 seconds: float) -> None:
        try:
            sp = setpoint_from_type_mask(mask, frame, (x, y, z), (x / 20, y / 20, z / 20),
                                         (0.1, 0.0, 0.0), 0.3, 0.1,
                                         vehicle_yaw_ned_rad=self.f.sim.euler_rad[2])
        except OffboardSetpointError:
            return

        def feed(t: float) -> None:
            self.f.ap.offboard_setpoint(sp, t)

        feed(self.f.t_s)
        self.f.ap.set_mode(FlightMode.OFFBOARD)
        self.f.run(seconds, feed)

    @invariant()
    def consistent(self) -> None:
        ap, sim = self.f.ap, self.f.sim
        assert isinstance(ap.mode, FlightMode)
        assert not ap.mode.needs_manual_control
        assert ap.armed == sim.armed
        if sim.crashed is not None:
            assert not ap.armed
        if not ap.armed:
            assert ap.system_status in (MavState.STANDBY, MavState.EMERGENCY)
        assert isinstance(ap.landed_state, MavLandedState)
        assert all(isinstance(e, Event.__args__) for e in ap.drain_events())
        assert np.all(np.isfinite(sim.pos_ned_m))


AutopilotMachine.TestCase.settings = settings(max_examples=12, stateful_step_count=25,
                                              deadline=None)
test_autopilot_state_machine = AutopilotMachine.TestCase
