"""A controller that raises, answers NaN or hangs gets its robot a zero command; the agent
says so once with the traceback, counts it, records why, and goes on."""

from __future__ import annotations

import math
import time

from agents.controller import Command
from agents.node import AgentNode, filter_record_msg
from schemas.codec import encode
from schemas.helpers import pose_msg, scan_msg
from schemas.messages import Time
from tests.plugins.faulty import Hangs, NanEvery, RaisesEvery, Straight


def _scan(t: float, robot: str) -> bytes:
    return encode(
        scan_msg(
            t,
            robot,
            [0.5] * 360,
            angle_min=0.0,
            angle_increment=math.radians(1),
            range_min=0.0,
            range_max=0.5,
            scan_time=0.02,
        )
    )


class Wire:
    """What the node puts on the wire, taken at the publishers."""

    def __init__(self, node: AgentNode) -> None:
        self.cmds: list = []
        self.records: list = []
        node._cmd.put = self.cmds.append
        node._rec.put = self.records.append


def _node(peer_session, robot: str, controller, **kw) -> tuple[AgentNode, Wire]:
    node = AgentNode(
        peer_session, robot, controller, prefix=f"faults{robot}", goal=(1.0, 0.0), **kw
    )
    return node, Wire(node)


def _tick(node: AgentNode, k: int) -> None:
    t = 0.02 * k
    node.handle("scan", _scan(t, node.robot))
    node.handle("pose", encode(pose_msg(t, "world", 0.0, 0.0, 0.0)))


def test_the_controller_is_reset_with_the_robots_seed_before_its_first_step(peer_session):
    ctrl = Straight()
    node, wire = _node(peer_session, "r0", ctrl, seed=77)
    _tick(node, 0)
    assert node.flush()
    assert ctrl.seeds == [77] and wire.cmds[-1].twist.linear.x == 0.1


def test_the_record_carries_the_controllers_name_as_given(peer_session):
    node, wire = _node(peer_session, "r1", Straight(), variant="tests.plugins.faulty:Straight")
    _tick(node, 0)
    assert node.flush()
    assert wire.records[-1].variant == "tests.plugins.faulty:Straight"
    assert math.isnan(wire.records[-1].k_sts)  # no circulation row: never circulating


def test_a_raising_controller_gets_zero_and_the_run_goes_on(peer_session, capsys):
    node, wire = _node(peer_session, "r2", RaisesEvery(every=3))
    for k in range(9):
        _tick(node, k)
        assert node.flush()
    assert [c.twist.linear.x for c in wire.cmds] == [0.1, 0.1, 0.0] * 3
    assert [r.status for r in wire.records].count("controller_error") == 3
    assert "ZeroDivisionError" in wire.records[2].reason
    assert node.faults == {"controller_error": 3}
    err = capsys.readouterr().err
    assert err.count("Traceback (most recent call last)") == 1 and "divides by zero" in err


def test_a_non_finite_answer_gets_zero(peer_session):
    node, wire = _node(peer_session, "r3", NanEvery(every=2))
    for k in range(4):
        _tick(node, k)
        assert node.flush()
    assert [c.twist.linear.x for c in wire.cmds] == [0.1, 0.0, 0.1, 0.0]
    assert [r.status for r in wire.records][1] == "controller_nonfinite"


def test_a_hanging_step_is_answered_with_zero_past_the_deadline(peer_session):
    ctrl = Hangs()
    node, wire = _node(peer_session, "r4", ctrl, step_deadline=0.05)
    try:
        _tick(node, 0)
        assert node.flush()
        _tick(node, 1)  # this step hangs
        deadline = time.monotonic() + 10.0
        while node._busy is None and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.1)  # past the 0.05 s deadline
        with node._lock:
            node._watchdog()
        assert wire.records[-1].status == "controller_timeout"
        assert (wire.records[-1].header.stamp, wire.cmds[-1].twist.linear.x) == (
            Time.from_sec(0.02),
            0.0,
        )
        _tick(node, 2)  # still hanging: answered at once, with zero
        assert wire.cmds[-1].header.stamp == Time.from_sec(0.04)
        assert wire.cmds[-1].twist.linear.x == 0.0
    finally:
        ctrl.release.set()
    assert node.flush()
    _tick(node, 3)  # back to normal; the late answer of tick 1 was dropped
    assert node.flush()
    stamps = [c.header.stamp for c in wire.cmds]
    assert stamps == [Time.from_sec(0.02 * k) for k in range(4)]
    assert wire.cmds[-1].twist.linear.x == 0.1
    assert node.faults["controller_timeout"] == 2


def test_a_controller_without_modes_records_none_and_odd_ones_are_recorded_safely():
    stamp = Time(1, 0)
    plain = filter_record_msg("tb0", stamp, 0, "mine:Plain", Command(v=0.1, omega=0.0), 5.0)
    assert (plain.mode, plain.sense, plain.event) == ("", 0, "")
    odd = Command(v=0.1, omega=0.0, mode="ho\0ld", sense=7, event=None)  # type: ignore[arg-type]
    rec = filter_record_msg("tb0", stamp, 1, "mine:Odd", odd, 5.0)
    assert (rec.mode, rec.sense, rec.event) == ("hold", 0, "")
    encode(rec)  # a NUL would not encode: it was dropped
    ce = Command(v=0.1, omega=0.0, mode="escape", sense=-1, event="stall+hold")
    rec = filter_record_msg("tb0", stamp, 2, "ce-cbf", ce, 5.0)
    assert (rec.mode, rec.sense, rec.event) == ("escape", -1, "stall+hold")
