"""Figures of the timed trajectory: ``profile.png`` (speed, vertical velocity, acceleration, jerk
and yaw rate against their limits over time) and ``path_speed.png`` (the track coloured by speed).

Matplotlib's object API with the Agg canvas (no pyplot state), imported only here.
"""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.transforms import Bbox

from mission.plots.figures import plot_path_speed, png_bytes
from mission.plots.frozenregions import FrozenFigure, FrozenRegions, Group
from mission.plots.profiledata import Panel, ProfileData, profile_panels
from mission.scenario.model import Scenario, VehicleLimits
from mission.timing.trajectory import Trajectory

log = logging.getLogger(__name__)


def profile_figure(traj: Trajectory, scenario: Scenario) -> Figure:
    """``profile.png``: |v|, v_z, |a|, |j| and |yaw rate| over time, each with its limits
    (v_z between the descent and climb rates)."""
    return profile_data_figure(ProfileData.of(traj), scenario)


#: the panels of ``profile.png`` (``profile_panels``), top to bottom
PROFILE_PANELS = 5
#: the tick marks a panel's time axis and value axis need for a flight of minutes (more are
#: made when drawing if a figure needs them)
_PROFILE_TICKS = (8, 7)
#: a panel's value axis: from 0 (a norm) or 1.15 x the lower limit, to 1.15 x the upper limit or
#: the data's extreme beyond it
_HEADROOM = 1.15


@dataclass
class ProfileSkeleton:
    """The part of ``profile.png`` that no trajectory data decides: the figure, its panels, their
    grid and tick marks (a third of the figure's drawing time, matplotlib's tick objects mostly),
    built while the timing stage runs (:func:`profile_skeleton`) and filled once, by
    :func:`profile_data_figure` (the PNG is the same byte for byte).

    Built for a vehicle (``limits``), it holds each panel's limit lines, legend, label and value
    range as they are for data within the limits (``ranges``), an empty line for the data
    (``lines``), and the value axes' tick labels and labels frozen (``frozen``:
    :class:`~mission.plots.frozenregions.FrozenRegions`, rendered ahead)."""

    fig: Figure
    axes: Sequence[Axes]
    used: bool = False
    limits: VehicleLimits | None = None
    lines: tuple[Line2D, ...] = ()
    ranges: tuple[tuple[float, float], ...] = ()
    phase_lines: tuple[tuple[Line2D, ...], ...] = ()


def profile_skeleton(scenario: Scenario | None = None) -> ProfileSkeleton:
    """An empty ``profile.png``: the figure, :data:`PROFILE_PANELS` panels sharing one time axis
    (tick labels on the bottom panel only), grids, and tick marks made ahead; with ``scenario``
    (``figurejobs.PREPARERS`` passes it), also what its vehicle's limits decide: the limit
    lines, legends, labels and value ranges, the value axes rendered ahead."""
    fig = FrozenFigure(figsize=(10, 10), dpi=100)
    FigureCanvasAgg(fig)
    # one time axis for every panel, set on each (what sharex=True showed: the same limits,
    # tick labels on the bottom panel only) without matplotlib measuring every sibling's tick
    # labels for every panel
    axes = fig.subplots(PROFILE_PANELS, 1)
    for ax in axes[:-1]:
        ax.tick_params(labelbottom=False)
    nx, ny = _PROFILE_TICKS
    for ax in axes:
        ax.xaxis.get_major_ticks(nx)
        ax.yaxis.get_major_ticks(ny)
        ax.grid(True, alpha=0.3)
    skeleton = ProfileSkeleton(fig, tuple(axes))
    if scenario is not None:
        _frame(skeleton, scenario.vehicle)
    return skeleton


def _y_range(p: Panel) -> tuple[float, float]:
    """A panel's value axis: what the data and the limits decide."""
    top = _HEADROOM * max(p.upper, float(np.max(p.y)) if len(p.y) else 0.0)
    if p.lower is None:
        return 0.0, top
    return _HEADROOM * min(p.lower, float(np.min(p.y)) if len(p.y) else 0.0), top


def _draw_limits(ax: Axes, p: Panel) -> None:
    """The panel's limit lines (a zero line between two limits), label and legend."""
    up = "limit" if p.lower is None else "climb limit"
    ax.axhline(p.upper, color="red", linestyle="--", linewidth=1.0, label=f"{up} {p.upper:g}")
    if p.lower is not None:
        ax.axhline(p.lower, color="red", linestyle="--", linewidth=1.0,
                   label=f"descent limit {-p.lower:g}")
        ax.axhline(0.0, color="gray", linewidth=0.6)
    ax.set_ylim(*_y_range(p))
    ax.set_ylabel(p.label)
    ax.legend(loc="upper right", fontsize=8)


def _layout(fig: Figure, axes: Sequence[Axes]) -> None:
    axes[-1].set_xlabel("time [s]")
    # fixed margins (what tight_layout chose for these labels): tight_layout measured every
    # tick label first, a third of the figure's drawing time
    fig.subplots_adjust(left=0.075, right=0.985, bottom=0.05, top=0.955, hspace=0.12)


def _phase_line(ax: Axes, end_s: float) -> Line2D:
    return ax.axvline(end_s, color="gray", linewidth=0.8, alpha=0.6)


#: phase boundaries' lines a skeleton makes ahead in each panel
_PHASE_LINES = 2

_NO_DATA = ProfileData(*(np.zeros(0),) * 6, (), (), 0.0)


def _panel_key(p: Panel) -> tuple:
    return p.key, p.label, p.upper, p.lower, p.color


def _frame(skeleton: ProfileSkeleton, limits: VehicleLimits) -> None:
    """Fill ``skeleton`` with what ``limits`` decide and freeze the value axes' labels."""
    fig, axes = skeleton.fig, skeleton.axes
    panels = profile_panels(_NO_DATA, limits)
    lines = []
    for ax, p in zip(axes, panels, strict=True):
        # the data's line first (drawn under the limits, as when plotted with its data)
        lines.append(ax.plot([], [], color=p.color, linewidth=1.0)[0])
        _draw_limits(ax, p)
    # the phase boundaries' lines (a flight has takeoff, path and landing: two), placed at the end
    skeleton.phase_lines = tuple(
        tuple(_phase_line(ax, 0.0) for _ in range(_PHASE_LINES)) for ax in axes)
    for ln in (ln for lines in skeleton.phase_lines for ln in lines):
        ln.set_visible(False)
    _layout(fig, axes)
    skeleton.limits = limits
    skeleton.lines = tuple(lines)
    skeleton.ranges = tuple(ax.get_ylim() for ax in axes)
    for ax in axes[:-1]:
        # no time label above the bottom panel: nothing to place from the tick labels' extents
        ax.xaxis.set_label_coords(*ax.xaxis.label.get_position(),
                                  transform=ax.xaxis.label.get_transform())
    frozen = FrozenRegions(fig, [_value_axis_group(ax) for ax in axes])
    if frozen.freeze():
        fig.frozen = frozen
        # the legends' text measured on the canvas's renderer (matplotlib caches it per renderer)
        renderer = fig.canvas.get_renderer()
        for ax in axes:
            ax.get_legend().draw(renderer)
        renderer.clear()


def _value_axis_group(ax: Axes) -> Group:
    """A panel's value-axis tick labels and label, in the margin left of it."""
    axis = ax.yaxis

    def draw(renderer) -> None:
        # the axis without its grid lines and tick marks (drawn with the figure): its labels
        lines = [(ln, ln.get_visible()) for t in axis.get_major_ticks()
                 for ln in (t.gridline, t.tick1line, t.tick2line)]
        for ln, _ in lines:
            ln.set_visible(False)
        try:
            axis.draw(renderer)
        finally:
            for ln, visible in lines:
                ln.set_visible(visible)

    def extent(renderer) -> Bbox | None:
        # the labels drawn (of the ticks in view) and the axis label, as laid out by that draw
        lo, hi = sorted(axis.get_view_interval())
        tol = 1e-9 * (hi - lo)
        texts = [t.label1 for t in axis.get_major_ticks() if lo - tol <= t.get_loc() <= hi + tol]
        texts += [axis.label, axis.offsetText]
        boxes = [a.get_window_extent(renderer) for a in texts if a.get_visible() and a.get_text()]
        return Bbox.union(boxes) if boxes else None

    return Group(lambda: (*(t.label1 for t in axis.get_major_ticks()), axis.label,
                          axis.offsetText),
                 extent, draw)


def profile_data_figure(d: ProfileData, scenario: Scenario,
                        skeleton: ProfileSkeleton | None = None) -> Figure:
    """:func:`profile_figure` from data already sampled (:meth:`ProfileData.of`), the panels of
    :func:`~mission.plots.profiledata.profile_panels`, drawn into ``skeleton`` if one was built
    ahead (:func:`profile_skeleton`; once: a skeleton holds one figure)."""
    t = d.t_s
    panels = profile_panels(d, scenario.vehicle)
    if len(panels) != PROFILE_PANELS:
        raise ValueError(f"profile.png has {PROFILE_PANELS} panels, not {len(panels)}")
    if skeleton is None:
        skeleton = profile_skeleton()
    if skeleton.used:
        raise ValueError("this profile skeleton already holds a figure")
    skeleton.used = True
    if skeleton.limits is not None and (
            [_panel_key(p) for p in profile_panels(_NO_DATA, skeleton.limits)]
            != [_panel_key(p) for p in panels]):
        return profile_data_figure(d, scenario)   # built for other limits: drawn whole
    fig, axes = skeleton.fig, skeleton.axes
    span = float(t[-1] - t[0]) if len(t) > 1 else 1.0
    t_lim = (float(t[0]) - 0.05 * span, float(t[-1]) + 0.05 * span) if len(t) else (0.0, 1.0)
    for ax in axes:
        ax.set_xlim(*t_lim)
    if skeleton.limits is None:
        for ax, p in zip(axes, panels, strict=True):
            ax.plot(t, p.y, color=p.color, linewidth=1.0)
            _draw_limits(ax, p)
    else:
        frozen = getattr(fig, "frozen", None)
        for k, (ax, p, line) in enumerate(zip(axes, panels, skeleton.lines, strict=True)):
            line.set_data(t, p.y)
            y_range = _y_range(p)
            if y_range != skeleton.ranges[k]:   # the data beyond a limit: its own value axis
                ax.set_ylim(*y_range)
                if frozen is not None:
                    frozen.release(k)
    ends = d.phase_end_s[:-1]
    for ax, made in zip(axes, skeleton.phase_lines or ((),) * len(axes), strict=True):
        for ln, end in zip(made, ends, strict=False):   # made ahead: moved into place
            ln.set_xdata([end, end])
            ln.set_visible(True)
        for end in ends[len(made):]:
            _phase_line(ax, end)
        for ln in made[len(ends):]:
            ln.remove()
    names = " | ".join(d.phase_names)
    fig.suptitle(f"{scenario.name}: {d.duration_s:.1f} s ({names})", fontsize=11)
    if skeleton.limits is None:
        _layout(fig, axes)
    return fig


def plot_profile(traj: Trajectory, scenario: Scenario, path: str | Path) -> None:
    """Write :func:`profile_figure` to ``path`` (PNG)."""
    _save_atomic(profile_figure(traj, scenario), Path(path))


def _save_atomic(fig: Figure, path: Path) -> None:
    """PNG via a temporary sibling file and a rename (no partial file on failure)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        Path(tmp).write_bytes(png_bytes(fig))
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    log.debug("wrote %s", path)


def plot_trajectory_speed(traj: Trajectory, scenario: Scenario, path: str | Path,
                          rate_hz: float = 20.0) -> None:
    """``path_speed.png``: the timed track coloured by |v| (``mission.plots.figures``' style)."""
    t = np.arange(0.0, traj.duration_s, 1.0 / rate_hz)
    smp = traj.sample_many(t)
    plot_path_speed(scenario, smp.pos_enu_m, np.linalg.norm(smp.vel_enu_m_s, axis=1), path)
