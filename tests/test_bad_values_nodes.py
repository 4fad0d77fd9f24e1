"""Well-formed messages with absurd values: the agent and the world drop them, count them per
kind, say so once, and keep the last good value.

The nodes run on an isolated Zenoh session (peer mode, no endpoints, no scouting); inputs are
fed straight to their input handlers.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from agents.builtin import CeCbf
from agents.node import AgentNode
from schemas.bus import Received
from schemas.codec import encode
from schemas.helpers import point_msg, pose_msg, scan_msg, twist_msg
from schemas.messages import Header, Pose, PoseStamped, Quaternion, Time
from schemas.scenario import load_scenario
from world.node import WorldNode

NAN, INF = float("nan"), float("inf")


def scan(t: float, ranges, frame: str = "tb0", scan_time: float = 0.02) -> bytes:
    return encode(
        scan_msg(
            t,
            frame,
            ranges,
            angle_min=0.0,
            angle_increment=math.radians(1),
            range_min=0.0,
            range_max=0.5,
            scan_time=scan_time,
        )
    )


def pose(t: float, x: float = 0.0, y: float = 0.0, frame: str = "world", q=None) -> bytes:
    msg = pose_msg(t, frame, x, y, 0.0)
    if q is not None:
        msg = PoseStamped(msg.header, Pose(msg.pose.position, Quaternion(*q)))
    return encode(msg)


def stamped(msg, t: Time):
    msg.header = Header(t, msg.header.frame_id)
    return msg


@pytest.fixture
def agent(peer_session, request):
    bounds = load_scenario("swap4").bounds()
    node = AgentNode(
        peer_session,
        "tb0",
        CeCbf(),
        prefix=f"bv{id(request)}",
        goal=(1.0, 0.0),
        bounds=bounds,
    )
    node.sent = []
    node._cmd.put = node.sent.append  # what would go on the wire
    node._rec.put = lambda rec: None
    return node


ABSURD_SCANS = {
    "too few rays": scan(0.0, [0.3] * 10),
    "too many rays": scan(0.0, [0.3] * 100_000),
    "a negative range": scan(0.0, [0.3] * 359 + [-1.0]),
    "-inf ranges": scan(0.0, [-INF] * 360),
    "a wrong frame": scan(0.0, [0.3] * 360, frame="tb1"),
    "a NaN scan_time": scan(0.0, [0.3] * 360, scan_time=NAN),
    "a huge scan_time": scan(0.0, [0.3] * 360, scan_time=1e30),
}
ABSURD_POSES = {
    "NaN x": pose(0.02, x=NAN),
    "inf y": pose(0.02, y=INF),
    "-1e308 x": pose(0.02, x=-1e308),
    "a wrong frame": pose(0.02, frame="map"),
    "a NaN quaternion": pose(0.02, q=(0.0, 0.0, NAN, 1.0)),
    "a -1e308 quaternion": pose(0.02, q=(0.0, 0.0, -1e308, 1.0)),
    "a far-future stamp": pose(2**31 - 1),
    "a stamp 6 s ahead": pose(6.0),
    "a stamp from the past": pose(0.0),
}
ABSURD_GOALS = {
    "NaN": encode(point_msg(0.0, "world", NAN, 0.0)),
    "-1e308": encode(point_msg(0.0, "world", -1e308, 0.0)),
    "outside the scene": encode(point_msg(0.0, "world", 5.0, 0.0)),
    "a wrong frame": encode(point_msg(0.0, "tb0", 1.0, 0.5)),
    "a future stamp": encode(point_msg(1e6, "world", 1.0, 0.5)),
}


def test_the_agent_drops_absurd_scans_and_keeps_the_last_good_one(agent, capsys):
    good = scan(0.0, [0.4] * 360)
    agent.handle("scan", good)
    kept = agent._scan.copy()
    for payload in ABSURD_SCANS.values():
        agent.handle("scan", payload)
    assert agent.dropped == {"scan": len(ABSURD_SCANS)}
    np.testing.assert_array_equal(agent._scan, kept)
    assert capsys.readouterr().err.count("dropped a scan") == 1


def test_the_agent_drops_absurd_poses_and_answers_only_good_ones(agent, capsys):
    agent.handle("scan", scan(0.0, [0.5] * 360))
    agent.handle("pose", pose(0.0))
    assert agent.flush() and len(agent.sent) == 1
    for name, payload in ABSURD_POSES.items():
        agent.handle("pose", payload)
        assert agent.flush() and len(agent.sent) == 1, f"answered a pose with {name}"
    assert agent.dropped == {"pose": len(ABSURD_POSES)}
    agent.handle("scan", scan(0.02, [0.5] * 360))
    agent.handle("pose", pose(0.02, x=0.01))
    assert agent.flush()
    assert len(agent.sent) == 2 and agent.sent[-1].header.stamp == Time(0, 20_000_000)
    err = capsys.readouterr().err
    assert err.count("dropped a pose") == 1 and "pose.position.x = nan" in err


def test_the_agent_drops_absurd_goals_and_keeps_the_last_good_one(agent, capsys):
    agent.handle("pose", pose(0.0))
    agent.handle("goal", encode(point_msg(0.0, "world", 1.2, 0.3)))
    for payload in ABSURD_GOALS.values():
        agent.handle("goal", payload)
    assert agent.goal == (1.2, 0.3)
    assert agent.dropped == {"goal": len(ABSURD_GOALS)}
    assert capsys.readouterr().err.count("dropped a goal: goal.x = nan is not finite") == 1


def test_a_new_world_is_taken_once_the_old_one_is_quiet(agent):
    agent.world_timeout = 0.0  # the world counts as gone at once
    agent.handle("scan", scan(5.0, [0.5] * 360))
    agent.handle("pose", pose(5.0))
    assert agent.flush()
    agent._last_pose_wall -= 1.0
    agent.handle("scan", scan(0.0, [0.5] * 360))  # a new run's clock starts over
    agent.handle("pose", pose(0.0))
    assert agent.flush()
    assert agent.dropped == {} and len(agent.sent) == 2


@pytest.fixture
def world(peer_session, request):
    node = WorldNode(load_scenario("swap4"), peer_session, prefix=f"bw{id(request)}")
    while node.sim.time < 1.0:
        node.sim.step(np.zeros((len(node.names), 2)))
    return node


def feed(world: WorldNode, tag: str, topic: str, payload: bytes, stamp=(1, 0)) -> str | None:
    return world._handle(Received(tag, f"{world.prefix}/tb1/{topic}", payload, None), stamp)


def test_the_world_refuses_absurd_goals_and_keeps_the_goal(world, capsys):
    goal = tuple(world.sim.goals()[1])
    for payload in ABSURD_GOALS.values():
        feed(world, "goal", "goal", payload)
    assert tuple(world.sim.goals()[1]) == goal
    assert not [e for e in world._event_log if e["kind"] == "goal_changed"]
    assert world.book["tb1"].bad_messages == {"goal": len(ABSURD_GOALS)}
    feed(world, "goal", "goal", encode(point_msg(1.0, "world", 1.0, 0.5)))
    assert tuple(world.sim.goals()[1]) == (1.0, 0.5)
    assert capsys.readouterr().err.count("dropped a goal") == 1


def test_the_world_refuses_absurd_commands_and_keeps_the_last_good_one(world):
    t = Time(1, 0)
    good = stamped(twist_msg(0.0, "tb1", 0.1, 0.2), t)
    assert feed(world, "cmd", "cmd_vel", encode(good)) == "tb1"
    absurd = [
        stamped(twist_msg(0.0, "tb1", NAN, 0.0), t),
        stamped(twist_msg(0.0, "tb1", -1e308, 0.0), t),
        stamped(twist_msg(0.0, "tb1", 0.0, INF), t),
        stamped(twist_msg(0.0, "tb1", 0.0, 50.0), t),  # beyond 10 rad/s
        stamped(twist_msg(0.0, "tb2", 0.0, 0.0), t),  # another robot's frame
        stamped(twist_msg(0.0, "tb1", 0.0, 0.0), Time(2**31 - 1, 0)),  # from the future
        stamped(twist_msg(0.0, "tb1", 0.0, 0.0), Time(1, 1_000_000_00)),  # 0.1 s ahead
    ]
    for msg in absurd:
        assert feed(world, "cmd", "cmd_vel", encode(msg)) is None
    assert world.book["tb1"].last_cmd == (0.1, 0.2)
    assert tuple(world._cmds[1]) == (0.1, 0.2)
    assert world.book["tb1"].bad_messages == {"cmd_vel": len(absurd)}


def test_the_world_refuses_absurd_filter_records_and_counts_them_in_the_summary(world):
    from agents.controller import Observation
    from agents.node import filter_record_msg

    obs = Observation.example()
    cmd = CeCbf().step(dataclasses.replace(obs, ranges=np.full(360, 0.45, np.float32)))
    good = filter_record_msg("tb1", Time(1, 0), 0, "ce-cbf", cmd, 50.0)
    assert feed(world, "filter", "filter", encode(good)) is None
    speed = world.book["tb1"].sum_u
    cmd.u = np.array([INF, 0.0])
    bad = [filter_record_msg(r, Time(1, 0), 1, "ce-cbf", cmd, 50.0) for r in ("tb1", "tb0")]
    feed(world, "filter", "filter", encode(bad[0]))
    feed(world, "filter", "filter", encode(bad[1]))
    feed(world, "cmd", "cmd_vel", b"\x00\x01\x00\x00garbage")
    assert world.book["tb1"].sum_u == speed and math.isfinite(speed)
    robots = {r["name"]: r for r in world.summary()["robots"]}
    assert robots["tb1"]["bad_messages"] == {"filter": 2, "cmd_vel": 1}
    assert robots["tb0"]["bad_messages"] == {}
