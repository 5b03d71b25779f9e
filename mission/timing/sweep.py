"""The capped forward sweep of a reachability pass: ``v[i + 1] = min(cap[i + 1], reach(i, v[i]))``.

Both forward-backward passes of the timing stage (the lower bound's, ``mission.timing.limits``,
and TOPP's reachability, ``mission.timing.topp``) are such sweeps, forwards and then backwards
(the reversed arrays). The recurrence is sequential, but wherever a node sits at its cap the
next value is ``min(cap[i + 1], reach(i, cap[i]))``, known before the sweep for every step at
once (``reach`` evaluated on the arrays); the loop runs only where the profile is below its cap
(accelerating or braking: 20-30 % of the substation's nodes). The caller's vectorised reach
must do the scalar one's operations in the same order, so that the result is the sequential
recurrence's, bit for bit (tests/mission/timing/test_sweep.py).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray


def capped_sweep(cap: NDArray[np.float64], reach: Callable[[int, float], float],
                 reach_from_cap: NDArray[np.float64]) -> NDArray[np.float64]:
    """``v`` (N,): ``v[0] = cap[0]``, ``v[i + 1] = min(cap[i + 1], reach(i, v[i]))``.

    Parameters
    ----------
    cap : the caps (N,).
    reach : ``reach(i, x)``, the value step ``i`` reaches from ``x`` at node ``i`` (floats).
    reach_from_cap : ``reach(i, cap[i])`` for every step (N - 1,), computed at once.
    """
    n = len(cap)
    caps = cap.tolist()
    v = list(caps)
    short = np.flatnonzero(reach_from_cap < cap[1:]).tolist()   # from the cap, below the next
    rfc = reach_from_cap.tolist()
    i = 0   # v[i] == caps[i] here
    for j in short:
        if j < i:
            continue
        # nodes i + 1 .. j stay at their caps; from j (at its cap) the next falls below it
        i = j + 1
        x = rfc[j]
        v[i] = x
        while i < n - 1:
            x = min(caps[i + 1], reach(i, x))
            i += 1
            v[i] = x
            if x == caps[i]:   # back at the cap
                break
        if i >= n - 1:
            break
    return np.array(v)
