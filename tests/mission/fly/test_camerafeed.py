"""Photo counting from the vehicle's messages (``mission.fly.camerafeed``), with the message
sequences PX4 SITL sends (measured): stock (forwarded DO_DIGICAM_CONTROL, re-sent with confirmation
1..3)
and with its camera trigger on (CAMERA_TRIGGER + CAMERA_IMAGE_CAPTURED)."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import common as m2  # noqa: E402

from mission.fly.camerafeed import PhotoLog  # noqa: E402
from mission.scenario.model import Scenario  # noqa: E402

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


class _Src:
    """A parsed message as pymavlink hands it over: the message plus its source system."""

    def __init__(self, msg, sysid=1):
        self.msg, self.sysid = msg, sysid

    def __getattr__(self, k):
        return getattr(self.msg, k)

    def get_type(self):
        return self.msg.get_type()

    def get_srcSystem(self):  # noqa: N802 - pymavlink's name
        return self.sysid


def digicam(confirmation, comp=100, sysid=1):
    return _Src(m2.MAVLink_command_long_message(1, comp, 203, confirmation, 0, 0, 0, 0, 1, 0, 0),
                sysid)


def captured(idx, lat_deg, lon_deg, result=1):
    return _Src(m2.MAVLink_camera_image_captured_message(
        1000 * idx, 0, 1, int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), 17000, 5000,
        [1, 0, 0, 0], idx, result, b""))


def test_stock_px4_counts_forwarded_camera_commands_once_each():
    log = PhotoLog(target_system=1)
    for _photo in range(5):
        for conf in range(4):  # PX4 re-sends while nobody acknowledges
            log.on_message(digicam(conf))
    log.on_message(digicam(0, comp=0))  # not to the camera component
    log.on_message(digicam(0, sysid=2))  # another vehicle
    assert (log.count, log.source) == (5, "camera commands (COMMAND_LONG to MAV_COMP_ID_CAMERA)")


def test_capture_feedback_wins_and_places_each_photo_in_a_poi_disc():
    sc = Scenario.from_file(MISSIONS / "small.json")
    log = PhotoLog(target_system=1)
    for k, poi in enumerate(sc.pois):
        log.on_message(digicam(0))
        log.on_message(_Src(m2.MAVLink_camera_trigger_message(k * 1000, k)))
        lat, lon, _ = sc.origin.to_geodetic([poi.xy_m[0] + 0.5, poi.xy_m[1], 0.0])
        log.on_message(captured(k, float(lat), float(lon)))
        log.on_message(captured(k, float(lat), float(lon)))  # a repeat is one photo
    log.on_message(captured(99, 0.0, 0.0, result=0))  # a failed capture is not a photo
    s = log.summary(sc)
    assert (s["count"], s["source"], s["failed_captures"]) == (5, "CAMERA_IMAGE_CAPTURED", 1)
    assert s["pois_photographed"] == s["pois"] == 5
    assert [p["nearest_poi"] for p in s["photos"]] == [p.id for p in sc.pois]
    assert all(p["inside"] and abs(p["distance_m"] - 0.5) < 0.01 for p in s["photos"])


def test_a_photo_outside_every_disc_is_not_coverage():
    sc = Scenario.from_file(MISSIONS / "small.json")
    log = PhotoLog()
    lat, lon, _ = sc.origin.to_geodetic([39.0, 29.0, 0.0])  # a far corner of the yard
    log.on_message(captured(0, float(lat), float(lon)))
    s = log.summary(sc)
    assert s["count"] == 1 and s["pois_photographed"] == 0 and not s["photos"][0]["inside"]


def test_triggers_without_feedback():
    log = PhotoLog()
    for k in (0, 1, 1, 2):
        log.on_message(_Src(m2.MAVLink_camera_trigger_message(k, k)))
    assert (log.count, log.source) == (3, "CAMERA_TRIGGER")
    assert PhotoLog().source == "none"


def test_one_photo_covers_every_disc_it_lies_in():
    sc = Scenario.from_file(MISSIONS / "small.json")
    p1, p3 = (next(p for p in sc.pois if p.id == k) for k in ("P1", "P3"))
    mid = [(p1.xy_m[0] + p3.xy_m[0]) / 2, (p1.xy_m[1] + p3.xy_m[1]) / 2, 0.0]
    lat, lon, _ = sc.origin.to_geodetic(mid)
    log = PhotoLog()
    log.on_message(captured(0, float(lat), float(lon)))
    assert log.summary(sc)["pois_photographed"] == 2
