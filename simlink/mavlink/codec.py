"""MAVLink 2 encode/decode around pymavlink's generated ``common`` dialect, with optional signing.

One :class:`Codec` per link: it keeps that link's parser buffer, outgoing sequence number and
signing stream. Decoding never raises: malformed bytes, bad CRCs, unknown message ids and (when
signing is required) unsigned or badly signed packets are counted and dropped, as PX4 does with
``MAV_SIGN_CFG`` = 2 (RADIO_STATUS, ADSB_VEHICLE and COLLISION are still accepted unsigned).

Signing (MAVLink devguide ``guide/message_signing.md``): 32-byte secret key, outgoing packets
signed with a 48-bit timestamp in 10 µs units since 2015-01-01 UTC.
"""

from __future__ import annotations

import hashlib
import logging
import time
from collections.abc import Callable
from pathlib import Path

from pymavlink.dialects.v20 import common as mavlink2

from simlink.errors import SimlinkError

log = logging.getLogger(__name__)

#: The generated dialect module (enums ``mavlink2.MAV_CMD_*``, message classes).
dialect = mavlink2

_SIGNING_EPOCH_UNIX_S = 1420070400
_UNSIGNED_ALLOWED = frozenset({
    mavlink2.MAVLINK_MSG_ID_RADIO_STATUS,
    mavlink2.MAVLINK_MSG_ID_ADSB_VEHICLE,
    mavlink2.MAVLINK_MSG_ID_COLLISION,
})


class SigningKeyError(SimlinkError, ValueError):
    """A signing key file is missing or malformed (names the file)."""


def load_signing_key(path: str | Path) -> bytes:
    """Read a 32-byte MAVLink signing key from ``path``.

    Accepted contents: exactly 32 raw bytes; 64 hexadecimal characters; or any other non-empty
    text, taken as a passphrase whose SHA-256 is the key (MAVProxy's ``signing setup``
    convention). Surrounding whitespace of text files is ignored.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise SigningKeyError(f"--signing-key = {str(p)!r}: cannot read: {e.strerror}") from e
    if len(raw) == 32:
        return raw
    try:
        text = raw.decode("utf-8").strip()
    except UnicodeDecodeError as e:
        raise SigningKeyError(f"--signing-key = {str(p)!r}: {len(raw)} binary bytes: expected 32 "
                              "raw bytes, 64 hex characters or a text passphrase") from e
    if not text:
        raise SigningKeyError(f"--signing-key = {str(p)!r}: file is empty")
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode("utf-8")).digest()


def signing_timestamp_now(unix_s: float | None = None) -> int:
    """MAVLink signing timestamp (10 µs units since 2015-01-01 UTC) for a unix time."""
    t = time.time() if unix_s is None else unix_s
    return int((t - _SIGNING_EPOCH_UNIX_S) * 1e5)


class Codec:
    """MAVLink 2 framing for one link, as system ``sysid`` / component ``compid``.

    Parameters
    ----------
    sysid, compid : int
        Our identity (PX4: 1 / 1).
    signing_key : bytes, optional
        32-byte key: sign every outgoing packet and drop unsigned incoming ones.
    link_id : int
        Signing link id of this link (0..255).
    """

    def __init__(self, sysid: int = 1, compid: int = 1, *, signing_key: bytes | None = None,
                 link_id: int = 0, unix_time: Callable[[], float] = time.time):
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.sysid = sysid
        self.compid = compid
        self.bad_packets = 0
        self.rejected_unsigned = 0
        self.decoded = 0
        self.signing = signing_key is not None
        if signing_key is not None:
            if len(signing_key) != 32:
                raise SigningKeyError(f"signing key has {len(signing_key)} bytes: expected 32")
            s = self.mav.signing
            s.secret_key = bytes(signing_key)
            s.sign_outgoing = True
            s.link_id = link_id & 0xFF
            s.timestamp = signing_timestamp_now(unix_time())
            s.allow_unsigned_callback = self._allow_unsigned

    def _allow_unsigned(self, _mav: object, msg_id: int) -> bool:
        if msg_id in _UNSIGNED_ALLOWED:
            return True
        self.rejected_unsigned += 1
        return False

    def decode(self, data: bytes) -> list[mavlink2.MAVLink_message]:
        """All complete, valid messages in one UDP datagram ``data``.

        Each datagram is parsed on its own (a truncated or garbage datagram cannot swallow the
        start of the next one). Never raises; invalid input is counted in ``bad_packets`` /
        ``rejected_unsigned``.
        """
        out: list[mavlink2.MAVLink_message] = []
        self._reset_parser()
        try:
            msgs = self.mav.parse_buffer(data) or []
        except Exception as e:  # noqa: BLE001 - a parser bug must not kill the vehicle
            self.bad_packets += 1
            log.debug("parser raised %s: %s; buffer reset", type(e).__name__, e)
            self._reset_parser()
            return out
        for m in msgs:
            if m.get_type() == "BAD_DATA":
                self.bad_packets += 1
                continue
            self.decoded += 1
            out.append(m)
        return out

    def _reset_parser(self) -> None:
        mav = self.mav
        try:
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
            mav.have_prefix_error = False
        except AttributeError:  # pragma: no cover - pymavlink internals changed
            pass

    def encode(self, msg: mavlink2.MAVLink_message) -> bytes:
        """Frame ``msg`` as MAVLink 2 from (sysid, compid), signed if a key is set."""
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        return buf
