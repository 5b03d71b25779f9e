"""A vehicle profile: autopilot parameters in QGroundControl's ``.params`` format, uploaded.

File format (what QGroundControl's "Save to file" writes, one parameter a line, tab or blank
separated; ``#`` starts a comment)::

    # Vehicle-Id Component-Id Name Value Type
    1	1	MPC_XY_P	1.8	9

Type is MAV_PARAM_TYPE: 9 REAL32, 6 INT32 (1-8: the other integer types). The vehicle and
component columns are ignored (the link's vehicle is the target). Upload is PARAM_SET, then the
vehicle's PARAM_VALUE echo must match, resent up to three times (MAVLink parameter protocol).
PX4 encodes integer parameters bytewise in the float field (MAV_PROTOCOL_CAPABILITY_PARAM_
ENCODE_BYTEWISE); this module does the same.
"""

from __future__ import annotations

import logging
import math
import re
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mission.core.errors import LinkError, MissionError
from mission.mavlink.vocabulary import MavParamType

if TYPE_CHECKING:
    from mission.fly.vehicle import VehicleLink
    from mission.mavlink.flightclock import Clock

log = logging.getLogger(__name__)

REAL32 = int(MavParamType.REAL32)
_INT_TYPES = {int(t) for t in (MavParamType.UINT8, MavParamType.INT8, MavParamType.UINT16,
                                MavParamType.INT16, MavParamType.UINT32, MavParamType.INT32,
                                MavParamType.UINT64, MavParamType.INT64)}
_NAME_RE = re.compile(r"^[A-Z0-9_]{1,16}$")


class ParamsFileError(MissionError, ValueError):
    """A malformed ``.params`` file (names the file, line and value)."""


@dataclass(frozen=True)
class Param:
    """One parameter: ``name`` (<= 16 chars), ``value``, MAV_PARAM_TYPE ``ptype``."""

    name: str
    value: float
    ptype: int

    def wire_value(self) -> float:
        """The float sent in PARAM_SET (integers bytewise, as PX4 expects)."""
        if self.ptype in _INT_TYPES:
            return struct.unpack("<f", struct.pack("<i", int(self.value)))[0]
        return float(self.value)

    def matches(self, wire: float) -> bool:
        if self.ptype in _INT_TYPES:
            return struct.pack("<f", wire) == struct.pack("<f", self.wire_value())
        return math.isclose(wire, self.value, rel_tol=1e-6, abs_tol=1e-7)


def read_params(path: str | Path) -> list[Param]:
    """Parse a QGroundControl ``.params`` file; ParamsFileError naming file, line and value."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ParamsFileError(f"{p}: cannot read the vehicle parameters file: {e}") from e
    out: list[Param] = []
    for i, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        f = line.split()
        if len(f) != 5:
            raise ParamsFileError(f"{p}:{i}: expected 5 fields 'vehicle component NAME value "
                                  f"type', got {len(f)}: {line!r}")
        name = f[2]
        if not _NAME_RE.match(name):
            raise ParamsFileError(f"{p}:{i}: parameter name {name!r}: expected up to 16 of "
                                  "A-Z 0-9 _")
        try:
            ptype = int(f[4])
        except ValueError:
            raise ParamsFileError(f"{p}:{i}: {name} type = {f[4]!r}: expected an integer "
                                  "MAV_PARAM_TYPE (9 REAL32, 6 INT32)") from None
        if ptype != REAL32 and ptype not in _INT_TYPES:
            raise ParamsFileError(f"{p}:{i}: {name} type = {ptype}: expected 1-9 "
                                  "(9 REAL32, 6 INT32)")
        try:
            value = float(f[3]) if ptype == REAL32 else int(f[3])
        except ValueError:
            raise ParamsFileError(f"{p}:{i}: {name} value = {f[3]!r}: not a number of type "
                                  f"{ptype}") from None
        if not math.isfinite(value):
            raise ParamsFileError(f"{p}:{i}: {name} value = {f[3]!r}: must be finite")
        out.append(Param(name, float(value), ptype))
    if not out:
        raise ParamsFileError(f"{p}: no parameters in the file")
    return out


def upload_params(link: VehicleLink, clock: Clock, params: list[Param], timeout_s: float = 3.0
                  ) -> None:
    """PARAM_SET every parameter and wait for the vehicle's matching PARAM_VALUE (three tries
    of ``timeout_s / 3`` each); LinkError naming the parameter when the vehicle does not take
    it (unknown name, or out of range and clamped)."""
    for prm in params:
        ok = False
        for _try in range(3):
            link.param_values.pop(prm.name, None)
            link.conn.mav.param_set_send(link.target_system, link.target_component,
                                         prm.name.encode(), prm.wire_value(), prm.ptype)
            t = clock.now_s()
            end = t + timeout_s / 3
            while t < end and prm.name not in link.param_values:
                clock.sleep_until(t + 0.02)
                t = clock.now_s()
                link.pump(t)
            got = link.param_values.get(prm.name)
            if got is not None:
                if not prm.matches(got):
                    raise LinkError(f"vehicle parameter {prm.name}: set {prm.value:g}, the "
                                    f"vehicle keeps {got:g}")
                ok = True
                break
        if not ok:
            raise LinkError(f"vehicle parameter {prm.name}: no PARAM_VALUE answer (unknown "
                            "to this vehicle?)")
        log.info("vehicle parameter %s = %g", prm.name, prm.value)


__all__ = ["Param", "ParamsFileError", "read_params", "upload_params"]
