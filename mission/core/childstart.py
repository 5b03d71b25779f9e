"""How a command starts its helper processes (the figure worker, the ordering kernel host).

On Linux a single-threaded command *forks* them: the child starts in about a millisecond with
numpy and our modules already imported, where a spawned child starts a new interpreter and
imports them again (~0.15 s of a core each, measured on the 2-core machine of bench/
plan_command.py), and the spawn start method also starts multiprocessing's resource tracker, a
third process. A forked child must not inherit another thread's held lock, so a process running
more than one thread (a test runner's, a library caller's) spawns, as does every other platform
(macOS frameworks are not fork-safe).

:func:`end_helper` is how a helper leaves once its last answer is written: ``os._exit``, without
the interpreter's teardown of numpy, numba or matplotlib (0.1-0.4 s of a core) that nobody
waits for.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import sys
import threading
from multiprocessing.context import BaseContext


def helper_context() -> BaseContext:
    """The multiprocessing context to start a helper process with: ``fork`` on Linux when this
    process runs a single thread, else ``spawn``."""
    if sys.platform.startswith("linux") and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def end_helper(code: int = 0) -> None:
    """End this helper process now (its answers are written: flushed pipes, joined feeders)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()
    os._exit(code)
