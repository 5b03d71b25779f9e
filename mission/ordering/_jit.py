"""The one place that decides whether the ordering kernels are compiled with numba.

With numba installed the kernels run as ``@njit(cache=True)`` machine code (compiled once, cached
next to the source). Without it they run as plain Python: identical results, about 100x slower,
and a warning is logged once. The kernels also carry their own small random generator
(xorshift64) so that a seed gives the same tour either way.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

log = logging.getLogger(__name__)

F = TypeVar("F", bound=Callable[..., Any])

try:  # pragma: no cover - which branch runs depends on the environment
    import numba as _numba

    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    _numba = None
    HAVE_NUMBA = False

_warned = False


def jit(fn: F) -> F:
    """``numba.njit(cache=True)`` when numba is importable, else the function unchanged."""
    if _numba is None:
        return fn
    return _numba.njit(cache=True)(fn)  # type: ignore[no-any-return]


def warn_if_slow() -> None:
    """Log once that the pure-Python fallback is in use."""
    global _warned
    if not HAVE_NUMBA and not _warned:
        _warned = True
        log.warning("numba is not installed: the ordering kernels run as plain Python (slow); "
                    "install numba for the documented speed")


_MASK64 = (1 << 64) - 1


def rng_state(seed: int) -> np.ndarray:
    """A xorshift64 state (uint64 array of shape (1,)) from any integer seed (splitmix64 mix)."""
    z = (int(seed) * 0x9E3779B97F4A7C15 + 0x6A09E667F3BCC909) & _MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
    z ^= z >> 31
    return np.array([z or 0x2545F4914F6CDD1D], dtype=np.uint64)


@jit
def rand_below(state: np.ndarray, n: int) -> int:
    """A pseudo-random integer in [0, n) from a xorshift64 ``state`` (advanced in place)."""
    x = state[0]
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    state[0] = x
    return int((x >> np.uint64(11)) % np.uint64(n))
