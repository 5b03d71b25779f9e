"""The ``mission`` command: argparse subcommands, our errors -> one line and exit code 2.

Each subcommand lives in its own ``mission/cli/cmd_<name>.py`` with ``register(subparsers)``,
which adds its parser and sets ``func`` (``func(args) -> int``). Add new ones to ``_COMMANDS``.
How a command ends (one line on error, exit codes, logging) is ``mission.core.clirun``;
everything but ``os`` and ``sys`` (loaded with the interpreter) is imported inside ``main``'s
``try`` so Ctrl-C while importing is a clean exit 130 too.

Imports are lazy: a command's module imports what the command needs (``plan`` needs numpy,
scipy and the planner; ``fly`` the MAVLink client), so ``build_parser(argv)`` imports only the
module of the command named in ``argv`` (``--version`` alone: none). ``mission --help``, no
command or an unknown one import every command module, so the help lists them all and
argparse's error names the choices.
"""

from __future__ import annotations

import os
import sys

_COMMANDS = {"order": "cmd_order", "plan": "cmd_plan", "fly": "cmd_fly",
             "export-plan": "cmd_export_plan", "upload": "cmd_upload"}
"""Command name -> its module in ``mission.cli`` (in the order ``--help`` lists them)."""
_LIVE = ("fly", "upload")
"""Commands that drive a vehicle: their warnings are printed as they happen."""
_NO_GC = ("plan",)
"""Commands the program runs without the cyclic garbage collector (``entry``)."""


def chosen_command(argv: list[str]) -> str | None:
    """The command ``argv`` names, or None (no command, an unknown one, or ``--help`` before it).

    The top-level options (``-h``, ``--version``, ``-v``) take no value, so the first word
    that is not an option is the command.
    """
    for word in argv:
        if word in ("-h", "--help"):
            return None
        if not word.startswith("-"):
            return word if word in _COMMANDS else None
    return None


def _to_register(argv: list[str] | None) -> tuple[str, ...]:
    """The commands whose modules ``build_parser(argv)`` imports."""
    if argv is None:
        return tuple(_COMMANDS)
    chosen = chosen_command(argv)
    if chosen is not None:
        return (chosen,)
    for word in argv:
        if word in ("-h", "--help") or not word.startswith("-"):
            break
        if word == "--version":
            return ()  # argparse prints the version and exits before it looks for a command
    return tuple(_COMMANDS)


def build_parser(argv: list[str] | None = None):  # -> argparse.ArgumentParser (lazy import)
    """The ``mission`` parser; with ``argv``, only the command it names is registered."""
    import argparse
    import importlib

    from mission.core.version import __version__

    parser = argparse.ArgumentParser(
        prog="mission",
        description="Plan, export and fly smooth coverage missions for PX4 quadrotors.")
    parser.add_argument("--version", action="version", version=f"smoothcover {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = _to_register(argv)
    for name, module in _COMMANDS.items():
        if name in chosen:
            importlib.import_module(f"mission.cli.{module}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        # Before numpy loads: BLAS threads only contend on a small machine (the planner's
        # vectors are mid-sized; a threaded norm measured 4.4 ms against 12 us single-threaded).
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        from mission.core.clirun import run
        from mission.core.errors import MissionError

        words = list(sys.argv[1:] if argv is None else argv)
        return run("mission", lambda: build_parser(words), argv, (MissionError,), live=_LIVE)
    except KeyboardInterrupt:
        print("mission: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """``main()`` as the program: exit with its code without the interpreter's teardown.

    When ``main`` returns, every output is written and closed and the helper processes are
    reaped; what is left is freeing numpy's and scipy's modules one by one (~0.1 s of a core,
    measured on a plan: bench/plan_command.py), which nobody needs. Standard streams are
    flushed first (a closed pipe on stdout then exits 120, as Python does).

    Before anything imports scipy or matplotlib, the program skips their import-time docstring
    work: scipy's notes (``mission.core.scipydocs``: 0.12-0.2 s of CPU on ``mission plan``) and
    matplotlib's property lists (``mission.core.mpldocs``: ~0.1 s of the figure worker's, which
    is forked from this process and inherits the hooks), and lets scipy's array-API layer take
    numpy's lazily loaded submodules when used (``mission.core.scipyclone``: 0.05-0.08 s);
    ``main()`` called as a library function leaves them all alone.

    ``mission plan`` runs without Python's cyclic garbage collector (:data:`_NO_GC`; its forked
    helpers inherit that): a plan is seconds of work whose memory is freed at the exit, and the
    collector's passes took 0.06-0.07 s of the main process's CPU, 0.06 s of the figure
    worker's and 0.01 s of its twin's on the substation (0.76 s and 0.15 s on large.json;
    timed with ``gc.callbacks``, 2026-12-21); the peak memory stays the same (252 / 110 MB main
    / helpers on the substation, 857 / 152 MB on large.json, with and without). What a plan
    computes does not depend on when cyclic garbage is freed. The long-running commands
    (``fly``, ``upload``) keep it.
    """
    try:
        from mission.core.mpldocs import skip_matplotlib_kwdoc
        from mission.core.scipyclone import clone_numpy_lazily
        from mission.core.scipydocs import skip_scipy_doc_notes

        skip_scipy_doc_notes()
        clone_numpy_lazily()
        skip_matplotlib_kwdoc()
        if chosen_command(sys.argv[1:]) in _NO_GC:
            import gc

            gc.disable()
    except KeyboardInterrupt:
        print("mission: interrupted", file=sys.stderr)
        os._exit(130)
    rc = main()
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        rc = rc or 120
    import contextlib

    with contextlib.suppress(OSError, ValueError):
        sys.stderr.flush()
    os._exit(rc)


if __name__ == "__main__":
    entry()
