"""Faults through the real processes: a killed agent, a restarted agent, router and world loss."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from schemas.codec import decode
from schemas.helpers import pose_xy_yaw
from schemas.messages import Clock, PoseStamped
from schemas.session import make_config
from tests.stack import agent_pid, spawn, start_realtime_swap4, stop
from tools.launch.run import free_port

pytestmark = pytest.mark.stack


class Watch:
    """Follows the world's clock and one robot's poses (wall time of each change)."""

    def __init__(self, session: zenoh.Session, prefix: str, robot: str) -> None:
        self.sim_t = 0.0
        self.moves: list[float] = []  # wall times at which the robot's pose changed
        self.move_stamps: list[float] = []  # the stamps (sim s) of those poses
        self._last = None
        self._lock = threading.Lock()
        session.declare_subscriber(f"{prefix}/world/clock", self._on_clock)
        session.declare_subscriber(f"{prefix}/{robot}/pose", self._on_pose)

    def _on_clock(self, sample: zenoh.Sample) -> None:
        self.sim_t = decode(Clock, sample.payload).clock.to_sec()

    def _on_pose(self, sample: zenoh.Sample) -> None:
        msg = decode(PoseStamped, sample.payload)
        p = pose_xy_yaw(msg)
        with self._lock:
            if (
                self._last is not None
                and max(abs(a - b) for a, b in zip(p, self._last, strict=True)) > 1e-9
            ):
                self.moves.append(time.monotonic())
                self.move_stamps.append(msg.header.stamp.to_sec())
            self._last = p

    def wait_sim(self, t: float, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while self.sim_t < t:
            assert time.monotonic() < deadline, f"sim time stuck at {self.sim_t}"
            time.sleep(0.01)


def _run(tmp_path: Path, ep: str, prefix: str, *extra: str) -> subprocess.Popen:
    summary = str(tmp_path / "summary.json")
    # on the bridge wire: Watch reads <prefix>/<robot>/pose
    args = ("--connect", ep, "--summary", summary, "--wire", "bridge", *extra)
    return start_realtime_swap4(tmp_path, prefix, *args)


def _kill_agent_after_3s(tmp_path: Path, *extra: str) -> tuple[dict, float, Watch, str]:
    ep = f"tcp/127.0.0.1:{free_port()}"
    prefix = f"fault{os.getpid()}{len(extra)}"
    router = spawn("router", "--listen", ep, log=tmp_path / "router.log")
    try:
        with zenoh.open(make_config(connect=[ep])) as session:
            watch = Watch(session, prefix, "tb2")
            run = _run(tmp_path, ep, prefix, *extra)
            watch.wait_sim(3.0)
            os.kill(agent_pid(prefix, "tb2"), signal.SIGKILL)
            killed = time.monotonic()
            out, err = run.communicate(timeout=90)
    finally:
        stop(router)
    return json.loads((tmp_path / "summary.json").read_text()), killed, watch, out + err


def test_killed_agent_is_braked_at_once_and_the_others_finish(tmp_path):
    s, killed, watch, out = _kill_agent_after_3s(tmp_path)
    lost_at = next(e["t"] for e in s["events"] if e["kind"] == "agent_lost")
    last_move = max(watch.move_stamps, default=0.0)
    # In simulated time, whatever the machine's load: braked within 2 ticks of the world
    # seeing the agent gone (wall delay printed, not asserted).
    wall = max(watch.moves, default=killed) - killed
    print(f"tb2 last moved {wall:.3f} s (wall) after the kill, at {last_move:.2f} s (sim);")
    print(f"the world saw its agent lost at {lost_at:.2f} s (sim)")
    assert last_move <= lost_at + 2 * 0.02 + 1e-9, f"tb2 moved at {last_move} s, lost {lost_at} s"
    robots = {r["name"]: r for r in s["robots"]}
    assert robots["tb2"]["agent_lost"] == 1 and not robots["tb2"]["reached"]
    assert all(robots[n]["reached"] for n in ("tb0", "tb1", "tb3")), out
    assert s["contacts"] == 0
    assert any(e["kind"] == "agent_lost" and e["robot"] == "tb2" for e in s["events"])


def test_a_restarted_agent_takes_over_and_finishes(tmp_path):
    s, _, _, out = _kill_agent_after_3s(tmp_path, "--respawn")
    robots = {r["name"]: r for r in s["robots"]}
    assert robots["tb2"]["agent_lost"] == 1 and robots["tb2"]["restarts"] == 1
    assert all(r["reached"] for r in s["robots"]), out
    assert s["contacts"] == 0
    assert [f["process"] for f in s["process_failures"]] == ["agent tb2"]


def test_the_run_survives_a_router_restart(tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    prefix = f"router{os.getpid()}"
    router = spawn("router", "--listen", ep, log=tmp_path / "router.log")
    try:
        with zenoh.open(make_config(connect=[ep])) as session:
            watch = Watch(session, prefix, "tb0")
            run = _run(tmp_path, ep, prefix)
            watch.wait_sim(2.0)
            router.kill()
            router.wait()
            time.sleep(1.0)
            router = spawn("router", "--listen", ep, log=tmp_path / "router.log")
            out, err = run.communicate(timeout=120)
    finally:
        stop(router)
    s = json.loads((tmp_path / "summary.json").read_text())
    assert all(r["reached"] for r in s["robots"]), out + err
    assert s["contacts"] == 0


def test_agents_wait_out_a_lost_world_and_serve_the_next_one(tmp_path):
    scenario = tmp_path / "headon2.toml"
    scenario.write_text(
        subprocess.run(
            [sys.executable, "-m", "tools.cli", "scenarios", "headon2", "--toml"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    )
    ep = f"tcp/127.0.0.1:{free_port()}"
    log = tmp_path / "log.txt"
    conn = ["--connect", ep, "--wire", "bridge"]  # Watch reads the bridge keys
    router = spawn("router", "--listen", ep, log=log)
    agents = [
        spawn(
            "agent",
            "--robot",
            n,
            "--scenario",
            str(scenario),
            "--world-timeout",
            "0.5",
            *conn,
            log=log,
        )
        for n in ("tb0", "tb1")
    ]
    first = spawn("world", str(scenario), "--realtime", *conn, log=log)
    try:
        with zenoh.open(make_config(connect=[ep])) as session:
            Watch(session, "zencbf", "tb0").wait_sim(2.0)
        first.kill()
        first.wait()
        time.sleep(1.5)  # agents notice (0.5 s), command zero and keep running
        assert all(a.poll() is None for a in agents)
        summary = tmp_path / "summary.json"
        second = spawn("world", str(scenario), "--summary", str(summary), *conn, log=log)
        assert second.wait(timeout=60) == 0, log.read_text()
    finally:
        stop(*agents, first, router)
    s = json.loads(summary.read_text())
    assert all(r["reached"] for r in s["robots"])
    text = log.read_text()
    assert "waiting for a world" in text and "filter reset" in text


@pytest.mark.parametrize("scenario", ["swap4", "nonconvex"])
def test_the_default_filter_finishes_under_the_robotarium_lidar_model(tmp_path, scenario):
    from tests.stack import run_summary

    code, s = run_summary(tmp_path, scenario, "--lidar-model", "robotarium", "--lidar-seed", "1")
    # Issue 6 asks that both still finish, with no contact. (The default ce-cbf's stall
    # escape makes nonconvex take 43-46 s, past the 45 s [expect]: docs/filter-history.md.)
    assert code in (0, 1)
    assert all(r["reached"] for r in s["robots"]) and s["contacts"] == 0
