"""The states figure (paper Fig. 7 style) and the flatness-derived planned attitude."""

from __future__ import annotations

import math

import numpy as np

from simlink.plots.figures import planned_roll_pitch, plot_states, states_figure
from simlink.vehicle.flight import Planned, fly_trajectory
from simlink.vehicle.sim import Simulation
from simlink.vehicle.trajectories import hops


def test_planned_roll_pitch_from_acceleration():
    n = 3
    z = np.zeros((n, 3))
    acc = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 0]])  # ENU: east, north, none
    p = Planned(np.arange(n) * 0.1, z, z, acc, np.zeros(n), np.zeros(n))  # heading east
    rp = planned_roll_pitch(p)
    g = 9.81
    # heading east, accelerate east: nose down (pitch < 0); north = to the left: roll < 0
    assert rp[0, 1] == np.float64(rp[0, 1]) and rp[0, 1] < 0
    assert math.isclose(abs(rp[0, 1]), math.atan(1 / g), rel_tol=1e-6)
    assert rp[1, 0] < 0 and math.isclose(abs(rp[1, 0]), math.atan(1 / g), rel_tol=1e-6)
    assert np.allclose(rp[2], 0)


def test_plot_states_writes_a_png(tmp_path):
    tr = hops([(0, 0, 0), (0, 0, 3), (4, 2, 3), (4, 2, 0)], [2.5, 3.0, 3.0])
    r = fly_trajectory(Simulation(), tr)
    out = plot_states(r.log, r.planned, tmp_path / "states.png", title="test")
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
    plot_states(r.log, None, tmp_path / "flown_only.png")
    assert (tmp_path / "flown_only.png").exists()


def test_states_figure_is_a_figure_of_planned_and_flown():
    from matplotlib.figure import Figure

    tr = hops([(0, 0, 0), (0, 0, 3), (4, 2, 3), (4, 2, 0)], [2.5, 3.0, 3.0])
    r = fly_trajectory(Simulation(), tr)
    fig = states_figure(r.log, r.planned, title="hops")
    assert isinstance(fig, Figure) and len(fig.axes) == 9
    z_up = fig.axes[8]  # bottom right: z up against time, planned then flown
    planned, flown = z_up.get_lines()
    assert np.allclose(planned.get_ydata(), r.planned.pos_enu_m[:, 2])
    assert np.allclose(flown.get_ydata(), r.log.pos_enu_m[:, 2])
    assert len(states_figure(r.log, None).axes[0].get_lines()) == 1  # flown only
