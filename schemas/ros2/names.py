"""ROS 2 names and rmw_zenoh's data keys.

A ROS topic ``/tb0/scan`` of type ``sensor_msgs/msg/LaserScan`` travels on the Zenoh key
``<domain>/tb0/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_<64 hex>``: the domain id,
the topic without its leading slash, the DDS type name and the type hash. rmw_zenoh
(rolling, jazzy, kilted) builds it the same way (``TopicInfo`` in its liveliness_utils).
"""

from __future__ import annotations

import os
import re

from schemas.msgdef import normalize_type_name
from schemas.ros2.typehash import type_hash

#: environment variable ROS 2 reads the domain id from
DOMAIN_ENV = "ROS_DOMAIN_ID"
#: rmw_zenoh accepts domain ids up to this (as Zenoh key chunks any number would do)
MAX_DOMAIN_ID = 232

_TOKEN_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def dds_type_name(type_name: str) -> str:
    """``"sensor_msgs/msg/LaserScan"`` -> ``"sensor_msgs::msg::dds_::LaserScan_"``."""
    pkg, sub, typ = normalize_type_name(type_name).split("/")
    return f"{pkg}::{sub}::dds_::{typ}_"


def ros_type_name(dds_name: str) -> str:
    """The inverse of :func:`dds_type_name` (``ValueError`` if ``dds_name`` is not one)."""
    parts = dds_name.split("::")
    if len(parts) != 4 or parts[2] != "dds_" or not parts[3].endswith("_"):
        raise ValueError(f"{dds_name!r} is not a DDS type name like 'pkg::msg::dds_::Type_'")
    return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"


def validate_topic_name(name: str) -> str:
    """Return ``name`` if it is a fully qualified ROS name (``/a/b_c``), else raise ValueError."""
    tokens = name.split("/")
    if (
        not name.startswith("/")
        or len(tokens) < 2
        or not all(_TOKEN_RE.fullmatch(t) for t in tokens[1:])
    ):
        raise ValueError(
            f"{name!r} is not a fully qualified ROS name: write '/' then '/'-separated tokens of"
            " letters, digits and '_', each starting with a letter (e.g. '/tb0/scan')"
        )
    return name


def join_name(*parts: str) -> str:
    """``join_name("/lab", "tb0", "scan")`` -> ``"/lab/tb0/scan"`` (empty parts are skipped)."""
    tokens = [t for p in parts for t in p.split("/") if t]
    return validate_topic_name("/" + "/".join(tokens))


def domain_id(value: str | int | None = None) -> int:
    """The ROS domain id: ``value``, else ``$ROS_DOMAIN_ID``, else 0 (ValueError if not 0-232)."""
    raw = os.environ.get(DOMAIN_ENV, "") if value is None else value
    if raw == "":
        return 0
    try:
        dom = int(raw)
    except ValueError:
        raise ValueError(f"ROS domain id {raw!r} is not an integer; use 0 to 232") from None
    if not 0 <= dom <= MAX_DOMAIN_ID:
        raise ValueError(f"ROS domain id {dom} is out of range; use 0 to 232")
    return dom


def data_key(domain: int, topic: str, type_name: str) -> str:
    """The Zenoh key rmw_zenoh publishes ``topic`` (``/tb0/scan``) of ``type_name`` on."""
    t = validate_topic_name(topic).strip("/")
    return f"{domain}/{t}/{dds_type_name(type_name)}/{type_hash(type_name)}"


def parse_data_key(key: str) -> tuple[int, str, str, str]:
    """``key`` -> (domain, topic ``/a/b``, type ``pkg/msg/Type``, hash); ValueError if not one."""
    parts = key.split("/")
    if len(parts) < 4 or not parts[0].isdigit() or not parts[-1].startswith("RIHS01_"):
        raise ValueError(f"{key!r} is not an rmw_zenoh data key <domain>/<topic>/<type>/<hash>")
    return int(parts[0]), "/" + "/".join(parts[1:-2]), ros_type_name(parts[-2]), parts[-1]
