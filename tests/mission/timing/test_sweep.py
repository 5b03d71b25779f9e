"""The capped sweep (``mission.timing.sweep``): the sequential recurrence's numbers, bit for bit."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from timing_cases import plain_sweep

from mission.timing.sweep import capped_sweep


@settings(max_examples=80, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 60), flat=st.floats(0.0, 1.0))
def test_sweep_is_the_sequential_recurrence(seed, n, flat):
    # caps with runs where the reach from the cap meets the next cap exactly, falls short, or
    # overshoots: every branch of the skip
    rng = np.random.default_rng(seed)
    cap2 = np.round(rng.random(n) * 4.0, 1)
    cap2[rng.random(n) < flat] = 2.0
    gain = np.round(rng.random(n - 1) * 1.5, 1)

    def reach(i, b):
        return b + gain[i]

    got = capped_sweep(cap2, reach, cap2[:-1] + gain)
    np.testing.assert_array_equal(got, plain_sweep(cap2, reach))
