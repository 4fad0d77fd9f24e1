"""Wall time of one full filter step over a step-vector file.

Replays the file open loop (as ``zencbf verify-steps`` does) and times every
``SafetyFilter.step`` (scan interpretation, thinning, GP fit and query,
circulation, QP, unicycle map) with ``time.perf_counter_ns``; statistics are over
the steps with obstacles in range (at least one return in the scan), pooled over
robots and repeats. The first pass is a warm-up and is not counted. Beside the wall
times, the mean CPU time of a step (``time.thread_time_ns``; less inflated than wall
time by other jobs on the machine), over those steps and over every step of the file
(what a robot's filter costs per step of that run on average).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter

import numpy as np

from agents.filter import SafetyFilter
from agents.params import VARIANTS, FilterParams
from agents.qp import BACKENDS
from tools.bench.verify_steps import StepFile, StepFileError, load_step_file


def time_steps(
    step_file: StepFile,
    *,
    variant: str = "ce-cbf-paper",
    qp_backend: str = "osqp",
    repeat: int = 3,
    cpu: dict[str, float] | None = None,
) -> tuple[np.ndarray, list[str]]:
    """Step times (us) of the steps with a return in range, and who answered each one's QP
    (``StepRecord.qp_solver``: "osqp", "exact", "precheck"). ``cpu``, when given, gets
    the mean CPU time of a step (us): ``in_range_mean_us`` over those steps and
    ``all_steps_mean_us`` over every timed step."""
    params = FilterParams.from_mapping({"variant": variant}, base=step_file.params)
    a = step_file.arrays
    pos, theta, ranges = a["pos"], a["theta"], a["ranges"]
    has_return = (ranges < step_file.max_range).any(axis=-1)
    times: list[float] = []
    solvers: list[str] = []
    cpu_in_range = cpu_all = 0
    counted = 0
    for rep in range(repeat + 1):
        for r in range(step_file.robots):
            f = SafetyFilter(
                params, rays=ranges.shape[2], max_range=step_file.max_range, qp_backend=qp_backend
            )
            goal = tuple(step_file.goals[r])
            for t in range(step_file.steps):
                pose = (float(pos[t, r, 0]), float(pos[t, r, 1]), float(theta[t, r]))
                scan = ranges[t, r]
                c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
                _, rec = f.step(scan, pose, goal)
                dt = time.perf_counter_ns() - t0
                dc = time.thread_time_ns() - c0
                if rep:
                    cpu_all += dc
                    counted += 1
                if rep and has_return[t, r]:
                    cpu_in_range += dc
                    times.append(dt * 1e-3)
                    solvers.append(rec.qp_solver)
    if cpu is not None:
        cpu["in_range_mean_us"] = cpu_in_range * 1e-3 / max(1, len(times))
        cpu["all_steps_mean_us"] = cpu_all * 1e-3 / max(1, counted)
    return np.asarray(times), solvers


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="step-vector archive (.npz)")
    parser.add_argument("--variant", default="ce-cbf-paper", choices=VARIANTS)
    parser.add_argument("--qp-backend", default="osqp", choices=BACKENDS)
    parser.add_argument("--repeat", type=int, default=3, help="timed passes over the file")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def main(args: argparse.Namespace) -> int:
    if args.repeat < 1:
        print("bench filter: --repeat must be at least 1", file=sys.stderr)
        return 2
    try:
        sf = load_step_file(args.file, variant=args.variant)
    except StepFileError as exc:
        print(f"bench filter: {exc}", file=sys.stderr)
        return 2
    cpu: dict[str, float] = {}
    times, solvers = time_steps(
        sf, variant=args.variant, qp_backend=args.qp_backend, repeat=args.repeat, cpu=cpu
    )
    if len(times) == 0:
        print("bench filter: no step has an obstacle in range", file=sys.stderr)
        return 2
    out = {
        "file": str(args.file),
        "variant": args.variant,
        "qp_backend": args.qp_backend,
        "steps": int(len(times)),
        "repeat": args.repeat,
        "median_us": float(np.median(times)),
        "p99_us": float(np.percentile(times, 99)),
        "mean_us": float(times.mean()),
        "max_us": float(times.max()),
        "min_us": float(times.min()),
        "cpu_mean_us": cpu["in_range_mean_us"],
        "cpu_mean_us_all_steps": cpu["all_steps_mean_us"],
        "qp_solver_counts": dict(Counter(solvers)),
        # a step whose QP OSQP did not deliver pays for both solvers
        "median_us_by_solver": {
            k: float(np.median(times[[s == k for s in solvers]])) for k in sorted(set(solvers))
        },
        "load_avg_1min": os.getloadavg()[0],  # other work on the machine inflates the times
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(
            f"{out['file']}: {out['steps']} timed steps ({args.repeat} passes), "
            f"variant {args.variant}, QP {args.qp_backend}"
        )
        print(
            f"  median {out['median_us']:.1f} us  p99 {out['p99_us']:.1f} us  "
            f"mean {out['mean_us']:.1f} us  min {out['min_us']:.1f}  max {out['max_us']:.1f} us"
        )
        print(
            f"  CPU mean {out['cpu_mean_us']:.1f} us over these steps, "
            f"{out['cpu_mean_us_all_steps']:.1f} us over every step of the file"
        )
        print(f"  load average {out['load_avg_1min']:.2f} (other processes inflate the times)")
        counts = out["qp_solver_counts"]
        print(
            "  answers by "
            + ", ".join(
                f"{k or 'none'}: {counts[k]} (median {v:.1f} us)"
                for k, v in out["median_us_by_solver"].items()
            )
        )
    return 0
