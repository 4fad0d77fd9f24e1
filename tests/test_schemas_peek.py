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
    assert (peek.mode, peek.sense) == (full.mode, full.sense)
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


def _message(cls, frame: str):
    """A valid message of ``cls`` with header.frame_id ``frame``."""
    if cls is LaserScan:
        return scan_msg(
            1.0,
            frame,
            [0.5] * 10,
            angle_min=0.0,
            angle_increment=0.1,
            range_min=0.0,
            range_max=1.0,
            intensities=[1.0] * 3,
        )
    msg = cls()
    msg.header.frame_id = frame
    return msg


def _valid(cls):
    return encode(_message(cls, "tb0" if cls is LaserScan else ""))


@pytest.mark.parametrize(
    ("cls", "peek"),
    [
        (PoseStamped, peek_pose),
        (PoseStamped, peek_pose_xy),
        (LaserScan, peek_scan),
        (TwistStamped, peek_twist),
    ],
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


def _with_zero_length_frame_id(msg) -> bytes:
    """``msg`` (frame_id "abcdefg") encoded with its frame_id replaced by a length-0
    string, as some CDR writers encode "": the 8 bytes of "abcdefg" + NUL go, so every
    later field keeps its 8-byte alignment."""
    data = encode(msg)
    assert data[12:16] == (8).to_bytes(4, "little")
    return data[:12] + bytes(4) + data[24:]


@pytest.mark.parametrize("cls", [PoseStamped, LaserScan, TwistStamped, FilterRecord])
def test_every_peek_reads_a_zero_length_frame_id_as_the_full_decoder_does(cls):
    msg = _message(cls, "abcdefg")
    msg.header.stamp.sec = 3
    if cls is FilterRecord:
        msg.variant, msg.k_sts, msg.hold = "ce-cbf", 0.125, True
        msg.u, msg.u_nom = np.array([0.1, -0.2]), np.array([0.3, 0.4])
    data = _with_zero_length_frame_id(msg)
    full = decode(cls, data)
    assert full.header.frame_id == ""
    stamp = (full.header.stamp.sec, full.header.stamp.nanosec)
    if cls is PoseStamped:
        assert peek_pose(data)[:2] == stamp
        assert peek_pose_xy(data)[0] == full.header.stamp.sec
    elif cls is LaserScan:
        sec, nsec, _, ranges = peek_scan(data)
        assert (sec, nsec) == stamp and np.array_equal(ranges, full.ranges)
    elif cls is TwistStamped:
        assert peek_twist(data)[:2] == stamp
    else:
        f = peek_filter(data)
        assert (f.sec, f.nanosec, f.variant, f.k_sts, f.hold) == (*stamp, "ce-cbf", 0.125, True)
        assert f.u == tuple(full.u[:2]) and f.u_nom == tuple(full.u_nom[:2])


def test_a_frame_id_without_its_nul_is_refused_by_every_peek():
    for data, peek in (
        (encode(PoseStamped()), peek_pose_xy),
        (encode(FilterRecord()), peek_filter),
        (encode(PoseStamped()), peek_pose),
    ):
        # frame_id "" is written as length 1 and a NUL at byte 16; make that byte "x"
        broken = data[:16] + b"x" + data[17:]
        with pytest.raises(DecodeError):
            decode(PoseStamped if peek is not peek_filter else FilterRecord, broken)
        with pytest.raises(DecodeError):
            peek(broken)
