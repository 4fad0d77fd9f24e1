"""Print a generated scenario as TOML: ``zencbf scenario swap --n N --radius R``.

``swap``: N robots evenly on a circle of radius R (m), each driving to the
antipode; ``--perturb P`` moves each start by up to P metres at random
(``--seed``) to break the symmetry. The output is validated before it is
printed; exit status 2 (with the reason on stderr) when it would be invalid,
e.g. robots overlapping at the start.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from schemas.scenario import ScenarioError, swap_scenario_toml


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(title="generators", metavar="KIND", dest="kind")
    swap = sub.add_parser("swap", help="N robots on a circle swap to the antipodes")
    swap.add_argument("--n", type=int, required=True, help="number of robots")
    swap.add_argument("--radius", type=float, required=True, help="circle radius (m)")
    swap.add_argument("--perturb", type=float, default=0.0, help="max start displacement (m)")
    swap.add_argument("--seed", type=int, default=0, help="seed of the perturbation")
    swap.add_argument("--duration", type=float, help="simulated seconds (default: from radius)")
    swap.add_argument("--name", help="scenario name (default: swap<N>)")
    swap.add_argument("-o", "--output", help="write to this file instead of stdout")


def main(args: argparse.Namespace) -> int:
    if args.kind != "swap":
        print(
            "usage: zencbf scenario swap --n N --radius R [--perturb P] [--seed S]", file=sys.stderr
        )
        return 2
    try:
        text = swap_scenario_toml(
            args.n,
            args.radius,
            args.perturb,
            args.seed,
            name=args.name,
            duration=args.duration,
        )
    except ScenarioError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.output:
        Path(args.output).write_text(text + "\n", encoding="utf-8")
    else:
        print(text)
    return 0
