"""MAVLink FTP (FILE_TRANSFER_PROTOCOL, 110): clean answers for a vehicle without files.

simlink has no file system to serve, but a client that gets no answer waits for its FTP timeout
(MAVProxy about 11 s at connect, trying ``@PARAM/param.pck``). PX4 answers every request at
once; measured on PX4 SITL v1.18-dev (pymavlink, GCS link):

=============================== ===================================================
request (opcode)                PX4's answer
=============================== ===================================================
None 0, ResetSessions 2         ACK (128), size 0
OpenFileRO 4 (missing file,     NAK (129), size 1, error FileNotFound 10
``@PARAM/param.pck``,
``@MAV_COMP_ID_AUTOPILOT1/...``)
CalcFileCRC32 14 (missing file) NAK FileNotFound 10
ListDirectory 3 ``/``           ACK with PX4's root listing (``@ROMFS``: FileNotFound)
TerminateSession 1 (no session) NAK InvalidSession 4
an unknown opcode (99)          NAK UnknownCommand 7
=============================== ===================================================

Every reply has seq = request seq + 1, the request's session, ``req_opcode`` = the request's
opcode, and goes to the sender (target_network 0). simlink answers the same, with an empty file
system: every path is FileNotFound, ListDirectory answers EOF 6 (an empty directory; PX4 lists
its own files), reads and writes without an open session InvalidSession 4, creating files Fail 1.
So MAVProxy and MAVSDK fall back to the plain parameter / mission protocols at once.
"""

from __future__ import annotations

import logging
import struct

from pymavlink.dialects.v20 import common as mavlink2

from simlink.mavlink.routing import Outbox

log = logging.getLogger(__name__)

HEADER = struct.Struct("<HBBBBBBI")   # seq, session, opcode, size, req_opcode, burst, pad, offset
PAYLOAD_LEN = 251
ACK, NAK = 128, 129
# opcodes
NONE, TERMINATE, RESET, LIST_DIR, OPEN_RO, READ, CREATE, WRITE, REMOVE, MKDIR, RMDIR, OPEN_WO, \
    TRUNCATE, RENAME, CRC32, BURST_READ = range(16)
# NAK error codes
ERR_FAIL, ERR_INVALID_SESSION, ERR_EOF, ERR_UNKNOWN_COMMAND, ERR_FILE_NOT_FOUND = 1, 4, 6, 7, 10

_ANSWERS: dict[int, int | None] = {   # opcode -> NAK error (None: ACK)
    NONE: None, RESET: None, TERMINATE: ERR_INVALID_SESSION, LIST_DIR: ERR_EOF,
    OPEN_RO: ERR_FILE_NOT_FOUND, CRC32: ERR_FILE_NOT_FOUND, REMOVE: ERR_FILE_NOT_FOUND,
    RMDIR: ERR_FILE_NOT_FOUND, TRUNCATE: ERR_FILE_NOT_FOUND, RENAME: ERR_FILE_NOT_FOUND,
    READ: ERR_INVALID_SESSION, BURST_READ: ERR_INVALID_SESSION, WRITE: ERR_INVALID_SESSION,
    CREATE: ERR_FAIL, MKDIR: ERR_FAIL, OPEN_WO: ERR_FAIL,
}


def reply_payload(request: bytes) -> bytes | None:
    """The reply payload (251 bytes) to one request payload; None if it is not a request."""
    if len(request) < HEADER.size:
        return None
    seq, session, opcode, _size, _req, _burst, _pad, _offset = HEADER.unpack_from(request)
    if opcode in (ACK, NAK):            # a reply, not a request: never answer it
        return None
    error = _ANSWERS.get(opcode, ERR_UNKNOWN_COMMAND)
    data = b"" if error is None else bytes([error])
    head = HEADER.pack((seq + 1) & 0xFFFF, session, ACK if error is None else NAK, len(data),
                       opcode, 0, 0, 0)
    return (head + data).ljust(PAYLOAD_LEN, b"\0")


def handle(msg: mavlink2.MAVLink_message, out: Outbox, sysid: int = 1, compid: int = 1) -> bool:
    """Answer FILE_TRANSFER_PROTOCOL addressed to us (or to 0); True if ``msg`` was FTP."""
    if msg.get_type() != "FILE_TRANSFER_PROTOCOL":
        return False
    if msg.target_system not in (0, sysid) or msg.target_component not in (0, compid):
        return True
    reply = reply_payload(bytes(msg.payload))
    if reply is not None:
        log.debug("FTP opcode %d answered with %d", msg.payload[3], reply[3])
        out.reply(mavlink2.MAVLink_file_transfer_protocol_message(
            0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply)))
    return True
