"""``zencbf report FILE.mcap [--json] [--holds]``: the per-robot summary of a run, from its
log alone (and with ``--holds`` every hold of every robot, :mod:`tools.log.holds`).

Everything is recomputed from what crossed the wire, independently of the world
process's own bookkeeping, so the report cross-checks the run's summary:

* ``reached``/``t_reach``: the first pose whose look-ahead point (``lookahead`` m ahead of
  the centre) is within 0.05 m of the goal in force at that stamp;
* ``min_clearance``: from every pose and the map: body surface to the nearest obstacle
  edge, disc or other robot body (m), capped at the LiDAR range minus the radius, as the
  world does;
* ``contacts``: ``contact_start`` events (a robot-robot contact counts once per pair in
  the total); ``agent_lost``/``restarts``: ``agent_lost``/``agent_joined`` events;
* ``path_length``: the centre's travel between consecutive poses (m);
* ``circulation_s``, ``slowdown``, ``failure`` (``deadlock``/``livelock``/``late``),
  ``deadlock_at``, ``controller_faults``: from the filter records and poses, by the one
  definition of a run's outcome (:mod:`world.outcome`), fed as the world feeds it.

A truncated log (a killed recorder) is read as far as it goes; the report then covers
that part of the run and says so.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from schemas.geometry import segment_distances
from schemas.robot import GOAL_TOLERANCE, LOOKAHEAD
from schemas.scenario import Expect, ScenarioError, parse_scenario
from tools.log import holds
from tools.log.mcap_read import McapLogError
from tools.log.recorder import METADATA_NAME
from tools.log.runlog import RunLog, goal_at, load_run
from world import outcome


def _aligned_poses(run: RunLog) -> tuple[list[float], np.ndarray]:
    """Every pose stamp (s, sorted) and the (stamps, robots, 2) centres (m), NaN where a
    robot's pose at that stamp is not in the log; robots in ``run.robots`` order."""
    names = list(run.robots)
    stamps = sorted({round(t, 9) for s in run.robots.values() for t in s.pose[:, 0]})
    index = {t: k for k, t in enumerate(stamps)}
    pos = np.full((len(stamps), len(names), 2), np.nan)
    for j, n in enumerate(names):
        p = run.robots[n].pose
        rows = [index[round(t, 9)] for t in p[:, 0]]
        pos[rows, j] = p[:, 1:3]
    return stamps, pos


def _clearances(run: RunLog, pos: np.ndarray, horizon: float, radius: float) -> dict[str, float]:
    """Minimum clearance of each robot over all its poses (m); ``pos`` from
    :func:`_aligned_poses`."""
    m = run.static_map
    segments = np.asarray(m.segments, dtype=float).reshape(-1, 4)
    discs = np.asarray(m.circles, dtype=float).reshape(-1, 3)
    names = list(run.robots)
    flat = pos.reshape(-1, 2)
    best = np.full(flat.shape[0], horizon)
    valid = ~np.isnan(flat[:, 0])
    if segments.size and valid.any():
        best[valid] = np.minimum(best[valid], segment_distances(flat[valid], segments).min(1))
    if discs.size and valid.any():
        d = np.hypot(
            flat[valid, None, 0] - discs[None, :, 0], flat[valid, None, 1] - discs[None, :, 1]
        )
        best[valid] = np.minimum(best[valid], (d - discs[None, :, 2]).min(1))
    best = best.reshape(pos.shape[:2])
    if len(names) > 1:
        d = np.hypot(
            pos[:, :, None, 0] - pos[:, None, :, 0], pos[:, :, None, 1] - pos[:, None, :, 1]
        )
        d[:, np.arange(len(names)), np.arange(len(names))] = np.inf
        best = np.fmin(best, np.nanmin(np.where(np.isnan(d), np.inf, d), axis=2) - radius)
    clear = best - radius
    return {n: float(np.nanmin(clear[:, j])) for j, n in enumerate(names)}


def _reach(series: Any) -> tuple[float | None, float]:
    """(t_reach s or None, final distance m) of one robot from its poses and goals."""
    p = series.pose
    if not p.shape[0]:
        return None, math.nan
    look = p[:, 1:3] + LOOKAHEAD * np.column_stack([np.cos(p[:, 3]), np.sin(p[:, 3])])
    goal = goal_at(series, p[:, 0])
    gap = look - goal
    near = np.flatnonzero(gap[:, 0] ** 2 + gap[:, 1] ** 2 <= GOAL_TOLERANCE**2)
    t_reach = float(round(p[near[0], 0], 9)) if near.size else None
    return t_reach, float(np.hypot(*gap[-1]))


def _books(
    run: RunLog, stamps: list[float], pos: np.ndarray, t_reach: dict[str, float | None], dt: float
) -> tuple[dict[str, outcome.RobotBook], np.ndarray | None]:
    """The outcome's books of every robot, fed as the world feeds them: each filter record
    before the last stamp, and the stall check at every stamp; and the final motion."""
    end = stamps[-1] if stamps else 0.0
    books = {n: outcome.RobotBook() for n in run.robots}
    for n, s in run.robots.items():
        book = books[n]
        book.variant = s.variant
        for (t, _k_cir, hold, u, u_nom, k_sts, fault, _sense), mode in zip(
            s.filter, s.mode, strict=True
        ):
            if t >= end - 1e-9:
                continue  # answers the final state, after the last step
            book.add_record(
                stamp=float(t),
                variant=s.variant,
                hold=hold > 0.5,
                k_sts=float(k_sts),
                speed=float(u),
                nominal_speed=float(u_nom),
                status=outcome.FAULT_STATUSES[0] if fault > 0.5 else "",
                period=dt,
                reached_at=t_reach[n],
                mode=str(mode),
            )
    for n, s in run.robots.items():  # the commands the world applied at each tick
        sent = {round(float(t), 9): (float(v), float(w)) for t, v, w in s.cmd}
        for t in stamps[:-1]:  # the last stamp is the final state: nothing applied
            v, w = sent.get(round(t, 9), (0.0, 0.0))
            if not (math.isfinite(v) and math.isfinite(w)):
                v = w = 0.0
            books[n].add_command(t=t, v=v, omega=w, period=dt, reached_at=t_reach[n])
    watch = outcome.StallWatch(len(run.robots), dt)
    ordered = [books[n] for n in run.robots]
    for k, t in enumerate(stamps):
        at = [t_reach[n] for n in run.robots]
        reached = [r if r is not None and r <= t else None for r in at]
        outcome.watch_tick(watch, ordered, pos[k], t, reached)
    return books, watch.moved()


def summarize(run: RunLog) -> dict:
    """The summary of ``run``: the world's summary (:func:`world.outcome.run_summary`)
    recomputed from the log. ``timeouts`` and ``bad_messages`` are the world's own and
    not in a log: they read None here.

    Long on purpose: gathers each field of the summary from the log in the order the world's summary
    lists them.
    """
    if run.static_map is None:
        raise ValueError(f"{run.path} has no map message (zencbf_msgs/StaticMap); not a run log?")
    try:
        sc = parse_scenario(run.static_map.scenario_toml, source=f"{run.path} (map)")
        horizon, dt, expect = sc.lidar.range, sc.dt, sc.expect
    except ScenarioError:
        horizon, dt, expect = 0.5, 0.02, Expect()
    radius = float(run.static_map.robot_radius or 0.1)
    stamps, pos = _aligned_poses(run)
    clearance = _clearances(run, pos, horizon, radius)
    contact_starts: dict[str, list[str]] = {n: [] for n in run.robots}
    lost = dict.fromkeys(run.robots, 0)
    joined = dict.fromkeys(run.robots, 0)
    for ev in run.events:
        if ev.robot not in run.robots:
            continue
        if ev.kind == "contact_start":
            contact_starts[ev.robot].append(ev.other)
        elif ev.kind == "agent_lost":
            lost[ev.robot] += 1
        elif ev.kind == "agent_joined":
            joined[ev.robot] += 1
    reach = {n: _reach(s) for n, s in run.robots.items()}
    books, moved_last = _books(run, stamps, pos, {n: r[0] for n, r in reach.items()}, dt)
    robots = []
    for j, (n, s) in enumerate(run.robots.items()):
        p = s.pose
        book = books[n]
        book.agent_lost, book.restarts = lost[n], max(0, joined[n] - 1)
        obstacle = sum(o.startswith("obstacles[") for o in contact_starts[n])
        moved = None if moved_last is None or math.isnan(moved_last[j]) else float(moved_last[j])
        entry = outcome.robot_summary(
            n,
            book,
            t_reach=reach[n][0],
            final_distance=reach[n][1],
            min_clearance=clearance.get(n, math.inf),
            obstacle_contacts=obstacle,
            robot_contacts=len(contact_starts[n]) - obstacle,
            path_length=float(np.hypot(*np.diff(p[:, 1:3], axis=0).T).sum())
            if p.shape[0] > 1
            else 0.0,
            moved_last=moved,
        )
        entry["timeouts"] = entry["bad_messages"] = None
        robots.append(entry)
    contacts = sum(r["obstacle_contacts"] for r in robots)
    contacts += sum(r["robot_contacts"] for r in robots) // 2
    finished = any(ev.kind == "run_finished" for ev in run.events)
    summary = outcome.run_summary(
        scenario_name=run.static_map.scenario,
        expect=expect,
        robots=robots,
        contacts=contacts,
        sim_s=float(stamps[-1]) if stamps else 0.0,
        ticks=len(stamps) - 1 if stamps else 0,
        clock=_run_clock(run),
        wall_s=math.nan,
        loop_s=0.0,
        latency_s=[],
        events=[
            {
                "t": ev.header.stamp.sec + ev.header.stamp.nanosec * 1e-9,
                "kind": ev.kind,
                "robot": ev.robot,
                "other": ev.other,
            }
            for ev in run.events
        ],
    )
    summary.update(
        success=bool(robots) and summary["success"],
        complete=finished and not run.problems,
        problems=list(run.problems),
        log=run.path,
    )
    return summary


def _run_clock(run: RunLog) -> str:
    """The clock the run used, from the run parameters the launcher recorded, if any."""
    raw = run.metadata.get(METADATA_NAME, {}).get("run")
    if raw:
        try:
            return str(json.loads(raw).get("clock", ""))
        except (ValueError, AttributeError):
            return ""
    return ""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", metavar="FILE.mcap", help="a log written by `zencbf run`/`record`")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--holds",
        action="store_true",
        help="also list every hold of every robot (tools.log.holds): start, end, sense, d0, "
        "closest and farthest goal distance, what ended it; with --json under 'holds'",
    )


def main(args: argparse.Namespace) -> int:
    from tools.launch.run import format_table

    try:
        run = load_run(args.log)
        summary = summarize(run)
    except (McapLogError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    spans = holds.spans_by_robot(run.robots) if args.holds else None
    if args.json:
        out = summary if spans is None else {**summary, "holds": holds.as_json(spans)}
        print(json.dumps(out, indent=2))
        return 0
    table = format_table(summary).splitlines()
    table[-1 - len(summary["violations"])] = (
        f"{summary['scenario']}: {'success' if summary['success'] else 'FAILED'}; "
        f"sim {summary['sim_s']:.2f} s; contacts {summary['contacts']} (from {args.log})"
    )
    print("\n".join(table))
    if not summary["complete"]:
        print("note: the log ends before the run finished; this covers what it holds")
    for p in summary["problems"]:
        print(f"note: {p}")
    if spans is not None:
        print(holds.format_spans(spans))
    return 0
