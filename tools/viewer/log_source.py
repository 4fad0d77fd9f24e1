"""A recorded MCAP log decoded into a :class:`tools.viewer.model.RunState` for replay."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from tools.log.mcap_read import LogReader
from tools.viewer.model import RunState

#: message types the viewer decodes (the rest of a log is skipped unread)
VIEWED_TYPES: frozenset[str] = frozenset(
    {
        "geometry_msgs/msg/PoseStamped",
        "geometry_msgs/msg/PointStamped",
        "sensor_msgs/msg/LaserScan",
        "zencbf_msgs/msg/FilterRecord",
        "zencbf_msgs/msg/StaticMap",
        "zencbf_msgs/msg/WorldEvent",
        "rosgraph_msgs/msg/Clock",
    }
)


@dataclass
class LoadedLog:
    """A decoded log: the state, its recorded key prefix and what could not be read."""

    path: str
    prefix: str
    state: RunState
    problems: list[str] = field(default_factory=list)


def load_log(path: str | os.PathLike[str]) -> LoadedLog:
    """Read every viewed message of the log at ``path`` (a truncated file is fine).

    Raises :class:`tools.log.mcap_read.McapLogError` for a file that is not MCAP, and
    ValueError (saying what the file holds) when it has no zencbf pose at all.
    """
    from schemas import codec
    from tools.log.recorder import recorded_owner_topic, recorded_prefix

    reader = LogReader(path)
    state = RunState()
    prefix: str | None = None
    topics: set[str] = set()
    for topic, schema_name, _log_time, _pub, data in reader.messages():
        topics.add(topic)
        if prefix is None:
            prefix = recorded_prefix(reader.metadata, topic)
        if schema_name not in VIEWED_TYPES:
            continue
        try:
            owner, kind = recorded_owner_topic(reader.metadata, topic)
            msg = codec.decode(schema_name, data)
        except Exception:  # a foreign key or a malformed payload: count it, go on
            state.undecodable += 1
            continue
        state.ingest(owner, kind, msg)
    if (
        prefix is None
        or state.time_span() == (0.0, 0.0)
        and not any(len(tr.pose) for tr in state.robots.values())
    ):
        shown = ", ".join(sorted(topics)[:5]) or "none"
        raise ValueError(
            f"{os.fspath(path)} holds no zencbf robot poses (topics: {shown}); "
            "is it a log recorded by `zencbf record` or `zencbf run`?"
        )
    problems = list(reader.problems)
    if state.undecodable:
        problems.append(f"{state.undecodable} message(s) could not be decoded and were skipped")
    return LoadedLog(os.fspath(path), prefix, state, problems)
