"""The tlog writer: every MAVLink packet of a session in pymavlink's telemetry-log format.

A tlog is a sequence of records, each an 8-byte big-endian timestamp (microseconds since the
Unix epoch) followed by the raw MAVLink packet: the format QGroundControl, MAVExplorer and
pymavlink's ``mavutil.mavlink_connection("x.tlog")`` replay. The file is written under a
temporary name beside ``path`` and renamed into place by :meth:`TlogWriter.close`, so a reader
never sees a half-written log. The flight client (``mission fly``) and simlink's ``serve --log``
both write through it.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import BinaryIO


class TlogWriter:
    """pymavlink tlog: ``>Q`` microseconds since the Unix epoch, then the raw MAVLink packet.

    Parameters
    ----------
    path : the final file (its folder is created).
    tmp_name : the temporary file's name in the same folder (default ``.<name>.tmp``).

    Raises
    ------
    OSError
        If the folder or the temporary file cannot be created.
    """

    def __init__(self, path: str | Path, tmp_name: str | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.with_name(tmp_name or f".{self.path.name}.tmp")
        self._f: BinaryIO | None = open(self._tmp, "wb")  # noqa: SIM115 - closed in close()
        self.count = 0

    def write(self, raw: bytes, unix_s: float) -> None:
        """One packet received or sent at ``unix_s`` (seconds since the Unix epoch)."""
        if self._f is not None:
            self._f.write(struct.pack(">Q", int(unix_s * 1e6)) + bytes(raw))
            self.count += 1

    def close(self, keep: bool = True) -> None:
        """Rename the log into place (``keep``) or delete it; later writes are ignored."""
        if self._f is None:
            return
        self._f.close()
        self._f = None
        if keep:
            os.replace(self._tmp, self.path)
        else:
            self._tmp.unlink(missing_ok=True)


__all__ = ["TlogWriter"]
