"""The autopilot state machine on the real Simulation: arming, modes, takeoff/land/RTL,
offboard proof of life and loss failsafes, auto-disarm, crash."""

from __future__ import annotations

import math

import numpy as np
import pytest
from autopilot_harness import Flight, item_at

from mission.mavlink.vocabulary import MavLandedState, MavResult, MavSeverity, MavState
from simlink.autopilot import (
    ArmedChanged,
    Failsafe,
    FlightMode,
    ModeChanged,
    StatusText,
    setpoint_from_type_mask,
    takeoff_height_from_param7,
)
from simlink.autopilot.supervision import LAND_DETECT_S


def airborne(height_m: float = 5.0, params: dict | None = None) -> Flight:
    f = Flight(params)
    assert f.ap.arm().accepted
    assert f.ap.takeoff(height_m).accepted
    f.run_until(lambda: f.ap.mode is FlightMode.HOLD, 30)
    f.run(1.0)
    return f


def test_boots_landed_disarmed_in_hold(flight: Flight) -> None:
    flight.run(0.5)
    ap = flight.ap
    assert ap.mode is FlightMode.HOLD
    assert ap.landed_state == MavLandedState.ON_GROUND
    assert ap.system_status == MavState.STANDBY
    assert not ap.armed and ap.prearm_ok
    assert ap.position_target is None


def test_arm_and_disarm_on_the_ground(flight: Flight) -> None:
    out = flight.ap.arm()
    assert out.result == MavResult.ACCEPTED
    assert flight.ap.system_status == MavState.ACTIVE
    assert flight.ap.arm().accepted                         # redundant arm is fine
    flight.run(0.5)
    assert flight.ap.disarm().accepted and not flight.sim.armed
    assert [e.armed for e in flight.of(ArmedChanged)] == [True, False]


def test_arm_disarm_raw_params_are_nan_safe(flight: Flight) -> None:
    assert flight.ap.arm_disarm(math.nan, math.nan).result == MavResult.DENIED
    assert flight.ap.arm_disarm(1.0, math.nan).accepted
    assert flight.ap.arm_disarm(0.0, 21196.0).accepted


def test_in_air_disarm_and_arm_need_force() -> None:
    f = airborne(5.0)
    out = f.ap.disarm()
    assert out.result == MavResult.TEMPORARILY_REJECTED and "not landed" in out.text
    assert f.ap.armed
    assert out.text.startswith("Disarming denied")
    assert f.ap.disarm(force=True).accepted                 # 21196: motors off in the air
    assert not f.sim.armed
    out = f.ap.arm()
    assert out.result == MavResult.TEMPORARILY_REJECTED and "not landed" in out.text
    f.run_until(lambda: f.sim.crashed is not None or f.ap.landed, 10)


def test_forced_disarm_in_the_air_ends_in_a_crash_report() -> None:
    f = airborne(8.0)
    f.ap.disarm(force=True)
    f.run_until(lambda: f.sim.crashed is not None, 10)
    f.run(0.2)
    assert f.ap.system_status == MavState.EMERGENCY
    assert any(isinstance(e, Failsafe) and "crash" in e.reason for e in f.events)
    assert not f.ap.arm().accepted


@pytest.mark.parametrize("mode", [FlightMode.MANUAL, FlightMode.POSCTL, FlightMode.ALTCTL,
                                  FlightMode.STABILIZED, FlightMode.ACRO, FlightMode.READY])
def test_stick_modes_rejected_without_manual_control(flight: Flight, mode: FlightMode) -> None:
    out = flight.ap.set_mode(mode)
    assert out.result == MavResult.TEMPORARILY_REJECTED
    assert flight.ap.mode is FlightMode.HOLD


def test_mode_preconditions(flight: Flight) -> None:
    ap = flight.ap
    # PX4 (measured) without a mission: disarmed, Mission mode is entered but arming refused;
    # armed, the mode is ACKed but not entered, a STATUSTEXT saying it is not available
    assert ap.set_mode(FlightMode.MISSION).accepted and ap.mode is FlightMode.MISSION
    assert ap.arm().result == MavResult.TEMPORARILY_REJECTED
    assert ap.start_mission().result == MavResult.DENIED
    assert ap.set_mode(FlightMode.HOLD).accepted and ap.arm().accepted
    out = ap.set_mode(FlightMode.MISSION)
    assert out.accepted and out.text == "Switching to Mission is currently not available"
    assert ap.mode is FlightMode.HOLD
    assert ap.disarm().accepted
    ap.drain_events()
    assert "setpoint" in ap.set_mode(FlightMode.OFFBOARD).text
    assert ap.do_set_mode(math.nan, math.nan, math.nan).result == MavResult.TEMPORARILY_REJECTED
    assert ap.do_set_mode(1, 4, 6).accepted and ap.mode is FlightMode.LAND   # always allowed
    assert ap.do_set_mode(1, 4, 3).accepted and ap.mode is FlightMode.HOLD
    modes = [(e.old, e.new) for e in ap.drain_events() if isinstance(e, ModeChanged)]
    assert modes == [(FlightMode.HOLD, FlightMode.LAND), (FlightMode.LAND, FlightMode.HOLD)]


def test_takeoff_to_mis_takeoff_alt_then_hold(flight: Flight) -> None:
    flight.ap.params.set("MIS_TAKEOFF_ALT", 4.0)
    flight.ap.arm()
    assert flight.ap.takeoff().accepted
    flight.run(0.9)                   # COM_SPOOLUP_TIME 1 s: the motors spin up, no climb
    assert flight.ap.spooling_up and flight.ap.landed_state == MavLandedState.ON_GROUND
    assert flight.sim.pos_ned_m[2] == 0.0
    flight.run(1.1)
    assert flight.ap.landed_state == MavLandedState.TAKEOFF
    assert flight.ap.mode is FlightMode.TAKEOFF
    flight.run_until(lambda: flight.ap.mode is FlightMode.HOLD, 20)
    flight.run(2.0)
    assert -flight.sim.pos_ned_m[2] == pytest.approx(4.0, abs=0.1)
    assert flight.ap.landed_state == MavLandedState.IN_AIR
    assert np.linalg.norm(flight.sim.vel_ned_m_s) < 0.05
    # the climb never exceeded MPC_TKO_SPEED by much and did not overshoot
    assert flight.max_speed_m_s < 1.5 * 1.15
    reasons = [e.reason for e in flight.of(ModeChanged)]
    assert reasons == ["command", "takeoff done"]


def test_takeoff_while_disarmed_waits_for_arming(flight: Flight) -> None:
    assert flight.ap.takeoff(3.0).accepted
    flight.run(2.0)
    assert flight.ap.landed and flight.sim.pos_ned_m[2] == 0.0
    flight.ap.arm()
    flight.run_until(lambda: flight.ap.mode is FlightMode.HOLD, 20)
    assert -flight.sim.pos_ned_m[2] == pytest.approx(3.0, abs=0.5)


def test_takeoff_altitude_validation_and_param7() -> None:
    f = Flight()
    assert f.ap.takeoff(-3.0).result == MavResult.DENIED
    assert f.ap.takeoff(math.nan).result == MavResult.DENIED
    assert takeoff_height_from_param7(math.nan, 488.0) is None
    assert takeoff_height_from_param7(498.0, 488.0) == pytest.approx(10.0)   # AMSL
    assert takeoff_height_from_param7(10.0, 488.0) == pytest.approx(10.0)    # relative


def test_land_then_auto_disarm_after_com_disarm_land() -> None:
    f = airborne(5.0)
    assert f.ap.land().accepted
    f.run(1.0)
    assert f.ap.landed_state == MavLandedState.LANDING
    t_touch = f.run_until(lambda: f.sim.landed, 30)
    t_landed = f.run_until(lambda: f.ap.landed, 10)
    assert t_landed - t_touch == pytest.approx(LAND_DETECT_S, abs=0.1)   # the land detector
    assert f.ap.landed_state == MavLandedState.ON_GROUND
    t_disarm = f.run_until(lambda: not f.ap.armed, 10)
    assert t_disarm - t_landed == pytest.approx(2.0, abs=0.1)            # COM_DISARM_LAND
    assert f.ap.landed_state == MavLandedState.ON_GROUND
    assert f.ap.mode is FlightMode.HOLD            # Land from Hold: back to Hold, as PX4 reports
    assert any(isinstance(e, ArmedChanged) and "after landing" in e.reason for e in f.events)
    # touchdown was gentle: the final descent at MPC_LAND_SPEED
    assert f.sim.crashed is None


def test_preflight_auto_disarm_when_no_takeoff(flight: Flight) -> None:
    flight.ap.params.set("COM_DISARM_PRFLT", 3.0)
    flight.ap.arm()
    t = flight.run_until(lambda: not flight.ap.armed, 10)
    assert t == pytest.approx(3.0, abs=0.05)
    assert "no takeoff" in flight.of(ArmedChanged)[-1].reason


def test_hold_brakes_and_stays() -> None:
    f = airborne(5.0)
    f.ap.offboard_setpoint(setpoint_from_type_mask(2503, 1, vel_m_s=(3.0, 0.0, 0.0)), f.t_s)
    f.run(0.05)

    def feed(t: float) -> None:
        f.ap.offboard_setpoint(setpoint_from_type_mask(2503, 1, vel_m_s=(3.0, 0.0, 0.0)), t)

    assert f.ap.set_mode(FlightMode.OFFBOARD).accepted
    f.run(3.0, feed)
    assert f.sim.vel_ned_m_s[0] == pytest.approx(3.0, abs=0.2)
    assert f.ap.set_mode(FlightMode.HOLD).accepted
    f.run(4.0, feed)                                     # still streaming: Hold wins
    x = f.sim.pos_ned_m.copy()
    f.run(2.0, feed)
    assert np.linalg.norm(f.sim.pos_ned_m - x) < 0.05
    assert np.linalg.norm(f.sim.vel_ned_m_s) < 0.05


def test_rtl_climbs_returns_and_lands() -> None:
    f = airborne(5.0, {"RTL_RETURN_ALT": 12.0, "RTL_DESCEND_ALT": 6.0})
    far = (25.0, -10.0)

    def feed(t: float) -> None:
        f.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(*far, -5.0)), t)

    feed(f.t_s)
    f.ap.set_mode(FlightMode.OFFBOARD)
    f.run_until(lambda: np.linalg.norm(f.sim.pos_ned_m[:2] - far) < 0.2, 30, feed)
    assert f.ap.rtl().accepted
    top = 0.0
    while f.ap.armed:
        f.tick()
        top = max(top, -f.sim.pos_ned_m[2])
        assert f.t_s < 120
    assert top == pytest.approx(12.0, abs=0.3)
    assert np.linalg.norm(f.sim.pos_ned_m[:2]) < 0.3        # home
    assert f.sim.crashed is None
    # RTL until the auto-disarm, then back to the mode chosen before it (PX4, measured: Offboard
    # after a Land commanded from Offboard)
    assert f.ap.mode is FlightMode.OFFBOARD
    assert [(e.old, e.new, e.reason) for e in f.of(ModeChanged)][-1] == (
        FlightMode.RTL, FlightMode.OFFBOARD, "landed")


def test_rtl_near_home_does_not_climb() -> None:
    f = airborne(4.0, {"RTL_RETURN_ALT": 30.0})
    f.ap.rtl()
    top = 0.0
    while f.ap.armed:
        f.tick()
        top = max(top, -f.sim.pos_ned_m[2])
        assert f.t_s < 60
    assert top < 4.3
    assert f.ap.mode is FlightMode.HOLD      # RTL from Hold, landed and disarmed: Hold (PX4)


# --- offboard ---------------------------------------------------------------------------------
class Streamer:
    """Feeds position setpoints at ``rate_hz`` until ``stop_at_s``."""

    def __init__(self, f: Flight, pos=(0.0, 0.0, -3.0), rate_hz: float = 20.0):
        self.f, self.pos, self.period = f, pos, 1.0 / rate_hz
        self.next_t = 0.0
        self.stop_at_s = math.inf
        self.last_sent = -math.inf

    def __call__(self, t: float) -> None:
        if t >= self.next_t and t < self.stop_at_s:
            sp = setpoint_from_type_mask(2552, 1, pos_m=self.pos, yaw_rad=0.5)
            self.f.ap.offboard_setpoint(sp, t)
            self.last_sent = t
            self.next_t = t + self.period - 1e-9


def offboard_flight(params: dict | None = None) -> tuple[Flight, Streamer]:
    f = Flight(params)
    s = Streamer(f)
    f.run(1.1, s)                                           # stream first, as PX4 asks
    assert f.ap.set_mode(FlightMode.OFFBOARD).accepted
    assert f.ap.arm().accepted
    f.run_until(lambda: abs(f.sim.pos_ned_m[2] + 3.0) < 0.05, 15, s)
    f.run(2.0, s)
    return f, s


def test_offboard_flies_the_setpoint_and_echoes_it() -> None:
    f, s = offboard_flight()
    np.testing.assert_allclose(f.sim.pos_ned_m, (0.0, 0.0, -3.0), atol=0.05)
    assert f.sim.euler_rad[2] == pytest.approx(0.5, abs=0.02)
    assert f.ap.position_target.pos_ned_m == pytest.approx((0.0, 0.0, -3.0))
    assert f.ap.landed_state == MavLandedState.IN_AIR


def test_offboard_rejected_when_stream_too_slow(flight: Flight) -> None:
    s = Streamer(flight, rate_hz=1.5)
    flight.run(3.0, s)
    flight.run(0.55)
    assert flight.ap.set_mode(FlightMode.OFFBOARD).result == MavResult.TEMPORARILY_REJECTED
    flight.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(0, 0, -2)), flight.t_s)
    assert flight.ap.set_mode(FlightMode.OFFBOARD).accepted
    flight.ap.set_mode(FlightMode.HOLD)
    flight.run(0.6)
    assert flight.ap.arm().accepted                          # Hold: no stream needed
    flight.ap.disarm()
    flight.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(0, 0, -2)), flight.t_s)
    flight.ap.set_mode(FlightMode.OFFBOARD)
    flight.run(0.6)
    assert "offboard" in flight.ap.arm().text.lower()        # arming in OFFBOARD needs a stream


def test_offboard_loss_returns_after_com_of_loss_t() -> None:
    """PX4 without manual control: COM_OBL_RC_ACT 0 (Position) cannot run, the failsafe falls
    back to NAV_RCL_ACT (2, Return) at once; RTL lands and disarms."""
    f, s = offboard_flight({"RTL_RETURN_ALT": 8.0})
    s.stop_at_s = f.t_s
    t_fail = f.run_until(lambda: f.ap.mode is not FlightMode.OFFBOARD, 5)
    assert t_fail - s.last_sent == pytest.approx(1.0, abs=0.05)     # COM_OF_LOSS_T
    assert f.ap.mode is FlightMode.RTL
    assert f.ap.system_status == MavState.CRITICAL
    fs = f.of(Failsafe)
    assert fs and fs[0].reason == "offboard signal lost" and fs[0].action == "Return"
    assert any(isinstance(e, StatusText) and e.severity <= MavSeverity.CRITICAL
               and "offboard" in e.text.lower() for e in f.events)
    f.run_until(lambda: not f.ap.armed, 60)
    assert f.sim.crashed is None and f.ap.landed
    assert np.linalg.norm(f.sim.pos_ned_m[:2]) < 0.5          # back home


@pytest.mark.parametrize("rcl,mode", [(1, FlightMode.HOLD), (3, FlightMode.LAND),
                                      (0, FlightMode.RTL)])
def test_offboard_loss_without_manual_control_follows_nav_rcl_act(rcl: int,
                                                                  mode: FlightMode) -> None:
    f, s = offboard_flight({"NAV_RCL_ACT": rcl, "COM_OF_LOSS_T": 0.5})
    s.stop_at_s = f.t_s
    f.run_until(lambda: f.ap.mode is not FlightMode.OFFBOARD, 5)
    assert f.ap.mode is mode


def test_offboard_stream_stopped_after_disarm_is_no_failsafe(flight: Flight) -> None:
    """PX4's failsafes act on an armed vehicle only: a client that stops streaming after the
    disarm at touchdown leaves the vehicle in OFFBOARD, disarmed, with no failsafe."""
    s = Streamer(flight, pos=(0.0, 0.0, 0.5), rate_hz=20.0)  # a setpoint below the ground
    flight.run(1.5, s)
    assert flight.ap.set_mode(FlightMode.OFFBOARD).accepted
    assert flight.ap.arm().accepted
    flight.run(0.3, s)
    assert flight.ap.disarm().accepted and not flight.ap.armed
    flight.run(3.0)                                          # no stream for 3 x COM_OF_LOSS_T
    assert flight.ap.mode is FlightMode.OFFBOARD
    assert not flight.of(Failsafe) and flight.ap.failsafe is None


def test_offboard_stream_back_during_the_failsafe_does_not_reenter_offboard() -> None:
    f, s = offboard_flight()
    s.stop_at_s = f.t_s
    f.run_until(lambda: f.ap.mode is FlightMode.RTL, 5)
    s.stop_at_s = math.inf                                   # the link comes back
    f.run(3.0, s)
    assert f.ap.mode is FlightMode.RTL                       # no automatic re-entry
    assert f.ap.set_mode(FlightMode.OFFBOARD).accepted       # the client takes over again
    f.run(0.5, s)
    assert f.ap.failsafe is None and f.ap.system_status == MavState.ACTIVE


@pytest.mark.parametrize("action,mode", [(3, FlightMode.RTL), (4, FlightMode.LAND),
                                         (5, FlightMode.HOLD)])
def test_offboard_loss_action_follows_com_obl_rc_act(action: int, mode: FlightMode) -> None:
    f, s = offboard_flight({"COM_OBL_RC_ACT": action, "COM_OF_LOSS_T": 0.5,
                            "RTL_RETURN_ALT": 5.0})
    s.stop_at_s = f.t_s
    t = f.run_until(lambda: f.ap.mode is not FlightMode.OFFBOARD, 5)
    assert t - s.last_sent == pytest.approx(0.5, abs=0.05)
    assert f.ap.mode is mode


def test_offboard_velocity_in_body_frame_moves_along_heading() -> None:
    f = airborne(4.0)
    heading = f.sim.euler_rad[2]

    def feed(t: float) -> None:
        sp = setpoint_from_type_mask(1479, 8, vel_m_s=(2.0, 0.0, 0.0), yaw_rate_rad_s=0.0,
                                     vehicle_yaw_ned_rad=f.sim.euler_rad[2])
        f.ap.offboard_setpoint(sp, t)

    feed(f.t_s)
    f.ap.set_mode(FlightMode.OFFBOARD)
    f.run(4.0, feed)
    v = f.sim.vel_ned_m_s
    assert math.atan2(v[1], v[0]) == pytest.approx(heading, abs=0.05)
    assert math.hypot(v[0], v[1]) == pytest.approx(2.0, abs=0.15)


# --- spool-up, takeoff ramp, geofence (PX4 SITL v1.18-dev, docs/conformance.md) --------------
def test_takeoff_waits_for_the_spool_up_then_ramps_the_climb(flight: Flight) -> None:
    limits = flight.ap.ctx.limits
    # PX4's ramp: the upward speed limit grows from -g / 4 to MPC_TKO_SPEED over MPC_TKO_RAMP_T
    assert limits.takeoff_delay_s == pytest.approx(3.0 * 2.4525 / (2.4525 + 1.5), rel=1e-3)
    assert limits.takeoff_acc_m_s2 == pytest.approx((2.4525 + 1.5) / 3.0, rel=1e-3)
    flight.ap.arm()
    flight.ap.takeoff(5.0)
    flight.run(1.0 + limits.takeoff_delay_s - 0.1)     # spool-up + the ramp below zero
    assert -flight.sim.pos_ned_m[2] < 0.02
    t_lift = flight.run_until(lambda: -flight.sim.pos_ned_m[2] > 0.3, 5)
    assert 1.0 + limits.takeoff_delay_s < t_lift < 1.0 + 3.0
    flight.run_until(lambda: flight.ap.mode is FlightMode.HOLD, 15)
    assert flight.max_speed_m_s < 1.5 * 1.15


def test_offboard_waits_for_the_spool_up(flight: Flight) -> None:
    s = Streamer(flight)
    flight.run(1.1, s)
    assert flight.ap.set_mode(FlightMode.OFFBOARD).accepted and flight.ap.arm().accepted
    flight.run(0.9, s)
    assert flight.ap.spooling_up and flight.sim.pos_ned_m[2] == 0.0
    flight.run_until(lambda: -flight.sim.pos_ned_m[2] > 1.0, 5, s)


def _fly_east(f: Flight, to_m: float, s_max: float = 30.0) -> None:
    """OFFBOARD at 3 m high, the setpoint moving east at 3 m/s up to ``to_m`` (the geofence
    session of docs/conformance.md)."""
    t0 = f.t_s

    def feed(t: float) -> None:
        east = min(to_m, 3.0 * (t - t0))
        f.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(0.0, east, -3.0)), t)

    feed(f.t_s)
    assert f.ap.set_mode(FlightMode.OFFBOARD).accepted
    f.run_until(lambda: f.ap.mode is not FlightMode.OFFBOARD, s_max, feed)
    f.run(4.0, feed)                                     # still streaming: the failsafe wins


def test_geofence_breach_holds_short_of_the_target() -> None:
    f = airborne(3.0, {"GF_MAX_HOR_DIST": 10.0})
    _fly_east(f, 25.0)
    assert f.ap.mode is FlightMode.HOLD                  # GF_ACTION 2 (PX4's default)
    east = float(f.sim.pos_ned_m[1])
    assert 10.0 < east < 14.0                            # braked from the fence
    fs = f.of(Failsafe)
    assert fs[-1].action == "Hold" and fs[-1].reason.startswith("geofence")
    assert any(isinstance(e, StatusText) and "Geofence" in e.text for e in f.events)
    assert f.ap.land().accepted                          # the client may land out there
    f.run_until(lambda: not f.ap.armed, 40)
    assert len(f.of(Failsafe)) == 1
    # landed and disarmed: back to Offboard, the mode chosen before (the Hold was a failsafe's),
    # as PX4 reports it
    assert f.ap.mode is FlightMode.OFFBOARD


def _fence_square(half_m: float, cmd: int = 5001, centre=(0.0, 0.0), start: int = 0) -> list:
    """An inclusion (5001) or exclusion (5002) square fence polygon about ``centre`` (ENU)."""
    cx, cy = centre
    corners = [(cx - half_m, cy - half_m), (cx + half_m, cy - half_m),
               (cx + half_m, cy + half_m), (cx - half_m, cy + half_m)]
    return [item_at(start + k, cmd, (x, y, 0.0), param1=4.0, frame=0)
            for k, (x, y) in enumerate(corners)]


def test_leaving_the_uploaded_fence_polygon_holds_with_pxs_texts() -> None:
    f = airborne(3.0)
    f.ap.missions.set_items(1, _fence_square(12.0))
    f.run(0.5)
    _fly_east(f, 25.0)
    assert f.ap.mode is FlightMode.HOLD                  # GF_ACTION 2 (PX4's default)
    east = float(f.sim.pos_ned_m[1])
    assert 12.0 < east < 16.0                            # braked from the fence
    texts = [e.text for e in f.of(StatusText)]
    i = texts.index("Geofence: approaching or outside geofence")
    assert texts[i + 1] == "Failsafe activated"
    assert f.of(Failsafe)[-1].action == "Hold"
    # landed outside it, arming is refused (PX4's health check), and the pre-arm bit is clear
    assert f.ap.land().accepted
    f.run_until(lambda: not f.ap.armed, 40)
    assert f.ap.set_mode(FlightMode.HOLD).accepted
    out = f.ap.arm()
    assert out.result == MavResult.TEMPORARILY_REJECTED
    assert out.text == "Arming denied: Resolve system health failures first"
    assert not f.ap.prearm_ok
    f.ap.missions.clear(1)                               # no fence: armable there again
    f.run(0.1)
    assert f.ap.prearm_ok and f.ap.arm().accepted


def test_entering_an_exclusion_polygon_holds_and_gf_action_0_ignores_the_fence() -> None:
    fence = _fence_square(60.0) + _fence_square(4.0, 5002, centre=(14.0, 0.0), start=4)
    f = airborne(3.0)
    f.ap.missions.set_items(1, fence)
    f.run(0.5)
    _fly_east(f, 25.0)
    assert f.ap.mode is FlightMode.HOLD
    assert 10.0 < float(f.sim.pos_ned_m[1]) < 14.0
    g = airborne(3.0, {"GF_ACTION": 0})
    g.ap.missions.set_items(1, fence)
    g.run(0.5)
    t0 = g.t_s

    def feed(t: float) -> None:
        east = min(25.0, 3.0 * (t - t0))
        g.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(0.0, east, -3.0)), t)

    feed(t0)
    assert g.ap.set_mode(FlightMode.OFFBOARD).accepted
    g.run(12.0, feed)
    assert g.ap.mode is FlightMode.OFFBOARD and float(g.sim.pos_ned_m[1]) > 20.0
    assert "Geofence: approaching or outside geofence" not in [e.text for e in g.of(StatusText)]


def test_a_fence_uploaded_in_flight_without_the_vehicle_is_dropped() -> None:
    """PX4 (measured): 15 m east, a square 10 m about home uploaded in flight: ACKed, "Geofence
    invalid, doesn't contain current vehicle position", and flying on out of it breaches
    nothing."""
    f = airborne(3.0)
    t0 = f.t_s

    def feed(t: float) -> None:
        east = min(15.0, 3.0 * (t - t0))
        f.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(0.0, east, -3.0)), t)

    feed(t0)
    assert f.ap.set_mode(FlightMode.OFFBOARD).accepted
    f.run(8.0, feed)
    f.ap.missions.set_items(1, _fence_square(10.0))
    f.run(0.5, feed)
    texts = [e.text for e in f.of(StatusText)]
    assert "Geofence invalid, doesn't contain current vehicle position" in texts
    assert not f.ap.ctx.fence and f.ap.mode is FlightMode.OFFBOARD
    assert not any(isinstance(e, Failsafe) for e in f.events)


def test_a_fence_without_home_is_dropped_and_a_mission_outside_the_fence_refused() -> None:
    f = Flight()
    f.ap.missions.set_items(1, _fence_square(10.0, centre=(100.0, 0.0)))
    f.run(0.2)
    assert "Geofence invalid, doesn't contain Home position" in [e.text for e in f.of(StatusText)]
    assert not f.ap.ctx.fence and f.ap.prearm_ok
    f.ap.missions.set_items(1, _fence_square(20.0))
    f.ap.missions.set_items(0, [item_at(0, 22, (0, 0, 5)), item_at(1, 16, (10, 0, 5)),
                                item_at(2, 16, (40, 0, 5)), item_at(3, 21, (0, 0, 0))])
    f.run(0.2)
    assert "Geofence violation for waypoint 3" in [e.text for e in f.of(StatusText)]
    out = f.ap.start_mission()
    assert out.result == MavResult.DENIED
    assert out.text == "Mission start denied! No valid mission"
    # a new fence re-checks the stored mission (PX4, measured): inside a 50 m square it is valid
    # again, and a square too small for its first waypoint says so
    f.ap.missions.set_items(1, _fence_square(50.0))
    f.run(0.2)
    assert f.ap.mission_valid
    n = len(f.of(StatusText))
    f.ap.missions.set_items(1, _fence_square(5.0))
    f.run(0.2)
    assert [e.text for e in f.of(StatusText)[n:]] == ["Geofence violation for waypoint 2"]
    assert not f.ap.mission_valid


@pytest.mark.parametrize("action,mode", [(3, FlightMode.RTL), (5, FlightMode.LAND)])
def test_geofence_action_follows_gf_action(action: int, mode: FlightMode) -> None:
    f = airborne(3.0, {"GF_MAX_HOR_DIST": 8.0, "GF_ACTION": action})
    _fly_east(f, 25.0)
    assert f.ap.mode is mode


def _climb_in_offboard(f, to_m: float):
    """Switch the airborne ``f`` to OFFBOARD with a setpoint climbing at 1 m/s from its height to
    ``to_m``; returns the feed that keeps streaming it."""
    t0, z0 = f.t_s, -float(f.sim.pos_ned_m[2])

    def feed(t: float) -> None:
        up = min(to_m, z0 + 1.0 * (t - t0))
        f.ap.offboard_setpoint(setpoint_from_type_mask(2552, 1, pos_m=(0.0, 0.0, -up)), t)

    feed(f.t_s)
    assert f.ap.set_mode(FlightMode.OFFBOARD).accepted
    return feed


def test_geofence_height_and_warning_only() -> None:
    f = airborne(3.0, {"GF_MAX_VER_DIST": 6.0, "GF_ACTION": 1})
    feed = _climb_in_offboard(f, to_m=9.0)
    f.run(12.0, feed)
    assert f.ap.mode is FlightMode.OFFBOARD              # 1: a warning only
    assert -f.sim.pos_ned_m[2] == pytest.approx(9.0, abs=0.2)
    assert any(isinstance(e, StatusText) and "maximum altitude" in e.text for e in f.events)
    assert not f.of(Failsafe)


def test_climbing_through_the_ceiling_holds_just_above_it() -> None:
    """GF_MAX_VER_DIST with PX4's default GF_ACTION (2, Hold): commanded to 9 m under a 6 m
    ceiling, the vehicle is stopped in Hold at the ceiling, not at the setpoint."""
    f = airborne(3.0, {"GF_MAX_VER_DIST": 6.0})
    feed = _climb_in_offboard(f, to_m=9.0)
    f.run(12.0, feed)                                    # still streaming: the failsafe wins
    assert f.ap.mode is FlightMode.HOLD
    assert 6.0 <= -f.sim.pos_ned_m[2] < 7.0              # braked at the ceiling
    fs = f.of(Failsafe)
    assert len(fs) == 1 and fs[0].action == "Hold" and "maximum altitude" in fs[0].reason
