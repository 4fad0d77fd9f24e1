"""The Zenoh key layout and the message helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from schemas import keys
from schemas import messages as m
from schemas.codec import decode, encode
from schemas.helpers import (
    pose_msg,
    pose_xy_yaw,
    scan_msg,
    stamp_of,
    transform_msg,
    twist_msg,
    twist_v_omega,
    yaw_of,
)


def test_robot_key_layout() -> None:
    assert keys.robot_key("zencbf", "robot_0", "scan") == "zencbf/robot_0/scan"


def test_world_key_layout() -> None:
    assert keys.world_key(keys.DEFAULT_PREFIX, "clock") == "zencbf/world/clock"


def test_tf_lives_under_world() -> None:
    assert keys.world_key("zencbf", "tf") == "zencbf/world/tf"
    assert keys.message_type_for_topic("tf") == "tf2_msgs/msg/TFMessage"


@pytest.mark.parametrize(
    ("topic", "type_name"),
    [
        ("scan", "sensor_msgs/msg/LaserScan"),
        ("pose", "geometry_msgs/msg/PoseStamped"),
        ("goal", "geometry_msgs/msg/PointStamped"),
        ("cmd_vel", "geometry_msgs/msg/TwistStamped"),
        ("filter", "zencbf_msgs/msg/FilterRecord"),
        ("clock", "rosgraph_msgs/msg/Clock"),
        ("events", "zencbf_msgs/msg/WorldEvent"),
        ("map", "zencbf_msgs/msg/StaticMap"),
    ],
)
def test_message_type_for_topic(topic: str, type_name: str) -> None:
    assert keys.message_type_for_topic(topic) == type_name


def test_every_topic_type_is_a_shipped_message() -> None:
    for type_name in [*keys.ROBOT_TOPICS.values(), *keys.WORLD_TOPICS.values()]:
        assert type_name in m.MESSAGE_CLASSES


@given(
    robot=st.from_regex(r"[a-z0-9_]{1,12}", fullmatch=True).filter(lambda r: r != "world"),
    topic=st.sampled_from(list(keys.ROBOT_TOPICS)),
    prefix=st.sampled_from(["zencbf", "lab/run_7", "a.b-c"]),
)
def test_parse_key_inverts_robot_key(robot: str, topic: str, prefix: str) -> None:
    assert keys.parse_key(prefix, keys.robot_key(prefix, robot, topic)) == (robot, topic)


def test_parse_key_of_a_world_key() -> None:
    assert keys.parse_key("zencbf", "zencbf/world/events") == ("world", "events")


@pytest.mark.parametrize(
    "key",
    [
        "other/robot_0/scan",  # wrong prefix
        "zencbf/robot_0",  # no topic
        "zencbf/robot_0/scan/extra",
        "zencbf/robot_0/clock",  # a world topic under a robot
        "zencbf/world/scan",  # a robot topic under world
        "zencbf/Robot/scan",  # invalid robot name
    ],
)
def test_parse_key_refuses_keys_outside_the_layout(key: str) -> None:
    with pytest.raises(ValueError):
        keys.parse_key("zencbf", key)


@pytest.mark.parametrize("name", ["", "Robot", "robot-1", "a/b", "r*", "world"])
def test_invalid_robot_names(name: str) -> None:
    assert not keys.is_valid_robot_name(name)
    with pytest.raises(ValueError):
        keys.validate_robot_name(name)


def test_world_is_reserved_with_a_reason() -> None:
    with pytest.raises(ValueError, match="reserved"):
        keys.robot_key("zencbf", "world", "scan")


@pytest.mark.parametrize("prefix", ["", "a//b", "zencbf/", "zen*", "a/**"])
def test_invalid_prefixes(prefix: str) -> None:
    with pytest.raises(ValueError, match="prefix"):
        keys.world_key(prefix, "clock")


def test_unknown_topic_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match="cmd_vel"):
        keys.robot_key("zencbf", "r1", "odom")


def test_wildcards() -> None:
    assert keys.all_robots_key("zencbf", "pose") == "zencbf/*/pose"
    assert keys.everything_key("zencbf") == "zencbf/**"


def test_message_type_for_key() -> None:
    assert keys.message_type_for_key("zencbf", "zencbf/r1/filter") == "zencbf_msgs/msg/FilterRecord"


@given(t=st.floats(-1e6, 1e6))
def test_time_from_sec_is_normalized_and_close(t: float) -> None:
    stamp = m.Time.from_sec(t)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert abs(stamp.to_sec() - t) <= 1e-9 + 1e-12 * abs(t)


def test_time_from_sec_of_a_negative_time_floors_the_seconds() -> None:
    assert m.Time.from_sec(-0.25) == m.Time(-1, 750_000_000)


def test_time_from_sec_carries_rounded_nanoseconds() -> None:
    assert m.Time.from_sec(1.9999999999) == m.Time(2, 0)


def test_time_from_nan_is_refused() -> None:
    with pytest.raises(ValueError, match="finite"):
        m.Time.from_sec(math.nan)


@given(
    x=st.floats(-100, 100),
    y=st.floats(-100, 100),
    theta=st.floats(-math.pi + 1e-9, math.pi),
)
def test_pose_msg_keeps_position_and_heading(x: float, y: float, theta: float) -> None:
    px, py, ptheta = pose_xy_yaw(pose_msg(1.5, "world", x, y, theta))
    assert (px, py) == (x, y)
    assert math.isclose(ptheta, theta, abs_tol=1e-12)


def test_yaw_of_a_transform() -> None:
    assert math.isclose(yaw_of(transform_msg(0.0, "world", "r1", 1.0, 2.0, 0.5)), 0.5)


def test_twist_msg_round_trips_through_the_wire() -> None:
    msg = decode(m.TwistStamped, encode(twist_msg(2.0, "robot_1", 0.1, -0.4)))
    assert twist_v_omega(msg) == (0.1, -0.4)
    assert stamp_of(msg) == 2.0


def test_scan_msg_sets_the_last_ray_angle_and_float32_ranges() -> None:
    scan = scan_msg(
        0.0,
        "robot_1",
        [0.1] * 360,
        angle_min=0.0,
        angle_increment=math.radians(1.0),
        range_min=0.05,
        range_max=0.5,
    )
    assert scan.ranges.dtype == np.float32
    assert math.isclose(scan.angle_max, math.radians(359.0))


def test_stamp_of_a_clock() -> None:
    assert stamp_of(keys.clock_msg(3.25)) == 3.25
