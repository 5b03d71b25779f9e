"""Plan a site and look at what each stage produced.

    python examples/plan_site.py [SCENARIO.json] [OUT_DIR]

Plans ``missions/small.json`` (or SCENARIO), prints the plan in one line, the POI order, the
clearance and the timing, and with OUT_DIR writes the outputs (report.json, path.csv,
trajectory.csv, mission.plan, figures) there.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import mission

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    scenario_file = Path(argv[0]) if argv else HERE.parent / "missions" / "small.json"
    scenario = mission.Scenario.from_file(scenario_file)
    result = mission.plan(scenario)
    print(result)  # PlanResult('small-yard', 5 POIs, path 52.4 m, 24.7 s, ...)

    print("POI order:", " -> ".join(result.order.order_ids),
          f"(tour {result.order.tour_length_m:.1f} m)")
    ver = result.verification
    print(f"min clearance {ver.min_clearance_m:.2f} m to obstacle {ver.min_clearance_obstacle}"
          f" at ({ver.min_clearance_at_m[0]:.1f}, {ver.min_clearance_at_m[1]:.1f}) m ENU")
    traj = result.trajectory
    sample = traj.sample_many([0.0, traj.duration_s / 2, traj.duration_s])
    speed_m_s = np.linalg.norm(sample.vel_enu_m_s, axis=1)
    print(f"flight time {traj.duration_s:.1f} s; speed at start / middle / end: "
          + ", ".join(f"{v:.2f}" for v in speed_m_s) + " m/s")
    if len(argv) > 1:
        report = mission.write_outputs(result, argv[1])
        print(f"wrote {', '.join(report['files'])} into {argv[1]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
