"""Wall time of one full filter step over a step-vector file.

Replays the file open loop (as ``zencbf verify-steps`` does) and times every
``SafetyFilter.step`` (scan interpretation, thinning, GP fit and query,
circulation, QP, unicycle map) with ``time.perf_counter_ns``; statistics are over
the steps with obstacles in range (at least one return in the scan), pooled over
robots and repeats. The first pass is a warm-up and is not counted. Beside the wall
times, the mean CPU time of a step (``time.thread_time_ns``; less inflated than wall
time by other jobs on the machine), over those steps and over every step of the file
(what a robot's filter costs per step of that run on average).

Several ``--variant`` options are timed interleaved, one robot's sequence at a time
(order reversed every pass), so that other work on a shared machine weighs on each
alike: compare variants within one command, never across commands.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from collections.abc import Sequence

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
    (``StepRecord.qp_solver``: "osqp", "exact", "box", "precheck"). ``cpu``, when given,
    gets the mean CPU time of a step (us): ``in_range_mean_us`` over those steps and
    ``all_steps_mean_us`` over every timed step."""
    cpus: dict[str, dict[str, float]] = {}
    out = time_variants(step_file, [variant], qp_backend=qp_backend, repeat=repeat, cpu=cpus)
    if cpu is not None:
        cpu.update(cpus[variant])
    return out[variant]


def time_variants(
    step_file: StepFile,
    variants: Sequence[str],
    *,
    qp_backend: str = "osqp",
    repeat: int = 3,
    cpu: dict[str, dict[str, float]] | None = None,
) -> dict[str, tuple[np.ndarray, list[str]]]:
    """:func:`time_steps` of several variants, interleaved robot by robot: variant ->
    (step times in us, QP solver of each step). ``cpu``, when given, gets per variant the
    mean CPU times :func:`time_steps` describes."""
    params = {v: FilterParams.from_mapping({"variant": v}, base=step_file.params) for v in variants}
    a = step_file.arrays
    pos, theta, ranges = a["pos"], a["theta"], a["ranges"]
    has_return = (ranges < step_file.max_range).any(axis=-1)
    times: dict[str, list[float]] = {v: [] for v in variants}
    solvers: dict[str, list[str]] = {v: [] for v in variants}
    cpu_in_range = dict.fromkeys(variants, 0)
    cpu_all = dict.fromkeys(variants, 0)
    counted = dict.fromkeys(variants, 0)
    for rep in range(repeat + 1):
        for r in range(step_file.robots):
            for v in variants if rep % 2 == 0 else variants[::-1]:
                f = SafetyFilter(
                    params[v], rays=ranges.shape[2], max_range=step_file.max_range,
                    qp_backend=qp_backend,
                )  # fmt: skip
                goal = tuple(step_file.goals[r])
                for t in range(step_file.steps):
                    pose = (float(pos[t, r, 0]), float(pos[t, r, 1]), float(theta[t, r]))
                    scan = ranges[t, r]
                    c0, t0 = time.thread_time_ns(), time.perf_counter_ns()
                    _, rec = f.step(scan, pose, goal)
                    dt = time.perf_counter_ns() - t0
                    dc = time.thread_time_ns() - c0
                    if rep:
                        cpu_all[v] += dc
                        counted[v] += 1
                    if rep and has_return[t, r]:
                        cpu_in_range[v] += dc
                        times[v].append(dt * 1e-3)
                        solvers[v].append(rec.qp_solver)
    if cpu is not None:
        for v in variants:
            cpu[v] = {
                "in_range_mean_us": cpu_in_range[v] * 1e-3 / max(1, len(times[v])),
                "all_steps_mean_us": cpu_all[v] * 1e-3 / max(1, counted[v]),
            }
    return {v: (np.asarray(times[v]), solvers[v]) for v in variants}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="step-vector archive (.npz)")
    parser.add_argument(
        "--variant",
        action="append",
        choices=VARIANTS,
        help="variant to time (default ce-cbf-paper); repeat it to time several, interleaved",
    )
    parser.add_argument("--qp-backend", default="osqp", choices=BACKENDS)
    parser.add_argument("--repeat", type=int, default=3, help="timed passes over the file")
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object per variant, one per line"
    )


def _statistics(
    file: str,
    variant: str,
    args: argparse.Namespace,
    times: np.ndarray,
    solvers: list[str],
    cpu: dict[str, float],
) -> dict:
    return {
        "file": file,
        "variant": variant,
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


def main(args: argparse.Namespace) -> int:
    if args.repeat < 1:
        print("bench filter: --repeat must be at least 1", file=sys.stderr)
        return 2
    variants = args.variant or ["ce-cbf-paper"]
    if isinstance(variants, str):
        variants = [variants]
    variants = list(dict.fromkeys(variants))  # each once, in the order given
    try:
        sf = load_step_file(args.file, variant=variants[0])
    except StepFileError as exc:
        print(f"bench filter: {exc}", file=sys.stderr)
        return 2
    cpu: dict[str, dict[str, float]] = {}
    timed = time_variants(sf, variants, qp_backend=args.qp_backend, repeat=args.repeat, cpu=cpu)
    if len(timed[variants[0]][0]) == 0:
        print("bench filter: no step has an obstacle in range", file=sys.stderr)
        return 2
    for v in variants:
        out = _statistics(str(args.file), v, args, *timed[v], cpu[v])
        if args.json:
            print(json.dumps(out))
            continue
        print(
            f"{out['file']}: {out['steps']} timed steps ({args.repeat} passes), "
            f"variant {v}, QP {args.qp_backend}"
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
                f"{k or 'none'}: {counts[k]} (median {med:.1f} us)"
                for k, med in out["median_us_by_solver"].items()
            )
        )
    return 0
