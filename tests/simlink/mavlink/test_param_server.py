"""Parameter protocol server over the PX4 parameter store: list, read, set, bytewise INT32."""

from __future__ import annotations

import math
import struct

from hypothesis import assume, given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as m2

from simlink.autopilot.params_px4 import ParamStore
from simlink.mavlink.codec import Codec
from simlink.mavlink.param_server import ParamServer, decode_value, encode_value
from simlink.mavlink.routing import ListOutbox

GCS = Codec(255, 190)


def _rx(msg):
    (out,) = Codec(1, 1).decode(GCS.encode(msg))
    return out


def _pid(m):
    p = m.param_id
    return p.decode() if isinstance(p, bytes) else p


def test_list_streams_every_parameter_with_indices():
    store = ParamStore()
    srv, out = ParamServer(store, per_tick=7), ListOutbox()
    srv.handle(_rx(m2.MAVLink_param_request_list_message(1, 1)), out)
    while srv.busy:
        srv.poll()
    vals = out.of_type("PARAM_VALUE")
    assert len(vals) == len(store)
    assert [v.param_index for v in vals] == list(range(len(store)))
    assert all(v.param_count == len(store) for v in vals)
    assert {_pid(v) for v in vals} == set(store.names())


def test_read_by_name_and_index_and_unknown():
    store = ParamStore()
    srv, out = ParamServer(store), ListOutbox()
    srv.handle(_rx(m2.MAVLink_param_request_read_message(1, 1, b"MIS_TAKEOFF_ALT", -1)), out)
    (v,) = out.of_type("PARAM_VALUE")
    assert v.param_type == m2.MAV_PARAM_TYPE_REAL32 and math.isclose(v.param_value, 2.5)
    out.clear()
    srv.handle(_rx(m2.MAVLink_param_request_read_message(1, 1, b"", 0)), out)
    assert _pid(out.of_type("PARAM_VALUE")[0]) == store.names()[0]
    out.clear()
    srv.handle(_rx(m2.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1)), out)
    assert out.of_type("PARAM_ERROR") and not out.of_type("PARAM_VALUE")


def test_set_real_and_int_bytewise():
    store = ParamStore()
    srv, out = ParamServer(store), ListOutbox()
    srv.handle(_rx(m2.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 7.5,
                                                m2.MAV_PARAM_TYPE_REAL32)), out)
    assert store.get("MIS_TAKEOFF_ALT") == 7.5
    assert out.broadcasts[0].param_value == 7.5
    int_name = next(n for n in store.names() if store.param_type(n) == m2.MAV_PARAM_TYPE_INT32
                    and store.spec(n).max_value >= 3 and store.spec(n).min_value <= 3)
    wire = struct.unpack("<f", struct.pack("<i", 3))[0]
    out.clear()
    srv.handle(_rx(m2.MAVLink_param_set_message(1, 1, int_name.encode(), wire,
                                                m2.MAV_PARAM_TYPE_INT32)), out)
    assert store.get(int_name) == 3
    assert decode_value(out.broadcasts[0].param_value, m2.MAV_PARAM_TYPE_INT32) == 3


def test_out_of_range_nan_and_wrong_target_leave_store_alone():
    store = ParamStore()
    srv, out = ParamServer(store), ListOutbox()
    before = store.as_dict()
    srv.handle(_rx(m2.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", math.nan, 9)), out)
    srv.handle(_rx(m2.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", -1e30, 9)), out)
    srv.handle(_rx(m2.MAVLink_param_set_message(2, 1, b"MIS_TAKEOFF_ALT", 5.0, 9)), out)
    srv.handle(_rx(m2.MAVLink_param_set_message(1, 1, b"MIS_TAKEOFF_ALT", 5.0, 6)), out)
    assert store.as_dict() == before
    assert out.of_type("PARAM_ERROR")


@given(st.integers(-2**31, 2**31 - 1))
def test_int32_bytewise_round_trip(v):
    """Every int32 survives, except the bit patterns of signalling NaNs, which the CPU quiets
    when a Python float (a double) carries them (pymavlink packs doubles too)."""
    bits = v & 0xFFFFFFFF
    signalling_nan = (bits & 0x7F800000) == 0x7F800000 and bits & 0x7FFFFF and not bits & 0x400000
    assume(not signalling_nan)
    assert decode_value(encode_value(v, 6), 6) == v
