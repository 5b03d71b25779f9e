"""The bundled scenarios plan exactly as pinned: refactors must not change a plan.

``tests/data/plan_pins.json`` holds, per bundled scenario, the visiting order (exact), and the
tour length, verified path length, minimum clearance, flight duration and the smooth path's
control points (to ``RTOL``) that the planner produced when the file was written. A change that
moves any of them fails here, naming the scenario and the quantity.

Regenerate (only when a plan is meant to change, and say so in the commit)::

    PYTHONPATH=. python tests/mission/pipeline/test_plan_pins.py --write
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = next(p for p in Path(__file__).resolve().parents if (p / "pyproject.toml").exists())
PINS = ROOT / "tests" / "data" / "plan_pins.json"
SCENARIOS = ("small", "substation", "large")
RTOL = 1e-9  # relative; floats are stored with repr(), which round-trips exactly


def _plan_values(name: str) -> dict:
    from mission.pipeline.run import plan
    from mission.scenario.model import Scenario

    result = plan(Scenario.from_file(ROOT / "missions" / f"{name}.json"))
    ctrl = np.asarray(result.smooth.spline.control_points, dtype=float)
    return {
        "order_ids": list(result.order.order_ids),
        "node_path": [int(i) for i in result.order.node_path],
        "tour_length_m": float(result.order.tour_length_m),
        "path_length_m": float(result.verification.path_length_m),
        "min_clearance_m": float(result.verification.min_clearance_m),
        "duration_s": float(result.timing_summary.duration_s),
        "trajectory_end_s": float(result.trajectory.t_s[-1]),
        "n_plan_items": len(result.qgc_plan.items),
        "control_points_m": ctrl.tolist(),
    }


def _pins() -> dict:
    return json.loads(PINS.read_text())["scenarios"]


@pytest.mark.parametrize("name", SCENARIOS)
def test_bundled_scenario_plans_as_pinned(name: str) -> None:
    want = _pins()[name]
    got = _plan_values(name)
    assert got["order_ids"] == want["order_ids"], f"{name}: visiting order changed"
    assert got["node_path"] == want["node_path"], f"{name}: node path changed"
    assert got["n_plan_items"] == want["n_plan_items"], f"{name}: .plan item count changed"
    for key in ("tour_length_m", "path_length_m", "min_clearance_m", "duration_s",
                "trajectory_end_s"):
        assert got[key] == pytest.approx(want[key], rel=RTOL, abs=0.0), f"{name}: {key} changed"
    g = np.asarray(got["control_points_m"])
    w = np.asarray(want["control_points_m"])
    assert g.shape == w.shape, f"{name}: control point count {g.shape} != pinned {w.shape}"
    scale = float(np.max(np.abs(w)))
    np.testing.assert_allclose(g, w, rtol=RTOL, atol=RTOL * scale,
                               err_msg=f"{name}: control points changed")


def _write() -> None:
    data = {
        "note": "Written by tests/mission/pipeline/test_plan_pins.py --write from the planner "
                "at the time; regenerate only when a plan is meant to change.",
        "scenarios": {name: _plan_values(name) for name in SCENARIOS},
    }
    text = json.dumps(data, indent=1)
    # one control point per line: the file stays small enough to read a diff of
    text = re.sub(r"\[\s+(-?[0-9.e+-]+),\s+(-?[0-9.e+-]+)\s+\]", r"[\1, \2]", text)
    PINS.write_text(text + "\n")
    print(f"wrote {PINS}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: PYTHONPATH=. python tests/mission/pipeline/test_plan_pins.py --write")
    _write()
