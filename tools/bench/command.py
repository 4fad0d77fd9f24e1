"""Benchmarks: ``zencbf bench filter|world|codec|record ...``.

Speed and memory targets of the project live here, never in timed tests.
Each benchmark is its own module with ``add_arguments`` and ``main``.
"""

from __future__ import annotations

import argparse
import importlib

#: benchmark name -> (module, help)
BENCHMARKS: dict[str, tuple[str, str]] = {
    "filter": ("tools.bench.filter", "wall time of one full filter step over a step-vector file"),
    "world": ("tools.bench.world", "wall time of one world step (physics + LiDAR) for N robots"),
    "codec": ("tools.bench.codec", "encode/decode time of the wire messages"),
    "record": ("tools.bench.record", "recorder throughput in messages per second"),
    "run": ("tools.bench.run", "wall time and latency of a whole distributed run"),
    "view": ("tools.bench.view", "viewer update cost for N robots"),
    "scale": ("tools.bench.scale", "real-time factor, latency, CPU, memory per robot, N = 4..128"),
    "network": ("tools.bench.network", "swap4 across namespaces against delay and loss"),
    "all": ("tools.bench.headline", "every headline number in one table"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(title="benchmarks", metavar="BENCH")
    for name, (module_name, help_text) in BENCHMARKS.items():
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            continue
        p = sub.add_parser(name, help=help_text, description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(_bench_main=module.main)


def main(args: argparse.Namespace) -> int:
    if not hasattr(args, "_bench_main"):
        print("usage: zencbf bench {" + ",".join(BENCHMARKS) + "} ...")
        return 2
    return int(args._bench_main(args) or 0)
