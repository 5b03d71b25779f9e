"""Autopilot events → the MAVLink messages that announce them, and flight-log records.

The autopilot queues :mod:`simlink.autopilot.events`; once per tick the server drains them and
broadcasts what this module makes of each (STATUSTEXT, MISSION_ITEM_REACHED, MISSION_CURRENT,
and per photo CAMERA_TRIGGER + CAMERA_IMAGE_CAPTURED as PX4 SITL sends them with its camera
trigger on, ``TRIG_MODE`` 1: trigger ``seq`` and ``image_index`` from 0, capture_result 1, where
it was taken), and writes :func:`event_record` into ``events.json``. Failsafes, mode and arming
changes have no message of their own here (PX4 announces them with STATUSTEXT, which the
autopilot queues separately).
"""

from __future__ import annotations

from pymavlink.dialects.v20 import common as mavlink2

from simlink.autopilot.events import (
    ArmedChanged,
    CurrentChanged,
    Event,
    Failsafe,
    ItemReached,
    ModeChanged,
    Photo,
    StatusText,
)
from simlink.mavlink.heartbeat import statustext


def event_messages(ev: Event) -> list[mavlink2.MAVLink_message]:
    """The messages to broadcast for one event (possibly none)."""
    if isinstance(ev, StatusText):
        return statustext(ev.text, int(ev.severity))
    if isinstance(ev, ItemReached):
        return [mavlink2.MAVLink_mission_item_reached_message(int(ev.seq))]
    if isinstance(ev, CurrentChanged):
        return [mavlink2.MAVLink_mission_current_message(int(ev.seq), int(ev.total),
                                                         int(ev.state), 0)]
    if isinstance(ev, Photo):
        usec = int(round(ev.t_s * 1e6))
        return [mavlink2.MAVLink_camera_trigger_message(usec, int(ev.index)),
                mavlink2.MAVLink_camera_image_captured_message(
                    usec // 1000, 0, 1, int(round(ev.lat_deg * 1e7)),
                    int(round(ev.lon_deg * 1e7)), int(round(ev.alt_amsl_m * 1000)),
                    int(round(ev.rel_alt_m * 1000)), [1.0, 0.0, 0.0, 0.0], int(ev.index), 1,
                    b"")]
    return []


def event_record(ev: Event, t_s: float) -> tuple[str, float, dict] | None:
    """``(kind, t_s, fields)`` for the flight log, or None for events it does not keep."""
    if isinstance(ev, StatusText):
        return "statustext", t_s, {"severity": int(ev.severity), "text": ev.text}
    if isinstance(ev, ItemReached):
        return "item_reached", t_s, {"seq": int(ev.seq)}
    if isinstance(ev, Photo):
        return "photo", ev.t_s, {"index": ev.index, "lat_deg": ev.lat_deg,
                                 "lon_deg": ev.lon_deg, "alt_amsl_m": ev.alt_amsl_m,
                                 "rel_alt_m": ev.rel_alt_m, "seq": ev.seq}
    if isinstance(ev, Failsafe):
        return "failsafe", t_s, {"reason": ev.reason, "action": ev.action}
    if isinstance(ev, ModeChanged):
        return "mode", t_s, {"old": ev.old.name, "new": ev.new.name, "reason": ev.reason}
    if isinstance(ev, ArmedChanged):
        return ("armed" if ev.armed else "disarmed"), t_s, {"reason": ev.reason}
    return None
