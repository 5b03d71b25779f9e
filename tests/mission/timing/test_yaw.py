"""Yaw: travel heading and POI facing within the yaw-rate limit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mission.timing.yaw import _rate_limit, poi_yaw, travel_yaw


def test_travel_yaw_on_a_circle():
    th = np.linspace(0, 4 * np.pi, 801)
    r, v = 5.0, 2.0
    tan = np.column_stack([-np.sin(th), np.cos(th), np.zeros_like(th)])
    dtan = -np.column_stack([np.cos(th), np.sin(th), np.zeros_like(th)]) / r
    yaw, rate = travel_yaw(tan, dtan, np.full(len(th), v))
    np.testing.assert_allclose(yaw - yaw[0], th, atol=1e-9)  # unwrapped, continuous
    np.testing.assert_allclose(rate, v / r)


def test_travel_yaw_holds_heading_on_vertical_legs():
    up = np.tile([0.0, 0.0, 1.0], (5, 1))
    east = np.tile([0.0, 1.0, 0.0], (5, 1))
    tan = np.vstack([up, east, -up])
    yaw, rate = travel_yaw(tan, np.zeros_like(tan), np.ones(len(tan)))
    np.testing.assert_allclose(yaw, np.pi / 2)
    np.testing.assert_allclose(rate, 0.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.2, 3.0))
def test_poi_yaw_rate_never_exceeds_the_limit(seed, limit):
    rng = np.random.default_rng(seed)
    t = np.arange(0, 30, 0.01)
    pos = np.column_stack([np.cumsum(rng.normal(size=len(t))) * 0.05,
                           np.cumsum(rng.normal(size=len(t))) * 0.05, np.full(len(t), 5.0)])
    base = np.unwrap(rng.uniform(-np.pi, np.pi) + np.cumsum(rng.normal(size=len(t))) * 0.3)
    pois = rng.uniform(-3, 3, size=(4, 2))
    yaw, rate = poi_yaw(t, pos, base, pois, np.full(4, 2.0), limit)
    assert np.max(np.abs(np.diff(yaw) / np.diff(t))) <= limit * (1 + 1e-9)
    assert np.max(np.abs(rate)) <= limit * (1 + 1e-9)


def test_poi_yaw_faces_the_poi_inside_its_radius_and_travels_outside():
    t = np.arange(0, 40, 0.01)
    x = -20 + t  # fly east along y = 3 at 1 m/s, past a POI at the origin
    pos = np.column_stack([x, np.full(len(t), 3.0), np.full(len(t), 5.0)])
    base = np.zeros(len(t))  # travel heading: east
    yaw, rate = poi_yaw(t, pos, base, np.array([[0.0, 0.0]]), np.array([6.0]), np.radians(90))
    bearing = np.arctan2(-3.0, -x)
    inside = np.hypot(x, 3.0) < 5.5  # settled after entering the radius
    np.testing.assert_allclose(np.angle(np.exp(1j * (yaw[inside] - bearing[inside]))), 0.0,
                               atol=0.05)
    far = np.abs(x) > 12
    np.testing.assert_allclose(np.angle(np.exp(1j * yaw[far])), 0.0, atol=1e-6)
    assert np.max(np.abs(rate)) <= np.radians(90) * (1 + 1e-9)


def test_poi_yaw_without_pois_smooths_the_base_heading():
    t = np.arange(0, 10, 0.01)
    base = np.where(t < 5, 0.0, np.pi / 2)  # a corner: heading steps by 90 degrees
    yaw, rate = poi_yaw(t, np.zeros((len(t), 3)), base, np.zeros((0, 2)), np.zeros(0), 1.0)
    assert yaw[0] == pytest.approx(0.0) and yaw[-1] == pytest.approx(np.pi / 2)
    assert np.max(np.abs(rate)) <= 1.0 + 1e-9
    assert np.all(np.diff(yaw) >= -1e-12)  # monotone turn, no overshoot


def _rate_limit_loop(x: np.ndarray, step: float) -> np.ndarray:
    """The rate limiter as the plain recurrence, one sample at a time."""
    out = [float(x[0])]
    for xi in x[1:].tolist():
        out.append(out[-1] + min(max(xi - out[-1], -step), step))
    return np.array(out)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 100_000), st.floats(1e-3, 0.5), st.sampled_from([1, 2, 7, 500, 3000]))
def test_rate_limit_is_the_recurrence_bit_for_bit(seed, step, n):
    # smooth stretches it follows exactly, jumps it lags behind, sign changes and zeros
    rng = np.random.default_rng(seed)
    x = np.cumsum(rng.normal(size=n) * step * rng.choice([0.3, 3.0], size=n, p=[0.9, 0.1]))
    x[rng.random(n) < 0.05] = 0.0
    x[rng.random(n) < 0.05] *= -1.0   # (zeros of both signs)
    got, want = _rate_limit(x, step), _rate_limit_loop(x, step)
    assert got.tobytes() == want.tobytes()
    back = x[::-1]   # poi_yaw also runs it backwards, on the reversed view
    assert _rate_limit(back, step).tobytes() == _rate_limit_loop(back, step).tobytes()


def test_rate_limit_keeps_the_sign_of_a_zero_it_reaches():
    # 0.0 + (-0.0 - 0.0) is +0.0: equal to the target -0.0, but not it
    x = np.array([0.0, -0.0, -0.0, 0.25, -0.0, 0.0])
    assert _rate_limit(x, 0.1).tobytes() == _rate_limit_loop(x, 0.1).tobytes()
