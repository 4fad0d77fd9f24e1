"""A hold begun near the goal that leads the robot back turns round
(PolicyConfig.retreat): it ends as a stall does once the robot is ``retreat *
2**escapes`` m farther from its goal than where the hold began, and the next hold takes
the other sense. Holds begun farther out (d0 >= 2 eps_d) keep the stall alone."""

from __future__ import annotations

import dataclasses

import pytest

from agents.direction import DEFAULT_CONFIG, retreated
from agents.policy import ESCAPE, FREE, HOLD, Policy

DT = 0.02
EPS_D = 0.3  # hold_release: "near the goal" is d0 < 0.6 m
RETREAT = 0.2
CONFIG = dataclasses.replace(DEFAULT_CONFIG, hold_dwell=0.0, retreat=RETREAT)


def _step(policy: Policy, *, d: float):
    """One step with the hold's condition met, the robot on a line at distance d."""
    return policy.step(
        k_cir_free=0.995,
        goal_distance=d,
        unom=(0.2, 0.0),
        grad=(-1.0, 0.0),
        robot=(d, 0.0),
        dt=DT,
        hold_release=EPS_D,
        hold_threshold=0.99,
        goal_in_view=False,
        way_ahead_clear=False,
    )


def walk_back(policy: Policy, d0: float, *, step: float = 0.004, far: float = 1.0):
    """Step a held robot straight back from its goal, 4 mm a step; returns the goal
    distance (m) and the output of the step whose event ended the hold (None: none did)."""
    d = d0
    while d < d0 + far:
        d += step
        out = _step(policy, d=d)
        if out.mode == FREE or out.event:
            return d, out
    return d, None


def test_a_hold_begun_near_the_goal_ends_at_the_retreat_distance():
    policy = Policy(seed=1, config=CONFIG)
    assert _step(policy, d=0.5).mode == HOLD
    d, out = walk_back(policy, 0.5)
    assert "retreat" in out.event
    assert d == pytest.approx(0.5 + RETREAT, abs=0.005)  # the first step past the bound
    assert policy.state.escapes == 1


def test_the_hold_after_a_retreat_turns_the_other_way():
    policy = Policy(seed=1, config=CONFIG)
    _step(policy, d=0.5)
    _, out = walk_back(policy, 0.5)
    # its condition still holds, so a hold starts again on that step: the escape
    assert out.mode == ESCAPE and policy.state.hold and policy.state.sign == -1


def test_a_hold_begun_far_from_the_goal_is_not_bounded_in_distance():
    """A trap's way out can lead far back: only the stall ends such a hold."""
    policy = Policy(seed=1, config=CONFIG)
    _step(policy, d=2 * EPS_D)
    _, out = walk_back(policy, 2 * EPS_D)
    assert out is None and policy.state.hold


def test_the_bound_doubles_with_the_escapes():
    assert retreated(0.71, 0.5, 0, hold_release=EPS_D, retreat=RETREAT)
    assert not retreated(0.71, 0.5, 1, hold_release=EPS_D, retreat=RETREAT)
    assert retreated(0.91, 0.5, 1, hold_release=EPS_D, retreat=RETREAT)


def test_with_retreat_zero_no_hold_ends_by_distance():
    policy = Policy(seed=1, config=dataclasses.replace(CONFIG, retreat=0.0))
    _step(policy, d=0.5)
    _, out = walk_back(policy, 0.5)
    assert out is None and policy.state.hold
