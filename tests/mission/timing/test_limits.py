"""The lower bound's steps (``limits._Steps``): every step at once gives each step's own
numbers, and the forward-backward pass is the two sequential passes, bit for bit."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from timing_cases import plain_sweep

from mission.timing.limits import _forward_backward, _Steps, _TiltGeometry


def _random_steps(rng: np.random.Generator, n: int, climbs: bool) -> tuple[_Steps, np.ndarray]:
    d1 = rng.normal(size=(n, 3))
    if not climbs:
        d1[:, 2] = 0.0
    d1 /= np.linalg.norm(d1, axis=1)[:, None]
    d2 = rng.normal(scale=0.2, size=(n, 3))
    geo = _TiltGeometry.of(d1, d2, math.tan(math.radians(25.0)), 0.3, 0.2) if climbs else None
    ds = np.full(n - 1, 0.05)
    kappa = np.abs(rng.normal(scale=0.1, size=n - 1))
    steps = _Steps(ds, 3.0, kappa, (3.5, 0.2) if not climbs else (math.inf, 0.0), 5.0, geo)
    return steps, rng.random(n - 1) * 25.0


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), climbs=st.booleans())
def test_every_step_at_once_is_each_step_alone(seed, climbs):
    # the vectorised reach from the cap must be the scalar step's number exactly, or the skip
    # would change the bound
    rng = np.random.default_rng(seed)
    steps, b = _random_steps(rng, 40, climbs)
    up, down = steps.speeding_up_all(b), steps.braking_all(b)
    assert up.tolist() == [steps.speeding_up(i, x) for i, x in enumerate(b.tolist())]
    assert down.tolist() == [steps.braking(i, x) for i, x in enumerate(b.tolist())]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), climbs=st.booleans())
def test_forward_backward_is_the_two_sequential_passes(seed, climbs):
    rng = np.random.default_rng(seed)
    n = 80
    steps, _ = _random_steps(rng, n, climbs)
    cap2 = np.minimum(rng.random(n) * 40.0, 25.0)
    cap2[[0, -1]] = 0.0
    cap2[rng.random(n) < 0.4] = 25.0
    fwd = plain_sweep(cap2, steps.speeding_up)
    back = plain_sweep(fwd[::-1].copy(), steps.braking_reversed)[::-1]
    got = _forward_backward(cap2, steps.ds, steps.a, steps.kappa, steps.tilt, steps.v_max,
                            steps.geo)
    np.testing.assert_array_equal(got, back)
