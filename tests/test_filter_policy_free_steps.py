"""The policy's clocks run while nothing is in range: a hold still ends by a stall
after ``stall`` s without progress, though the robot has lost the obstacle it went
round (before, a hold was frozen while the LiDAR saw nothing: doorway s8 held 30 s)."""

import math

import numpy as np

from agents.filter import SafetyFilter
from agents.params import FilterParams
from tests.scans import wall_ahead

RAYS, RANGE = 360, 0.5
GOAL = (2.0, 0.0)
NOTHING = np.full(RAYS, np.inf)


def holding_filter(**params) -> SafetyFilter:
    """A filter in a hold begun at the origin, 2 m from the goal, at a wall ahead."""
    f = SafetyFilter(FilterParams(**params), rays=RAYS, max_range=RANGE)
    for _ in range(20):
        _, rec = f.step(wall_ahead(0.3), (0.0, 0.0, 0.0), GOAL, dt=0.02)
    assert rec.hold and rec.mode == "hold"
    return f


def wander_away(f: SafetyFilter, seconds: float, dt: float = 0.1):
    """Steps with nothing in range, the robot circling 0.1 m round a point 0.4 m
    farther from the goal than where the hold began (it moves: no standstill)."""
    events = []
    for i in range(round(seconds / dt)):
        a = 0.5 * i * dt
        pose = (-0.4 + 0.1 * math.cos(a), 0.1 * math.sin(a), a)
        _, rec = f.step(NOTHING, pose, GOAL, dt=dt)
        assert rec.status == "no_obstacle"
        if rec.event:
            events.append((round((i + 1) * dt, 6), rec.event))
    return events, rec


def test_a_hold_ends_by_a_stall_while_nothing_is_in_range():
    f = holding_filter()
    events, rec = wander_away(f, 20.0)
    stall = f.policy_config.stall  # counted from the hold's start, 0.2 s before
    ((t, event),) = events
    assert event == "stall" and stall - 0.2 < t <= stall - 0.2 + 0.1 + 1e-9  # one step
    assert not rec.hold and f.policy.state.escapes == 1


def test_with_nothing_in_range_no_hold_starts():
    f = SafetyFilter(FilterParams(), rays=RAYS, max_range=RANGE)
    _, rec = f.step(NOTHING, (0.0, 0.0, 0.0), GOAL, dt=0.02)
    assert not rec.hold and rec.mode == "free" and rec.event == ""


def test_a_hold_ends_on_a_clear_way_with_nothing_in_range_no_farther_than_it_began():
    f = holding_filter()
    _, rec = f.step(NOTHING, (0.01, 0.0, 0.0), GOAL, dt=0.02)
    assert not rec.hold and rec.event == "clear"
