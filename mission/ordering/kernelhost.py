"""The memetic solve in a second process that loaded the compiled kernels while the stages ran.

Running the ordering kernels compiled costs ~0.45 s of one core before the first tour (numba's
import and compiler set-up, then the machine code from its cache), the solve of 22 nodes
~0.03 s. :class:`KernelHost` starts a process at once that loads them from the cache (never
compiling: that is the background warm-up's job, ``mission.ordering.warmup``) while the command
imports, builds the world map and the distance matrix on the first core; ``solve_closed`` then
hands it the matrix and gets the tour back: the same kernels on the same inputs, the same tour.

When the cache does not hold the kernels, the process cannot start or dies, or answers nothing
in time, the solve runs here as it would without a host (``mission.ordering.memetic``): the
result is the same either way, only where the time is spent differs.
"""

from __future__ import annotations

import contextlib
import logging
import os
from typing import TYPE_CHECKING, Any

import numpy as np

from mission.core.childsignals import sigint_ignored
from mission.core.childstart import end_helper, helper_context
from mission.ordering._jit import note_uncached

if TYPE_CHECKING:
    from multiprocessing.connection import Connection
    from multiprocessing.process import BaseProcess

log = logging.getLogger(__name__)

_READY_TIMEOUT_S = 60.0    # loading takes ~0.5 s; a host that takes this long is given up
_SOLVE_TIMEOUT_S = 600.0


def worth_a_host(n_nodes: int, solver: str) -> bool:
    """Whether a solve of ``n_nodes`` nodes by ``solver`` would run compiled kernels here (the
    memetic solver, i.e. above ``THREEOPT_MAX_NODES``: smaller instances are enumerated or solved
    in plain numpy, ``mission.ordering.threeopt``; numba installed) and a second core can load
    them."""
    from mission.ordering._jit import HAVE_NUMBA
    from mission.ordering.threeopt import THREEOPT_MAX_NODES

    return (solver == "memetic" and n_nodes > THREEOPT_MAX_NODES and HAVE_NUMBA
            and (os.cpu_count() or 1) >= 2)


def _probe_calls() -> list[tuple[Any, tuple[Any, ...]]]:
    """Each kernel the memetic solver calls from Python, with arguments of the solver's types."""
    from mission.ordering._jit import rand_below, rng_state
    from mission.ordering.crossover import dpx, nearest_neighbour_tour
    from mission.ordering.local_search import iterated_local_search, neighbour_lists, optimise

    n = 12
    xy = np.random.default_rng(0).uniform(0.0, 100.0, (n, 2))
    dist = np.ascontiguousarray(np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1)))
    nbr = neighbour_lists(dist, 10)
    rng = rng_state(0)
    tour = np.arange(n, dtype=np.int64)
    return [(rand_below, (rng, n)), (nearest_neighbour_tour, (dist, 0, n - 1, 0)),
            (optimise, (dist, nbr, tour, n - 1, 0)),
            (iterated_local_search, (dist, nbr, tour, n - 1, 0, 1, 1, rng)),
            (dpx, (dist, nbr, tour, tour, 0))]


def _serve(conn: Connection, parent_end: Connection | None = None) -> None:
    """The host process: load the kernels, say whether they are all loaded, then solve what it
    is sent until ``None`` or the parent's end of the pipe closes; then end at once (numba's
    teardown is nobody's wait: :func:`mission.core.childstart.end_helper`). ``parent_end``: the
    parent's end of the pipe, which a forked host holds too and closes (else the parent's exit
    would not be an end of file here)."""
    if parent_end is not None:
        parent_end.close()
    _answer(conn)
    with contextlib.suppress(OSError):
        conn.close()
    end_helper(0)


def _answer(conn: Connection) -> None:
    try:
        from mission.ordering._jit import load_cached
        from mission.ordering.memetic import solve_closed

        ready = all(load_cached(k, *a) is True for k, a in _probe_calls())
    except Exception as e:  # noqa: BLE001 - reported; the parent solves itself
        with contextlib.suppress(OSError):
            conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    try:
        conn.send(("ready", ready))
    except OSError:   # the parent is gone
        return
    if not ready:
        return
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        dist, kwargs = job
        try:
            conn.send(("tour", solve_closed(dist, **kwargs)))
        except OSError:
            return
        except Exception as e:  # noqa: BLE001 - reported; the parent solves itself
            conn.send(("error", f"{type(e).__name__}: {e}"))


class KernelHost:
    """A second process holding the compiled ordering kernels; use as a context manager.

    ``host.solve_closed`` takes the arguments of ``mission.ordering.memetic.solve_closed`` and
    returns its tour (solved in the host when it is ready, else here). ``solves``: after that
    many the host is told to exit (it ends while this process goes on; None: at ``close``).
    """

    def __init__(self, solves: int | None = None) -> None:
        self._left = solves
        self._proc: BaseProcess | None = None
        self._conn: Connection | None = None
        self._ready: bool | None = None
        self.solved_in_host = 0
        self._told_to_quit = False
        ctx = helper_context()
        try:
            here, there = ctx.Pipe()
            forked = ctx.get_start_method() == "fork"
            proc = ctx.Process(target=_serve, args=(there, here if forked else None),
                               name="ordering-kernels", daemon=True)
            with sigint_ignored():
                proc.start()
            there.close()   # the host's end: its exit is then an end of file here
        except OSError as e:
            log.info("ordering kernel host not started (%s): solving here", e)
            return
        self._proc, self._conn = proc, here

    def solve_closed(self, dist: np.ndarray, **kwargs: Any) -> np.ndarray:
        """``mission.ordering.memetic.solve_closed(dist, **kwargs)``, in the host if it can."""
        progress = kwargs.pop("progress", None)
        tour = self._remote(np.ascontiguousarray(dist, dtype=float), kwargs)
        if tour is None:
            from mission.ordering.memetic import solve_closed

            return solve_closed(dist, progress=progress, **kwargs)
        self.solved_in_host += 1
        if progress is not None:
            progress(1.0)
        return tour

    def _remote(self, dist: np.ndarray, kwargs: dict[str, Any]) -> np.ndarray | None:
        conn = self._conn
        if conn is None:
            return None
        try:
            if self._ready is None:
                said = conn.recv() if conn.poll(_READY_TIMEOUT_S) else None
                self._ready = said == ("ready", True)
                if said == ("ready", False):
                    note_uncached()   # the solve here then runs without probing again
                    log.info("ordering kernels not in the cache: solving here")
                elif not self._ready:
                    log.info("ordering kernel host failed (%s): solving here", said)
            if not self._ready:
                return None
            conn.send((dist, kwargs))
            if not conn.poll(_SOLVE_TIMEOUT_S):
                raise TimeoutError(f"no answer in {_SOLVE_TIMEOUT_S:g} s")
            kind, value = conn.recv()
        except (OSError, EOFError, TimeoutError) as e:
            log.info("ordering kernel host lost (%s): solving here", e)
            self.close()
            return None
        if self._left is not None:
            self._left -= 1
            if self._left <= 0:
                with contextlib.suppress(OSError, ValueError):
                    conn.send(None)   # done: it exits meanwhile, close() only reaps it
                self._told_to_quit = True
        if kind != "tour":
            log.info("ordering kernel host failed (%s): solving here", value)
            return None
        return np.asarray(value, dtype=np.int64)

    def close(self) -> None:
        """End the host: reap it when it was told to quit after its last solve (it ends at
        once), else (still loading, or never used) terminate it without waiting (it also ends
        by itself when this process's end of the pipe closes)."""
        if self._conn is not None:
            self._conn.close()
            self._conn = None
        if self._proc is not None:
            if self._told_to_quit:
                self._proc.join(2.0)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join(2.0)
            self._proc = None

    def __enter__(self) -> KernelHost:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
