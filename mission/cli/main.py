"""The ``mission`` command: argparse subcommands, our errors -> one line and exit code 2.

Each subcommand lives in its own ``mission/cmd_<name>.py`` with ``register(subparsers)``, which
adds its parser and sets ``func`` (``func(args) -> int``). Add new ones to ``_COMMANDS``. How a
command ends (one line on error, exit codes, logging) is ``mission.core.clirun``; everything but
``sys`` is imported inside ``main``'s ``try`` so Ctrl-C while importing is a clean exit 130 too.
"""

from __future__ import annotations

import sys

_COMMANDS = ("cmd_order", "cmd_plan", "cmd_fly", "cmd_export_plan", "cmd_upload")
_LIVE = ("fly", "upload")
"""Commands that drive a vehicle: their warnings are printed as they happen."""


def build_parser():  # -> argparse.ArgumentParser (imported lazily)
    import argparse
    import importlib

    from mission.core.version import __version__

    parser = argparse.ArgumentParser(
        prog="mission",
        description="Plan, export and fly smooth coverage missions for PX4 quadrotors.")
    parser.add_argument("--version", action="version", version=f"smoothcover {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"mission.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        import os

        # Before numpy loads: BLAS threads only contend on a small machine (the planner's
        # vectors are mid-sized; a threaded norm measured 4.4 ms against 12 us single-threaded).
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        from mission.core.clirun import run
        from mission.core.errors import MissionError

        return run("mission", build_parser, argv, (MissionError,), live=_LIVE)
    except KeyboardInterrupt:
        print("mission: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
