"""``zencbf replay FILE.mcap``: republish a recorded run over Zenoh at its recorded timing.

Every recorded Zenoh key is published again with the recorded payload bytes, spaced by the
recorded receive times divided by ``--speed``, so any subscriber (the viewer, a user's own
node) sees a past run as if it were live. ``--prefix`` moves the keys from the recorded
prefix to another one (``zencbf/r0/pose`` -> ``P/r0/pose``), so a replay can run beside a
live run. Channels derived by the recorder (``/tf``) are not republished: they were never
on the wire. Each sample carries the recorded sequence number as its attachment (8-byte
little-endian uint64), as the original publishers did.

A log recorded on the ros2 wire (channels named ``/tb0/scan``) goes back on rmw_zenoh's
data keys of its recorded domain and namespace, from a ROS node ``zencbf_replay`` that
announces a publisher per topic and attaches rmw_zenoh's 33 bytes, numbered from 1 by the
replaying publisher (``--prefix`` does not apply to it). ``--wire`` puts a log on the
other wire than it was recorded on (a bridge log onto rmw_zenoh's keys, or back).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import zenoh

from schemas.session import DEFAULT_ENDPOINT, config_from_args
from schemas.wire import BridgeWire, Ros2Wire
from tools.log.mcap_read import LogReader, McapLogError
from tools.log.recorder import recorded_owner_topic, recorded_prefix, recorded_wire, seq_attachment


@dataclass
class ReplayResult:
    """What :func:`replay` did: samples published per key, skipped channels, problems."""

    published: dict[str, int] = field(default_factory=dict)
    skipped_topics: set[str] = field(default_factory=set)
    problems: list[str] = field(default_factory=list)
    duration_s: float = 0.0
    interrupted: bool = False

    @property
    def total(self) -> int:
        return sum(self.published.values())


def remap_key(key: str, source_prefix: str, target_prefix: str | None) -> str | None:
    """``key`` moved from ``source_prefix`` to ``target_prefix``; None if it is not under it."""
    if not key.startswith(source_prefix + "/"):
        return None
    if target_prefix is None:
        return key
    return target_prefix + key[len(source_prefix) :]


def _key_on(wire: Any, owner: str, topic: str) -> str:
    return wire.world_key(topic) if owner == "world" else wire.robot_key(owner, topic)


def replay(
    path: str,
    session: Any,
    *,
    speed: float = 1.0,
    prefix: str | None = None,
    source_prefix: str | None = None,
    stop: threading.Event | None = None,
    on_publish: Callable[[str, bytes], None] | None = None,
    sleep: Callable[[float], None] = time.sleep,
    monotonic: Callable[[], float] = time.monotonic,
    wire: str | None = None,
) -> ReplayResult:
    """Publish every recorded key of the log at ``path`` on ``session``.

    ``speed``: playback rate (2.0 = twice as fast, ``math.inf`` = no waiting); must be > 0.
    ``prefix``: publish under this prefix instead of the recorded one. ``source_prefix``:
    the recorded prefix (default: the one in the log's metadata, else the first segment of
    the first key). ``stop``: set it to end early. ``on_publish(key, payload)`` is called
    after each sample. ``wire``: ``"bridge"`` or ``"ros2"`` to publish on (default: the
    one the log was recorded on). Raises :class:`tools.log.mcap_read.McapLogError` for an
    unreadable file.

    Long on purpose: one publishing loop whose pacing, wire conversion and accounting share per-
    sample state.
    """
    if not speed > 0:
        raise ValueError(f"speed must be > 0 (use inf for no waiting), got {speed}")
    reader = LogReader(path)
    result = ReplayResult()
    publishers: dict[str, Any] = {}
    t0: int | None = None
    wall0 = 0.0
    src = source_prefix
    ros2 = ros2_node = bridge = None
    started = False
    for channel, msg in reader.raw_messages():
        if stop is not None and stop.is_set():
            result.interrupted = True
            break
        if not started:  # the metadata (read as the file streams) precedes the messages
            started = True
            recorded = recorded_wire(reader.metadata)
            to_ros2 = wire == "ros2" or (wire is None and recorded is not None)
            ros2 = (recorded or Ros2Wire()) if to_ros2 else None
            ros2_node = ros2.open(session, "zencbf_replay") if ros2 is not None else None
            bridge = BridgeWire(prefix or "zencbf") if not to_ros2 and recorded else None
        if src is None:
            src = recorded_prefix(reader.metadata, channel.topic)
        key = None
        owner_topic = None
        if channel.metadata.get("derived") != "true":
            if ros2 is None and bridge is None:  # a bridge log onto the bridge wire
                key = remap_key(channel.topic, src, prefix)
            else:
                try:
                    owner_topic = recorded_owner_topic(reader.metadata, channel.topic)
                    key = _key_on(ros2 or bridge, *owner_topic)
                except ValueError:
                    key = None
        if key is None:
            result.skipped_topics.add(channel.topic)
            continue
        if t0 is None:
            t0, wall0 = msg.log_time, monotonic()
        if math.isfinite(speed):
            delay = wall0 + (msg.log_time - t0) / 1e9 / speed - monotonic()
            if delay > 0:
                if stop is not None:
                    if stop.wait(delay):
                        result.interrupted = True
                        break
                else:
                    sleep(delay)
        publisher = publishers.get(key)
        if publisher is None and ros2_node is not None:
            publisher = publishers[key] = ros2_node.publisher(*owner_topic)
        elif publisher is None:
            publisher = publishers[key] = session.declare_publisher(key)
        if ros2_node is not None:
            publisher.put_bytes(msg.data)  # with rmw_zenoh's attachment
        else:
            publisher.put(msg.data, attachment=seq_attachment(msg.sequence))
        result.published[key] = result.published.get(key, 0) + 1
        if on_publish is not None:
            on_publish(key, msg.data)
    result.duration_s = monotonic() - wall0 if t0 is not None else 0.0
    for publisher in publishers.values():
        publisher.undeclare()
    if ros2_node is not None:
        ros2_node.close()
    result.problems = list(reader.problems)
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="FILE.mcap", help="the log to replay")
    parser.add_argument(
        "--speed", type=float, default=1.0, metavar="X", help="playback rate (default 1.0)"
    )
    parser.add_argument(
        "--source-prefix",
        metavar="P",
        help="prefix the log was recorded under (default: from the log's metadata)",
    )
    group = parser.add_argument_group("zenoh")
    group.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"router endpoint to connect to (repeatable; default {DEFAULT_ENDPOINT})",
    )
    group.add_argument("--zenoh-config", metavar="FILE.json5", help="a standard Zenoh config file")
    group.add_argument(
        "--prefix",
        metavar="P",
        help="publish under this key prefix instead of the recorded one",
    )
    group.add_argument(
        "--wire",
        choices=("bridge", "ros2"),
        help="publish on this wire (default: the one the log was recorded on)",
    )


def main(args: argparse.Namespace) -> int:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        LogReader(args.input)
    except McapLogError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    target = args.prefix
    with zenoh.open(config_from_args(args)) as session:
        where = f"under {target!r}" if target else "under its recorded prefix"
        print(f"replaying {args.input} {where} at {args.speed}x", flush=True)
        result = replay(
            args.input,
            session,
            speed=args.speed,
            prefix=target,
            source_prefix=args.source_prefix,
            stop=stop,
            wire=args.wire,
        )
    for problem in result.problems:
        print(f"note: {problem}", file=sys.stderr)
    state = "interrupted after" if result.interrupted else "done:"
    print(
        f"{state} {result.total} samples on {len(result.published)} keys "
        f"in {result.duration_s:.1f} s",
        flush=True,
    )
    return 0
