"""Figures: every PNG renders, has the site's aspect, shows what it should, and matplotlib stays
out of planning (only the output stage imports it)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from matplotlib.image import imread

from mission.core.geometry import signed_distance
from mission.plots import figures
from mission.plots.figurejobs import SdfGrid
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site

ROOT = Path(__file__).resolve().parents[3]


def _grid(sc: Scenario, step_m: float = 0.5) -> SdfGrid:
    """The cost-map figure's view of a world map, computed exactly from the geometry."""
    b = sc.bounds
    xs = np.arange(b.x_min_m, b.x_max_m + 1e-9, step_m)
    ys = np.arange(b.y_min_m, b.y_max_m + 1e-9, step_m)
    gx, gy = np.meshgrid(xs, ys)
    sdf = signed_distance(sc.obstacles, np.c_[gx.ravel(), gy.ravel()]).reshape(gx.shape)
    return SdfGrid(step_m, float(xs[0]), float(ys[0]), sdf)


@pytest.fixture(scope="module")
def small() -> Scenario:
    return Scenario.from_file(ROOT / "missions" / "small.json")


def _red_fraction(img: np.ndarray) -> float:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return float(np.mean((r > 0.7) & (g < 0.35) & (b < 0.35)))


def _green_fraction(img: np.ndarray) -> float:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return float(np.mean((g > 0.5) & (r < 0.35) & (b < 0.35)))


def test_every_figure_renders(tmp_path: Path, small: Scenario) -> None:
    n = len(small.pois)
    route = np.vstack([small.start_m, small.poi_xy_m, small.end_m])
    figures.plot_map(small, tmp_path / "map.png")
    figures.plot_costmap(small, _grid(small), tmp_path / "costmap.png")
    figures.plot_order(small, np.arange(n)[::-1], tmp_path / "order.png", tour_length_m=80.0)
    figures.plot_path(small, route, tmp_path / "path.png", path_length_m=90.0,
                      min_clearance_at_m=(1.0, 2.0))
    figures.plot_path_speed(small, route, np.linspace(0.0, 4.0, len(route)),
                            tmp_path / "path_speed.png")
    for name in ("map", "costmap", "order", "path", "path_speed"):
        img = imread(tmp_path / f"{name}.png")
        h, w = img.shape[:2]
        assert 500 <= w <= 1400, (name, w)
        assert 250 <= h <= 1400, (name, h)
    # obstacles are drawn red on the maps; the smooth path is green
    assert _red_fraction(imread(tmp_path / "map.png")) > 0.002
    assert _green_fraction(imread(tmp_path / "path.png")) > 0.001
    assert _green_fraction(imread(tmp_path / "map.png")) < 1e-4


def test_path_figure_shows_the_path_where_it_is(tmp_path: Path, small: Scenario) -> None:
    """A path along the bottom edge makes green pixels low in the image, not high."""
    b = small.bounds
    y = b.y_min_m + 0.1 * b.height_m
    xy = np.c_[np.linspace(b.x_min_m + 2, b.x_max_m - 2, 50), np.full(50, y)]
    figures.plot_path(small, xy, tmp_path / "low.png")
    img = imread(tmp_path / "low.png")
    img = img[:, : int(0.7 * img.shape[1])]  # the axes, not the legend beside them
    rows = np.nonzero(np.any((img[..., 1] > 0.5) & (img[..., 0] < 0.35) & (img[..., 2] < 0.35),
                             axis=1))[0]
    assert rows.size > 0
    assert rows.mean() > 0.6 * img.shape[0]


def test_costmap_without_obstacles(tmp_path: Path) -> None:
    site = random_site(5, seed=3, n_obstacles=0)
    sc = Scenario.from_dict(site, "empty.json")
    grid = SdfGrid(1.0, 0.0, 0.0, np.full((10, 12), np.inf))
    figures.plot_costmap(sc, grid, tmp_path / "costmap.png")
    figures.plot_map(sc, tmp_path / "map.png")
    assert imread(tmp_path / "costmap.png").shape[0] > 100


def test_large_site_renders(tmp_path: Path) -> None:
    sc = Scenario.from_file(ROOT / "missions" / "large.json")
    figures.plot_map(sc, tmp_path / "map.png")
    figures.plot_order(sc, np.arange(len(sc.pois)), tmp_path / "order.png")
    assert _red_fraction(imread(tmp_path / "map.png")) > 0.01


@settings(max_examples=60, deadline=None)
@given(st.floats(-50.0, -0.01), st.floats(0.5, 500.0))
def test_colorbar_ticks_stay_inside_the_range(vmin: float, vmax: float) -> None:
    ticks = figures._colorbar_ticks(vmin, vmax)
    assert np.all(ticks >= vmin) and np.all(ticks <= vmax)
    assert 0.0 in ticks
    assert 2 <= len(ticks) <= 9


def test_planning_does_not_import_matplotlib() -> None:
    code = ("import sys, mission.pipeline.run, mission.pipeline.report, mission.cli.cmd_plan; "
            "print('matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "False"


def test_speed_track_lines_keep_every_segment_in_its_colour() -> None:
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    rng = np.random.default_rng(5)
    p = np.cumsum(rng.normal(size=(2001, 2)), axis=0)
    seg_v = np.clip(np.cumsum(rng.normal(0.0, 0.01, 2000)) + 2.0, 0.0, 5.0)
    scale = ScalarMappable(norm=Normalize(0.0, 5.0), cmap="viridis")
    lines, line_v = figures._colour_runs(p, seg_v, scale)
    assert len(lines) == len(line_v) <= 256
    colours = scale.to_rgba(line_v, bytes=True)
    assert len({tuple(c) for c in colours}) == len(lines)   # one line per colour
    # in the colours' order (the draw order: where two runs meet, the later one is on top)
    keys = np.ascontiguousarray(colours).view(np.uint32).ravel().astype(np.int64)
    assert np.all(np.diff(keys) > 0)
    # a colour's runs in track order, a NaN vertex between two of them and none at the ends
    for line in lines:
        gaps = np.flatnonzero(np.isnan(line[:, 0]))
        assert np.isfinite(line[[0, -1]]).all() and np.all(np.diff(gaps) > 1)
    # every segment of the track is a segment of the line of its colour, and nothing else is
    drawn = set()
    for line, c in zip(lines, colours, strict=True):
        for a, b in zip(line[:-1], line[1:], strict=True):
            if np.isfinite(a).all() and np.isfinite(b).all():
                drawn.add((tuple(a), tuple(b), tuple(c)))
    want = {(tuple(a), tuple(b), tuple(c)) for a, b, c
            in zip(p[:-1], p[1:], scale.to_rgba(seg_v, bytes=True), strict=True)}
    assert drawn == want


def _speed_pngs(sc: Scenario, p: np.ndarray, v: np.ndarray, *, extra=None):
    """``path_speed.png`` drawn whole and drawn into a skeleton made ahead (legend and colour
    bar made, the colour bar rendered ahead); ``extra(fig)`` adds to both."""
    whole = figures.path_speed_figure(sc, p, v)
    skeleton = figures.path_speed_skeleton(sc)
    filled = figures.path_speed_figure(sc, p, v, skeleton)
    for fig in (whole, filled):
        if extra is not None:
            extra(fig)
    return figures.png_bytes(whole), figures.png_bytes(filled), skeleton


def _track(sc: Scenario, top_m_s: float) -> tuple[np.ndarray, np.ndarray]:
    route = np.vstack([sc.start_m, sc.poi_xy_m, sc.end_m])
    s = np.linspace(0.0, 1.0, 400)
    knots = np.linspace(0.0, 1.0, len(route))
    p = np.column_stack([np.interp(s, knots, route[:, 0]), np.interp(s, knots, route[:, 1])])
    return p, top_m_s * np.sin(np.pi * s) ** 2


@pytest.mark.parametrize("seed", [None, 3, 11])
def test_a_speed_map_with_its_colour_bar_rendered_ahead_is_the_same_png(small, seed) -> None:
    """The worker's skeleton holds the legend and the colour bar of a scale up to the speed
    limit, the colour bar as pixels rendered ahead: filled with a track within the limit, the
    figure drawn at once, byte for byte (the bundled site and random ones)."""
    sc = small if seed is None else Scenario.from_dict(random_site(8, seed=seed), "r.json")
    p, v = _track(sc, 0.97 * sc.vehicle.max_speed_m_s)
    whole, filled, skeleton = _speed_pngs(sc, p, v)
    assert filled == whole
    assert skeleton.fig.frozen.pasted and skeleton.vmax_m_s == sc.vehicle.max_speed_m_s


def test_a_track_faster_than_the_limit_gets_its_own_colour_scale(small) -> None:
    """The colour bar made ahead (0 to the limit) would be wrong: the figure is drawn whole."""
    p, v = _track(small, 1.3 * small.vehicle.max_speed_m_s)
    whole, filled, skeleton = _speed_pngs(small, p, v)
    assert filled == whole and skeleton.used
    assert not skeleton.fig.frozen.pasted   # the skeleton's figure was never drawn


def test_an_artist_reaching_the_frozen_colour_bar_has_the_figure_drawn_whole(small) -> None:
    p, v = _track(small, 0.9 * small.vehicle.max_speed_m_s)

    def note(fig):   # over the colour bar's tick labels
        cax = fig.axes[1]
        fig.text(cax.get_position().x1, 0.5, "note", fontsize=9)

    whole, filled, skeleton = _speed_pngs(small, p, v, extra=note)
    assert filled == whole
    assert not skeleton.fig.frozen.pasted


def test_a_filled_speed_skeleton_saved_at_another_resolution_is_the_whole_figure(small) -> None:
    import io

    p, v = _track(small, 0.9 * small.vehicle.max_speed_m_s)
    skeleton = figures.path_speed_skeleton(small)
    figs = [figures.path_speed_figure(small, p, v),
            figures.path_speed_figure(small, p, v, skeleton)]
    out = []
    for fig in figs:
        figures.png_bytes(fig)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=55)
        out.append(buf.getvalue())
    assert skeleton.fig.frozen.pasted and out[0] == out[1]
