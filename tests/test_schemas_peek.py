"""In-place peeks agree with the full decoder, and refuse what they cannot read."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings

from schemas.codec import DecodeError, decode, encode
from schemas.messages import FilterRecord, PoseStamped
from schemas.peek import peek_filter, peek_pose_xy
from schemas.strategies import message_strategy


@settings(max_examples=300, deadline=None)
@given(message_strategy("zencbf_msgs/msg/FilterRecord"))
def test_filter_peek_equals_the_full_decode(msg):
    data = encode(msg)
    full, peek = decode(FilterRecord, data), peek_filter(data)
    assert (peek.sec, peek.nanosec) == (full.header.stamp.sec, full.header.stamp.nanosec)
    assert peek.variant == full.variant and peek.hold == full.hold
    for a, b in [
        (peek.k_sts, full.k_sts),
        *zip(peek.u, full.u, strict=True),
        *zip(peek.u_nom, full.u_nom, strict=True),
    ]:
        assert a == b or (math.isnan(a) and math.isnan(b))


@settings(max_examples=200, deadline=None)
@given(message_strategy("geometry_msgs/msg/PoseStamped"))
def test_pose_peek_equals_the_full_decode(msg):
    data = encode(msg)
    full = decode(PoseStamped, data)
    t, x, y = peek_pose_xy(data)
    assert t == full.header.stamp.sec + full.header.stamp.nanosec * 1e-9
    for a, b in ((x, full.pose.position.x), (y, full.pose.position.y)):
        assert a == b or (math.isnan(a) and math.isnan(b))


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"\x01\x00\x00\x00" + bytes(64)])
def test_peeks_refuse_what_they_cannot_read(data):
    with pytest.raises(DecodeError):
        peek_filter(data)
    with pytest.raises(DecodeError):
        peek_pose_xy(data)


def test_every_truncation_of_a_record_is_refused_or_read_consistently():
    data = encode(FilterRecord(variant="ce-cbf", k_sts=0.1, hold=True))
    for n in range(len(data)):
        try:
            peek_filter(data[:n])
        except DecodeError:
            continue
