"""TIMESYNC (111) and PING (4) answers, as PX4's mavlink module gives them.

TIMESYNC: a request has ``tc1 = 0``; the answer carries ``tc1`` = our clock (ns since boot,
simulation time) and the request's ``ts1`` so the client can compute the offset and round trip.
PING: a request addressed to us (target system and component ours) is answered with the same
``time_usec`` and ``seq``, targeted back at the sender; MAVSDK's pings (target 0/0) get no
answer, as PX4's receiver ignores them too.
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from simlink.mavlink.routing import Outbox


def handle(msg: mavlink2.MAVLink_message, out: Outbox, t_s: float, sysid: int = 1,
           compid: int = 1) -> bool:
    """Answer TIMESYNC / PING requests; True if ``msg`` was one of them."""
    kind = msg.get_type()
    if kind == "TIMESYNC":
        if msg.tc1 == 0:
            # tc1 = 0 would read as another request: never answer with 0 (t = 0 at boot)
            out.reply(mavlink2.MAVLink_timesync_message(max(1, int(t_s * 1e9)), int(msg.ts1)))
        return True
    if kind == "PING":
        if msg.target_system == sysid and msg.target_component == compid:
            out.reply(mavlink2.MAVLink_ping_message(int(msg.time_usec), int(msg.seq),
                                                    msg.get_srcSystem(),
                                                    msg.get_srcComponent()))
        return True
    return False
