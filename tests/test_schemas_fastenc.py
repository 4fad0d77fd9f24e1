"""The hot-path encoders write exactly the bytes of the generic encoder."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas.codec import decode, encode
from schemas.fastenc import FilterRecordEncoder, PoseEncoder, ScanEncoder
from schemas.helpers import pose_msg, scan_msg
from schemas.messages import FilterRecord, Header, Time
from schemas.peek import peek_filter
from schemas.strategies import TEXT, message_strategy

STAMPS = st.floats(0.0, 2e9)
ANY = st.floats(allow_nan=True, allow_infinity=True)


@settings(max_examples=300, deadline=None)
@given(TEXT, STAMPS, ANY, ANY, st.floats(-1e6, 1e6))
def test_pose_bytes_equal_the_encoded_pose_msg(frame, t, x, y, theta):
    got = PoseEncoder(frame).encode(Time.from_sec(t), x, y, theta)
    assert got == encode(pose_msg(t, frame, x, y, theta))


@settings(max_examples=200, deadline=None)
@given(
    TEXT,
    STAMPS,
    st.lists(st.floats(width=32), max_size=400),
    st.floats(-4.0, 4.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 10.0),
    st.floats(0.0, 1.0),
)
def test_scan_bytes_equal_the_encoded_scan_msg(frame, t, ranges, a0, da, r_max, period):
    geometry = dict(angle_min=a0, angle_increment=da, range_min=0.0, range_max=r_max)
    r = np.array(ranges, dtype=np.float64)
    got = ScanEncoder(frame, **geometry, scan_time=period).encode(Time.from_sec(t), r)
    assert got == encode(scan_msg(t, frame, r, **geometry, scan_time=period))


def test_a_frame_with_a_nul_is_refused():
    with pytest.raises(ValueError, match="NUL"):
        PoseEncoder("tb\0")


def test_scan_ranges_must_be_one_dimensional():
    enc = ScanEncoder("tb0", angle_min=0.0, angle_increment=0.1, range_min=0.0, range_max=1.0)
    with pytest.raises(ValueError, match="shape"):
        enc.encode(Time(), np.zeros((2, 3)))


@settings(max_examples=300, deadline=None)
@given(message_strategy("zencbf_msgs/msg/FilterRecord"))
def test_filter_record_bytes_equal_the_generic_encoder(msg):
    assert FilterRecordEncoder().encode(msg) == encode(msg)


def test_filter_record_strings_kept_between_records_do_not_leak_into_others():
    enc = FilterRecordEncoder()
    first = FilterRecord(header=Header(Time(1, 0), "tb0"), variant="ce-cbf", status="solved")
    second = FilterRecord(header=Header(Time(1, 0), "tb1"), variant="cbf-qp", reason="held")
    assert enc.encode(first) == encode(first)
    assert enc.encode(second) == encode(second)


def test_filter_record_with_a_nul_in_a_string_is_refused():
    with pytest.raises(ValueError, match="NUL"):
        FilterRecordEncoder().encode(FilterRecord(status="a\0b"))


def test_the_mode_sense_and_event_survive_both_encoders_the_decoder_and_the_peek():
    msg = FilterRecord(
        header=Header(Time(3, 20_000_000), "tb0"),
        variant="ce-cbf",
        status="solved",
        reason="",
        mode="escape",
        sense=-1,
        event="stall+hold",
    )
    for data in (encode(msg), FilterRecordEncoder().encode(msg)):
        back = decode(FilterRecord, data)
        assert (back.mode, back.sense, back.event) == ("escape", -1, "stall+hold")
        assert (peek_filter(data).mode, peek_filter(data).sense) == ("escape", -1)
    quiet = FilterRecord(header=Header(Time(3, 0), "tb0"))  # a controller without modes
    back = decode(FilterRecord, FilterRecordEncoder().encode(quiet))
    assert (back.mode, back.sense, back.event) == ("", 0, "")
