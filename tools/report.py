"""``zencbf report FILE.mcap [--json]``: the per-robot summary of a run, from its log alone.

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
* ``circulation_s``: simulated time whose filter record demanded circulation
  (``hold`` or ``k_sts > 0``).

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

from tools.mcap_read import McapLogError
from tools.runlog import RunLog, load_run
from world.lidar import segment_distances
from world.scenario import ScenarioError, parse_scenario

GOAL_TOLERANCE = 0.05
LOOKAHEAD = 0.06


def _goal_at(series: Any, t: np.ndarray, fallback: tuple[float, float] | None) -> np.ndarray:
    """(n, 2) goal in force at each time of ``t`` (the latest goal message at or before)."""
    g = series.goals
    out = np.full((t.size, 2), np.nan)
    if fallback is not None:
        out[:] = fallback
    if g.shape[0]:
        idx = np.searchsorted(g[:, 0], t, side="right") - 1
        ok = idx >= 0
        out[ok] = g[idx[ok], 1:3]
    return out


def _clearances(run: RunLog, horizon: float, radius: float) -> dict[str, float]:
    """Minimum clearance of each robot over all its poses (m)."""
    m = run.static_map
    segments = np.asarray(m.segments, dtype=float).reshape(-1, 4)
    discs = np.asarray(m.circles, dtype=float).reshape(-1, 3)
    names = list(run.robots)
    stamps = sorted({round(t, 9) for s in run.robots.values() for t in s.pose[:, 0]})
    index = {t: k for k, t in enumerate(stamps)}
    pos = np.full((len(stamps), len(names), 2), np.nan)
    for j, n in enumerate(names):
        p = run.robots[n].pose
        rows = [index[round(t, 9)] for t in p[:, 0]]
        pos[rows, j] = p[:, 1:3]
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


def summarize(run: RunLog) -> dict:
    """The summary of ``run`` (same fields as ``zencbf run --summary`` where they apply)."""
    if run.static_map is None:
        raise ValueError(f"{run.path} has no map message (zencbf_msgs/StaticMap); not a run log?")
    try:
        sc = parse_scenario(run.static_map.scenario_toml, source=f"{run.path} (map)")
        horizon, dt, expect = sc.lidar.range, sc.dt, sc.expect
    except ScenarioError:
        horizon, dt, expect = 0.5, 0.02, None
    radius = float(run.static_map.robot_radius or 0.1)
    clearance = _clearances(run, horizon, radius)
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
    robots = []
    end = max((s.pose[-1, 0] for s in run.robots.values() if s.pose.shape[0]), default=0.0)
    for n, s in run.robots.items():
        p = s.pose
        t_reach, final_distance = None, math.nan
        if p.shape[0]:
            look = p[:, 1:3] + LOOKAHEAD * np.column_stack([np.cos(p[:, 3]), np.sin(p[:, 3])])
            goal = _goal_at(s, p[:, 0], s.goal if not s.goals.shape[0] else None)
            gap = look - goal
            near = np.flatnonzero(gap[:, 0] ** 2 + gap[:, 1] ** 2 <= GOAL_TOLERANCE**2)
            t_reach = float(round(p[near[0], 0], 9)) if near.size else None
            final_distance = float(np.hypot(*gap[-1]))
        f = s.filter
        circulating = (f[:, 2] > 0.5) | (f[:, 5] > 0.0) if f.shape[0] else np.zeros(0, bool)
        obstacle = sum(o.startswith("obstacles[") for o in contact_starts[n])
        robots.append(
            {
                "name": n,
                "variant": s.variant,
                "reached": t_reach is not None,
                "t_reach": t_reach,
                "final_distance": final_distance,
                "min_clearance": clearance.get(n, math.inf),
                "contacts": len(contact_starts[n]),
                "obstacle_contacts": obstacle,
                "robot_contacts": len(contact_starts[n]) - obstacle,
                "path_length": float(np.hypot(*np.diff(p[:, 1:3], axis=0).T).sum())
                if p.shape[0] > 1
                else 0.0,
                "circulation_s": round(float(circulating[f[:, 0] < end - 1e-9].sum()) * dt, 9),
                "agent_lost": lost[n],
                "restarts": max(0, joined[n] - 1),
            }
        )
    contacts = sum(r["obstacle_contacts"] for r in robots)
    contacts += sum(r["robot_contacts"] for r in robots) // 2
    reached_all = bool(robots) and all(r["reached"] for r in robots)
    t_reach = {r["name"]: r["t_reach"] for r in robots}
    violations = expect.violations(t_reach, contacts) if expect is not None else []
    variants = sorted({r["variant"] for r in robots if r["variant"]})
    finished = any(ev.kind == "run_finished" for ev in run.events)
    return {
        "scenario": run.static_map.scenario,
        "variant": ",".join(variants),
        "success": reached_all and contacts == 0,
        "sim_s": round(float(end), 9),
        "wall_s": float("nan"),
        "contacts": contacts,
        "expect_ok": not violations,
        "violations": violations,
        "complete": finished and not run.problems,
        "problems": list(run.problems),
        "log": run.path,
        "robots": robots,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", metavar="FILE.mcap", help="a log written by `zencbf run`/`record`")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def main(args: argparse.Namespace) -> int:
    from tools.run import format_table

    try:
        summary = summarize(load_run(args.log))
    except (McapLogError, ValueError, OSError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary, indent=2))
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
    return 0
