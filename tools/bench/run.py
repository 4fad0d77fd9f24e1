"""``zencbf bench run [SCENARIO] [--swap N] [--repeat K] [--json]``: whole distributed runs.

Runs the scenario through the real stack (router, world, one agent process per robot,
no recorder) ``--repeat`` times and reports, as medians over the runs: wall time
including start-up (s), the lockstep loop's real-time factor (simulated s per wall s,
start-up excluded) and the scan-to-command latency (ms, p50 and p99 over every command:
from the world publishing a scan to receiving the command that answers it).
``--swap N`` runs an N-robot circle swap (radius grows with N) instead of a named
scenario.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

from schemas.scenario import ScenarioError, load_scenario, parse_scenario
from tools.launch.run import RunConfig, run_scenario
from tools.launch.scenario_gen import swap_scenario_toml


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", nargs="?", default="swap4", help="scenario (default swap4)")
    parser.add_argument("--swap", type=int, metavar="N", help="an N-robot circle swap instead")
    parser.add_argument("--duration", type=float, help="simulated seconds (overrides)")
    parser.add_argument("--variant", help="filter variant for every robot")
    parser.add_argument("--repeat", type=int, default=3, help="runs to take the median of (3)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def swap_radius(n: int) -> float:
    """A circle radius (m) that leaves about 0.6 m of arc between neighbouring starts."""
    return max(0.75, 0.6 * n / (2.0 * 3.141592653589793))


def main(args: argparse.Namespace) -> int:
    try:
        if args.swap:
            text = swap_scenario_toml(args.swap, swap_radius(args.swap), name=f"swap{args.swap}")
            scenario = parse_scenario(text, source=f"swap --n {args.swap}")
        else:
            scenario = load_scenario(args.scenario)
        if args.duration is not None or args.variant is not None:
            scenario = scenario.with_overrides(duration=args.duration, variant=args.variant)
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    runs = []
    for _ in range(args.repeat):
        code, summary = run_scenario(RunConfig(scenario=scenario, progress=False))
        if summary is None:
            return 2
        runs.append(summary)
    med = statistics.median
    result = {
        "scenario": scenario.name,
        "robots": len(scenario.robots),
        "runs": len(runs),
        "sim_s": med(r["sim_s"] for r in runs),
        "wall_s": med(r["wall_s"] for r in runs),
        "realtime_factor": med(r["realtime_factor"] for r in runs),
        "latency_p50_ms": med(r["scan_to_command"]["p50_ms"] for r in runs),
        "latency_p99_ms": med(r["scan_to_command"]["p99_ms"] for r in runs),
        "success": all(r["success"] for r in runs),
        "timeouts": sum(x["timeouts"] for r in runs for x in r["robots"]),
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['scenario']} ({result['robots']} agent processes), median of "
            f"{result['runs']} runs: {result['sim_s']:.2f} sim s in {result['wall_s']:.2f} s wall "
            f"(start-up included); lockstep {result['realtime_factor']:.2f}x real time; "
            f"scan-to-command p50 {result['latency_p50_ms']:.2f} ms, "
            f"p99 {result['latency_p99_ms']:.2f} ms"
        )
    return 0
