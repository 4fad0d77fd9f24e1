"""A whole run under the generated ACL, each process with its own role's config.

Router, recorder, world and one agent per robot are separate OS processes started
with ``--zenoh-config`` files from :class:`tools.secure.config.SecureRun`; the run must
finish as it does without access control, so the ACL lets every legitimate message
through (liveliness, matching status, observations, commands, the recording), on
each wire (on ros2 also every process's graph tokens).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

from schemas.scenario import load_scenario
from tests.stack import logs, spawn, stop
from tools.launch.run import free_port
from tools.secure.config import SecureRun

pytestmark = pytest.mark.stack


@pytest.mark.parametrize("wire", ["bridge", "ros2"])
def test_headon2_completes_under_the_acl_and_is_recorded_whole(tmp_path: Path, wire) -> None:
    scenario = load_scenario("headon2")
    listen = f"tcp/127.0.0.1:{free_port()}"
    sec = SecureRun.create(scenario, tmp_path / "sec", listen=listen, wire=wire)
    scenario_file = tmp_path / "headon2.toml"
    scenario_file.write_text(scenario.source_text)
    summary, record = tmp_path / "summary.json", tmp_path / "run.mcap"
    conf = sec.client_config_path
    procs = [
        spawn("router", "--zenoh-config", str(sec.router_config_path), log=tmp_path / "router.log")
    ]
    try:
        procs.append(
            spawn(
                *("record", "-o", str(record), "--scenario", str(scenario_file), "--quiet"),
                *("--zenoh-config", str(conf("recorder")), "--wire", wire),
                log=tmp_path / "recorder.log",
            )
        )
        for r in scenario.robot_names():
            procs.append(
                spawn(
                    *("agent", "--robot", r, "--scenario", str(scenario_file)),
                    *("--zenoh-config", str(conf(f"agent:{r}")), "--wire", wire),
                    log=tmp_path / f"agent-{r}.log",
                )
            )
        # --await-recorder, as `zencbf run` starts its world: without it the world may
        # run before the recorder's subscriptions exist (a CI run recorded only
        # /zencbf/events on the ros2 wire)
        world = spawn(
            *("world", str(scenario_file), "--summary", str(summary), "--await-recorder"),
            *("--zenoh-config", str(conf("world")), "--wait-agents", "60", "--wire", wire),
            log=tmp_path / "world.log",
        )
        procs.append(world)
        assert world.wait(timeout=180) == 0, logs(tmp_path)
    finally:
        stop(*reversed(procs))
    result = json.loads(summary.read_text())
    assert result["success"], logs(tmp_path)
    assert all(r["reached"] for r in result["robots"])
    assert result["contacts"] == 0
    with record.open("rb") as f:
        topics = {channel.topic for _, channel, _ in make_reader(f).iter_messages()}
    name, clock = (
        ("/{r}/{t}", "/clock") if wire == "ros2" else ("zencbf/{r}/{t}", "zencbf/world/clock")
    )
    expected = {
        name.format(r=r, t=t) for r in scenario.robot_names() for t in ("scan", "pose", "cmd_vel")
    }
    assert expected | {clock} <= topics
