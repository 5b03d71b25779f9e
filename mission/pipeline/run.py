"""The planning pipeline: scenario -> reachability -> world map -> ordering -> smooth path ->
verification -> timing -> .plan, and the atomic output stage.

``plan`` runs the stages in order, times each one and reports progress through an optional
callback; every stage's result is kept in the frozen ``PlanResult``. A stage that fails raises
(``ScenarioError`` for an impossible scenario, ``PlanningError`` when no verified path was
found) and nothing is written. ``write_outputs`` renders the result into a directory through
``mission.core.atomic.staged_dir``: either every file appears, or none does.

The judge of a plan is the exact geometry (``mission.smooth.verify``, built on
``mission.core.geometry``), run on the same dense samples (``PATH_SPACING_M``) that are written to
``path.csv``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from mission.core.atomic import staged_dir
from mission.core.errors import PlanningError, ScenarioError
from mission.core.forkcall import ForkCall
from mission.export.siteparams import PARAMS_FILE, site_params
from mission.pipeline.report import build_report, report_json
from mission.pipeline.result import PlanResult, ProgressFn, StageEvent, StageSink
from mission.plots.figurejobs import FIGURE_FILES, FigureWorker, draw, result_jobs
from mission.scenario.model import Scenario
from mission.timing.trajectory import csv_text

log = logging.getLogger(__name__)

PATH_SPACING_M = 0.05
"""Spacing of the verified samples of the smooth path (and of ``path.csv``) [m]."""

DEFAULT_RATE_HZ = 50.0
"""Default sample rate of ``trajectory.csv`` [Hz]."""

RATE_HZ_RANGE = (1.0, 1000.0)
"""Accepted ``trajectory.csv`` sample rates [Hz] (``--rate-hz``)."""

MAX_FLIGHT_S = 4 * 3600.0
"""Longest flight planned [s] (the timing table holds 100 rows a second: 1.4 M rows)."""

MAX_CSV_ROWS = 2_000_000
"""Most rows of ``trajectory.csv`` (about 250 MB)."""

YAW_MODES = ("travel", "poi")

PATH_CSV_COLUMNS = ("s_m", "x_m", "y_m", "z_m")
"""The header of ``path.csv``."""

STAGES = ("reachability", "world_map", "ordering", "smooth_path", "verification", "timing",
          "plan_export")
"""The planning stages, in order (keys of ``PlanResult.stage_times_s``)."""

OUTPUT_FILES = ("report.json", "path.csv", "trajectory.csv", "mission.plan", PARAMS_FILE,
                *FIGURE_FILES)
"""Every file ``write_outputs`` writes (the PNGs only with ``figures=True``)."""


class _Runner:
    """Times stages and forwards progress events."""

    def __init__(self, names: tuple[str, ...], progress: ProgressFn | None):
        self.names = names
        self.progress = progress
        self.times: dict[str, float] = {}
        self.cpu: dict[str, float] = {}
        self._current = ""

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        index = self.names.index(name) + 1
        self._current = name
        self._emit(StageEvent(name, index, len(self.names)))
        t0, c0 = time.perf_counter(), time.process_time()
        yield
        dt = time.perf_counter() - t0
        self.times[name] = dt
        self.cpu[name] = time.process_time() - c0
        log.debug("stage %s: %.3f s (cpu %.3f s)", name, dt, self.cpu[name])
        self._emit(StageEvent(name, index, len(self.names), done=True, elapsed_s=dt))

    def fraction(self, *args: Any, **_: Any) -> None:
        """Adapter for a stage's own progress callback: ``(fraction)`` or ``(done, total)``."""
        frac: float | None = None
        if len(args) >= 2 and isinstance(args[0], int | float) and isinstance(args[1], int | float):
            frac = float(args[0]) / float(args[1]) if args[1] else None
        elif args and isinstance(args[0], int | float):
            frac = float(args[0])
        if frac is None or self.progress is None:
            return
        index = self.names.index(self._current) + 1
        self._emit(StageEvent(self._current, index, len(self.names),
                              fraction=min(max(frac, 0.0), 1.0)))

    def _emit(self, ev: StageEvent) -> None:
        if self.progress is not None:
            self.progress(ev)


def plan(scenario: Scenario, *, yaw: str = "travel", progress: ProgressFn | None = None,
         stages: StageSink | None = None,
         ordering_solve: Callable[..., np.ndarray] | None = None) -> PlanResult:
    """Plan ``scenario`` end to end.

    Parameters
    ----------
    scenario : the validated scenario.
    yaw : "travel" (nose along the direction of travel) or "poi" (face each POI in range).
    progress : called with a ``StageEvent`` when each stage starts and ends (and during long
        stages); for terminals. Library code never prints.
    stages : called as ``stages(name, parts)`` at the start (``"start"``) and after the stages
        whose results others can use early (``world_map``, ``ordering``, ``verification``,
        ``timing``), ``parts`` naming what exists so far (``scenario``, ``world``, ``order``,
        ``xy_m``, ``verification``, ``trajectory``); e.g. a
        ``mission.plots.figurejobs.FigureWorker`` drawing figures while planning goes on.
    ordering_solve : the memetic solve of the ordering stage (``order_pois(solve=...)``), e.g.
        a ``mission.ordering.kernelhost.KernelHost``'s that loaded the compiled kernels in a
        second process while the first stages ran; the same tour.

    Returns
    -------
    PlanResult with every stage's result and ``stage_times_s``.

    Raises
    ------
    ScenarioError : a POI or the end cannot be reached, or an argument is wrong.
    PlanningError : no path passing verification was found.
    """
    if yaw not in YAW_MODES:
        raise ScenarioError.at("", "yaw", yaw, f"must be one of {', '.join(YAW_MODES)}")

    def done(stage: str, **parts: Any) -> None:
        if stages is not None:
            stages(stage, {"scenario": scenario, **parts})

    # before the stages' imports (~0.5 s of scipy, ruckig, pymavlink): a figure worker draws the
    # site map meanwhile
    done("start")
    # the stages load numba, scipy and ruckig (seconds): when a plan runs, not with the CLI
    from mission.export.planbuild import build_plan
    from mission.export.waypoints import thin_path
    from mission.ordering import order_pois
    from mission.smooth.optimize import optimize_path
    from mission.smooth.verify import verify_path
    from mission.timing.jerk_limited import time_flight
    from mission.world.geodesic import check_reachable
    from mission.world.prismfield import distance_field
    from mission.world.worldmap import WorldMap

    run = _Runner(STAGES, progress)
    log.info("planning %s: %d POIs, %d obstacles", scenario.name, len(scenario.pois),
             len(scenario.obstacles))

    with run.stage("reachability"):
        check_reachable(scenario)
    with run.stage("world_map"):
        world = WorldMap.build(scenario)
        # a 3-D scenario optimises against the prisms; the 2-D map (every footprint) stays the
        # figures' cost map
        field = distance_field(scenario, world)
    done("world_map", world=world)
    with run.stage("ordering"):
        order = order_pois(scenario, progress=run.fraction, solve=ordering_solve)
    done("ordering", order=order)
    with run.stage("smooth_path"):
        smooth = optimize_path(scenario, field, order, progress=run.fraction)
        s_m, pts_m = smooth.sample(PATH_SPACING_M)
        s_m = np.asarray(s_m, dtype=float)
        pts_m = np.asarray(pts_m, dtype=float)  # (N, 2), or (N, 3) on a 3-D path
        xy_m = pts_m if pts_m.shape[1] == 2 else np.ascontiguousarray(pts_m[:, :2])
        z_m = pts_m[:, 2].copy() if pts_m.shape[1] == 3 else None
    with run.stage("verification"):
        ver = verify_path(scenario, pts_m)
    if not ver.ok:
        raise PlanningError(f"{scenario.source or scenario.name}: the smooth path failed "
                            "verification: " + "; ".join(ver.failures))
    done("verification", xy_m=xy_m, z_m=z_m, verification=ver)

    _check_flight_length(scenario, float(ver.path_length_m))
    # the .plan's waypoints need only the verified path: thinned (mission.export.waypoints) in a
    # forked child while the timing stage runs here (mission.core.forkcall; inline when it cannot)
    with ForkCall(thin_path, scenario, pts_m) as waypoints:
        with run.stage("timing"):
            # the spline itself (not the samples) is timed: its arc length is the same verified
            # curve, with continuous derivatives for the jerk-limited profile
            flight = time_flight(scenario, smooth, yaw=yaw)
        done("timing", trajectory=flight.trajectory)
        with run.stage("plan_export"):
            qgc_plan = build_plan(scenario, pts_m, flight.trajectory, route=waypoints.result())

    return PlanResult(scenario=scenario, world=world, order=order, smooth=smooth, path_s_m=s_m,
                      path_xy_m=xy_m, path_z_m=z_m, verification=ver,
                      trajectory=flight.trajectory,
                      timing_summary=flight.summary, qgc_plan=qgc_plan, yaw=yaw,
                      stage_times_s=MappingProxyType(dict(run.times)),
                      stage_cpu_s=MappingProxyType(dict(run.cpu)))


def write_outputs(result: PlanResult, out_dir: str | Path, *, rate_hz: float = DEFAULT_RATE_HZ,
                  figures: bool = True, figure_worker: FigureWorker | None = None
                  ) -> dict[str, Any]:
    """Write the plan into ``out_dir`` atomically and return the report that was written.

    Files: ``report.json``, ``path.csv`` (``s_m,x_m,y_m,z_m``, ENU, z = altitude),
    ``trajectory.csv``, ``mission.plan``, ``mission.params`` (the fence ceiling and return
    height, QGroundControl's parameter file: :mod:`mission.export.siteparams`), and with
    ``figures`` the PNGs. ``out_dir`` is replaced
    as a whole (``mission.core.atomic.staged_dir``): on any error it keeps what it held before (an
    earlier plan, or nothing); on success it holds exactly these files, none of an earlier plan.
    An existing non-empty ``out_dir`` without ``report.json`` is refused (OutputError).
    ``figure_worker``: the worker that was drawing the figures during ``plan`` (its PNGs are
    used; any it did not return are drawn here).
    """
    check_rate_hz(rate_hz)
    rows = float(result.trajectory.duration_s) * rate_hz + 2
    if rows > MAX_CSV_ROWS:
        raise ScenarioError.at("", "--rate-hz", rate_hz,
                               f"the {result.trajectory.duration_s:.0f} s flight would need "
                               f"{rows:,.0f} rows in trajectory.csv (limit {MAX_CSV_ROWS:,})")
    t0, c0 = time.perf_counter(), time.process_time()
    written: list[str] = []
    with staged_dir(out_dir, marker="report.json") as stage:
        (stage / "path.csv").write_text(path_csv(result), encoding="utf-8")
        written.append("path.csv")
        result.trajectory.to_csv(stage / "trajectory.csv", rate_hz)
        (stage / "mission.plan").write_text(result.qgc_plan.to_json(), encoding="utf-8")
        site = site_params(result.scenario, result.path_enu_m)
        sc = result.scenario
        (stage / PARAMS_FILE).write_text(site.file_text(sc.name, sc.vehicle.mav_sys_id),
                                         encoding="utf-8")
        written += ["trajectory.csv", "mission.plan", PARAMS_FILE]
        if figures:
            pngs = (figure_worker.collect(result) if figure_worker is not None else
                    {j.file: draw(j) for j in result_jobs(result, rate_hz)})
            for name, data in pngs.items():
                (stage / name).write_bytes(data)
            written += list(pngs)
        report = build_report(result, rate_hz=rate_hz, files=["report.json", *written],
                              output_time_s=time.perf_counter() - t0,
                              output_cpu_s=time.process_time() - c0, site=site)
        (stage / "report.json").write_text(report_json(report), encoding="utf-8")
    log.info("wrote %d files to %s", len(written) + 1, out_dir)
    return report


def check_rate_hz(rate_hz: float) -> float:
    """``rate_hz`` if it is inside ``RATE_HZ_RANGE``, else ScenarioError naming ``--rate-hz``."""
    lo, hi = RATE_HZ_RANGE
    if not (isinstance(rate_hz, int | float) and lo <= rate_hz <= hi):
        raise ScenarioError.at("", "--rate-hz", rate_hz, f"must be in [{lo:g}, {hi:g}] Hz")
    return float(rate_hz)


def _check_flight_length(scenario: Scenario, path_length_m: float) -> None:
    """Refuse a flight too long to time, before the timing stage allocates its table."""
    v = scenario.vehicle
    est_s = (path_length_m / v.max_speed_m_s + scenario.altitude_m / v.max_climb_rate_m_s
             + scenario.altitude_m / v.max_descent_rate_m_s)
    if est_s > MAX_FLIGHT_S:
        raise ScenarioError.at(scenario.source, "vehicle.max_speed_m_s", v.max_speed_m_s,
                               f"the {path_length_m / 1000:.3g} km path takes at least "
                               f"{est_s / 3600:.1f} h to fly (limit {MAX_FLIGHT_S / 3600:g} h)")


def path_csv(result: PlanResult) -> str:
    """The verified samples as CSV text: ``s_m,x_m,y_m,z_m`` (ENU, z = altitude_m), 0.1 mm."""
    return csv_text(PATH_CSV_COLUMNS, np.column_stack([result.path_s_m, result.path_enu_m]), 4)
