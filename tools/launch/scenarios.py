"""List the built-in scenarios, or check and summarise one scenario (built-in or file).

``zencbf scenarios`` lists every built-in with its robot count, duration and
description. ``zencbf scenarios NAME_OR_PATH`` validates that scenario and
prints a summary (``--toml`` prints its TOML instead). Exit status 2 when the
scenario is invalid, with every problem and its key path on stderr.
"""

from __future__ import annotations

import argparse
import json
import sys

from schemas.scenario import Scenario, ScenarioError, builtin_names, load_scenario


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario", nargs="?", help="built-in name or .toml path to check and summarise"
    )
    out = parser.add_mutually_exclusive_group()
    out.add_argument("--toml", action="store_true", help="print the scenario's TOML")
    out.add_argument("--json", action="store_true", help="print JSON instead of text")


def describe(s: Scenario) -> dict[str, object]:
    """JSON-ready summary of a scenario."""
    return {
        "name": s.name,
        "description": s.description,
        "robots": s.robot_names(),
        "obstacles": len(s.obstacles),
        "duration": s.duration,
        "dt": s.dt,
        "lidar": {"rays": s.lidar.rays, "range": s.lidar.range, "period": s.lidar.period},
        "filter": s.filter,
        "expect": {
            "reach_all_within": s.expect.reach_all_within,
            "max_contacts": s.expect.max_contacts,
        },
    }


def main(args: argparse.Namespace) -> int:
    if args.scenario is None:
        return _list(as_json=args.json)
    try:
        s = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(exc, file=sys.stderr)
        return 2
    if args.toml:
        print(s.source_text, end="" if s.source_text.endswith("\n") else "\n")
    elif args.json:
        print(json.dumps(describe(s), indent=2))
    else:
        d = describe(s)
        print(f"{s.name}: {s.description}")
        print(f"  robots     {len(s.robots)}: {', '.join(s.robot_names())}")
        print(f"  obstacles  {len(s.obstacles)}")
        print(f"  duration   {s.duration:g} s, dt {s.dt:g} s")
        print(f"  lidar      {s.lidar.rays} rays, {s.lidar.range:g} m, every {s.lidar.period:g} s")
        print(f"  filter     {json.dumps(s.filter)}")
        print(f"  expect     {json.dumps(d['expect'])}")
    return 0


def _list(*, as_json: bool) -> int:
    rows = []
    for name in builtin_names():
        try:
            rows.append(describe(load_scenario(name)))
        except ScenarioError as exc:  # a broken built-in is a bug: say so, keep listing
            print(exc, file=sys.stderr)
            return 1
    if as_json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        robots = len(r["robots"])  # type: ignore[arg-type]
        print(
            f"{r['name']:<{width}}  {robots:>2} robots  {r['duration']:>5g} s  {r['description']}"
        )
    return 0
