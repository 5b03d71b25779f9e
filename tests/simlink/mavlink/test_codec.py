"""MAVLink 2 codec: framing, garbage, signing as PX4 with MAV_SIGN_CFG = 2."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as m2

from simlink.mavlink.codec import Codec, SigningKeyError, load_signing_key

KEY = bytes(range(32))


def _hb():
    return m2.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)


def test_mavlink2_round_trip_and_seq():
    a, b = Codec(255, 190), Codec()
    raw1, raw2 = a.encode(_hb()), a.encode(_hb())
    assert raw1[0] == 0xFD and raw2[4] == (raw1[4] + 1) % 256
    (m,) = b.decode(raw1)
    assert m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 255


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400))
def test_garbage_never_raises_and_never_hides_the_next_datagram(junk):
    c = Codec()
    c.decode(junk)
    (m,) = c.decode(Codec(255, 190).encode(_hb()))
    assert m.get_type() == "HEARTBEAT"


def test_signed_both_sides():
    gcs, veh = Codec(255, 190, signing_key=KEY), Codec(signing_key=KEY)
    (m,) = veh.decode(gcs.encode(_hb()))
    assert m.get_type() == "HEARTBEAT"
    raw = veh.encode(_hb())
    assert raw[2] & 0x01 and len(raw) == len(Codec().encode(_hb())) + 13  # signed, +13 bytes
    assert gcs.decode(raw)


def test_unsigned_and_wrong_key_dropped_radio_status_allowed():
    veh = Codec(signing_key=KEY)
    assert veh.decode(Codec(255, 190).encode(_hb())) == []
    assert veh.rejected_unsigned == 1
    wrong = Codec(255, 190, signing_key=bytes(32 * [9]))
    assert veh.decode(wrong.encode(_hb())) == []
    radio = m2.MAVLink_radio_status_message(200, 190, 100, 90, 0, 0, 0)
    (m,) = veh.decode(Codec(255, 190).encode(radio))
    assert m.get_type() == "RADIO_STATUS"


def test_replayed_signed_packet_rejected():
    gcs, veh = Codec(255, 190, signing_key=KEY), Codec(signing_key=KEY)
    raw = gcs.encode(_hb())
    assert veh.decode(raw)
    assert veh.decode(raw) == []  # same timestamp on the same stream: a replay


def test_load_signing_key_forms(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    hexf = tmp_path / "hex.key"
    hexf.write_text(KEY.hex() + "\n")
    phrase = tmp_path / "phrase.key"
    phrase.write_text("correct horse battery staple\n")
    assert load_signing_key(raw) == KEY and load_signing_key(hexf) == KEY
    import hashlib
    assert load_signing_key(phrase) == hashlib.sha256(b"correct horse battery staple").digest()
    empty = tmp_path / "empty.key"
    empty.write_text("  \n")
    with pytest.raises(SigningKeyError, match="empty"):
        load_signing_key(empty)
    with pytest.raises(SigningKeyError, match="missing.key"):
        load_signing_key(tmp_path / "missing.key")
