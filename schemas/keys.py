"""The Zenoh key layout.

Per robot: ``<prefix>/<robot>/scan|pose|goal|cmd_vel|filter``; run-wide:
``<prefix>/world/clock|map|events|tf``. The default prefix is ``"zencbf"``; a
prefix may have several chunks (``"lab/zencbf"``). Robot names match
``[a-z0-9_]+`` and ``"world"`` is reserved.

The message helpers of ``schemas.helpers`` (``pose_msg``, ``yaw_of``, ...) are
re-exported here so that callers need one import for keys and payloads.
"""

from __future__ import annotations

import re

from schemas.helpers import (  # noqa: F401 - re-exported
    clock_msg,
    header,
    point_msg,
    point_xy,
    pose_msg,
    pose_xy_yaw,
    quaternion_from_yaw,
    scan_msg,
    stamp_of,
    transform_msg,
    twist_msg,
    twist_v_omega,
    yaw_of,
)

DEFAULT_PREFIX = "zencbf"
#: The reserved second chunk of run-wide keys.
WORLD = "world"

#: topic -> message type, for the topics every robot has
ROBOT_TOPICS: dict[str, str] = {
    "scan": "sensor_msgs/msg/LaserScan",
    "pose": "geometry_msgs/msg/PoseStamped",
    "goal": "geometry_msgs/msg/PointStamped",
    "cmd_vel": "geometry_msgs/msg/TwistStamped",
    "filter": "zencbf_msgs/msg/FilterRecord",
}
#: topic -> message type, for the run-wide topics under ``<prefix>/world/``
WORLD_TOPICS: dict[str, str] = {
    "clock": "rosgraph_msgs/msg/Clock",
    "map": "zencbf_msgs/msg/StaticMap",
    "events": "zencbf_msgs/msg/WorldEvent",
    "tf": "tf2_msgs/msg/TFMessage",
}

_ROBOT_RE = re.compile(r"[a-z0-9_]+")
_CHUNK_RE = re.compile(r"[A-Za-z0-9_.\-]+")


def validate_robot_name(name: str) -> str:
    """Return ``name`` if it is a valid robot name, else raise ``ValueError`` saying why."""
    if not isinstance(name, str) or _ROBOT_RE.fullmatch(name) is None:
        raise ValueError(
            f"robot name {name!r} is not valid: use lower-case letters, digits and '_' only"
        )
    if name == WORLD:
        raise ValueError("robot name 'world' is reserved for the run-wide keys; pick another")
    return name


def is_valid_robot_name(name: str) -> bool:
    """Whether ``name`` can be a robot name (``[a-z0-9_]+``, not ``"world"``)."""
    try:
        validate_robot_name(name)
    except ValueError:
        return False
    return True


def validate_prefix(prefix: str) -> str:
    """Return ``prefix`` if it is a usable key prefix (chunks of ``[A-Za-z0-9_.-]``)."""
    if not isinstance(prefix, str) or not all(_CHUNK_RE.fullmatch(c) for c in prefix.split("/")):
        raise ValueError(
            f"key prefix {prefix!r} is not valid: use '/'-separated chunks of letters, digits,"
            " '_', '.', '-' (no wildcards, no empty chunks)"
        )
    return prefix


def _check_robot_topic(topic: str) -> None:
    if topic not in ROBOT_TOPICS:
        raise ValueError(f"{topic!r} is not a robot topic; robot topics: {', '.join(ROBOT_TOPICS)}")


def robot_key(prefix: str, robot: str, topic: str) -> str:
    """``<prefix>/<robot>/<topic>`` for one of ``ROBOT_TOPICS``."""
    _check_robot_topic(topic)
    return f"{validate_prefix(prefix)}/{validate_robot_name(robot)}/{topic}"


#: the liveliness token an agent holds while it runs: ``<prefix>/<robot>/agent``
AGENT_TOKEN = "agent"


def agent_token_key(prefix: str, robot: str) -> str:
    """The liveliness key of ``robot``'s agent; ``robot`` "*" gives every agent's."""
    return f"{prefix}/{robot}/{AGENT_TOKEN}"


def recorder_token_key(prefix: str) -> str:
    """The liveliness key a recorder holds once it records ``<prefix>/**`` (a verbatim
    ``@`` chunk: no robot name can take it, and ``<prefix>/**`` does not match it)."""
    return f"{prefix}/@recorder"


def world_key(prefix: str, topic: str) -> str:
    """``<prefix>/world/<topic>`` for one of ``WORLD_TOPICS``."""
    if topic not in WORLD_TOPICS:
        raise ValueError(f"{topic!r} is not a world topic; world topics: {', '.join(WORLD_TOPICS)}")
    return f"{validate_prefix(prefix)}/{WORLD}/{topic}"


def all_robots_key(prefix: str, topic: str) -> str:
    """Key expression matching ``topic`` of every robot: ``<prefix>/*/<topic>``."""
    _check_robot_topic(topic)
    return f"{validate_prefix(prefix)}/*/{topic}"


def everything_key(prefix: str) -> str:
    """Key expression matching every key of the run: ``<prefix>/**``."""
    return f"{validate_prefix(prefix)}/**"


def parse_key(prefix: str, key: str) -> tuple[str, str]:
    """``<prefix>/<robot>/<topic>`` -> ``(robot, topic)``; run-wide keys give ``("world", topic)``.

    Raises ``ValueError`` for a key outside ``prefix`` or not in the layout.
    """
    head = validate_prefix(prefix) + "/"
    if not key.startswith(head):
        raise ValueError(f"key {key!r} is not under the prefix {prefix!r}")
    parts = key[len(head) :].split("/")
    if len(parts) != 2:
        raise ValueError(f"key {key!r} is not <prefix>/<robot or world>/<topic>")
    owner, topic = parts
    if owner == WORLD:
        if topic not in WORLD_TOPICS:
            raise ValueError(f"key {key!r}: {topic!r} is not a world topic")
    elif topic not in ROBOT_TOPICS:
        raise ValueError(f"key {key!r}: {topic!r} is not a robot topic")
    else:
        validate_robot_name(owner)
    return owner, topic


def message_type_for_topic(topic: str) -> str:
    """The message type (``"pkg/msg/Type"``) carried by a robot or world topic."""
    found = ROBOT_TOPICS.get(topic) or WORLD_TOPICS.get(topic)
    if found is None:
        known = ", ".join([*ROBOT_TOPICS, *WORLD_TOPICS])
        raise ValueError(f"unknown topic {topic!r}; topics: {known}")
    return found


def message_type_for_key(prefix: str, key: str) -> str:
    """The message type carried on ``key`` (see ``parse_key``)."""
    return message_type_for_topic(parse_key(prefix, key)[1])
