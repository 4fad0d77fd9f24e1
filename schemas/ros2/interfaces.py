"""How real robots speak ROS 2, per robot: topic names and message types of scan, pose, cmd_vel.

zencbf's own topics are ``/<robot>/scan`` (LaserScan), ``/<robot>/pose`` (PoseStamped) and
``/<robot>/cmd_vel`` (TwistStamped). A robot of another kind gets an entry in an
interface file (TOML), e.g. the paper's TurtleBot3s::

    [robots.tb0]
    pose = { topic = "/tb3_0/pos", type = "geometry_msgs/msg/Pose2D" }
    scan = "/tb3_0/scan_filtered"
    cmd_vel = { topic = "/tb3_0/cmd_vel", type = "geometry_msgs/msg/Twist" }

``pose`` may be ``geometry_msgs/msg/PoseStamped``, ``geometry_msgs/msg/Pose2D`` or
``nav_msgs/msg/Odometry``; ``cmd_vel`` ``geometry_msgs/msg/TwistStamped`` or
``geometry_msgs/msg/Twist``; ``scan`` is always a LaserScan (any name). The converters
here turn what such a robot sends into zencbf's own bytes and back, so the agent runs
unchanged: a Pose2D (no stamp) is stamped with the time it is received (ns since the
epoch, the clock a real robot's scans are stamped with), an Odometry keeps its stamp
(its receive time when that is zero); a command goes out as a Twist without its stamp.
"""

from __future__ import annotations

import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from schemas import keys
from schemas.codec import decode, encode
from schemas.fastenc import PoseEncoder
from schemas.helpers import yaw_from_quaternion
from schemas.messages import Odometry, Pose2D, Time, Twist, Vector3
from schemas.peek import peek_pose, peek_twist
from schemas.ros2.names import validate_topic_name

#: zencbf topic -> the message types a robot may use for it (the first is zencbf's own)
ALLOWED_TYPES: dict[str, tuple[str, ...]] = {
    "scan": ("sensor_msgs/msg/LaserScan",),
    "pose": ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/Pose2D", "nav_msgs/msg/Odometry"),
    "cmd_vel": ("geometry_msgs/msg/TwistStamped", "geometry_msgs/msg/Twist"),
}


class InterfaceError(ValueError):
    """An interface file that cannot be used; the message names the entry and the fix."""


@dataclass(frozen=True)
class Endpoint:
    """One robot topic as the robot speaks it: ROS name and message type."""

    topic: str
    type_name: str


@dataclass(frozen=True)
class RobotInterface:
    """The topics of one robot that differ from zencbf's own (topic -> :class:`Endpoint`)."""

    endpoints: dict[str, Endpoint] = field(default_factory=dict)


def parse_interfaces(
    data: dict[str, Any], *, source: str = "interfaces"
) -> dict[str, RobotInterface]:
    """``{"robots": {name: {topic: "/name" | {"topic": ..., "type": ...}}}}`` -> interfaces."""
    robots = data.get("robots")
    extra = set(data) - {"robots"}
    if not isinstance(robots, dict) or extra:
        raise InterfaceError(
            f"{source}: expected only a [robots.<name>] table per robot, got keys {sorted(data)}"
        )
    out: dict[str, RobotInterface] = {}
    names: dict[str, str] = {}
    for robot, entries in robots.items():
        where = f"{source}: robots.{robot}"
        try:
            keys.validate_robot_name(robot)
        except ValueError as exc:
            raise InterfaceError(f"{where}: {exc}") from None
        if not isinstance(entries, dict):
            raise InterfaceError(f"{where}: expected a table of scan/pose/cmd_vel entries")
        eps: dict[str, Endpoint] = {}
        for topic, spec in entries.items():
            if topic not in ALLOWED_TYPES:
                raise InterfaceError(
                    f"{where}.{topic}: only {', '.join(ALLOWED_TYPES)} can be remapped"
                )
            if isinstance(spec, str):
                spec = {"topic": spec}
            if not isinstance(spec, dict) or set(spec) - {"topic", "type"} or "topic" not in spec:
                raise InterfaceError(
                    f'{where}.{topic}: write "/ros/name" or {{ topic = "/ros/name", type = "..." }}'
                )
            type_name = spec.get("type", ALLOWED_TYPES[topic][0])
            if type_name not in ALLOWED_TYPES[topic]:
                raise InterfaceError(
                    f"{where}.{topic}.type: {type_name!r} is not supported; use one of "
                    + ", ".join(ALLOWED_TYPES[topic])
                )
            try:
                name = validate_topic_name(spec["topic"])
            except (ValueError, TypeError) as exc:
                raise InterfaceError(f"{where}.{topic}.topic: {exc}") from None
            if name in names:
                raise InterfaceError(f"{where}.{topic}: {name} is already {names[name]}")
            names[name] = f"robots.{robot}.{topic}"
            eps[topic] = Endpoint(name, type_name)
        out[robot] = RobotInterface(eps)
    return out


def load_interfaces(path: str | Path) -> dict[str, RobotInterface]:
    """Read an interface file (TOML, see the module docstring)."""
    try:
        data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise InterfaceError(f"cannot read interface file {path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InterfaceError(f"interface file {path} is not valid TOML: {exc}") from None
    return parse_interfaces(data, source=str(path))


# ---- converters ------------------------------------------------------------------------

_POSE_ENC = PoseEncoder("world")


def _stamp_now() -> Time:
    ns = time.time_ns()
    return Time(ns // 1_000_000_000, ns % 1_000_000_000)


def pose_to_own(type_name: str, payload: bytes) -> bytes:
    """A robot's pose (``type_name`` CDR) as zencbf's PoseStamped CDR (frame "world").

    Raises :class:`schemas.codec.DecodeError` for bytes that are not a ``type_name``.
    """
    if type_name == "geometry_msgs/msg/PoseStamped":
        return payload
    if type_name == "geometry_msgs/msg/Pose2D":
        p = decode(Pose2D, payload)
        return _POSE_ENC.encode(_stamp_now(), p.x, p.y, p.theta)
    if type_name == "nav_msgs/msg/Odometry":
        o = decode(Odometry, payload)
        stamp = o.header.stamp if (o.header.stamp.sec or o.header.stamp.nanosec) else _stamp_now()
        pos, q = o.pose.pose.position, o.pose.pose.orientation
        return _POSE_ENC.encode(stamp, pos.x, pos.y, yaw_from_quaternion(q.x, q.y, q.z, q.w))
    raise ValueError(f"no pose converter for {type_name}; use one of {ALLOWED_TYPES['pose']}")


def pose_from_own(type_name: str, payload: bytes) -> bytes:
    """zencbf's PoseStamped CDR as a ``type_name`` pose (for a world speaking to such robots)."""
    if type_name == "geometry_msgs/msg/PoseStamped":
        return payload
    sec, nsec, x, y, yaw = peek_pose(payload)
    if type_name == "geometry_msgs/msg/Pose2D":
        return encode(Pose2D(x, y, yaw))
    if type_name == "nav_msgs/msg/Odometry":
        from schemas.helpers import pose_msg

        o = Odometry()
        o.header.stamp, o.header.frame_id = Time(sec, nsec), "world"
        o.pose.pose = pose_msg(sec + nsec * 1e-9, "world", x, y, yaw).pose
        return encode(o)
    raise ValueError(f"no pose converter for {type_name}; use one of {ALLOWED_TYPES['pose']}")


def cmd_from_own(type_name: str, payload: bytes) -> bytes:
    """zencbf's TwistStamped command CDR as a ``type_name`` command."""
    if type_name == "geometry_msgs/msg/TwistStamped":
        return payload
    if type_name == "geometry_msgs/msg/Twist":
        _sec, _nsec, v, w = peek_twist(payload)
        return encode(Twist(Vector3(v, 0.0, 0.0), Vector3(0.0, 0.0, w)))
    raise ValueError(f"no command converter for {type_name}; use one of {ALLOWED_TYPES['cmd_vel']}")
