"""``zencbf bench record``: recorder throughput in messages per second.

Two measurements on synthetic scan + pose traffic (360-ray scans and poses in equal
numbers, real CDR from :mod:`schemas.codec`):

* ``writer``: :class:`tools.log.recorder.LogWriter` alone (stamp extraction, accounting,
  derived /tf, chunking, zstd, periodic flushes), fed from a list in memory;
* ``zenoh``: the whole path, a publisher session -> a router -> :class:`Recorder`'s
  subscriber callback -> queue -> writer thread, all on loopback in this process.

The target is >= 20,000 messages/s. ``synthetic_run`` also provides the fake runs the
record/replay/plot tests publish.
"""

from __future__ import annotations

import argparse
import math
import os
import socket
import tempfile
import time
from collections.abc import Iterable, Iterator
from typing import Any

import numpy as np
import zenoh

from schemas import codec
from schemas.keys import (
    clock_msg,
    header,
    point_msg,
    pose_msg,
    robot_key,
    scan_msg,
    world_key,
)
from schemas.messages import FilterRecord, StaticMap
from schemas.session import make_config
from tools.log.recorder import LogWriter, Recorder, seq_attachment

TARGET_RATE = 20_000
#: longest wait (s) for a new publisher to learn of a matching subscriber (:func:`until_matched`)
MATCH_TIMEOUT = 5.0

#: the nonconvex trap of docs/algorithm.md section 9 (closed polygon, m)
TRAP = [
    (-1.0, 0.6), (-1.0, 1.0), (0.1, 1.0), (0.1, -1.0), (-1.0, -1.0), (-1.0, -0.6),
    (-0.8, -0.6), (-0.8, -0.8), (-0.1, -0.8), (-0.1, 0.8), (-0.8, 0.8), (-0.8, 0.6),
]  # fmt: skip


def static_map(robots: list[str], goals: list[tuple[float, float]]) -> StaticMap:
    """A StaticMap with the trap polygon, ``robots`` and their ``goals`` (m)."""

    pts = np.asarray(TRAP, dtype=np.float64)
    segs = np.concatenate([pts, np.roll(pts, -1, axis=0)], axis=1).ravel()
    return StaticMap(
        header=header(0.0, "world"),
        scenario="synthetic",
        scenario_toml='name = "synthetic"\n[filter]\nspeed_limit = 0.28284271247461906\n',
        segments=segs,
        polygon_sizes=np.asarray([len(TRAP)], dtype=np.uint32),
        polygon_points=pts.ravel(),
        robot_names=list(robots),
        robot_goals=np.asarray(goals, dtype=np.float64).ravel(),
        robot_radius=0.1,
    )


def synthetic_run(
    *, prefix: str = "zencbf", robots: int = 1, steps: int = 100, dt: float = 0.02
) -> Iterator[tuple[str, bytes]]:
    """(key, CDR payload) of a fake run in publishing order.

    First the map and each robot's goal, then per step: the clock, and per robot a pose,
    a 360-ray scan and a filter record. Robot i drives from (-1.2, 0.2 i) around a
    half circle to (1.2, 0.2 i); k_cir rises to 1 (held) while it goes round.
    """

    names = [f"tb{i}" for i in range(robots)]
    goals = [(1.2, 0.2 * i) for i in range(robots)]
    yield world_key(prefix, "map"), codec.encode(static_map(names, goals))
    for name, (gx, gy) in zip(names, goals, strict=True):
        yield robot_key(prefix, name, "goal"), codec.encode(point_msg(0.0, "world", gx, gy))
    rays = np.arange(360) * math.pi / 180
    for k in range(steps):
        t = k * dt
        yield world_key(prefix, "clock"), codec.encode(clock_msg(t))
        s = k / max(steps - 1, 1)
        for i, name in enumerate(names):
            phi = math.pi * (1 - s)
            x, y = 1.2 * math.cos(phi), 0.2 * i + 1.2 * math.sin(phi)
            theta = phi - math.pi / 2
            yield robot_key(prefix, name, "pose"), codec.encode(pose_msg(t, "world", x, y, theta))
            ranges = np.minimum(0.5, 0.25 + 0.2 * np.abs(np.sin(rays + s * 3)) + 0.1 * s)
            yield (
                robot_key(prefix, name, "scan"),
                codec.encode(
                    scan_msg(
                        t, name, ranges, angle_min=0.0, angle_increment=math.pi / 180,
                        range_min=0.0, range_max=0.5, scan_time=dt,
                    )
                ),
            )  # fmt: skip
            k_cir = math.tanh(6 * math.sin(math.pi * s))
            u = 0.28 * np.array([math.cos(theta), math.sin(theta)])
            u_nom = 0.28 * np.array([1.0, 0.0])
            record = FilterRecord(
                header=header(t, name), seq=k, variant="ce-cbf", h=0.5, k_cir=k_cir,
                hold=k_cir > 0.99, u_nom=u_nom, u=u, v=0.28, status="solved",
                mode="hold" if k_cir > 0.99 else "free", sense=1,
            )  # fmt: skip
            yield robot_key(prefix, name, "filter"), codec.encode(record)


def scan_pose_traffic(
    n: int, *, prefix: str = "zencbf", robots: int = 4
) -> list[tuple[str, bytes]]:
    """``n`` (key, payload) pairs: scans and poses of ``robots`` robots, alternating."""

    out: list[tuple[str, bytes]] = []
    rng = np.random.default_rng(0)
    ranges = rng.uniform(0.1, 0.5, size=(16, 360))
    for k in range(n // (2 * robots) + 1):
        for i in range(robots):
            name = f"tb{i}"
            t = 0.02 * k
            out.append(
                (robot_key(prefix, name, "pose"), codec.encode(pose_msg(t, "world", t, i, 0)))
            )
            scan = scan_msg(
                t, name, ranges[k % 16], angle_min=0.0, angle_increment=math.pi / 180,
                range_min=0.0, range_max=0.5,
            )  # fmt: skip
            out.append((robot_key(prefix, name, "scan"), codec.encode(scan)))
    return out[:n]


def bench_writer(traffic: list[tuple[str, bytes]], path: str) -> float:
    """Messages per second through LogWriter alone, closing the file included."""
    t0 = time.perf_counter()
    with LogWriter(path) as writer:
        for seq, (key, payload) in enumerate(traffic):
            writer.write(key, payload, log_time=time.time_ns(), seq=seq)
    return len(traffic) / (time.perf_counter() - t0)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def until_matched(publisher: Any, timeout: float = MATCH_TIMEOUT) -> bool:
    """Wait until ``publisher`` knows of a matching subscriber, at most ``timeout`` s;
    whether it does.

    A client session learns a new publisher's subscribers from its router only after the
    declaration: a put made at once can be dropped on the publisher's side (a clean-clone
    CI run lost the second key's first message so). Waiting on the matching status costs
    a round trip per key, no fixed sleep."""
    deadline = time.monotonic() + timeout
    while not publisher.matching_status.matching:
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.002)
    return True


def publish_sequenced(session: Any, messages: Iterable[tuple[str, bytes]]) -> None:
    """Publish (key, payload) pairs, each with its key's sequence number 0, 1, ... attached.

    Publishers block rather than drop (CongestionControl.BLOCK): the point is to measure
    and test what the recorder sustains, not what a congested publisher throws away.
    """

    block = zenoh.CongestionControl.BLOCK
    publishers: dict[str, Any] = {}
    counters: dict[str, int] = {}
    for key, payload in messages:
        if key not in publishers:
            publishers[key] = session.declare_publisher(key, congestion_control=block)
            until_matched(publishers[key])
            counters[key] = 0
        publishers[key].put(payload, attachment=seq_attachment(counters[key]))
        counters[key] += 1
    for publisher in publishers.values():
        publisher.undeclare()


def bench_zenoh(traffic: list[tuple[str, bytes]], path: str) -> tuple[float, int]:
    """(messages per second received and written, messages lost) over a loopback router."""

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with (
        zenoh.open(make_config(mode="router", listen=[endpoint])) as _router,
        zenoh.open(make_config(connect=[endpoint])) as pub_session,
        zenoh.open(make_config(connect=[endpoint])) as rec_session,
    ):
        rec = Recorder(path, session=rec_session)
        time.sleep(0.5)  # let the subscription reach the router
        t0 = time.perf_counter()
        publish_sequenced(pub_session, traffic)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            rec.sync()
            if sum(s.received for s in rec.stats().values()) >= len(traffic):
                break
            time.sleep(0.05)
        elapsed = time.perf_counter() - t0
        received = sum(s.received for s in rec.stats().values())
        rec.close()
    return received / elapsed, len(traffic) - received


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-n", type=int, default=100_000, help="messages (default 100000)")
    parser.add_argument("--robots", type=int, default=4, help="robots in the traffic")
    parser.add_argument("--skip-zenoh", action="store_true", help="measure the writer only")


def main(args: argparse.Namespace) -> int:
    traffic = scan_pose_traffic(args.n, robots=args.robots)
    size = sum(len(p) for _, p in traffic) / len(traffic)
    print(f"{len(traffic)} messages, {size:.0f} B on average (scans and poses)")
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "bench.mcap")
        rate = bench_writer(traffic, path)
        mib = os.path.getsize(path) / 2**20
        verdict = "ok" if rate >= TARGET_RATE else "BELOW TARGET"
        print(f"writer: {rate:,.0f} msg/s ({mib:.1f} MiB file)  [{verdict}: >= {TARGET_RATE:,}]")
        if not args.skip_zenoh:
            rate, lost = bench_zenoh(traffic, os.path.join(tmp, "bench_zenoh.mcap"))
            verdict = "ok" if rate >= TARGET_RATE and lost == 0 else "BELOW TARGET"
            print(
                f"zenoh -> recorder: {rate:,.0f} msg/s, {lost} lost  "
                f"[{verdict}: >= {TARGET_RATE:,}, none lost]"
            )
    return 0
