"""QGroundControl's parameter file (``.params``): one vehicle parameter a line, read and written.

The format is what QGroundControl's Parameters > Tools > "Save to file" writes and "Load from
file" reads (``ParameterManager::writeParametersToStream`` / ``readParametersFromStream``)::

    # Vehicle-Id Component-Id Name Value Type
    1	1	GF_MAX_VER_DIST	30	9

Lines starting with ``#`` are comments; a parameter line is five **tab**-separated fields (QGC
splits on tabs only, and skips a line of any other length): the vehicle's MAVLink system id
(QGC refuses the whole file when it is not the connected vehicle's), the component id (1: the
autopilot), the name, the value, and the MAV_PARAM_TYPE (9 REAL32, 6 INT32: QGC skips a parameter
whose type differs from the vehicle's). The reader here also takes blanks between fields and
ignores the vehicle and component columns (the link's vehicle is the target).
"""

from __future__ import annotations

import math
import re
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mission.core.errors import MissionError
from mission.mavlink.vocabulary import MavComponent, MavParamType

REAL32 = int(MavParamType.REAL32)
INT32 = int(MavParamType.INT32)
_INT_TYPES = {int(t) for t in (MavParamType.UINT8, MavParamType.INT8, MavParamType.UINT16,
                                MavParamType.INT16, MavParamType.UINT32, MavParamType.INT32,
                                MavParamType.UINT64, MavParamType.INT64)}
#: the integer types PARAM_SET's 4-byte value carries bytewise, with their ranges (the 64-bit
#: types do not fit it)
_INT_RANGES = {int(MavParamType.UINT8): (0, 2**8 - 1), int(MavParamType.INT8): (-2**7, 2**7 - 1),
               int(MavParamType.UINT16): (0, 2**16 - 1),
               int(MavParamType.INT16): (-2**15, 2**15 - 1),
               int(MavParamType.UINT32): (0, 2**32 - 1),
               int(MavParamType.INT32): (-2**31, 2**31 - 1)}
_UNSIGNED = {int(MavParamType.UINT8), int(MavParamType.UINT16), int(MavParamType.UINT32)}
_FLOAT32_MAX = 3.4028234663852886e38
_NAME_RE = re.compile(r"^[A-Z0-9_]{1,16}$")
#: a number as QGroundControl writes and reads one (no "1_000", "0x10", "inf" or "nan")
_FLOAT_RE = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")
_INT_RE = re.compile(r"^[+-]?\d+$")
HEADER = "# Vehicle-Id\tComponent-Id\tName\tValue\tType"


class ParamsFileError(MissionError, ValueError):
    """A malformed ``.params`` file (names the file, line and value)."""


@dataclass(frozen=True)
class Param:
    """One parameter: ``name`` (<= 16 chars), ``value``, MAV_PARAM_TYPE ``ptype``."""

    name: str
    value: float
    ptype: int

    def wire_value(self) -> float:
        """The float sent in PARAM_SET (integers bytewise, as PX4 expects:
        MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE)."""
        if self.ptype in _INT_TYPES:
            code = "<I" if self.ptype in _UNSIGNED else "<i"
            return struct.unpack("<f", struct.pack(code, int(self.value)))[0]
        return float(self.value)

    def matches(self, wire: float) -> bool:
        """Whether a PARAM_VALUE's float is this parameter's value."""
        if self.ptype in _INT_TYPES:
            return struct.pack("<f", wire) == struct.pack("<f", self.wire_value())
        return math.isclose(wire, self.value, rel_tol=1e-6, abs_tol=1e-7)

    def decode(self, wire: float) -> float:
        """A PARAM_VALUE's float as this parameter's value (integers bytewise)."""
        if self.ptype in _INT_TYPES:
            code = "<I" if self.ptype in _UNSIGNED else "<i"
            return float(struct.unpack(code, struct.pack("<f", wire))[0])
        return float(wire)

    def value_text(self) -> str:
        """The value as the file writes it (integers without a point, floats round-trip)."""
        return str(int(self.value)) if self.ptype in _INT_TYPES else repr(float(self.value))


def params_text(params: Sequence[Param], comments: Sequence[str] = (), *, vehicle_id: int = 1,
                component_id: int = int(MavComponent.AUTOPILOT1)) -> str:
    """The file's text: ``comments`` as ``#`` lines, QGC's column header, one tab-separated line
    per parameter for system ``vehicle_id`` (QGroundControl loads it into that vehicle only)."""
    lines = [f"# {c}".rstrip() for c in comments]
    lines.append(HEADER)
    for p in params:
        if not _NAME_RE.match(p.name):
            raise ParamsFileError(f"parameter name {p.name!r}: expected up to 16 of A-Z 0-9 _")
        lines.append(f"{vehicle_id}\t{component_id}\t{p.name}\t{p.value_text()}\t{p.ptype}")
    return "\n".join(lines) + "\n"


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
        for col, what in ((0, "vehicle id"), (1, "component id")):
            if not (_INT_RE.match(f[col]) and 0 <= int(f[col]) <= 255):
                raise ParamsFileError(f"{p}:{i}: {what} = {f[col]!r}: expected an integer in "
                                      "[0, 255] (a MAVLink system / component id)")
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
        if ptype != REAL32 and ptype not in _INT_RANGES:
            raise ParamsFileError(f"{p}:{i}: {name} type = {ptype}: a 64-bit parameter does not "
                                  "fit PARAM_SET's 4-byte value")
        if not (_FLOAT_RE if ptype == REAL32 else _INT_RE).match(f[3]):
            raise ParamsFileError(f"{p}:{i}: {name} value = {f[3]!r}: not a number of type "
                                  f"{ptype}")
        value = float(f[3]) if ptype == REAL32 else int(f[3])
        if ptype == REAL32 and not abs(value) <= _FLOAT32_MAX:
            raise ParamsFileError(f"{p}:{i}: {name} value = {f[3]!r}: beyond float32 range "
                                  "(|value| <= 3.4e38)")
        if ptype != REAL32 and not _INT_RANGES[ptype][0] <= value <= _INT_RANGES[ptype][1]:
            lo, hi = _INT_RANGES[ptype]
            raise ParamsFileError(f"{p}:{i}: {name} value = {f[3]!r}: outside type {ptype}'s "
                                  f"range [{lo}, {hi}]")
        out.append(Param(name, float(value), ptype))
    if not out:
        raise ParamsFileError(f"{p}: no parameters in the file")
    return out


__all__ = ["HEADER", "INT32", "REAL32", "Param", "ParamsFileError", "params_text", "read_params"]
