"""The plan's figures as jobs, drawn in a second process while the planning stages run.

Drawing the six PNGs costs about as much as planning (matplotlib's import and Agg rendering:
~1.1 s of one core for the substation); drawn after planning they sat on the command's critical
path. :class:`FigureWorker` starts a second process at once (it imports matplotlib while the
first stages run), is handed each figure's data as soon as the stage the figure shows has
finished (the site map at the start, the cost map after ``world_map``, the order after
``ordering``, the path after ``verification``, speed and profile after ``timing``) and sends
back PNG bytes. The output stage writes those bytes into its staging directory, so the worker
never touches the output and the directory swap stays atomic.

The two figures of the timing are the last the command waits for: a twin of the worker (a fork
once matplotlib is imported) draws the profile while the worker draws the track coloured by speed.
While the smooth path is optimised (the worker has drawn the order and waits), the two build the
part of their figures no data decides (the profile's panels, grids, tick marks, limit lines and
legends, its value axes rendered ahead; the speed map's site and colour-bar axes:
:data:`PREPARERS`), so only the data is left to draw at the end; the PNGs are the same byte for
byte.
The timing stage is the last to hand it jobs: the worker is told to quit with them and ends on its
own (``os._exit``, no teardown) once its last PNG is written into the pipe; the command reads them
and reaps it without waiting.

Without a worker (library use, ``figures=True`` alone), or for any figure a worker did not
return (it failed to start, died, or raised), the same job is drawn inline from the
:class:`~mission.pipeline.run.PlanResult`: the figures are the same either way, and a figure that
cannot be drawn raises in the calling process as before.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import queue
import signal
import sys
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.ma  # noqa: F401  (before the worker is forked: see below)

from mission.core.childsignals import sigint_ignored
from mission.core.childstart import end_helper, helper_context
from mission.plots.elevation import ElevationData
from mission.plots.profiledata import ProfileData

if TYPE_CHECKING:
    from multiprocessing.process import BaseProcess
    from multiprocessing.queues import Queue

log = logging.getLogger(__name__)

# numpy.ma is loaded here, in the command's process before it forks the worker, because both
# processes load it: matplotlib imports it in the worker, and numpy's own np.unique, np.median
# and np.percentile (numpy 2.4 asks np.ma.is_masked) in the planner's stages. Once, inherited by
# the fork, instead of twice (~0.02 s of the worker's CPU).

#: every PNG of a plan, in the order they are drawn
FIGURE_FILES = ("map.png", "costmap.png", "order.png", "path.png", "path_speed.png",
                "profile.png")
#: the 3-D plan's extra figure (issue 16): height along the path
ELEVATION_FILE = "elevation.png"

_MODULES = ("mission.plots.figures", "mission.plots.figures_timing", "mission.plots.elevation")


def figure_files(scenario: Any) -> tuple[str, ...]:
    """The PNGs of a plan of ``scenario``: :data:`FIGURE_FILES`, plus the elevation profile for
    a 3-D scenario."""
    return (*FIGURE_FILES, ELEVATION_FILE) if scenario.is_3d else FIGURE_FILES
#: the worker's (and its twin's) niceness: a core shared with the command yields to it
WORKER_NICE = 10
_PARENT_POLL_S = 1.0       # the worker exits when its parent is gone (no orphan)
_COLLECT_TIMEOUT_S = 120.0


@dataclass(frozen=True)
class FigureJob:
    """One PNG: ``func`` (a ``*_figure`` function of :data:`_MODULES` that returns a Figure)
    applied to ``args`` / ``kwargs`` (plain data: it pickles)."""

    file: str
    func: str
    args: tuple[Any, ...]
    kwargs: Mapping[str, Any]


@dataclass(frozen=True)
class SdfGrid:
    """The part of a world map the cost-map figure reads (``mission.plots.figures.GridMap``): plain
    data, so it pickles (the world map itself need not)."""

    step_m: float
    x0_m: float
    y0_m: float
    sdf_m: np.ndarray


def stage_jobs(stage: str, parts: Mapping[str, Any], rate_hz: float) -> Iterator[FigureJob]:
    """The figures that can be drawn once ``stage`` has produced ``parts`` (the names the
    pipeline passes: ``scenario`` always; ``world``, ``order``, ``xy_m`` + ``verification``,
    ``trajectory`` after their stages), each job made as it is asked for: the worker has the
    timing's profile (its twin's, the longest drawing at the command's end) before the track's
    samples for the speed map are taken."""
    sc = parts["scenario"]
    if stage == "start":
        yield FigureJob("map.png", "map_figure", (sc,), {})
    elif stage == "world_map":
        w = parts["world"]
        grid = SdfGrid(float(w.step_m), float(w.x0_m), float(w.y0_m), np.asarray(w.sdf_m))
        yield FigureJob("costmap.png", "costmap_figure", (sc, grid), {})
    elif stage == "ordering":
        o = parts["order"]
        yield FigureJob("order.png", "order_figure", (sc, np.asarray(o.poi_index_order)),
                        {"tour_length_m": float(o.tour_length_m)})
    elif stage == "verification":
        ver = parts["verification"]
        at = ver.min_clearance_at_m if np.isfinite(ver.min_clearance_m) else None
        yield FigureJob("path.png", "path_figure", (sc, np.asarray(parts["xy_m"])),
                        {"path_length_m": float(ver.path_length_m), "min_clearance_at_m": at})
        if parts.get("z_m") is not None:
            enu = np.column_stack([parts["xy_m"], parts["z_m"]])
            yield FigureJob(ELEVATION_FILE, "elevation_figure",
                            (ElevationData.of(sc, enu), sc), {})
    elif stage == "timing":
        traj = parts["trajectory"]
        # the profile first: the worker hands it to its twin, then draws the track itself
        yield FigureJob("profile.png", "profile_data_figure", (ProfileData.of(traj), sc), {})
        smp = traj.sample_many(np.arange(0.0, float(traj.duration_s), 1.0 / rate_hz))
        speed = np.linalg.norm(np.asarray(smp.vel_enu_m_s), axis=1)
        yield FigureJob("path_speed.png", "path_speed_figure",
                        (sc, np.asarray(smp.pos_enu_m), speed), {})


#: the last stage that hands the worker jobs (it is told to quit with them)
LAST_STAGE = "timing"

#: the stage after which each figure can be drawn
_STAGE_OF = {"map.png": "start", "costmap.png": "world_map", "order.png": "ordering",
             "path.png": "verification", "path_speed.png": "timing", "profile.png": "timing",
             ELEVATION_FILE: "verification"}


def result_jobs(result: Any, rate_hz: float,
                files: tuple[str, ...] | None = None) -> list[FigureJob]:
    """The jobs for ``files`` (default: ``figure_files``) of a finished plan (a ``PlanResult``),
    in :data:`FIGURE_FILES` order."""
    every = figure_files(result.scenario)
    files = every if files is None else files
    parts = {"scenario": result.scenario, "world": result.world, "order": result.order,
             "xy_m": result.path_xy_m, "z_m": getattr(result, "path_z_m", None),
             "verification": result.verification, "trajectory": result.trajectory}
    stages = dict.fromkeys(_STAGE_OF[f] for f in every if f in files)
    return [j for st in stages for j in stage_jobs(st, parts, rate_hz) if j.file in files]


def _function(name: str) -> Any:
    import importlib

    for module in _MODULES:
        fn = getattr(importlib.import_module(module), name, None)
        if fn is not None:
            return fn
    raise LookupError(f"no figure function {name!r} in {', '.join(_MODULES)}")


def draw(job: FigureJob) -> bytes:
    """Draw ``job`` here and return the PNG bytes."""
    from mission.plots.figures import png_bytes

    return png_bytes(_function(job.func)(*job.args, **job.kwargs))


def _serve(jobs: Queue[FigureJob | Prepare | None],
           done: Queue[tuple[str, bytes | None, str | None]], parent_pid: int) -> None:
    """The worker process: draw jobs until the ``None`` sentinel or the parent is gone (the
    :data:`TWIN_FILES` by its twin, in parallel)."""
    # below the command's own processes (its critical path, mission.core.forkcall's children) on
    # a shared core: the figures wait for the timing stage anyway
    with contextlib.suppress(OSError, AttributeError):
        os.nice(WORKER_NICE)
    import mission.plots.figures  # noqa: F401  (matplotlib's import, while the first stages run)
    import mission.plots.figures_timing  # noqa: F401

    twin = _Twin.start(done)   # before this process runs a second thread: a clean fork
    if twin is not None:   # terminated (the plan failed): the twin goes too, at once
        signal.signal(signal.SIGTERM, twin.kill_and_exit)
    threading.Thread(target=_exit_with_parent, args=(parent_pid,), daemon=True,
                     name="parent-watch").start()
    skeletons: dict[str, Any] = {}
    while True:
        try:
            job = jobs.get(timeout=_PARENT_POLL_S)
        except queue.Empty:
            continue
        if job is None:
            if twin is not None:
                twin.finish()
            # every PNG into the pipe (the parent reads them), then gone: no teardown
            done.close()
            done.join_thread()
            end_helper(0)
            return
        if isinstance(job, Prepare):
            # the twin's first (it draws in parallel), then this process's own
            mine = set(PREPARERS) if twin is None or not twin.give(job) else \
                set(PREPARERS) - TWIN_FILES
            skeletons.update(_skeletons(job.scenario, mine))
            continue
        if twin is not None and job.file in TWIN_FILES and twin.give(job):
            continue
        _work(job, done, skeletons.pop(job.file, None))


def _work(job: FigureJob, done: Queue[tuple[str, bytes | None, str | None]],
          skeleton: Any = None) -> None:
    """Draw ``job`` into ``done`` (its PNG, or the error); into ``skeleton`` if one was built
    ahead for it (:data:`PREPARERS`)."""
    try:
        if skeleton is not None:
            job = FigureJob(job.file, job.func, job.args, {**job.kwargs, "skeleton": skeleton})
        done.put((job.file, draw(job), None))
    except Exception as e:  # noqa: BLE001 - reported; the parent redraws inline and raises
        done.put((job.file, None, f"{type(e).__name__}: {e}"))


#: the figures the worker's twin draws: the profile, while the worker draws the track coloured
#: by speed (the two the command waits for at the end, ~0.2 s each)
TWIN_FILES = frozenset({"profile.png"})

#: what is built ahead of a figure's data while the timing stage runs (the worker has drawn the
#: path and waits, and so does its twin): figure file -> the function (of :data:`_MODULES`, called
#: with the scenario) that returns the empty figure its job then draws into (``skeleton=``);
#: each by the process that draws the figure. ~1/3 of their drawing time off the command's end.
PREPARERS = {"profile.png": "profile_skeleton", "path_speed.png": "path_speed_skeleton"}

#: the stage after whose figures the skeletons are built: the ordering, so that the twin builds
#: the profile's (~0.2 s: its value axes rendered ahead) while the smooth path is optimised and
#: the worker waits (it draws the path after the verification), done before the timing ends
#: even on a slow moment of the machine (after the verification, the twin began only once the
#: worker had drawn the path and the elevation, and the skeleton was sometimes not done when
#: the timing was)
PREPARE_AFTER = "ordering"


@dataclass(frozen=True)
class Prepare:
    """The message that tells the worker (and through it the twin) to build
    :data:`PREPARERS`' skeletons of ``scenario``'s figures."""

    scenario: Any


class _Twin:
    """A fork of the worker (matplotlib already imported) that draws :data:`TWIN_FILES` into
    the same result queue, so the two timing figures are drawn at once on two cores while the
    command writes its other outputs. Jobs reach it pickled through a pipe; it ends at the
    pipe's end of file (the worker finished, or died), or with its parent."""

    def __init__(self, pid: int, pipe: Any) -> None:
        self.pid = pid
        self.pipe = pipe

    @classmethod
    def start(cls, done: Queue[tuple[str, bytes | None, str | None]]) -> _Twin | None:
        if not (sys.platform.startswith("linux") and hasattr(os, "fork")):
            return None
        worker_pid = os.getpid()
        try:
            r, w = os.pipe()
            pid = os.fork()
        except OSError:
            return None   # the worker draws them itself
        if pid == 0:   # the twin
            os.close(w)
            _twin_serve(r, done, worker_pid)
        os.close(r)
        return cls(pid, os.fdopen(w, "wb"))

    def give(self, job: FigureJob | Prepare) -> bool:
        """Hand ``job`` over; False if the twin is gone (the worker then draws it, or builds
        its skeletons)."""
        try:
            pickle.dump(job, self.pipe, protocol=pickle.HIGHEST_PROTOCOL)
            self.pipe.flush()
        except (OSError, ValueError, pickle.PicklingError):
            return False
        return True

    def kill_and_exit(self, *_: object) -> None:
        """SIGTERM's handler in the worker: end the twin, then the worker."""
        with contextlib.suppress(OSError):
            os.kill(self.pid, signal.SIGKILL)
            os.waitpid(self.pid, 0)
        os._exit(1)

    def finish(self) -> None:
        """No more jobs: wait for the twin to draw what it has and end."""
        with contextlib.suppress(OSError, ValueError):
            self.pipe.close()
        with contextlib.suppress(ChildProcessError):
            os.waitpid(self.pid, 0)


def _twin_serve(fd: int, done: Queue[tuple[str, bytes | None, str | None]],
                worker_pid: int) -> None:
    threading.Thread(target=_exit_with_parent, args=(worker_pid,), daemon=True,
                     name="parent-watch").start()
    skeletons: dict[str, Any] = {}
    with contextlib.suppress(Exception), os.fdopen(fd, "rb") as pipe:
        while True:
            try:
                job = pickle.load(pipe)
            except EOFError:
                break
            if isinstance(job, Prepare):
                skeletons.update(_skeletons(job.scenario, TWIN_FILES))
                continue
            _work(job, done, skeletons.pop(job.file, None))
    done.close()
    done.join_thread()
    end_helper(0)


def _skeletons(scenario: Any, files: frozenset[str] | set[str]) -> dict[str, Any]:
    """The empty figures of :data:`PREPARERS` among ``files`` for ``scenario`` (one that fails
    to build is drawn whole, as without it)."""
    out: dict[str, Any] = {}
    for file, func in PREPARERS.items():
        if file not in files:
            continue
        try:
            out[file] = _function(func)(scenario)
        except Exception as e:  # noqa: BLE001 - only a head start lost
            log.debug("figure worker: no skeleton for %s (%s)", file, e)
    return out


def _exit_with_parent(parent_pid: int) -> None:
    """End the worker at once when its parent is gone, whatever the worker is blocked in (a job
    the dying parent wrote only half of, or a result nobody will read: the worker holds both
    ends of its queues, so it would never see an end of file)."""
    while os.getppid() == parent_pid:
        time.sleep(_PARENT_POLL_S)
    os._exit(0)


class FigureWorker:
    """Draws a plan's figures in a second process as the pipeline's stages finish.

    Pass it as ``plan(..., stages=worker)`` and to ``write_outputs(..., figure_worker=worker)``;
    use it as a context manager so the process always ends. ``rate_hz``: the sample rate of
    the speed-coloured path (``trajectory.csv``'s).
    """

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = float(rate_hz)
        self._sent: list[str] = []
        self._proc: BaseProcess | None = None
        self._told_to_quit = False
        self._collected: set[str] = set()
        ctx = helper_context()
        try:
            self._jobs = ctx.Queue()
            self._done = ctx.Queue()
            proc = ctx.Process(target=_serve, args=(self._jobs, self._done, os.getpid()),
                               name="figure-worker", daemon=True)
            with sigint_ignored():
                proc.start()
            self._proc = proc
        except OSError as e:   # no processes here: the figures are drawn inline
            log.info("figure worker not started (%s): drawing inline", e)

    def __call__(self, stage: str, parts: Mapping[str, Any]) -> None:
        """The pipeline's stage sink: hand the worker what ``stage`` made drawable."""
        if self._proc is None or self._told_to_quit:
            return
        for job in stage_jobs(stage, parts, self.rate_hz):
            self._jobs.put(job)
            self._sent.append(job.file)
        if stage == PREPARE_AFTER:   # its figures first, then the skeletons (idle time)
            self._jobs.put(Prepare(parts["scenario"]))
        if stage == LAST_STAGE:
            self._jobs.put(None)   # nothing more: it ends once these are drawn
            self._told_to_quit = True

    def collect(self, result: Any, timeout_s: float = _COLLECT_TIMEOUT_S) -> dict[str, bytes]:
        """PNG bytes of every figure of ``result``: the worker's, the rest drawn inline."""
        got: dict[str, bytes] = {}
        pending = set(self._sent)
        deadline = time.monotonic() + timeout_s
        while pending and time.monotonic() < deadline:
            try:
                file, data, err = self._done.get(timeout=0.2)
            except queue.Empty:
                if self._proc is None or not self._proc.is_alive():
                    break
                continue
            pending.discard(file)
            self._collected.add(file)
            if err is None:
                got[file] = data
            else:
                log.debug("figure worker: %s failed (%s); drawing it here", file, err)
        if pending:
            log.info("figure worker returned %d of %d figures; drawing the rest here",
                     len(self._sent) - len(pending), len(self._sent))
        every = figure_files(result.scenario)
        missing = tuple(f for f in every if f not in got)
        got.update((j.file, draw(j)) for j in result_jobs(result, self.rate_hz, missing))
        return {f: got[f] for f in every}

    def close(self) -> None:
        """End the worker: reap it if it quit after its last figure (or was told to), else
        (an error before the timing, or a figure it is still drawing that nobody will read)
        terminate it at once."""
        if self._proc is None:
            return
        if not self._told_to_quit:
            with contextlib.suppress(OSError, ValueError):
                self._jobs.put(None)
            self._told_to_quit = True
        if self._all_collected():
            self._proc.join(2.0)   # it is writing its last PNG or already gone
        if self._proc.is_alive():
            self._proc.terminate()
            self._proc.join(2.0)
        for q in (self._jobs, self._done):
            q.close()
            q.cancel_join_thread()
        self._proc = None

    def _all_collected(self) -> bool:
        """Whether every figure sent was collected (the worker then only has to exit)."""
        return not (set(self._sent) - self._collected)

    def __enter__(self) -> FigureWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
