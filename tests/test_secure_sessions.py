"""The generated ACL enforced by a real router on loopback, with real Zenoh sessions.

Each test opens a router with ``router.json5`` on a free port and clients with the
roles' own config files, then checks what gets through. Every "nothing arrives"
check is paired with a message that must arrive, sent after it on the same sessions,
so the test waits for that one and cannot pass by being too quick.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Iterator

import pytest
import zenoh

from tools.launch.run import free_port
from tools.secure.config import SecureRun

P = "zencbf"
WAIT_S = 10.0


class Collector:
    """Keys of samples received by a subscriber, with a wait for one key."""

    def __init__(self) -> None:
        self.keys: list[str] = []
        self._cv = threading.Condition()

    def __call__(self, sample: zenoh.Sample) -> None:
        with self._cv:
            kind = "PUT" if sample.kind == zenoh.SampleKind.PUT else "DELETE"
            self.keys.append(f"{sample.key_expr}:{kind}")
            self._cv.notify_all()

    def wait_for(self, entry: str, timeout: float = WAIT_S) -> bool:
        with self._cv:
            return self._cv.wait_for(lambda: entry in self.keys, timeout=timeout)


@pytest.fixture(scope="module")
def sec(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SecureRun]:
    """One router for the module; each test opens (and closes) its own client sessions."""
    sec = SecureRun.create(
        ["tb0", "tb1", "tb2", "tb3"],
        tmp_path_factory.mktemp("secure") / "sec",
        listen=f"tcp/127.0.0.1:{free_port()}",
    )
    with zenoh.open(zenoh.Config.from_file(str(sec.router_config_path))):
        yield sec


def open_as(
    sec: SecureRun, role: str, *, password: str | None = None, timeout_ms: int = 3000
) -> zenoh.Session:
    """A client session with ``role``'s config (or another password); gives up after timeout_ms."""
    conf = zenoh.Config.from_file(str(sec.client_config_path(role)))
    conf.insert_json5("connect/timeout_ms", str(timeout_ms))
    if password is not None:
        conf.insert_json5("transport/auth/usrpwd/password", json.dumps(password))
    return zenoh.open(conf)


def wait_matched(pub: zenoh.Publisher) -> None:
    deadline = time.monotonic() + WAIT_S
    while not pub.matching_status.matching and time.monotonic() < deadline:
        time.sleep(0.01)
    assert pub.matching_status.matching, f"no subscriber ever matched {pub.key_expr}"


def test_agent_cannot_command_another_robot(sec: SecureRun) -> None:
    with open_as(sec, "world") as world, open_as(sec, "agent:tb0") as agent:
        seen = Collector()
        world.declare_subscriber(f"{P}/*/cmd_vel", seen)
        own = agent.declare_publisher(f"{P}/tb0/cmd_vel")
        rogue = agent.declare_publisher(f"{P}/tb1/cmd_vel")
        wait_matched(own)
        for _ in range(5):
            rogue.put(b"rogue")
            agent.put(f"{P}/tb1/cmd_vel", b"rogue")
        own.put(b"own")
        assert seen.wait_for(f"{P}/tb0/cmd_vel:PUT"), "the agent's own command never arrived"
        assert f"{P}/tb1/cmd_vel:PUT" not in seen.keys


def test_agent_cannot_publish_observations_or_world_keys(sec: SecureRun) -> None:
    with (
        open_as(sec, "recorder") as recorder,
        open_as(sec, "world") as world,
        open_as(sec, "agent:tb0") as agent,
    ):
        seen = Collector()
        recorder.declare_subscriber(f"{P}/**", seen)
        # the world learns of the recorder's subscription once the router has it
        wait_matched(world.declare_publisher(f"{P}/world/clock"))
        for key in ("tb0/scan", "tb0/pose", "tb1/goal", "world/clock", "world/events"):
            agent.put(f"{P}/{key}", b"forged")
        agent.put(f"{P}/tb0/filter", b"own")
        assert seen.wait_for(f"{P}/tb0/filter:PUT"), "the agent's own filter record never arrived"
        assert seen.keys == [f"{P}/tb0/filter:PUT"]


def test_agent_receives_only_its_own_scan(sec: SecureRun) -> None:
    with (
        open_as(sec, "world") as world,
        open_as(sec, "recorder") as recorder,
        open_as(sec, "agent:tb0") as agent,
    ):
        recorded, other, mine, everything = Collector(), Collector(), Collector(), Collector()
        recorder.declare_subscriber(f"{P}/**", recorded)
        agent.declare_subscriber(f"{P}/tb1/scan", other)
        agent.declare_subscriber(f"{P}/**", everything)
        agent.declare_subscriber(f"{P}/tb0/scan", mine)
        own = world.declare_publisher(f"{P}/tb0/scan")
        theirs = world.declare_publisher(f"{P}/tb1/scan")
        wait_matched(own)
        wait_matched(theirs)  # the recorder wants it, so the world sends it to the router
        for _ in range(5):
            theirs.put(b"tb1 scan")
        own.put(b"tb0 scan")
        assert mine.wait_for(f"{P}/tb0/scan:PUT"), "the agent's own scan never arrived"
        assert everything.wait_for(f"{P}/tb0/scan:PUT")
        assert recorded.wait_for(f"{P}/tb1/scan:PUT"), "tb1's scan was never published"
        assert other.keys == []
        assert everything.keys == [f"{P}/tb0/scan:PUT"]


def test_agent_can_declare_only_its_own_liveliness_token(sec: SecureRun) -> None:
    with open_as(sec, "world") as world, open_as(sec, "agent:tb0") as agent:
        seen = Collector()
        world.liveliness().declare_subscriber(f"{P}/*/agent", seen, history=True)
        agent.liveliness().declare_token(f"{P}/tb1/agent")
        token = agent.liveliness().declare_token(f"{P}/tb0/agent")
        assert seen.wait_for(f"{P}/tb0/agent:PUT"), "the agent's own token was never seen"
        token.undeclare()
        assert seen.wait_for(f"{P}/tb0/agent:DELETE"), "the token's end was never seen"
        assert f"{P}/tb1/agent:PUT" not in seen.keys


def test_viewer_may_set_goals_but_not_commands(sec: SecureRun) -> None:
    with open_as(sec, "world") as world, open_as(sec, "viewer") as viewer:
        seen = Collector()
        world.declare_subscriber(f"{P}/*/cmd_vel", seen)
        world.declare_subscriber(f"{P}/*/goal", seen)
        goal = viewer.declare_publisher(f"{P}/tb3/goal")
        wait_matched(goal)
        viewer.put(f"{P}/tb3/cmd_vel", b"rogue")
        goal.put(b"goal")
        assert seen.wait_for(f"{P}/tb3/goal:PUT"), "the viewer's goal never arrived"
        assert seen.keys == [f"{P}/tb3/goal:PUT"]


@pytest.mark.parametrize("password", ["wrong", ""])
def test_wrong_password_cannot_open_a_session(sec: SecureRun, password: str) -> None:
    t0 = time.monotonic()
    with pytest.raises(zenoh.ZError):
        open_as(sec, "agent:tb0", password=password, timeout_ms=1000)
    assert time.monotonic() - t0 < WAIT_S


def test_no_credentials_cannot_open_a_session(sec: SecureRun) -> None:
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps(sec.connect))
    conf.insert_json5("connect/timeout_ms", "1000")
    with pytest.raises(zenoh.ZError):
        zenoh.open(conf)


def test_one_roles_password_does_not_open_another_role(sec: SecureRun) -> None:
    with pytest.raises(zenoh.ZError):
        open_as(sec, "world", password=sec.passwords["agent:tb0"], timeout_ms=1000)


@pytest.mark.stack  # starts an agent-like process
def test_a_killed_agents_token_ends_for_the_world(sec: SecureRun) -> None:
    """The router's own undeclaration of a dead session's token passes the ACL too."""
    code = (
        "import sys, time, zenoh\n"
        "s = zenoh.open(zenoh.Config.from_file(sys.argv[1]))\n"
        "s.liveliness().declare_token(sys.argv[2])\n"
        "print('up', flush=True)\n"
        "time.sleep(120)\n"
    )
    token_key = f"{P}/tb0/agent"
    config = str(sec.client_config_path("agent:tb0"))
    with open_as(sec, "world") as world:
        seen = Collector()
        world.liveliness().declare_subscriber(f"{P}/*/agent", seen, history=True)
        agent = subprocess.Popen(
            [sys.executable, "-c", code, config, token_key], stdout=subprocess.PIPE, text=True
        )
        try:
            assert agent.stdout is not None and agent.stdout.readline() == "up\n"
            assert seen.wait_for(f"{token_key}:PUT"), "the agent's token was never seen"
        finally:
            agent.kill()
            agent.wait()
        assert seen.wait_for(f"{token_key}:DELETE"), "the dead agent's token never ended"
