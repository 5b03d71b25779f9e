"""Plan a site and fly it on simlink, the built-in simulated PX4 quadrotor, then read the report.

    python examples/fly_sim.py [SCENARIO.json] [OUT_DIR]

simlink runs in this process in lockstep with the setpoint stream (as fast as the CPU allows;
``connect="udpin:127.0.0.1:14540"`` would fly PX4 SITL instead). The plan's outputs and
``flight/`` (flight.json, trajectory.png, states.png, session.tlog) go to OUT_DIR (default
``out/fly_sim``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mission

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    scenario_file = Path(argv[0]) if argv else HERE.parent / "missions" / "small.json"
    out = Path(argv[1]) if len(argv) > 1 else Path("out") / "fly_sim"
    report = mission.fly(scenario_file, out)  # a FlightReport, also out/flight/flight.json
    print(report)

    for poi_id, poi in report.coverage["pois"].items():
        print(f"  {poi_id}: closest {poi['closest_m']:.2f} m of {poi['radius_m']:.2f} m"
              f" -> {'covered' if poi['covered'] else 'MISSED'}")
    print(f"tracking RMSE {report.tracking_rmse_m:.3f} m, max tilt {report.max_tilt_deg:.1f} deg,"
          f" landed {report.landing['distance_to_end_m']:.2f} m from the end")
    print(f"report in {out / 'flight' / 'flight.json'}")
    return 0 if report.completed else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
