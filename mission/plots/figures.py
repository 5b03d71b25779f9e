"""The plan's figures (PNG), drawn like the paper's (section IV, Figs. "Maps for operating" and
"Results of the simulations"): red obstacles, blue POIs inside dashed coverage circles, the
start and end marked, the GA order as red dashed straight legs, the smooth path as a green line.

- ``map.png``      obstacles, POIs with coverage circles, start, end
- ``costmap.png``  the world map's signed distance field (negative inside obstacles)
- ``order.png``    the visiting order as dashed straight legs
- ``path.png``     the optimised trajectory over the map
- ``path_speed.png`` the same path coloured by the timed speed (when timing exists)

Each ``*_figure`` function returns a matplotlib ``Figure`` (for a notebook, or to save yourself);
``plot_*`` saves it as a PNG. Matplotlib is used through its object API with the Agg canvas only:
nothing here touches pyplot's global state, so figures are safe to draw from tests, threads and
the figure worker process (``mission.plots.figurejobs``). Planning never imports this module.
All axes are local ENU metres with equal aspect.

What the site figures share (the frame: ticks, tick labels, axis labels, grid; the POI dots and
labels, start and end) is drawn from layers rendered once per site and process
(:mod:`mission.plots.sitelayers`): the same pixels, without laying out and rendering that text
again in every figure (:data:`LAYERS`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Protocol

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection, PatchCollection
from matplotlib.colors import Normalize, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Patch
from matplotlib.patches import Polygon as PolygonPatch

from mission.core.geometry import Circle
from mission.plots.frozenregions import FrozenFigure, FrozenRegions, Group
from mission.plots.png import encode_png
from mission.plots.sitelayers import Layer, LayeredFigure
from mission.scenario.model import Scenario

log = logging.getLogger(__name__)

_OBSTACLE_COLOR = "#d62728"
_POI_COLOR = "#1f5fbf"
_ORDER_COLOR = "#d62728"
_PATH_COLOR = "#2ca02c"
_LABEL_MAX_POIS = 40  # label POI ids only when they stay readable
_DPI = 110
_MAX_AXES_H_IN = 7.5
_MIN_AXES_H_IN = 2.5
_MARKS_ZORDER = 5.5  # the POI dots (5), their labels (6), start and end (7) as one layer

LAYERS = True
"""Draw the parts the site figures share (the frame: ticks, labels, grid; the POI and start / end
marks) from :mod:`mission.plots.sitelayers`' cached layers; False draws every artist in every
figure (the reference the tests compare the layered figures with)."""


class GridMap(Protocol):
    """What the cost-map figure needs from ``mission.world.worldmap.WorldMap``."""

    step_m: float
    x0_m: float
    y0_m: float
    sdf_m: np.ndarray


def _new_axes(scenario: Scenario, title: str, *, layered: bool = False
              ) -> tuple[Figure, object]:
    """A figure sized to the site's aspect, with axes in metres and equal aspect.

    The layout is fixed in inches (no ``tight_layout`` / ``bbox_inches="tight"``, which cost a
    second full draw): the plot area keeps the site's aspect, with room on the right for a
    legend or a colour bar. ``layered``: a :class:`~mission.plots.sitelayers.LayeredFigure`
    whose cached frame layer (background, ticks, tick labels, axis labels, grid) stands in for
    the axes' own when it is drawn to a PNG.
    """
    b = scenario.bounds
    aspect = b.height_m / b.width_m
    ax_w = 6.6
    ax_h = ax_w * aspect
    if ax_h > _MAX_AXES_H_IN:
        ax_h, ax_w = _MAX_AXES_H_IN, _MAX_AXES_H_IN / aspect
    elif ax_h < _MIN_AXES_H_IN:
        ax_h, ax_w = _MIN_AXES_H_IN, min(_MIN_AXES_H_IN / aspect, 10.0)
    left, right, bottom, top = 0.75, 1.95, 0.55, 0.4
    fig_w, fig_h = left + ax_w + right, bottom + ax_h + top
    fig = (LayeredFigure if layered else Figure)(figsize=(fig_w, fig_h), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((left / fig_w, bottom / fig_h, ax_w / fig_w, ax_h / fig_h))
    ax.set_xlim(b.x_min_m, b.x_max_m)
    ax.set_ylim(b.y_min_m, b.y_max_m)
    ax.set_aspect("equal")
    ax.set_title(f"{scenario.name}: {title}")
    _draw_frame(ax)
    if layered:
        fig.add_layer(Layer(("frame",), _frame_layer, opaque=True, zorder=-1.0), ax,
                      [ax.patch, ax.xaxis, ax.yaxis], under_axes=True)
    return fig, ax


def _draw_frame(ax) -> None:
    """Axis labels, and the grid under the data."""
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.grid(True, color="0.85", linewidth=0.5)
    ax.set_axisbelow(True)


def _frame_layer(ax) -> None:
    """The frame's layer: without the spines, which the figure's own axes draw over the data
    (the cost map's image covers the inner half of their width)."""
    _draw_frame(ax)
    for spine in ax.spines.values():
        spine.set_visible(False)


def _colorbar_axes(fig: Figure, ax) -> object:
    """A slim colour-bar axes right of ``ax``, as tall as it."""
    pos = ax.get_position()
    return fig.add_axes((pos.x1 + 0.02, pos.y0, 0.025, pos.height))


def _draw_obstacles(ax, scenario: Scenario, *, alpha: float = 0.85) -> None:
    patches = []
    for obs in scenario.obstacles:
        if isinstance(obs, Circle):
            patches.append(CirclePatch(obs.center_m, obs.radius_m))
        else:
            patches.append(PolygonPatch(np.asarray(obs.vertices_m), closed=True))
    if patches:
        ax.add_collection(PatchCollection(patches, facecolor=_OBSTACLE_COLOR, edgecolor="#7f0000",
                                          linewidth=0.5, alpha=alpha, zorder=2),
                          autolim=False)  # the limits are the site's


def _draw_rings(ax, scenario: Scenario) -> None:
    """The POIs' coverage circles, dashed."""
    rings = [CirclePatch(tuple(p), r)
             for p, r in zip(scenario.poi_xy_m, scenario.poi_radii_m, strict=True)]
    ax.add_collection(PatchCollection(rings, facecolor="none", edgecolor=_POI_COLOR,
                                      linestyle="--", linewidth=0.7, alpha=0.8, zorder=3),
                      autolim=False)


def _draw_pois(ax, scenario: Scenario, *, circles: bool = True) -> None:
    if circles:
        _draw_rings(ax, scenario)
    _draw_poi_marks(ax, scenario)


def _draw_poi_marks(ax, scenario: Scenario) -> list[object]:
    """The POI dots and (on a site of at most :data:`_LABEL_MAX_POIS`) their id labels; returns
    the artists."""
    xy = scenario.poi_xy_m
    size = 18 if len(xy) <= 100 else 8
    out = [ax.scatter(xy[:, 0], xy[:, 1], s=size, color=_POI_COLOR, zorder=5)]
    if len(xy) <= _LABEL_MAX_POIS:
        out += [ax.annotate(pid, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7,
                            color="#0b2f66", zorder=6)
                for pid, (x, y) in zip(scenario.poi_ids, xy, strict=True)]
    return out


def _draw_start_end(ax, scenario: Scenario) -> list[object]:
    """Start (and end, when the tour is open) with their labels; returns the artists."""
    out: list[object] = []
    points = [("start = end" if scenario.closed else "start", scenario.start_m, "^", 110)]
    if not scenario.closed:
        points.append(("end", scenario.end_m, "s", 90))
    b = scenario.bounds
    for label, (x, y), marker, size in points:
        out.append(ax.scatter([x], [y], marker=marker, s=size, color="black", edgecolor="white",
                              zorder=7))
        # keep the label inside the axes: put it on the side facing the site's centre
        right = x > b.x_min_m + 0.85 * b.width_m
        low = y < b.y_min_m + 0.08 * b.height_m
        out.append(ax.annotate(label, (x, y), textcoords="offset points",
                               xytext=(-7 if right else 7, 5 if low else -12),
                               ha="right" if right else "left", fontsize=8, fontweight="bold",
                               zorder=7))
    return out


def _legend_handles(scenario: Scenario, extra: Sequence[object] = (), *, circles: bool = True
                    ) -> list[object]:
    h: list[object] = []
    if scenario.obstacles:
        h.append(Patch(facecolor=_OBSTACLE_COLOR, edgecolor="#7f0000", alpha=0.85,
                       label="obstacle"))
    h.append(Line2D([], [], marker="o", color=_POI_COLOR, linestyle="none", label="POI"))
    if circles:
        h.append(Line2D([], [], color=_POI_COLOR, linestyle="--", linewidth=0.9,
                        label="coverage radius"))
    h.append(Line2D([], [], marker="^", color="black", linestyle="none", markersize=9,
                    label="start" if not scenario.closed else "start = end"))
    if not scenario.closed:
        h.append(Line2D([], [], marker="s", color="black", linestyle="none", markersize=8,
                        label="end"))
    h.extend(extra)
    return h


def _finish(fig: Figure, ax, handles: list[object]) -> Figure:
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              framealpha=0.9, borderaxespad=0.0)
    return fig


def png_bytes(fig: Figure) -> bytes:
    """``fig`` as PNG file contents at its own resolution (what ``savefig(format="png")`` draws,
    encoded by :func:`mission.plots.png.encode_png`: unfiltered rows, fast zlib level)."""
    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return encode_png(np.asarray(canvas.buffer_rgba()), fig.get_dpi())


def save_png(fig: Figure, path: str | Path) -> None:
    """Write ``fig`` to ``path`` as PNG."""
    Path(path).write_bytes(png_bytes(fig))
    log.debug("wrote %s", path)


def _marks_key(scenario: Scenario, *, pois: bool) -> tuple:
    """Everything :func:`_draw_poi_marks` (``pois``) and :func:`_draw_start_end` read from
    ``scenario``: the content key of their layer."""
    b = scenario.bounds
    key: tuple = ("start_end", tuple(map(float, scenario.start_m)),
                  tuple(map(float, scenario.end_m)), bool(scenario.closed),
                  (b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m))
    if pois:
        key += ("pois", tuple(scenario.poi_ids), scenario.poi_xy_m.astype(float).tobytes())
    return key


def _draw_marks(ax, scenario: Scenario, *, layered: bool) -> None:
    """POI dots and labels, start and end; ``layered``: with one cached layer standing in for
    them (``ax`` is in a LayeredFigure)."""
    artists = _draw_poi_marks(ax, scenario) + _draw_start_end(ax, scenario)
    if layered:
        ax.figure.add_layer(Layer(_marks_key(scenario, pois=True), partial(_marks_layer, scenario),
                                  opaque=False, zorder=_MARKS_ZORDER), ax, artists)


def _marks_layer(scenario: Scenario, ax) -> None:
    _draw_poi_marks(ax, scenario)
    _draw_start_end(ax, scenario)


def _start_end_layer(scenario: Scenario, ax) -> None:
    _draw_start_end(ax, scenario)


def _draw_start_end_marks(ax, scenario: Scenario, *, layered: bool) -> None:
    """Start and end; ``layered``: with a cached layer standing in for them."""
    artists = _draw_start_end(ax, scenario)
    if layered:
        ax.figure.add_layer(Layer(_marks_key(scenario, pois=False),
                                  partial(_start_end_layer, scenario), opaque=False, zorder=7),
                            ax, artists)


def _base(scenario: Scenario, title: str, *, circles: bool = True):
    """The site map's figure and axes: obstacles, POIs (with their coverage ``circles``), start
    and end; the shared parts from cached layers when :data:`LAYERS` is set."""
    layered = LAYERS
    fig, ax = _new_axes(scenario, title, layered=layered)
    _draw_obstacles(ax, scenario)
    if circles:
        _draw_rings(ax, scenario)
    _draw_marks(ax, scenario, layered=layered)
    return fig, ax


def map_figure(scenario: Scenario) -> Figure:
    """``map.png``: obstacles, POIs with their coverage circles, start and end."""
    fig, ax = _base(scenario, "site map")
    return _finish(fig, ax, _legend_handles(scenario))


def plot_map(scenario: Scenario, path: str | Path) -> None:
    save_png(map_figure(scenario), path)


def costmap_figure(scenario: Scenario, world: GridMap) -> Figure:
    """``costmap.png``: the world map's signed distance ``sdf_m (ny, nx)`` [m], negative inside.

    The colour scale is clipped to [-5 m, 20 m] so that the band near obstacles, where the
    optimiser works, stays readable; the zero level and the safety distance are contoured.
    """
    layered = LAYERS
    fig, ax = _new_axes(scenario, "cost map (signed distance to obstacles)", layered=layered)
    sdf = np.asarray(world.sdf_m, dtype=float)
    ny, nx = sdf.shape
    step = float(world.step_m)
    extent = (world.x0_m - step / 2, world.x0_m + (nx - 0.5) * step,
              world.y0_m - step / 2, world.y0_m + (ny - 0.5) * step)
    finite = sdf[np.isfinite(sdf)]
    vmax = float(np.clip(finite.max() if finite.size else 20.0, 1.0, 20.0))
    vmin = float(np.clip(finite.min() if finite.size else -1.0, -5.0, -0.5))
    shown = np.clip(np.where(np.isfinite(sdf), sdf, vmax), vmin, vmax)
    # coloured here, at the grid's resolution, and drawn as RGBA bytes: nearest-neighbour
    # resampling of bytes shows the same pixels as resampling the floats and colouring the
    # result (what imshow does with a norm), without that float work on every output pixel
    scale = ScalarMappable(norm=TwoSlopeNorm(vmin=vmin, vcenter=0.0, vmax=vmax), cmap="RdYlBu")
    ax.imshow(scale.to_rgba(shown, bytes=True), origin="lower", extent=extent,
              interpolation="nearest", zorder=1)
    cbar = fig.colorbar(scale, cax=_colorbar_axes(fig, ax))
    cbar.set_ticks(_colorbar_ticks(vmin, vmax))
    cbar.ax.yaxis.set_major_formatter("{x:g}")
    cbar.set_label("signed distance [m] (clipped, < 0 inside)")
    xs = world.x0_m + step * np.arange(nx)
    ys = world.y0_m + step * np.arange(ny)
    safety = scenario.vehicle.safety_distance_m
    handles: list[object] = [Line2D([], [], color="black", linewidth=1.0, label="obstacle edge")]
    levels = [0.0]
    if safety > 0:
        levels.append(safety)
        handles.append(Line2D([], [], color="black", linewidth=0.8, linestyle=":",
                              label=f"safety distance {safety:g} m"))
    if finite.size and finite.min() < max(levels) < finite.max():
        ax.contour(xs, ys, sdf, levels=levels, colors="black",
                   linewidths=[1.0, 0.8][:len(levels)], linestyles=["-", ":"][:len(levels)],
                   zorder=3)
    xy = scenario.poi_xy_m
    ax.scatter(xy[:, 0], xy[:, 1], s=10, color="black", marker="x", linewidths=0.8, zorder=5)
    _draw_start_end_marks(ax, scenario, layered=layered)
    handles.append(Line2D([], [], marker="x", color="black", linestyle="none", label="POI"))
    ax.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.9)
    return fig


def plot_costmap(scenario: Scenario, world: GridMap, path: str | Path) -> None:
    save_png(costmap_figure(scenario, world), path)


def _colorbar_ticks(vmin: float, vmax: float) -> np.ndarray:
    """Round ticks strictly inside [vmin, vmax] on both sides of zero (a tick outside the
    range of a two-slope norm breaks matplotlib's colorbar scale)."""
    neg = np.trunc(np.linspace(vmin, 0.0, 3) * 10.0) / 10.0
    decade = 10.0 ** np.floor(np.log10(vmax / 5.0))
    step = decade * next(m for m in (1.0, 2.0, 2.5, 5.0, 10.0) if vmax / (decade * m) <= 5.0)
    pos = np.arange(0.0, vmax + 1e-9, step)
    ticks = np.unique(np.r_[neg, pos])
    return ticks[(ticks >= vmin) & (ticks <= vmax)]


def order_figure(scenario: Scenario, poi_index_order: Sequence[int] | np.ndarray, *,
                 tour_length_m: float | None = None) -> Figure:
    """``order.png``: start -> POIs in ``poi_index_order`` (indices into ``scenario.pois``) -> end,
    as dashed straight legs (the front end's order, before obstacles are considered)."""
    title = "visiting order"
    if tour_length_m is not None and np.isfinite(tour_length_m):
        title += f" (tour {tour_length_m:.1f} m)"
    fig, ax = _base(scenario, title, circles=False)
    idx = np.asarray(poi_index_order, dtype=int)
    pts = np.vstack([scenario.start_m, scenario.poi_xy_m[idx], scenario.end_m])
    ax.plot(pts[:, 0], pts[:, 1], linestyle="--", color=_ORDER_COLOR, linewidth=1.1, zorder=4)
    if len(idx) <= _LABEL_MAX_POIS:
        for k, (x, y) in enumerate(scenario.poi_xy_m[idx], start=1):
            ax.annotate(str(k), (x, y), textcoords="offset points", xytext=(-4, -11), fontsize=7,
                        color=_ORDER_COLOR, zorder=6)
    leg = Line2D([], [], color=_ORDER_COLOR, linestyle="--", label="order (straight legs)")
    return _finish(fig, ax, _legend_handles(scenario, [leg], circles=False))


def plot_order(scenario: Scenario, poi_index_order: Sequence[int] | np.ndarray, path: str | Path,
               *, tour_length_m: float | None = None) -> None:
    save_png(order_figure(scenario, poi_index_order, tour_length_m=tour_length_m), path)


def path_figure(scenario: Scenario, xy_m: np.ndarray, *, path_length_m: float | None = None,
                min_clearance_at_m: Sequence[float] | None = None) -> Figure:
    """``path.png``: the optimised path ``xy_m (N, 2)`` [m, ENU] over the site map."""
    title = "smooth coverage path"
    if path_length_m is not None:
        title += f" ({path_length_m:.1f} m)"
    fig, ax = _base(scenario, title)
    xy = np.asarray(xy_m, dtype=float)
    ax.plot(xy[:, 0], xy[:, 1], color=_PATH_COLOR, linewidth=1.6, zorder=4)
    extra: list[object] = [Line2D([], [], color=_PATH_COLOR, linewidth=1.6,
                                  label="optimised path")]
    if min_clearance_at_m is not None:
        ax.scatter([min_clearance_at_m[0]], [min_clearance_at_m[1]], marker="o", s=70,
                   facecolor="none", edgecolor="black", linewidths=1.3, zorder=8)
        extra.append(Line2D([], [], marker="o", markerfacecolor="none", color="black",
                            linestyle="none", label="least clearance"))
    return _finish(fig, ax, _legend_handles(scenario, extra))


def plot_path(scenario: Scenario, xy_m: np.ndarray, path: str | Path, *,
              path_length_m: float | None = None, min_clearance_at_m: Sequence[float] | None = None
              ) -> None:
    save_png(path_figure(scenario, xy_m, path_length_m=path_length_m,
                         min_clearance_at_m=min_clearance_at_m), path)


MAX_SPEED_SEGMENTS = 20_000
"""Most segments ``path_speed.png`` draws (the timed track thinned evenly)."""


def _colour_runs(p: np.ndarray, seg_v: np.ndarray, scale: ScalarMappable
                 ) -> tuple[list[np.ndarray], np.ndarray]:
    """The track ``p (N, 2)`` with one value per segment ``seg_v (N-1,)`` as one polyline per
    colour that ``scale`` gives the segments: each run of consecutive segments of that colour
    is a piece of it, the pieces separated by a NaN vertex (a break in the line); and each
    polyline's value. The same colours on at most 256 paths instead of one per segment
    (matplotlib builds and draws every path on its own: 5046 on the substation)."""
    if len(seg_v) == 0:
        return [], np.zeros(0)
    rgba = scale.to_rgba(seg_v, bytes=True)
    starts = np.flatnonzero(np.r_[True, np.any(rgba[1:] != rgba[:-1], axis=1)])
    ends = np.r_[starts[1:], len(seg_v)]
    colour = rgba[starts].view(np.uint32).ravel()
    # the runs grouped by colour (in the colours' order, each colour's runs in track order),
    # laid out one after another, each run's points then a NaN vertex: a colour's line is its
    # runs' slice without the last NaN (one gather for every line, not a stack per colour)
    order = np.argsort(colour, kind="stable")
    first, count = starts[order], ends[order] + 1 - starts[order]   # a run's points
    slot0 = np.r_[0, np.cumsum(count + 1)[:-1]]
    src = np.arange(int(slot0[-1] + count[-1] + 1)) - np.repeat(slot0 - first, count + 1)
    pts = p[np.minimum(src, len(p) - 1)]
    pts[slot0 + count] = np.nan
    c = colour[order]
    head = np.flatnonzero(np.r_[True, c[1:] != c[:-1]])   # each colour's first run
    last = np.r_[head[1:], len(order)] - 1
    lines = [pts[slot0[a]:slot0[b] + count[b]] for a, b in zip(head, last, strict=True)]
    return lines, seg_v[first[head]]


@dataclass
class SpeedSkeleton:
    """The part of ``path_speed.png`` that the timed track does not decide: the site map (its
    cached layers) and the colour bar's axes, built while the timing stage runs
    (:func:`path_speed_skeleton`) and filled once by :func:`path_speed_figure` (the PNG is the
    same byte for byte).

    Made ahead (``vmax_m_s`` set), it also holds the legend and the colour bar of a scale from 0
    to the speed limit (the scale of a track within it), the colour bar rendered ahead
    (``fig.frozen``: :class:`~mission.plots.frozenregions.FrozenRegions`)."""

    fig: Figure
    ax: Axes
    cax: Axes
    used: bool = False
    vmax_m_s: float | None = None


def path_speed_skeleton(scenario: Scenario, *, ahead: bool = True) -> SpeedSkeleton:
    """An empty ``path_speed.png`` of ``scenario``: the site map and the colour bar's axes;
    ``ahead``: also the legend and the colour bar for a track within the speed limit."""
    fig, ax = _base(scenario, "path coloured by speed")
    skeleton = SpeedSkeleton(fig, ax, _colorbar_axes(fig, ax))
    if ahead:
        vmax = _speed_scale_top(scenario, np.zeros(0))
        _speed_colorbar(fig, skeleton.cax, ScalarMappable(norm=Normalize(0.0, vmax),
                                                          cmap="viridis"))
        _speed_legend(ax, scenario)
        skeleton.vmax_m_s = vmax
        if isinstance(fig, FrozenFigure):
            cax = skeleton.cax
            frozen = FrozenRegions(fig, [Group(lambda: (cax,), cax.get_tightbbox, cax.draw,
                                               own_axes=(cax,))])
            if frozen.freeze():
                fig.frozen = frozen
                # the legend's text measured on the canvas's renderer (cached per renderer)
                renderer = fig.canvas.get_renderer()
                ax.get_legend().draw(renderer)
                renderer.clear()
    return skeleton


def _speed_scale_top(scenario: Scenario, v: np.ndarray) -> float:
    """The colour scale's top: the speed limit, or the track's top speed beyond it."""
    return max(float(scenario.vehicle.max_speed_m_s), float(np.max(v)) if v.size else 0.0)


def _speed_colorbar(fig: Figure, cax: Axes, scale: ScalarMappable) -> None:
    cbar = fig.colorbar(scale, cax=cax)
    cbar.set_label("speed [m/s]")


def _speed_legend(ax: Axes, scenario: Scenario) -> None:
    ax.legend(handles=_legend_handles(scenario), loc="upper left", fontsize=8, framealpha=0.9)


def path_speed_figure(scenario: Scenario, pos_enu_m: np.ndarray, speed_m_s: np.ndarray,
                      skeleton: SpeedSkeleton | None = None) -> Figure:
    """``path_speed.png``: the timed horizontal track ``pos_enu_m (N, >=2)`` [m] coloured by
    ``speed_m_s (N,)`` (the norm of the timed velocity); drawn into ``skeleton`` if one was
    built ahead (:func:`path_speed_skeleton` of the same scenario; once)."""
    if skeleton is None:
        skeleton = path_speed_skeleton(scenario, ahead=False)
    if skeleton.used:
        raise ValueError("this path_speed skeleton already holds a figure")
    skeleton.used = True
    fig, ax = skeleton.fig, skeleton.ax
    p = np.asarray(pos_enu_m, dtype=float)[:, :2]
    v = np.asarray(speed_m_s, dtype=float)
    # at most MAX_SPEED_SEGMENTS segments (evenly thinned): matplotlib builds a Path object per
    # segment (3.6 s for the 190 000 of 1000 POIs)
    keep = np.unique(np.linspace(0, len(p) - 1, min(len(p), MAX_SPEED_SEGMENTS + 1)).astype(int))
    p, v = p[keep], v[keep]
    vmax = _speed_scale_top(scenario, v)
    if skeleton.vmax_m_s is not None and vmax != skeleton.vmax_m_s:
        # faster than the limit the colour bar was made for: drawn whole, on its own scale
        return path_speed_figure(scenario, pos_enu_m, speed_m_s)
    lines, line_v = _colour_runs(p, 0.5 * (v[:-1] + v[1:]),
                                 ScalarMappable(norm=Normalize(0.0, vmax), cmap="viridis"))
    lc = LineCollection(lines, cmap="viridis", linewidths=2.0, zorder=4)
    lc.set_array(line_v)
    lc.set_clim(0.0, vmax)
    ax.add_collection(lc, autolim=False)  # the limits are the site's
    if skeleton.vmax_m_s is None:
        _speed_colorbar(fig, skeleton.cax, lc)
        _speed_legend(ax, scenario)
    return fig


def plot_path_speed(scenario: Scenario, pos_enu_m: np.ndarray, speed_m_s: np.ndarray,
                    path: str | Path) -> None:
    save_png(path_speed_figure(scenario, pos_enu_m, speed_m_s), path)
