"""The ``zencbf`` command line.

Every subcommand lives in its own module, which defines
``add_arguments(parser: argparse.ArgumentParser) -> None`` and
``main(args: argparse.Namespace) -> int``. Only the module of the command being
run is imported, so ``zencbf agent`` does not pay for matplotlib or viser.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "run": (
        "tools.launch.run",
        "run a scenario through router, world and one agent process per robot",
    ),
    "router": ("tools.launch.router", "run a Zenoh router (every other process connects to it)"),
    "world": ("world.node", "run the world process: physics, LiDAR, clock"),
    "agent": ("agents.node", "run one robot's controller as its own process"),
    "scenarios": ("tools.launch.scenarios", "list the built-in scenarios"),
    "scenario": (
        "tools.launch.scenario_gen",
        "print a generated scenario (e.g. a circle swap) as TOML",
    ),
    "verify-steps": ("tools.bench.verify_steps", "replay a reference step-vector file open loop"),
    "suite": ("tools.suite.suite", "deadlock suite: scenario families x controllers"),
    "chaos": ("tools.net.chaos", "bounded soak: agents killed, router and recorder restarted"),
    "bench": ("tools.bench.command", "benchmarks: filter step, world step, codec, recorder"),
    "record": ("tools.log.record", "record every message on the network into an MCAP file"),
    "recover": (
        "tools.log.recover",
        "rewrite the readable part of a broken MCAP into a complete one",
    ),
    "replay": ("tools.log.replay", "republish an MCAP log over Zenoh at recorded timing"),
    "report": ("tools.log.report", "per-robot summary of a run, from its MCAP log alone"),
    "plot": ("tools.log.plot", "paper-style figures (PNG) from an MCAP log"),
    "view": ("tools.viewer.view", "browser viewer (viser) for a live run or a log"),
    "secure-config": ("tools.secure.cli", "write per-run logins, router ACL and Zenoh configs"),
}


def _add_command(sub: argparse._SubParsersAction, name: str) -> None:
    module_name, help_text = COMMANDS[name]
    module = importlib.import_module(module_name)
    parser = sub.add_parser(name, help=help_text, description=module.__doc__)
    module.add_arguments(parser)
    parser.set_defaults(_main=module.main)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Build the argument parser; with ``only``, import just that command's module."""
    parser = argparse.ArgumentParser(
        prog="zencbf", description="Distributed multi-robot testbed for CBF safety filters."
    )
    sub = parser.add_subparsers(title="commands", metavar="COMMAND")
    for name in COMMANDS if only is None else [only]:
        try:
            _add_command(sub, name)
        except ModuleNotFoundError as exc:
            ours = exc.name and exc.name.startswith(("tools", "world", "agents"))
            if only is not None or not ours:
                raise
            # A command whose module is not written yet is left out of the overview.
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    only = argv[0] if argv and argv[0] in COMMANDS else None
    parser = build_parser(only)
    args = parser.parse_args(argv)
    if not hasattr(args, "_main"):
        parser.print_help()
        return 2
    try:
        return int(args._main(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
