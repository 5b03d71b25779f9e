"""The elevation profile: heights along the path, the obstacle tops under it, POI heights."""

from __future__ import annotations

import numpy as np
from sites3d import low_box

from mission.plots.elevation import ElevationData, elevation_figure
from mission.plots.figurejobs import ELEVATION_FILE, FIGURE_FILES, figure_files
from mission.plots.figures import png_bytes


def _straight(z_over: float) -> np.ndarray:
    x = np.linspace(5.0, 55.0, 1001)
    z = np.where((x > 24) & (x < 36), z_over, 3.0)
    return np.column_stack([x, np.full_like(x, 20.0), z])


def test_profile_series_follow_the_path_and_the_box_under_it():
    sc = low_box(4.0)
    data = ElevationData.of(sc, _straight(6.0))
    assert data.s_m[-1] > 50.0  # 3-D arc length: the 50 m run plus the climbs
    under = np.isfinite(data.top_m)
    assert np.all(data.top_m[under] == 4.0)
    assert abs(int(under.sum()) - 201) <= 2  # the samples with 25 <= x <= 35 (of 1001)
    np.testing.assert_array_equal(data.poi_z_m, [3.0, 3.0])
    assert data.poi_s_m[0] < data.poi_s_m[1]
    assert data.band_m == (1.0, 20.0)


def test_unbounded_obstacles_are_never_drawn_under_the_path():
    data = ElevationData.of(low_box(None), _straight(6.0))
    assert not np.isfinite(data.top_m).any()


def test_the_figure_draws_and_only_3d_plans_have_it():
    sc = low_box(4.0)
    png = png_bytes(elevation_figure(ElevationData.of(sc, _straight(6.0)), sc))
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert figure_files(sc) == (*FIGURE_FILES, ELEVATION_FILE)


def test_the_obstacle_steps_keep_their_shape_on_the_corner_samples():
    """A step="mid" plot shows each sample's value up to half way to its neighbours: on the
    corner samples alone every point of the path shows the value it shows on all of them."""
    from mission.plots.elevation import _step_corners

    rng = np.random.default_rng(7)
    s = np.cumsum(rng.uniform(0.01, 0.2, 3000))
    y = np.repeat(rng.choice([0.0, 4.0, 6.5], 40), rng.integers(1, 150, 40))[:3000]
    s = s[:len(y)]
    k = _step_corners(y)
    assert len(k) < len(y) / 5
    q = np.linspace(s[0], s[-1], 20_001)

    def mid_step(xs, ys):   # the value at the nearest sample
        i = np.clip(np.searchsorted(xs, q), 1, len(xs) - 1)
        return np.where(q - xs[i - 1] <= xs[i] - q, ys[i - 1], ys[i])

    np.testing.assert_array_equal(mid_step(s[k], y[k]), mid_step(s, y))
