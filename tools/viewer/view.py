"""``zencbf view [FILE.mcap]``: the browser viewer (viser), for a log or a live run.

With FILE.mcap it replays the log (timeline, play/pause, speed); without, it shows the
live run under ``--prefix`` on the Zenoh network (``--connect``), and a click on the
floor sets the selected robot's goal. It serves on ``--host`` (127.0.0.1 by default)
and ``--port``; viser moves to the next free port when that one is busy, so the URL
printed (``viewer: http://HOST:PORT``) is the one actually served.

``--start-time S`` and ``--paused`` open a replay at sim time S, stopped (scripts and
screenshots use them). ``--url-file FILE`` also writes the URL into FILE, for a launcher
that sends the viewer's output to a log. The viewer runs until Ctrl-C (or SIGTERM); live, it keeps
showing the last state after the run ends.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from pathlib import Path
from typing import Any

from schemas.session import add_zenoh_arguments, config_from_args
from schemas.wire import wire_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", nargs="?", metavar="FILE.mcap", help="replay this log")
    parser.add_argument("--port", type=int, default=8080, help="HTTP port (8080; next free one)")
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (127.0.0.1)")
    parser.add_argument(
        "--start-time", type=float, metavar="S", help="replay: open at sim time S (s)"
    )
    parser.add_argument("--paused", action="store_true", help="replay: open paused")
    parser.add_argument("--speed", type=float, default=1.0, help="replay: playback speed (1)")
    parser.add_argument("--rate", type=float, default=15.0, help="scene updates per second (15)")
    parser.add_argument(
        "--url-file",
        metavar="FILE",
        help="also write the URL served into FILE (for launchers whose output is a log)",
    )
    add_zenoh_arguments(parser)


def _serve(args: argparse.Namespace) -> Any:
    import logging

    import viser

    # a browser that opens a connection and drops it unused (preconnect) is not an error
    logging.getLogger("websockets.server").setLevel(logging.CRITICAL)

    server = viser.ViserServer(host=args.host, port=args.port, label="zencbf", verbose=False)
    url = f"http://{server.get_host()}:{server.get_port()}"
    if args.url_file:
        tmp = Path(args.url_file + ".tmp")
        tmp.write_text(url + "\n")
        tmp.replace(args.url_file)  # readers never see a half-written file
    print(f"viewer: {url}", flush=True)
    return server


def _wait(stop: threading.Event, viewer: Any, server: Any) -> None:
    """Serve until SIGINT/SIGTERM, then report the viewer's update rate and stop viser."""

    def on_signal(*_: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        viewer.run(stop)
    finally:
        print(f"viewer: {viewer.stats.summary()}", file=sys.stderr)
        with contextlib.suppress(Exception):
            server.stop()


def main(args: argparse.Namespace) -> int:
    from tools.log.mcap_read import McapLogError
    from tools.viewer.app import Viewer

    if args.rate <= 0 or args.speed <= 0:
        print("error: --rate and --speed must be positive", file=sys.stderr)
        return 2
    stop = threading.Event()
    if args.file is not None:
        from tools.viewer.log_source import load_log

        try:
            log = load_log(args.file)
        except (McapLogError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        for problem in log.problems:
            print(f"warning: {problem}", file=sys.stderr)
        t0, t1 = log.state.time_span()
        print(f"replay: {args.file}, {len(log.state.robots)} robots, sim {t0:.2f}-{t1:.2f} s")
        server = _serve(args)
        viewer = Viewer(
            server,
            log.state,
            title=f"replay of {Path(args.file).name}",
            start_time=args.start_time,
            paused=args.paused,
            speed=args.speed,
            rate_hz=args.rate,
        )
        _wait(stop, viewer, server)
        return 0

    import zenoh

    from tools.viewer.live_source import LiveSource

    server = _serve(args)
    conf = config_from_args(args)
    endpoints = ", ".join(args.connect or ["tcp/127.0.0.1:7447"])
    print(f"viewer: connecting to {endpoints} (waits until a router answers)", file=sys.stderr)
    waiting = server.gui.add_markdown(f"waiting for a Zenoh router at `{endpoints}` ...")
    wire = wire_from_args(args)
    with zenoh.open(conf) as session, LiveSource(session, args.prefix, wire=wire) as live:
        waiting.remove()
        viewer = Viewer(
            server,
            live.state,
            title=f"live {args.prefix} on {endpoints}",
            live=live,
            rate_hz=args.rate,
        )
        _wait(stop, viewer, server)
    return 0
