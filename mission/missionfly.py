"""Fly the plan in PX4 Mission mode: upload the ``.plan`` mission, arm, MISSION_START, watch.

The same pre-flight checks as the offboard streamer (:class:`mission.offboard.OffboardFlight`),
then the mission items of the plan's ``.plan`` (:mod:`mission.qgcplan`) go up with the project's
uploader (:class:`mission.mission_client.MissionClient`, upload + download + compare), the
vehicle is armed and started (MAV_CMD_MISSION_START), and the flight is watched: heartbeat (link
loss), mode (leaving Mission mode while airborne = the pilot or a failsafe: stop, report),
MISSION_ITEM_REACHED progress, until the vehicle has landed and disarmed. A mission that ends
hovering is landed with NAV_LAND. Ctrl-C switches to Hold, as in offboard.
"""

from __future__ import annotations

import contextlib
import logging
from typing import Any

from mission.errors import LinkError
from mission.offboard import (
    CMD_ARM_DISARM,
    CMD_NAV_LAND,
    FlightError,
    FlyConfig,
    OffboardFlight,
    Outcome,
    Progress,
)
from mission.scenario import Scenario
from mission.vehicle import MODE_HOLD, MODE_LAND, MODE_MISSION, VehicleLink

log = logging.getLogger(__name__)
CMD_MISSION_START = 300
_OK_WHILE_FLYING = (MODE_MISSION, MODE_LAND, "TAKEOFF")


class MissionFlight(OffboardFlight):
    """Fly ``plan_result.qgc_plan`` in Mission mode (see the module docstring).

    ``trajectory`` is only the reference the report compares against (and the time budget).
    """

    def __init__(self, link: VehicleLink, scenario: Scenario, trajectory: Any, plan_result: Any,
                 clock: Any, config: FlyConfig | None = None, progress: Progress | None = None):
        super().__init__(link, scenario, trajectory, clock, config, progress)
        if plan_result is None or getattr(plan_result, "qgc_plan", None) is None:
            raise FlightError("--mode mission needs the .plan export (mission.qgcplan), "
                                "which this build does not have")
        self.plan_doc = plan_result.qgc_plan

    def _fly(self) -> tuple[Outcome, str]:
        from mission.mission_client import MissionClient

        items = self.plan_doc.mission_items()
        self._set_phase("upload")
        background = getattr(self.clock, "running", None) or contextlib.nullcontext
        try:
            with background():  # a lockstep simulator runs on its own while the uploader waits
                MissionClient(self.link.conn, target_system=self.link.target_system
                              ).upload_and_verify({0: items})
        except LinkError as e:
            return Outcome.ABORTED, f"mission upload failed: {e}"
        log.info("uploaded %d mission items (verified by download)", len(items))
        self.link.pump(self.clock.now_s())
        self._set_phase("arm")
        if not self._command_wait(CMD_ARM_DISARM, (1,)):
            return Outcome.ABORTED, f"arming refused ({self.link.state.last_text})"
        if not self._command_wait(CMD_MISSION_START, (0, 0)):
            return Outcome.ABORTED, f"MISSION_START refused ({self.link.state.last_text})"
        if not self._wait(lambda: self.link.state.mode == MODE_MISSION, 3.0):
            return Outcome.ABORTED, f"vehicle not in Mission mode (mode {self.link.state.mode})"
        self._set_phase("mission")
        return self._watch_mission(len(items))

    def _watch_mission(self, n_items: int) -> tuple[Outcome, str]:
        st = self.link.state
        t0 = self.clock.now_s()
        self._t0 = t0
        self.link.t_stream_start_s = t0
        budget_s = 3.0 * float(self.traj.duration_s) + 60.0
        landing_sent = False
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
            if not st.armed and (st.landed_state in (None, 1)):
                self._t_end = t
                reached = sorted(set(st.mission_reached))
                if reached and reached[-1] >= n_items - 1:
                    return Outcome.COMPLETED, (f"mission flown: {len(reached)} of {n_items} "
                                               "items reached; landed and disarmed")
                return Outcome.ABORTED, (f"disarmed after {len(reached)} of {n_items} "
                                         "mission items")
            if st.armed and st.mode not in _OK_WHILE_FLYING and not landing_sent:
                done = bool(st.mission_reached) and max(st.mission_reached) >= n_items - 1
                if done and st.mode == MODE_HOLD:  # the mission ended hovering: land it
                    self._command_wait(CMD_NAV_LAND, ())
                    landing_sent = True
                else:
                    self._t_end = t
                    return Outcome.ABORTED, (f"vehicle left Mission mode for {st.mode} at "
                                             f"t = {t - t0:.1f} s (pilot or failsafe); not "
                                             "fighting it")
            if t - t0 > budget_s:
                self._t_end = t
                return Outcome.ABORTED, f"mission not finished after {budget_s:.0f} s"
            self.clock.sleep_until(t + 0.05)
            t = self.clock.now_s()
            self.link.pump(t)

    def tracking_error_m(self, tau: float) -> float | None:
        """Not time-synchronised in Mission mode (PX4 times the path): no tracking abort."""
        return None


__all__ = ["MissionFlight"]
