"""The live source over a real loopback router: what it decodes and what it publishes."""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
from test_record_support import client, running_router, settle, wait_for

from schemas import keys
from schemas.bus import SeqPublisher
from schemas.codec import decode
from schemas.helpers import header, pose_msg
from schemas.messages import FilterRecord, PointStamped, WorldEvent
from tools.viewer.live_source import LiveSource
from tools.viewer.scene import MODE_COLORS, body_color

PREFIX = "viewtest"


def _sent_until_received(send, got: list, timeout: float = 30.0) -> int:
    """Call ``send`` until ``got`` fills (the subscriber's declaration may not have reached
    the sender yet: the viewer's own subscription matches every key, so its matching status
    cannot tell); return how many were sent."""
    deadline = time.monotonic() + timeout
    sent = 0
    while time.monotonic() < deadline:
        send()
        sent += 1
        if wait_for(lambda: bool(got), timeout=0.5):
            return sent
    raise AssertionError(f"nothing received after {sent} sends in {timeout} s")


@pytest.fixture(scope="module")  # one router for the file: opening one takes ~0.5 s
def router() -> Iterator[str]:
    with running_router() as endpoint:
        yield endpoint


def test_the_live_state_keeps_the_newest_pose_of_each_robot(router):
    with client(router) as viewer, client(router) as world, LiveSource(viewer, PREFIX) as live:
        settle(world, keys.robot_key(PREFIX, "r0", "pose"))
        pub = SeqPublisher(world, keys.robot_key(PREFIX, "r0", "pose"))
        for i in range(50):
            pub.put(pose_msg(0.02 * i, "world", 0.01 * i, 0.0, 0.0))

        def newest() -> bool:
            snap = live.state.snapshot(live.state.latest_time())
            return bool(snap.robots) and snap.robots[0].x == pytest.approx(0.49)

        assert wait_for(newest)


def test_only_the_latest_sample_of_a_frequent_key_is_decoded(router):
    with client(router) as viewer, client(router) as world:
        live = LiveSource(viewer, PREFIX, rate_hz=1e-3)  # drained by hand below
        with live:
            settle(world, keys.robot_key(PREFIX, "r0", "pose"))
            live.drain()
            pub = SeqPublisher(world, keys.robot_key(PREFIX, "r0", "pose"))
            for i in range(50):
                pub.put(pose_msg(0.02 * i, "world", 0.01 * i, 0.0, 0.0))
            assert wait_for(lambda: live.received == 50)
            assert live.drain() == 1
            assert live.state.robots["r0"].pose.at(10.0)[1] == pytest.approx(0.49)


def test_every_world_event_is_kept(router):
    with client(router) as viewer, client(router) as world, LiveSource(viewer, PREFIX) as live:
        settle(world, keys.world_key(PREFIX, "events"))
        pub = SeqPublisher(world, keys.world_key(PREFIX, "events"))
        for i in range(5):
            pub.put(WorldEvent(header=header(0.1 * i, "world"), seq=i, kind="contact_start"))
        assert wait_for(lambda: len(live.state.events) == 5)


def test_live_the_robot_shows_the_mode_and_sense_of_its_newest_filter_record(router):
    with client(router) as viewer, client(router) as agent, LiveSource(viewer, PREFIX) as live:
        settle(agent, keys.robot_key(PREFIX, "r0", "filter"))
        poses = SeqPublisher(agent, keys.robot_key(PREFIX, "r0", "pose"))
        records = SeqPublisher(agent, keys.robot_key(PREFIX, "r0", "filter"))
        modes = ("free", "hold", "escape")
        for i in range(30):
            poses.put(pose_msg(0.02 * i, "world", 0.0, 0.0, 0.0))
            records.put(
                FilterRecord(
                    header=header(0.02 * i, "r0"), mode=modes[i // 10], sense=(-1) ** i
                )
            )

        def newest_record() -> bool:  # the last one sent (only the latest is decoded)
            tr = live.state.robots.get("r0")
            span = None if tr is None else tr.filter.span
            return span is not None and span[1] == pytest.approx(0.58)

        assert wait_for(newest_record)
        (r,) = live.state.snapshot(live.state.latest_time()).robots
        assert r.mode == "escape"
        assert r.sense == -1 and body_color(r) == MODE_COLORS["escape"]


def test_a_goal_set_in_the_viewer_is_published_on_the_robots_goal_key(router):
    got: list[PointStamped] = []
    with client(router) as viewer, client(router) as agent, LiveSource(viewer, PREFIX) as live:
        agent.declare_subscriber(
            keys.robot_key(PREFIX, "r3", "goal"),
            lambda s: got.append(decode(PointStamped, s.payload)),
        )
        assert _sent_until_received(lambda: live.publish_goal("r3", 1.25, -0.5), got) >= 1
    assert (got[0].point.x, got[0].point.y) == (1.25, -0.5)
    assert got[0].header.frame_id == "world"


def test_on_the_ros2_wire_the_viewer_shows_poses_and_sends_goals_on_rmw_zenoh_keys(router):
    from schemas.ros2.attachment import decode_attachment
    from schemas.wire import Ros2Wire

    wire = Ros2Wire()
    got: list[tuple[PointStamped, bytes]] = []
    with (
        client(router) as viewer,
        client(router) as world,
        LiveSource(viewer, PREFIX, wire=wire) as live,
    ):
        world.declare_subscriber(
            wire.robot_key("r3", "goal"),
            lambda s: got.append((decode(PointStamped, s.payload), s.attachment.to_bytes())),
        )
        pub = wire.open(world, "zencbf_world").publisher("r0", "pose")
        settle(world, wire.robot_key("r0", "pose"))
        for i in range(50):
            pub.put(pose_msg(0.02 * i, "world", 0.01 * i, 0.0, 0.0))

        def newest() -> bool:
            snap = live.state.snapshot(live.state.latest_time())
            return bool(snap.robots) and snap.robots[0].x == pytest.approx(0.49)

        assert wait_for(newest)
        sent = _sent_until_received(lambda: live.publish_goal("r3", 1.25, -0.5), got)
    assert (got[0][0].point.x, got[0][0].point.y) == (1.25, -0.5)
    seqs = [decode_attachment(a).seq for _msg, a in got]
    # rmw_zenoh's numbering from 1, one per send: the sends that arrived, consecutive
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))) and 1 <= seqs[0] <= seqs[-1] <= sent
