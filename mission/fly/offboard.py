"""The offboard streamer: fly a timed trajectory on a PX4 vehicle over MAVLink (pymavlink).

PX4's offboard procedure (docs.px4.io "Offboard Mode"; MAVLink SET_POSITION_TARGET_LOCAL_NED): wait
for the autopilot's heartbeat and a position estimate, check the vehicle (multicopter, PX4, landed,
home near the scenario start, battery), set the site's safety net (its parameters, then the plan's
geofence and rally points: :mod:`mission.fly.sitesetup`), stream the first setpoint at >= 20 Hz for
more than 1 s, switch to OFFBOARD (DO_SET_MODE 1/6/0), arm, stream the trajectory (position +
velocity + acceleration + yaw, frame LOCAL_NED) at ``rate_hz`` on monotonic deadlines, then land
(NAV_LAND) and wait for the disarm. While flying it watches the heartbeat (link loss: stop, the
vehicle's offboard-loss failsafe takes over), the mode (the pilot or a failsafe left OFFBOARD: stop,
never fight it), the tracking error (beyond ``tracking_limit_m``: Hold) and Ctrl-C (Hold, then
return).

Time comes from an injected :class:`FlightClock`: the wall clock (a real vehicle, or a simulator
running at ``speed``) or a lockstep simulator that advances exactly to each deadline.
ENU -> NED only through :mod:`mission.core.frames`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from mission.core.errors import LinkError
from mission.core.frames import enu_to_ned, yaw_enu_to_ned, yaw_rate_enu_to_ned
from mission.fly.flighttypes import (
    FlightError,
    FlightRecord,
    FlightUpdate,
    FlyConfig,
    FlyConfigError,
    Outcome,
    PreflightError,
    Progress,
    SetpointTiming,
    takeoff_end_s,
    texts_joined,
    touchdown_start_s,
)
from mission.fly.missioncheck import MissionItemError
from mission.fly.sitesetup import SiteSetup
from mission.fly.swingcomp import swing_shift
from mission.fly.vehicle import (
    MODE_HOLD,
    MODE_OFFBOARD,
    VehicleLink,
)
from mission.fly.vehicleparams import upload_params
from mission.mavlink.flightclock import FlightClock, VehicleClock, WallClock
from mission.mavlink.vocabulary import (
    FlightMode,
    MavAutopilot,
    MavCmd,
    MavFrame,
    MavLandedState,
    MavMissionType,
    MavResult,
    MavType,
    PositionTargetTypemask,
)
from mission.scenario.model import Scenario

if TYPE_CHECKING:
    from mission.timing.trajectory import Trajectory, TrajectorySample

log = logging.getLogger(__name__)

# type_mask: position + velocity + acceleration + yaw (ignore only yaw_rate)
TYPE_MASK_PVA_YAW = int(PositionTargetTypemask.YAW_RATE_IGNORE)
MULTICOPTER_TYPES = {MavType.QUADROTOR: "quadrotor", MavType.COAXIAL: "coaxial",
                     MavType.HEXAROTOR: "hexarotor", MavType.OCTOROTOR: "octorotor",
                     MavType.TRICOPTER: "tricopter", MavType.DODECAROTOR: "dodecarotor"}
TOUCHDOWN_BELOW_M = 2.0
"""How far below the plan's ground [m] the touchdown setpoint may go: the vehicle stops on the
real ground; the estimate's ground can be far off after a long flight (PX4 SITL, substation:
ON_GROUND at 0.82 m below the plan's; with 0.5 m here the vehicle hovered until the touchdown's
timeout and NAV_LAND set it down 1.14 m from the end)."""


class OffboardFlight:
    """Fly ``trajectory`` (ENU about the scenario origin) on the vehicle behind ``link``.

    Parameters
    ----------
    link : VehicleLink
        The connection (pymavlink underneath), its recorded telemetry and tlog.
    scenario : Scenario
        For the home check (its start point and geodetic origin).
    trajectory : mission.timing.trajectory.Trajectory
    clock : FlightClock
    config : FlyConfig
    progress : callable, optional
        Called about 4 times a second with a :class:`~mission.fly.flighttypes.FlightUpdate`;
        may raise KeyboardInterrupt (tests inject Ctrl-C this way).
    """

    def __init__(self, link: VehicleLink, scenario: Scenario, trajectory: Trajectory,
                 clock: FlightClock, config: FlyConfig | None = None,
                 progress: Progress | None = None):
        self.link, self.scenario, self.traj = link, scenario, trajectory
        self.clock, self.cfg = clock, config or FlyConfig()
        self.progress = progress
        self.timing = SetpointTiming()
        self.phases: list[tuple[float, str]] = []
        self.offset_ned_m = np.zeros(3)
        self._t0: float | None = None
        self._t_end: float | None = None
        self._t_takeoff: float | None = None
        self._t_path_plan = 0.0
        self._takeoff_wait = 0.0
        self._touchdown_plan: float | None = None
        self.arm_attempts: list[tuple[float, int | None, str]] = []
        self.stream_cut_at_s: float | None = None  # tests: stop streaming at this plan time
        self.setup = SiteSetup(None)  # parameters and plan items set before arming
        self._last_progress_s = -1e9
        self._phase = "connect"

    # ------------------------------------------------------------------ public
    def run(self) -> FlightRecord:
        """Fly; never raises for a flight that went wrong (the record says why), only for a
        refused pre-flight check (:class:`PreflightError`) or a dead link before arming."""
        self._set_phase("connect")
        self.link.wait_ready(self.clock, self.cfg.connect_timeout_s)
        if self.cfg.trim_streams:
            self.link.trim_streams(self.clock.now_s())
        self.link.stream_home(self.clock.now_s())
        self._preflight()
        if self.setup.params:
            self._set_phase("params")
            upload_params(self.link, self.clock, self.setup.params, self.cfg.command_timeout_s)
        try:
            outcome, reason = self._fly()
        except KeyboardInterrupt:
            outcome, reason = self._on_interrupt()
        return FlightRecord(outcome, reason, float(self.traj.duration_s), self._t0, self._t_end,
                            self.timing, self.link, self.offset_ned_m, self.phases,
                            self.link.state.mode, self._t_path_plan, self._t_takeoff,
                            self._takeoff_wait, list(self.arm_attempts), self._touchdown_plan,
                            self.setup.to_dict())

    def _upload_plan(self) -> tuple[Outcome, str] | None:
        """Upload the plan's items of :attr:`setup` (OFFBOARD: its geofence and rally points)
        before arming; the abort when the vehicle does not take them, else None."""
        if not self.setup.items():
            return None
        self._set_phase("upload")
        try:
            self.setup.upload(self.link, self.clock)
        except (LinkError, MissionItemError) as e:
            what = "mission" if MavMissionType.MISSION in self.setup.types else "fence and rally"
            return Outcome.ABORTED, f"{what} upload failed: {e}"
        self.link.pump(self.clock.now_s())
        return None

    # ------------------------------------------------------------------ checks
    def _preflight(self) -> None:
        st = self.link.state
        self._set_phase("preflight")
        if st.autopilot != MavAutopilot.PX4:
            raise PreflightError(f"autopilot = {st.autopilot}: expected PX4 "
                                 f"(MAV_AUTOPILOT {int(MavAutopilot.PX4)})")
        if st.vehicle_type not in MULTICOPTER_TYPES:
            raise PreflightError(f"vehicle type = {st.vehicle_type}: expected a multicopter "
                                 f"(MAV_TYPE {sorted(int(t) for t in MULTICOPTER_TYPES)})")
        if st.armed:
            raise PreflightError("vehicle is already armed: land and disarm it first")
        if st.landed_state not in (None, MavLandedState.ON_GROUND):
            raise PreflightError(f"landed_state = {st.landed_state}: the vehicle must be on "
                                 "the ground (ON_GROUND = 1)")
        home = self.link.wait_home(self.clock, self.cfg.command_timeout_s * 2)
        home_enu = self.scenario.origin.to_enu(home.lat_deg, home.lon_deg, home.alt_amsl_m)
        start = np.asarray(self.scenario.start_m, dtype=float)
        dist = float(np.hypot(*(np.asarray(home_enu[:2]) - start)))
        if dist > self.cfg.home_tolerance_m:
            raise PreflightError(
                f"home position is {dist:.1f} m from the scenario start "
                f"({start[0]:g}, {start[1]:g}) "
                f"(tolerance {self.cfg.home_tolerance_m:g} m): this plan is for another site; "
                "refusing to arm")
        # scenario ENU -> vehicle local NED: horizontal by geodesy, vertical anchored at home
        p0 = np.asarray(self.traj.sample(0.0).pos_enu_m, dtype=float)
        off = np.asarray(home.local_ned_m, dtype=float) - enu_to_ned(
            np.array([home_enu[0], home_enu[1], p0[2]]))
        self.offset_ned_m = off
        need_s = float(self.traj.duration_s) * (1.0 + self.cfg.battery_margin)
        if st.battery_time_remaining_s and st.battery_time_remaining_s < need_s:
            raise PreflightError(
                f"battery time remaining = {st.battery_time_remaining_s:.0f} s: the plan "
                f"needs {need_s:.0f} s with margin")
        if st.battery_remaining_pct is not None:  # a ground estimate of time is optimistic
            need_pct = self.cfg.battery_reserve_pct + 100.0 * need_s / \
                self.cfg.full_battery_endurance_s
            if st.battery_remaining_pct < need_pct:
                raise PreflightError(f"battery remaining = {st.battery_remaining_pct:.0f} %: "
                                     f"the plan needs {need_pct:.0f} % (flight x "
                                     f"{1 + self.cfg.battery_margin:g} on a "
                                     f"{self.cfg.full_battery_endurance_s:.0f} s pack + "
                                     f"{self.cfg.battery_reserve_pct:.0f} % reserve)")
        log.info("pre-flight ok: PX4 %s, landed, home %.2f m from start, battery %s",
                 MULTICOPTER_TYPES[st.vehicle_type], dist,
                 "n/a" if st.battery_remaining_pct is None else f"{st.battery_remaining_pct}%")

    # ------------------------------------------------------------------ flight
    def _fly(self) -> tuple[Outcome, str]:
        why = self._upload_plan()
        if why is not None:
            return why
        dt = 1.0 / self.cfg.rate_hz
        first = self.traj.sample(0.0)
        self._set_phase("prestream")
        t = self.clock.now_s()
        end = t + self.cfg.prestream_s
        while t < end:  # PX4: the stream must exist before OFFBOARD is accepted
            self._send(first)
            t = self._tick(t + dt)
        self._set_phase("offboard")
        why = self._retry_command(MavCmd.DO_SET_MODE, FlightMode.OFFBOARD.do_set_mode_params(),
                                  "OFFBOARD (DO_SET_MODE 1/6/0)",
                                  lambda: self.link.state.mode == MODE_OFFBOARD, first, dt)
        if why is not None:
            return why
        self._set_phase("arm")
        why = self._retry_command(MavCmd.COMPONENT_ARM_DISARM, (1,),
                                  "arming (COMPONENT_ARM_DISARM 1)",
                                  lambda: self.link.state.armed, first, dt, record=True)
        if why is not None:
            return why
        if not self._until(lambda: self.link.state.armed
                           and self.link.state.mode == MODE_OFFBOARD, first, dt, 3.0):
            return Outcome.ABORTED, (f"vehicle did not report armed in OFFBOARD (mode "
                                     f"{self.link.state.mode}, armed {self.link.state.armed})")
        why = self._takeoff(dt)
        if why is not None:
            return why
        self._set_phase("fly")
        duration = float(self.traj.duration_s)
        n = int(math.floor(duration / dt + 1e-9)) + 1
        k_to = min(n - 1, int(round(self._t_path_plan / dt)))
        t0 = self.clock.now_s() - k_to * dt
        self._t0 = t0
        self.link.t_stream_start_s = t0
        self.timing.breaks.append(len(self.timing.sent_t_s))
        st = self.link.state
        # it reports landing: touch down on our own
        if st.landed_state not in (MavLandedState.UNDEFINED, None):
            self._touchdown_plan = touchdown_start_s(self.traj, self.cfg.touchdown_height_m)
            n = min(n, int(math.floor(self._touchdown_plan / dt + 1e-9)) + 1)
        why = self._stream(dt, t0, k_to, n, track=True)
        self._t_end = self.clock.now_s()
        if why is not None:
            return why
        return self._land()

    def _takeoff(self, dt: float) -> tuple[Outcome, str] | None:
        """Stream the plan's takeoff leg, then hold its last point until the vehicle reports
        itself airborne there (EXTENDED_SYS_STATE IN_AIR when it sends one, position within
        ``takeoff_tolerance_m`` and speed below it): PX4 spools up and its land detector
        releases the vehicle only ~2 s after arming, so the timed path starts from there."""
        self._set_phase("takeoff")
        t_to = takeoff_end_s(self.traj)
        k_to = int(round(t_to / dt))
        self._t_path_plan = k_to * dt
        t_start = self.clock.now_s()
        self._t_takeoff = t_start
        why = self._stream(dt, t_start, 0, k_to, track=False)
        if why is not None:
            return why
        top = self.traj.sample(self._t_path_plan)
        target = enu_to_ned(top.pos_enu_m) + self.offset_ned_m
        tol = self.cfg.takeoff_tolerance_m
        st = self.link.state

        def settled() -> bool:
            # UNDEFINED: the vehicle does not say (then position alone decides)
            if st.landed_state not in (MavLandedState.UNDEFINED, None, MavLandedState.IN_AIR) \
                    or st.pos_ned_m is None:
                return False
            d = np.asarray(st.pos_ned_m) - target
            err = float(np.linalg.norm(d))
            log.debug("takeoff: landed_state %s, off %s m, speed %s", st.landed_state,
                      np.round(d, 2), st.speed_m_s)
            return err <= tol and st.speed_m_s is not None and st.speed_m_s <= tol

        t_hold = self.clock.now_s()
        if not self._until(settled, top, dt, self.cfg.takeoff_timeout_s, watch=True):
            self._t_end = self.clock.now_s()
            if not self.link.alive(self._t_end, self.cfg.link_timeout_s):
                return Outcome.ABORTED, "link lost during the takeoff"
            if self.link.state.mode != MODE_OFFBOARD:
                return self._left_offboard(self._t_path_plan)
            alt = -(st.pos_ned_m[2] - self.offset_ned_m[2]) if st.pos_ned_m else math.nan
            return Outcome.ABORTED, (
                f"takeoff not completed in {self.cfg.takeoff_timeout_s:g} s: landed_state "
                f"{st.landed_state}, altitude {alt:.2f} m (plan {top.pos_enu_m[2]:.2f} m)")
        self._takeoff_wait = self.clock.now_s() - t_hold
        log.info("airborne at the takeoff point after %.2f s of waiting", self._takeoff_wait)
        return None

    def _land(self) -> tuple[Outcome, str]:
        """NAV_LAND, then wait for PX4 to report ON_GROUND (when it reports a landed state)
        and disarmed."""
        st = self.link.state
        if self._touchdown(1.0 / self.cfg.rate_hz):
            self._set_phase("land")
            if st.armed:  # PX4 disarms by itself after landing (COM_DISARM_LAND); else ask
                self._command_wait(MavCmd.COMPONENT_ARM_DISARM, (0,))
        else:
            self._set_phase("land")
            self._command_wait(MavCmd.NAV_LAND, ())
        if not self._wait(lambda: not st.armed and st.landed_state in (
                MavLandedState.UNDEFINED, None, MavLandedState.ON_GROUND),
                          self.cfg.land_timeout_s):
            if not self.link.alive(self.clock.now_s(), self.cfg.link_timeout_s):
                return Outcome.ABORTED, "link lost while landing"
            return Outcome.ABORTED, (f"not landed and disarmed {self.cfg.land_timeout_s:g} s "
                                     f"after NAV_LAND (landed_state {st.landed_state}, "
                                     f"armed {st.armed})")
        self._set_phase("done")
        if st.crash_text:
            return Outcome.CRASHED, st.crash_text
        return Outcome.COMPLETED, "flown, landed and disarmed"

    def _touchdown(self, dt: float) -> bool:
        """The last ``touchdown_height_m`` of the plan's landing leg, flown slowly: hover until
        within ``takeoff_tolerance_m / 2`` of the end point horizontally (at most a third of
        ``touchdown_timeout_s``), then hold it and descend at ``touchdown_speed_m_s`` until the
        vehicle reports
        ON_GROUND or disarms (bounded by ``touchdown_timeout_s``). The plan reaches the ground
        at speed and a GPS/baro estimate's ground is a few decimetres off, so the vehicle would
        hit early and skid; PX4's own NAV_LAND would land wherever the vehicle happens to be.
        True when landed; False hands over to NAV_LAND."""
        st = self.link.state
        if self._touchdown_plan is None:
            return False
        self._set_phase("touchdown")
        end = self.traj.sample(float(self.traj.duration_s))
        ground = enu_to_ned(end.pos_enu_m) + self.offset_ned_m
        z = float(enu_to_ned(self.traj.sample(self._touchdown_plan).pos_enu_m)[2]
                  + self.offset_ned_m[2])
        v = self.cfg.touchdown_speed_m_s
        yaw = float(yaw_enu_to_ned(end.yaw_enu_rad))
        t = self.clock.now_s()
        t_end = t + self.cfg.touchdown_timeout_s
        t_settle = t + self.cfg.touchdown_timeout_s / 3  # first over the end point, bounded
        tol = self.cfg.takeoff_tolerance_m / 2
        while t < t_end:
            if st.landed_state == MavLandedState.ON_GROUND or not st.armed:
                return True
            if not self.link.alive(t, self.cfg.link_timeout_s) or st.mode != MODE_OFFBOARD:
                return False
            if t < t_settle and st.pos_ned_m is not None and float(np.hypot(
                    st.pos_ned_m[0] - ground[0], st.pos_ned_m[1] - ground[1])) > tol:
                self.link.send_setpoint(t, MavFrame.LOCAL_NED, TYPE_MASK_PVA_YAW,
                                        (ground[0], ground[1], z), (0.0, 0.0, 0.0),
                                        (0.0, 0.0, 0.0), yaw, 0.0)
                t = self._tick(t + dt)
                continue
            t_settle = t  # settled once: keep descending
            z = min(z + v * dt, ground[2] + TOUCHDOWN_BELOW_M)  # on below the plan's ground
            self.link.send_setpoint(t, MavFrame.LOCAL_NED, TYPE_MASK_PVA_YAW,
                                    (ground[0], ground[1], z), (0.0, 0.0, v), (0.0, 0.0, 0.0),
                                    yaw, 0.0)
            t = self._tick(t + dt)
        return st.landed_state == MavLandedState.ON_GROUND

    def _retry_command(self, cmd: int, params: tuple, what: str, done: Callable[[], bool],
                       smp: TrajectorySample, dt: float, record: bool = False
                       ) -> tuple[Outcome, str] | None:
        """Send ``cmd`` (streaming ``smp``) until ``done()``; a refusal (PX4: estimator not
        ready yet) is retried every ``arm_retry_s`` for ``arm_timeout_s``, then REFUSED naming
        the vehicle's STATUSTEXT. None when done."""
        st = self.link.state
        t = self.clock.now_s()
        end = t + self.cfg.arm_timeout_s
        first_text = len(st.texts)
        attempts = 0
        while True:
            attempts += 1
            n_text = len(st.texts)
            result = None
            for _try in range(3):  # a lost command or ACK is resent (MAVLink command protocol)
                self.link.command(cmd, params)
                if self._until(lambda: self.link.ack(cmd) is not None, smp, dt,
                               self.cfg.command_timeout_s / 3):
                    result = self.link.ack(cmd)
                    break
            accepted = result == MavResult.ACCEPTED
            if accepted and self._until(done, smp, dt, self.cfg.command_timeout_s):
                if record:
                    self.arm_attempts.append((self.clock.now_s(), int(MavResult.ACCEPTED), ""))
                return None
            now = self.clock.now_s()
            if not self.link.alive(now, self.cfg.link_timeout_s):
                return Outcome.ABORTED, f"link lost before takeoff, while asking for {what}"
            self._until(lambda: False, smp, dt, min(0.3, self.cfg.arm_retry_s))
            said = texts_joined(st.texts[n_text:])
            if record:
                self.arm_attempts.append((now, result, said))
            log.warning("%s: MAV_RESULT %s (%s); retrying", what, result, said or "no text")
            if self.clock.now_s() >= end:
                said = texts_joined(st.texts[first_text:], last=2) or st.last_text
                return Outcome.REFUSED, (
                    f"{what} refused by the vehicle {attempts} times in "
                    f"{self.cfg.arm_timeout_s:g} s (MAV_RESULT {result})"
                    + (f": the vehicle says {said!r}" if said else ""))
            self._until(lambda: False, smp, dt, max(0.0, self.cfg.arm_retry_s - 0.3))

    def _stream(self, dt: float, t0: float, k: int, n: int, track: bool
                ) -> tuple[Outcome, str] | None:
        """Setpoints k .. n-1 of the plan at ``t0 + k dt`` on the flight clock (plan time
        ``k dt`` + ``lead_s``), watching the vehicle after each."""
        duration = float(self.traj.duration_s)
        while k < n:
            deadline = t0 + k * dt
            now = self.clock.now_s()
            if now > deadline + dt:  # overran: skip to the current slot (no burst)
                k_now = min(n - 1, int((now - t0) / dt))
                self.timing.skipped += k_now - k
                k, deadline = k_now, t0 + k_now * dt
            tau = min(k * dt, duration)
            if track and self.stream_cut_at_s is not None and tau >= self.stream_cut_at_s:
                return self._stream_cut(tau, dt)
            self._send(self.traj.sample(min(tau + self.cfg.lead_s, duration)))
            self.timing.sent_t_s.append(self.clock.now_s())
            self.timing.deadline_t_s.append(deadline)
            why = self._watch(now, tau, track)
            if why is not None:
                return why
            k += 1
            self.clock.sleep_until(t0 + k * dt)
            self.link.pump(self.clock.now_s())
        return None

    def _stream_cut(self, tau: float, dt: float) -> tuple[Outcome, str]:
        """Tests: the setpoint stream stops at plan time ``tau``; watch what the vehicle does
        (PX4: COM_OF_LOSS_T later its offboard-loss failsafe) for up to 30 s."""
        log.warning("test: setpoint stream stopped at t = %.1f s", tau)
        t = self.clock.now_s()
        end = t + 30.0
        while t < end:
            why = self._watch(t, tau, track=False)
            if why is not None:
                return why[0], f"setpoint stream stopped at t = {tau:.1f} s (test): {why[1]}"
            t = self._tick(t + dt)
        return Outcome.ABORTED, (f"setpoint stream stopped at t = {tau:.1f} s (test) and the "
                                 "vehicle stayed in OFFBOARD for 30 s")

    def _watch(self, now: float, tau: float, track: bool = True) -> tuple[Outcome, str] | None:
        st = self.link.state
        self._report(now, tau)
        if not self.link.alive(now, self.cfg.link_timeout_s):
            return Outcome.ABORTED, (
                f"link lost: no heartbeat for {now - st.last_heartbeat_s:.1f} s at "
                f"t = {tau:.1f} s of {self.traj.duration_s:.1f} s; setpoints stopped, the "
                "vehicle's offboard-loss failsafe takes over")
        if st.crash_text:
            return Outcome.CRASHED, st.crash_text
        if st.mode != MODE_OFFBOARD:
            return self._left_offboard(tau)
        err = self.tracking_error_m(tau) if track else None
        if err is not None and err > self.cfg.tracking_limit_m:
            self._command_wait(MavCmd.DO_SET_MODE, FlightMode.HOLD.do_set_mode_params())
            self._wait(lambda: self.link.state.mode == MODE_HOLD, self.cfg.command_timeout_s)
            return Outcome.ABORTED, (f"tracking error {err:.2f} m > limit "
                                     f"{self.cfg.tracking_limit_m:g} m at t = {tau:.1f} s: "
                                     f"switched to Hold (mode now {self.link.state.mode})")
        return None

    def _left_offboard(self, tau: float) -> tuple[Outcome, str]:
        """The vehicle left OFFBOARD by itself: name the mode and what it said about it."""
        st = self.link.state
        t_change = st.mode_changes[-1][0] if st.mode_changes else self.clock.now_s()
        said = texts_joined([x for x in st.texts if x[0] >= t_change - 2.0], last=3)
        return Outcome.ABORTED, (
            f"vehicle left OFFBOARD for {st.mode} at t = {tau:.1f} s (pilot or failsafe)"
            + (f"; the vehicle says {said!r}" if said else "")
            + "; streaming stopped, not fighting it")

    def tracking_error_m(self, tau: float) -> float | None:
        """Distance between the latest position estimate and the plan at its own time."""
        st = self.link.state
        if st.pos_ned_m is None or self._t0 is None or st.pos_t_s is None:
            return None
        t_plan = min(max(st.pos_t_s - self._t0, 0.0), float(self.traj.duration_s))
        planned = enu_to_ned(self.traj.sample(t_plan).pos_enu_m) + self.offset_ned_m
        return float(np.linalg.norm(np.asarray(st.pos_ned_m) - planned))

    def _on_interrupt(self) -> tuple[Outcome, str]:
        log.warning("interrupted: switching the vehicle to Hold")
        if self._t_end is None and self._t0 is not None:
            self._t_end = self.clock.now_s()
        self._set_phase("hold")
        try:
            self._command_wait(MavCmd.DO_SET_MODE, FlightMode.HOLD.do_set_mode_params())
            ok = self._wait(lambda: self.link.state.mode == MODE_HOLD,
                            self.cfg.command_timeout_s)
        except KeyboardInterrupt:
            ok = False
        return Outcome.ABORTED, ("interrupted (Ctrl-C): vehicle " +
                                 ("in Hold" if ok else f"mode {self.link.state.mode}, Hold not "
                                  "confirmed"))

    # ------------------------------------------------------------------ helpers
    def _send(self, smp: TrajectorySample) -> None:
        pos_enu = np.asarray(smp.pos_enu_m, dtype=float)
        vel_enu = np.asarray(smp.vel_enu_m_s, dtype=float)
        if any(self.cfg.swing_comp_s2):  # pull the setpoint into the turn (mission.fly.swingcomp)
            d_pos, d_vel = swing_shift(self.traj.sample, float(smp.t_s),
                                       float(self.traj.duration_s), *self.cfg.swing_comp_s2)
            pos_enu, vel_enu = pos_enu + d_pos, vel_enu + d_vel
        pos = enu_to_ned(pos_enu) + self.offset_ned_m
        vel = enu_to_ned(vel_enu)
        ahead = smp
        if self.cfg.acc_lead_s and smp.t_s < float(self.traj.duration_s):
            # the thrust vector takes the attitude loop's time to turn: ask for it earlier
            ahead = self.traj.sample(min(smp.t_s + self.cfg.acc_lead_s,
                                         float(self.traj.duration_s)))
        a = np.asarray(ahead.acc_enu_m_s2, dtype=float)
        if self.cfg.drag_ff_1_s:  # the thrust that gives the plan's acceleration against drag
            v = np.asarray(ahead.vel_enu_m_s, dtype=float)
            a = a + self.cfg.drag_ff_1_s * np.array([v[0], v[1], 0.0])
        acc = enu_to_ned(a)
        yaw = float(yaw_enu_to_ned(smp.yaw_enu_rad))
        yaw_rate = float(yaw_rate_enu_to_ned(smp.yaw_rate_enu_rad_s))
        self.link.send_setpoint(self.clock.now_s(), MavFrame.LOCAL_NED, TYPE_MASK_PVA_YAW,
                                pos, vel, acc, yaw, yaw_rate)

    def _tick(self, deadline: float) -> float:
        self.clock.sleep_until(deadline)
        now = self.clock.now_s()
        self.link.pump(now)
        self._report(now, 0.0)
        return now

    def _until(self, pred: Callable[[], bool], smp: TrajectorySample, dt: float, timeout_s: float,
               watch: bool = False) -> bool:
        """Keep streaming ``smp`` until ``pred()`` or ``timeout_s`` (``watch``: or the vehicle
        leaves OFFBOARD)."""
        return self._poll(pred, timeout_s, dt, lambda: self._send(smp), watch)

    def _command_wait(self, cmd: int, params: tuple) -> bool:
        """Send ``cmd`` (not streaming) until acknowledged, 3 tries; True if ACCEPTED."""
        for _attempt in range(3):
            self.link.command(cmd, params)
            if self._wait(lambda: self.link.ack(cmd) is not None,
                          self.cfg.command_timeout_s / 3):
                return self.link.ack(cmd) == MavResult.ACCEPTED
        return False

    def _wait(self, pred: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (not streaming) until ``pred()``, the timeout, or link loss."""
        return self._poll(pred, timeout_s, 0.05)

    def _poll(self, pred: Callable[[], bool], timeout_s: float, dt: float,
              each_tick: Callable[[], None] | None = None, watch: bool = False) -> bool:
        """Tick every ``dt`` (running ``each_tick``) until ``pred()``, ``timeout_s``, link
        loss, or (``watch``) the vehicle leaving OFFBOARD; whether ``pred()`` became true."""
        t = self.clock.now_s()
        end = t + timeout_s
        while t < end:
            if pred():
                return True
            if not self.link.alive(t, self.cfg.link_timeout_s):
                return False
            if watch and self.link.state.mode != MODE_OFFBOARD:
                return False
            if each_tick is not None:
                each_tick()
            t = self._tick(t + dt)
        return bool(pred())

    def _set_phase(self, phase: str) -> None:
        self._phase = phase
        self.phases.append((self.clock.now_s(), phase))
        log.debug("phase %s", phase)
        self._report(self.clock.now_s(), 0.0, force=True)

    def _report(self, now: float, tau: float, force: bool = False) -> None:
        if self.progress is None or (not force and now - self._last_progress_s < 0.25):
            return
        self._last_progress_s = now
        st = self.link.state
        self.progress(FlightUpdate(
            self._phase, tau if self._t0 is not None else 0.0, float(self.traj.duration_s),
            st.mode, st.armed, st.pos_ned_m, self.offset_ned_m, self.tracking_error_m(tau)))


__all__ = ["FlightClock", "FlightError", "FlightRecord", "FlyConfig", "FlyConfigError",
           "OffboardFlight", "Outcome", "PreflightError", "SetpointTiming", "VehicleClock",
           "WallClock", "takeoff_end_s"]
