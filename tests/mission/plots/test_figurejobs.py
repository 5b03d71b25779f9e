"""The figure worker: the plan's PNGs drawn in a second process while planning goes on, the same
figures as drawn inline, and never a lost figure, an orphan process or a second traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from processes import left_after

from mission.pipeline.run import plan
from mission.plots.figurejobs import FIGURE_FILES, FigureWorker, draw, result_jobs
from mission.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def small() -> Scenario:
    return Scenario.from_file(ROOT / "missions" / "small.json")


def _pixels(png: bytes) -> np.ndarray:
    import io

    from matplotlib.image import imread

    return imread(io.BytesIO(png), format="png")


def test_the_worker_draws_every_figure_as_inline_drawing_does(small) -> None:
    with FigureWorker(50.0) as worker:
        result = plan(small, stages=worker)
        got = worker.collect(result)
        assert sorted(worker._sent) == sorted(FIGURE_FILES)  # every one to the worker
    assert list(got) == list(FIGURE_FILES)
    inline = {j.file: draw(j) for j in result_jobs(result, 50.0)}
    for name in FIGURE_FILES:
        a, b = _pixels(got[name]), _pixels(inline[name])
        assert a.shape == b.shape and a.shape[0] > 200, name
        assert np.array_equal(a, b), name


def test_the_worker_quits_by_itself_after_the_timing_figures(small) -> None:
    """Told to quit with the last stage's jobs, the worker ends once its PNGs are read: close()
    only reaps it (no zombie, nothing terminated)."""
    with FigureWorker(50.0) as worker:
        result = plan(small, stages=worker)
        proc = worker._proc
        worker.collect(result)
        proc.join(20.0)
        assert proc.exitcode == 0   # ended on its own: not killed, not still running
    assert worker._proc is None


def test_a_plan_that_fails_ends_the_worker_at_once(small) -> None:
    """No timing stage, no collect (the plan failed): close() ends the worker without waiting
    for figures nobody will read."""
    worker = FigureWorker(50.0)
    proc = worker._proc
    worker("start", {"scenario": small})
    t0 = time.monotonic()
    worker.close()
    assert time.monotonic() - t0 < 5.0
    assert not proc.is_alive() and proc.exitcode is not None


def test_a_dead_worker_costs_no_figure(small) -> None:
    with FigureWorker(50.0) as worker:
        worker._proc.kill()
        worker._proc.join(5.0)
        result = plan(small, stages=worker)
        got = worker.collect(result, timeout_s=10.0)
    assert list(got) == list(FIGURE_FILES)
    assert all(png.startswith(b"\x89PNG") for png in got.values())


def test_mission_plan_never_imports_matplotlib_in_the_planning_process(tmp_path) -> None:
    out = tmp_path / "o"
    code = ("import sys; from mission.cli.main import main; "
            f"rc = main(['plan', {str(ROOT / 'missions' / 'small.json')!r}, '--out', "
            f"{str(out)!r}, '--quiet']); "
            "print(rc, sorted(m for m in sys.modules if m.split('.')[0] == 'matplotlib')[:3])")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=180, cwd=ROOT)
    assert res.stdout.strip() == "0 []", res.stdout + res.stderr
    assert res.stderr == ""
    for name in FIGURE_FILES:
        assert (out / name).read_bytes().startswith(b"\x89PNG"), name


#: the parent dies idle, or killed half-way through writing a job into the worker's queue (the
#: header of a 1 MB message and 10 bytes of it: the worker, which holds both ends of its queues,
#: never sees an end of file and would wait for the rest forever)
_DYING_PARENTS = {
    "idle": "",
    "mid-job": ("import struct, time; os.write(w._jobs._writer.fileno(), "
                "struct.pack('!i', 1_000_000) + b'x' * 10); time.sleep(0.5); "),
}


@pytest.mark.parametrize("when", list(_DYING_PARENTS))
def test_the_worker_ends_when_its_parent_is_killed(tmp_path, when) -> None:
    code = ("import os, sys; from mission.plots.figurejobs import FigureWorker; "
            "w = FigureWorker(50.0); print(w._proc.pid, flush=True); "
            + _DYING_PARENTS[when] + "os._exit(0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)
    pid = int(res.stdout.split()[0])
    assert not left_after([pid]), f"figure worker {pid} outlived its parent"


def _children(pid: int) -> list[int]:
    out = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            out.append(int(stat.parent.name))
    return out


def _twins_of(pid: int, timeout_s: float = 60.0) -> list[int]:
    """The worker ``pid``'s children once it has forked its twin (empty after ``timeout_s``)."""
    deadline = time.monotonic() + timeout_s
    twins: list[int] = []
    while not twins and time.monotonic() < deadline:
        time.sleep(0.1)
        twins = _children(pid)
    return twins


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the twin is forked on Linux")
def test_the_worker_s_twin_ends_with_the_worker() -> None:
    """The twin (a fork of the worker drawing the profile) never outlives the worker."""
    worker = FigureWorker(50.0)
    proc = worker._proc
    twins = _twins_of(proc.pid)
    assert twins, "the worker started no twin"
    os.kill(proc.pid, signal.SIGKILL)
    proc.join(10.0)
    left = left_after(twins)
    worker.close()
    assert not left, f"twin {left} outlived the worker"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the twin is forked on Linux")
def test_a_terminated_worker_takes_its_twin_along(small) -> None:
    """close() on a failed plan terminates the worker: its twin ends with it at once."""
    worker = FigureWorker(50.0)
    proc = worker._proc
    twins = _twins_of(proc.pid)
    worker("start", {"scenario": small})
    worker.close()   # no timing stage: terminated
    time.sleep(0.5)
    left = left_after(twins, timeout_s=0.0)
    assert twins and not left


def test_the_skeletons_are_the_figures_their_jobs_draw(small) -> None:
    """What the worker and its twin build while the timing runs (PREPARERS) is what their jobs
    then draw into: the same PNG as the job drawn inline."""
    from mission.plots import figurejobs as fj

    result = plan(small)
    skeletons = fj._skeletons(small, set(fj.PREPARERS))
    assert set(skeletons) == set(fj.PREPARERS) == {"profile.png", "path_speed.png"}
    for job in result_jobs(result, 50.0, tuple(fj.PREPARERS)):
        filled = fj.FigureJob(job.file, job.func, job.args,
                              {**job.kwargs, "skeleton": skeletons[job.file]})
        assert draw(filled) == draw(job), job.file
        assert skeletons[job.file].used


def test_the_module_loads_numpy_ma_for_the_worker_it_forks():
    # both processes need numpy.ma (matplotlib in the worker, np.unique in the planner): it is
    # loaded before the fork, once
    code = ("import sys; import mission.plots.figurejobs;"
            "print('numpy.ma' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, check=True).stdout
    assert out.split() == ["True", "False"]
