"""Zenoh session configuration shared by every zencbf process.

It sits in ``schemas/`` (the bottom layer) because the world, the agents and the tools
all open sessions with it. Every process connects to one router through explicit
endpoints; multicast scouting is off unless a user-supplied config (``--zenoh-config``)
turns it on.
A standard ``zenohd`` may replace ``zencbf router``.
"""

from __future__ import annotations

import argparse
import json

import zenoh

from schemas.keys import DEFAULT_PREFIX
from schemas.wire import add_wire_arguments

#: The router endpoint every process connects to unless told otherwise.
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def add_zenoh_arguments(parser: argparse.ArgumentParser, *, listen: bool = False) -> None:
    """Add ``--connect``, ``--zenoh-config`` and ``--prefix`` (and ``--listen`` for routers)."""
    group = parser.add_argument_group("zenoh")
    if listen:
        group.add_argument(
            "--listen",
            action="append",
            metavar="ENDPOINT",
            help=f"endpoint to listen on (repeatable; default {DEFAULT_ENDPOINT})",
        )
    group.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"router endpoint to connect to (repeatable; default {DEFAULT_ENDPOINT})"
        if not listen
        else "other router endpoint to connect to (repeatable)",
    )
    group.add_argument(
        "--zenoh-config",
        metavar="FILE.json5",
        help="a standard Zenoh config file; --connect/--listen given here override its endpoints",
    )
    group.add_argument(
        "--prefix",
        default=DEFAULT_PREFIX,
        help=f"key prefix of this run (default {DEFAULT_PREFIX!r})",
    )
    add_wire_arguments(group)  # --wire bridge|ros2, --namespace


def make_config(
    *,
    mode: str = "client",
    connect: list[str] | None = None,
    listen: list[str] | None = None,
    config_file: str | None = None,
) -> zenoh.Config:
    """Build a Zenoh config.

    Without ``config_file``: ``mode`` (client, peer or router), multicast scouting off,
    ``connect`` defaulting to :data:`DEFAULT_ENDPOINT` for clients and peers and
    ``listen`` to :data:`DEFAULT_ENDPOINT` for routers, which also do not timestamp.
    With ``config_file`` that file is the base and only what is passed explicitly
    overrides it.
    """
    if config_file is not None:
        try:
            conf = zenoh.Config.from_file(config_file)
        except Exception as exc:  # zenoh raises ZError with the parser's message
            raise SystemExit(f"error: cannot read Zenoh config {config_file!r}: {exc}") from exc
    else:
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(mode))
        conf.insert_json5("scouting/multicast/enabled", "false")
        if mode == "router":
            listen = listen or [DEFAULT_ENDPOINT]
            # No zencbf process reads Zenoh's timestamps (stamps are in the messages): a
            # router need not stamp every sample it forwards.
            conf.insert_json5("timestamping/enabled", "false")
        else:
            connect = connect or [DEFAULT_ENDPOINT]
            # A client keeps retrying its router forever, so start order never matters.
            conf.insert_json5("connect/timeout_ms", "-1")
    if connect:
        conf.insert_json5("connect/endpoints", json.dumps(connect))
    if listen:
        conf.insert_json5("listen/endpoints", json.dumps(listen))
    return conf


def config_from_args(args: argparse.Namespace, *, mode: str = "client") -> zenoh.Config:
    """The config for a process from its parsed command line (see :func:`add_zenoh_arguments`)."""
    return make_config(
        mode=mode,
        connect=getattr(args, "connect", None),
        listen=getattr(args, "listen", None),
        config_file=getattr(args, "zenoh_config", None),
    )
