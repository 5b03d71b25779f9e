"""The touchdown the land-detector row is timed from (conformance_session.touchdown_s)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from conformance_session import touchdown_s  # noqa: E402

DT_S = 0.033   # PX4's LOCAL_POSITION_NED interval at speed factor 5


def _landing(noise_m: float, drift_mps: float, seed: int = 3):
    """A 0.7 m/s descent (NED z growing) that stops at t = 10 s, then the estimate's drift, with
    white noise on z; and the time PX4 says ON_GROUND (11.2 s)."""
    t = np.arange(0.0, 12.0, DT_S)
    z = np.where(t < 10.0, -7.0 + 0.7 * t, 0.0 + drift_mps * (t - 10.0))
    z = z + np.random.default_rng(seed).normal(0.0, noise_m, t.size)
    return [(float(a), 0.0, 0.0, float(b)) for a, b in zip(t, z, strict=True)], 11.2


def test_touchdown_is_where_the_descent_ends_through_the_estimates_noise_and_drift():
    trace, t_ground = _landing(noise_m=0.01, drift_mps=0.1)
    t = touchdown_s(trace, t_ground)
    assert t is not None and 10.0 <= t <= 10.35   # the window (0.3 s) and a sample late at most
    # sample to sample, the same centimetre noise reads as sinking right up to ON_GROUND
    late = max(tb for (ta, _, _, za), (tb, _, _, zb) in zip(trace, trace[1:], strict=False)
               if tb <= t_ground and (zb - za) / (tb - ta) > 0.2)
    assert late > 11.0


def test_a_noiseless_landing_ends_within_the_window_and_none_without_a_descent():
    trace, t_ground = _landing(noise_m=0.0, drift_mps=0.0)
    assert 10.0 <= touchdown_s(trace, t_ground) <= 10.3
    flat = [(t, 0.0, 0.0, 0.0) for t, _, _, _ in trace]
    assert touchdown_s(flat, t_ground) is None
