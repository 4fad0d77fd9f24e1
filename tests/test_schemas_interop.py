"""Independent implementations agree with our bytes: mcap_ros2 and rosbags decode what we
encode, rosbags' serializer writes the very same bytes, and we decode what it writes."""

from __future__ import annotations

import dataclasses
import math
from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap_ros2._dynamic import generate_dynamic
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from schemas import messages as m
from schemas.codec import decode, encode
from schemas.definitions import ALL_TYPES, msg_text, ros2msg_definition
from schemas.strategies import message_strategy


@cache
def rosbags_store() -> Any:
    """The ROS 2 Humble store plus zencbf_msgs registered from our .msg text."""
    store = get_typestore(Stores.ROS2_HUMBLE)
    extra: dict[str, Any] = {}
    for name in ALL_TYPES:
        if name.startswith("zencbf_msgs/"):
            extra.update(get_types_from_msg(msg_text(name), name))
    store.register(extra)
    return store


@cache
def mcap_decoder(type_name: str) -> Any:
    return generate_dynamic(type_name, ros2msg_definition(type_name))[type_name]


def assert_same(ours: Any, theirs: Any, path: str = "msg") -> None:
    """Field-by-field equality of our message with another library's object (NaN == NaN)."""
    for f in dataclasses.fields(ours):
        a, b = getattr(ours, f.name), getattr(theirs, f.name)
        where = f"{path}.{f.name}"
        if dataclasses.is_dataclass(a):
            assert_same(a, b, where)
        elif isinstance(a, np.ndarray):
            b = np.frombuffer(b, a.dtype) if isinstance(b, bytes) else np.asarray(b, a.dtype)
            assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where
        elif isinstance(a, list):
            assert len(a) == len(b), where
            for i, (x, y) in enumerate(zip(a, b, strict=True)):
                if dataclasses.is_dataclass(x):
                    assert_same(x, y, f"{where}[{i}]")
                else:
                    assert x == y, f"{where}[{i}]"
        elif isinstance(a, float):
            assert a == b or (math.isnan(a) and math.isnan(b)), where
        else:
            assert a == b, where


def to_rosbags(msg: Any) -> Any:
    """Our message as a rosbags message object."""
    cls = rosbags_store().types[msg.__msgtype__]
    values = {}
    for f in dataclasses.fields(msg):
        v = getattr(msg, f.name)
        if dataclasses.is_dataclass(v):
            v = to_rosbags(v)
        elif isinstance(v, list):
            v = [to_rosbags(x) if dataclasses.is_dataclass(x) else x for x in v]
        values[f.name] = v
    return cls(**values)


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_mcap_ros2_decodes_what_we_encode(type_name: str, data: st.DataObject) -> None:
    msg = data.draw(message_strategy(type_name))
    assert_same(msg, mcap_decoder(type_name)(encode(msg)))


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_rosbags_decodes_what_we_encode(type_name: str, data: st.DataObject) -> None:
    msg = data.draw(message_strategy(type_name))
    assert_same(msg, rosbags_store().deserialize_cdr(encode(msg), type_name))


@pytest.mark.parametrize("type_name", ALL_TYPES)
@settings(max_examples=25, deadline=None)
@given(data=st.data())
def test_rosbags_serializer_writes_our_bytes(type_name: str, data: st.DataObject) -> None:
    msg = data.draw(message_strategy(type_name))
    theirs = rosbags_store().serialize_cdr(to_rosbags(msg), type_name)
    assert bytes(theirs) == encode(msg)


def test_we_decode_a_laser_scan_serialized_by_rosbags() -> None:
    store = rosbags_store()
    time_cls = store.types["builtin_interfaces/msg/Time"]
    header_cls = store.types["std_msgs/msg/Header"]
    ranges = np.linspace(0.1, 0.5, 360, dtype=np.float32)
    scan = store.types["sensor_msgs/msg/LaserScan"](
        header=header_cls(stamp=time_cls(sec=7, nanosec=500), frame_id="robot_3"),
        angle_min=-1.5,
        angle_max=1.5,
        angle_increment=0.25,
        time_increment=0.0,
        scan_time=0.02,
        range_min=0.05,
        range_max=0.5,
        ranges=ranges,
        intensities=np.array([1.0, 2.0], np.float32),
    )
    ours = decode(m.LaserScan, bytes(store.serialize_cdr(scan, "sensor_msgs/msg/LaserScan")))
    assert ours.header == m.Header(m.Time(7, 500), "robot_3")
    assert (ours.angle_min, ours.angle_max, ours.scan_time) == (-1.5, 1.5, np.float32(0.02))
    assert np.array_equal(ours.ranges, ranges)
    assert np.array_equal(ours.intensities, [1.0, 2.0])


def test_our_definitions_are_the_standard_ros2_ones() -> None:
    store = rosbags_store()
    for name in ALL_TYPES:
        if name.startswith("zencbf_msgs/"):
            continue
        parsed = get_types_from_msg(msg_text(name), name)[name]
        assert parsed == store.fielddefs[name], name
