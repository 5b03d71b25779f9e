"""The planning pipeline: stages, progress, honest results, atomic outputs, and an independent
re-check of every plan reported good against the exact geometry (``mission.core.geometry``)."""

from __future__ import annotations

import copy
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from forked_stages import MISSIONS, forked_stage
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import mission.pipeline.run as pipeline
from mission.core.errors import MissionError, PlanningError, ScenarioError
from mission.core.geometry import clearance
from mission.pipeline.run import PlanResult, StageEvent, plan, write_outputs
from mission.scenario.model import Scenario
from mission.scenario.sitegen import random_site

ROOT = Path(__file__).resolve().parents[3]
TOL_M = 1e-6


def walled_in_site() -> dict[str, Any]:
    """A small site whose POI "W1" sits inside a closed box of four walls (4 m clear inside)."""
    walls = [  # a square ring 14..26 x 9..21, walls 1 m thick, corners overlapping
        [[14, 9], [26, 9], [26, 10], [14, 10]],
        [[14, 20], [26, 20], [26, 21], [14, 21]],
        [[14, 9], [15, 9], [15, 21], [14, 21]],
        [[25, 9], [26, 9], [26, 21], [25, 21]],
    ]
    return {
        "name": "walled-in",
        "origin": {"lat_deg": 22.5431, "lon_deg": 114.0579, "alt_amsl_m": 12.0},
        "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
        "altitude_m": 5.0,
        "start": {"x_m": 3.0, "y_m": 3.0},
        "end": {"x_m": 37.0, "y_m": 27.0},
        "pois": [{"id": "P1", "x_m": 8.0, "y_m": 25.0}, {"id": "W1", "x_m": 20.0, "y_m": 15.0},
                 {"id": "P2", "x_m": 33.0, "y_m": 5.0}],
        "obstacles": [{"id": f"wall{i + 1}", "type": "polygon", "vertices_m": v}
                      for i, v in enumerate(walls)],
    }


def recheck(sc: Scenario, xy_m: np.ndarray) -> None:
    """The exact geometry's verdict, computed here without ``mission.smooth.verify``."""
    assert np.allclose(xy_m[0], sc.start_m, atol=0.01)
    assert np.allclose(xy_m[-1], sc.end_m, atol=0.01)
    assert np.max(np.hypot(*np.diff(xy_m, axis=0).T)) <= 0.05 + 1e-9
    assert np.all(sc.bounds.contains(xy_m))
    if sc.obstacles:
        d = clearance(sc.obstacles, xy_m).distance_m
        assert d.min() >= sc.vehicle.safety_distance_m - TOL_M
    for poi in sc.pois:
        dist = np.hypot(*(xy_m - np.asarray(poi.xy_m)).T).min()
        assert dist <= poi.radius_m + TOL_M, poi.id


@pytest.fixture(scope="module")
def small() -> Scenario:
    return Scenario.from_file(ROOT / "missions" / "small.json")


@pytest.fixture(scope="module")
def small_plan(small: Scenario) -> tuple[PlanResult, list[StageEvent]]:
    events: list[StageEvent] = []
    return plan(small, progress=events.append), events


def test_plan_runs_every_stage_and_is_verified(small, small_plan) -> None:
    result, _ = small_plan
    assert result.verification.ok
    assert tuple(result.stage_times_s) == pipeline.STAGES
    assert set(result.stage_cpu_s) == set(result.stage_times_s)
    assert all(t >= 0 for t in result.stage_times_s.values())
    assert list(result.stage_times_s) == [s for s in pipeline.STAGES if s in result.stage_times_s]
    assert sorted(result.order.order_ids) == sorted(small.poi_ids)
    assert len(result.path_s_m) == len(result.path_xy_m)
    assert np.all(np.diff(result.path_s_m) > 0)
    assert result.path_enu_m.shape == (len(result.path_xy_m), 3)
    assert np.all(result.path_enu_m[:, 2] == small.altitude_m)
    recheck(small, result.path_xy_m)


def test_progress_reports_each_stage_start_and_end_in_order(small_plan) -> None:
    result, events = small_plan
    ends = [e.stage for e in events if e.done]
    starts = [e.stage for e in events if not e.done and e.fraction is None]
    assert ends == list(result.stage_times_s) == starts
    for e in events:
        assert 1 <= e.index <= e.total
        assert e.fraction is None or 0.0 <= e.fraction <= 1.0
    assert [e.elapsed_s for e in events if e.done] == list(result.stage_times_s.values())


def test_outputs_are_written_and_match_the_result(tmp_path, small, small_plan) -> None:
    result, _ = small_plan
    out = tmp_path / "out"
    report = write_outputs(result, out)
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(report["files"])
    assert names == sorted(pipeline.OUTPUT_FILES)
    on_disk = json.loads((out / "report.json").read_text())
    assert on_disk == report
    data = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)
    assert (out / "path.csv").read_text().splitlines()[0] == "s_m,x_m,y_m,z_m"
    assert np.allclose(data[:, 1:3], result.path_xy_m, atol=1e-4)
    assert np.allclose(data[:, 3], small.altitude_m)
    assert report["path_length_m"] == pytest.approx(data[-1, 0], abs=1e-3)
    assert report["verified"] is True
    assert "outputs" in report["stage_times_s"]
    assert result.trajectory is not None and "trajectory.csv" in names
    assert report["duration_s"] == pytest.approx(result.trajectory.duration_s)
    assert "timing" in report["stage_times_s"]


def test_a_failing_output_stage_leaves_no_files(tmp_path, small_plan, monkeypatch) -> None:
    result, _ = small_plan
    from mission.plots import figures

    def boom(*_a, **_k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(figures, "path_figure", boom)
    out = tmp_path / "out"
    with pytest.raises(RuntimeError, match="disk full"):
        write_outputs(result, out)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_outputs_replace_files_of_an_earlier_plan(tmp_path, small_plan) -> None:
    result, _ = small_plan
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.json").write_text("stale")
    (out / "notes.txt").write_text("mine")
    (out / "map.png").write_text("an old figure")
    report = write_outputs(result, out, figures=False)
    assert json.loads((out / "report.json").read_text())["verified"] is True
    # the directory is replaced as a whole (issue 12): nothing of the earlier output survives
    assert {p.name for p in out.iterdir()} == set(report["files"])
    assert not (out / "map.png").exists() and not (out / "notes.txt").exists()


def test_a_walled_in_poi_is_refused_naming_it() -> None:
    sc = Scenario.from_dict(walled_in_site(), "walled.json")
    with pytest.raises(ScenarioError, match="W1"):
        plan(sc)


def test_bad_arguments_are_refused(small, small_plan, tmp_path) -> None:
    with pytest.raises(ScenarioError, match="yaw"):
        plan(small, yaw="sideways")
    with pytest.raises(ScenarioError, match="rate-hz"):
        write_outputs(small_plan[0], tmp_path / "x", rate_hz=0.0)
    assert not (tmp_path / "x").exists()


def test_a_failed_verification_is_never_reported_good(small, monkeypatch) -> None:
    """If the judge says no, plan() raises PlanningError naming the failure."""
    import mission.smooth.verify as verify_mod

    real = verify_mod.verify_path

    def strict(sc, xy_m, **kw):
        v = real(sc, xy_m, **kw)
        return dataclasses.replace(v, ok=False, failures=("POI P1 not covered (test)",))

    monkeypatch.setattr(verify_mod, "verify_path", strict)
    with pytest.raises(PlanningError, match="P1 not covered"):
        plan(small)


def test_a_site_without_obstacles(tmp_path) -> None:
    site = random_site(4, seed=11, n_obstacles=0)
    sc = Scenario.from_dict(site, "open.json")
    result = plan(sc)
    recheck(sc, result.path_xy_m)
    report = write_outputs(result, tmp_path / "open", figures=False)
    assert report["min_clearance_m"] is None
    assert report["min_clearance_obstacle"] is None
    json.loads((tmp_path / "open" / "report.json").read_text())


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(2, 6), seed=st.integers(0, 10_000), closed=st.booleans())
def test_every_plan_reported_good_clears_and_covers(n: int, seed: int, closed: bool) -> None:
    site = random_site(n, seed=seed, closed=closed)
    site = copy.deepcopy(site)
    sc = Scenario.from_dict(site, f"random-{n}-{seed}.json")
    try:
        result = plan(sc)
    except MissionError:
        return  # a refusal is honest; only a plan reported good must be good
    assert result.verification.ok
    recheck(sc, result.path_xy_m)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")
def test_a_plan_whose_stages_fork_is_the_inline_plan() -> None:
    """plan() computes the planar route (ordering) and the .plan's waypoints (during the timing)
    in forked children (mission.core.forkcall): the order, the verified path, the trajectory
    and the .plan are the inline ones, bit for bit (in a fresh process: this one may run threads,
    where it is inline by design)."""
    got = forked_stage("plan", str(MISSIONS / "substation.json"))
    assert got["hows"] == ["child", "child"]
    assert got["inline_hows"] == ["inline: inline for the comparison"] * 2
    assert got["forked"] == got["inline"]
