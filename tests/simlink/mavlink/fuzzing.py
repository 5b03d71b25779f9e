"""Random and mutated MAVLink traffic for robustness tests (seeded, reproducible)."""

from __future__ import annotations

import math
import random
import struct

from pymavlink.dialects.v20 import common as m2

from simlink.mavlink.codec import Codec

_INT_RANGES = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767),
               "uint16_t": (0, 65535), "int32_t": (-2**31, 2**31 - 1),
               "uint32_t": (0, 2**32 - 1), "int64_t": (-2**63, 2**63 - 1),
               "uint64_t": (0, 2**64 - 1)}
_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, 1.0, -1.0, 1e38, -1e38, 21196.0,
           2**31 - 1.0, 3.4e38)
_PARAM_NAMES = (b"MIS_TAKEOFF_ALT", b"COM_OF_LOSS_T", b"NAV_ACC_RAD", b"MPC_XY_VEL_MAX",
                b"RTL_RETURN_ALT", b"COM_DISARM_LAND", b"", b"\xff\xfe", b"A" * 16)
_HANDLED = ("COMMAND_LONG", "COMMAND_INT", "SET_POSITION_TARGET_LOCAL_NED", "MISSION_COUNT",
            "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT",
            "MISSION_REQUEST", "MISSION_ACK", "MISSION_CLEAR_ALL", "MISSION_SET_CURRENT",
            "PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "SET_MODE", "HEARTBEAT")
#: Commands with random (but correctly framed) parameters. ARM_DISARM (400) and MISSION_START
#: (300, which arms) are left out: an armed vehicle obeying random commands may legitimately
#: crash, and the test must fly afterwards. They still arrive mutated and as random ids.
_KNOWN_COMMANDS = (22, 21, 20, 176, 512, 511, 510, 520, 519, 410, 224, 178, 192, 0, 65535)
_ARMING = (400, 300)


class Fuzzer:
    """Makes datagrams: random bytes, valid packets with random fields, bit-flipped packets."""

    def __init__(self, seed: int = 0):
        self.rng = random.Random(seed)
        self.codec = Codec(255, 190)
        self.classes = sorted(m2.mavlink_map.values(), key=lambda c: c.id)
        self.handled = [c for c in self.classes if c.msgname in _HANDLED]

    def _value(self, ftype: str, length: int, name: str):
        r = self.rng
        if ftype == "char":
            if name == "param_id" and r.random() < 0.7:
                return r.choice(_PARAM_NAMES)
            return bytes(r.randrange(256) for _ in range(r.randrange(length + 1 or 2)))
        if length:
            return [self._value(ftype, 0, name) for _ in range(length)]
        if ftype in ("float", "double"):
            return r.choice(_FLOATS) if r.random() < 0.4 else r.gauss(0, 10 ** r.randrange(6))
        lo, hi = _INT_RANGES[ftype]
        if name == "target_system":
            return 1 if r.random() < 0.8 else r.randint(lo, hi)
        if name == "target_component":
            return r.choice((0, 1, 1, 190, r.randint(lo, hi)))
        if name == "command":
            if r.random() < 0.7:
                return r.choice(_KNOWN_COMMANDS)
            c = r.randint(lo, hi)
            return 0 if c in _ARMING else c
        if name in ("seq", "count"):
            return r.randrange(0, 8) if r.random() < 0.7 else r.randint(lo, hi)
        if name == "mission_type":
            return r.choice((0, 1, 2, 255, r.randint(lo, hi)))
        return r.choice((lo, hi, 0, 1)) if r.random() < 0.3 else r.randint(lo, hi)

    def valid(self) -> bytes:
        """A correctly framed packet (CRC ok) with random field values."""
        r = self.rng
        cls = r.choice(self.handled) if r.random() < 0.8 else r.choice(self.classes)
        lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
        args = [self._value(t, lengths[n], n) for n, t in zip(cls.fieldnames, cls.fieldtypes,
                                                               strict=True)]
        try:
            msg = cls(*args)
            return self.codec.encode(msg)
        except (struct.error, TypeError, ValueError, OverflowError):
            return self.random_bytes()

    def random_bytes(self) -> bytes:
        r = self.rng
        data = bytearray(r.randbytes(r.randrange(1, 300)))
        if r.random() < 0.5:
            data[0] = 0xFD  # looks like MAVLink 2
        return bytes(data)

    def mutated(self, base: bytes | None = None) -> bytes:
        data = bytearray(self.valid() if base is None else base)
        r = self.rng
        for _ in range(r.randrange(1, 4)):
            op = r.random()
            if op < 0.5 and data:
                i = r.randrange(len(data))
                data[i] ^= 1 << r.randrange(8)
            elif op < 0.75:
                data = data[:r.randrange(len(data) + 1)]
            else:
                data += r.randbytes(r.randrange(1, 20))
        return bytes(data)

    def stream(self, n: int, pool_size: int = 12_000):
        """``n`` datagrams: a pool of valid random-field packets sent as they are (20 %),
        mutated (50 %), random bytes (20 %) and several packets per datagram (10 %)."""
        r = self.rng
        pool = [self.valid() for _ in range(pool_size)]
        for i in range(n):
            p = r.random()
            if p < 0.2:
                yield pool[i % pool_size]
            elif p < 0.7:
                yield self.mutated(r.choice(pool))
            elif p < 0.9:
                yield self.random_bytes()
            else:
                yield b"".join(r.choice(pool) for _ in range(r.randrange(2, 5)))

    def datagram(self) -> bytes:
        p = self.rng.random()
        if p < 0.4:
            return self.valid()
        if p < 0.75:
            return self.mutated()
        if p < 0.9:
            return self.random_bytes()
        return b"".join(self.valid() for _ in range(self.rng.randrange(2, 6)))
