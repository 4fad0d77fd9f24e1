"""The .msg definitions: parsed, matched by the dataclasses, and written out as rosbag2
writes an MCAP ros2msg schema."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from schemas import messages as m
from schemas.definitions import ALL_TYPES, SEPARATOR, message_def, ros2msg_definition
from schemas.msgdef import MsgDefError, parse_msg

REQUIRED = [
    "builtin_interfaces/msg/Time",
    "std_msgs/msg/Header",
    "sensor_msgs/msg/LaserScan",
    "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Pose",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PointStamped",
    "geometry_msgs/msg/Vector3",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/TwistStamped",
    "geometry_msgs/msg/Transform",
    "geometry_msgs/msg/TransformStamped",
    "tf2_msgs/msg/TFMessage",
    "rosgraph_msgs/msg/Clock",
    "zencbf_msgs/msg/FilterRecord",
    "zencbf_msgs/msg/WorldEvent",
    "zencbf_msgs/msg/StaticMap",
    # poses of real robots (schemas.ros2.interfaces)
    "geometry_msgs/msg/Pose2D",
    "geometry_msgs/msg/PoseWithCovariance",
    "geometry_msgs/msg/TwistWithCovariance",
    "nav_msgs/msg/Odometry",
]


def test_all_required_types_are_shipped() -> None:
    assert sorted(REQUIRED) == ALL_TYPES


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_dataclass_fields_are_the_definition_fields_in_order(type_name: str) -> None:
    cls = m.MESSAGE_CLASSES[type_name]
    assert [f.name for f in dataclasses.fields(cls)] == [
        f.name for f in message_def(type_name).fields
    ]


@pytest.mark.parametrize("type_name", ALL_TYPES)
def test_default_instances_have_the_definition_defaults(type_name: str) -> None:
    msg = m.MESSAGE_CLASSES[type_name]()
    for fd in message_def(type_name).fields:
        value = getattr(msg, fd.name)
        if fd.default is not None:
            assert value == float(fd.default), fd.name
        if fd.is_primitive and fd.is_array:
            assert isinstance(value, np.ndarray), fd.name
            assert value.shape == (fd.array_size or 0,), fd.name


def test_float32_sequences_default_to_float32_arrays() -> None:
    assert m.LaserScan().ranges.dtype == np.float32
    assert m.FilterRecord().points.dtype == np.float32


def test_default_instances_do_not_share_arrays() -> None:
    a, b = m.FilterRecord(), m.FilterRecord()
    a.u[0] = 1.0
    assert b.u[0] == 0.0


def test_ros2msg_definition_of_pose_stamped() -> None:
    text = ros2msg_definition("geometry_msgs/msg/PoseStamped")
    sections = text.split(SEPARATOR + "\n")
    assert sections[0] == "std_msgs/Header header\nPose pose\n"
    assert [s.splitlines()[0] for s in sections[1:]] == [
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
        "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point",
        "MSG: geometry_msgs/Quaternion",
    ]
    assert (
        sections[-1]
        == "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    )


def test_ros2msg_definition_of_a_type_without_dependencies_is_its_text() -> None:
    assert ros2msg_definition("builtin_interfaces/msg/Time") == "int32 sec\nuint32 nanosec\n"


def test_parse_msg_reads_arrays_bounds_constants_and_comments() -> None:
    d = parse_msg(
        "pkg/msg/T",
        "uint8 MODE_A=1  # a constant\nfloat64[3] xyz\nint32[<=4] few\nstring<=8 name\n"
        'Other[] others\nstring s "x # y"\n',
    )
    assert d.constants == (("uint8", "MODE_A", "1"),)
    xyz, few, name, others, s = d.fields
    assert (xyz.array_size, xyz.is_sequence) == (3, False)
    assert (few.is_sequence, few.sequence_bound) == (True, 4)
    assert name.string_bound == 8
    assert others.type == "pkg/msg/Other"
    assert s.default == '"x # y"'


def test_parse_msg_error_names_type_and_line() -> None:
    with pytest.raises(MsgDefError, match=r"pkg/msg/T line 2"):
        parse_msg("pkg/msg/T", "int32 a\nfloat64[x] bad\n")
