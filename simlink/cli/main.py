"""The ``simlink`` command: argparse subcommands, our errors -> one line and exit code 2.

Each subcommand lives in its own ``simlink/cmd_<name>.py`` with ``register(subparsers)``, which
adds its parser and sets ``func`` (``func(args) -> int``). Add new ones to ``_COMMANDS``. How a
command ends (one line on error, exit codes, logging) is ``mission.core.clirun``; everything but
``sys`` is imported inside ``main``'s ``try`` so Ctrl-C while importing is a clean exit 130 too.
"""

from __future__ import annotations

import sys

_COMMANDS: tuple[str, ...] = ("cmd_fly_trajectory", "cmd_serve")
_LIVE = ("serve",)
"""Commands that serve a link: their INFO and warning lines are printed as they happen."""


def build_parser():  # -> argparse.ArgumentParser (imported lazily)
    import argparse
    import importlib

    from simlink import __version__

    parser = argparse.ArgumentParser(
        prog="simlink",
        description="A simulated PX4 quadrotor: fly trajectories, or serve MAVLink to real "
                    "clients.")
    parser.add_argument("--version", action="version", version=f"simlink {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"simlink.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        import os

        # Before numpy loads: BLAS threads only contend on a small machine.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        from mission.core.clirun import run
        from mission.core.errors import MissionError
        from simlink.errors import SimlinkError

        return run("simlink", build_parser, argv, (SimlinkError, MissionError), live=_LIVE)
    except KeyboardInterrupt:
        print("simlink: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
