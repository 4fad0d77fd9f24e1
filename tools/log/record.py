"""``zencbf record -o FILE.mcap``: record every message under ``<prefix>/**`` into MCAP.

Runs until SIGINT or SIGTERM, then finalises the file (index and summary) and prints the
per-key accounting: messages received, and messages missing according to the publishers'
sequence numbers. After a SIGKILL the file is still readable (closed chunks are flushed
every quarter second); ``zencbf recover`` turns it into a complete one.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any

import zenoh

from schemas.codec import DecodeError, decode
from schemas.messages import WorldEvent
from schemas.session import add_zenoh_arguments, config_from_args
from schemas.wire import wire_from_args
from tools.log.recorder import DEFAULT_FLUSH_INTERVAL, Recorder, format_stats


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", required=True, metavar="FILE.mcap", help="log file")
    parser.add_argument(
        "--scenario",
        metavar="FILE.toml",
        help="scenario file to store in the log's metadata (the run normally does this)",
    )
    parser.add_argument(
        "--meta",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra metadata entry (repeatable)",
    )
    parser.add_argument(
        "--flush-interval",
        type=float,
        default=DEFAULT_FLUSH_INTERVAL,
        metavar="S",
        help=f"longest time a message waits in memory (default {DEFAULT_FLUSH_INTERVAL} s)",
    )
    parser.add_argument("--no-tf", action="store_true", help="do not derive /tf from poses")
    parser.add_argument("--quiet", action="store_true", help="no accounting table at the end")
    parser.add_argument(
        "--until-run-finished",
        action="store_true",
        help="stop by itself once the world's run_finished event is recorded "
        "(zencbf run uses this, so the log always ends with the run's end)",
    )
    add_zenoh_arguments(parser)


def _metadata(args: argparse.Namespace) -> dict[str, str]:
    meta: dict[str, str] = {}
    if args.scenario:
        meta["scenario_toml"] = Path(args.scenario).read_text(encoding="utf-8")
        meta["scenario_file"] = str(args.scenario)
    for item in args.meta:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"error: --meta expects KEY=VALUE, got {item!r}")
        meta[key] = value
    meta["recorded_by"] = json.dumps({"command": "zencbf record", "argv": sys.argv[1:]})
    return meta


def _stop_when_finished(session: zenoh.Session, wire: Any, stop: threading.Event) -> None:
    """Set ``stop`` shortly after a ``run_finished`` event arrives (the world's last word;
    what it sent before is already in the recorder's queue)."""

    def on_event(sample: zenoh.Sample) -> None:
        try:
            kind = decode(WorldEvent, sample.payload.to_bytes()).kind
        except DecodeError:
            return
        if kind == "run_finished":
            threading.Timer(0.2, stop.set).start()

    session.declare_subscriber(wire.world_key("events"), on_event)


def main(args: argparse.Namespace) -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    metadata = _metadata(args)
    with (
        zenoh.open(config_from_args(args)) as session,
        Recorder(
            args.output,
            session=session,
            prefix=args.prefix,
            wire=(wire := wire_from_args(args)),
            metadata=metadata,
            flush_interval=args.flush_interval,
            derive_tf=not args.no_tf,
        ) as rec,
    ):
        # Declared after the subscriber: a world that waits for it misses none of the run.
        token = session.liveliness().declare_token(wire.recorder_token_key())  # held to the end
        print(f"recording {wire.everything_key()} into {args.output} (Ctrl-C to stop)", flush=True)
        if args.until_run_finished:
            _stop_when_finished(session, wire, stop)
        stop.wait()
        token.undeclare()
    if not args.quiet:
        print(format_stats(rec.stats()))
    print(f"wrote {args.output}", flush=True)
    return 0
