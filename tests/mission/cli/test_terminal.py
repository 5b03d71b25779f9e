"""The live line: only on a terminal, rewritten in place, cleared or kept."""

from __future__ import annotations

import io

from mission.cli.terminal import LiveLine


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_rewrites_in_place_and_pads_shorter_text():
    tty = Tty()
    line = LiveLine(tty)
    line.show("long text here")
    line.show("short")
    assert tty.getvalue() == "\rlong text here\rshort         "
    line.finish()
    assert tty.getvalue().endswith("\n")


def test_silent_in_pipes_and_when_disabled():
    pipe, tty = io.StringIO(), Tty()
    for line in (LiveLine(pipe), LiveLine(tty, enabled=False)):
        line.show("x")
        line.clear()
        line.finish()
    assert pipe.getvalue() == "" and tty.getvalue() == ""
