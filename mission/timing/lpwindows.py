"""A banded LP over a long grid solved in overlapping windows (the memory of one window).

The jerk LP of ``mission.timing.topp`` couples each grid node to its neighbours only (rows on
nodes ``i - 1, i, i + 1``). Over a 9.5 km path (190 000 nodes at 5 cm) HiGHS's dual simplex held
4.7 GB and 30 s CPU for it in one piece. Solved in windows, in order along the path:

- window ``k`` spans nodes ``[lo, hi)``: the nodes it keeps, ``window`` of them, then
  ``overlap`` more it solves but does not keep (its end is free: the overlap lets the speed
  ahead of the kept nodes see what comes, e.g. a slow turn ``overlap`` nodes further on);
- its first ``pinned`` nodes are fixed to the values already kept (the previous window's), so
  every row touching a kept node of two windows holds on the values kept. With the stencil
  ``i - 1 .. i + 1``, ``pinned = 2`` is enough: each row lies inside one window on kept values.

The result is a feasible point of the whole LP (each row is one window's); it is the whole LP's
optimum up to what lies further than ``overlap`` ahead (tests compare both). Should a window
have no solution with its pinned start (a continuation the overlap did not foresee), the
caller solves the whole LP in one piece.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

WindowSolve = Callable[[int, int, NDArray[np.float64]], "NDArray[np.float64] | None"]
"""``solve(lo, hi, fixed)``: the LP over nodes ``[lo, hi)`` with ``b[lo + k] = fixed[k]``;
its values (hi - lo,), or None where it has no solution."""


def solve_windowed(n: int, solve: WindowSolve, *, window: int, overlap: int,
                   pinned: int = 2) -> NDArray[np.float64] | None:
    """The values (n,) of a banded LP over ``n`` nodes solved window by window (module doc);
    one call ``solve(0, n, [])`` when ``n <= window + overlap``; None if a window failed."""
    if window < 1 or overlap < 0 or pinned < 0 or window <= pinned:
        raise ValueError(f"solve_windowed: window = {window}, overlap = {overlap}, pinned = "
                         f"{pinned}: need window > pinned >= 0, overlap >= 0")
    if n <= window + overlap:
        return solve(0, n, np.zeros(0))
    out = np.empty(n)
    lo = keep_lo = 0
    while True:
        hi = min(n, keep_lo + window + overlap)
        part = solve(lo, hi, out[lo:keep_lo].copy())
        if part is None:
            return None
        keep_hi = n if hi == n else keep_lo + window
        out[keep_lo:keep_hi] = part[keep_lo - lo:keep_hi - lo]
        if keep_hi == n:
            return out
        keep_lo, lo = keep_hi, keep_hi - pinned
