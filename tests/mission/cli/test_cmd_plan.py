"""``mission plan``: every bundled scenario end to end through the CLI, outputs re-checked
against the exact geometry; user errors exit 2 with one clear line and no files."""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from mission.cli.main import main
from mission.core.prisms import prism_clearance
from mission.scenario.model import Scenario

ROOT = Path(__file__).resolve().parents[3]
MISSION_FILES = sorted((ROOT / "missions").glob("*.json"))
TRAJ_COLUMNS = ["t_s", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s", "ax_m_s2", "ay_m_s2",
                "az_m_s2", "yaw_rad", "yaw_rate_rad_s"]


def _walled_in_site() -> dict:
    """POI "W1" inside a closed box of four 1 m walls (4 m clear inside); P1, P2 outside."""
    walls = [[[14, 9], [26, 9], [26, 10], [14, 10]], [[14, 20], [26, 20], [26, 21], [14, 21]],
             [[14, 9], [15, 9], [15, 21], [14, 21]], [[25, 9], [26, 9], [26, 21], [25, 21]]]
    return {"name": "walled-in", "origin": {"lat_deg": 22.5431, "lon_deg": 114.0579},
            "bounds": {"x_min_m": 0, "x_max_m": 40, "y_min_m": 0, "y_max_m": 30},
            "altitude_m": 5.0, "start": {"x_m": 3.0, "y_m": 3.0}, "end": {"x_m": 37.0, "y_m": 27.0},
            "pois": [{"id": "P1", "x_m": 8.0, "y_m": 25.0}, {"id": "W1", "x_m": 20.0, "y_m": 15.0},
                     {"id": "P2", "x_m": 33.0, "y_m": 5.0}],
            "obstacles": [{"id": f"wall{i + 1}", "type": "polygon", "vertices_m": v}
                          for i, v in enumerate(walls)]}


@pytest.fixture(scope="module", params=MISSION_FILES, ids=lambda p: p.stem)
def planned(request, tmp_path_factory) -> tuple[Path, Path, str]:
    """Plan one bundled scenario through the CLI (once per module)."""
    out = tmp_path_factory.mktemp(request.param.stem) / "out"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["plan", str(request.param), "--out", str(out)])
    assert code == 0
    return request.param, out, buf.getvalue()


def test_bundled_scenarios_exist() -> None:
    assert {p.name for p in MISSION_FILES} >= {"small.json", "substation.json", "large.json"}


def test_plan_writes_every_output(planned) -> None:
    _, out, stdout = planned
    report = json.loads((out / "report.json").read_text())
    names = {p.name for p in out.iterdir()}
    assert names == set(report["files"])
    for must in ("report.json", "path.csv", "trajectory.csv", "map.png", "costmap.png",
                 "order.png", "path.png", "path_speed.png", "profile.png"):
        assert must in names
    for png in (n for n in names if n.endswith(".png")):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "verified plan" in stdout and str(out) in stdout


def test_report_agrees_with_path_csv_and_the_exact_geometry(planned) -> None:
    src, out, _ = planned
    sc = Scenario.from_file(src)
    report = json.loads((out / "report.json").read_text())
    with (out / "path.csv").open() as f:
        header = next(csv.reader(f))
    assert header == ["s_m", "x_m", "y_m", "z_m"]
    data = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)
    s, xy, z, xyz = data[:, 0], data[:, 1:3], data[:, 3], data[:, 1:4]
    if sc.is_3d:   # heights of its own, inside the band; the ends at cruise height
        assert sc.min_altitude_m - 1e-6 <= z.min() and z.max() <= sc.max_altitude_m + 1e-6
        assert np.allclose(z[[0, -1]], sc.altitude_m)
    else:
        assert np.allclose(z, sc.altitude_m)
    assert s[0] == 0.0 and np.all(np.diff(s) > 0)
    step = np.linalg.norm(np.diff(xyz, axis=0), axis=1)   # s is the 3-D arc length
    assert step.max() <= 0.05 + 1e-3
    assert np.allclose(np.cumsum(step), s[1:], atol=1e-3 + 1e-6 * s[-1])
    assert report["path_length_m"] == pytest.approx(s[-1], abs=1e-3)
    assert np.allclose(xy[0], sc.start_m, atol=0.01) and np.allclose(xy[-1], sc.end_m, atol=0.01)
    assert np.all(sc.bounds.contains(xy))

    # clearance: the report's minimum is the geometry's minimum over the written samples
    # (against the obstacles' prisms: the plane's clearance in a 2-D scenario)
    c = prism_clearance(sc.obstacles, xyz)
    k = int(np.argmin(c.distance_m))
    assert c.distance_m[k] >= sc.vehicle.safety_distance_m - 1e-4
    assert report["min_clearance_m"] == pytest.approx(c.distance_m[k], abs=2e-3)
    assert report["min_clearance_obstacle"] == sc.obstacles[int(c.obstacle_index[k])].id
    at = np.asarray(report["min_clearance_at_m"])
    assert np.allclose(at, xyz[k, :len(at)], atol=0.06)

    # coverage: every POI within its radius (a sphere about its height in 3-D), at the
    # reported distance and arc length
    pts, pois = (xyz, sc.poi_xyz_m) if sc.is_3d else (xy, np.asarray(sc.poi_xy_m))
    assert set(report["coverage"]) == set(sc.poi_ids)
    for poi, centre in zip(sc.pois, pois, strict=True):
        d = np.linalg.norm(pts - centre, axis=1)
        j = int(np.argmin(d))
        assert d[j] <= poi.radius_m + 1e-4, poi.id
        assert report["coverage"][poi.id] == pytest.approx(d[j], abs=0.03)
        assert d[np.searchsorted(s, report["coverage_s_m"][poi.id]).clip(0, len(s) - 1)] \
            == pytest.approx(d[j], abs=0.06)
    assert sorted(report["order"]) == sorted(sc.poi_ids)
    assert sorted(report["order_flown"]) == sorted(sc.poi_ids)
    assert report["scenario"]["name"] == sc.name
    assert report["software"]["version"]
    assert report["verified"] is True
    assert report["tour_length_m"] > 0
    assert set(report["stage_times_s"]) >= {"reachability", "world_map", "ordering",
                                            "smooth_path", "verification", "outputs"}


def test_trajectory_csv_respects_limits_and_stays_on_the_path(planned) -> None:
    from mission.timing.timecheck import check_trajectory_csv

    src, out, _ = planned
    report = json.loads((out / "report.json").read_text())
    assert "trajectory.csv" in report["files"]
    sc = Scenario.from_file(src)
    with (out / "trajectory.csv").open() as f:
        assert next(csv.reader(f)) == TRAJ_COLUMNS
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    t = data[:, 0]
    dt = np.diff(t)
    assert t[0] == 0.0
    assert np.allclose(dt[:-1], 1.0 / 50.0, atol=1e-6) and 0.0 < dt[-1] <= 1.0 / 50.0 + 1e-6
    assert report["duration_s"] == pytest.approx(t[-1], abs=1e-3)
    # the whole flight: vertical takeoff at start, the verified path, vertical landing at end
    path = np.loadtxt(out / "path.csv", delimiter=",", skiprows=1)[:, 1:4]
    # (the legs densified: a nearest-vertex search needs vertices near every point)
    up = np.linspace([*sc.start_m, 0.0], [*sc.start_m, sc.altitude_m], 101)
    down = np.linspace([*sc.end_m, sc.altitude_m], [*sc.end_m, 0.0], 101)
    reference = np.vstack([up, path, down])
    check = check_trajectory_csv(out / "trajectory.csv", sc, reference, max_deviation_m=1.0)
    assert check.ok, check.failures
    # deviation measured here: a closed route passes its start twice, so look at the segments
    # around the 4 nearest reference points, not only the nearest one
    assert _max_deviation_m(data[:, 1:4], reference) <= 0.01
    assert np.allclose(data[0, 1:4], up[0], atol=1e-3) and np.allclose(data[-1, 1:4], down[-1],
                                                                       atol=1e-3)
    assert report["limits_ok"] is True and report["limit_violations"] == []
    assert report["achieved"]["max_speed_m_s"] == pytest.approx(check.max_speed_m_s, rel=0.02)
    # the lower bound (jerk ignored) is a bound; the 1.10 target is the timing stage's to test
    assert report["duration_ratio"] >= 1.0 - 1e-9


def _max_deviation_m(pts: np.ndarray, ref: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    _, idx = cKDTree(ref).query(pts, k=4)
    best = np.full(len(pts), np.inf)
    for j in np.hstack([idx - 1, idx]).T:
        j = np.clip(j, 0, len(ref) - 2)
        a, ab = ref[j], ref[j + 1] - ref[j]
        t = np.clip(np.einsum("ij,ij->i", pts - a, ab)
                    / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-18), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(pts - a - t[:, None] * ab, axis=1))
    return float(best.max())


def test_json_output_parses(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    assert main(["plan", str(ROOT / "missions" / "small.json"), "--out", str(out), "--json",
                 "--no-figures"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report == json.loads((out / "report.json").read_text())
    assert not (out / "map.png").exists()


def test_quiet_prints_nothing(tmp_path, capsys) -> None:
    out = tmp_path / "o"
    assert main(["plan", str(ROOT / "missions" / "small.json"), "--out", str(out), "--quiet",
                 "--no-figures", "--yaw", "poi", "--rate-hz", "20"]) == 0
    cap = capsys.readouterr()
    assert cap.out == ""
    report = json.loads((out / "report.json").read_text())
    if "rate_hz" in report:
        assert report["rate_hz"] == 20.0 and report["yaw"] == "poi"


def test_walled_in_poi_exits_2_naming_it_and_writes_nothing(tmp_path, capsys,
                                                            write_scenario) -> None:
    src = write_scenario(_walled_in_site(), "walled.json")
    out = tmp_path / "out"
    assert main(["plan", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "W1" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walled.json"]


@pytest.mark.parametrize(("args", "needle"), [
    (["missing.json"], "no such file"),
    (["{bad}"], "malformed JSON"),
])
def test_bad_scenario_files_exit_2(tmp_path, capsys, write_scenario, args, needle) -> None:
    src = str(tmp_path / args[0]) if args[0].endswith(".json") else \
        str(write_scenario(args[0], "bad.json"))
    out = tmp_path / "out"
    assert main(["plan", src, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("argv", [["--rate-hz", "0"], ["--rate-hz", "nan"], ["--yaw", "up"]])
def test_bad_options_exit_2(tmp_path, capsys, argv) -> None:
    out = tmp_path / "out"
    assert main(["plan", str(ROOT / "missions" / "small.json"), "--out", str(out), *argv]) == 2
    assert "Traceback" not in capsys.readouterr().err
    assert not out.exists()


def test_live_progress_line_only_on_a_terminal() -> None:
    import io

    from mission.cli.terminal import StageLine
    from mission.pipeline.run import StageEvent

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    tty, pipe, quiet = Tty(), io.StringIO(), Tty()
    for stream, enabled in ((tty, True), (pipe, True), (quiet, False)):
        live = StageLine(stream, enabled=enabled)
        live(StageEvent("ordering", 3, 7))
        live(StageEvent("ordering", 3, 7, fraction=0.42))
        live(StageEvent("ordering", 3, 7, done=True, elapsed_s=1.25))
        live.clear()
    text = tty.getvalue()
    assert "[3/7] ordering ..." in text and "42 %" in text and "1.25 s" in text
    assert text.endswith("\r") and "\n" not in text
    assert pipe.getvalue() == "" and quiet.getvalue() == ""


def test_out_that_is_a_file_exits_2(tmp_path, capsys) -> None:
    out = tmp_path / "taken"
    out.write_text("not a directory")
    assert main(["plan", str(ROOT / "missions" / "small.json"), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "not a directory" in err and "Traceback" not in err
    assert out.read_text() == "not a directory"


# ----------------------------------------------------- --out is replaced as a whole (issue 12)
TINY = {"name": "tiny", "origin": {"lat_deg": 22.5, "lon_deg": 114.0},
        "bounds": {"x_min_m": 0, "x_max_m": 20, "y_min_m": 0, "y_max_m": 20},
        "altitude_m": 5, "start": {"x_m": 2, "y_m": 2}, "pois": [{"id": "A", "x_m": 15, "y_m": 15}],
        "obstacles": [{"id": "C", "type": "circle", "x_m": 8, "y_m": 12, "radius_m": 1.5}]}


def _snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir())}


def test_failure_half_way_leaves_the_previous_plan_whole(tmp_path, capsys, write_scenario,
                                                        monkeypatch) -> None:
    src = write_scenario(TINY, "tiny.json")
    out = tmp_path / "out"
    assert main(["plan", str(src), "--out", str(out), "--quiet", "--no-figures"]) == 0
    before = _snapshot(out)

    from mission.plots.figurejobs import FigureWorker

    def broken(*a, **kw):  # the disk fills after path.csv and trajectory.csv were written
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(FigureWorker, "collect", broken)
    assert main(["plan", str(src), "--out", str(out), "--quiet", "--rate-hz", "20"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "No space left" in err and "--out" in err
    assert _snapshot(out) == before  # not a mix of the new plan and the old one
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tiny.json"]


def test_no_figures_into_an_old_plan_leaves_no_old_figures(tmp_path, write_scenario) -> None:
    src = write_scenario(TINY, "tiny.json")
    out = tmp_path / "out"
    assert main(["plan", str(src), "--out", str(out), "--quiet"]) == 0
    assert (out / "map.png").exists()
    assert main(["plan", str(src), "--out", str(out), "--quiet", "--no-figures"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert {p.name for p in out.iterdir()} == set(report["files"])
    assert not any(p.suffix == ".png" for p in out.iterdir())


def test_out_of_unrelated_files_is_refused_before_planning(tmp_path, capsys,
                                                           write_scenario) -> None:
    src = write_scenario(TINY, "tiny.json")
    out = tmp_path / "work"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["plan", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "report.json" in err
    assert _snapshot(out) == {"notes.txt": b"mine"}


def test_out_at_a_mount_point_is_staged_inside(tmp_path, write_scenario, monkeypatch) -> None:
    import errno
    import os

    import mission.core.atomic as atomic

    src = write_scenario(TINY, "tiny.json")
    out = tmp_path / "mnt"
    out.mkdir()  # an empty volume mounted by the container runtime
    root = str(out)
    real = os.rename

    def rename(a, b, *args, **kw):
        if str(a) == root:
            raise OSError(errno.EBUSY, "Device or resource busy")
        if str(a).startswith(root + os.sep) != str(b).startswith(root + os.sep):
            raise OSError(errno.EXDEV, "Invalid cross-device link")
        return real(a, b, *args, **kw)

    monkeypatch.setattr(os, "rename", rename)
    monkeypatch.setattr(os, "replace", rename)
    monkeypatch.setattr(atomic, "_renamable", lambda p: False)
    assert main(["plan", str(src), "--out", str(out), "--quiet", "--no-figures"]) == 0
    report = json.loads((out / "report.json").read_text())
    assert {p.name for p in out.iterdir()} == set(report["files"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mnt", "tiny.json"]


# ---------------------------------------------------- out-of-range rates and limits (issue 12)
@pytest.mark.parametrize("rate", ["1e-6", "1e308", "0.5", "1001", "inf", "-50"])
def test_out_of_range_rate_is_one_line_exit_2(tmp_path, capsys, write_scenario, rate) -> None:
    out = tmp_path / "out"
    assert main(["plan", str(write_scenario(TINY, "tiny.json")), "--out", str(out),
                 "--rate-hz", rate]) == 2
    err = capsys.readouterr().err
    assert "--rate-hz" in err and "must be in [1, 1000] Hz" in err and "Traceback" not in err
    assert not out.exists()


def test_slowest_vehicle_plan_respects_its_own_limits(tmp_path, capsys, write_scenario) -> None:
    site = {**TINY, "vehicle": {"max_speed_m_s": 0.5}}  # the slowest accepted: climbs at 0.5 too
    out = tmp_path / "out"
    assert main(["plan", str(write_scenario(site, "slow.json")), "--out", str(out), "--json",
                 "--no-figures"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["limits_ok"], report["limit_violations"]
    assert report["achieved"]["max_speed_m_s"] <= 0.5 * 1.01


def test_a_flight_too_long_to_time_is_refused_before_timing() -> None:
    from mission.core.errors import ScenarioError
    from mission.pipeline.run import _check_flight_length

    sc = Scenario.from_dict({**TINY, "vehicle": {"max_speed_m_s": 0.5}}, source="tiny.json")
    _check_flight_length(sc, 7000.0)  # 3.9 h: accepted
    with pytest.raises(ScenarioError, match=r"tiny.json: vehicle.max_speed_m_s = 0.5: the 7.5 "
                                            r"km path takes at least 4.2 h to fly \(limit 4 h\)"):
        _check_flight_length(sc, 7500.0)


def test_a_trajectory_csv_too_big_is_refused_naming_rate_hz(tmp_path, capsys, write_scenario,
                                                            monkeypatch) -> None:
    import mission.pipeline.run as pipeline

    monkeypatch.setattr(pipeline, "MAX_CSV_ROWS", 5000)
    out = tmp_path / "out"
    assert main(["plan", str(write_scenario(TINY, "tiny.json")), "--out", str(out),
                 "--rate-hz", "1000"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    m = re.search(r"--rate-hz = 1000: the (\d+) s flight would need ([\d,]+) rows in "
                  r"trajectory.csv \(limit 5,000\)", err)
    assert m, err
    # the rows are the flight's at 1000 Hz (its duration, rounded in the message)
    assert abs(int(m.group(2).replace(",", "")) / 1000.0 - int(m.group(1))) <= 0.5 + 1e-3
    assert not out.exists()


def test_a_plan_killed_while_writing_leaves_a_stage_the_next_plan_removes(
        tmp_path, write_scenario) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    src = write_scenario(TINY, "tiny.json")
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-m", "mission.cli.main", "plan", str(src), "--out",
                             str(out), "--quiet"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if any(p.name.endswith(".staging") for p in tmp_path.iterdir()):
                break  # writing the outputs (the figures take a while)
            time.sleep(0.01)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    if proc.returncode != -signal.SIGKILL:
        pytest.skip("the plan finished before it could be killed")
    left = sorted(p.name for p in tmp_path.iterdir())
    assert not out.exists() and any(n.endswith(".staging") for n in left), left
    assert main(["plan", str(src), "--out", str(out), "--quiet", "--no-figures"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "tiny.json"]


def test_the_command_plans_as_the_library_pins_it(planned) -> None:
    """The command (its ordering solved in the kernel host when the kernels are cached, its
    figures in the worker) plans each bundled scenario exactly as ``plan()`` is pinned."""
    path, out, _ = planned
    pins = json.loads((ROOT / "tests" / "data" / "plan_pins.json").read_text())["scenarios"]
    if path.stem not in pins:
        pytest.skip(f"{path.name} is not pinned")
    want = pins[path.stem]
    report = json.loads((out / "report.json").read_text())
    assert report["order"] == want["order_ids"]
    assert report["duration_s"] == pytest.approx(want["duration_s"], rel=1e-9, abs=0.0)
    assert report["path_length_m"] == pytest.approx(want["path_length_m"], rel=1e-9, abs=0.0)


def _plan_process(out: Path, *, with_a_thread: bool) -> subprocess.CompletedProcess:
    """``mission -v plan substation.json --out OUT`` in a fresh process; ``with_a_thread``: one
    more thread running in it, so every ForkCall is inline (and the figure worker spawned)."""
    pre = ("import threading; threading.Thread(target=threading.Event().wait, daemon=True, "
           "name='other').start(); ") if with_a_thread else ""
    code = (pre + "import sys; from mission.cli.main import main; sys.exit(main(['-v', 'plan', "
            f"{str(ROOT / 'missions' / 'substation.json')!r}, '--out', {str(out)!r}]))")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=600, cwd=ROOT, env=env)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


def _log_lines(stderr: str, out: Path) -> list[str]:
    """The -v lines but forkcall's own, seconds and the output path masked."""
    return [re.sub(r"\d+\.\d+ s\b", "X s", line.replace(str(out), "OUT"))
            for line in stderr.splitlines()
            if not line.startswith("DEBUG mission.core.forkcall") and ".staging" not in line]


def _untimed(report: object) -> object:
    """``report`` without the keys that hold a time taken (``*time*``, ``*cpu*``)."""
    if isinstance(report, dict):
        return {k: _untimed(v) for k, v in report.items()
                if not any(w in k for w in ("time", "cpu"))}
    if isinstance(report, list):
        return [_untimed(v) for v in report]
    return report


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")
def test_mission_plan_forks_its_independent_work_and_writes_the_inline_outputs(tmp_path) -> None:
    """The command's process computes the planar route and the .plan's waypoints in forked
    children (mission.core.forkcall): every output byte and every -v line (but forkcall's own
    and the times) are those of the same command with every call inline."""
    forked, inline = tmp_path / "forked", tmp_path / "inline"
    res_f = _plan_process(forked, with_a_thread=False)
    res_i = _plan_process(inline, with_a_thread=True)
    for name in ("planar_route", "thin_path"):
        assert f"DEBUG mission.core.forkcall: forkcall {name}: computed in child" in res_f.stderr
        assert (f"DEBUG mission.core.forkcall: forkcall {name}: inline: thread 'other' is "
                "running") in res_i.stderr
    files = sorted(p.name for p in forked.iterdir())
    assert files == sorted(p.name for p in inline.iterdir())
    assert "mission.plan" in files and "profile.png" in files
    for name in files:
        if name == "report.json":
            assert _untimed(json.loads((forked / name).read_text())) == \
                _untimed(json.loads((inline / name).read_text()))
        else:
            assert (forked / name).read_bytes() == (inline / name).read_bytes(), name
    assert _log_lines(res_f.stderr, forked) == _log_lines(res_i.stderr, inline)
