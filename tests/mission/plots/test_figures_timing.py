"""profile.png and the speed-coloured track are written (PNG, atomically)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from sites3d import low_box

from mission.pipeline.run import plan
from mission.plots.figures import png_bytes
from mission.plots.figures_timing import (
    plot_profile,
    plot_trajectory_speed,
    profile_data_figure,
    profile_skeleton,
)
from mission.plots.profiledata import ProfileData, profile_panels, profile_series
from mission.scenario.model import Scenario
from mission.timing.jerk_limited import time_flight


def test_profile_and_speed_figures(tmp_path):
    sc = Scenario.from_dict({
        "name": "f", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "bounds": {"x_min_m": -10, "x_max_m": 50, "y_min_m": -10, "y_max_m": 40},
        "altitude_m": 5.0, "start": {"x_m": 0, "y_m": 0},
        "pois": [{"id": "A", "x_m": 30, "y_m": 20}]}, "f.json")
    flight = time_flight(sc, np.array([[0.0, 0.0], [30.0, 0.0], [30.0, 20.0]]))
    plot_profile(flight.trajectory, sc, tmp_path / "profile.png")
    plot_trajectory_speed(flight.trajectory, sc, tmp_path / "path_speed.png")
    for name in ("profile.png", "path_speed.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["path_speed.png", "profile.png"]
    t, v, vz, a, j, yr = profile_series(flight.trajectory)
    assert t[-1] == flight.trajectory.duration_s
    assert v.max() <= 5.0 and a.max() <= 3.0 * 1.01 and j.max() <= 10.0 * 1.01
    # 2-D: v_z only on the takeoff and landing legs, within the climb and descent rates
    ends = flight.trajectory.phase_end_s
    on_path = (t > ends[0] + 0.05) & (t < ends[1] - 0.05)
    assert np.max(np.abs(vz[on_path])) < 1e-6
    assert 0 < vz.max() <= sc.vehicle.max_climb_rate_m_s * 1.01
    assert -sc.vehicle.max_descent_rate_m_s * 1.01 <= vz.min() < 0


def test_profile_panels_show_v_z_of_a_3d_path_between_its_limits():
    sc = low_box(4.0)  # the path climbs over the box and down to the POIs beyond it
    traj = plan(sc).trajectory
    d = ProfileData.of(traj)
    panels = {p.key: p for p in profile_panels(d, sc.vehicle)}
    assert list(panels) == ["speed", "vz", "accel", "jerk", "yaw_rate"]
    vz = panels["vz"]
    assert (vz.upper, vz.lower) == (sc.vehicle.max_climb_rate_m_s,
                                    -sc.vehicle.max_descent_rate_m_s)
    np.testing.assert_array_equal(vz.y, traj.sample_many(d.t_s).vel_enu_m_s[:, 2])
    on_path = (d.t_s > traj.phase_end_s[0]) & (d.t_s < traj.phase_end_s[1])
    assert vz.y[on_path].max() > 0.3 and vz.y[on_path].min() < -0.3  # over the box and down
    assert all(p.within() for p in panels.values())
    # a limit the data breaks is seen by the check the figure's reader relies on
    tight = replace(sc.vehicle, max_descent_rate_m_s=0.3)
    assert not {p.key: p for p in profile_panels(d, tight)}["vz"].within()
    fig = profile_data_figure(d, sc)
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert labels[1] == "v_z [m/s]"
    limit_lines = sorted(ln.get_ydata()[0] for ln in fig.axes[1].lines[1:3])
    assert limit_lines == [-sc.vehicle.max_descent_rate_m_s, sc.vehicle.max_climb_rate_m_s]
    # drawn into the twin's skeleton (limits and value axes made ahead): the same PNG
    skeleton = profile_skeleton(sc)
    assert png_bytes(profile_data_figure(d, sc, skeleton)) == png_bytes(fig)
    assert skeleton.fig.frozen.pasted



def _line_site(length_m: float) -> Scenario:
    return Scenario.from_dict({
        "name": "f", "origin": {"lat_deg": 47.0, "lon_deg": 8.0},
        "bounds": {"x_min_m": -10, "x_max_m": length_m + 10, "y_min_m": -10, "y_max_m": 40},
        "altitude_m": 5.0, "start": {"x_m": 0, "y_m": 0},
        "pois": [{"id": "A", "x_m": length_m, "y_m": 20}]}, "f.json")


@pytest.mark.parametrize("length_m", [12.0, 900.0])  # fewer and more tick marks than made ahead
def test_a_profile_drawn_into_a_skeleton_is_the_same_png(length_m):
    """The figure worker's twin builds the profile's panels before the timing ends; what it then
    draws is the figure drawn at once, byte for byte, on a flight of seconds and of minutes."""
    sc = _line_site(length_m)
    path = np.array([[0.0, 0.0], [length_m, 0.0], [length_m, 20.0]])
    d = ProfileData.of(time_flight(sc, path).trajectory)
    skeleton = profile_skeleton()
    assert png_bytes(profile_data_figure(d, sc, skeleton)) == png_bytes(profile_data_figure(d, sc))
    with pytest.raises(ValueError, match="already holds"):
        profile_data_figure(d, sc, skeleton)   # one figure per skeleton


def _profile_pngs(d: ProfileData, sc: Scenario, *, extra=None) -> tuple[bytes, bytes, object]:
    """``profile.png`` of ``d`` drawn whole and drawn into a skeleton built for ``sc`` (its
    vehicle's limit lines, legends and value axes rendered ahead); ``extra(fig)`` adds to both."""
    plain = profile_data_figure(d, sc)
    skeleton = profile_skeleton(sc)
    filled = profile_data_figure(d, sc, skeleton)
    for fig in (plain, filled):
        if extra is not None:
            extra(fig)
    return png_bytes(plain), png_bytes(filled), getattr(filled, "frozen", None)


@pytest.mark.parametrize("length_m", [12.0, 900.0])
def test_a_profile_with_its_value_axes_rendered_ahead_is_the_same_png(length_m):
    """The twin's skeleton holds the limit lines, legends and value axes a vehicle decides, the
    tick labels and labels as pixels rendered ahead: filled, the figure drawn at once."""
    sc = _line_site(length_m)
    path = np.array([[0.0, 0.0], [length_m, 0.0], [length_m, 20.0]])
    d = ProfileData.of(time_flight(sc, path).trajectory)
    plain, filled, frozen = _profile_pngs(d, sc)
    assert filled == plain
    assert frozen is not None and frozen.pasted and frozen.frozen() == [0, 1, 2, 3, 4]


def test_a_profile_beyond_a_limit_gets_that_panel_s_own_value_axis():
    """Data over a limit sets its panel's range: the range made ahead would be wrong there, so
    that panel's axis is drawn from its data; the others stay frozen; the same PNG."""
    sc = _line_site(60.0)
    d = ProfileData.of(time_flight(sc, np.array([[0.0, 0.0], [60.0, 0.0]])).trajectory)
    over = replace(d, jerk_m_s3=d.jerk_m_s3 * 3.0,
                   vz_m_s=d.vz_m_s - 2.0 * sc.vehicle.max_descent_rate_m_s)
    plain, filled, frozen = _profile_pngs(over, sc)
    assert filled == plain
    assert frozen.pasted and frozen.frozen() == [0, 2, 4]   # v_z and |j| drawn from the data


def test_an_artist_reaching_a_frozen_margin_has_the_figure_drawn_whole():
    sc = _line_site(60.0)
    d = ProfileData.of(time_flight(sc, np.array([[0.0, 0.0], [60.0, 0.0]])).trajectory)
    plain, filled, frozen = _profile_pngs(d, sc, extra=lambda fig: fig.text(0.01, 0.5, "note"))
    assert filled == plain
    assert not frozen.pasted


def test_a_skeleton_of_other_limits_is_not_filled_with_wrong_limits():
    sc = _line_site(60.0)
    d = ProfileData.of(time_flight(sc, np.array([[0.0, 0.0], [60.0, 0.0]])).trajectory)
    other = replace(sc, vehicle=replace(sc.vehicle, max_speed_m_s=3.0))
    skeleton = profile_skeleton(other)
    assert png_bytes(profile_data_figure(d, sc, skeleton)) == png_bytes(profile_data_figure(d, sc))
    assert skeleton.used


@pytest.mark.parametrize("ends", [(), (4.0,), (2.0, 5.0, 7.0, 9.0)])
def test_phase_lines_made_ahead_are_moved_added_or_dropped(ends):
    """The skeleton makes two phase boundaries' lines per panel ahead (takeoff | path |
    landing); a flight with fewer or more phases is drawn as at once all the same."""
    sc = _line_site(60.0)
    d = ProfileData.of(time_flight(sc, np.array([[0.0, 0.0], [60.0, 0.0]])).trajectory)
    names = tuple(f"p{k}" for k in range(len(ends)))
    d = replace(d, phase_end_s=(*ends, d.duration_s), phase_names=(*names, "last"))
    plain, filled, frozen = _profile_pngs(d, sc)
    assert filled == plain and frozen.pasted


@pytest.mark.parametrize("fmt", ["png", "svg"])
def test_a_filled_skeleton_saved_otherwise_is_the_whole_figure(fmt):
    """Drawn at another resolution or by another backend the frozen pixels do not apply: every
    artist is drawn, as in the figure made at once (after a first PNG of each)."""
    import io

    sc = _line_site(60.0)
    d = ProfileData.of(time_flight(sc, np.array([[0.0, 0.0], [60.0, 0.0]])).trajectory)
    figs = [profile_data_figure(d, sc), profile_data_figure(d, sc, profile_skeleton(sc))]
    out = []
    for fig in figs:
        png_bytes(fig)
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=50, metadata={"Date": None} if fmt == "svg" else None)
        out.append(buf.getvalue())
    if fmt == "svg":   # the same up to the ids SVG makes of Python object ids
        import re

        out = [re.sub(rb"\b[pm][0-9a-f]{10}\b", b"", x) for x in out]
    assert figs[1].frozen.pasted
    assert out[0] == out[1]
