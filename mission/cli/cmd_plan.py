"""``mission plan SCENARIO --out DIR``: plan a scenario end to end and write its outputs.

Writes ``report.json``, ``path.csv``, ``trajectory.csv``, ``mission.plan`` and the figures into
DIR atomically (a failed plan leaves no files). On a terminal the stages show as a live line on
stderr; a short summary goes to stdout (``--quiet``: nothing; ``--json``: the report).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import time
from pathlib import Path

from mission.cli.terminal import StageLine
from mission.core.atomic import check_replaceable
from mission.core.errors import MissionError
from mission.ordering.kernelhost import KernelHost, worth_a_host
from mission.pipeline.report import report_json
from mission.pipeline.run import (
    DEFAULT_RATE_HZ,
    RATE_HZ_RANGE,
    YAW_MODES,
    plan,
    write_outputs,
)
from mission.plots.figurejobs import FigureWorker
from mission.scenario.model import Scenario


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a smooth coverage trajectory and write its outputs",
        description="Plan SCENARIO end to end (order, smooth path, verification, timing) and "
                    "write report.json, path.csv, trajectory.csv, mission.plan and figures "
                    "into DIR. A failed plan writes nothing.")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario JSON file")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--quiet", action="store_true", help="print nothing on success")
    out.add_argument("--json", action="store_true", help="print report.json to stdout")
    p.add_argument("--yaw", choices=YAW_MODES, default="travel",
                   help="heading: along the direction of travel, or facing each POI in range "
                        "(default travel)")
    p.add_argument("--rate-hz", type=_rate_hz, default=DEFAULT_RATE_HZ, metavar="HZ",
                   help=f"trajectory.csv sample rate, {RATE_HZ_RANGE[0]:g} to "
                        f"{RATE_HZ_RANGE[1]:g} (default {DEFAULT_RATE_HZ:g})")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=run)


def _rate_hz(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    lo, hi = RATE_HZ_RANGE
    if not lo <= x <= hi:
        raise argparse.ArgumentTypeError(f"{text!r}: must be in [{lo:g}, {hi:g}] Hz")
    return x


def run(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    out = Path(args.out)
    check_replaceable(out, "report.json")  # before minutes of planning, not after
    if not getattr(args, "verbose", False):
        # the summary (or the JSON) says what the stages' INFO lines would; keep stderr for
        # the live progress line, warnings and errors
        logging.getLogger().setLevel(logging.WARNING)
    scenario = Scenario.from_file(args.scenario)
    live = StageLine(sys.stderr, enabled=not (args.quiet or args.json))
    # the figures are drawn in a second process while the stages run (mission.plots.figurejobs);
    # another loads the ordering kernels meanwhile and solves there (mission.ordering.kernelhost)
    with contextlib.ExitStack() as stack:
        # the worker first: forked after it, the host holds copies of the worker's queues
        # (harmless: the worker watches its parent, not its pipes), the worker none of the
        # host's pipe, whose end of file is how the host sees this process end
        worker = None if args.no_figures else stack.enter_context(FigureWorker(args.rate_hz))
        host = (stack.enter_context(KernelHost(solves=1))
                if worth_a_host(scenario.n_route_nodes, scenario.planner.solver) else None)
        try:
            result = plan(scenario, yaw=args.yaw, progress=live, stages=worker,
                          ordering_solve=None if host is None else host.solve_closed)
            try:
                report = write_outputs(result, out, rate_hz=args.rate_hz,
                                       figures=not args.no_figures, figure_worker=worker)
            except OSError as e:
                raise MissionError(f"--out {str(out)!r}: cannot write the outputs: {e}") from e
        finally:
            live.clear()
    wall_s = time.perf_counter() - t0
    if args.json:
        sys.stdout.write(report_json(report))
    elif not args.quiet:
        sys.stdout.write(summary(report, args.out, wall_s))
    return 0


def summary(report: dict, out_dir: str, wall_s: float) -> str:
    """A few lines for a person: what was planned, how good it is, where the files are."""
    sc = report["scenario"]
    lines = [f"{sc['name']}: {sc['n_pois']} POIs, {sc['n_obstacles']} obstacles "
             f"-> verified plan in {wall_s:.2f} s"]
    ratio = report.get("path_over_tour")
    lines.append(f"  path {report['path_length_m']:.1f} m (tour {report['tour_length_m']:.1f} m"
                 + (f", x{ratio:.3f}" if ratio is not None else "") + ")")
    clr = report["min_clearance_m"]
    if clr is None:
        lines.append("  clearance: no obstacles")
    else:
        x, y = report["min_clearance_at_m"]
        lines.append(f"  min clearance {clr:.2f} m (safety {report['safety_distance_m']:g} m) "
                     f"to {report['min_clearance_obstacle']} at ({x:.1f}, {y:.1f})")
    margin = report.get("coverage_margin_m")
    if margin is not None:
        lines.append(f"  all {len(report['coverage'])} POIs covered, least margin {margin:.2f} m")
    if report["order_changed"]:
        lines.append("  the order flown differs from the planned order")
    if "duration_s" in report:
        ach = report["achieved"]
        lines.append(f"  flight {report['duration_s']:.1f} s, max |v| "
                     f"{ach['max_speed_m_s']:.2f} m/s, |a| {ach['max_accel_m_s2']:.2f} m/s^2"
                     + (f", {report['duration_ratio']:.3f} x lower bound"
                        if report.get("duration_ratio") else ""))
        if not report.get("limits_ok", True):
            lines.append("  WARNING: vehicle limits exceeded: "
                         + "; ".join(report["limit_violations"]))
    times = report["stage_times_s"]
    slow = max(times, key=times.get) if times else None
    if slow is not None:
        lines.append(f"  slowest stage: {slow} {times[slow]:.2f} s")
    lines.append(f"  wrote {', '.join(report['files'])} to {out_dir}")
    for note in report.get("notes", []):
        lines.append(f"  note: {note}")
    return "\n".join(lines) + "\n"



