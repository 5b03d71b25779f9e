"""The time law: fewer outputs of ``evaluate`` are the same numbers as the first of all four,
and the stop cells' node accelerations are the spline's derivative there."""

from __future__ import annotations

import numpy as np
import pytest

from mission.timing.timelaw import ChainProfile, SmoothedProfile, SplineProfile, time_law


def _profile(length_m: float = 12.0, ds: float = 0.05, stop_at_m: float | None = 5.0
             ) -> SplineProfile:
    """A rest-to-rest speed profile b(s) = v^2 on a uniform grid: a rise from each stop
    ~ d^(4/3) (the jerk-limited start) capped at 4 m/s, with a stop inside at ``stop_at_m``."""
    s = np.linspace(0.0, length_m, int(round(length_m / ds)) + 1)
    stops = [0, len(s) - 1]
    if stop_at_m is not None:
        stops.insert(1, int(np.argmin(np.abs(s - stop_at_m))))
    d = np.min(np.abs(s[:, None] - s[stops][None, :]), axis=1)
    b = np.minimum(16.0, 6.0 * d ** (4.0 / 3.0))
    b[stops] = 0.0
    return time_law(s, b, np.array(stops))


def _same(got: tuple[np.ndarray, ...], want: tuple[np.ndarray, ...]) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert g.tobytes() == w.tobytes()


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_fewer_outputs_are_the_first_of_all_four(n):
    part = _profile()
    kinds = [part, SmoothedProfile(part, 0.05, 31, 1.0), SmoothedProfile(part, 0.02, 13, 0.0)]
    kinds.append(ChainProfile((kinds[1], _profile(6.0, stop_at_m=None))))
    for prof in kinds:
        lattice = np.arange(0.0, prof.duration_s, 0.005)   # the lattice path of a smoothing
        scattered = np.sort(np.random.default_rng(3).uniform(0.0, prof.duration_s, 500))
        for t in (lattice, scattered, np.array([0.0, prof.duration_s])):
            _same(prof.evaluate(t, n), prof.evaluate(t)[:n])


def test_stop_cell_accelerations_are_the_spline_derivative():
    part = _profile()
    stop = np.flatnonzero(part.v <= 0.0)
    assert len(stop) == 3
    nodes = np.unique(np.concatenate([stop - 1, stop, stop + 1]).clip(0, len(part.s) - 1))
    want = 0.5 * np.array([part.spline(x, 1) for x in part.s[nodes]]).ravel()
    want[part.v[nodes] <= 0.0] = 0.0
    assert part._node_accel(nodes).tobytes() == want.tobytes()
    assert np.all(want[part.v[nodes] > 0.0] != 0.0)   # (moving nodes: a real acceleration)
