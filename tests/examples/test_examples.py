"""The scripts in ``examples/`` run as a user runs them: each in its own process, from an
unrelated working directory, on ``missions/small.json`` (simlink in lockstep), and print what
they promise."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def _run(script: str, *args: str | Path, cwd: Path) -> str:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_every_example_is_run_here():
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == [
        "fly_sim.py", "plan_site.py", "read_flight.py"]


def test_plan_site_prints_the_plan_and_writes_the_outputs(tmp_path):
    out = _run("plan_site.py", ROOT / "missions" / "small.json", tmp_path / "out", cwd=tmp_path)
    assert re.search(r"^PlanResult\('small-yard', 5 POIs, path \d+\.\d m, \d+\.\d s, "
                     r"min clearance \d\.\d\d m, verified\)$", out, re.M), out
    order = re.search(r"^POI order: (.*) \(tour", out, re.M).group(1).split(" -> ")
    assert sorted(order) == ["P1", "P2", "P3", "P4", "P5"]
    assert re.search(r"speed at start / middle / end: 0\.00, \d+\.\d\d, 0\.00 m/s", out), out
    for name in ("report.json", "path.csv", "trajectory.csv", "mission.plan", "map.png"):
        assert (tmp_path / "out" / name).stat().st_size > 100, name


@pytest.mark.slow  # one lockstep flight of small.json: ~20 s on the loaded 2-core machine
def test_fly_sim_then_read_flight(tmp_path):
    out = _run("fly_sim.py", ROOT / "missions" / "small.json", tmp_path / "out", cwd=tmp_path)
    flown = out.splitlines()[0]
    assert flown.startswith("FlightReport('small-yard', offboard, completed:"), out
    assert "POIs 5/5" in flown
    assert len(re.findall(r"^  P\d: closest \d\.\d\d m of \d\.\d\d m -> covered$", out,
                          re.M)) == 5, out
    assert (tmp_path / "out" / "flight" / "flight.json").exists()

    fig = tmp_path / "profile.png"
    text = _run("read_flight.py", tmp_path / "out", fig, cwd=tmp_path)
    assert text.splitlines()[0] == flown  # the report read back is the one flown
    assert "outcome completed" in text and "phases: connect@0.0s" in text
    assert re.search(r"^figure .*profile\.png: \d+ axes$", text, re.M), text
    assert fig.read_bytes()[:4] == b"\x89PNG"
