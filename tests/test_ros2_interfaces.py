"""Robot interfaces on the ros2 wire: remapped topics, other pose and command types."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from schemas.codec import decode, encode
from schemas.fastenc import PoseEncoder
from schemas.messages import Header, Odometry, Pose2D, Time, Twist, TwistStamped, Vector3
from schemas.peek import peek_pose
from schemas.ros2.interfaces import (
    InterfaceError,
    cmd_from_own,
    load_interfaces,
    parse_interfaces,
    pose_from_own,
    pose_to_own,
)
from schemas.wire import Ros2Wire

PAPER = Path(__file__).resolve().parent.parent / "ros2" / "interfaces" / "tb3_paper.toml"


def test_the_papers_set_up_maps_every_robot_to_its_turtlebot_topics():
    ifaces = load_interfaces(PAPER)
    assert sorted(ifaces) == ["tb0", "tb1", "tb2", "tb3"]
    wire = Ros2Wire(interfaces=ifaces)
    for i in range(4):
        r = f"tb{i}"
        assert wire.topic_name(r, "pose") == f"/tb3_{i}/pos"
        assert wire.topic_name(r, "scan") == f"/tb3_{i}/scan_filtered"
        assert wire.topic_name(r, "cmd_vel") == f"/tb3_{i}/cmd_vel"
        assert wire.topic_name(r, "goal") == f"/tb{i}/goal"
        assert wire.type_of(r, "pose") == "geometry_msgs/msg/Pose2D"
        assert wire.type_of(r, "cmd_vel") == "geometry_msgs/msg/Twist"
        assert wire.type_of(r, "scan") == "sensor_msgs/msg/LaserScan"
        for topic in ("pose", "scan", "cmd_vel", "goal", "filter"):
            assert wire.parse_key(wire.robot_key(r, topic)) == (r, topic)
    assert wire.robot_key("tb0", "cmd_vel").startswith(
        "0/tb3_0/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16"
    )


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"robots": {"tb0": {"pose": {"topic": "/p", "type": "std_msgs/msg/Header"}}}}, "use one"),
        ({"robots": {"tb0": {"goal": "/g"}}}, "can be remapped"),
        ({"robots": {"tb0": {"scan": "no_slash"}}}, "fully qualified"),
        ({"robots": {"Tb0": {"scan": "/s"}}}, "not valid"),
        ({"robots": {"a": {"scan": "/s"}, "b": {"scan": "/s"}}}, "already"),
        ({"robots": {"tb0": {"scan": {"name": "/s"}}}}, "write"),
        ({"robot": {}}, "only a"),
    ],
)
def test_a_broken_interface_file_is_refused_naming_the_entry(data, match):
    with pytest.raises(InterfaceError, match=match):
        parse_interfaces(data)


def test_an_unreadable_file_says_so(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[robots.tb0\n")
    with pytest.raises(InterfaceError, match="not valid TOML"):
        load_interfaces(bad)
    with pytest.raises(InterfaceError, match="cannot read"):
        load_interfaces(tmp_path / "missing.toml")


def test_a_pose2d_becomes_a_pose_stamped_at_its_receive_time():
    before = time.time_ns()
    own = pose_to_own("geometry_msgs/msg/Pose2D", encode(Pose2D(1.5, -0.25, 0.75)))
    sec, nsec, x, y, yaw = peek_pose(own)
    assert (x, y) == (1.5, -0.25) and yaw == pytest.approx(0.75, abs=1e-12)
    assert before <= sec * 1_000_000_000 + nsec <= time.time_ns()
    back = decode(Pose2D, pose_from_own("geometry_msgs/msg/Pose2D", own))
    assert (back.x, back.y) == (1.5, -0.25) and back.theta == pytest.approx(0.75, abs=1e-12)


def test_an_odometry_keeps_its_stamp_and_pose():
    own = PoseEncoder("world").encode(Time(12, 500), 0.3, 0.4, -1.0)
    odom = pose_from_own("nav_msgs/msg/Odometry", own)
    o = decode(Odometry, odom)
    assert (o.header.stamp.sec, o.header.stamp.nanosec) == (12, 500)
    sec, nsec, x, y, yaw = peek_pose(pose_to_own("nav_msgs/msg/Odometry", odom))
    assert (sec, nsec, x, y) == (12, 500, 0.3, 0.4) and yaw == pytest.approx(-1.0, abs=1e-12)
    unstamped = encode(Odometry())
    assert peek_pose(pose_to_own("nav_msgs/msg/Odometry", unstamped))[0] > 1_600_000_000


def test_a_command_goes_out_as_a_twist_without_its_stamp():
    cmd = encode(
        TwistStamped(Header(Time(3, 4), "tb0"), Twist(Vector3(0.2, 0, 0), Vector3(0, 0, -0.5)))
    )
    t = decode(Twist, cmd_from_own("geometry_msgs/msg/Twist", cmd))
    assert (t.linear.x, t.angular.z) == (0.2, -0.5)
    assert cmd_from_own("geometry_msgs/msg/TwistStamped", cmd) == cmd


def test_the_wire_refuses_interfaces_on_the_bridge(tmp_path):
    import argparse

    from schemas.wire import wire_from_args

    args = argparse.Namespace(wire="bridge", prefix="zencbf", namespace="", interfaces=str(PAPER))
    with pytest.raises(ValueError, match="needs --wire ros2"):
        wire_from_args(args)
