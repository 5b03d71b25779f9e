"""The knobs of the time parameterisation (``TimingConfig``): the margin, the shares of the
vehicle limits, the grids and the method (``mission.timing.jerk_limited`` takes them)."""

from __future__ import annotations

from dataclasses import dataclass

from mission.timing.tilt_allowance import TrackingModel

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
    line_warp: float = 0.005        # takeoff and landing on a clock slowing by this share
    #                                 (profile1d.WarpedProfile: no flat jerk tops; 0: off)
    topp_jerk_smoothing_s: float = 0.05  # "topp": sigma of the Gaussian the time law is
    #                                 convolved with (rounds the jerk pulses; 0: off), at most
    topp_smoothing_share: float = 0.005  # "topp": and at most this share of a piece's time
    #                                 spent on it (6 sigma): a short piece gets a narrower one
    topp_smoothing_ramp_s: float = 1.0  # "topp": > 0: the Gaussian centred and its width
    #                                 fading to 0 over this much of each end of a piece (no
    #                                 time spent, sigma <= ramp / 6; the share then unused);
    #                                 0: the trailing kernel, 6 sigma spent a piece
    #: the cascade the plan is flown through: its tilt overshoot at the jerk limit is taken
    #: off the tilt budget (mission.timing.tilt_allowance, docs/tilt.md); None: no allowance
    tracking: TrackingModel | None = TrackingModel()
