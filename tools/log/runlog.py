"""A recorded run as per-robot time series: :class:`RunLog` and :func:`load_run`.

Reads an MCAP log of ``zencbf run`` or ``zencbf record`` (through
:mod:`tools.log.mcap_read`, so a file without summary reads too) and decodes the poses,
scans, filter records, goals, map and events into time-sorted arrays. The report
(:mod:`tools.log.report`) and the figures (:mod:`tools.log.plot`) both read runs through it.

Time is simulation time (the messages' header stamps) in seconds; messages that do not
decode are counted (``RunLog.undecodable``), not fatal.
"""

from __future__ import annotations

import json
import os
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from schemas import codec
from schemas.helpers import yaw_of
from tools.log.mcap_read import LogReader
from tools.log.recorder import METADATA_NAME, recorded_owner_topic, recorded_prefix
from world.outcome import FAULT_STATUSES

POSE = "geometry_msgs/msg/PoseStamped"
SCAN = "sensor_msgs/msg/LaserScan"
FILTER = "zencbf_msgs/msg/FilterRecord"
GOAL = "geometry_msgs/msg/PointStamped"
MAP = "zencbf_msgs/msg/StaticMap"
EVENT = "zencbf_msgs/msg/WorldEvent"
CMD = "geometry_msgs/msg/TwistStamped"
#: columns of :attr:`RobotSeries.filter`
FILTER_COLUMNS = 8


@dataclass
class RobotSeries:
    """Time series of one robot, each a 1-D float array; times in s (simulation time).

    ``pose``: columns t, x, y, theta (m, rad), shape (n, 4). ``scan``: t and the closest
    return (m), shape (n, 2). ``filter``: t, k_cir, hold (0/1), |u|, |u_nom| (m/s), k_sts
    (m/s), controller fault (0/1: status in :data:`world.outcome.FAULT_STATUSES`),
    circulation sense (+1, -1; 0 not reported), shape (n, 8). ``mode`` and ``event``: the
    filter records' mode and transition event, string arrays of shape (n,) in the rows'
    order (empty strings where the controller reports none).
    ``goal``: (x, y) in m or None (the last one); ``goals``: every
    goal message, columns t, x, y, shape (g, 3). ``cmd``: the commands (``cmd_vel``),
    columns t (the stamp of the pose they answer), v (m/s), omega (rad/s), shape (c, 3).
    ``variant``: the filter's variant.
    """

    name: str
    pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    scan: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    filter: np.ndarray = field(default_factory=lambda: np.zeros((0, FILTER_COLUMNS)))
    mode: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    event: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=object))
    goal: tuple[float, float] | None = None
    goals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    variant: str = ""
    cmd: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))


@dataclass
class RunLog:
    """What the figures (and the report) need from one log."""

    path: str
    prefix: str
    robots: dict[str, RobotSeries]
    static_map: Any | None = None
    events: list[Any] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    speed_limit: float | None = None
    robot_radius: float | None = None
    undecodable: int = 0
    problems: list[str] = field(default_factory=list)


def goal_at(series: RobotSeries, t: np.ndarray) -> np.ndarray:
    """(n, 2) goal (m) in force at each time of ``t`` (s, shape (n,)): the latest goal
    message at or before it; before the first, or with none sent, the map's goal
    (``series.goal``; NaN without one)."""
    g = series.goals
    out = np.full((t.size, 2), np.nan)
    if not g.shape[0] and series.goal is not None:
        out[:] = series.goal
    if g.shape[0]:
        idx = np.searchsorted(g[:, 0], t, side="right") - 1
        ok = idx >= 0
        out[ok] = g[idx[ok], 1:3]
    return out


def _stamp_s(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def find_number(tree: Any, names: Iterable[str]) -> float | None:
    """The first number stored under one of ``names`` anywhere in a nested dict/list."""
    wanted = set(names)
    stack = [tree]
    while stack:
        node = stack.pop(0)
        if isinstance(node, dict):
            for k, v in node.items():
                if k in wanted and isinstance(v, int | float) and not isinstance(v, bool):
                    return float(v)
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return None


def _speed_limit(metadata: dict[str, dict[str, str]], static_map: Any | None) -> float | None:
    meta = metadata.get(METADATA_NAME, {})
    names = ("speed_limit", "u_m")
    for key in ("run", "params", "filter"):
        if key in meta:
            try:
                value = find_number(json.loads(meta[key]), names)
            except ValueError:
                value = None
            if value is not None:
                return value
    for text in (meta.get("scenario_toml"), getattr(static_map, "scenario_toml", None)):
        if text:
            try:
                value = find_number(tomllib.loads(text), names)
            except tomllib.TOMLDecodeError:
                value = None
            if value is not None:
                return value
    return None


def _row(schema_name: str, t: float, msg: Any) -> tuple[str, list[float]] | None:
    """The series row one robot message adds: ``(series name, row)`` (see RobotSeries)."""
    if schema_name == POSE:
        p = msg.pose
        return "pose", [t, p.position.x, p.position.y, yaw_of(p.orientation)]
    if schema_name == SCAN:
        ranges = np.asarray(msg.ranges, dtype=np.float64)
        ranges = ranges[np.isfinite(ranges)]
        return "scan", [t, float(ranges.min()) if ranges.size else float(msg.range_max)]
    if schema_name == FILTER:
        u, u_nom = float(np.hypot(*msg.u[:2])), float(np.hypot(*msg.u_nom[:2]))
        fault = float(msg.status in FAULT_STATUSES)
        row = [t, msg.k_cir, float(msg.hold), u, u_nom, msg.k_sts, fault, float(msg.sense)]
        return "filter", row
    if schema_name == CMD:
        return "cmd", [t, msg.twist.linear.x, msg.twist.angular.z]
    if schema_name == GOAL:
        return "goals", [t, msg.point.x, msg.point.y]
    return None


class _Reading:
    """What :func:`load_run` gathers while it reads a log, message by message."""

    def __init__(self) -> None:
        self.rows: dict[str, dict[str, list[list[float]]]] = {}
        self.variants: dict[str, str] = {}
        self.labels: dict[str, list[tuple[str, str]]] = {}  # robot -> (mode, event) per record
        self.static_map: Any = None
        self.events: list[Any] = []
        self.undecodable = 0

    def take(self, owner: str, schema_name: str, data: bytes) -> None:
        try:
            msg = codec.decode(schema_name, data)
        except Exception:
            self.undecodable += 1
            return
        if schema_name == MAP:
            self.static_map = msg
        elif schema_name == EVENT:
            self.events.append(msg)
        else:
            name, row = _row(schema_name, _stamp_s(msg.header), msg)
            self.rows.setdefault(owner, {}).setdefault(name, []).append(row)
            if schema_name == FILTER:
                self.variants[owner] = msg.variant
                self.labels.setdefault(owner, []).append((msg.mode, msg.event))

    def robots(self) -> dict[str, RobotSeries]:
        """Every robot's series, sorted by time; the map's goals where none was sent."""
        m = self.static_map
        goals = {
            o: (r["goals"][-1][1], r["goals"][-1][2])
            for o, r in self.rows.items()
            if r.get("goals")
        }
        if m is not None:
            flat = np.asarray(m.robot_goals, dtype=np.float64)
            for i, name in enumerate(m.robot_names):
                if 2 * i + 1 < flat.size:
                    goals.setdefault(name, (float(flat[2 * i]), float(flat[2 * i + 1])))
        out: dict[str, RobotSeries] = {}
        for name in sorted(set(self.rows) | set(getattr(m, "robot_names", []) or [])):
            if name == "world":
                continue
            r = self.rows.get(name, {})
            filt, order = _sorted_order(r.get("filter", []), FILTER_COLUMNS)
            labels = np.array(self.labels.get(name, []), dtype=object).reshape(-1, 2)[order]
            out[name] = RobotSeries(
                name=name,
                pose=_sorted(r.get("pose", []), 4),
                scan=_sorted(r.get("scan", []), 2),
                filter=filt,
                mode=labels[:, 0],
                event=labels[:, 1],
                goal=goals.get(name),
                goals=_sorted(r.get("goals", []), 3),
                variant=self.variants.get(name, ""),
                cmd=_sorted(r.get("cmd", []), 3),
            )
        return out


def load_run(path: str | os.PathLike[str]) -> RunLog:
    """Decode the poses, scans, filter records, commands, goals, map and events of a log.

    Raises :class:`tools.log.mcap_read.McapLogError` if the file is unreadable, and
    ValueError if it holds no zencbf messages at all (a foreign MCAP).
    """
    reader = LogReader(path)
    got = _Reading()
    prefix: str | None = None
    topics_seen: set[str] = set()
    for topic, schema_name, _log_time, _pub, data in reader.messages():
        topics_seen.add(topic)
        if prefix is None:
            prefix = recorded_prefix(reader.metadata, topic)
        if schema_name not in (POSE, SCAN, FILTER, GOAL, MAP, EVENT, CMD):
            continue
        try:
            owner, _topic = recorded_owner_topic(reader.metadata, topic)
        except ValueError:
            continue
        got.take(owner, schema_name, data)
    if prefix is None or not (got.rows or got.static_map):
        shown = ", ".join(sorted(topics_seen)[:5]) or "none"
        raise ValueError(
            f"{os.fspath(path)} holds no zencbf messages (topics: {shown}); "
            "is it a log recorded by `zencbf record` or `zencbf run`?"
        )
    return RunLog(
        path=os.fspath(path),
        prefix=prefix,
        robots=got.robots(),
        static_map=got.static_map,
        events=got.events,
        metadata=dict(reader.metadata),
        speed_limit=_speed_limit(reader.metadata, got.static_map),
        robot_radius=getattr(got.static_map, "robot_radius", 0.0) or None,
        undecodable=got.undecodable,
        problems=list(reader.problems),
    )


def _sorted_order(rows: list[list[float]], width: int) -> tuple[np.ndarray, np.ndarray]:
    """``rows`` as an array sorted by time (column 0, stable), and the order used."""
    if not rows:
        return np.zeros((0, width)), np.zeros(0, dtype=int)
    a = np.asarray(rows, dtype=np.float64)
    order = np.argsort(a[:, 0], kind="stable")
    return a[order], order


def _sorted(rows: list[list[float]], width: int) -> np.ndarray:
    return _sorted_order(rows, width)[0]
