"""The suite's in-place readers agree with the full decoder on every message."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings

from schemas.codec import DecodeError, decode, encode
from schemas.messages import FilterRecord, PoseStamped
from schemas.strategies import message_strategy
from tools.suite import filter_fields, pose_fields


@settings(max_examples=200, deadline=None)
@given(message_strategy("zencbf_msgs/msg/FilterRecord", allow_nan=False))
def test_filter_fields_read_what_the_decoder_reads(msg):
    back = decode(FilterRecord, encode(msg))
    stamp, u, u_nom, circulating = filter_fields(encode(msg))
    assert stamp == pytest.approx(back.header.stamp.to_sec(), abs=1e-9)
    assert u == math.hypot(*back.u) and u_nom == math.hypot(*back.u_nom)
    assert circulating == bool(back.hold or back.k_sts > 0.0)


@settings(max_examples=200, deadline=None)
@given(message_strategy("geometry_msgs/msg/PoseStamped", allow_nan=False))
def test_pose_fields_read_what_the_decoder_reads(msg):
    back = decode(PoseStamped, encode(msg))
    stamp, x, y = pose_fields(encode(msg))
    assert stamp == pytest.approx(back.header.stamp.to_sec(), abs=1e-9)
    assert (x, y) == (back.pose.position.x, back.pose.position.y)


def test_a_truncated_or_foreign_payload_is_refused():
    data = encode(FilterRecord())
    with pytest.raises(DecodeError):
        filter_fields(b"\x01\x00" + data[2:])  # big-endian CDR
    with pytest.raises(DecodeError):
        pose_fields(b"\x00\x01\x00\x00")
