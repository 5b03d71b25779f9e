"""Time parameterisation: the jerk-limited 1-DoF profile along the arc length of a path.

The timed position is ``q(s(t))`` with ``q`` the arc-length path (``mission.smooth.path``), so the
vehicle never leaves the geometric path. With ``v = ds/dt``, the vector limits (norms) are

- velocity ``|q' v| = v``;
- acceleration ``|q'' v^2 + q' dv/dt|^2 = (kappa v^2)^2 + (dv/dt)^2``;
- jerk ``|q''' v^3 + 3 q'' v dv/dt + q' d2v/dt2| <= |q'''| v^3 + 3 kappa v |dv/dt| + |d2v/dt2|``.

The speed cap ``v_cap(s)``: the speed limit, the lateral acceleration (``kappa v^2 <=
lateral_share a_max``) and the pure-curvature jerk term (``|q'''| v^3 <= jerk_share_curvature
j_max``). Ruckig plans along ``s`` with ``tangential_accel_share a_max`` and
``tangential_jerk_share j_max``. These shares do not guarantee the norms by themselves (the
coupling term ``3 kappa v dv/dt`` and the sum are not budgeted), so the exact norms are then
evaluated along the profile and, wherever one exceeds its limit, the cap is lowered below the
speed flown there and the profile is planned again ("norm repair"): the result is checked, not
assumed.

The 1-DoF profile is a chain of ruckig time-optimal segments between knots at rest (ends,
corners, hairpins whose cap is below ``stop_speed_m_s``) or at the local minima of the cap (zero
acceleration there), with knot speeds from a forward-backward look-ahead pass (the closed-form
jerk-limited distance to change speed). Every segment whose speed rises above the cap is split at
its worst point and the chain recomputed. The lower bound is the forward-backward time-optimal
traversal under the speed and acceleration-norm limits alone (jerk ignored; the friction circle
``(kappa v^2)^2 + (dv/dt)^2 <= a_max^2``, each grid step taken optimistically so the bound is
valid).

The tilt budget (``VehicleLimits.max_tilt_deg``, with the drag allowance ``drag_per_mass_1_s =
k``): a multicopter tilts its thrust along the specific force ``a - g + k v``, so on the level
path the tilt is ``atan(|a_h + k v_h| / g)`` and the budget is ``|a_h + k v_h| <= A = g
tan(max_tilt)``. Along the path ``|a + k v|^2 = (kappa v^2)^2 + (dv/dt + k v)^2``; it is enforced
where the acceleration norm is: the curvature cap (``kappa v^2 <= lateral_share sqrt(A^2 -
(k v_max)^2)``), ruckig's tangential limit (``<= tangential_accel_share (A - k v_max)``) and the
norm repair (the exact ``|a_h + k v_h|`` along the profile).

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
from mission.timing.profile1d import Profile1D, max_reachable_m_s, ruckig_segment
from mission.timing.tilt_allowance import TrackingModel, tilt_overshoot_m_s2
from mission.timing.topp import ChainProfile, SmoothedProfile, ToppLimits, stop_points, topp_profile
from mission.timing.trajectory import Trajectory, build_table
from mission.timing.yaw import poi_yaw, travel_yaw

log = logging.getLogger(__name__)

YAW_MODES = ("travel", "poi")
G_M_S2 = 9.80665                # standard gravity (the tilt budget's)
METHODS = ("topp", "chain")   # the time parameterisations (TimingConfig.method)


@dataclass(frozen=True)
class TimingConfig:
    """Knobs of the time parameterisation (fractions of the vehicle limits)."""

    margin: float = 0.99            # every limit is planned at this fraction of itself
    lateral_share: float = 0.97     # share of max accel for kappa v^2 (the curvature cap)
    jerk_share_curvature: float = 0.9   # share of max jerk for |q'''| v^3 (a speed cap)
    tangential_accel_share: float = 0.9  # ruckig's acceleration limit along the path
    tangential_jerk_share: float = 0.6   # ruckig's jerk limit along the path
    repair_factor: float = 0.98     # a repaired cap is this fraction of the speed flown there
    repair_window_m: float = 0.05   # half-width of a repair
    stop_speed_m_s: float = 0.05    # a cap minimum below this becomes a stop (hairpins)
    creep_m_s: float = 1e-3         # speed always allowed next to a stop
    travel_yaw_exact: bool = False  # True: yaw = path heading exactly (caps the speed in turns);
    #                                 False: the heading is followed within the yaw-rate limit
    max_repairs: int = 25
    grid_m: float = 0.05            # arc-length grid of the speed cap
    table_rate_hz: float = 100.0    # rate of the trajectory's interpolation table
    max_refinements: int = 200      # rounds of knot insertion
    method: str = "topp"            # "topp": reachability pass + one jerk LP (mission.timing.topp);
    #                                 "chain": ruckig knot chain + norm repair (before 2026-12-20)
    topp_trust_rounds: int = 0      # "topp": sequential-LP re-solves (b <= 1.21 b_prev)
    topp_jerk_smoothing_s: float = 0.03  # "topp": sigma of the Gaussian the time law is
    #                                 convolved with (rounds the jerk pulses; 0: off)
    #: the cascade the plan is flown through: its tilt overshoot at the jerk limit is taken
    #: off the tilt budget (mission.timing.tilt_allowance, docs/tilt.md); None: no allowance
    tracking: TrackingModel | None = TrackingModel()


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
    summary = _summarise(traj, legs, elapsed)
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


# --- the speed cap and the lower bound -------------------------------------------------------
def speed_cap(path: ArcLengthPath, s_m: NDArray[np.float64], v_max: float,
              lim: VehicleLimits, cfg: TimingConfig, *, yaw_capped: bool
              ) -> NDArray[np.float64]:
    """The speed cap (N,) m/s at arc lengths ``s_m`` (N,): speed limit, lateral acceleration,
    the curvature jerk terms, (travel yaw) the yaw rate ``kappa_xy v`` and the climb and
    descent rates ``v dz/ds``."""
    _, d1, d2, d3 = path.derivatives(s_m, 3)
    kappa = np.linalg.norm(d2, axis=1)
    c3 = np.linalg.norm(d3, axis=1)
    a_max, j_max = cfg.margin * lim.max_accel_m_s2, cfg.margin * lim.max_jerk_m_s3
    tilt_a, drag = tilt_budget(lim, cfg)
    a_lat = min(a_max, math.sqrt(max(tilt_a**2 - (drag * v_max) ** 2, 1e-12)))
    with np.errstate(divide="ignore"):
        caps = [np.full(len(s_m), v_max),
                np.sqrt(cfg.lateral_share * a_lat / kappa),
                np.cbrt(cfg.jerk_share_curvature * j_max / c3)]
        if yaw_capped:
            kxy = np.abs(_heading_curvature(d1, d2))
            caps.append(cfg.margin * lim.max_yaw_rate_rad_s / kxy)
        caps.append(cfg.margin * lim.max_climb_rate_m_s / np.maximum(d1[:, 2], 0.0))
        caps.append(cfg.margin * lim.max_descent_rate_m_s / np.maximum(-d1[:, 2], 0.0))
    return np.min(caps, axis=0)


def tilt_budget(lim: VehicleLimits, cfg: TimingConfig, *, margined: bool = True
                ) -> tuple[float, float]:
    """The planned tilt budget: the horizontal specific force ``A = margin g tan(max_tilt) - D``
    (m/s^2), ``D`` the tracking allowance (``mission.timing.tilt_allowance``: the flown overshoot at
    the jerk limit), and the drag allowance ``k`` (1/s); the path keeps ``|a_h + k v_h| <= A``.
    ``margined=False``: without ``cfg.margin`` (the lower bound's limit)."""
    f = cfg.margin if margined else 1.0
    return f * lim.tilt_accel_m_s2() - tracking_allowance_m_s2(lim, cfg), lim.drag_per_mass_1_s


def tracking_allowance_m_s2(lim: VehicleLimits, cfg: TimingConfig) -> float:
    """``D`` (m/s^2): the flown tilt's overshoot of the plan at the vehicle's jerk limit, for
    an acceleration ramp to ``min(a_max, g tan(max_tilt))`` (0 without ``cfg.tracking``)."""
    if cfg.tracking is None:
        return 0.0
    return tilt_overshoot_m_s2(cfg.tracking, cfg.margin * lim.max_jerk_m_s3,
                               min(lim.max_accel_m_s2, lim.tilt_accel_m_s2()))


def lower_bound_s(path: ArcLengthPath, v_max: float, a_max: float, *, grid_m: float = 0.05,
                  norm: bool = True, tilt: tuple[float, float] = (math.inf, 0.0),
                  vz: tuple[float, float] = (math.inf, math.inf)) -> float:
    """Time-optimal traversal (s) from rest to rest with ``|v| <= v_max`` and ``|a| <= a_max``
    (jerk ignored), stopping at corners: a forward-backward pass over ``b = v^2``.

    ``norm=True`` (default): the acceleration *norm* is limited, ``(kappa v^2)^2 + (dv/dt)^2 <=
    a_max^2`` (the friction circle: in a curve less is left for speeding up or braking).
    ``norm=False``: the tangential and the lateral part each ``<= a_max`` (a relaxation, up to
    ``sqrt(2) a_max``; the bound before 2026-12). Every step is taken optimistically (the
    smaller curvature of its two grid points, the tangential acceleration available at the
    step's lower speed, the cap at the grid points only), so the result stays a lower bound.
    ``tilt = (A m/s^2, k 1/s)``: also the tilt circle of a level path, ``(kappa v^2)^2 + (dv/dt
    + k v)^2 <= A^2`` (speeding up at the step's lower speed; braking with the drag's help at
    ``v_max``, both optimistic). ``vz = (climb, descent)`` m/s: the vertical speed of a path
    whose height changes, ``v dz/ds``, within them (at the grid points).
    """
    n = max(3, int(np.ceil(path.length_m / grid_m)) + 1)
    s = np.linspace(0.0, path.length_m, n)
    _, d1, d2 = path.derivatives(s, 2)
    kappa = np.linalg.norm(d2, axis=1)
    with np.errstate(divide="ignore"):
        cap2 = np.minimum.reduce([np.full(n, v_max**2), min(a_max, tilt[0]) / kappa,
                                  (vz[0] / np.maximum(d1[:, 2], 0.0)) ** 2,
                                  (vz[1] / np.maximum(-d1[:, 2], 0.0)) ** 2])
    cap2[[0, -1]] = 0.0
    for c in path.corner_s_m:
        cap2[int(np.argmin(np.abs(s - c)))] = 0.0
    ds = np.diff(s)
    k_step = np.minimum(kappa[:-1], kappa[1:]) if norm else np.zeros(len(ds))
    v2 = _forward_backward(cap2, ds, a_max, k_step, tilt, v_max)
    v = np.sqrt(v2)
    return float(np.sum(2.0 * ds / np.maximum(v[:-1] + v[1:], 1e-12)))


def _forward_backward(cap2: NDArray[np.float64], ds: NDArray[np.float64], a: float,
                      kappa_step: NDArray[np.float64] | None = None,
                      tilt: tuple[float, float] = (math.inf, 0.0), v_max: float = 0.0
                      ) -> NDArray[np.float64]:
    """Greatest ``v^2`` (N,) under ``cap2`` (N,) with the tangential acceleration
    ``sqrt(a^2 - (kappa v^2)^2)`` per step (``kappa_step`` (N - 1,) 1/m; None: ``a``), and
    within the tilt circle ``tilt`` (see ``lower_bound_s``)."""
    v2 = cap2.copy()
    k = np.zeros(len(ds)) if kappa_step is None else kappa_step
    a2 = a * a
    t_a, drag = tilt
    t2 = t_a * t_a if math.isfinite(t_a) else math.inf
    for i in range(len(ds)):
        lat = k[i] * v2[i]
        room = math.sqrt(max(a2 - lat * lat, 0.0))
        if t2 < math.inf:
            room = min(room, math.sqrt(max(t2 - lat * lat, 0.0)) - drag * math.sqrt(v2[i]))
        v2[i + 1] = min(v2[i + 1], v2[i] + 2.0 * ds[i] * max(room, 0.0))
    for i in range(len(ds) - 1, -1, -1):
        lat = k[i] * v2[i + 1]
        room = math.sqrt(max(a2 - lat * lat, 0.0))
        if t2 < math.inf:
            room = min(room, math.sqrt(max(t2 - lat * lat, 0.0)) + drag * v_max)
        v2[i] = min(v2[i], v2[i + 1] + 2.0 * ds[i] * room)
    return v2


# --- legs ------------------------------------------------------------------------------------
def _time_line(name: str, path: ArcLengthPath, v_max: float, lim: VehicleLimits,
               cfg: TimingConfig) -> LegTiming:
    """A straight leg from rest to rest (takeoff, landing): one ruckig segment."""
    prof = ruckig_segment(0.0, 0.0, path.length_m, 0.0, max_velocity=cfg.margin * v_max,
                          max_acceleration=cfg.margin * lim.max_accel_m_s2,
                          max_jerk=cfg.margin * lim.max_jerk_m_s3)
    return LegTiming(name, path, prof, lower_bound_s(path, v_max, lim.max_accel_m_s2))


def _time_curve(name: str, path: ArcLengthPath, lim: VehicleLimits, cfg: TimingConfig, *,
                yaw_capped: bool) -> LegTiming:
    """The coverage path: knots, look-ahead speeds, ruckig segments, refinement, and repair.

    After each solve the exact acceleration and jerk norms are evaluated along the profile;
    where either exceeds its (margined) limit the speed cap is lowered below the speed flown
    there, and the chain is solved again.
    """
    n = max(3, int(np.ceil(path.length_m / cfg.grid_m)) + 1)
    s = np.linspace(0.0, path.length_m, n)
    if cfg.method == "topp":
        return _time_curve_topp(name, path, s, lim, cfg, yaw_capped=yaw_capped)
    v_max = cfg.margin * lim.max_speed_m_s
    cap = _stops(speed_cap(path, s, v_max, lim, cfg, yaw_capped=yaw_capped), cfg.stop_speed_m_s)
    a_max, j_max = cfg.margin * lim.max_accel_m_s2, cfg.margin * lim.max_jerk_m_s3
    tilt_a, drag = tilt_budget(lim, cfg)
    a_t = cfg.tangential_accel_share * min(a_max, tilt_a - drag * v_max)
    if a_t <= 0.0:
        raise PlanningError(f"timing: vehicle.max_tilt_deg = {lim.max_tilt_deg:g} leaves no "
                            f"acceleration at max_speed_m_s = {lim.max_speed_m_s:g} with "
                            f"drag_per_mass_1_s = {drag:g} (raise the tilt or lower the speed)")
    j_t = cfg.tangential_jerk_share * j_max
    for round_ in range(cfg.max_repairs + 1):
        chain = _KnotChain(s, cap, a_t, j_t, v_max, cfg.creep_m_s)
        prof, n_seg = chain.solve(_initial_knots(s, cap, path.corner_s_m), cfg.max_refinements)
        yaw_max = cfg.margin * lim.max_yaw_rate_rad_s if yaw_capped else np.inf
        bad_s, bad_v, _ = _norm_violations(
            path, prof, a_max, j_max, yaw_max,
            (cfg.margin * lim.tilt_accel_m_s2() / G_M_S2, tracking_allowance_m_s2(lim, cfg), drag),
            (cfg.margin * lim.max_climb_rate_m_s, cfg.margin * lim.max_descent_rate_m_s))
        if len(bad_s) == 0:
            break
        log.debug("timing: repair round %d: %d samples over the a/j limits near s = %s", round_,
                  len(bad_s), np.unique(np.round(bad_s)))
        if round_ == cfg.max_repairs:
            raise PlanningError(f"timing: acceleration/jerk norms still over the limits after "
                                f"{cfg.max_repairs} repairs (worst near s = {bad_s[0]:.2f} m)")
        # Lower the cap below the speed flown, over a window that widens while a violation
        # persists (a wider slow stretch also removes the dv/dt coupling term of the jerk).
        half = cfg.repair_window_m * (1 + round_)
        for sb, vb in zip(bad_s, bad_v, strict=True):
            lo, hi = np.searchsorted(s, [sb - half, sb + half])
            cap[lo:hi] = np.minimum(cap[lo:hi], max(cfg.repair_factor * vb, 2 * cfg.creep_m_s))
    lb = lower_bound_s(path, lim.max_speed_m_s, lim.max_accel_m_s2, grid_m=cfg.grid_m,
                       tilt=_level_tilt(path, lim, cfg),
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
    stops = stop_points(path, tl, cfg.grid_m, cfg.stop_speed_m_s)
    grid_m = topp_grid_m(path.length_m, v_max, j_max, cfg.grid_m)
    parts = []
    for s0, s1 in zip(stops[:-1], stops[1:], strict=True):
        if s1 - s0 < 1e-3:   # stops closer than 1 mm are one stop
            continue
        sg = np.linspace(s0, s1, max(3, int(np.ceil((s1 - s0) / grid_m)) + 1))
        cap = np.full(len(sg), v_max)
        if yaw_capped:
            _, d1, d2 = path.derivatives(sg, 2)
            # (at the nodes: tl.rate_share of the limit leaves room for the time law between)
            with np.errstate(divide="ignore"):
                cap = np.minimum(cap, tl.rate_share * cfg.margin * lim.max_yaw_rate_rad_s
                                 / np.abs(_heading_curvature(d1, d2)))
        cap[[0, -1]] = 0.0
        part = topp_profile(path, cap, sg, tl, stop_speed_m_s=cfg.stop_speed_m_s)
        parts.append(SmoothedProfile(part, cfg.topp_jerk_smoothing_s)
                     if cfg.topp_jerk_smoothing_s > 0.0 else part)
    prof = ChainProfile(tuple(parts))
    yaw_max = cfg.margin * lim.max_yaw_rate_rad_s if yaw_capped else np.inf
    over = _norm_violations(path, prof, a_max, j_max, yaw_max,
                            (tl.tilt_tan, tracking_allowance_m_s2(lim, cfg), drag),
                            (tl.climb_m_s, tl.descent_m_s))
    if len(over[0]):
        # the profile is built to the limits, so this is a defect of the construction, never a
        # plan to write: refuse, naming what and where
        raise PlanningError(f"timing: the speed profile exceeds the vehicle limits at "
                            f"{len(over[0])} samples near s = "
                            f"{', '.join(f'{x:.2f}' for x in np.unique(np.round(over[0], 2))[:5])}"
                            f" m of {path.length_m:.1f} m ({over[2]}); not planned")
    lb = lower_bound_s(path, lim.max_speed_m_s, lim.max_accel_m_s2, grid_m=cfg.grid_m,
                       tilt=_level_tilt(path, lim, cfg),
                       vz=(lim.max_climb_rate_m_s, lim.max_descent_rate_m_s))
    return LegTiming(name, path, prof, lb, len(parts))  # type: ignore[arg-type]


def topp_grid_m(length_m: float, v_max: float, j_max: float, grid_m: float,
                max_nodes: int = 200_000) -> float:
    """TOPP's arc-length step (m): ``grid_m``, finer for a slow vehicle, whose start from rest
    at full jerk to ``v_max`` covers only ``(2 v_max)^1.5 / (6 sqrt(j_max))`` (5.4 cm at
    0.5 m/s and 10 m/s^3): at least 8 steps there (coarser, the LP's differences cannot
    follow it and the stop cells broke |j| fivefold), and at most ``max_nodes`` steps."""
    start_m = (2.0 * v_max) ** 1.5 / (6.0 * math.sqrt(j_max))
    return max(min(grid_m, start_m / 8.0), length_m / max_nodes)


def _level_tilt(path: ArcLengthPath, lim: VehicleLimits, cfg: TimingConfig
                ) -> tuple[float, float]:
    """The lower bound's tilt circle (unmargined budget less the tracking allowance) for a
    level path; a path that climbs gets none (the circle there is not the level one)."""
    z = path(np.linspace(0.0, path.length_m, 16))[:, 2]
    if float(np.ptp(z)) > 1e-6:
        return math.inf, 0.0
    return tilt_budget(lim, cfg, margined=False)


def _norm_violations(path: ArcLengthPath, prof: Profile1D, a_max: float, j_max: float,
                     yaw_rate_max: float, tilt: tuple[float, float, float] = (np.inf, 0.0, 0.0),
                     vz: tuple[float, float] = (np.inf, np.inf), *, dt_s: float = 0.005
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """Arc lengths (K,) m where |a|, |j|, the travel yaw rate, the tilt or the climb / descent
    rate (``vz`` m/s) exceeds its limit, speeds (K,) m/s that would bring each back within it
    (the speed flown there, scaled down), and the worst excess in words. The tilt, ``tilt =
    (tan(max_tilt), D m/s^2, k 1/s)``: the horizontal specific force ``F_h = a_h + k v_h``
    within ``tan(max_tilt) (g + a_z) - D`` (level: ``|F_h| <= g tan(max_tilt) - D``; the budget
    is positive, ``tilt_budget`` refuses one that is not)."""
    t = np.linspace(0.0, prof.duration_s, max(3, int(np.ceil(prof.duration_s / dt_s)) + 1))
    sv, sd, sdd, sddd = prof.evaluate(t)
    _, q1, q2, q3 = path.derivatives(sv, 3)
    acc = q2 * (sd**2)[:, None] + q1 * sdd[:, None]
    jerk = q3 * (sd**3)[:, None] + q2 * (3 * sd * sdd)[:, None] + q1 * sddd[:, None]
    ratios = {"|a|": np.linalg.norm(acc, axis=1) / a_max,
              "|j|": np.linalg.norm(jerk, axis=1) / j_max,
              "yaw rate": np.abs(_heading_curvature(q1, q2) * sd) / yaw_rate_max}
    tan, allowance, drag = tilt
    f_h = np.linalg.norm(acc[:, :2] + drag * q1[:, :2] * sd[:, None], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_z = np.minimum(acc[:, 2], acc[:, 2] + drag * q1[:, 2] * sd)
        room = tan * (G_M_S2 + f_z) - allowance
        ratios["tilt"] = np.where(room > 0.0, f_h / np.maximum(room, 1e-12), np.inf)
        ratios["climb rate"] = q1[:, 2] * sd / vz[0]
        ratios["descent rate"] = -q1[:, 2] * sd / vz[1]
    worst = max(ratios, key=lambda k: float(np.max(ratios[k])))
    bad = np.zeros(len(sv), dtype=bool)
    for r in ratios.values():
        bad |= r > 1 + 1e-6
    # Speed factor that would fix each: a ~ v^2, j ~ v^3, yaw rate ~ v (at fixed dv/dt).
    pw = {"|a|": 0.5, "|j|": 1.0 / 3.0, "yaw rate": 1.0, "tilt": 0.5, "climb rate": 1.0,
          "descent rate": 1.0}
    fix = np.minimum.reduce([np.ones(len(sv))] + [np.maximum(r, 1e-12) ** -pw[k]
                                                  for k, r in ratios.items()])
    what = f"{worst} {float(np.max(ratios[worst])):.3f} x its limit"
    return sv[bad], sd[bad] * fix[bad], what


def _stops(cap: NDArray[np.float64], stop_m_s: float) -> NDArray[np.float64]:
    """Where the cap dips below ``stop_m_s``: a stop (0) at the lowest point of each dip and
    ``stop_m_s`` around it (the norm repair lowers that further where needed)."""
    low = cap < stop_m_s
    if not np.any(low):
        return cap
    out = cap.copy()
    edges = np.flatnonzero(np.diff(np.concatenate([[0], low.astype(np.int8), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out[a:b] = stop_m_s
        out[a + int(np.argmin(cap[a:b]))] = 0.0
    return out


def _initial_knots(s: NDArray[np.float64], cap: NDArray[np.float64],
                   corners: tuple[float, ...]) -> dict[int, float]:
    """Grid index -> knot speed cap: the ends and corners at rest, local cap minima at the cap."""
    knots = {0: 0.0, len(s) - 1: 0.0}
    for c in corners:
        knots[int(np.argmin(np.abs(s - c)))] = 0.0
    interior = cap[1:-1]
    is_min = (interior <= cap[:-2]) & (interior < cap[2:]) & (interior < 0.999 * cap.max())
    for i in np.flatnonzero(is_min) + 1:
        knots.setdefault(int(i), float(cap[i]))
    return knots


class _KnotChain:
    """Ruckig segments between knots on the arc-length grid, refined until under the cap."""

    def __init__(self, s: NDArray[np.float64], cap: NDArray[np.float64], a_t: float,
                 j_t: float, v_max: float, creep_m_s: float):
        self.s, self.cap, self.a_t, self.j_t, self.v_max = s, cap, a_t, j_t, v_max
        self.creep_m_s = creep_m_s  # speed always allowed (through stops of the cap)
        self._cache: dict[tuple[int, int, float, float, float],
                          tuple[Profile1D, tuple[int, float] | None]] = {}

    def solve(self, knots: dict[int, float], max_refinements: int) -> tuple[Profile1D, int]:
        """Solve, splitting every segment that rises above the cap, until none does."""
        seg_vmax: dict[int, float] = {}
        for _ in range(max_refinements + 1):
            idx, speeds = self._speeds(knots, seg_vmax)
            parts, bad_segments = [], []
            for k in range(len(idx) - 1):
                i0, i1 = idx[k], idx[k + 1]
                vm = seg_vmax.get(i0, self.v_max)
                prof, bad = self._segment(i0, i1, speeds[k], speeds[k + 1], vm)
                parts.append(prof)
                if bad is not None:
                    bad_segments.append((bad[0], i0, i1))
            if not bad_segments:
                return Profile1D.concatenate(parts), len(parts)
            for i_bad, i0, i1 in bad_segments:
                if i_bad in knots:  # split next to the knot instead
                    i_bad = i0 + 1 if i_bad == i0 else i1 - 1
                if i0 < i_bad < i1 and i_bad not in knots:
                    knots[i_bad] = float(self.cap[i_bad])
                else:
                    # One grid step: cap the segment's speed at the larger end cap.
                    seg_vmax[i0] = max(float(self.cap[[i0, i1]].max()), self.creep_m_s)
        raise PlanningError(f"timing: speed profile still above the curvature cap after "
                            f"{max_refinements} refinement rounds")

    def _speeds(self, knots: dict[int, float], seg_vmax: dict[int, float]
                ) -> tuple[list[int], list[float]]:
        """Knot indices and their speeds after the forward-backward look-ahead pass."""
        idx = sorted(knots)
        w = [min(knots[i], self.v_max) for i in idx]
        for k in range(len(idx) - 1):   # a segment's own speed cap bounds both its ends
            vm = seg_vmax.get(idx[k])
            if vm is not None:
                w[k], w[k + 1] = min(w[k], vm), min(w[k + 1], vm)
        dist = [(self.s[idx[k + 1]] - self.s[idx[k]]) * (1 - 1e-9) for k in range(len(idx) - 1)]
        for k in range(len(idx) - 1):
            w[k + 1] = min(w[k + 1], max_reachable_m_s(w[k], dist[k], self.a_t, self.j_t,
                                                       w[k + 1]))
        for k in range(len(idx) - 2, -1, -1):
            w[k] = min(w[k], max_reachable_m_s(w[k + 1], dist[k], self.a_t, self.j_t, w[k]))
        return idx, w

    def _segment(self, i0: int, i1: int, v0: float, v1: float, vm: float
                 ) -> tuple[Profile1D, tuple[int, float] | None]:
        """The ruckig segment between knots and its worst cap violation (cached)."""
        key = (i0, i1, round(v0, 12), round(v1, 12), vm)
        hit = self._cache.get(key)
        if hit is None:
            prof = ruckig_segment(float(self.s[i0]), v0, float(self.s[i1]), v1,
                                  max_velocity=max(vm, v0, v1), max_acceleration=self.a_t,
                                  max_jerk=self.j_t)
            hit = (prof, self._violation(prof, i0, i1))
            self._cache[key] = hit
        return hit

    def _violation(self, prof: Profile1D, i0: int, i1: int) -> tuple[int, float] | None:
        """(grid index, excess m/s) of the worst speed above the cap in a segment, or None."""
        n = max(8, 4 * (i1 - i0))
        t = np.linspace(0.0, prof.duration_s, n)
        sv, v, _, _ = prof.evaluate(t)
        # The cap on a grid interval is the larger of its ends (a stop knot has cap 0).
        seg_cap = self.cap[i0:i1 + 1]
        j = np.clip(np.searchsorted(self.s[i0:i1 + 1], sv, side="right") - 1, 0,
                    max(0, i1 - i0 - 1))
        cap = np.maximum(np.maximum(seg_cap[j], seg_cap[np.minimum(j + 1, i1 - i0)]),
                         self.creep_m_s)
        excess = v - cap
        k = int(np.argmax(excess))
        if excess[k] <= 1e-6 * max(1.0, cap[k]):
            return None
        i = int(np.clip(np.searchsorted(self.s, sv[k]), i0, i1))
        if i in (i0, i1):
            i = int(np.clip(i, i0 + 1, i1 - 1)) if i1 - i0 > 1 else i
        return i, float(excess[k])


def _heading_curvature(d1: NDArray[np.float64], d2: NDArray[np.float64]) -> NDArray[np.float64]:
    """d(heading)/ds (N,) rad/m of the horizontal projection (0 where the tangent is vertical)."""
    h2 = d1[:, 0] ** 2 + d1[:, 1] ** 2
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    return np.where(h2 > 1e-12, cross / np.maximum(h2, 1e-12), 0.0)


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
        s, sd, sdd, _ = leg.profile.evaluate(t)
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


def _summarise(traj: Trajectory, legs: list[LegTiming], elapsed_s: float) -> TimingSummary:
    """Achieved maxima on the table nodes (exact states; jerk by finite differences) and the
    deviation of the interpolated positions from the path between nodes."""
    jerk = np.linalg.norm(np.diff(traj.acc_enu_m_s2, axis=0), axis=1) / np.diff(traj.t_s)
    dev, off = 0.0, 0.0
    for leg in legs:  # midpoints between nodes: interpolated position vs the path
        tt = np.arange(off + 0.0025, off + leg.profile.duration_s, 0.005)
        if len(tt):
            s, _, _, _ = leg.profile.evaluate(tt - off)
            got = traj.sample_many(tt).pos_enu_m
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
