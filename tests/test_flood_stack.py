"""A hostile flood through the real stack: every robot key of a real-time swap4 run gets
well-formed messages with absurd values (NaN, inf, -1e308, wrong sizes, wrong frames,
stamps from the future and the far past) and undecodable ones, for the whole run.

Every robot must still reach its goal with no contact; the world's summary counts what it
dropped per robot and kind, and the agents' log says what they dropped.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import random
import struct
import threading

import numpy as np
import pytest
import zenoh

from agents.builtin import CeCbf
from agents.controller import Observation
from agents.node import filter_record_msg
from schemas.codec import decode, encode
from schemas.helpers import point_msg, pose_msg, scan_msg, twist_msg
from schemas.messages import Clock, Header, Pose, PoseStamped, Quaternion, Time
from schemas.session import make_config
from tests.stack import spawn, start_realtime_swap4, stop
from tools.launch.run import free_port

pytestmark = pytest.mark.stack

ROBOTS = ("tb0", "tb1", "tb2", "tb3")
NAN, INF = float("nan"), float("inf")
FUTURE, PAST = 1.0e6, -100.0  # s added to the clock / an absolute stamp in the far past


def _stamped(msg, t: float):
    msg.header = Header(Time.from_sec(t), msg.header.frame_id)
    return msg


def _scan(t: float, frame: str, ranges, scan_time: float = 0.02) -> bytes:
    msg = scan_msg(
        t,
        frame,
        ranges,
        angle_min=0.0,
        angle_increment=2 * np.pi / len(ranges),
        range_min=0.0,
        range_max=0.5,
        scan_time=scan_time,
    )
    return encode(msg)


def _pose(t: float, frame: str = "world", x=0.0, y=0.0, q=None) -> bytes:
    msg = pose_msg(t, frame, x, y, 0.0)
    if q is not None:
        msg = PoseStamped(msg.header, Pose(msg.pose.position, Quaternion(*q)))
    return encode(msg)


class Flood:
    """Publishes absurd and undecodable payloads on every robot key, stamped by the clock."""

    def __init__(self, session: zenoh.Session, prefix: str) -> None:
        self.session, self.prefix = session, prefix
        self.t = 0.0
        self.sent = 0
        self.stop = threading.Event()
        self.started = threading.Event()
        self.rng = random.Random(14)
        obs = Observation.example()
        self.rec = CeCbf().step(dataclasses.replace(obs, ranges=np.full(360, 0.45, np.float32)))
        session.declare_subscriber(f"{prefix}/world/clock", self._on_clock)

    def _on_clock(self, sample: zenoh.Sample) -> None:
        self.t = decode(Clock, sample.payload).clock.to_sec()

    def absurd(self, robot: str, t: float, big: bool) -> dict[str, list[bytes]]:
        """Well-formed payloads, each with one absurd value, per topic."""
        ok = [0.45] * 360
        rec_nan = copy.copy(self.rec)
        rec_nan.u = np.array([INF, 0.0])
        scans = [
            _scan(t, robot, [0.3] * 10),
            _scan(t, robot, ok[:-1] + [-1.0]),
            _scan(t, robot, [-INF] * 360),
            _scan(t, "world", ok),
            _scan(t, robot, ok, scan_time=NAN),
            _scan(t + FUTURE, robot, ok),
            _scan(PAST, robot, ok),
        ]
        if big:
            scans.append(_scan(t, robot, [0.3] * 100_000))
        return {
            "scan": scans,
            "pose": [
                _pose(t, x=NAN),
                _pose(t, y=INF),
                _pose(t, x=-1e308),
                _pose(t, frame=robot),
                _pose(t, q=(0.0, 0.0, NAN, 1.0)),
                _pose(t, q=(0.0, 0.0, -1e308, 1.0)),
                _pose(t + FUTURE),
                _pose(PAST),
                _pose(max(0.0, t - 2.0)),  # valid but older than the newest pose
            ],
            "goal": [
                encode(point_msg(t, "world", NAN, 0.0)),
                encode(point_msg(t, "world", -1e308, 0.0)),
                encode(point_msg(t, "world", 1e308, INF)),
                encode(point_msg(t, "world", 50.0, 0.0)),
                encode(point_msg(t, robot, 0.0, 0.0)),
                encode(point_msg(t + FUTURE, "world", 0.0, 0.0)),
            ],
            "cmd_vel": [
                encode(_stamped(twist_msg(0, robot, NAN, 0.0), t)),
                encode(_stamped(twist_msg(0, robot, -1e308, 0.0), t)),
                encode(_stamped(twist_msg(0, robot, 0.0, INF), t)),
                encode(_stamped(twist_msg(0, "world", 0.0, 0.0), t)),
                encode(_stamped(twist_msg(0, robot, 0.0, 0.0), t + FUTURE)),
                encode(_stamped(twist_msg(0, robot, 0.0, 0.0), PAST)),
            ],
            "filter": [
                encode(filter_record_msg(robot, Time.from_sec(t), 0, "ce-cbf", rec_nan, 1.0)),
                encode(filter_record_msg("world", Time.from_sec(t), 0, "ce-cbf", rec_nan, 1.0)),
                encode(
                    filter_record_msg(robot, Time.from_sec(t + FUTURE), 0, "ce-cbf", self.rec, 1.0)
                ),
            ],
        }

    def garbage(self, valid: bytes, big: bool) -> list[bytes]:
        """Undecodable payloads: random bytes, truncations, a length bomb, a 1 MB blob."""
        bomb = bytearray(valid)
        struct.pack_into("<I", bomb, 12, 0xFFFFFFF0)  # header.frame_id "of 4 GB"
        out = [
            self.rng.randbytes(self.rng.randrange(0, 2000)),
            valid[: self.rng.randrange(0, len(valid))],
            bytes(bomb),
            b"\x00\x01\x00\x00" + self.rng.randbytes(40),
        ]
        if big:
            out.append(self.rng.randbytes(1 << 20))
        return out

    def run(self) -> None:
        rounds = 0
        while not self.stop.wait(0.02):
            if self.t < 0.5:  # the agents have their first real poses: the run is going
                continue
            self.started.set()
            big = rounds % 25 == 0
            for robot in ROBOTS:
                for topic, payloads in self.absurd(robot, self.t, big).items():
                    key = f"{self.prefix}/{robot}/{topic}"
                    for p in payloads + self.garbage(payloads[0], big):
                        self.session.put(key, p)
                        self.sent += 1
            rounds += 1


def test_every_robot_reaches_its_goal_through_a_flood_of_absurd_and_undecodable_messages(
    tmp_path,
):
    ep = f"tcp/127.0.0.1:{free_port()}"
    prefix = f"flood{os.getpid()}"
    summary = tmp_path / "summary.json"
    router = spawn("router", "--listen", ep, log=tmp_path / "router.log")
    try:
        with zenoh.open(make_config(connect=[ep])) as session:
            flood = Flood(session, prefix)
            thread = threading.Thread(target=flood.run, daemon=True)
            thread.start()
            run = start_realtime_swap4(
                tmp_path, prefix, "--connect", ep, "--summary", str(summary), "--wire", "bridge"
            )  # the flood speaks the bridge keys
            try:
                out, err = run.communicate(timeout=180)
            finally:
                flood.stop.set()
                thread.join(10)
    finally:
        stop(router)
    s = json.loads(summary.read_text())
    log = "\n".join(p.read_text(errors="replace") for p in tmp_path.glob("swap4-*.log"))
    counts = {r["name"]: r["bad_messages"] for r in s["robots"]}
    print(f"flood: {flood.sent} payloads; the world dropped {json.dumps(counts)}")
    print(log)
    assert flood.started.is_set() and flood.sent > 1000, out + err
    assert [r["reached"] for r in s["robots"]] == [True] * 4, out + err + log[-3000:]
    assert s["contacts"] == 0
    assert not [e for e in s["events"] if e["kind"] == "goal_changed"]
    for robot in ROBOTS:
        assert {"cmd_vel", "goal", "filter"} <= counts[robot].keys(), counts
        for what in ("dropped a scan", "dropped a pose", "dropped a goal", "dropped a malformed"):
            assert f"agent {robot}: {what}" in log, what
