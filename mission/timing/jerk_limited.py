"""Time parameterisation: the jerk-limited 1-DoF profile along the arc length of a path.

The timed position is ``q(s(t))`` with ``q`` the arc-length path (``mission.smooth.path``), so the
vehicle never leaves the geometric path. The coverage path is timed by ``mission.timing.topp``
(the default) or by the knot chain (``mission.timing.chain``), both held to the limits of
``mission.timing.limits`` (the speed cap, the tilt budget, the exact-norm check, the lower
bound); the knobs are ``mission.timing.config.TimingConfig``.

A flight is three legs, each from rest to rest: the vertical takeoff at the path start from the
ground (z = 0) to the path height, the path, and the vertical descent at the path end.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mission.core.errors import PlanningError, ScenarioError
from mission.scenario.model import Scenario, VehicleLimits
from mission.smooth.path import ArcLengthPath, PathSource
from mission.timing.chain import chain_profile
from mission.timing.config import METHODS, TimingConfig
from mission.timing.limits import (
    G_M_S2,
    cone_tilt,
    heading_curvature,
    level_tilt,
    lower_bound_s,
    norm_violations,
    tilt_budget,
    tracking_allowance_m_s2,
)
from mission.timing.pathgeometry import GridSamples
from mission.timing.profile1d import Profile1D, WarpedProfile, ruckig_segment
from mission.timing.timelaw import ChainProfile, SmoothedProfile, SplineProfile
from mission.timing.topp import ToppLimits, stop_points, topp_profile
from mission.timing.trajectory import Trajectory, build_table
from mission.timing.yaw import poi_yaw, travel_yaw

log = logging.getLogger(__name__)

YAW_MODES = ("travel", "poi")


@dataclass(frozen=True)
class LegTiming:
    """One leg: its path, its 1-DoF profile and its lower bound (seconds)."""

    name: str
    path: ArcLengthPath
    profile: Profile1D
    lower_bound_s: float
    n_segments: int = 1


@dataclass(frozen=True)
class TimingSummary:
    """What ``report.json`` records about the timing stage."""

    duration_s: float
    lower_bound_s: float
    ratio: float
    path_duration_s: float
    path_lower_bound_s: float
    path_ratio: float
    max_speed_m_s: float
    max_accel_m_s2: float
    max_jerk_m_s3: float
    max_yaw_rate_rad_s: float
    max_deviation_m: float
    compute_time_s: float
    n_segments: int

    def to_dict(self, limits: VehicleLimits) -> dict[str, Any]:
        """JSON-ready: durations, ratio, achieved maxima and the limits they are held to."""
        return {
            "duration_s": round(self.duration_s, 3),
            "lower_bound_s": round(self.lower_bound_s, 3),
            "ratio_to_lower_bound": round(self.ratio, 4),
            "path_duration_s": round(self.path_duration_s, 3),
            "path_lower_bound_s": round(self.path_lower_bound_s, 3),
            "path_ratio_to_lower_bound": round(self.path_ratio, 4),
            "achieved": {"max_speed_m_s": round(self.max_speed_m_s, 4),
                         "max_accel_m_s2": round(self.max_accel_m_s2, 4),
                         "max_jerk_m_s3": round(self.max_jerk_m_s3, 4),
                         "max_yaw_rate_deg_s": round(float(np.degrees(self.max_yaw_rate_rad_s)),
                                                     3)},
            "limits": {"max_speed_m_s": limits.max_speed_m_s,
                       "max_accel_m_s2": limits.max_accel_m_s2,
                       "max_jerk_m_s3": limits.max_jerk_m_s3,
                       "max_yaw_rate_deg_s": round(float(np.degrees(limits.max_yaw_rate_rad_s)),
                                                   3),
                       "max_climb_rate_m_s": limits.max_climb_rate_m_s,
                       "max_descent_rate_m_s": limits.max_descent_rate_m_s},
            "max_deviation_m": round(self.max_deviation_m, 6),
            "compute_time_s": round(self.compute_time_s, 3),
            "n_segments": self.n_segments,
        }


@dataclass(frozen=True)
class TimedFlight:
    """The result of ``time_flight``: the trajectory, its legs and the summary."""

    trajectory: Trajectory
    legs: tuple[LegTiming, ...]
    summary: TimingSummary


# --- public entry points ---------------------------------------------------------------------
def time_path(scenario: Scenario, path: PathSource, *, yaw: str = "travel",
              config: TimingConfig | None = None) -> Trajectory:
    """The timed flight (takeoff, ``path``, landing) as a ``Trajectory``; see ``time_flight``."""
    return time_flight(scenario, path, yaw=yaw, config=config).trajectory


def time_flight(scenario: Scenario, path: PathSource, *, yaw: str = "travel",
                config: TimingConfig | None = None) -> TimedFlight:
    """Time the whole flight within ``scenario.vehicle``'s limits.

    Parameters
    ----------
    scenario : the scenario (vehicle limits, altitude, POIs for ``yaw="poi"``).
    path : the coverage path: an ``ArcLengthPath`` (ENU, at altitude), an object with a
        ``spline`` attribute (``SmoothPath``) or a ``BSpline`` (planar; lifted to
        ``scenario.altitude_m``), or a polyline array (N, 2) / (N, 3).
    yaw : ``"travel"`` (nose along the direction of travel) or ``"poi"`` (face each POI
        while inside its radius).
    """
    cfg = config or TimingConfig()
    if yaw not in YAW_MODES:
        raise ScenarioError.at(scenario.source, "yaw", yaw,
                               f"must be one of {', '.join(YAW_MODES)}")
    if cfg.method not in METHODS:
        raise ValueError(f"TimingConfig.method = {cfg.method!r}: must be one of "
                         f"{', '.join(METHODS)}")
    t_start = time.perf_counter()
    main = as_arc_length_path(path, scenario.altitude_m)
    lim = scenario.vehicle
    p0, p1 = main(np.array([0.0]))[0], main(np.array([main.length_m]))[0]
    legs: list[LegTiming] = []
    if p0[2] > 1e-6:
        up = ArcLengthPath.from_polyline(np.array([[p0[0], p0[1], 0.0], p0]))
        # limits are norms: a climb faster than max_speed_m_s would break the speed limit
        legs.append(_time_line("takeoff", up, min(lim.max_climb_rate_m_s, lim.max_speed_m_s),
                               lim, cfg))
    legs.append(_time_curve("path", main, lim, cfg, yaw_capped=cfg.travel_yaw_exact))
    if p1[2] > 1e-6:
        down = ArcLengthPath.from_polyline(np.array([p1, [p1[0], p1[1], 0.0]]))
        legs.append(_time_line("landing", down,
                               min(lim.max_descent_rate_m_s, lim.max_speed_m_s), lim, cfg))
    traj = _assemble(scenario, legs, yaw, cfg)
    elapsed = time.perf_counter() - t_start
    summary = _summarise(traj, legs, elapsed, cfg.table_rate_hz)
    log.info("timing: %.1f s flight (lower bound %.1f s, ratio %.3f), %d segments, %.2f s",
             summary.duration_s, summary.lower_bound_s, summary.ratio, summary.n_segments,
             elapsed)
    return TimedFlight(traj, tuple(legs), summary)


def as_arc_length_path(path: PathSource, altitude_m: float) -> ArcLengthPath:
    """Accept the shapes a caller may have: see ``time_flight``."""
    if isinstance(path, ArcLengthPath):
        return path
    curve = getattr(path, "spline", None)
    if curve is not None:
        return ArcLengthPath.from_curve(curve, 0.0, 1.0, z_m=altitude_m)
    if callable(path):
        return ArcLengthPath.from_curve(path, 0.0, 1.0, z_m=altitude_m)
    arr = np.asarray(path, dtype=float)
    if arr.ndim == 2 and arr.shape[1] == 2:
        arr = np.column_stack([arr, np.full(len(arr), altitude_m)])
    return ArcLengthPath.from_polyline(arr)


# --- legs ------------------------------------------------------------------------------------
def _time_line(name: str, path: ArcLengthPath, v_max: float, lim: VehicleLimits,
               cfg: TimingConfig) -> LegTiming:
    """A straight leg from rest to rest (takeoff, landing): one ruckig segment, on the slowing
    clock of ``cfg.line_warp`` (``profile1d.WarpedProfile``: one local maximum of the jerk a
    pulse instead of a flat top)."""
    prof = ruckig_segment(0.0, 0.0, path.length_m, 0.0, max_velocity=cfg.margin * v_max,
                          max_acceleration=cfg.margin * lim.max_accel_m_s2,
                          max_jerk=cfg.margin * lim.max_jerk_m_s3)
    if cfg.line_warp > 0.0:
        prof = WarpedProfile(prof, cfg.line_warp)   # type: ignore[assignment]
    return LegTiming(name, path, prof, lower_bound_s(path, v_max, lim.max_accel_m_s2))


def _time_curve(name: str, path: ArcLengthPath, lim: VehicleLimits, cfg: TimingConfig, *,
                yaw_capped: bool) -> LegTiming:
    """The coverage path by ``cfg.method``: ``_time_curve_topp`` or the knot chain
    (``mission.timing.chain.chain_profile``), and its lower bound."""
    n = max(3, int(np.ceil(path.length_m / cfg.grid_m)) + 1)
    s = np.linspace(0.0, path.length_m, n)
    if cfg.method == "topp":
        return _time_curve_topp(name, path, s, lim, cfg, yaw_capped=yaw_capped)
    prof, n_seg = chain_profile(path, s, lim, cfg, yaw_capped=yaw_capped)
    lb = lower_bound_s(path, lim.max_speed_m_s, lim.max_accel_m_s2, grid_m=cfg.grid_m,
                       tilt=level_tilt(path, lim, cfg), tilt_3d=cone_tilt(lim, cfg),
                       vz=(lim.max_climb_rate_m_s, lim.max_descent_rate_m_s))
    return LegTiming(name, path, prof, lb, n_seg)


def _time_curve_topp(name: str, path: ArcLengthPath, s: NDArray[np.float64],
                     lim: VehicleLimits, cfg: TimingConfig, *, yaw_capped: bool) -> LegTiming:
    """The coverage path by ``mission.timing.topp`` (no knots, no repair); the exact norms, the
    tilt and the climb and descent rates are checked every 5 ms on the result, and a profile
    over any of them is a ``PlanningError`` (never a plan). A budget below the drag at top
    speed is not an error here: the tilt circle caps the speed below ``A / k``."""
    v_max = cfg.margin * lim.max_speed_m_s
    a_max, j_max = cfg.margin * lim.max_accel_m_s2, cfg.margin * lim.max_jerk_m_s3
    tilt_a, drag = tilt_budget(lim, cfg)
    if tilt_a <= 0.05 * cfg.margin * lim.tilt_accel_m_s2():
        raise PlanningError(f"timing: vehicle.max_tilt_deg = {lim.max_tilt_deg:g} leaves no "
                            f"tilt to plan with after the tracking allowance of "
                            f"{tracking_allowance_m_s2(lim, cfg):.2f} m/s^2 at max_jerk_m_s3 = "
                            f"{lim.max_jerk_m_s3:g} (raise the tilt or lower the jerk)")
    tl = ToppLimits(v_max=v_max, a_max=a_max, j_max=j_max, tilt_a=tilt_a, drag=drag,
                    tilt_tan=cfg.margin * lim.tilt_accel_m_s2() / G_M_S2,
                    climb_m_s=cfg.margin * lim.max_climb_rate_m_s,
                    descent_m_s=cfg.margin * lim.max_descent_rate_m_s,
                    trust_rounds=cfg.topp_trust_rounds)
    samples = GridSamples.of(path, s)   # s: the cfg.grid_m grid (stop_points' and the bound's)
    stops = stop_points(path, tl, cfg.grid_m, cfg.stop_speed_m_s, samples)
    grid_m = topp_grid_m(path.length_m, v_max, j_max, cfg.grid_m)
    parts = []
    for s0, s1 in zip(stops[:-1], stops[1:], strict=True):
        if s1 - s0 < 1e-3:   # stops closer than 1 mm are one stop
            continue
        sg = np.linspace(s0, s1, max(3, int(np.ceil((s1 - s0) / grid_m)) + 1))
        cap = np.full(len(sg), v_max)
        if yaw_capped:
            d1, d2 = path.derivatives(sg, 2, min_order=1)
            # (at the nodes: tl.rate_share of the limit leaves room for the time law between)
            with np.errstate(divide="ignore"):
                cap = np.minimum(cap, tl.rate_share * cfg.margin * lim.max_yaw_rate_rad_s
                                 / np.abs(heading_curvature(d1, d2)))
        cap[[0, -1]] = 0.0
        part = topp_profile(path, cap, sg, tl, stop_speed_m_s=cfg.stop_speed_m_s,
                            samples=samples)
        parts.append(_smoothed_within_limits(path, part, lim, cfg, tl, yaw_capped))
    prof = ChainProfile(tuple(parts))
    lb = lower_bound_s(path, lim.max_speed_m_s, lim.max_accel_m_s2, grid_m=cfg.grid_m,
                       tilt=level_tilt(path, lim, cfg), tilt_3d=cone_tilt(lim, cfg),
                       vz=(lim.max_climb_rate_m_s, lim.max_descent_rate_m_s),
                       grid_derivatives=(samples.node[0], samples.node[1]))
    return LegTiming(name, path, prof, lb, len(parts))  # type: ignore[arg-type]


TAP_S = 0.01   # the jerk smoothing's tap spacing (s)


def _smoothed_within_limits(path: ArcLengthPath, part: SplineProfile, lim: VehicleLimits,
                            cfg: TimingConfig, tl: ToppLimits, yaw_capped: bool
                            ) -> SplineProfile | SmoothedProfile:
    """``part`` convolved with the widest Gaussian that keeps it within the limits, tried in
    turn: centred, its width fading to zero over ``topp_smoothing_ramp_s`` at each end (no
    time spent; sigma at most ``cfg.topp_jerk_smoothing_s`` and a sixth of the ramp), else half
    of that; else trailing, costing (6 sigma) at most ``topp_smoothing_share`` of the piece's
    time, else half of it; else none (the tangential norms of a convolution stay
    within the part's, but the lateral ones, ``kappa(s) v^2``, mix speeds of neighbouring
    points: random 40 broke the tilt by 0.7 % at sigma = 80 ms). The exact norms, the tilt and
    the climb and descent rates are checked every 5 ms; a piece over them even unsmoothed is a
    ``PlanningError`` (a defect of the construction, never a plan to write). Taps are 10 ms
    apart (9 taps 22.5 ms apart, sampled at 50 Hz, made flat steps of |j|: more local maxima,
    not fewer), sigma rounded to a whole number of them over 3 sigma."""
    a_max, j_max = cfg.margin * lim.max_accel_m_s2, cfg.margin * lim.max_jerk_m_s3
    _, drag = tilt_budget(lim, cfg)
    yaw_max = cfg.margin * lim.max_yaw_rate_rad_s if yaw_capped else np.inf
    ramp = min(cfg.topp_smoothing_ramp_s, part.duration_s / 4.0)
    trailing = min(cfg.topp_jerk_smoothing_s,
                   cfg.topp_smoothing_share * part.duration_s / 6.0)
    tries: list[tuple[float, float]] = []   # (sigma, ramp): ramp 0 the trailing kernel
    if ramp > 0.0:   # the width fades at the ends: no time spent, sigma a share of the ramp
        sigma = min(cfg.topp_jerk_smoothing_s, ramp / 6.0)
        tries += [(sigma, ramp), (0.5 * sigma, ramp)]
    # the trailing kernel smooths the piece's ends too: where the part's own start from rest
    # is over a limit (the figure-eight at 2.5 m/s^2 and 6 m/s^3: |j| 1.02 x at s = 0.05 m),
    # it is what keeps the piece within them, at 6 sigma of time
    tries += [(trailing, 0.0), (0.5 * trailing, 0.0), (0.0, 0.0)]
    over: tuple[NDArray[np.float64], NDArray[np.float64], str] = (np.zeros(0), np.zeros(0), "")
    for sig, rmp in tries:
        # whole 10 ms taps over +-3 sigma (sigma rounded to that): the 5 ms check and the
        # 100 Hz table then fall on the taps' lattice (SmoothedProfile._on_lattice)
        half = round(3.0 * sig / TAP_S)
        prof = (SmoothedProfile(part, half * TAP_S / 3.0, 2 * half + 1, rmp)
                if half >= 1 else part)
        over = norm_violations(path, prof, a_max, j_max, yaw_max,
                               (tl.tilt_tan, tracking_allowance_m_s2(lim, cfg), drag),
                               (tl.climb_m_s, tl.descent_m_s))
        if not len(over[0]):
            return prof
    raise PlanningError(f"timing: the speed profile exceeds the vehicle limits at "
                        f"{len(over[0])} samples near s = "
                        f"{', '.join(f'{x:.2f}' for x in np.unique(np.round(over[0], 2))[:5])}"
                        f" m of {path.length_m:.1f} m ({over[2]}); not planned")


def topp_grid_m(length_m: float, v_max: float, j_max: float, grid_m: float,
                max_nodes: int = 200_000) -> float:
    """TOPP's arc-length step (m): ``grid_m``, finer for a slow vehicle, whose start from rest
    at full jerk to ``v_max`` covers only ``(2 v_max)^1.5 / (6 sqrt(j_max))`` (5.4 cm at
    0.5 m/s and 10 m/s^3): at least 8 steps there (coarser, the LP's differences cannot
    follow it and the stop cells broke |j| fivefold), and at most ``max_nodes`` steps."""
    start_m = (2.0 * v_max) ** 1.5 / (6.0 * math.sqrt(j_max))
    return max(min(grid_m, start_m / 8.0), length_m / max_nodes)


# --- assembly --------------------------------------------------------------------------------
def _assemble(scenario: Scenario, legs: list[LegTiming], yaw: str, cfg: TimingConfig
              ) -> Trajectory:
    """Sample the legs on the table grid: positions, velocities, accelerations and yaw."""
    rate = cfg.table_rate_hz
    pos, vel, acc, tan, dtan, speed, times = [], [], [], [], [], [], []
    offset = 0.0
    for k, leg in enumerate(legs):
        # nodes on the global grid k / rate (so CSV rows at rate / n fall on nodes) plus the
        # leg's end points
        end = offset + leg.profile.duration_s
        grid = np.arange(np.floor(offset * rate) + 1, np.ceil(end * rate)) / rate
        t = np.concatenate([[offset], grid[(grid > offset + 1e-9) & (grid < end - 1e-9)], [end]])
        if k > 0:
            t = t[1:]
        t = t - offset
        s, sd, sdd = leg.profile.evaluate(t, 3)   # (no jerk: the table holds none)
        q, q1, q2 = leg.path.derivatives(s, 2)
        pos.append(q)
        vel.append(q1 * sd[:, None])
        acc.append(q2 * (sd**2)[:, None] + q1 * sdd[:, None])
        tan.append(q1)
        dtan.append(q2)
        speed.append(sd)
        times.append(t + offset)
        offset += leg.profile.duration_s
    t_all = np.concatenate(times)
    p_all = np.concatenate(pos)
    yaw_rad, yaw_rate = travel_yaw(np.concatenate(tan), np.concatenate(dtan),
                                   np.concatenate(speed))
    if yaw == "poi" or not cfg.travel_yaw_exact:
        pois = scenario.poi_xy_m if yaw == "poi" else np.zeros((0, 2))
        yaw_rad, yaw_rate = poi_yaw(t_all, p_all, yaw_rad, pois, scenario.poi_radii_m,
                                    cfg.margin * scenario.vehicle.max_yaw_rate_rad_s)
    bounds = []
    off = 0.0
    for leg in legs:
        off += leg.profile.duration_s
        bounds.append(off)
    return build_table(t_all, p_all, np.concatenate(vel), np.concatenate(acc), yaw_rad,
                       yaw_rate, phase_end_s=tuple(bounds),
                       phase_names=tuple(leg.name for leg in legs))


def _summarise(traj: Trajectory, legs: list[LegTiming], elapsed_s: float, rate_hz: float
               ) -> TimingSummary:
    """Achieved maxima on the table nodes (exact states; jerk by finite differences) and the
    deviation of the interpolated positions from the path between nodes."""
    jerk = np.linalg.norm(np.diff(traj.acc_enu_m_s2, axis=0), axis=1) / np.diff(traj.t_s)
    dev, off = 0.0, 0.0
    for leg in legs:
        # interpolated position vs the path at the midpoints between the table's nodes (the
        # global 1 / rate_hz grid), where the quintic's error peaks (x^3 (1 - x)^3); at four
        # points a step until session 5
        end = off + leg.profile.duration_s
        tt = (np.arange(np.floor(off * rate_hz), np.ceil(end * rate_hz)) + 0.5) / rate_hz
        tt = tt[(tt > off) & (tt < end)]
        if len(tt):
            (s,) = leg.profile.evaluate(tt - off, 1)   # the position alone
            got = traj.positions(tt)
            dev = max(dev, float(np.max(np.linalg.norm(got - leg.path(s), axis=1))))
        off += leg.profile.duration_s
    path_leg = next(leg for leg in legs if leg.name == "path")
    lb = sum(leg.lower_bound_s for leg in legs)
    return TimingSummary(
        duration_s=traj.duration_s, lower_bound_s=lb, ratio=traj.duration_s / lb,
        path_duration_s=path_leg.profile.duration_s, path_lower_bound_s=path_leg.lower_bound_s,
        path_ratio=path_leg.profile.duration_s / path_leg.lower_bound_s,
        max_speed_m_s=float(np.max(np.linalg.norm(traj.vel_enu_m_s, axis=1))),
        max_accel_m_s2=float(np.max(np.linalg.norm(traj.acc_enu_m_s2, axis=1))),
        max_jerk_m_s3=float(np.max(jerk)),
        max_yaw_rate_rad_s=float(np.max(np.abs(traj.yaw_rate_rad_s))),
        max_deviation_m=dev, compute_time_s=elapsed_s,
        n_segments=sum(leg.n_segments for leg in legs))
