"""Read a flight that was flown earlier and draw a figure of its plan.

    python examples/read_flight.py OUT_DIR [FIGURE.png [SCENARIO.json]]

OUT_DIR is what ``mission fly`` (or examples/fly_sim.py) wrote: ``flight/flight.json`` is read
back as a typed FlightReport, ``trajectory.csv`` as the planned Trajectory, and the plan's
speed profile is drawn as a matplotlib Figure (saved to FIGURE.png if given; SCENARIO is the
one flown, default missions/small.json).
"""

from __future__ import annotations

import sys
from pathlib import Path

import mission
from mission.plots.figures_timing import profile_figure
from mission.timing.trajectory import Trajectory

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    out = Path(argv[0])
    report = mission.FlightReport.read(out / "flight" / "flight.json")
    print(report)
    print(f"outcome {report.outcome} ({report.reason}); flown {report.flown_duration_s:.1f} s"
          f" of {report.planned_duration_s:.1f} s planned")
    phases = ", ".join(f"{p['phase']}@{p['t_s']:.1f}s" for p in report.phases)
    print(f"phases: {phases}")

    trajectory = Trajectory.from_csv(out / "trajectory.csv")
    print(f"planned trajectory: {len(trajectory.t_s)} samples, {trajectory.duration_s:.1f} s")
    if len(argv) > 1:
        scenario_file = Path(argv[2]) if len(argv) > 2 else HERE.parent / "missions" / "small.json"
        fig = profile_figure(trajectory, mission.Scenario.from_file(scenario_file))
        fig.savefig(argv[1])  # a matplotlib Figure: show it in a notebook, or save it
        print(f"figure {argv[1]}: {len(fig.axes)} axes")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
