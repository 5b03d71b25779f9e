"""The ``mission`` command: argparse subcommands, our errors -> one line and exit code 2.

Each subcommand lives in its own ``mission/cmd_<name>.py`` with ``register(subparsers)``, which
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

from mission import __version__
from mission.errors import MissionError

_COMMANDS = ("cmd_order", "cmd_plan", "cmd_fly", "cmd_export_plan", "cmd_upload")

log = logging.getLogger(__name__)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="mission",
        description="Plan, export and fly smooth coverage missions for PX4 quadrotors.")
    parser.add_argument("--version", action="version", version=f"smoothcover {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"mission.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: usage errors exit 2 already, --help exits 0
        return int(e.code or 0)
    configure_logging(args.verbose)
    try:
        return int(args.func(args))
    except MissionError as e:
        print(f"mission: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("mission: interrupted", file=sys.stderr)
        return 130


def configure_logging(verbose: bool) -> None:
    """Only the CLI configures handlers; library code just logs."""
    logging.basicConfig(level=logging.DEBUG if verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    logging.getLogger("matplotlib").setLevel(logging.WARNING)


if __name__ == "__main__":
    sys.exit(main())
