"""Compiling the ordering kernels ahead: a background process that fills numba's cache.

A fresh install has no compiled kernels; compiling them costs ~7 s of one core, which must not
land on the first plan. When ``mission.ordering._jit.use_compiled`` finds the cache empty, the
solve runs the kernels' Python twins and :func:`start_warmup` starts ``python -m
mission.ordering.warmup``: a detached, lowest-priority process (``nice 19``, its own session, no
terminal I/O) that calls every kernel the memetic solver calls from Python once, on a small
instance of the real argument types, so numba compiles and caches them where the next run looks
(the same ``NUMBA_CACHE_DIR``, inherited). An exclusive lock (``flock``, released when the
process ends, whatever way) keeps it to one compiler per cache at a time; a process starts at
most one.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

log = logging.getLogger(__name__)

_started = False


def lock_path() -> Path:
    """The lock of the cache this process would fill (one per user and ``NUMBA_CACHE_DIR``)."""
    where = os.environ.get("NUMBA_CACHE_DIR", "") + "|" + str(Path(__file__).resolve().parent)
    key = hashlib.sha1(where.encode()).hexdigest()[:12]
    uid = os.getuid() if hasattr(os, "getuid") else 0
    return Path(tempfile.gettempdir()) / f"smoothcover-numba-warmup-{uid}-{key}.lock"


def compiling() -> bool:
    """Whether a warm-up holds this cache's lock now (then another would only exit at once)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return False
    try:
        with open(lock_path(), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    return False


def start_warmup() -> bool:
    """Start the background compile (once per process); False if it could not be started."""
    global _started
    if _started or compiling():
        return False
    _started = True
    try:
        proc = subprocess.Popen([sys.executable, "-m", "mission.ordering.warmup"],
                                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, start_new_session=True,
                                close_fds=True)
    except OSError as e:
        log.info("could not start the ordering kernels' background compile (%s)", e)
        return False
    # reaped when it ends (no zombie in a long-lived process); a command that exits first
    # leaves it running on its own, as meant
    threading.Thread(target=proc.wait, name="numba-warmup-reaper", daemon=True).start()
    return True


def compile_kernels() -> None:
    """Call each kernel the memetic solver calls, with the solver's argument types."""
    import numpy as np

    from mission.ordering._jit import rand_below, rng_state
    from mission.ordering.crossover import dpx, nearest_neighbour_tour
    from mission.ordering.local_search import iterated_local_search, neighbour_lists, optimise

    n = 12
    xy = np.random.default_rng(0).uniform(0.0, 100.0, (n, 2))
    dist = np.ascontiguousarray(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)))
    nbr = neighbour_lists(dist, 10)
    rng = rng_state(0)
    first = rand_below(rng, n)
    tour_a = nearest_neighbour_tour(dist, first, n - 1, 0)
    optimise(dist, nbr, tour_a, n - 1, 0)
    iterated_local_search(dist, nbr, tour_a, n - 1, 0, 2 * n, 30, rng)
    tour_b = nearest_neighbour_tour(dist, 3, -1, -1)
    dpx(dist, nbr, tour_a, tour_b, first)


def main() -> int:
    with contextlib.suppress(OSError, AttributeError):
        os.nice(19)
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock, compile anyway
        compile_kernels()
        return 0
    with open(lock_path(), "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return 0  # another process is compiling this cache
        compile_kernels()
    return 0


if __name__ == "__main__":
    sys.exit(main())
