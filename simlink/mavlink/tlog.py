"""The flight log of one ``simlink serve`` run (``--log DIR``).

Files (each written under a temporary name and renamed into place when the run ends, so a
reader never sees a half-written file):

- ``session.tlog``: every MAVLink packet in and out, written by
  :class:`mission.mavlink.tlog.TlogWriter` (the client's writer too), stamped with the run's
  start on the wall clock plus the simulated time since, so a ``--speed N`` log replays at the
  vehicle's pace, as ``mission fly --sim`` writes its log.
- ``states.csv``: the vehicle at the autopilot's control rate (NED about the scenario origin,
  simulation time): ``t_s,north_m,east_m,down_m,vn_m_s,ve_m_s,vd_m_s,roll_rad,pitch_rad,
  yaw_ned_rad,armed,mode,landed_state,battery_remaining``.
- ``events.json``: photos taken (position and time), failsafes, mode changes, status texts.
- ``outcome.json``: how the run ended (stopped / crashed and where), duration, counters.
"""

from __future__ import annotations

import contextlib
import json
import logging
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import IO

from mission.core.atomic import write_text_atomic
from mission.mavlink.tlog import TlogWriter
from simlink.errors import SimlinkError

log = logging.getLogger(__name__)

STATE_COLUMNS = ("t_s", "north_m", "east_m", "down_m", "vn_m_s", "ve_m_s", "vd_m_s",
                 "roll_rad", "pitch_rad", "yaw_ned_rad", "armed", "mode", "landed_state",
                 "battery_remaining")


class FlightLogError(SimlinkError, OSError):
    """The log directory cannot be written (names it)."""


class FlightLog:
    """Collects one run's packets, states and events; :meth:`close` puts the files in place."""

    def __init__(self, log_dir: str | Path, unix_time: Callable[[], float] = time.time):
        self.dir = Path(log_dir)
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise FlightLogError(f"--log = {str(self.dir)!r}: cannot create: {e.strerror}") from e
        self._unix_time = unix_time
        self._states_tmp = self.dir / ".states.csv.part"
        try:
            self._tlog: TlogWriter | None = TlogWriter(self.dir / "session.tlog",
                                                       tmp_name=".session.tlog.part")
            self._states: IO[str] | None = open(self._states_tmp, "w", encoding="utf-8")  # noqa: SIM115
        except OSError as e:
            raise FlightLogError(f"--log = {str(self.dir)!r}: cannot write: {e.strerror}") from e
        self._states.write(",".join(STATE_COLUMNS) + "\n")
        self.events: list[dict] = []
        self.packets_in = 0
        self.packets_out = 0

    def packet(self, raw: bytes) -> None:
        """Record one raw MAVLink packet (either direction) with the wall-clock time."""
        if self._tlog is None:
            return
        self._tlog.write(raw, self._unix_time())

    def state(self, row: tuple) -> None:
        """One ``states.csv`` row, values in :data:`STATE_COLUMNS` order."""
        if self._states is None:
            return
        self._states.write(",".join(_fmt(v) for v in row) + "\n")

    def event(self, kind: str, t_s: float, **fields: object) -> None:
        """A photo, failsafe, mode change or status text, at simulation time ``t_s``."""
        self.events.append({"kind": kind, "t_s": round(float(t_s), 4), **fields})

    def close(self, outcome: dict) -> None:
        """Finish the files: rename the streams into place, write events and outcome."""
        if self._tlog is not None:
            with contextlib.suppress(OSError):
                self._tlog.close()
        if self._states is not None:
            self._states.close()
            with contextlib.suppress(OSError):
                os.replace(self._states_tmp, self.dir / "states.csv")
        self._tlog = None
        self._states = None
        photos = [e for e in self.events if e["kind"] == "photo"]
        write_text_atomic(self.dir / "events.json", json.dumps(
            {"photos": photos, "events": self.events}, indent=1, default=str) + "\n")
        write_text_atomic(self.dir / "outcome.json",
                          json.dumps(outcome, indent=1, default=str) + "\n")
        log.info("flight log written to %s", self.dir)


def _fmt(v: object) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return f"{v:.4f}"
    return str(v)
