"""Signals of the helper processes a command starts (the figure worker, the ordering kernel host).

A child started with SIGINT ignored inherits SIG_IGN across exec: Ctrl-C reaches the command
(exit 130, one line), never the child (which would print its own traceback).
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """SIGINT ignored while a child process is started inside the block (then restored)."""
    try:
        old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:   # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
