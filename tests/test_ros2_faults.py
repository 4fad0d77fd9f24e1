"""On the ros2 wire an agent's liveliness is its ROS node's NN token: a killed agent's robot
is braked at once, and a respawned agent (a new session, so a new token key) takes over."""

from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest
import zenoh

from schemas.peek import peek_pose
from schemas.session import make_config
from schemas.wire import Ros2Wire
from tests.stack import agent_pid, spawn, start_realtime_swap4, stop
from tools.launch.run import free_port

pytestmark = pytest.mark.stack


@pytest.mark.parametrize("respawn", [False, True], ids=["killed", "respawned"])
def test_an_agent_killed_on_the_ros2_wire_is_braked_or_taken_over(tmp_path, respawn):
    wire = Ros2Wire()
    ep = f"tcp/127.0.0.1:{free_port()}"
    prefix = f"r2fault{os.getpid()}{int(respawn)}"
    router = spawn("router", "--listen", ep, log=tmp_path / "router.log")
    moves: list[tuple[float, float]] = []  # (wall time, sim time) of each change of tb2's pose
    last: list = [None]
    lock = threading.Lock()

    def on_pose(sample: zenoh.Sample) -> None:
        sec, nsec, x, y, yaw = peek_pose(sample.payload.to_bytes())
        with lock:
            if (
                last[0] is not None
                and max(abs(a - b) for a, b in zip((x, y, yaw), last[0], strict=True)) > 1e-9
            ):
                moves.append((time.monotonic(), sec + nsec * 1e-9))
            last[0] = (x, y, yaw)

    extra = ["--respawn"] if respawn else []
    summary = tmp_path / "summary.json"
    try:
        with zenoh.open(make_config(connect=[ep])) as session:
            session.declare_subscriber(wire.robot_key("tb2", "pose"), on_pose)
            run = start_realtime_swap4(
                tmp_path,
                prefix,
                "--connect",
                ep,
                "--summary",
                str(summary),
                "--wire",
                "ros2",
                *extra,
            )
            deadline = time.monotonic() + 60
            while not any(t >= 3.0 for _, t in moves) and time.monotonic() < deadline:
                time.sleep(0.01)
            os.kill(agent_pid(prefix, "tb2"), signal.SIGKILL)
            killed = time.monotonic()
            out, err = run.communicate(timeout=90)
    finally:
        stop(router)
    s = json.loads(summary.read_text())
    robots = {r["name"]: r for r in s["robots"]}
    assert robots["tb2"]["agent_lost"] == 1, out + err
    assert s["contacts"] == 0
    if respawn:
        assert robots["tb2"]["restarts"] == 1 and all(r["reached"] for r in s["robots"]), out
    else:
        stopped_after = max((w for w, _ in moves), default=killed) - killed
        assert stopped_after <= 0.5, f"tb2 still moved {stopped_after:.2f} s after its agent died"
        assert not robots["tb2"]["reached"]
        assert all(robots[n]["reached"] for n in ("tb0", "tb1", "tb3")), out
