"""The agent's watchdog sleeps until its next deadline can be due, not a fixed 50 ms.

Each expected wait is bounded by clock readings taken around the call, so a busy
machine (a pause anywhere in the test) cannot make it fail.
"""

from __future__ import annotations

import time

from agents.node import WATCHDOG_MIN_WAIT, AgentNode
from schemas.codec import encode
from schemas.helpers import pose_msg
from tests.plugins.faulty import Straight


def _node(peer_session, robot: str) -> AgentNode:
    return AgentNode(
        peer_session,
        robot,
        Straight(),
        prefix=f"wd{robot}",
        step_deadline=1.0,
        input_wait=0.5,
        world_timeout=2.0,
    )


def _wait_due_in(node: AgentNode, setup, left: float) -> None:
    """``setup(now)`` makes something due ``left`` s after ``now``; the wait is that,
    less the time the test took since, and never below the minimum."""
    before = time.monotonic()
    setup(before)
    wait = node._watchdog_wait()
    took = time.monotonic() - before
    assert max(WATCHDOG_MIN_WAIT, left - took) - 1e-9 <= wait <= max(WATCHDOG_MIN_WAIT, left)


def test_with_nothing_pending_it_waits_the_shortest_timeout(peer_session):
    node = _node(peer_session, "w0")
    node._world_missing = True  # no world yet: only new things can become due
    assert abs(node._watchdog_wait() - 0.5) < 1e-9  # input_wait, the shortest


def test_a_waiting_pose_is_checked_when_its_input_wait_is_over(peer_session):
    node = _node(peer_session, "w1")
    node._world_missing = True
    # a pose without goal or scan waits for them
    node.handle("pose", encode(pose_msg(0.0, "world", 0.0, 0.0, 0.0)))
    assert node._pose_msg is not None

    def waited_0_3_s(now: float) -> None:
        node._pose_since = now - 0.3

    _wait_due_in(node, waited_0_3_s, 0.2)


def test_the_world_timeout_and_the_step_deadline_bound_the_wait(peer_session):
    node = _node(peer_session, "w2")

    def silent_1_8_s(now: float) -> None:
        node._last_pose_wall = now - 1.8

    _wait_due_in(node, silent_1_8_s, 0.2)

    def step_0_9_s_in(now: float) -> None:
        node._last_pose_wall = now
        with node._state:
            node._busy = (None, now - 0.9)

    _wait_due_in(node, step_0_9_s_in, 0.1)

    def long_overdue(now: float) -> None:
        node._last_pose_wall = now - 5.0

    _wait_due_in(node, long_overdue, -3.0)
