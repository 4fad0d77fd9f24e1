"""Time of one full world step for N robots: physics, all LiDAR scans, their encoding.

The map is a square room with robots on a grid (0.6 m apart) and an obstacle at
every grid corner (alternating small boxes and discs), so each robot has walls
and discs within LiDAR range. Robots wander (v = 0.2 m/s, a slowly turning
omega) and bump into things. Each timed step is ``Sim.step``, then ``Sim.scans``, then
encoding every robot's scan and pose into the bytes the world puts on the wire (the
world's own encoders, :mod:`schemas.fastenc`); each phase's wall time
(``time.perf_counter_ns``) and CPU time (``time.thread_time_ns``) are taken; the first
``--warmup`` steps are not counted. The CPU time per robot-step is the figure to compare
on a loaded machine: another job's preemption inflates the wall time, much less the CPU
time.
"""

from __future__ import annotations

import argparse
import json
import math
import os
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
    """Per-step times (ms), shape (steps,) each: wall ``total`` = ``physics`` (Sim.step)
    + ``scans`` + ``encode``, and CPU ``cpu_physics``, ``cpu_scans``, ``cpu_encode``."""
    from schemas.fastenc import PoseEncoder
    from schemas.messages import Time
    from world.node import scan_encoders

    scenario = bench_scenario(robots)
    sim = Sim(scenario)
    scan_enc = scan_encoders(scenario)  # the world's own: the same bytes per robot
    pose_enc = PoseEncoder("world")
    phase = np.arange(robots, dtype=float)
    names = ("physics", "scans", "encode")
    wall: dict[str, list[float]] = {k: [] for k in names}
    cpu: dict[str, list[float]] = {k: [] for k in names}
    for k in range(steps + warmup):
        cmd = np.column_stack([np.full(robots, 0.2), 1.5 * np.sin(0.01 * k + phase)])
        w0, c0 = time.perf_counter_ns(), time.thread_time_ns()
        sim.step(cmd)
        w1, c1 = time.perf_counter_ns(), time.thread_time_ns()
        scans = sim.scans()
        w2, c2 = time.perf_counter_ns(), time.thread_time_ns()
        stamp = Time.from_sec(sim.time)
        for i, (x, y, th) in enumerate(sim.poses().tolist()):
            scan_enc[i].encode(stamp, scans[i])
            pose_enc.encode(stamp, x, y, th)
        w3, c3 = time.perf_counter_ns(), time.thread_time_ns()
        if k >= warmup:
            for key, (wa, wb, ca, cb) in zip(
                names, ((w0, w1, c0, c1), (w1, w2, c1, c2), (w2, w3, c2, c3)), strict=True
            ):
                wall[key].append((wb - wa) * 1e-6)
                cpu[key].append((cb - ca) * 1e-6)
    out = {k: np.array(v) for k, v in wall.items()}
    out["total"] = out["physics"] + out["scans"] + out["encode"]
    out.update({f"cpu_{k}": np.array(v) for k, v in cpu.items()})
    return out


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
    per_rs = 1e3 / args.robots  # ms per step -> us per robot-step
    cpu = {k: float(np.mean(t[f"cpu_{k}"])) * per_rs for k in ("physics", "scans", "encode")}
    out = {
        "robots": args.robots,
        "steps": args.steps,
        "median_ms": float(np.median(t["total"])),
        "p99_ms": float(np.percentile(t["total"], 99)),
        "mean_ms": float(np.mean(t["total"])),
        "physics_median_ms": float(np.median(t["physics"])),
        "scans_median_ms": float(np.median(t["scans"])),
        "encode_median_ms": float(np.median(t["encode"])),
        "cpu_us_per_robot_step": {**cpu, "total": sum(cpu.values())},
        "load_average": os.getloadavg()[0],
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"world step, {args.robots} robots: median {out['median_ms']:.3f} ms, "
            f"p99 {out['p99_ms']:.3f} ms (physics+records {out['physics_median_ms']:.3f} ms, "
            f"scans {out['scans_median_ms']:.3f} ms, encode {out['encode_median_ms']:.3f} ms) "
            f"over {args.steps} steps\n"
            f"CPU per robot-step (mean): {cpu['physics'] + cpu['scans'] + cpu['encode']:.1f} us "
            f"(physics {cpu['physics']:.1f}, scans {cpu['scans']:.1f}, "
            f"encode {cpu['encode']:.1f}); load average (1 min) {out['load_average']:.1f}"
        )
    return 0
