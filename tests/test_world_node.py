"""The lockstep wait: commands taken in Zenoh's threads end the tick as soon as all are in.

The world runs on an isolated Zenoh session (peer mode, no endpoints); commands are fed
to its sample callback from another thread, as Zenoh's threads would.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from schemas.bus import Received
from schemas.codec import encode
from schemas.helpers import twist_msg
from schemas.messages import Header, Time
from schemas.scenario import load_scenario
from world.node import WorldNode


class _Sample:
    """What the world's callback reads of a ``zenoh.Sample``."""

    def __init__(self, key: str, data: bytes) -> None:
        self.key_expr, self._data = key, data

    @property
    def payload(self) -> _Sample:
        return self

    def to_bytes(self) -> bytes:
        return self._data


@pytest.fixture
def world(peer_session, request):
    node = WorldNode(load_scenario("headon2"), peer_session, prefix=f"wn{id(request)}")
    for n in node.names:
        node.book[n].live = True
    while node.sim.time < 1.0:  # at 1 s: the commands below answer now or the tick before
        node.sim.step(np.zeros((len(node.names), 2)))
    return node


def _command(world: WorldNode, robot: str, stamp: Time, v: float) -> _Sample:
    msg = twist_msg(0.0, robot, v, 0.0)
    msg.header = Header(stamp, robot)
    return _Sample(f"{world.prefix}/{robot}/cmd_vel", encode(msg))


def _await(world: WorldNode, stamp: Time, feed, *, timeout: float) -> None:
    key = (stamp.sec, stamp.nanosec)
    with world._cond:
        world._pending, world._stamp = set(world.names), key
    feeder = threading.Thread(target=feed)
    feeder.start()
    world._await_commands(key, time.monotonic() + timeout, timeout)
    feeder.join()


def test_the_wait_ends_with_every_awaited_command_applied(world):
    stamp, take = Time(1, 0), world._taker("cmd")
    speeds = {"tb0": 0.1, "tb1": 0.2}

    def feed():
        for n in world.names:
            take(_command(world, n, stamp, speeds[n]))

    _await(world, stamp, feed, timeout=30.0)
    assert [world._cmds[world.index[n], 0] for n in world.names] == [0.1, 0.2]
    assert all(world.book[n].timeouts == 0 for n in world.names)


def test_a_command_answering_another_tick_does_not_count(world):
    stamp, take = Time(1, 0), world._taker("cmd")
    key = (stamp.sec, stamp.nanosec)
    with world._cond:
        world._pending, world._stamp = set(world.names), key
    take(_command(world, "tb0", stamp, 0.1))
    take(_command(world, "tb1", Time(0, 980_000_000), 0.2))  # last tick's, late
    # Both are in before the wait: it ends at its deadline (now), whatever the machine's load.
    world._await_commands(key, time.monotonic(), 0.3)
    assert world.book["tb1"].timeouts == 1
    assert world.book["tb0"].timeouts == 0
    assert world._cmds[world.index["tb1"], 0] == 0.0


def test_an_agent_lost_while_awaited_ends_the_wait_without_a_timeout(world):
    stamp, take = Time(1, 0), world._taker("cmd")

    def feed():
        take(_command(world, "tb0", stamp, 0.1))
        world.inbox.put(Received("lost", f"{world.prefix}/tb1/agent", b"tb1", None))
        world._wake()

    _await(world, stamp, feed, timeout=30.0)
    assert not world.book["tb1"].live
    assert all(world.book[n].timeouts == 0 for n in world.names)


def test_await_clock_subscriber_holds_tick_0_until_the_clock_is_subscribed(peer_session, request):
    from world.node import WorldOptions

    opts = WorldOptions(await_clock_subscriber=True, wait_agents=60.0)
    node = WorldNode(
        load_scenario("headon2"), peer_session, prefix=f"wc{id(request)}", options=opts
    )
    for n in node.names:
        node.book[n].live = node.book[n].matched = True
    assert not node._clock_watched()
    waiter = threading.Thread(target=node.wait_for_agents)
    waiter.start()
    waiter.join(timeout=0.3)
    assert waiter.is_alive()  # every agent is ready, but nobody takes the clock yet
    sub = peer_session.declare_subscriber(node.wire.world_key("clock"), lambda _s: None)
    try:
        waiter.join(timeout=60.0)
        assert not waiter.is_alive()
        assert node._clock_watched()
    finally:
        node.stop.set()
        waiter.join()
        sub.undeclare()


def test_without_the_option_the_clock_needs_no_subscriber(world):
    assert world._clock_watched()
