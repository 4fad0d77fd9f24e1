"""Malformed bytes raise DecodeError, with a message that says what is wrong, and never
anything else: no other exception, no hang, no giant allocation."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from schemas import messages as m
from schemas.codec import DecodeError, decode, encode
from schemas.definitions import ALL_TYPES
from schemas.strategies import message_strategy

HEADER = b"\x00\x01\x00\x00"


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_truncation_of_a_message_is_a_decode_error(
    type_name: str, data: st.DataObject
) -> None:
    wire = encode(data.draw(message_strategy(type_name)))
    for n in range(len(wire)):
        with pytest.raises(DecodeError):
            decode(type_name, wire[:n])


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=60, deadline=None)
@given(body=st.binary(max_size=200))
def test_random_bytes_decode_or_raise_decode_error(type_name: str, body: bytes) -> None:
    try:
        decode(type_name, HEADER + body)
    except DecodeError:
        pass


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_corrupted_messages_decode_or_raise_decode_error(
    type_name: str, data: st.DataObject
) -> None:
    wire = bytearray(encode(data.draw(message_strategy(type_name))))
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(4, len(wire) - 1))
        wire[i] = data.draw(st.integers(0, 255))
    try:
        decode(type_name, bytes(wire))
    except DecodeError:
        pass


def test_too_short_for_the_header() -> None:
    with pytest.raises(DecodeError, match="shorter than the 4-byte CDR encapsulation header"):
        decode(m.Time, b"\x00\x01")


def test_big_endian_is_refused_by_name() -> None:
    with pytest.raises(DecodeError, match="big-endian"):
        decode(m.Time, b"\x00\x00\x00\x00" + bytes(8))


def test_unknown_encapsulation_is_refused() -> None:
    with pytest.raises(DecodeError, match="07 01 00 00"):
        decode(m.Time, b"\x07\x01\x00\x00" + bytes(8))


def test_absurd_string_length_names_the_field() -> None:
    wire = HEADER + struct.pack("<iII", 1, 2, 0xFFFFFFFF) + b"abc\x00"
    with pytest.raises(DecodeError, match=r"frame_id.*4294967295 bytes does not fit"):
        decode(m.Header, wire)


def test_absurd_sequence_count_names_the_field() -> None:
    wire = bytearray(encode(m.LaserScan(ranges=np.ones(4, np.float32))))
    count_at = len(wire) - 4 * 4 - 4 - 4  # ranges count, then 4 floats, then intensities count
    struct.pack_into("<I", wire, count_at, 0xFFFFFFFF)
    with pytest.raises(DecodeError, match=r"'ranges'.*4294967295 elements"):
        decode(m.LaserScan, bytes(wire))


def test_absurd_count_of_nested_messages_is_refused_before_looping() -> None:
    wire = HEADER + struct.pack("<I", 0xFFFFFFFF)
    with pytest.raises(DecodeError, match="transforms"):
        decode(m.TFMessage, wire)


def test_string_that_is_not_utf8() -> None:
    wire = HEADER + struct.pack("<iII", 1, 2, 3) + b"\xff\xfe\x00"
    with pytest.raises(DecodeError, match="not valid UTF-8"):
        decode(m.Header, wire)


def test_string_without_nul_terminator() -> None:
    wire = HEADER + struct.pack("<iII", 1, 2, 3) + b"abc"
    with pytest.raises(DecodeError, match="not NUL-terminated"):
        decode(m.Header, wire)


def test_truncated_message_says_the_data_ends_early() -> None:
    wire = encode(m.PoseStamped(m.Header(m.Time(1, 2), "robot_1")))
    with pytest.raises(DecodeError, match=r"geometry_msgs/msg/PoseStamped.*pose.*ends too early"):
        decode(m.PoseStamped, wire[:-3])
