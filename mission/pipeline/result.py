"""What a plan produced, stage by stage (``PlanResult``), and the progress events of a run.

The stage types are imported for annotations only: importing the result (the report does) does
not load the stages.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.scenario.model import Scenario

if TYPE_CHECKING:  # the stage modules load numba and scipy: types only
    from mission.export.qgcplan import QgcPlan
    from mission.ordering import OrderResult
    from mission.smooth.optimize import SmoothPath
    from mission.smooth.verify import Verification
    from mission.timing.jerk_limited import TimingSummary
    from mission.timing.trajectory import Trajectory
    from mission.world.worldmap import WorldMap


@dataclass(frozen=True)
class StageEvent:
    """Progress of one stage: sent when it starts (``elapsed_s`` None), optionally during it
    (``fraction`` in [0, 1]) and when it ends (``done``, ``elapsed_s`` its duration)."""

    stage: str
    index: int  # 1-based position in the run
    total: int
    done: bool = False
    elapsed_s: float | None = None
    fraction: float | None = None


ProgressFn = Callable[[StageEvent], None]
StageSink = Callable[[str, Mapping[str, Any]], None]
"""``sink(stage, parts)``: what a stage produced, as soon as it exists (``run.plan``)."""


@dataclass(frozen=True)
class PlanResult:
    """Everything a plan produced, stage by stage."""

    scenario: Scenario
    world: WorldMap
    order: OrderResult
    smooth: SmoothPath
    path_s_m: np.ndarray  # (N,) arc length of the verified samples [m]
    path_xy_m: np.ndarray  # (N, 2) verified samples of the smooth path, ENU [m]
    verification: Verification
    trajectory: Trajectory
    timing_summary: TimingSummary
    qgc_plan: QgcPlan
    yaw: str
    stage_times_s: Mapping[str, float]  # wall-clock seconds per stage
    stage_cpu_s: Mapping[str, float]  # CPU seconds of this process per stage

    path_z_m: np.ndarray | None = None  # (N,) heights of a 3-D path [m]; None: altitude_m

    @property
    def path_enu_m(self) -> np.ndarray:
        """The verified samples in 3-D (N, 3) ENU [m]: z is ``path_z_m`` on a 3-D path, else the
        scenario's ``altitude_m``."""
        if self.path_z_m is not None:
            return np.column_stack([self.path_xy_m, self.path_z_m])
        z = np.full((len(self.path_xy_m), 1), self.scenario.altitude_m)
        return np.hstack([self.path_xy_m, z])

    @property
    def total_time_s(self) -> float:
        return float(sum(self.stage_times_s.values()))

    def __repr__(self) -> str:
        """One line: the scenario, its POIs, path length, duration, clearance, verdict (the
        stages' arrays are attributes, not part of the repr)."""
        ver = self.verification
        duration = (f"{float(self.trajectory.duration_s):.1f} s"
                    if self.trajectory is not None else "untimed")
        clearance = (f"{ver.min_clearance_m:.2f} m" if np.isfinite(ver.min_clearance_m)
                     else "no obstacles")
        return (f"PlanResult({self.scenario.name!r}, {len(self.scenario.pois)} POIs, "
                f"path {ver.path_length_m:.1f} m, {duration}, min clearance {clearance}, "
                f"{'verified' if ver.ok else 'NOT verified'})")
