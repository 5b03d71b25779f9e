"""``mission upload PLAN --connect URL [--start]``: upload a ``.plan`` over MAVLink and verify it.

Mission, fence and rally items (mission_type 0/1/2) are uploaded with the MAVLink mission
protocol, downloaded back and compared item by item; ``--start`` then arms the vehicle and sends
MAV_CMD_MISSION_START. Every item is checked before anything is sent
(:mod:`mission.fly.missioncheck`: a bad item is one error line naming the ``.plan`` field, exit 2);
what comes back is compared allowing PX4's own normalisations (:mod:`mission.fly.missioncompare`).
The URL is pymavlink's (``udpin:127.0.0.1:14550``, ``udpout:...``,
``tcp:...``). Before the mission, the vehicle parameters of ``mission.params`` beside PLAN (the
fence ceiling GF_MAX_VER_DIST and RTL_RETURN_ALT, written by ``mission plan``; ``--params FILE``
for another file, ``--no-params`` for none) are set by PARAM_SET and verified by PARAM_VALUE
(:mod:`mission.fly.vehicleparams`): a vehicle that refuses one is an error naming it, and nothing
of the mission is sent. ``--check`` reads and validates PLAN (the same item checks) and prints
the items (and parameters) that would be uploaded, without a link (exit 0, or 2 with the file
and field of the first problem).
"""

from __future__ import annotations

import argparse
import logging
import sys
from dataclasses import replace
from pathlib import Path

from mission.core.errors import LinkError, MissionError
from mission.export.planfence import FenceLimits, plan_fence_problem
from mission.export.qgcplan import QgcPlan
from mission.export.siteparams import PARAMS_FILE
from mission.fly.mission_client import (
    ITEM_TIMEOUT_S,
    MAV_MISSION_NO_SPACE,
    RETRIES,
    TIMEOUT_S,
    MissionClient,
    MissionNackError,
)
from mission.fly.missioncheck import MissionItemError, check_plan
from mission.fly.vehicleparams import file_warnings, read_params, set_params
from mission.mavlink.link import open_link
from mission.mavlink.missionitem import MissionItem
from mission.mavlink.vocabulary import MavFrame

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "upload", help="upload a mission.plan to a vehicle over MAVLink and verify it",
        description="Upload PLAN's mission, fence and rally items with the MAVLink mission "
                    "protocol, download them back and compare; optionally arm and start.")
    p.add_argument("plan", metavar="PLAN", help="a QGroundControl .plan file")
    p.add_argument("--connect", metavar="URL",
                   help="pymavlink URL, e.g. udpin:127.0.0.1:14550 or udpout:127.0.0.1:14540 "
                        "(required unless --check)")
    p.add_argument("--check", action="store_true",
                   help="validate PLAN and print what would be uploaded; no link")
    p.add_argument("--start", action="store_true",
                   help="arm and start the mission (MAV_CMD_MISSION_START) after the upload")
    p.add_argument("--timeout-s", type=_positive, default=10.0, metavar="S",
                   help="wait this long for the vehicle's heartbeat (default 10)")
    p.add_argument("--retry-timeout-s", type=_positive, default=TIMEOUT_S, metavar="S",
                   help=f"protocol step timeout before a retry (default {TIMEOUT_S:g})")
    p.add_argument("--retries", type=int, default=RETRIES, metavar="N",
                   help=f"retries per protocol step (default {RETRIES})")
    p.add_argument("--no-fence", action="store_true", help="upload the mission items only")
    p.add_argument("--params", metavar="FILE",
                   help="vehicle parameters to set first (QGroundControl .params; default: "
                        "mission.params beside PLAN, if there)")
    p.add_argument("--no-params", action="store_true",
                   help="set no vehicle parameters (not the fence ceiling GF_MAX_VER_DIST nor "
                        "RTL_RETURN_ALT)")
    p.set_defaults(func=run)


def _positive(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0 < x < 3600:
        raise argparse.ArgumentTypeError(f"{text!r}: must be in (0, 3600) seconds")
    return x


def run(args: argparse.Namespace) -> int:
    if not args.check and not args.connect:
        raise MissionError("upload: --connect URL is required (or --check to validate only)")
    if args.check and args.start:
        raise MissionError("upload: --start needs a link (not with --check)")
    plan = QgcPlan.read(args.plan)
    plans = plan.items_by_type()
    if args.no_fence:
        plans = {0: plans[0]}
    try:  # every item, before the link is even opened
        check_plan(plans, where=plan.field_path)
    except MissionItemError as e:
        raise MissionItemError(f"{plan.source or args.plan}: {e}") from None
    params_file = _params_file(args)
    params = read_params(params_file) if params_file is not None else []
    # what PX4's feasibility check would refuse once it holds the plan (its fence: not with
    # --no-fence) and the parameters
    fenced = replace(plan, polygons=(), circles=()) if args.no_fence else plan
    problem = plan_fence_problem(fenced, FenceLimits.of(params))
    if problem is not None:
        raise MissionItemError(f"{plan.source or args.plan}: {problem}")
    if args.check:
        sys.stdout.write(check_report(Path(args.plan).name, plan, plans))
        if params:
            sys.stdout.write(f"  parameters ({params_file}): "
                             + ", ".join(f"{p.name} {p.value:g}" for p in params) + "\n")
        return 0
    conn = open_link(args.connect, heartbeat_timeout_s=args.timeout_s)
    try:
        client = MissionClient(conn, timeout_s=args.retry_timeout_s,
                               item_timeout_s=min(ITEM_TIMEOUT_S, args.retry_timeout_s),
                               retries=max(0, args.retries))
        if params:
            for w in file_warnings(params_file):
                print(f"{params_file}: {w}", file=sys.stderr)
            set_params(conn, params, timeout_s=3 * args.retry_timeout_s)
            print(f"set and verified {', '.join(f'{p.name} = {p.value:g}' for p in params)} "
                  f"({Path(params_file).name}) on system {client.target_system}")
        try:
            client.upload_and_verify(plans)
        except MissionNackError as e:
            if (e.mission_type, e.result) == (1, MAV_MISSION_NO_SPACE):
                raise LinkError(f"{e}: the vehicle has no room for {len(plans[1])} fence items "
                                "(PX4 SITL holds 64); --no-fence uploads the mission only "
                                "(the mission items went up already)") from None
            raise
        counts = ", ".join(f"{len(v)} {n}" for n, v in zip(("mission", "fence", "rally"),
                                                           plans.values(), strict=False))
        print(f"uploaded and verified {counts} items to system {client.target_system}")
        if args.start:
            client.start_mission()
            print("armed and started the mission")
    finally:
        conn.close()
    return 0


_TYPES = ("mission", "fence", "rally")


def _params_file(args: argparse.Namespace) -> Path | None:
    """The parameter file to set: ``--params``, else ``mission.params`` beside PLAN if there."""
    if args.no_params:
        if args.params:
            raise MissionError("upload: --params and --no-params: choose one")
        return None
    if args.params:
        return Path(args.params)
    beside = Path(args.plan).with_name(PARAMS_FILE)
    if beside.is_file():
        return beside
    if not args.check:
        log.info("no %s beside %s: no vehicle parameters set", PARAMS_FILE, args.plan)
    return None


def check_report(name: str, plan: QgcPlan, plans: dict[int, list[MissionItem]]) -> str:
    """What ``--check`` prints: counts, the home, then one line per item as it would be sent
    (MISSION_ITEM_INT: lat/lon as degrees * 1e7 shown in degrees, z in its frame)."""
    counts = ", ".join(f"{len(plans.get(t, []))} {n}" for t, n in enumerate(_TYPES))
    lat, lon, alt = plan.home_deg
    lines = [f"{name}: valid; would upload {counts} items (no link: --check)",
             f"  home {lat:.7f}, {lon:.7f}, {alt:.1f} m AMSL"]
    for t, items in plans.items():
        for it in items:
            pos = (f"lat {it.x * 1e-7:.7f} lon {it.y * 1e-7:.7f}" if it.frame != MavFrame.MISSION
                   else f"x {it.x} y {it.y}")
            lines.append(f"  {_TYPES[t]}[{it.seq}] cmd {it.command} frame {it.frame} "
                         f"p1..4 {it.param1:g} {it.param2:g} {it.param3:g} {it.param4:g} "
                         f"{pos} z {it.z:g}")
    return "\n".join(lines) + "\n"
