"""The ros2 wire byte for byte: type hashes, data keys, attachments, graph tokens, GIDs."""

from __future__ import annotations

import struct

import pytest

from schemas.definitions import ALL_TYPES
from schemas.ros2 import graph, names
from schemas.ros2.attachment import (
    ATTACHMENT_SIZE,
    attachment_seq,
    decode_attachment,
    encode_attachment,
)
from schemas.ros2.typehash import hash_input, type_hash
from schemas.wire import BridgeWire, Ros2Wire

# RIHS01 values ROS 2 itself generated (Jazzy): the hashes rosidl writes into the generated
# `*__description.c` of builtin_interfaces, std_msgs and geometry_msgs, those printed by
# `ros2 topic info -v` for LaserScan, Twist, TwistStamped, PointStamped and Odometry topics,
# and the rest as other ROS 2 clients pin them against ROS. Typed in from those public
# sources, never computed here.
ROS2_HASHES = dict(
    line.split()
    for line in """
builtin_interfaces/msg/Time b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197
std_msgs/msg/Header f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01
geometry_msgs/msg/Point 6963084842a9b04494d6b2941d11444708d892da2f4b09843b9c43f42a7f6881
geometry_msgs/msg/Vector3 cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d
geometry_msgs/msg/Quaternion 8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684
geometry_msgs/msg/Pose d501954e9476cea2996984e812054b68026ae0bfae789d9a10b23daf35cc90fa
geometry_msgs/msg/PoseStamped 10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8
geometry_msgs/msg/PointStamped 4c0296af86e01e562e9e0405d138a01537247580076c58ea38d7923ac1045897
geometry_msgs/msg/Twist 9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a
geometry_msgs/msg/TwistStamped 5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
geometry_msgs/msg/Transform beb83fbe698636351461f6f35d1abb20010c43d55374d81bd041f1ba2581fddc
geometry_msgs/msg/TransformStamped 0a241f87d04668d94099cbb5ba11691d5ad32c2f29682e4eb5653424bd275206
sensor_msgs/msg/LaserScan 64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828
rosgraph_msgs/msg/Clock 692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
tf2_msgs/msg/TFMessage e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087
geometry_msgs/msg/Pose2D d68efa5b46e70f7b16ca23085474fdac5a44b638783ec42f661da64da4724ccc
nav_msgs/msg/Odometry 3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
""".strip().splitlines()
)


@pytest.mark.parametrize("type_name", sorted(ROS2_HASHES))
def test_type_hash_is_the_one_ros2_generates(type_name):
    assert type_hash(type_name) == "RIHS01_" + ROS2_HASHES[type_name]


def test_every_shipped_type_has_a_distinct_hash():
    hashes = {type_hash(t) for t in ALL_TYPES}
    assert len(hashes) == len(ALL_TYPES)
    assert all(len(h) == 7 + 64 for h in hashes)


def test_hash_input_is_ros2s_json():
    assert hash_input("builtin_interfaces/msg/Time") == (
        '{"type_description": {"type_name": "builtin_interfaces/msg/Time", "fields": ['
        '{"name": "sec", "type": {"type_id": 6, "capacity": 0, "string_capacity": 0, '
        '"nested_type_name": ""}}, '
        '{"name": "nanosec", "type": {"type_id": 7, "capacity": 0, "string_capacity": 0, '
        '"nested_type_name": ""}}]}, "referenced_type_descriptions": []}'
    )


def test_data_keys():
    assert names.dds_type_name("sensor_msgs/msg/LaserScan") == "sensor_msgs::msg::dds_::LaserScan_"
    assert names.ros_type_name("geometry_msgs::msg::dds_::Twist_") == "geometry_msgs/msg/Twist"
    wire = Ros2Wire()
    assert wire.robot_key("tb0", "scan") == (
        "0/tb0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_"
        + ROS2_HASHES["sensor_msgs/msg/LaserScan"]
    )
    assert wire.world_key("clock") == (
        "0/clock/rosgraph_msgs::msg::dds_::Clock_/RIHS01_" + ROS2_HASHES["rosgraph_msgs/msg/Clock"]
    )
    events = "0/zencbf/events/zencbf_msgs::msg::dds_::WorldEvent_/"
    assert wire.world_key("events").startswith(events)
    lab = Ros2Wire("lab", domain=7)
    key = lab.robot_key("tb3", "cmd_vel")
    assert key.startswith("7/lab/tb3/cmd_vel/geometry_msgs::msg::dds_::TwistStamped_/RIHS01_5f0f")
    assert lab.parse_key(key) == ("tb3", "cmd_vel")
    assert lab.parse_key(lab.world_key("map")) == ("world", "map")
    assert lab.channel_name(key) == "/lab/tb3/cmd_vel"
    assert lab.key_of_channel("/lab/tb3/cmd_vel", "geometry_msgs/msg/TwistStamped") == key
    assert lab.all_robots_key("cmd_vel") == key.replace("/tb3/", "/*/")
    poses = "0/*/pose/geometry_msgs::msg::dds_::PoseStamped_/"
    assert Ros2Wire().all_robots_key("pose").startswith(poses)


_H = ROS2_HASHES


@pytest.mark.parametrize(
    "key",
    [
        "0/tb0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_" + "0" * 64,  # wrong hash
        "0/tb0/scan/geometry_msgs::msg::dds_::Twist_/RIHS01_" + _H["geometry_msgs/msg/Twist"],
        "1/tb0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_" + _H["sensor_msgs/msg/LaserScan"],
        "0/a/tb0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_" + _H["sensor_msgs/msg/LaserScan"],
        "zencbf/tb0/scan",
    ],
)
def test_parse_key_refuses_what_is_not_this_runs(key):
    with pytest.raises(ValueError):
        Ros2Wire().parse_key(key)


def test_domain_and_names_are_checked(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert Ros2Wire().robot_key("tb0", "pose").startswith("42/tb0/pose/")
    monkeypatch.setenv("ROS_DOMAIN_ID", "300")
    with pytest.raises(ValueError, match="0 to 232"):
        Ros2Wire()
    with pytest.raises(ValueError, match="fully qualified"):
        names.validate_topic_name("tb0/scan")
    with pytest.raises(ValueError, match="reserved"):
        Ros2Wire(domain=0).robot_key("world", "scan")


def test_attachment_bytes():
    gid = bytes(range(16))
    raw = encode_attachment(1, 1_700_000_000_123_456_789, gid)
    assert len(raw) == ATTACHMENT_SIZE == 33
    assert raw == (
        b"\x01\x00\x00\x00\x00\x00\x00\x00"  # int64 LE sequence number
        + struct.pack("<q", 1_700_000_000_123_456_789)  # int64 LE source timestamp, ns
        + b"\x10"  # the GID's length, as Zenoh's serializer prefixes a sequence
        + gid
    )
    assert decode_attachment(raw) == (1, 1_700_000_000_123_456_789, gid)
    assert attachment_seq(raw) == 1
    assert attachment_seq(b"\x01" + bytes(7)) is None  # the bridge's 8 bytes are not one
    assert attachment_seq(None) is None
    with pytest.raises(ValueError, match="33 bytes"):
        decode_attachment(raw[:-1])
    with pytest.raises(ValueError, match="length prefix"):
        decode_attachment(raw[:16] + b"\x0f" + raw[17:])
    with pytest.raises(ValueError, match="16 bytes"):
        encode_attachment(1, 0, b"short")
    assert Ros2Wire().seq_of(raw) == 1 and BridgeWire().seq_of(raw) is None
    assert BridgeWire().seq_of(struct.pack("<Q", 5)) == 5 and Ros2Wire().seq_of(bytes(8)) is None


def test_qos_strings():
    assert graph.DEFAULT_QOS.keyexpr() == "::,:,:,:,,"
    assert graph.Qos(graph.BEST_EFFORT, depth=5).keyexpr() == "2::,5:,:,:,,"
    assert graph.Qos(durability=graph.TRANSIENT_LOCAL, depth=1).keyexpr() == ":1:,1:,:,:,,"
    assert graph.Qos(history=graph.KEEP_ALL, depth=10).keyexpr() == "::2,10:,:,:,,"


ZID = "9edbead816a2e628c6ae5ac6d9169f39"


def test_graph_tokens():
    nn = graph.node_token(0, ZID, 3, "/tb0", "zencbf_agent")
    assert nn == f"@ros2_lv/0/{ZID}/3/3/NN/%/%tb0/zencbf_agent"
    assert graph.node_token(0, ZID, 0, "/", "zencbf_world") == (
        f"@ros2_lv/0/{ZID}/0/0/NN/%/%/zencbf_world"
    )
    mp = graph.endpoint_token(
        "MP", 0, ZID, 3, 4, "/tb0", "zencbf_agent", "/tb0/cmd_vel", "geometry_msgs/msg/TwistStamped"
    )
    assert mp == (
        f"@ros2_lv/0/{ZID}/3/4/MP/%/%tb0/zencbf_agent/%tb0%cmd_vel/"
        "geometry_msgs::msg::dds_::TwistStamped_/RIHS01_"
        + ROS2_HASHES["geometry_msgs/msg/TwistStamped"]
        + "/::,:,:,:,,"
    )
    ent = graph.parse_token(mp)
    assert (ent.kind, ent.namespace, ent.node) == ("MP", "/tb0", "zencbf_agent")
    assert ent.topic == "/tb0/cmd_vel" and ent.id == 4 and ent.nid == 3
    assert ent.type_name == "geometry_msgs/msg/TwistStamped" and ent.qos == "::,:,:,:,,"
    assert graph.parse_token(nn).kind == "NN"
    bad_kind = f"@ros2_lv/0/{ZID}/3/3/XX/%/%tb0/n"
    for bad in ("@ros2_lv/0/x", bad_kind, mp + "/extra", "a/b/c/d/e/f/g/h/i"):
        with pytest.raises(ValueError):
            graph.parse_token(bad)
    with pytest.raises(ValueError, match="MP"):
        graph.endpoint_token("NN", 0, ZID, 0, 1, "/", "n", "/t", "std_msgs/msg/Header")


def test_agent_tokens_on_each_wire():
    wire = Ros2Wire()
    assert wire.agent_of_token(f"@ros2_lv/0/{ZID}/3/3/NN/%/%tb0/zencbf_agent") == "tb0"
    assert wire.agent_of_token(f"@ros2_lv/0/{ZID}/3/3/NN/%/%tb0/other_node") is None
    assert wire.agent_of_token(f"@ros2_lv/0/{ZID}/3/3/NN/%/%lab%tb0/zencbf_agent") is None
    lab = Ros2Wire("/lab")
    assert lab.agent_of_token(f"@ros2_lv/0/{ZID}/3/3/NN/%/%lab%tb0/zencbf_agent") == "tb0"
    assert wire.agents_token_expr == "@ros2_lv/0/*/*/*/NN/*/*/zencbf_agent"
    bridge = BridgeWire("zencbf")
    assert bridge.agent_of_token("zencbf/tb0/agent") == "tb0"
    assert bridge.agents_token_expr == "zencbf/*/agent"


def test_gid_is_xxh3_128_of_the_token_low_half_first():
    # XXH3-128 of the empty input is 0x99aa06d3014798d86001c324468d497f (xxHash's test vector).
    assert graph.gid_of("") == bytes.fromhex("7f498d4624c30160d8984701d306aa99")
    assert len(graph.gid_of("@ros2_lv/0/x/0/0/NN/%/%/n")) == 16
