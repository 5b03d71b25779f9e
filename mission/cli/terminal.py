"""One live progress line on a terminal (rewritten in place); silent in pipes, files and tests.

Library code reports progress through callbacks; only the CLI turns them into a ``LiveLine``.
"""

from __future__ import annotations

from typing import Any, TextIO


class LiveLine:
    """A line on ``stream`` that each ``show(text)`` rewrites; a no-op unless ``stream`` is a TTY.

    ``enabled`` False (``--quiet``, ``--json``) silences it on a terminal too.
    """

    def __init__(self, stream: TextIO, *, enabled: bool = True):
        self.stream = stream
        self.enabled = enabled and bool(getattr(stream, "isatty", lambda: False)())
        self._width = 0

    def show(self, text: str) -> None:
        if not self.enabled:
            return
        self.stream.write("\r" + text.ljust(self._width))
        self._width = max(self._width, len(text))
        self.stream.flush()

    def clear(self) -> None:
        """Erase the line (before a summary is printed in its place)."""
        if self.enabled and self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0

    def finish(self) -> None:
        """Keep the last line and move to the next one."""
        if self.enabled and self._width:
            self.stream.write("\n")
            self.stream.flush()
            self._width = 0


class StageLine:
    """Stage progress (``[3/7] ordering 42 %``) on a live line; ``enabled`` False silences it."""

    def __init__(self, stream: TextIO, *, enabled: bool = True):
        self.line = LiveLine(stream, enabled=enabled)

    def __call__(self, ev: Any) -> None:
        """Show ``ev``, a ``mission.pipeline.result.StageEvent``."""
        if ev.done:
            text = f"[{ev.index}/{ev.total}] {ev.stage} {ev.elapsed_s:.2f} s"
        elif ev.fraction is not None:
            text = f"[{ev.index}/{ev.total}] {ev.stage} {100 * ev.fraction:3.0f} %"
        else:
            text = f"[{ev.index}/{ev.total}] {ev.stage} ..."
        self.line.show(text)

    def clear(self) -> None:
        self.line.clear()
