"""The elevation profile of a 3-D plan: height along the path, obstacle tops passed over, POIs.

``elevation.png`` (issue 16): the path's height ``z`` against its arc length ``s``, the top of
every obstacle whose footprint lies under the path (and, lighter, the top plus the safety
distance the path must keep), each POI's height at the arc length of its closest approach, and
the altitude band. ``ElevationData.of`` computes the series (plain arrays: it pickles to the
figure worker); ``elevation_figure`` draws it.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from mission.core.closest import closest_samples
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)

MAX_SAMPLES = 20_000
"""Most path samples the profile keeps (evenly thinned)."""


@dataclass(frozen=True)
class ElevationData:
    """The elevation profile's series.

    s_m, z_m : (N,) arc length along the path and height above the ground, m.
    top_m : (N,) top of the highest obstacle whose footprint is under each sample, m (NaN: none).
    poi_s_m, poi_z_m : (P,) arc length of each POI's closest approach and its height, m.
    poi_ids : the POIs' ids.
    band_m : (min_altitude_m, max_altitude_m).
    safety_m : vehicle.safety_distance_m.
    """

    s_m: NDArray[np.float64]
    z_m: NDArray[np.float64]
    top_m: NDArray[np.float64]
    poi_s_m: NDArray[np.float64]
    poi_z_m: NDArray[np.float64]
    poi_ids: tuple[str, ...]
    band_m: tuple[float, float]
    safety_m: float

    @classmethod
    def of(cls, scenario: Scenario, pos_enu_m: NDArray[np.float64]) -> ElevationData:
        """The profile of the path ``pos_enu_m`` (N, 3) ENU m through ``scenario``."""
        p = np.asarray(pos_enu_m, dtype=float)
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        poi = scenario.poi_xyz_m
        poi_s = s[closest_samples(p, poi)[0]]   # (a scan per POI: 8.6 s on 1000 POIs)
        keep = np.unique(np.linspace(0, len(p) - 1, min(len(p), MAX_SAMPLES)).astype(int))
        p, s = p[keep], s[keep]
        top = np.full(len(p), np.nan)
        for obs in scenario.obstacles:
            if not np.isfinite(obs.top_m):
                continue
            x0, y0, x1, y1 = obs.bbox_m()
            near = ((p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1))
            if not near.any():
                continue
            idx = np.flatnonzero(near)
            under = idx[obs.signed_distance(p[idx, :2]) <= 0.0]
            top[under] = np.fmax(top[under], obs.top_m)
        return cls(s, p[:, 2].copy(), top, poi_s, poi[:, 2].copy(), scenario.poi_ids,
                   (float(scenario.min_altitude_m), float(scenario.max_altitude_m)),
                   float(scenario.vehicle.safety_distance_m))


def _step_corners(y: NDArray[np.float64]) -> NDArray[np.intp]:
    """The samples of ``y`` (N,) a ``step="mid"`` plot needs: the two on either side of every
    change of value, and the ends. The steps between them are the same (a run of equal values is
    one flat segment), with a few vertices instead of one per path sample (20 000)."""
    if len(y) < 3:
        return np.arange(len(y))
    change = np.flatnonzero(y[1:] != y[:-1])
    return np.unique(np.r_[0, change, change + 1, len(y) - 1])


def elevation_figure(data: ElevationData, scenario: Scenario):  # -> Figure
    """``elevation.png``: height along the path with the obstacle tops and the POIs."""
    from matplotlib.figure import Figure  # here: planning imports this module, never matplotlib

    fig = Figure(figsize=(9.0, 3.6), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    s, z, top = data.s_m, data.z_m, data.top_m
    lo, hi = data.band_m
    ax.axhspan(lo, hi, color="0.93", zorder=0, label="altitude band")
    ground = np.where(np.isfinite(top), top, 0.0)
    cover = np.where(np.isfinite(top), top + data.safety_m, 0.0)
    k = _step_corners(ground)
    under = np.isfinite(top[k])  # no zero-height sliver along the ground where nothing is under
    ax.fill_between(s[k], 0.0, ground[k], where=under, step="mid", color="#8c6d4f", alpha=0.85,
                    zorder=1, label="obstacle top under the path")
    ax.fill_between(s[k], ground[k], cover[k], where=under, step="mid", color="#8c6d4f",
                    alpha=0.25, zorder=1, label=f"+ safety distance ({data.safety_m:g} m)")
    ax.plot(s, z, color="#1f4e9c", linewidth=1.6, zorder=3, label="path height")
    ax.scatter(data.poi_s_m, data.poi_z_m, marker="*", s=60, color="#d62728", zorder=4,
               label="POI height")
    ax.set_xlabel("arc length along the path [m]")
    ax.set_ylabel("height above ground [m]")
    z_top = max(float(np.nanmax(z)) if len(z) else hi, float(np.nanmax(data.poi_z_m))
                if len(data.poi_z_m) else 0.0)
    if np.isfinite(top).any():
        z_top = max(z_top, float(np.nanmax(top)) + data.safety_m)
    ax.set_ylim(0.0, min(hi, z_top) * 1.15 + 0.5)
    ax.set_xlim(0.0, float(s[-1]) if len(s) else 1.0)
    # y given: the title sits where matplotlib would put it (no ticks on top), without it
    # measuring the y tick labels once more to find out
    ax.set_title(f"{scenario.name}: elevation profile", y=1.0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    # fixed margins (what tight_layout chose for these labels, with room for 3-digit heights):
    # tight_layout measured every text first, a second draw of the figure
    fig.subplots_adjust(left=0.075, right=0.983, bottom=0.161, top=0.9)
    return fig


def plot_elevation(scenario: Scenario, pos_enu_m: NDArray[np.float64], path: str | Path) -> None:
    """Save ``elevation.png`` of the path ``pos_enu_m`` (N, 3) ENU m."""
    from mission.plots.figures import save_png

    save_png(elevation_figure(ElevationData.of(scenario, pos_enu_m), scenario), path)
