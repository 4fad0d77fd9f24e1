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
the log alone, through :mod:`tools.log.runlog`; messages that do not decode are counted and
reported, not fatal.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from tools.log.mcap_read import McapLogError
from tools.log.runlog import RunLog, load_run

FIGURES = ("trajectories.png", "k_cir.png", "closest_return.png", "speed.png")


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
    """Write the four figures of ``run`` into ``out_dir`` (created); return their paths.

    Long on purpose: the four figures' layouts, one after the other, read best in one place.
    """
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
