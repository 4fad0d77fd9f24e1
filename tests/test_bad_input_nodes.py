"""Garbage on the wire: the agent and world processes drop it, count it, say so once per kind.

The nodes run on an isolated Zenoh session (peer mode, no endpoints, no scouting): the
inputs are fed straight to their input handlers, thousands of random and mutated payloads.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from agents.builtin import CeCbf
from agents.node import AgentNode
from schemas.bus import Received
from schemas.codec import encode
from schemas.helpers import point_msg, pose_msg, scan_msg, twist_msg
from schemas.scenario import load_scenario
from world.node import WorldNode

FUZZ = settings(
    max_examples=1500,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.fixture(scope="module")
def agent(peer_session):
    return AgentNode(peer_session, "tb0", CeCbf(), prefix="fuzzagent", goal=(1.0, 0.0))


@pytest.fixture(scope="module")
def world(peer_session):
    return WorldNode(load_scenario("headon2"), peer_session, prefix="fuzzworld")


def _valid(tag: str) -> bytes:
    if tag == "scan":
        return encode(
            scan_msg(
                0.0,
                "tb0",
                [0.5] * 360,
                angle_min=0.0,
                angle_increment=math.radians(1),
                range_min=0.0,
                range_max=0.5,
            )
        )
    if tag == "pose":
        return encode(pose_msg(0.0, "world", 0.0, 0.0, 0.0))
    return encode(point_msg(0.0, "world", 1.0, 0.0))


def _mutate(data: bytes, flips: list[tuple[int, int]], cut: int) -> bytes:
    b = bytearray(data)
    for pos, val in flips:
        b[pos % len(b)] = val
    return bytes(b[: max(0, len(b) - cut)])


@FUZZ
@given(tag=st.sampled_from(["scan", "pose", "goal"]), payload=st.binary(max_size=2000))
def test_agent_survives_random_payloads(agent, tag, payload):
    agent.handle(tag, payload)


@FUZZ
@given(
    tag=st.sampled_from(["scan", "pose", "goal"]),
    flips=st.lists(st.tuples(st.integers(0, 5000), st.integers(0, 255)), max_size=8),
    cut=st.integers(0, 64),
)
def test_agent_survives_mutated_messages(agent, tag, flips, cut):
    agent.handle(tag, _mutate(_valid(tag), flips, cut))


def test_agent_counts_drops_and_says_so_once_per_kind(peer_session, capsys):
    node = AgentNode(peer_session, "tb1", CeCbf(), prefix="fuzzonce", goal=(1.0, 0.0))
    for _ in range(50):
        node.handle("scan", b"\x00\x01\x00\x00garbage")
        node.handle("pose", b"nonsense")
    assert node.dropped == {"scan": 50, "pose": 50}
    err = capsys.readouterr().err
    assert err.count("dropped a malformed scan") == 1
    assert err.count("dropped a malformed pose") == 1


def test_agent_drops_a_nan_pose_and_answers_the_next_good_one(peer_session):
    node = AgentNode(peer_session, "tb0", CeCbf(), prefix="fuzznan", goal=(1.0, 0.0))
    sent = []
    node._cmd.put = sent.append  # what would go on the wire
    records = []
    node._rec.put = records.append
    node.handle("scan", _valid("scan"))
    node.handle("pose", encode(pose_msg(0.0, "world", float("nan"), 0.0, 0.0)))
    assert sent == [] and node.dropped == {"pose": 1}  # not answered: it is not a pose
    node.handle("pose", _valid("pose"))
    assert node.flush()
    assert len(sent) == 1 and records[-1].status != "bad_input"


@FUZZ
@given(tag=st.sampled_from(["cmd", "goal", "filter"]), payload=st.binary(max_size=2000))
def test_world_survives_random_payloads(world, tag, payload):
    world._handle(Received(tag, "fuzzworld/tb0/x", payload, None), (0, 0))


def test_world_drops_non_finite_commands_and_counts_them(world, capsys):
    before = world.book["tb1"].bad_messages.get("cmd_vel", 0)
    world._cmds[world.index["tb1"]] = (0.1, 0.0)
    bad = twist_msg(0.0, "tb1", float("nan"), float("inf"))
    robot = world._handle(Received("cmd", "fuzzworld/tb1/cmd_vel", encode(bad), None), (0, 0))
    assert robot is None  # the tick is not answered by it: the agent's real command will be
    assert tuple(world._cmds[world.index["tb1"]]) == (0.1, 0.0)
    assert world.book["tb1"].bad_messages["cmd_vel"] == before + 1
    assert "is not finite" in capsys.readouterr().err


def test_world_drops_garbage_for_robots_it_does_not_know(world):
    assert world._handle(Received("cmd", "fuzzworld/nobody/cmd_vel", b"x", None), (0, 0)) is None
