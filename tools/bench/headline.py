"""``zencbf bench all [--steps-dir DIR] [--quick] [--json]``: every headline number in one table.

Runs the other benchmarks as separate processes (so each starts clean) and prints one
markdown table: filter step (median and p99, us) over each reference step file; world
step (physics + every LiDAR scan, ms) for N = 4, 16, 64 robots; the lockstep real-time
factor of whole distributed runs with 4, 16 and 32 agent processes; and the
scan-to-command latency (p50, p99) of those runs. ``--quick`` runs 10 simulated seconds
once per size instead of the median of three 20 s runs.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

WORLD_SIZES = (4, 16, 64)
RUN_SIZES = (4, 16, 32)


def _bench(*args: str) -> dict:
    out = subprocess.run(
        [sys.executable, "-m", "tools.cli", "bench", *args, "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    if out.returncode != 0:
        raise RuntimeError(f"zencbf bench {' '.join(args)} failed: {out.stderr.strip()[-400:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def machine() -> str:
    """One line about this machine (CPU model, cores, Python)."""
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, Python {platform.python_version()}"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--steps-dir", default="tests/data", help="where *_steps.npz are")
    parser.add_argument("--quick", action="store_true", help="one short run per size")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def main(args: argparse.Namespace) -> int:
    rows: list[tuple[str, str, str]] = []
    result: dict = {"machine": machine(), "filter": {}, "world": {}, "run": {}}
    for f in sorted(Path(args.steps_dir).glob("*_steps.npz")):
        r = _bench("filter", str(f))
        result["filter"][f.stem] = r
        rows.append((f"filter step, {f.stem}", f"{r['median_us']:.1f} us", f"{r['p99_us']:.1f} us"))
    for n in WORLD_SIZES:
        r = _bench("world", "--robots", str(n))
        result["world"][n] = r
        rows.append(
            (f"world step, {n} robots", f"{r['median_ms']:.3f} ms", f"{r['p99_ms']:.3f} ms")
        )
    run_args = ["--duration", "10", "--repeat", "1"] if args.quick else ["--repeat", "3"]
    for n in RUN_SIZES:
        r = _bench("run", "--swap", str(n), *run_args)
        result["run"][n] = r
        rows.append(
            (f"lockstep swap, {n} agent processes", f"{r['realtime_factor']:.2f}x real time", "")
        )
        rows.append(
            (
                f"scan-to-command, {n} agents",
                f"p50 {r['latency_p50_ms']:.2f} ms",
                f"p99 {r['latency_p99_ms']:.2f} ms",
            )
        )
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"machine: {result['machine']}\n")
    print("| benchmark | median | p99 |\n|---|---|---|")
    for name, med, p99 in rows:
        print(f"| {name} | {med} | {p99} |")
    return 0
