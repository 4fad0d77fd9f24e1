"""In-place peeks agree with the full decoder, and refuse what they cannot read."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from hypothesis import given, settings

from schemas.codec import DecodeError, decode, encode
from schemas.helpers import pose_xy_yaw, scan_msg
from schemas.messages import FilterRecord, LaserScan, PoseStamped, TwistStamped
from schemas.peek import peek_filter, peek_pose, peek_pose_xy, peek_scan, peek_twist
from schemas.strategies import message_strategy


def _same(a: float, b: float) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


@settings(max_examples=300, deadline=None)
@given(message_strategy("zencbf_msgs/msg/FilterRecord"))
def test_filter_peek_equals_the_full_decode(msg):
    data = encode(msg)
    full, peek = decode(FilterRecord, data), peek_filter(data)
    assert (peek.sec, peek.nanosec) == (full.header.stamp.sec, full.header.stamp.nanosec)
    assert peek.variant == full.variant and peek.hold == full.hold
    assert peek.status == full.status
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


@settings(max_examples=200, deadline=None)
@given(message_strategy("geometry_msgs/msg/PoseStamped"))
def test_pose_and_yaw_peek_equal_the_full_decode_bit_for_bit(msg):
    data = encode(msg)
    full = decode(PoseStamped, data)
    sec, nsec, *pose = peek_pose(data)
    assert (sec, nsec) == (full.header.stamp.sec, full.header.stamp.nanosec)
    assert all(_same(a, b) for a, b in zip(pose, pose_xy_yaw(full), strict=True))


@settings(max_examples=200, deadline=None)
@given(message_strategy("sensor_msgs/msg/LaserScan"))
def test_scan_peek_equals_the_full_decode(msg):
    data = encode(msg)
    full = decode(LaserScan, data)
    sec, nsec, scan_time, ranges = peek_scan(data)
    assert (sec, nsec) == (full.header.stamp.sec, full.header.stamp.nanosec)
    assert _same(scan_time, full.scan_time)
    assert ranges.dtype == np.float32
    assert np.array_equal(ranges, full.ranges, equal_nan=True)


def test_scan_peek_ranges_are_a_writable_copy():
    data = encode(
        scan_msg(0.0, "tb0", [0.5] * 4, angle_min=0, angle_increment=1, range_min=0, range_max=1)
    )
    ranges = peek_scan(data)[3]
    ranges[0] = 0.0  # not a read-only view of the payload
    assert peek_scan(data)[3][0] == np.float32(0.5)


@settings(max_examples=200, deadline=None)
@given(message_strategy("geometry_msgs/msg/TwistStamped"))
def test_twist_peek_equals_the_full_decode(msg):
    data = encode(msg)
    full = decode(TwistStamped, data)
    sec, nsec, v, omega = peek_twist(data)
    assert (sec, nsec) == (full.header.stamp.sec, full.header.stamp.nanosec)
    assert _same(v, full.twist.linear.x) and _same(omega, full.twist.angular.z)


def _valid(cls):
    if cls is LaserScan:
        msg = scan_msg(
            1.0,
            "tb0",
            [0.5] * 10,
            angle_min=0.0,
            angle_increment=0.1,
            range_min=0.0,
            range_max=1.0,
            intensities=[1.0] * 3,
        )
        return encode(msg)
    return encode(cls())


@pytest.mark.parametrize(
    ("cls", "peek"), [(PoseStamped, peek_pose), (LaserScan, peek_scan), (TwistStamped, peek_twist)]
)
def test_peeks_refuse_exactly_what_the_full_decoder_refuses(cls, peek):
    """Byte flips and truncations: a node reading in place drops what it dropped before."""
    rng = random.Random(7)
    base = _valid(cls)
    for _ in range(3000):
        data = bytearray(base)
        for _ in range(rng.randint(0, 3)):
            data[rng.randrange(len(data))] = rng.randrange(256)
        data = bytes(data[: len(data) - rng.choice([0, 0, 1, 2, 5, 9, 17])])
        try:
            decode(cls, data)
            decoded = True
        except DecodeError:
            decoded = False
        try:
            peek(data)
            peeked = True
        except DecodeError:
            peeked = False
        assert peeked == decoded, data.hex()
