"""closest_samples: the k-d tree gives the full scan's answer, ties to the lowest index."""

from __future__ import annotations

import numpy as np
import pytest

from mission.core.closest import closest_samples


@pytest.mark.parametrize("dim", [2, 3])
def test_closest_samples_equal_the_full_scan(dim):
    rng = np.random.default_rng(dim)
    pts = rng.uniform(-50, 50, (5000, dim))
    pts[4000:4100] = pts[100:200]           # duplicates: a tie the scan gives the first of
    tgt = np.vstack([rng.uniform(-60, 60, (200, dim)), pts[150:160]])
    idx, dist = closest_samples(pts, tgt)
    for q, k, d in zip(tgt, idx, dist, strict=True):
        scan = np.linalg.norm(pts - q, axis=1)
        assert k == int(np.argmin(scan))
        assert d == pytest.approx(float(scan.min()), abs=1e-12)
    assert np.all(idx[-10:] == np.arange(150, 160)) and np.all(dist[-10:] == 0.0)


def test_no_targets():
    idx, dist = closest_samples(np.zeros((3, 2)), np.zeros((0, 2)))
    assert idx.shape == (0,) and dist.shape == (0,)
