"""Helpers for tests of helper processes: is a process still running, and which of some pids
outlive a wait (those are killed, so a failing test leaves nothing behind)."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterable
from pathlib import Path


def alive(pid: int) -> bool:
    """Running (not gone, not a zombie waiting to be reaped)."""
    try:
        return ") Z " not in Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False


def left_after(pids: Iterable[int], timeout_s: float = 20.0) -> list[int]:
    """The ``pids`` still running after waiting up to ``timeout_s`` for them to end; each of those
    is then killed (SIGKILL)."""
    pids = list(pids)
    deadline = time.monotonic() + timeout_s
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = [p for p in pids if alive(p)]
    for p in left:
        os.kill(p, signal.SIGKILL)
    return left
