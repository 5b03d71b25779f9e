"""Test harness for the autopilot: a vehicle on the real Simulation, mission items from ENU."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from mission.core.frames import ned_to_enu
from mission.core.geodesy import GeoOrigin
from mission.mavlink.missionitem import MissionItem
from simlink.autopilot import Autopilot
from simlink.autopilot.params_px4 import ParamStore
from simlink.vehicle.sim import Simulation

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)
TICK_HZ = 50.0
FRAME_REL = 6  # MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


class Flight:
    """A Simulation + Autopilot pair stepped in control ticks, collecting every event."""

    def __init__(self, params: dict[str, float] | None = None, start_ned_m=(0.0, 0.0, 0.0),
                 obstacles=()):
        self.sim = Simulation(start_ned_m=start_ned_m, obstacles=obstacles)
        self.ap = Autopilot(self.sim, ORIGIN, ParamStore(params))
        self.events: list = []
        self.steps = int(round(self.sim.physics_hz / TICK_HZ))
        self.max_tilt_rad = 0.0
        self.max_speed_m_s = 0.0

    @property
    def t_s(self) -> float:
        return self.sim.t_s

    def tick(self) -> None:
        self.ap.update(self.sim.t_s)
        self.sim.step(self.steps)
        self.events.extend(self.ap.drain_events())
        self.max_tilt_rad = max(self.max_tilt_rad, self.sim.tilt_rad)
        self.max_speed_m_s = max(self.max_speed_m_s, float(np.linalg.norm(self.sim.vel_ned_m_s)))

    def run(self, seconds: float, feed: Callable[[float], None] | None = None) -> None:
        end = self.sim.t_s + seconds
        while self.sim.t_s < end - 1e-9:
            if feed is not None:
                feed(self.sim.t_s)
            self.tick()

    def run_until(self, cond: Callable[[], bool], timeout_s: float,
                  feed: Callable[[float], None] | None = None) -> float:
        """Tick until ``cond()``; returns the sim time; fails the test on timeout."""
        end = self.sim.t_s + timeout_s
        while not cond():
            if self.sim.t_s > end:
                pytest.fail(f"condition not met within {timeout_s} s (t = {self.sim.t_s:.2f}, "
                            f"mode {self.ap.mode.name}, pos {self.sim.pos_ned_m.round(2)})")
            if feed is not None:
                feed(self.sim.t_s)
            self.tick()
        return self.sim.t_s

    def of(self, kind: type) -> list:
        """Every event of ``kind`` so far (pending ones included)."""
        self.events.extend(self.ap.drain_events())
        return [e for e in self.events if isinstance(e, kind)]


def item_at(seq: int, command: int, enu_m=None, *, param1=0.0, param2=0.0, param3=0.0,
            param4=math.nan, frame: int = FRAME_REL) -> MissionItem:
    """A mission item at ENU (x, y, height above home) in frame 6; ``enu_m`` None → x = y = 0."""
    if enu_m is None:
        return MissionItem(seq, frame if command in (16, 21, 22, 195) else 2, command, param1,
                           param2, param3, param4, 0, 0, 0.0)
    lat, lon, _ = ORIGIN.to_geodetic(np.array([enu_m[0], enu_m[1], 0.0]))
    return MissionItem(seq, frame, command, param1, param2, param3, param4,
                       int(round(lat * 1e7)), int(round(lon * 1e7)), float(enu_m[2]))


def enu(pos_ned_m) -> np.ndarray:
    return ned_to_enu(np.asarray(pos_ned_m, dtype=float))
