"""``zencbf router``: a Zenoh session in router mode that every other process connects to.

Peers and clients do not forward each other's data; the router does. A standard
``zenohd`` listening on the same endpoint can take its place.
"""

from __future__ import annotations

import argparse
import signal
import threading

import zenoh

from schemas.session import add_zenoh_arguments, config_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_zenoh_arguments(parser, listen=True)


def serve(conf: zenoh.Config, stop: threading.Event) -> None:
    """Run a router with ``conf`` until ``stop`` is set."""
    with zenoh.open(conf) as session:
        print(f"zencbf router {session.info.zid()} listening", flush=True)
        stop.wait()


def main(args: argparse.Namespace) -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    serve(config_from_args(args, mode="router"), stop)
    return 0
