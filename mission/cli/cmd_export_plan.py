"""``mission export-plan DIR --scenario FILE``: write ``DIR/mission.plan`` from a plan directory.

The plan directory is what ``mission plan`` writes: ``path.csv`` (the verified dense path,
``s_m,x_m,y_m,z_m`` ENU) is required; ``trajectory.csv`` is used for the cruise speed when present.
The scenario file gives the origin, altitude, POIs and obstacles (``report.json`` only names it).
"""

from __future__ import annotations

import argparse
import logging
import warnings
from pathlib import Path

import numpy as np

from mission.core.errors import ScenarioError
from mission.export.planbuild import PlanOptions, export_plan
from mission.export.qgcplan import NAV_WAYPOINT
from mission.scenario.model import Scenario
from mission.scenario.ranges import MAX_COORD_M
from mission.timing.trajectory import Trajectory

MAX_PATH_CSV_BYTES = 512 * 1024 * 1024
"""Largest ``path.csv`` read (a 40 km path at 5 cm is about 25 MB)."""

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "export-plan", help="write a QGroundControl mission.plan from a plan directory",
        description="Thin DIR/path.csv into straight-leg waypoints that keep the safety "
                    "distance and write DIR/mission.plan (QGroundControl / MAVSDK format).")
    p.add_argument("dir", metavar="DIR", help="plan directory (written by 'mission plan')")
    p.add_argument("--scenario", required=True, metavar="FILE", help="the scenario JSON file")
    p.add_argument("--out", metavar="FILE", help="output file (default DIR/mission.plan)")
    p.add_argument("--no-roi", action="store_true", help="no DO_SET_ROI_LOCATION / ROI_NONE")
    p.add_argument("--no-photos", action="store_true", help="no IMAGE_START_CAPTURE")
    p.add_argument("--no-speed", action="store_true", help="no DO_CHANGE_SPEED")
    p.add_argument("--no-fence", action="store_true", help="empty geoFence")
    p.add_argument("--cruise-speed-m-s", type=float, metavar="V",
                   help="cruise speed (default: the trajectory's top speed)")
    p.set_defaults(func=run)


def read_path_csv(path: Path) -> np.ndarray:
    """(N, 2) ENU m from ``path.csv``; ScenarioError naming the file on a bad one."""
    if not path.is_file():
        raise ScenarioError.at(path.name, "", None, f"no such file: {path}")
    size = path.stat().st_size
    if size > MAX_PATH_CSV_BYTES:
        raise ScenarioError.at(path.name, "", None, f"{size / 2**20:.0f} MiB (limit "
                               f"{MAX_PATH_CSV_BYTES / 2**20:.0f} MiB)")
    try:
        with path.open(encoding="utf-8") as f, warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "input contained no data": checked below
            header = [h.strip() for h in f.readline().strip().split(",")]
            data = np.loadtxt(f, delimiter=",", ndmin=2)
    except (OSError, ValueError, UnicodeDecodeError) as e:
        raise ScenarioError.at(path.name, "", None,
                               f"cannot read {path}: {' '.join(str(e).split())}") from e
    if "x_m" not in header or "y_m" not in header:
        raise ScenarioError.at(path.name, "header", ",".join(header), "needs columns x_m, y_m")
    if data.shape[0] < 2 or data.shape[1] != len(header) or not np.isfinite(data).all():
        raise ScenarioError.at(path.name, "rows", data.shape, "need >= 2 finite rows, "
                               f"{len(header)} columns")
    xy = data[:, [header.index("x_m"), header.index("y_m")]]
    if np.abs(xy).max() > MAX_COORD_M:
        row = int(np.argmax(np.abs(xy).max(axis=1)))
        raise ScenarioError.at(path.name, f"line {row + 2}", tuple(xy[row]),
                               f"x_m, y_m must be within +-{MAX_COORD_M:g} m")
    return xy


def run(args: argparse.Namespace) -> int:
    d = Path(args.dir)
    if not d.is_dir():
        raise ScenarioError.at("", "DIR", str(d), "not a directory")
    sc = Scenario.from_file(args.scenario)
    xy = read_path_csv(d / "path.csv")
    traj = None
    if (d / "trajectory.csv").is_file() and args.cruise_speed_m_s is None:
        traj = Trajectory.from_csv(d / "trajectory.csv")
    opts = PlanOptions(roi=not args.no_roi, photos=not args.no_photos,
                       change_speed=not args.no_speed, fence=not args.no_fence,
                       cruise_speed_m_s=args.cruise_speed_m_s)
    ex = export_plan(sc, xy, traj, options=opts)
    out = Path(args.out) if args.out else d / "mission.plan"
    ex.plan.write(out)
    n_wp = sum(it.command == NAV_WAYPOINT for it in ex.plan.items)
    print(f"{out}: {len(ex.plan.items)} mission items ({n_wp} waypoints from "
          f"{len(xy)} path samples), least leg clearance {ex.route.min_leg_clearance_m:.2f} m, "
          f"fence {len(ex.plan.fence_items())} items")
    return 0
