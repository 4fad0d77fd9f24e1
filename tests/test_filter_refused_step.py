"""A refused step (bad scan, bad pose) commands a stop, and the filter remembers that
stop: the next step starts from rest, as the robot does."""

import math

import numpy as np
import pytest

from agents.filter import SafetyFilter
from agents.params import FilterParams
from tests.scans import wall_ahead

RAYS, RANGE = 360, 0.5
POSE, GOAL = (0.0, 0.0, 0.3), (2.0, 0.5)
BAD_SCAN = np.full(RAYS - 1, 0.3)  # one ray short: refused


def run(steps, **params):
    """The records of ``steps`` (scan ranges, one per step) through one filter."""
    f = SafetyFilter(FilterParams(**params), rays=RAYS, max_range=RANGE)
    return [f.step(ranges, POSE, GOAL, dt=0.02)[1] for ranges in steps]


@pytest.mark.parametrize("params", [{}, {"predict": 0.5}, {"smooth": 1.0}])
def test_the_step_after_a_refused_scan_is_the_step_of_a_robot_at_rest(params):
    moving, refused, after = run([wall_ahead(0.3), BAD_SCAN, wall_ahead(0.3)], **params)
    (at_rest,) = run([wall_ahead(0.3)], **params)
    assert np.hypot(*moving.u) > 0.01  # the robot had been commanded to move
    assert refused.status == "bad_scan" and (refused.v, refused.omega) == (0.0, 0.0)
    np.testing.assert_allclose(after.u, at_rest.u, atol=1e-9)


def test_the_step_after_a_refused_pose_is_the_step_of_a_robot_at_rest():
    f = SafetyFilter(FilterParams(predict=0.5), rays=RAYS, max_range=RANGE)
    f.step(wall_ahead(0.3), POSE, GOAL, dt=0.02)
    _, refused = f.step(wall_ahead(0.3), (math.nan, 0.0, 0.0), GOAL, dt=0.02)
    _, after = f.step(wall_ahead(0.3), POSE, GOAL, dt=0.02)
    (at_rest,) = run([wall_ahead(0.3)], predict=0.5)
    assert refused.status == "bad_input"
    np.testing.assert_allclose(after.u, at_rest.u, atol=1e-9)


def test_a_refused_step_still_counts_its_time_in_the_fall_of_h():
    """The wall comes 1 cm closer while one scan in between is refused: the fall of h
    is a rate over the 0.04 s really passed, so the same as without the refusal over
    one step of 0.04 s."""
    params = {"predict": 0.0, "smooth": 0.0}  # no memory of the last input
    with_refusal = run([wall_ahead(0.36), BAD_SCAN, wall_ahead(0.35)], **params)[-1]
    f = SafetyFilter(FilterParams(**params), rays=RAYS, max_range=RANGE)
    f.step(wall_ahead(0.36), POSE, GOAL, dt=0.02)
    _, direct = f.step(wall_ahead(0.35), POSE, GOAL, dt=0.04)
    (unmoved,) = run([wall_ahead(0.35)], **params)  # no fall of h seen at all
    np.testing.assert_allclose(with_refusal.u, direct.u, atol=1e-9)
    assert np.hypot(*(direct.u - unmoved.u)) > 1e-3  # the fall changes the command


def holding_filter(**params):
    """A ce-cbf filter whose robot stands before a wall across the straight way to its
    goal, stepped until its hold has begun (the pose does not change: no progress)."""
    f = SafetyFilter(FilterParams(**params), rays=RAYS, max_range=RANGE)
    for _ in range(20):
        f.step(wall_ahead(0.2), (0.0, 0.0, 0.0), (2.0, 0.0), dt=0.02)
    assert f.policy.state.hold
    return f


def test_a_refused_step_runs_the_stall_clock_of_a_running_hold():
    f = holding_filter()
    before = f.policy.state.stalled
    for _ in range(10):
        _, rec = f.step(BAD_SCAN, (0.0, 0.0, 0.0), (2.0, 0.0), dt=0.05)
        assert rec.status == "bad_scan" and rec.mode == "hold"
    assert f.policy.state.hold
    assert f.policy.state.stalled == pytest.approx(before + 0.5)


def test_a_hold_ends_by_its_stall_at_the_same_time_with_refused_steps_in_between():
    """Every other step refused: the stall still ends the hold after ``stall`` s without
    a closest approach, on the first usable step past it."""

    def stall_time(refuse_every_other: bool) -> float:
        f = holding_filter(stall=1.0)
        t = 0.0
        for k in range(200):
            scan = BAD_SCAN if refuse_every_other and k % 2 else wall_ahead(0.2)
            _, rec = f.step(scan, (0.0, 0.0, 0.0), (2.0, 0.0), dt=0.02)
            t += 0.02
            if "stall" in rec.event:
                return t
        raise AssertionError("the hold never stalled")

    plain, refused = stall_time(False), stall_time(True)
    assert 0.5 < plain <= 1.0  # the hold began 0.2 s before the loop
    assert refused == pytest.approx(plain, abs=0.021)  # at most one step later


def test_a_yield_runs_out_during_refused_steps():
    from agents.standstill import YIELD

    f = holding_filter()
    f.policy.standstill = f.policy.standstill._replace(mode=YIELD, left=0.1)
    f.policy.mode = "yield"
    _, rec = f.step(BAD_SCAN, (0.0, 0.0, 0.0), (2.0, 0.0), dt=0.06)
    assert rec.mode == "yield"
    _, rec = f.step(BAD_SCAN, (0.0, 0.0, 0.0), (2.0, 0.0), dt=0.06)
    assert rec.mode == "hold" and f.policy.standstill.mode == 0
