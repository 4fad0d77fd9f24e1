"""Viewer update cost for N robots (``zencbf bench view``).

Builds a synthetic run (N robots on circles, 360-ray scans, filter records with 20 GP
points, at 50 Hz for ``--seconds``), serves it on a viser server on a free loopback
port (no browser attached) and times, in milliseconds:

* ``frame``: one scene update while playing (robots, LiDAR returns, goals, labels),
  what happens ``--rate`` times a second;
* ``slow``: the parts refreshed 4 times a second (status table, trails, three plots,
  the GP heat map of the selected robot);
* ``drain``: the live source decoding one latest pose, scan and filter record per
  robot (what the live view does 20 times a second).

From these, ``max_hz`` = the frame rate one core could sustain with the slow parts at
4 Hz. Target: >= 10 Hz with 16 robots (the viewer runs at 15 Hz by default).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

TARGET_HZ = 10.0
SLOW_HZ = 4.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=16, help="number of robots (16)")
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds (20)")
    parser.add_argument("--frames", type=int, default=150, help="frames timed (150)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def synthetic_messages(n_robots: int, seconds: float, *, dt: float = 0.02) -> list:
    """(owner, topic, message) in time order: poses, scans, filter records, a map."""
    from schemas.helpers import header, pose_msg, scan_msg
    from schemas.messages import FilterRecord, StaticMap

    names = [f"tb{i}" for i in range(n_robots)]
    goals = np.array([(2 * math.cos(a), 2 * math.sin(a)) for a in np.linspace(0, 6.28, n_robots)])
    out: list = [
        ("world", "map", StaticMap(robot_names=names, robot_goals=goals.ravel(), robot_radius=0.1))
    ]
    rng = np.random.default_rng(0)
    ranges = np.full(360, 0.5, np.float32)
    ranges[100:140] = 0.3
    for k in range(int(seconds / dt)):
        t = k * dt
        for i, name in enumerate(names):
            a = 2 * math.pi * i / n_robots + 0.05 * t
            x, y = 2 * math.cos(a), 2 * math.sin(a)
            out.append((name, "pose", pose_msg(t, "world", x, y, a + math.pi / 2)))
            scan = scan_msg(
                t,
                name,
                ranges,
                angle_min=-math.pi,
                angle_increment=2 * math.pi / 360,
                range_min=0.0,
                range_max=0.5,
            )
            out.append((name, "scan", scan))
            rec = FilterRecord(
                header=header(t, name),
                k_cir=0.5,
                k_sts=0.1 * (i % 2),
                u=np.array([0.1, 0.05]),
                u_nom=np.array([0.1, 0.0]),
                status="solved",
                mode=("free", "hold")[i % 2],
                sense=1,
                n_points=20,
                points=(np.array([x, y]) + rng.normal(0, 0.3, (20, 2))).astype(np.float32).ravel(),
            )
            out.append((name, "filter", rec))
    return out


def _stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {"mean": float(a.mean()), "p95": float(np.percentile(a, 95)), "max": float(a.max())}


def main(args: argparse.Namespace) -> int:
    import socket

    import viser

    from schemas.codec import encode
    from tools.viewer.app import Viewer
    from tools.viewer.live_source import LiveSource
    from tools.viewer.model import RunState

    msgs = synthetic_messages(args.robots, args.seconds)
    state = RunState()
    for owner, topic, msg in msgs:
        state.ingest(owner, topic, msg)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    try:
        viewer = Viewer(server, state, title="bench", start_time=1.0, draw_without_clients=True)
        viewer.step()
        c = viewer.panel.peek()
        frame, slow = [], []
        for _ in range(args.frames):
            viewer._last_wall -= 0.1  # advance the replay 0.1 s of wall time per frame
            viewer._last_slow = time.monotonic()  # keep the slow parts out of this timing
            t0 = time.perf_counter()
            viewer.step()
            frame.append((time.perf_counter() - t0) * 1e3)
        for _ in range(max(10, args.frames // 10)):
            viewer.t = min(viewer.t + 0.1, state.time_span()[1])
            snap = state.snapshot(viewer.t)
            t0 = time.perf_counter()
            viewer.panel.show_status(snap)
            viewer.scene.update_trails(snap, order=state.robot_names())
            viewer._slow(snap, c)
            slow.append((time.perf_counter() - t0) * 1e3)
    finally:
        server.stop()
    # live decoding: one latest pose, scan and filter per robot, as the drain sees them
    last = {(o, t): m for o, t, m in msgs[-3 * args.robots :]}
    encoded = [(o, t, encode(m)) for (o, t), m in last.items()]
    live = LiveSource(session=None, prefix="zencbf")
    drain = []
    for _ in range(20):
        live._latest = {f"{o}/{t}": (o, t, b) for o, t, b in encoded}
        t0 = time.perf_counter()
        live.drain()
        drain.append((time.perf_counter() - t0) * 1e3)
    f, sl, d = _stats(frame), _stats(slow), _stats(drain)
    max_hz = (1000.0 - sl["mean"] * SLOW_HZ - d["mean"] * 20) / f["mean"]
    result = {
        "robots": args.robots,
        "frame_ms": f,
        "slow_ms": sl,
        "drain_ms": d,
        "max_hz": max_hz,
        "target_hz": TARGET_HZ,
        "ok": max_hz >= TARGET_HZ,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"viewer, {args.robots} robots: frame {f['mean']:.2f} ms (p95 {f['p95']:.2f}), "
            f"slow parts {sl['mean']:.2f} ms at {SLOW_HZ:g} Hz, live drain {d['mean']:.2f} ms "
            f"at 20 Hz -> max {max_hz:.0f} Hz on one core (target >= {TARGET_HZ:g} Hz): "
            f"{'ok' if result['ok'] else 'TOO SLOW'}"
        )
    return 0 if result["ok"] else 1
