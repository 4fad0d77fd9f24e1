"""The CDR codec: round trips, the exact byte layout, and clear encode errors."""

from __future__ import annotations

import struct

import numpy as np
import pytest
import zenoh
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas import messages as m
from schemas.codec import DecodeError, EncodeError, decode, encode
from schemas.definitions import ALL_TYPES
from schemas.strategies import message_strategy


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_round_trip_reproduces_the_bytes(type_name: str, data: st.DataObject) -> None:
    msg = data.draw(message_strategy(type_name))
    wire = encode(msg)
    assert encode(decode(type_name, wire)) == wire


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_round_trip_gives_an_equal_message(type_name: str, data: st.DataObject) -> None:
    msg = data.draw(message_strategy(type_name, allow_nan=False))
    assert decode(type(msg), encode(msg)) == msg


def test_point_stamped_bytes_are_the_rmw_layout() -> None:
    msg = m.PointStamped(m.Header(m.Time(1, 2), "ab"), m.Point(1.0, 2.0, 3.0))
    expected = (
        b"\x00\x01\x00\x00"  # CDR_LE encapsulation
        + struct.pack("<iI", 1, 2)
        + struct.pack("<I", 3)
        + b"ab\x00"
        + b"\x00"  # pad to 8 (counted from after the encapsulation header)
        + struct.pack("<3d", 1.0, 2.0, 3.0)
    )
    assert encode(msg) == expected


def test_empty_float64_sequences_are_not_padded() -> None:
    body = encode(m.StaticMap(scenario="abc", robot_radius=0.5))[4:]
    # stamp 8, frame_id 4+1, pad 3, scenario 4+4, scenario_toml 4+1, pad 3: 32 bytes; then
    # six empty sequence counts back to back (no alignment to 8 without elements): 56
    assert struct.unpack_from("<6I", body, 32) == (0,) * 6
    assert struct.unpack_from("<d", body, 56) == (0.5,)
    assert len(body) == 64


def test_decode_accepts_a_type_name_in_either_form_and_the_class() -> None:
    wire = encode(m.Clock(m.Time(3, 4)))
    expected = m.Clock(m.Time(3, 4))
    assert decode("rosgraph_msgs/msg/Clock", wire) == expected
    assert decode("rosgraph_msgs/Clock", wire) == expected
    assert decode(m.Clock, wire) == expected


def test_decode_accepts_bytearray_and_memoryview() -> None:
    msg = m.Header(m.Time(1, 2), "robot_1")
    wire = encode(msg)
    assert decode(m.Header, bytearray(wire)) == msg
    assert decode(m.Header, memoryview(wire)) == msg


def test_decode_accepts_a_zenoh_payload() -> None:
    msg = m.Header(m.Time(1, 2), "robot_1")
    assert decode(m.Header, zenoh.ZBytes(encode(msg))) == msg


def test_decode_of_a_str_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="bytes"):
        decode(m.Header, "\x00\x01\x00\x00")
    with pytest.raises(TypeError, match="bytes"):
        decode(m.Header, 0x01000000)


def test_trailing_bytes_are_ignored() -> None:
    msg = m.Header(m.Time(1, 2), "r")
    assert decode(m.Header, encode(msg) + b"\x00\x00\x00") == msg


def test_decoded_arrays_are_writable_copies() -> None:
    wire = encode(m.LaserScan(ranges=np.ones(3, np.float32)))
    scan = decode(m.LaserScan, wire)
    scan.ranges[0] = 5.0
    assert scan.ranges.dtype == np.float32
    assert scan.ranges.flags.writeable


def test_encode_accepts_lists_for_numeric_arrays() -> None:
    a = encode(m.LaserScan(ranges=[1.0, 2.0]))
    b = encode(m.LaserScan(ranges=np.array([1.0, 2.0], np.float32)))
    assert a == b


def test_unknown_type_name_is_a_key_error_listing_the_known_ones() -> None:
    with pytest.raises(KeyError, match="sensor_msgs/msg/LaserScan"):
        decode("sensor_msgs/msg/Imu", b"\x00\x01\x00\x00")


def test_encoding_a_foreign_object_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="schemas.messages"):
        encode(object())


def test_wrong_scalar_type_names_the_field() -> None:
    with pytest.raises(EncodeError, match="angle_min"):
        encode(m.LaserScan(angle_min="zero"))


def test_out_of_range_integer_names_the_field() -> None:
    with pytest.raises(EncodeError, match="seq"):
        encode(m.FilterRecord(seq=-1))


def test_fixed_array_of_wrong_length_names_the_field() -> None:
    with pytest.raises(EncodeError, match="grad_h.*exactly 2"):
        encode(m.FilterRecord(grad_h=np.zeros(3)))


def test_two_dimensional_points_are_refused_with_a_hint() -> None:
    with pytest.raises(EncodeError, match=r"points.*ravel"):
        encode(m.FilterRecord(points=np.zeros((4, 2), np.float32)))


def test_string_with_nul_is_refused() -> None:
    with pytest.raises(EncodeError, match="frame_id.*NUL"):
        encode(m.Header(frame_id="a\x00b"))


def test_non_string_in_string_list_names_the_field() -> None:
    with pytest.raises(EncodeError, match="robot_names"):
        encode(m.StaticMap(robot_names=["a", 3]))


def test_decode_error_is_a_value_error_with_type_and_offset() -> None:
    with pytest.raises(DecodeError) as info:
        decode(m.Time, b"\x00\x01\x00\x00\x01")
    assert isinstance(info.value, ValueError)
    assert info.value.type_name == "builtin_interfaces/msg/Time"
    assert "builtin_interfaces/msg/Time" in str(info.value)
