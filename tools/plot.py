"""``zencbf plot FILE.mcap -o DIR``: the paper's figures (Figs. 5-8 style) as PNG files.

Written into DIR:

* ``trajectories.png``: the map (obstacles of the ``<prefix>/world/map`` StaticMap), each
  robot's path from its poses, its start, its goal and its final footprint (robot radius).
* ``k_cir.png``: per robot, the circulation coefficient k_cir over time (FilterRecord),
  with the intervals where the circulation was held shaded.
* ``closest_return.png``: per robot, the closest LiDAR return (minimum of each scan's
  ranges) over time, against the robot radius.
* ``speed.png``: per robot, |u| (the filter's output) and |u_nom| over time, with the speed
  limit u_m when the log knows it (run metadata or the scenario file).

Time is simulation time (the messages' header stamps) in seconds. Everything is read from
the log alone; messages that do not decode are counted and reported, not fatal.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from schemas import codec
from tools.mcap_read import LogReader, McapLogError
from tools.recorder import METADATA_NAME, recorded_owner_topic, recorded_prefix

POSE = "geometry_msgs/msg/PoseStamped"
SCAN = "sensor_msgs/msg/LaserScan"
FILTER = "zencbf_msgs/msg/FilterRecord"
GOAL = "geometry_msgs/msg/PointStamped"
MAP = "zencbf_msgs/msg/StaticMap"
EVENT = "zencbf_msgs/msg/WorldEvent"
FIGURES = ("trajectories.png", "k_cir.png", "closest_return.png", "speed.png")


@dataclass
class RobotSeries:
    """Time series of one robot, each a 1-D float array; times in s (simulation time).

    ``pose``: columns t, x, y, theta (m, rad), shape (n, 4). ``scan``: t and the closest
    return (m), shape (n, 2). ``filter``: t, k_cir, hold (0/1), |u|, |u_nom| (m/s), k_sts
    (m/s), shape (n, 6). ``goal``: (x, y) in m or None (the last one); ``goals``: every
    goal message, columns t, x, y, shape (g, 3). ``variant``: the filter's variant.
    """

    name: str
    pose: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    scan: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    filter: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    goal: tuple[float, float] | None = None
    goals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    variant: str = ""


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


def _stamp_s(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def _yaw(q: Any) -> float:
    return 2.0 * math.atan2(q.z, q.w)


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


def load_run(path: str | os.PathLike[str]) -> RunLog:
    """Decode the poses, scans, filter records, goals, map and events of a log.

    Raises :class:`tools.mcap_read.McapLogError` if the file is unreadable, and
    ValueError if it holds no zencbf messages at all (a foreign MCAP).
    """

    reader = LogReader(path)
    rows: dict[str, dict[str, list[list[float]]]] = {}
    goals: dict[str, tuple[float, float]] = {}
    goal_log: dict[str, list[list[float]]] = {}
    variants: dict[str, str] = {}
    static_map = None
    events: list[Any] = []
    undecodable = 0
    prefix: str | None = None
    topics_seen: set[str] = set()
    for topic, schema_name, _log_time, _pub, data in reader.messages():
        topics_seen.add(topic)
        if prefix is None:
            prefix = recorded_prefix(reader.metadata, topic)
        if schema_name not in (POSE, SCAN, FILTER, GOAL, MAP, EVENT):
            continue
        try:
            owner, _topic = recorded_owner_topic(reader.metadata, topic)
        except ValueError:
            continue
        try:
            msg = codec.decode(schema_name, data)
        except Exception:
            undecodable += 1
            continue
        if schema_name == MAP:
            static_map = msg
            continue
        if schema_name == EVENT:
            events.append(msg)
            continue
        series = rows.setdefault(owner, {"pose": [], "scan": [], "filter": []})
        t = _stamp_s(msg.header)
        if schema_name == POSE:
            p = msg.pose
            series["pose"].append([t, p.position.x, p.position.y, _yaw(p.orientation)])
        elif schema_name == SCAN:
            ranges = np.asarray(msg.ranges, dtype=np.float64)
            ranges = ranges[np.isfinite(ranges)]
            closest = float(ranges.min()) if ranges.size else float(msg.range_max)
            series["scan"].append([t, closest])
        elif schema_name == FILTER:
            series["filter"].append(
                [
                    t,
                    msg.k_cir,
                    float(msg.hold),
                    float(np.hypot(*msg.u[:2])),
                    float(np.hypot(*msg.u_nom[:2])),
                    msg.k_sts,
                ]
            )
            variants[owner] = msg.variant
        elif schema_name == GOAL:
            goals[owner] = (msg.point.x, msg.point.y)
            goal_log.setdefault(owner, []).append([t, msg.point.x, msg.point.y])
    if prefix is None or not (rows or static_map):
        shown = ", ".join(sorted(topics_seen)[:5]) or "none"
        raise ValueError(
            f"{os.fspath(path)} holds no zencbf messages (topics: {shown}); "
            "is it a log recorded by `zencbf record` or `zencbf run`?"
        )
    if static_map is not None:
        flat = np.asarray(static_map.robot_goals, dtype=np.float64)
        for i, name in enumerate(static_map.robot_names):
            if 2 * i + 1 < flat.size:
                goals.setdefault(name, (float(flat[2 * i]), float(flat[2 * i + 1])))
    robots: dict[str, RobotSeries] = {}
    names = sorted(set(rows) | set(getattr(static_map, "robot_names", []) or []))
    for name in names:
        if name == "world":
            continue
        r = rows.get(name, {"pose": [], "scan": [], "filter": []})
        robots[name] = RobotSeries(
            name=name,
            pose=_sorted(r["pose"], 4),
            scan=_sorted(r["scan"], 2),
            filter=_sorted(r["filter"], 6),
            goal=goals.get(name),
            goals=_sorted(goal_log.get(name, []), 3),
            variant=variants.get(name, ""),
        )
    radius = getattr(static_map, "robot_radius", 0.0) or None
    return RunLog(
        path=os.fspath(path),
        prefix=prefix,
        robots=robots,
        static_map=static_map,
        events=events,
        metadata=dict(reader.metadata),
        speed_limit=_speed_limit(reader.metadata, static_map),
        robot_radius=radius,
        undecodable=undecodable,
        problems=list(reader.problems),
    )


def _sorted(rows: list[list[float]], width: int) -> np.ndarray:
    if not rows:
        return np.zeros((0, width))
    a = np.asarray(rows, dtype=np.float64)
    return a[np.argsort(a[:, 0], kind="stable")]


# -- figures ---------------------------------------------------------------------------------


def _draw_map(ax: Any, static_map: Any) -> None:
    from matplotlib.patches import Circle, Polygon

    sizes = np.asarray(static_map.polygon_sizes, dtype=int)
    pts = np.asarray(static_map.polygon_points, dtype=np.float64).reshape(-1, 2)
    start = 0
    for n in sizes:
        ax.add_patch(Polygon(pts[start : start + n], closed=True, fc="0.8", ec="0.3", lw=1))
        start += n
    circles = np.asarray(static_map.circles, dtype=np.float64).reshape(-1, 3)
    for cx, cy, r in circles:
        ax.add_patch(Circle((cx, cy), r, fc="0.8", ec="0.3", lw=1))
    if not sizes.size and not circles.size:
        segs = np.asarray(static_map.segments, dtype=np.float64).reshape(-1, 4)
        for x0, y0, x1, y1 in segs:
            ax.plot([x0, x1], [y0, y1], color="0.3", lw=1.5)


def _robot_axes(plt: Any, n: int, title: str, ylabel: str) -> tuple[Any, list[Any]]:
    fig, axes = plt.subplots(max(n, 1), 1, sharex=True, figsize=(7, 1.9 * max(n, 1) + 0.8))
    axes = list(np.atleast_1d(axes))
    fig.suptitle(title)
    for ax in axes:
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    return fig, axes


def plot_run(run: RunLog, out_dir: str | os.PathLike[str]) -> list[Path]:
    """Write the four figures of ``run`` into ``out_dir`` (created); return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    robots = list(run.robots.values())
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    radius = run.robot_radius

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)

    # trajectories over the map
    fig, ax = plt.subplots(figsize=(6.5, 6))
    if run.static_map is not None:
        _draw_map(ax, run.static_map)
    for i, r in enumerate(robots):
        c = colors[i % len(colors)]
        if len(r.pose):
            ax.plot(r.pose[:, 1], r.pose[:, 2], color=c, lw=1.5, label=r.name)
            ax.plot(*r.pose[0, 1:3], "o", color=c, ms=5)
            if radius:
                ax.add_patch(Circle(tuple(r.pose[-1, 1:3]), radius, fc="none", ec=c, lw=1))
        if r.goal is not None:
            ax.plot(*r.goal, "*", color=c, ms=12, mec="k", mew=0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    scenario = getattr(run.static_map, "scenario", "") or Path(run.path).stem
    ax.set_title(f"{scenario}: trajectories (o start, * goal)")
    if robots:
        ax.legend(loc="best", fontsize=8)
    ax.autoscale_view()
    save(fig, "trajectories.png")

    # k_cir
    fig, axes = _robot_axes(plt, len(robots), "circulation coefficient", "k_cir")
    for ax, r in zip(axes, robots, strict=False):
        f = r.filter
        if len(f):
            ax.plot(f[:, 0], f[:, 1], lw=1.2)
            ax.fill_between(
                f[:, 0],
                -1.05,
                1.05,
                where=f[:, 2] > 0.5,
                color="tab:orange",
                alpha=0.2,
                step="post",
                label="hold",
            )
            ax.legend(loc="best", fontsize=8)
        ax.set_ylim(-1.05, 1.05)
        ax.set_title(r.name, fontsize=9, loc="left")
    save(fig, "k_cir.png")

    # closest LiDAR return
    fig, axes = _robot_axes(plt, len(robots), "closest LiDAR return", "distance (m)")
    for ax, r in zip(axes, robots, strict=False):
        if len(r.scan):
            ax.plot(r.scan[:, 0], r.scan[:, 1], lw=1.2, label="closest return")
        if radius:
            ax.axhline(radius, color="tab:red", ls="--", lw=1, label=f"robot radius {radius} m")
        ax.set_ylim(bottom=0)
        ax.set_title(r.name, fontsize=9, loc="left")
        ax.legend(loc="best", fontsize=8)
    save(fig, "closest_return.png")

    # |u| vs |u_nom| vs the speed limit
    fig, axes = _robot_axes(plt, len(robots), "input magnitude", "speed (m/s)")
    for ax, r in zip(axes, robots, strict=False):
        f = r.filter
        if len(f):
            ax.plot(f[:, 0], f[:, 4], lw=1.0, color="0.5", label="|u_nom|")
            ax.plot(f[:, 0], f[:, 3], lw=1.2, label="|u|")
        if run.speed_limit is not None:
            ax.axhline(run.speed_limit, color="tab:red", ls="--", lw=1, label="u_m")
        ax.set_ylim(bottom=0)
        ax.set_title(r.name, fontsize=9, loc="left")
        ax.legend(loc="best", fontsize=8)
    save(fig, "speed.png")
    return written


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="FILE.mcap", help="the log to plot")
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="output directory")


def main(args: argparse.Namespace) -> int:
    try:
        run = load_run(args.input)
    except (McapLogError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    for problem in run.problems:
        print(f"note: {problem}", file=sys.stderr)
    if run.undecodable:
        print(f"note: {run.undecodable} messages did not decode and were left out", file=sys.stderr)
    for path in plot_run(run, args.output):
        print(path)
    return 0
