"""``report.json``: what a plan achieved, in numbers a person or a script can check.

Every value comes from a stage's result (the verification of the exact geometry for clearance,
coverage and the order flown; the timed trajectory for the duration and the achieved maxima),
never from a target. JSON is written with ``allow_nan=False``: a quantity that is not finite
(the clearance of a site without obstacles) is ``null`` and says why in ``notes``.

Fields (units in the names, positions local ENU metres):

- ``scenario`` {name, source, n_pois, n_obstacles}, ``software`` {name, version}
- ``verified`` (true: only verified plans are ever written)
- ``order`` POI ids in the planned visiting order; ``order_flown`` the order in which the smooth
  path actually comes closest to each POI; ``order_changed``
- ``tour_length_m`` (ordering; ``ordering.metric`` says geodesic or euclidean),
  ``path_length_m``, ``path_over_tour``
- ``min_clearance_m``, ``min_clearance_at_m`` [x, y], ``min_clearance_obstacle`` (id),
  ``safety_distance_m``, ``airframe_radius_m`` (clearances are from the vehicle's centre; the
  airframe keeps ``min_clearance_m - airframe_radius_m`` from every obstacle)
- ``coverage`` {id: closest distance m}, ``coverage_s_m`` {id: arc length of the closest point},
  ``coverage_margin_m`` (least radius - distance over all POIs)
- ``ordering`` {solver, metric, cost, time_s}, ``spline`` {degree, n_control_points, time_scale_s}
- ``stage_times_s`` {stage: s} wall clock (plus ``outputs``), ``total_time_s``, and
  ``stage_cpu_s`` the CPU time of the same stages (the fairer number on a shared machine)
- timing: ``duration_s``, ``yaw``, ``rate_hz``, ``limits`` and ``achieved`` (norm maxima
  measured on the samples at ``rate_hz`` by finite differences of the sampled acceleration for
  jerk), ``limits_ok`` / ``limit_violations`` (achieved > limit + 1 %),
  ``duration_lower_bound_s`` / ``duration_ratio`` (to the time-optimal traversal with jerk
  ignored), ``max_deviation_m`` from the path, and ``timing``: the timing stage's own
  summary (per-leg ratios, its maxima, compute time)
- ``vehicle_params`` {file, GF_MAX_VER_DIST, RTL_RETURN_ALT, path_top_m, ceiling_margin_m}: what
  ``mission.params`` sets (:mod:`mission.export.siteparams`), and ``return`` {rtl_return_alt_m,
  ceiling_m, safe, overflown, blocked [{id, top_m, path_fraction, s_m}], walls}: the obstacles
  under PX4 Return's straight lines home and those no height below the ceiling clears
  (:mod:`mission.export.returnalt`); an unsafe Return or a path close under the ceiling is also
  a line in ``notes``
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from mission.core.version import __version__
from mission.export.siteparams import SiteParams, site_params
from mission.pipeline.result import PlanResult
from mission.scenario.ranges import AIRFRAME_RADIUS_M

LIMIT_TOLERANCE = 0.01
"""An achieved maximum may exceed its limit by this fraction (finite differences at rate_hz)."""



def build_report(result: PlanResult, *, rate_hz: float, files: Sequence[str] = (),
                 output_time_s: float | None = None, output_cpu_s: float | None = None,
                 site: SiteParams | None = None) -> dict[str, Any]:
    """The report of ``result`` as a JSON-ready dict (no NaN or infinity anywhere); ``site``:
    the plan's :class:`~mission.export.siteparams.SiteParams` if already computed."""
    sc = result.scenario
    ver = result.verification
    order = result.order
    notes: list[str] = []
    ids = [str(i) for i in order.order_ids]
    flown = [str(i) for i in ver.order_flown]
    coverage = {str(pid): float(v[0]) for pid, v in ver.coverage.items()}
    coverage_s = {str(pid): float(v[1]) for pid, v in ver.coverage.items()}
    radius = dict(zip(sc.poi_ids, sc.poi_radii_m.tolist(), strict=True))
    margin = min((radius[pid] - d for pid, d in coverage.items()), default=None)
    tour = float(order.tour_length_m)
    path_len = float(ver.path_length_m)
    clearance = float(ver.min_clearance_m)
    if not math.isfinite(clearance):
        notes.append("min_clearance_m is null: the site has no obstacles")
    obstacle = ver.min_clearance_obstacle
    spline = result.smooth.spline
    control = spline.control_points
    times = {k: float(v) for k, v in result.stage_times_s.items()}
    cpu = {k: float(v) for k, v in result.stage_cpu_s.items()}
    if output_time_s is not None:
        times["outputs"] = float(output_time_s)
    if output_cpu_s is not None:
        cpu["outputs"] = float(output_cpu_s)
    rep: dict[str, Any] = {
        "scenario": {"name": sc.name, "source": sc.source, "n_pois": len(sc.pois),
                     "n_obstacles": len(sc.obstacles), "closed": sc.closed},
        "software": {"name": "smoothcover", "version": __version__},
        "verified": bool(ver.ok),
        "order": ids,
        "order_flown": flown,
        "order_changed": ids != flown,
        "tour_length_m": tour,
        "path_length_m": path_len,
        "path_over_tour": path_len / tour if tour > 0 else None,
        "min_clearance_m": clearance if math.isfinite(clearance) else None,
        "min_clearance_at_m": _xy(ver.min_clearance_at_m) if math.isfinite(clearance) else None,
        "min_clearance_obstacle": None if obstacle is None else str(obstacle),
        "safety_distance_m": float(sc.vehicle.safety_distance_m),
        "airframe_radius_m": AIRFRAME_RADIUS_M,
        "coverage": coverage,
        "coverage_s_m": coverage_s,
        "coverage_margin_m": margin,
        "ordering": {"solver": str(order.solver), "metric": str(order.metric),
                     "cost": float(order.cost), "time_s": float(order.time_s)},
        "spline": {"degree": None if spline is None else int(spline.degree),
                   "n_control_points": None if control is None else int(len(control)),
                   "time_scale_s": float(result.smooth.time_scale_s)},
        "stage_times_s": times,
        "total_time_s": float(sum(times.values())),
        "stage_cpu_s": cpu,
        "files": list(files),
    }
    rep.update(timing_fields(result, rate_hz))
    site = site if site is not None else site_params(sc, result.path_enu_m)
    rep["vehicle_params"] = site.to_dict()
    rep["return"] = site.ret.to_dict()
    notes += site.notes()
    rep["notes"] = notes
    return _finite(rep)


def timing_fields(result: PlanResult, rate_hz: float) -> dict[str, Any]:
    """``duration_s``, ``limits`` and the ``achieved`` norm maxima of the timed trajectory."""
    traj = result.trajectory
    lim = result.scenario.vehicle
    duration = float(traj.duration_s)
    dt = 1.0 / rate_hz
    t_s = np.arange(0.0, duration + 0.5 * dt, dt)
    t_s[-1] = min(t_s[-1], duration)
    smp = traj.sample_many(t_s)
    vel = np.asarray(smp.vel_enu_m_s, dtype=float)
    acc = np.asarray(smp.acc_enu_m_s2, dtype=float)
    yaw_rate = np.asarray(smp.yaw_rate_enu_rad_s, dtype=float)
    jerk = np.diff(acc, axis=0) / np.diff(t_s)[:, None] if len(t_s) > 1 else np.zeros((0, 3))
    out: dict[str, Any] = {
        "duration_s": duration,
        "yaw": result.yaw,
        "rate_hz": float(rate_hz),
        "limits": {"max_speed_m_s": lim.max_speed_m_s, "max_accel_m_s2": lim.max_accel_m_s2,
                   "max_jerk_m_s3": lim.max_jerk_m_s3,
                   "max_yaw_rate_rad_s": lim.max_yaw_rate_rad_s,
                   "max_climb_rate_m_s": lim.max_climb_rate_m_s,
                   "max_descent_rate_m_s": lim.max_descent_rate_m_s,
                   "max_tilt_deg": lim.max_tilt_deg},
        "achieved": {"max_speed_m_s": _max_norm(vel), "max_accel_m_s2": _max_norm(acc),
                     "max_jerk_m_s3": _max_norm(jerk),
                     "max_yaw_rate_rad_s": float(np.max(np.abs(yaw_rate))) if yaw_rate.size
                     else 0.0,
                     "max_climb_rate_m_s": float(max(0.0, np.max(vel[:, 2]))) if len(vel)
                     else 0.0,
                     "max_descent_rate_m_s": float(max(0.0, -np.min(vel[:, 2]))) if len(vel)
                     else 0.0,
                     "max_tilt_deg": _max_tilt_deg(acc, vel, lim.drag_per_mass_1_s)},
    }
    over = [f"{k} {out['achieved'][k]:.3g} > {v:g}" for k, v in out["limits"].items()
            if out["achieved"][k] > v * (1.0 + LIMIT_TOLERANCE)]
    out["limits_ok"] = not over
    out["limit_violations"] = over
    summary = result.timing_summary
    out["duration_lower_bound_s"] = float(summary.lower_bound_s)
    out["duration_ratio"] = float(summary.ratio)
    out["max_deviation_m"] = float(summary.max_deviation_m)
    out["timing"] = summary.to_dict(lim)
    return out


def report_json(report: dict[str, Any]) -> str:
    """Serialise a report: 2-space indent, keys in insertion order, ``allow_nan=False``."""
    return json.dumps(report, indent=2, allow_nan=False) + "\n"


def _max_tilt_deg(acc: np.ndarray, vel: np.ndarray, drag_per_mass_1_s: float) -> float:
    """Largest tilt (deg) of the thrust the plan needs: the specific force ``a - g + k v`` (ENU,
    ``k`` the vehicle's drag allowance), as the timing stage's tilt budget counts it."""
    if not len(acc):
        return 0.0
    f_h = np.linalg.norm(acc[:, :2] + drag_per_mass_1_s * vel[:, :2], axis=1)
    return float(np.degrees(np.max(np.arctan2(f_h, 9.80665 + acc[:, 2]))))


def _max_norm(v: np.ndarray) -> float:
    return float(np.max(np.linalg.norm(v, axis=1))) if len(v) else 0.0


def _xy(p: Any) -> list[float]:
    a = np.asarray(p, dtype=float).ravel()
    return [float(a[0]), float(a[1])]


def _finite(obj: Any) -> Any:
    """Replace non-finite floats by None, recursively (numpy scalars become Python numbers)."""
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
