"""The processes by hand: start order, goals that change during a run, clean shutdown."""

from __future__ import annotations

import json
import os
import signal
import time

import pytest
import zenoh

from schemas.bus import SeqPublisher
from schemas.codec import decode
from schemas.helpers import point_msg
from schemas.messages import Clock
from schemas.session import make_config
from tests.stack import (
    agent_pid,
    processes_mentioning,
    run_summary,
    spawn,
    start_realtime_swap4,
    stop,
    zencbf,
)
from tools.launch.run import free_port

pytestmark = pytest.mark.stack

ONE_ROBOT = """
name = "one"
duration = 20.0
[[robots]]
name = "r0"
start = [0.0, 0.0, 0.0]
goal = [1.0, 0.0]
"""


def test_start_order_does_not_matter(tmp_path):
    scenario = tmp_path / "one.toml"
    scenario.write_text(ONE_ROBOT)
    ep = f"tcp/127.0.0.1:{free_port()}"
    summary = tmp_path / "summary.json"
    log = tmp_path / "log.txt"
    conn = ["--connect", ep]
    agent = spawn("agent", "--robot", "r0", "--scenario", str(scenario), *conn, log=log)
    world = spawn("world", str(scenario), "--summary", str(summary), *conn, log=log)
    time.sleep(1.0)  # both are up and retrying before any router exists
    router = spawn("router", "--listen", ep, log=log)
    try:
        assert world.wait(timeout=60) == 0, log.read_text()
    finally:
        stop(agent, world, router)
    s = json.loads(summary.read_text())
    assert s["robots"][0]["reached"]


def test_a_goal_published_during_the_run_is_driven_to(tmp_path):
    scenario = tmp_path / "one.toml"
    scenario.write_text(ONE_ROBOT)
    ep = f"tcp/127.0.0.1:{free_port()}"
    summary = tmp_path / "summary.json"
    log = tmp_path / "log.txt"
    conn = ["--connect", ep, "--wire", "bridge"]  # the test speaks the bridge keys below
    router = spawn("router", "--listen", ep, log=log)
    agent = spawn("agent", "--robot", "r0", "--scenario", str(scenario), *conn, log=log)
    world = spawn("world", str(scenario), "--summary", str(summary), "--realtime", *conn, log=log)
    try:
        with zenoh.open(make_config(connect=[ep])) as session:
            sim_t = [0.0]
            session.declare_subscriber(
                "zencbf/world/clock",
                lambda s: sim_t.__setitem__(0, decode(Clock, s.payload).clock.to_sec()),
            )
            goal = SeqPublisher(session, "zencbf/r0/goal")
            deadline = time.monotonic() + 30
            while sim_t[0] < 1.0 and time.monotonic() < deadline:
                time.sleep(0.02)
            for _ in range(3):  # the world republishes goals it adopted; say it a few times
                goal.put(point_msg(sim_t[0], "world", 0.0, 0.8))
                time.sleep(0.1)
            assert world.wait(timeout=60) == 0, log.read_text()
    finally:
        stop(agent, world, router)
    s = json.loads(summary.read_text())
    robot = s["robots"][0]
    assert robot["reached"] and robot["final_distance"] < 0.05
    assert any(e["kind"] == "goal_changed" for e in s["events"])


def test_realtime_run_reaches_like_lockstep(tmp_path):
    code, s = run_summary(tmp_path, "headon2", "--realtime")
    assert code == 0, s["violations"]
    assert s["clock"] == "realtime"
    assert all(r["reached"] for r in s["robots"])


def test_ctrl_c_ends_every_child_process(tmp_path):
    prefix = f"ctrlc{os.getpid()}"
    proc = start_realtime_swap4(tmp_path, prefix)
    deadline = time.monotonic() + 30
    while len(processes_mentioning(prefix)) < 5 and time.monotonic() < deadline:
        time.sleep(0.1)  # the world and four agents (the launcher's own line names pytest)
    assert len(processes_mentioning(prefix)) >= 5
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=30) == 130
    time.sleep(0.5)
    assert processes_mentioning(prefix) == []


def test_a_dying_agent_is_reported_and_the_run_goes_on(tmp_path):
    prefix = f"dies{os.getpid()}"
    proc = start_realtime_swap4(tmp_path, prefix)
    pid = agent_pid(prefix, "tb2")
    time.sleep(2.0)
    os.kill(pid, signal.SIGKILL)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 3  # the run ended, but a process it started died
    assert "agent tb2 exited" in err
    assert "process died: agent tb2" in out
    time.sleep(0.5)
    assert processes_mentioning(prefix) == []


def test_zencbf_scenarios_lists_the_builtins():
    proc = zencbf("scenarios")
    assert proc.returncode == 0
    for name in ("nonconvex", "swap4", "headon2", "corridor", "swap8"):
        assert name in proc.stdout
