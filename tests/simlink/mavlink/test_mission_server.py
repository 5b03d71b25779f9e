"""Mission protocol server: upload, download, clear, set current, retries and timeouts."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as m2

from simlink.autopilot.mission_store import MissionStore
from simlink.mavlink.codec import Codec
from simlink.mavlink.mission_server import MissionServer
from simlink.mavlink.routing import ListOutbox

GCS = Codec(255, 190)


def _rx(msg):
    """Round-trip through the wire so source ids and types are as a client sends them."""
    (out,) = Codec(1, 1).decode(GCS.encode(msg))
    return out


def _item(seq, mtype=0, current=0, x=473977420, cmd=16):
    return _rx(m2.MAVLink_mission_item_int_message(1, 1, seq, 6, cmd, current, 1, 0, 2.0, 0,
                                                   math.nan, x + seq, 85455940, 10.0, mtype))


def _upload(srv, out, n, mtype=0, t=0.0):
    srv.handle(_rx(m2.MAVLink_mission_count_message(1, 1, n, mtype)), out, t)
    for seq in range(n):
        (req,) = out.of_type("MISSION_REQUEST_INT")[-1:]
        assert req.seq == seq and req.mission_type == mtype
        out.clear()
        srv.handle(_item(seq, mtype, current=int(seq == 0)), out, t)
    return out.of_type("MISSION_ACK")


def test_upload_then_download_round_trip():
    store = MissionStore()
    srv, out = MissionServer(store), ListOutbox()
    (ack,) = _upload(srv, out, 5)
    assert ack.type == m2.MAV_MISSION_ACCEPTED and ack.target_system == 255
    assert len(store.items(0)) == 5 and store.items(0)[3].x == 473977423
    out.clear()
    srv.handle(_rx(m2.MAVLink_mission_request_list_message(1, 1, 0)), out, 1.0)
    (count,) = out.of_type("MISSION_COUNT")
    assert count.count == 5
    got = []
    for seq in range(5):
        out.clear()
        srv.handle(_rx(m2.MAVLink_mission_request_int_message(1, 1, seq, 0)), out, 1.0)
        (it,) = out.of_type("MISSION_ITEM_INT")
        got.append(it)
    assert [g.seq for g in got] == list(range(5))
    assert [g.current for g in got] == [1, 0, 0, 0, 0]
    assert math.isnan(got[2].param4) and got[2].param2 == 2.0
    srv.handle(_rx(m2.MAVLink_mission_ack_message(1, 1, 0, 0)), out, 1.0)
    assert not srv.busy


def test_fence_and_rally_are_separate_plans():
    store = MissionStore()
    srv, out = MissionServer(store), ListOutbox()
    _upload(srv, out, 3, mtype=0)
    out.clear()
    (ack,) = _upload(srv, out, 2, mtype=1)
    assert ack.mission_type == 1 and ack.type == 0
    out.clear()
    _upload(srv, out, 4, mtype=2)
    assert [len(store.items(t)) for t in (0, 1, 2)] == [3, 2, 4]
    out.clear()
    srv.handle(_rx(m2.MAVLink_mission_clear_all_message(1, 1, 1)), out, 0.0)
    assert out.of_type("MISSION_ACK")[0].type == 0
    assert [len(store.items(t)) for t in (0, 1, 2)] == [3, 0, 4]
    srv.handle(_rx(m2.MAVLink_mission_clear_all_message(1, 1, 255)), out, 0.0)
    assert [len(store.items(t)) for t in (0, 1, 2)] == [0, 0, 0]


def test_rerequest_every_250ms_and_abort_after_5s():
    srv, out = MissionServer(MissionStore()), ListOutbox()
    srv.handle(_rx(m2.MAVLink_mission_count_message(1, 1, 3, 0)), out, 0.0)
    assert len(out.of_type("MISSION_REQUEST_INT")) == 1
    t = 0.0
    while t < 1.0:
        t += 0.01
        srv.poll(t)
    reqs = out.of_type("MISSION_REQUEST_INT")
    assert 4 <= len(reqs) <= 5 and all(r.seq == 0 for r in reqs)
    while t < 5.2:
        t += 0.05
        srv.poll(t)
    acks = out.of_type("MISSION_ACK")
    assert acks and acks[-1].type == m2.MAV_MISSION_OPERATION_CANCELLED
    assert not srv.busy


def test_busy_count_from_other_client_rejected_and_wrong_seq_ignored():
    srv, out = MissionServer(MissionStore()), ListOutbox()
    srv.handle(_rx(m2.MAVLink_mission_count_message(1, 1, 2, 0)), out, 0.0)
    srv.handle(_item(0), out, 0.0)
    other = Codec(254, 190)
    (count,) = Codec(1, 1).decode(other.encode(m2.MAVLink_mission_count_message(1, 1, 1, 0)))
    out.clear()
    srv.handle(count, out, 0.0)
    assert out.of_type("MISSION_ACK")[0].type == m2.MAV_MISSION_ERROR
    out.clear()
    srv.handle(_item(0), out, 0.0)  # duplicate: ignored
    assert not out.all
    srv.handle(_item(1), out, 0.0)
    assert out.of_type("MISSION_ACK")[0].type == 0
    out.clear()
    srv.handle(_item(1), out, 0.1)  # repeated last item: re-acked
    assert out.of_type("MISSION_ACK")[0].type == 0


def test_wrong_target_ignored_and_count_zero_clears():
    store = MissionStore()
    srv, out = MissionServer(store), ListOutbox()
    srv.handle(_rx(m2.MAVLink_mission_count_message(7, 1, 3, 0)), out, 0.0)
    assert not out.all and not srv.busy
    _upload(srv, out, 2)
    out.clear()
    srv.handle(_rx(m2.MAVLink_mission_count_message(1, 1, 0, 0)), out, 0.0)
    assert out.of_type("MISSION_ACK")[0].type == 0 and store.items(0) == ()


def test_set_current_broadcasts_mission_current():
    store = MissionStore()
    srv, out = MissionServer(store), ListOutbox()
    _upload(srv, out, 4)
    out.clear()
    srv.handle(_rx(m2.MAVLink_mission_set_current_message(1, 1, 2)), out, 0.0)
    (cur,) = out.of_type("MISSION_CURRENT")
    assert cur.seq == 2 and cur.total == 4 and store.current_seq == 2
    out.clear()
    srv.handle(_rx(m2.MAVLink_mission_set_current_message(1, 1, 9)), out, 0.0)
    assert not out.of_type("MISSION_CURRENT")


def test_legacy_float_items_become_int_frames():
    store = MissionStore()
    srv, out = MissionServer(store), ListOutbox()
    srv.handle(_rx(m2.MAVLink_mission_count_message(1, 1, 1, 0)), out, 0.0)
    srv.handle(_rx(m2.MAVLink_mission_item_message(1, 1, 0, 3, 16, 1, 1, 0, 0, 0, 0,
                                                   47.3977420, 8.5455940, 10.0, 0)), out, 0.0)
    assert out.of_type("MISSION_ACK")[0].type == 0
    (it,) = store.items(0)
    assert it.frame == 6 and abs(it.x - 473977420) <= 60 and abs(it.y - 85455940) <= 60  # float32


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 30), seed=st.integers(0, 2**32 - 1), loss=st.floats(0.0, 0.5))
def test_upload_survives_lost_items(n, seed, loss):
    """With up to half the items lost, re-requests every 250 ms still finish the upload."""
    import random
    rng = random.Random(seed)
    store = MissionStore()
    srv, out = MissionServer(store), ListOutbox()
    srv.handle(_rx(m2.MAVLink_mission_count_message(1, 1, n, 0)), out, 0.0)
    t = 0.0
    while srv.busy and t < 120.0:
        reqs = out.of_type("MISSION_REQUEST_INT")
        out.clear()
        for r in reqs:
            if rng.random() >= loss:
                srv.handle(_item(r.seq, current=int(r.seq == 0)), out, t)
        t += 0.05
        srv.poll(t)
    assert not srv.busy and len(store.items(0)) == n
