"""How our commands end: success, or exactly one line on stderr and an exit code.

``run(prog, build_parser, argv, ...)`` is the body of ``mission`` and ``simlink``'s ``main``:

- our errors (``MissionError``, ``SimlinkError``) -> ``prog: error: MESSAGE``, exit 2;
- Ctrl-C at any point (imports included: the callers import this module inside their ``try``)
  -> ``prog: interrupted``, exit 130;
- anything else -> ``prog: internal error: TYPE: MESSAGE (run with -v for the traceback)``,
  exit 70 (EX_SOFTWARE), so a bug never prints a traceback to a user but is not mistaken for a
  user error either; ``-v`` re-raises it.

Logging: INFO lines only with ``-v`` (and from the ``live`` commands). Warnings (our
``log.warning`` lines and Python's ``warnings``, e.g. numpy's RuntimeWarnings) are held while a
batch command runs and printed once it succeeded; on an error only the error line is printed.
Commands that drive a vehicle (``live``) print INFO and warnings as they happen.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import warnings
from collections.abc import Callable, Iterable

EXIT_USER_ERROR = 2
EXIT_INTERNAL_ERROR = 70
EXIT_INTERRUPTED = 130


class _Held(logging.Handler):
    """Keeps records until the command's outcome is known."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def run(prog: str, build_parser: Callable[[], argparse.ArgumentParser], argv: list[str] | None,
        errors: tuple[type[BaseException], ...], live: Iterable[str] = ()) -> int:
    """Parse ``argv``, run ``args.func(args)`` and turn every ending into an exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse: usage errors exit 2 already, --help exits 0
        return int(e.code or 0)
    verbose = bool(getattr(args, "verbose", False))
    is_live = getattr(args, "command", None) in set(live)
    held = None if verbose or is_live else _Held()
    handlers = _configure_logging(logging.DEBUG if verbose else
                                  logging.INFO if is_live else logging.WARNING, held)
    try:
        with warnings.catch_warnings():
            logging.captureWarnings(True)
            warnings.simplefilter("default")
            rc = int(args.func(args))
    except errors as e:
        _say(f"{prog}: error: {_one_line(e)}")
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        _say(f"{prog}: interrupted")
        return EXIT_INTERRUPTED
    except Exception as e:
        if verbose:
            raise
        _say(f"{prog}: internal error: {type(e).__name__}: {_one_line(e)} (run with -v for the "
             "traceback)")
        return EXIT_INTERNAL_ERROR
    finally:
        logging.captureWarnings(False)
        for h in handlers:
            logging.getLogger().removeHandler(h)
    if held is not None and held.records:
        fmt = logging.Formatter("%(levelname)s %(name)s: %(message)s")
        for r in held.records:
            sys.stderr.write(fmt.format(r) + "\n")
    return rc


def _configure_logging(level: int, held: _Held | None) -> list[logging.Handler]:
    """Only the CLI configures handlers; library code just logs."""
    root = logging.getLogger()
    root.setLevel(level)
    logging.getLogger("matplotlib").setLevel(logging.WARNING)
    if held is not None:
        root.addHandler(held)
        return [held]
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    root.addHandler(h)
    return [h]


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split()) or type(e).__name__
    return text if len(text) <= 2000 else text[:1997] + "..."


def _say(text: str) -> None:
    with contextlib.suppress(OSError, ValueError):
        print(text, file=sys.stderr, flush=True)
