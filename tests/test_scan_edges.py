"""Mechanism 13: a hold turns toward the only end of the obstacle ahead that the scan
shows; where it shows both ends, or neither, every robot keeps the common +pi/2."""

import math

import numpy as np
import pytest

from agents.direction import PolicyConfig, PolicyState, policy_step
from agents.filter import SafetyFilter
from agents.params import FilterParams, ParamError
from agents.scan_edges import EDGE, OUT_OF_RANGE, edge_sense, run_ends
from tests.scans import obstacles_scan

RAYS, RANGE, GAP = 360, 0.5, 0.3


def ends(ranges, goal_bearing=0.0):
    hit = np.flatnonzero(np.isfinite(ranges))
    return run_ends(
        hit, ranges[hit], n_rays=RAYS, goal_bearing=goal_bearing, max_range=RANGE, gap=GAP
    )


def jamb(tip_y: float):
    """A wall at x = 0.3 m from the jamb's tip at ``tip_y`` across the x axis, and on
    beyond the range."""
    far = -5.0 if tip_y > 0 else 5.0
    return obstacles_scan(segments=(((0.3, tip_y), (0.3, far)),))


def test_a_jamb_whose_tip_is_below_the_goal_bearing_is_gone_round_clockwise():
    assert ends(jamb(-0.1)) == (EDGE, OUT_OF_RANGE)
    assert edge_sense(ends(jamb(-0.1))) == 1  # +pi/2: round the clockwise end


def test_a_jamb_whose_tip_is_above_the_goal_bearing_is_gone_round_counterclockwise():
    assert ends(jamb(0.1)) == (OUT_OF_RANGE, EDGE)
    assert edge_sense(ends(jamb(0.1))) == -1


def test_a_robot_seen_whole_gives_no_preference():
    robot = obstacles_scan(discs=((0.35, 0.02, 0.1),))
    assert ends(robot) == (EDGE, EDGE)
    assert edge_sense(ends(robot)) == 0


def test_a_wall_across_the_whole_range_gives_no_preference():
    wall = obstacles_scan(segments=(((0.3, -5.0), (0.3, 5.0)),))
    assert ends(wall) == (OUT_OF_RANGE, OUT_OF_RANGE)
    assert edge_sense(ends(wall)) == 0


def test_a_gap_wide_enough_to_pass_ends_the_obstacle():
    # the wall above, a second wall 0.2 m behind it below: the returns jump by > gap
    scan = obstacles_scan(segments=(((0.3, -0.05), (0.3, 5.0)), ((0.6, -5.0), (0.6, -0.05))))
    assert ends(scan, goal_bearing=math.radians(5)) == (EDGE, OUT_OF_RANGE)


def test_nothing_within_a_quarter_turn_of_the_goal_gives_no_answer():
    behind = obstacles_scan(discs=((-0.3, 0.0, 0.1),))
    assert ends(behind) is None
    assert edge_sense(None) == 0


@pytest.mark.parametrize("tip_y, sense", [(-0.1, 1), (0.1, -1)])
def test_the_answer_does_not_depend_on_where_ray_0_points(tip_y, sense):
    scan = jamb(tip_y)
    turned = np.roll(scan, 90)  # the same scene, the scan's frame turned by -90 degrees
    assert edge_sense(ends(turned, goal_bearing=math.radians(90))) == sense


@pytest.mark.parametrize("hold_edges, sense", [(1.0, -1), (0.0, 1)])
def test_with_hold_edges_the_first_hold_goes_round_the_end_in_view(hold_edges, sense):
    f = SafetyFilter(FilterParams(hold_edges=hold_edges), rays=RAYS, max_range=RANGE)
    for _ in range(20):  # the goal straight behind the wall, the jamb's tip above
        _, rec = f.step(jamb(0.1), (0.0, 0.0, 0.0), (2.0, 0.0), dt=0.02)
    assert rec.hold and rec.sense == sense


def test_after_a_stall_the_next_hold_turns_away_from_the_first_holds_sense():
    cfg = PolicyConfig(hold_dwell=0.0)
    kw = dict(unom=(0.2, 0.0), grad=(-1.0, 0.0), hold_release=0.3, hold_threshold=0.99)
    state, _ = policy_step(
        PolicyState(), k_cir_free=1.0, goal_distance=2.0, dt=0.02, config=cfg,
        hold_sense=-1, **kw,
    )  # fmt: skip
    assert state.hold and state.sign == -1
    # the hold stalls, and with the condition still met the next starts at once
    state, _ = policy_step(
        state, k_cir_free=1.0, goal_distance=2.0, dt=17.0, config=cfg, hold_sense=-1, **kw
    )
    assert state.escapes == 1 and state.hold
    assert state.sign == 1  # the other way, whatever the scan says now


def test_hold_edges_is_off_or_on():
    with pytest.raises(ParamError, match="hold_edges must be 0"):
        FilterParams(hold_edges=0.5)
