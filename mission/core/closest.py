"""The dense sample closest to each of a few targets (a k-d tree, exact as a full scan).

A POI's closest approach is the index ``argmin_i |p_i - q|`` over the path's samples; over a
9.5 km path (190 000 samples) and 1000 POIs the full scan took 5.6 s in the export and 8.6 s in
the elevation figure. The k-d tree names the samples within 1 um of the nearest distance; among
them the distance computed as the scan did and the lowest index win, so the answer is the
scan's (``np.argmin`` returns the first minimum).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

TIE_M = 1e-6
"""Samples this much farther than the k-d tree's nearest are candidates too (m)."""


def closest_samples(pts_m: ArrayLike, targets_m: ArrayLike) -> tuple[NDArray[np.int64],
                                                                     NDArray[np.float64]]:
    """Index (K,) of the sample of ``pts_m`` (N, D) closest to each row of ``targets_m``
    (K, D), the lowest on a tie, and its distance (K,) m (``np.hypot`` in 2-D, the square root
    of the sum of squares in 3-D, as the scans this replaces)."""
    from scipy.spatial import cKDTree  # scipy on first use (the CLI imports the callers)

    pts = np.asarray(pts_m, dtype=float)
    tgt = np.asarray(targets_m, dtype=float).reshape(-1, pts.shape[1])
    idx = np.zeros(len(tgt), dtype=np.int64)
    dist = np.zeros(len(tgt))
    if not len(tgt):
        return idx, dist
    tree = cKDTree(pts)
    near, _ = tree.query(tgt)
    for k, (q, d0) in enumerate(zip(tgt, near, strict=True)):
        cand = np.array(sorted(tree.query_ball_point(q, float(d0) + TIE_M)), dtype=np.int64)
        diff = pts[cand] - q
        if pts.shape[1] == 2:
            d = np.hypot(diff[:, 0], diff[:, 1])
        else:
            d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        best = int(np.argmin(d))
        idx[k], dist[k] = cand[best], d[best]
    return idx, dist
