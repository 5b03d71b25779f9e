"""The ``simlink`` command: argparse subcommands, our errors -> one line and exit code 2.

Each subcommand lives in its own ``simlink/cmd_<name>.py`` with ``register(subparsers)``, which
adds its parser and sets ``func`` (``func(args) -> int``). Add new ones to ``_COMMANDS``.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys

# Before numpy loads: BLAS threads only contend on a small machine (the planner's vectors are
# mid-sized; a threaded norm measured 4.4 ms against 12 us single-threaded under load).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from mission.errors import MissionError
from simlink import __version__
from simlink.errors import SimlinkError

_COMMANDS: tuple[str, ...] = ("cmd_fly_trajectory", "cmd_serve")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="simlink",
        description="A simulated PX4 quadrotor: fly trajectories, or serve MAVLink to real "
                    "clients.")
    parser.add_argument("--version", action="version", version=f"simlink {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"simlink.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:
        return int(e.code or 0)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        return int(args.func(args))
    except (SimlinkError, MissionError) as e:
        print(f"simlink: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("simlink: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
