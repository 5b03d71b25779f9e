"""``simlink serve``: a simulated PX4 quadrotor on MAVLink/UDP until Ctrl-C.

The vehicle starts landed and disarmed at the scenario's start point; the NED frame's origin and
geodesy are the scenario origin's; the scenario's obstacles are checked for collisions. Without
``--connect`` / ``--listen`` it sends to 127.0.0.1:14540 like PX4 SITL's API link (where MAVSDK
and ``mission fly`` listen). For QGroundControl add ``--connect udpout:127.0.0.1:14550``.
"""

from __future__ import annotations

import argparse
import logging
import signal
import threading
from pathlib import Path

from simlink.errors import SimlinkError

log = logging.getLogger(__name__)

_DESCRIPTION = """\
A simulated PX4 quadrotor on MAVLink 2 / UDP, until Ctrl-C. It starts landed and disarmed at
the scenario's start point; latitude/longitude come from the scenario origin.

  MAVSDK / mission fly:  simlink serve --scenario missions/small.json          (sends to :14540)
  QGroundControl:        simlink serve --scenario S --connect udpout:127.0.0.1:14550
  pymavlink:             simlink serve --scenario S --listen udpin:127.0.0.1:14550
"""


class ServeArgumentError(SimlinkError, ValueError):
    """A ``simlink serve`` option is out of range (names the option and the value)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="serve a simulated PX4 vehicle over MAVLink/UDP",
                       description=_DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True, type=Path, help="scenario JSON (missions/*.json)")
    p.add_argument("--connect", action="append", default=[], metavar="URL",
                   help="send to a client, e.g. udpout:127.0.0.1:14540 (API link, ONBOARD "
                        "rates; to port 14550 or 18570: GCS link, NORMAL rates, as PX4; "
                        "repeatable)")
    p.add_argument("--listen", action="append", default=[], metavar="URL",
                   help="wait for clients, e.g. udpin:127.0.0.1:14550 (GCS link, NORMAL rates; "
                        "repeatable)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulation seconds per wall second; every rate and timeout scales "
                        "(default 1)")
    p.add_argument("--log", type=Path, default=None, metavar="DIR",
                   help="write session.tlog, states.csv, events.json, outcome.json there")
    p.add_argument("--drop", type=float, default=0.0, metavar="P",
                   help="drop this fraction of packets in each direction (fault injection)")
    p.add_argument("--delay-ms", type=float, default=0.0, metavar="D",
                   help="delay every packet by D wall milliseconds in each direction")
    p.add_argument("--seed", type=int, default=0, help="seed of --drop (default 0)")
    p.add_argument("--signing-key", type=Path, default=None, metavar="FILE",
                   help="require MAVLink 2 signing with this key (32 raw bytes, 64 hex "
                        "characters, or a passphrase); unsigned commands are dropped")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="stop after S simulation seconds (default: run until Ctrl-C)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # lazy, as in every command: the parser builds without the simulator (startup, and Ctrl-C
    # while importing is a clean exit 130: simlink.cli.main)
    from mission.scenario.model import Scenario
    from simlink.harness.serve import (
        NORMAL,
        ONBOARD,
        SPEED_RANGE,
        LinkSpec,
        ServeConfig,
        build_server,
    )
    from simlink.mavlink.codec import load_signing_key
    from simlink.mavlink.transport import Faults, parse_url

    lo, hi = SPEED_RANGE
    if not lo <= args.speed <= hi:
        raise ServeArgumentError(f"--speed = {args.speed:g}: must be in [{lo:g}, {hi:g}]")
    if args.duration is not None and not args.duration > 0:
        raise ServeArgumentError(f"--duration = {args.duration:g}: must be > 0")
    connect = args.connect or ([] if args.listen else ["udpout:127.0.0.1:14540"])
    for url in (*connect, *args.listen):
        parse_url(url)
    links = tuple([LinkSpec(u, gcs_profile(u, ONBOARD, NORMAL)) for u in connect]
                  + [LinkSpec(u, NORMAL) for u in args.listen])
    faults = Faults(drop=args.drop, delay_s=args.delay_ms / 1000.0, seed=args.seed)
    key = load_signing_key(args.signing_key) if args.signing_key else None
    scenario = Scenario.from_file(args.scenario)
    config = ServeConfig(links=links, speed=args.speed, faults=faults, signing_key=key,
                         log_dir=args.log)
    server = build_server(scenario, config)
    log.info("simlink: %s on %s at %gx (Ctrl-C to stop)", scenario.name,
             ", ".join(f"{s.url} [port {p}]" for s, p in zip(links, server.ports, strict=True)),
             args.speed)
    previous = None
    if threading.current_thread() is threading.main_thread():
        previous = signal.signal(signal.SIGTERM, lambda *_: server._stop.set())
    try:
        server.run(args.duration)
    except KeyboardInterrupt:
        log.info("simlink: interrupted, shutting down")
    finally:
        server.stop()
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    out = server.outcome()
    log.info("simlink: %s after %.1f s simulated (%.1f s wall), %d messages in%s",
             out["outcome"], out["sim_time_s"], out["wall_time_s"], out["messages_in"],
             f", log in {args.log}" if args.log else "")
    return 0


#: PX4 SITL's GCS link talks to 14550 and listens on 18570: a link on one of these ports is a
#: ground-station link (NORMAL rates), as PX4 configures it; any other ``--connect`` is ONBOARD.
GCS_PORTS = frozenset({14550, 18570})


def gcs_profile(url: str, onboard: str, normal: str) -> str:
    """``normal`` for a ``--connect`` URL on a PX4 GCS port (14550, 18570), else ``onboard``."""
    from simlink.mavlink.transport import parse_url  # lazy: see run

    return normal if parse_url(url).port in GCS_PORTS else onboard
