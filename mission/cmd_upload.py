"""``mission upload PLAN --connect URL [--start]``: upload a ``.plan`` over MAVLink and verify it.

Mission, fence and rally items (mission_type 0/1/2) are uploaded with the MAVLink mission
protocol, downloaded back and compared item by item; ``--start`` then arms the vehicle and sends
MAV_CMD_MISSION_START. Every item is checked before anything is sent
(:mod:`mission.missioncheck`: a bad item is one error line naming the ``.plan`` field, exit 2);
what comes back is compared allowing PX4's own normalisations (:mod:`mission.missioncompare`).
The URL is pymavlink's (``udpin:127.0.0.1:14550``, ``udpout:...``,
``tcp:...``).
"""

from __future__ import annotations

import argparse
import logging

from mission.errors import LinkError
from mission.link import open_link
from mission.mission_client import (
    ITEM_TIMEOUT_S,
    MAV_MISSION_NO_SPACE,
    RETRIES,
    TIMEOUT_S,
    MissionClient,
    MissionNackError,
)
from mission.missioncheck import MissionItemError, check_plan
from mission.qgcplan import QgcPlan

log = logging.getLogger(__name__)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "upload", help="upload a mission.plan to a vehicle over MAVLink and verify it",
        description="Upload PLAN's mission, fence and rally items with the MAVLink mission "
                    "protocol, download them back and compare; optionally arm and start.")
    p.add_argument("plan", metavar="PLAN", help="a QGroundControl .plan file")
    p.add_argument("--connect", required=True, metavar="URL",
                   help="pymavlink URL, e.g. udpin:127.0.0.1:14550 or udpout:127.0.0.1:14540")
    p.add_argument("--start", action="store_true",
                   help="arm and start the mission (MAV_CMD_MISSION_START) after the upload")
    p.add_argument("--timeout-s", type=_positive, default=10.0, metavar="S",
                   help="wait this long for the vehicle's heartbeat (default 10)")
    p.add_argument("--retry-timeout-s", type=_positive, default=TIMEOUT_S, metavar="S",
                   help=f"protocol step timeout before a retry (default {TIMEOUT_S:g})")
    p.add_argument("--retries", type=int, default=RETRIES, metavar="N",
                   help=f"retries per protocol step (default {RETRIES})")
    p.add_argument("--no-fence", action="store_true", help="upload the mission items only")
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
    plan = QgcPlan.read(args.plan)
    plans = plan.items_by_type()
    if args.no_fence:
        plans = {0: plans[0]}
    try:  # every item, before the link is even opened
        check_plan(plans, where=plan.field_path)
    except MissionItemError as e:
        raise MissionItemError(f"{plan.source or args.plan}: {e}") from None
    conn = open_link(args.connect, heartbeat_timeout_s=args.timeout_s)
    try:
        client = MissionClient(conn, timeout_s=args.retry_timeout_s,
                               item_timeout_s=min(ITEM_TIMEOUT_S, args.retry_timeout_s),
                               retries=max(0, args.retries))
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
