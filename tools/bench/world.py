"""Wall time of one full world step for N robots: physics, all LiDAR scans, bookkeeping.

The map is a square room with robots on a grid (0.6 m apart) and an obstacle at
every grid corner (alternating small boxes and discs), so each robot has walls
and discs within LiDAR range. Robots wander (v = 0.2 m/s, a slowly turning
omega) and bump into things. Each timed step is ``Sim.step`` followed by
``Sim.scans`` (``time.perf_counter_ns``); the first ``--warmup`` steps are not
counted.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from schemas.scenario import Scenario, parse_scenario
from world.sim import Sim

SPACING = 0.6  #: m between neighbouring robots


def bench_scenario(robots: int) -> Scenario:
    """A room with ``robots`` robots on a grid and an obstacle at every grid corner."""
    cols = math.ceil(math.sqrt(robots))
    rows = math.ceil(robots / cols)
    lines = ['name = "bench"', "duration = 1000.0", "dt = 0.02", ""]
    w, h = cols * SPACING, rows * SPACING
    room = [[-0.05, -0.05], [w + 0.05, -0.05], [w + 0.05, h + 0.05], [-0.05, h + 0.05]]
    for a, b in zip(room, room[1:] + room[:1], strict=True):
        lines += ["[[obstacles]]", f"segment = [{a}, {b}]", ""]
    for r in range(rows + 1):
        for c in range(cols + 1):
            if 0 < r < rows and 0 < c < cols or (r + c) % 2 == 0:
                x, y = c * SPACING, r * SPACING
                if (r + c) % 2:
                    lines += ["[[obstacles]]", f"circle = {{ center = [{x}, {y}], radius = 0.08 }}"]
                else:
                    box = [
                        [x - 0.07, y - 0.07],
                        [x + 0.07, y - 0.07],
                        [x + 0.07, y + 0.07],
                        [x - 0.07, y + 0.07],
                    ]
                    lines += ["[[obstacles]]", f"polygon = {box}"]
                lines.append("")
    for k in range(robots):
        r, c = divmod(k, cols)
        x, y = (c + 0.5) * SPACING, (r + 0.5) * SPACING
        lines += [
            "[[robots]]",
            f'name = "r{k}"',
            f"start = [{x}, {y}, {0.7 * k % 6.283}]",
            f"goal = [{x}, {y}]",
            "",
        ]
    return parse_scenario("\n".join(lines), source="bench world")


def time_steps(robots: int, *, steps: int, warmup: int) -> dict[str, np.ndarray]:
    """Per-step wall times (ms): ``total`` = ``physics`` (Sim.step) + ``scans``."""
    sim = Sim(bench_scenario(robots))
    phase = np.arange(robots, dtype=float)
    total, physics, scans = [], [], []
    for k in range(steps + warmup):
        cmd = np.column_stack([np.full(robots, 0.2), 1.5 * np.sin(0.01 * k + phase)])
        t0 = time.perf_counter_ns()
        sim.step(cmd)
        t1 = time.perf_counter_ns()
        sim.scans()
        t2 = time.perf_counter_ns()
        if k >= warmup:
            total.append((t2 - t0) * 1e-6)
            physics.append((t1 - t0) * 1e-6)
            scans.append((t2 - t1) * 1e-6)
    return {"total": np.array(total), "physics": np.array(physics), "scans": np.array(scans)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=16, help="number of robots (default 16)")
    parser.add_argument("--steps", type=int, default=500, help="timed steps (default 500)")
    parser.add_argument("--warmup", type=int, default=50, help="untimed steps first")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def main(args: argparse.Namespace) -> int:
    if args.robots < 1 or args.steps < 1 or args.warmup < 0:
        print("bench world: --robots and --steps must be >= 1, --warmup >= 0")
        return 2
    t = time_steps(args.robots, steps=args.steps, warmup=args.warmup)
    out = {
        "robots": args.robots,
        "steps": args.steps,
        "median_ms": float(np.median(t["total"])),
        "p99_ms": float(np.percentile(t["total"], 99)),
        "mean_ms": float(np.mean(t["total"])),
        "physics_median_ms": float(np.median(t["physics"])),
        "scans_median_ms": float(np.median(t["scans"])),
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"world step, {args.robots} robots: median {out['median_ms']:.3f} ms, "
            f"p99 {out['p99_ms']:.3f} ms (physics+records {out['physics_median_ms']:.3f} ms, "
            f"scans {out['scans_median_ms']:.3f} ms) over {args.steps} steps"
        )
    return 0
